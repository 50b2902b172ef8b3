"""Numerical pieces shared by the offline and the streaming features.

librosa's own filterbanks (mel, chroma) with the orthonormal DCT, a direct rfft, the short
delta rule, the normalised tempogram autocorrelation and the numba kernels that compute a
frame's MFCC/chroma/onset and a tempogram window with the same formulas as the NumPy path.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from proact._lazy import require
from proact.audio.layout import (
    AMIN,
    C_CHROMA,
    C_TG,
    DELTA_HALF,
    FASTMATH,
    N_CHROMA,
    N_FFT,
    N_MELS,
    N_MFCC,
    SR,
    TEMPO_WIN,
    TINY,
)


@dataclass(frozen=True)
class Banks:
    window: np.ndarray  # (N_FFT,) periodic Hann
    mel_idx: np.ndarray  # (nnz,) FFT bin of each non-zero mel weight, filter by filter
    mel_w: np.ndarray  # (nnz,) the weights
    mel_starts: np.ndarray  # (128,) offset of each filter's run in mel_idx
    mel_ends: np.ndarray  # (128,) one past its end
    chroma: np.ndarray  # (1025, 12) chroma filters, transposed
    dct: np.ndarray  # (128, 20) orthonormal DCT-II, transposed
    tempo_window: np.ndarray  # (128,) periodic Hann


@lru_cache(maxsize=1)
def banks() -> Banks:
    librosa = require("librosa", "audio features")
    scipy_fft = require("scipy.fft", "audio features")
    # librosa's own filterbanks (float32 weights, applied in float64 as librosa does)
    mel = librosa.filters.mel(sr=SR, n_fft=N_FFT, n_mels=N_MELS, fmax=SR / 2).astype(np.float64)
    chroma = librosa.filters.chroma(sr=SR, n_fft=N_FFT, n_chroma=N_CHROMA, tuning=0.0)
    dct = scipy_fft.dct(np.eye(N_MELS), type=2, norm="ortho", axis=0)[:N_MFCC]
    # each mel filter is a short contiguous run of bins (~2000 weights in all instead of
    # 131k): a gather and a segmented sum replace the dense matmul, same sums
    runs = [np.flatnonzero(row) for row in mel]
    assert all(len(r) and r[-1] - r[0] + 1 == len(r) for r in runs), "mel filters not contiguous"
    idx = np.concatenate(runs).astype(np.int64)
    return Banks(
        window=librosa.filters.get_window("hann", N_FFT, fftbins=True).astype(np.float64),
        mel_idx=idx,
        mel_w=np.concatenate([mel[m, r] for m, r in enumerate(runs)]),
        mel_starts=np.cumsum([0] + [len(r) for r in runs[:-1]]).astype(np.int64),
        mel_ends=np.cumsum([len(r) for r in runs]).astype(np.int64),
        chroma=np.ascontiguousarray(chroma.T.astype(np.float64)),
        dct=np.ascontiguousarray(dct.T),
        tempo_window=librosa.filters.get_window("hann", TEMPO_WIN, fftbins=True).astype(np.float64),
    )


@lru_cache(maxsize=1)
def fast_rfft():
    """rfft along axis 1 of a (k, n) float64 array, skipping scipy's dispatch layers.

    scipy.fft's wrappers cost as much as a 2048-point transform itself; the pocketfft
    binding underneath is called directly when it exists and agrees with scipy.fft.rfft.
    """
    scipy_fft = require("scipy.fft", "audio features")

    def generic(a: np.ndarray) -> np.ndarray:
        return scipy_fft.rfft(a, axis=1)

    try:
        from scipy.fft._pocketfft.pypocketfft import r2c

        def direct(a: np.ndarray) -> np.ndarray:
            return r2c(a, (1,), True, 0, None, 1)

        probe = np.random.default_rng(0).standard_normal((2, N_FFT))
        if np.allclose(direct(probe), generic(probe), rtol=0, atol=1e-9):
            return direct
    except Exception:  # private API moved or changed: the public path is always right
        pass
    return generic


def delta_short(mfcc: np.ndarray) -> np.ndarray:
    """(T, 20) with T < 9: least-squares slope over all frames, repeated (0 for T == 1)."""
    t = len(mfcc)
    if t < 2:
        return np.zeros_like(mfcc)
    k = np.arange(t) - (t - 1) / 2
    return np.repeat((k @ mfcc / (k @ k))[None], t, axis=0)


def autocorr_normalised(x: np.ndarray) -> np.ndarray:
    """(k, 128) windowed onset frames -> their autocorrelation (lags 0..127) / lag 0.

    Direct correlation instead of librosa's FFT route: same values to ~1e-16 and cheaper
    per frame. Lag 0 is the maximum of an autocorrelation (Cauchy-Schwarz), which is what
    librosa's max-norm divides by; all-zero windows stay zero as in librosa.
    """
    out = np.empty_like(x)
    for j in range(len(x)):
        ac = np.correlate(x[j], x[j], "full")[TEMPO_WIN - 1 :]
        peak = ac[0]
        out[j] = ac / peak if peak >= TINY else ac
    return out


DELTA_COEF = np.arange(-DELTA_HALF, DELTA_HALF + 1) / 60.0  # savgol(window 9, order 1, deriv 1)


@lru_cache(maxsize=1)
def jit_kernels() -> tuple[Any, Any] | None:
    """numba versions of the per-frame arithmetic (one call per push instead of ~30 numpy
    calls, whose fixed cost dominates at one frame per push), or None without numba.

    Same formulas and order of operations as the numpy path; compiled once and cached on
    disk, so only the very first process pays the compile (a few seconds).
    """
    try:
        import numba
    except ImportError:
        return None
    amin, tiny, n_mels, n_mfcc, n_chroma = AMIN, TINY, N_MELS, N_MFCC, N_CHROMA
    c_chroma, c_tg, win = C_CHROMA, C_TG, TEMPO_WIN

    @numba.njit(cache=True, nogil=True, fastmath=FASTMATH)
    def frames(
        spec, mel_idx, mel_w, mel_starts, mel_ends, chroma_t, dct_t, prev, has_prev, rows, onset
    ):  # pragma: no cover - compiled
        k, nb = spec.shape
        power = np.empty(nb)
        db = np.empty(n_mels)
        ch = np.empty(n_chroma)
        n_on = 0
        for j in range(k):
            for f in range(nb):
                z = spec[j, f]
                power[f] = z.real * z.real + z.imag * z.imag
            for m in range(n_mels):
                acc = 0.0
                for t in range(mel_starts[m], mel_ends[m]):
                    acc += power[mel_idx[t]] * mel_w[t]
                db[m] = 10.0 * np.log10(max(acc, amin))
            for c in range(n_mfcc):
                acc = 0.0
                for m in range(n_mels):
                    acc += db[m] * dct_t[m, c]
                rows[j, c] = acc
            ch[:] = 0.0
            for f in range(nb):
                p = power[f]
                for c in range(n_chroma):
                    ch[c] += p * chroma_t[f, c]
            peak = ch.max()
            if peak < tiny:
                peak = 1.0
            for c in range(n_chroma):
                rows[j, c_chroma + c] = ch[c] / peak
            if has_prev:
                acc = 0.0
                for m in range(n_mels):
                    d = db[m] - prev[m]
                    if d > 0.0:
                        acc += d
                onset[n_on] = acc / n_mels
                n_on += 1
            prev[:] = db
            has_prev = True
        return n_on

    @numba.njit(cache=True, nogil=True, fastmath=FASTMATH)
    def tempo(on, start, k, window, rows):  # pragma: no cover - compiled
        x = np.empty(win)
        ac = np.empty(win)
        for j in range(k):
            for n in range(win):
                x[n] = on[start + j + n] * window[n]
            for lag in range(win):
                acc = 0.0
                for n in range(win - lag):
                    acc += x[n] * x[n + lag]
                ac[lag] = acc
            peak = ac[0]
            if peak < tiny:
                peak = 1.0
            for lag in range(win):
                rows[j, c_tg + lag] = ac[lag] / peak

    return frames, tempo
