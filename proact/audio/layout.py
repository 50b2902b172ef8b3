"""Layout of the 181-d per-frame audio features at 30 fps, and the checks every path shares.

One frame (``FEATURE_SLICES``): 20 MFCC, 20 delta-MFCC, 12 chroma (chroma_stft), 1 onset
strength, 128 tempogram bins. Every sample rate is first resampled to 15360 Hz
(:mod:`proact.audio.resample`), where a hop of 512 samples is exactly 1/30 s, so the frame
clock never drifts (16 kHz has no integer hop for 30 fps). T = round(N * 30 / sr) frames.

:mod:`proact.audio.offline` computes them on a whole file, :mod:`proact.audio.streaming`
incrementally with equal frames; :mod:`proact.audio.kernels` holds what both share.
"""

from __future__ import annotations

import numpy as np

from proact.core.constants import DEFAULT_TEMPOGRAM, FEATURES_PER_STREAM, FPS
from proact.errors import AudioError, ConfigError

SR = 15360
HOP = SR // FPS  # 512: exactly 1/30 s
N_FFT = 2048
N_MELS = 128
N_MFCC = 20
N_CHROMA = 12
DELTA_WIDTH = 9
TEMPO_WIN = 128
AMIN = 1e-10
FEATURE_DIM = 2 * N_MFCC + N_CHROMA + 1 + TEMPO_WIN  # 181
if FEATURE_DIM != FEATURES_PER_STREAM:  # the generator and every corpus are built for this width
    raise ConfigError(
        f"audio layout gives {FEATURE_DIM} features per frame, proact.core says {FEATURES_PER_STREAM}"
    )
FEATURE_SLICES: dict[str, slice] = {
    "mfcc": slice(0, 20),
    "delta_mfcc": slice(20, 40),
    "chroma": slice(40, 52),
    "onset": slice(52, 53),
    "tempogram": slice(53, 181),
}
TEMPOGRAM_MODES = ("centered", "causal")

DELTA_HALF = DELTA_WIDTH // 2  # 4 frames each side
# onset_strength(center=True, lag=1) shifts the envelope by lag + n_fft // (2 * hop) frames
ONSET_SHIFT = 1 + N_FFT // (2 * HOP)  # 3
TINY = float(np.finfo(np.float64).tiny)
# let the compiler reorder sums (SIMD, several accumulators): results move by ~1e-16
# relative, while a strict left-to-right sum is bound by the add latency
FASTMATH = {"reassoc", "contract"}


def num_frames(n_samples: int, sr: int) -> int:
    """Feature frames for ``n_samples`` at ``sr``: round(N * 30 / sr)."""
    return int(round(n_samples * FPS / sr))


def check_mode(tempogram: str) -> None:
    if tempogram not in TEMPOGRAM_MODES:
        raise ConfigError(f"tempogram={tempogram!r}; expected one of {TEMPOGRAM_MODES}")


def tempogram_span(tempogram: str) -> tuple[int, int]:
    """(back, ahead): tempogram frame t covers onset frames t - back .. t + ahead."""
    check_mode(tempogram)
    if tempogram == "centered":
        return TEMPO_WIN // 2, TEMPO_WIN // 2 - 1
    return TEMPO_WIN - 1, 0


def lookahead_frames(tempogram: str) -> int:
    """Frames of audio after frame t that frame t's features depend on, at 15360 Hz.

    The STFT frame reaches one frame past its centre; delta needs DELTA_HALF more; the
    tempogram needs ``ahead`` onset frames less the onset's own ONSET_SHIFT - 1 delay. Any
    input resampling adds its own 1-2 frames (``StreamingFeatureExtractor.latency_frames``).
    """
    _, ahead = tempogram_span(tempogram)
    return 1 + max(DELTA_HALF, ahead - (ONSET_SHIFT - 1))


def feature_config(tempogram: str = DEFAULT_TEMPOGRAM) -> dict[str, object]:
    """The feature settings corpora, checkpoints and the runtime record and compare.

    Only what changes the frames a model sees goes in (the mode and the look-ahead it
    implies), so two records compare equal exactly when the features are interchangeable.
    """
    return {
        "tempogram": tempogram,
        "lookahead_frames": lookahead_frames(tempogram),
        "fps": FPS,
        "dim": FEATURE_DIM,
    }


def check_wave(wave: np.ndarray, sr: int) -> np.ndarray:
    if not (isinstance(sr, (int, np.integer)) and sr > 0):
        raise AudioError(None, f"sample rate must be a positive integer, got {sr!r}")
    x = np.asarray(wave, dtype=np.float64)
    if x.ndim != 1:
        raise AudioError(None, f"expected a mono wave of shape (N,), got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise AudioError(None, "wave contains NaN or Inf samples")
    return x


#: first column of each block of a frame (the starts of ``FEATURE_SLICES``)
C_MFCC, C_DELTA, C_CHROMA, C_ONSET, C_TG = 0, 20, 40, 52, 53
