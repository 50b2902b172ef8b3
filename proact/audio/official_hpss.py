"""librosa's harmonic/percussive separation with a faster, exact median filter.

``librosa.decompose.hpss`` (kernel 31, power 2, margin 1) filters |D| with
``scipy.ndimage.median_filter`` along time (harmonic) and along frequency (percussive), both
with ``mode="reflect"`` (edge samples mirrored: d c b a | a b c d), then soft-masks:
M_h = H^2 / (H^2 + P^2) (0.5 where both are 0), M_p likewise; D_h = (|D| M_h) e^{i phase}.
Those two filters are 3/5 of the release's per-window feature cost. A running median keeps
the 31 window values sorted and moves one value out and one in per step (O(k) instead of a
selection of k per output); the median of the same 31 values is the same number, so the
result equals scipy's bit for bit (tests/audio/test_official_features.py). Without numba, or for
an axis shorter than the window, this falls back to librosa's own hpss.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from proact._lazy import require

KERNEL = 31
_KERNELS: dict[str, Any] = {}


def _running_median_kernel() -> Any:
    """numba kernel: medians of width-k windows along the last axis of a 2-D float32 array,
    reflect-padded; None without numba."""
    if "median" in _KERNELS:
        return _KERNELS["median"]
    try:
        import numba
    except ImportError:
        _KERNELS["median"] = None
        return None

    @numba.njit(cache=True, nogil=True)
    def rows_median(x, k):  # pragma: no cover - compiled
        n_rows, n = x.shape
        h = k // 2
        out = np.empty_like(x)
        padded = np.empty(n + 2 * h, dtype=x.dtype)
        win = np.empty(k, dtype=x.dtype)
        for r in range(n_rows):
            for i in range(n + 2 * h):  # reflect: index -1 -> 0, -2 -> 1, n -> n - 1, ...
                j = i - h
                while j < 0 or j >= n:
                    j = -j - 1 if j < 0 else 2 * n - j - 1
                padded[i] = x[r, j]
            win[:] = np.sort(padded[:k])
            out[r, 0] = win[h]
            for i in range(1, n):
                old, new = padded[i - 1], padded[i + k - 1]
                p = np.searchsorted(win, old)  # drop one copy of old ...
                for q in range(p, k - 1):
                    win[q] = win[q + 1]
                p = np.searchsorted(win[: k - 1], new)  # ... and insert new in order
                for q in range(k - 1, p, -1):
                    win[q] = win[q - 1]
                win[p] = new
                out[r, i] = win[h]
        return out

    _KERNELS["median"] = rows_median
    return rows_median


def median_along(x: np.ndarray, axis: int, k: int = KERNEL) -> np.ndarray | None:
    """scipy.ndimage.median_filter(x, size=k along ``axis``, mode="reflect"), or None without numba."""
    kern = _running_median_kernel()
    if kern is None or x.shape[axis] < k:
        # shorter than the window: scipy's reflect padding then wraps in a way (observed on
        # 2 frames: values from other rows) the kernel does not copy; use scipy itself
        return None
    a = np.ascontiguousarray(np.moveaxis(x, axis, -1))
    return np.moveaxis(kern(a, k), -1, axis)


def hpss(stft: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(D_harmonic, D_percussive) of a complex (F, T) STFT, as ``librosa.decompose.hpss(stft)``."""
    librosa = require("librosa", "the official audio features")
    mag, phase = librosa.magphase(stft)
    harm = median_along(mag, 1)
    perc = median_along(mag, 0)
    if harm is None or perc is None:
        return librosa.decompose.hpss(stft)
    mask_h = librosa.util.softmask(harm, perc, power=2.0, split_zeros=True)
    mask_p = librosa.util.softmask(perc, harm, power=2.0, split_zeros=True)
    return (mag * mask_h) * phase, (mag * mask_p) * phase
