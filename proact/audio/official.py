"""The authors' 181-d audio features as their motion server computes them (``features=official``).

Source: ProActRobot/ProAct-Official, commit 6b3affcc, ``src/motion/utils/streaming_audio_feature.py``
(``StreamingAudioFeatureExtractor``, as ``src/server/motion_server.py`` builds it: 15360 Hz,
30 fps, a 3 s buffer, ``mel_ref_mode='running_max'``, ``process_chunk(window,
return_overlap=True, drop_last_frame=True)`` on every window).

Per speaker and frame (hop 512 at 15360 Hz = 30 fps), on the whole buffer b:
  MFCC 20 of dB(mel(b)) with ref = the session's running max of the mel power, their delta
  (width 3); librosa's HPSS of b: chroma_cqt 12 (5 octaves) of the harmonic part, the median
  onset strength 1 of the percussive part and the first 128 rows of its tempogram (centred,
  384-frame window); all cut or edge-padded to the MFCC's frame count. 20+20+12+1+128 = 181.
Buffer rules: each window is appended to the buffer and all of it recomputed; the frames not
yet emitted are returned, all but the last (kept for the next window, ``drop_last``); the
``overlap`` (1 s) frames before them are returned recomputed with the new context, for the
caller to replace its cached tail; the buffer then keeps its last 3 s and the emitted-frame
count drops by the whole hops cut off. Input: each window is resampled to 15360 Hz on its
own (the server writes every window to a WAV and ``librosa.load``s it: soxr_hq).

The recomputation is the release's design, so a frame's values depend on the window
boundaries; proact's own extractor (:mod:`proact.audio.streaming`) does not and computes
other features (STFT chroma, no HPSS). A checkpoint records which layout it was trained on
(``layout: official``) and :func:`proact.core.export.check_features` refuses the other.
"""

from __future__ import annotations

import warnings

import numpy as np

from proact._lazy import require
from proact.audio.official_hpss import hpss
from proact.errors import AudioError

# the release's fixed values (motion_server.py / streaming_audio_feature.py)
SR = 15360
HOP = 512
FPS = SR // HOP
BUFFER_S = 3.0
OVERLAP_S = 1.0
N_OCTAVES = 5
TEMPO_ROWS = 128
DIM = 20 + 20 + 12 + 1 + TEMPO_ROWS
FEATURES = {"layout": "official", "tempogram": "centered", "fps": FPS, "dim": DIM}


def _fit(rows: np.ndarray, frames: int) -> np.ndarray:
    """(F, T') -> (F, frames): cut, or repeat the last column (their ``align_to_T``)."""
    rows = rows.reshape(1, -1) if rows.ndim == 1 else rows
    if rows.shape[1] < frames:
        return np.pad(rows, ((0, 0), (0, frames - rows.shape[1])), mode="edge")
    return rows[:, :frames]


def buffer_features(
    y: np.ndarray, mel_ref: float | np.floating, mel: np.ndarray | None = None, stft: np.ndarray | None = None
) -> np.ndarray:
    """(N,) float32 audio at 15360 Hz -> (T, 181) float32, dB referenced to ``mel_ref``
    (``mel``, ``stft``: the buffer's mel power and STFT when the caller has them already; one
    STFT serves the mel spectrogram and the HPSS, as librosa's own calls each compute it)."""
    librosa = require("librosa", "the official audio features")
    with warnings.catch_warnings():  # short buffers: librosa warns about n_fft / empty bins
        warnings.simplefilter("ignore")
        stft = librosa.stft(y) if stft is None else stft
        mel = librosa.feature.melspectrogram(S=np.abs(stft) ** 2, sr=SR) if mel is None else mel
        mfcc = librosa.feature.mfcc(S=librosa.power_to_db(mel, ref=mel_ref))
        delta = librosa.feature.delta(mfcc, width=3)
        harm, perc = hpss(stft)  # librosa.decompose.hpss(stft), bit for bit, faster
        harmonic, percussive = (librosa.istft(part, dtype=y.dtype, length=len(y)) for part in (harm, perc))
        chroma = librosa.feature.chroma_cqt(y=harmonic, sr=SR, n_octaves=N_OCTAVES)
        onset = librosa.onset.onset_strength(y=percussive, sr=SR, aggregate=np.median)
        tempo = librosa.feature.tempogram(onset_envelope=onset, sr=SR)[:TEMPO_ROWS]
    if tempo.shape[0] < TEMPO_ROWS:
        tempo = np.pad(tempo, ((0, TEMPO_ROWS - tempo.shape[0]), (0, 0)))
    T = mfcc.shape[1]
    parts = [_fit(p, T) for p in (mfcc, delta, chroma, onset, tempo)]
    return np.concatenate(parts, axis=0).T.astype(np.float32)


