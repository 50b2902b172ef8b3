"""The 181-d audio features of a whole file: the reference pipeline.

:func:`extract_features` is the librosa pipeline (stft -> mel -> dB -> MFCC and delta,
chroma_stft, onset_strength, tempogram(win_length=128)) on the whole file, with librosa's
``center=True`` extra frame trimmed. Two librosa defaults look at the whole file and no
streaming version could match them, so the project fixes them to local choices:

- ``power_to_db(top_db=None)``: the default ``top_db=80`` clips relative to the file's
  maximum; the absolute floor ``amin=1e-10`` (-100 dB) remains.
- ``chroma_stft(tuning=0.0)``: the default estimates the tuning from the whole file.

and one case librosa refuses: delta-MFCC of fewer than 9 frames is the least-squares slope
over all frames (what librosa's ``mode="interp"`` edge rule gives for longer inputs).
The frame layout is :mod:`proact.audio.layout`'s.
"""

from __future__ import annotations

import warnings

import numpy as np

from proact._lazy import require
from proact.audio.kernels import delta_short
from proact.audio.layout import (
    AMIN,
    DELTA_WIDTH,
    FEATURE_DIM,
    HOP,
    N_CHROMA,
    N_FFT,
    N_MELS,
    N_MFCC,
    SR,
    TEMPO_WIN,
    check_mode,
    num_frames,
)
from proact.audio.resample import resample
from proact.core.constants import DEFAULT_TEMPOGRAM


def extract_features(wave: np.ndarray, sr: int, *, tempogram: str = DEFAULT_TEMPOGRAM) -> np.ndarray:
    """Whole-file features: (N,) float at ``sr`` -> (T, 181) float32, T = round(N*30/sr)."""
    check_mode(tempogram)
    y = resample(wave, sr)
    n_out = num_frames(len(np.asarray(wave)), int(sr))
    if n_out == 0:
        return np.zeros((0, FEATURE_DIM), np.float32)
    librosa = require("librosa", "audio features")
    with warnings.catch_warnings():  # clips under 2048 samples: the zero padding is intended
        warnings.filterwarnings("ignore", message="n_fft=.* is too large")
        power = (
            np.abs(
                librosa.stft(y, n_fft=N_FFT, hop_length=HOP, window="hann", center=True, pad_mode="constant")
            )
            ** 2
        )
    mel = librosa.feature.melspectrogram(S=power, sr=SR, n_fft=N_FFT, n_mels=N_MELS, fmax=SR / 2)
    db = librosa.power_to_db(mel, ref=1.0, amin=AMIN, top_db=None)
    mfcc = librosa.feature.mfcc(S=db, n_mfcc=N_MFCC)
    if mfcc.shape[1] >= DELTA_WIDTH:
        delta = librosa.feature.delta(mfcc, width=DELTA_WIDTH, order=1, mode="interp")
    else:
        delta = delta_short(mfcc.T).T
    chroma = librosa.feature.chroma_stft(S=power, sr=SR, n_fft=N_FFT, tuning=0.0, n_chroma=N_CHROMA)
    onset = librosa.onset.onset_strength(S=db, sr=SR, hop_length=HOP, n_fft=N_FFT, center=True)
    if tempogram == "centered":
        tg = librosa.feature.tempogram(
            onset_envelope=onset, sr=SR, hop_length=HOP, win_length=TEMPO_WIN, center=True
        )
    else:
        # window over onset[t-127 .. t]; onset[0] == 0, so zeros equal librosa's ramp pad
        padded = np.concatenate([np.zeros(TEMPO_WIN - 1), onset])
        tg = librosa.feature.tempogram(
            onset_envelope=padded, sr=SR, hop_length=HOP, win_length=TEMPO_WIN, center=False
        )
    feats = np.concatenate([mfcc, delta, chroma, onset[None], tg], axis=0).T
    assert feats.shape[0] >= n_out, (feats.shape, n_out)
    return np.ascontiguousarray(feats[:n_out], dtype=np.float32)