def to_release_rate(y: np.ndarray, sr: int) -> np.ndarray:
    """One window resampled to 15360 Hz as ``librosa.load(path, sr=15360)`` does (soxr_hq)."""
    librosa = require("librosa", "the official audio features")
    y = np.asarray(y, dtype=np.float32)
    if y.ndim > 1:
        y = y.mean(axis=-1)
    return y if sr == SR else librosa.resample(y, orig_sr=sr, target_sr=SR, res_type="soxr_hq")


class OfficialStreamingFeatures:
    """One speaker's stream of the release's features; see the module docstring for the rules."""

    def __init__(
        self, buffer_s: float = BUFFER_S, overlap_s: float = OVERLAP_S, drop_last: bool = True
    ) -> None:
        if buffer_s <= 0 or overlap_s < 0:
            raise AudioError(
                None,
                f"official features: buffer_s must be > 0 and overlap_s >= 0, got {buffer_s}, {overlap_s}",
            )
        self.buffer_max = int(buffer_s * SR)
        self.overlap_frames = int(overlap_s * FPS)
        self.drop_last = bool(drop_last)
        self.reset()

    @property
    def features(self) -> dict[str, object]:
        return dict(FEATURES)

    def reset(self) -> None:
        self.buffer = np.empty(0, dtype=np.float32)
        self.emitted = 0
        self.mel_ref: np.floating | None = None

    def push_window(self, y: np.ndarray, sr: int) -> tuple[np.ndarray | None, np.ndarray | None]:
        """A window of audio at ``sr`` -> (new frames (n, 181) or None, recomputed overlap or None)."""
        if not np.all(np.isfinite(y)):
            raise AudioError(None, "official features: the audio window holds NaN or Inf samples")
        return self.push(to_release_rate(y, sr))

    def push(self, y: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None]:
        """A window already at 15360 Hz; see :meth:`push_window`."""
        y = np.asarray(y, dtype=np.float32).reshape(-1)
        if y.size == 0:
            return None, None
        self.buffer = np.concatenate([self.buffer, y])
        if self.buffer.size < 2 * HOP:
            return None, None
        feats = self._features()
        total = feats.shape[0]
        if total - self.emitted <= 0:
            return None, None
        overlap = None
        if self.emitted > 0 and self.overlap_frames > 0:
            overlap = feats[max(0, self.emitted - self.overlap_frames) : self.emitted]
        start = self.emitted
        end = total - 1 if self.drop_last and total - start > 1 else total
        self.emitted = end
        self._trim()
        return feats[start:end], overlap

    def finish(self) -> np.ndarray | None:
        """The end of the stream: the frames not yet emitted (the newest one, which ``drop_last``
        held back for the next window), recomputed on the buffer; None when there are none."""
        if self.buffer.size < 2 * HOP:
            return None
        feats = self._features()
        if feats.shape[0] <= self.emitted:
            return None
        out, self.emitted = feats[self.emitted :], feats.shape[0]
        return out

    def _features(self) -> np.ndarray:
        librosa = require("librosa", "the official audio features")
        stft = librosa.stft(self.buffer)
        mel = librosa.feature.melspectrogram(S=np.abs(stft) ** 2, sr=SR)
        # the session's running max: the dB reference never falls. Kept a float32 scalar as
        # theirs is: a float64 reference turns the dB arithmetic float64 (MFCCs differ by 1e-4)
        peak = np.max(mel)
        self.mel_ref = peak if self.mel_ref is None else max(self.mel_ref, peak)
        return buffer_features(self.buffer, self.mel_ref, mel, stft)

    def _trim(self) -> None:
        cut = self.buffer.size - self.buffer_max
        if cut > 0:
            self.buffer = self.buffer[cut:]
            self.emitted = max(0, self.emitted - cut // HOP)
