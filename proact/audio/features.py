"""The 181-d per-frame audio features at 30 fps, offline and streaming.

Layout of one frame (``FEATURE_SLICES``): 20 MFCC, 20 delta-MFCC, 12 chroma (chroma_stft),
1 onset strength, 128 tempogram bins. Every sample rate is first resampled to 15360 Hz
(scipy's resample_poly), where a hop of 512 samples is exactly 1/30 s, so the frame clock
never drifts (16 kHz has no integer hop for 30 fps). T = round(N * 30 / sr) frames.

``extract_features`` is the reference: the librosa pipeline (stft -> mel -> dB -> MFCC and
delta, chroma_stft, onset_strength, tempogram(win_length=128)) on the whole file, with
librosa's ``center=True`` extra frame trimmed. Two librosa defaults look at the whole file
and no streaming version could match them, so the project fixes them to local choices:

- ``power_to_db(top_db=None)``: the default ``top_db=80`` clips relative to the file's
  maximum; the absolute floor ``amin=1e-10`` (-100 dB) remains.
- ``chroma_stft(tuning=0.0)``: the default estimates the tuning from the whole file.

and one case librosa refuses: delta-MFCC of fewer than 9 frames is the least-squares slope
over all frames (what librosa's ``mode="interp"`` edge rule gives for longer inputs).

``StreamingFeatureExtractor`` computes the same quantities incrementally (each resampled
sample, STFT frame, mel/chroma/onset value and tempogram window once) on bounded rolling
buffers, so the cost per frame is O(1). Its frames equal the offline ones from the very
first frame (every start padding of the librosa pipeline is reproduced: warm-up 0 frames)
and ``flush()`` reproduces the end padding, so push(all) + flush() gives
``extract_features``'s T frames (max abs difference ~1e-13). The price is a fixed latency
(``latency_frames``): the centred 128-frame tempogram window needs 63 onset frames of
look-ahead, 62-63 frames (~2.1 s) in all. ``tempogram="causal"`` (the window ends at the
current frame) cuts it to 5-7 frames (~0.2 s, set by delta's window and the STFT's half
window); the chosen mode must be the same for the training data and at runtime.
"""

from __future__ import annotations

import math
import struct
import warnings
from dataclasses import dataclass
from functools import lru_cache
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np

from proact._lazy import require
from proact.errors import AudioError, ConfigError, MissingExtraError

FPS = 30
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
FEATURE_SLICES: dict[str, slice] = {
    "mfcc": slice(0, 20),
    "delta_mfcc": slice(20, 40),
    "chroma": slice(40, 52),
    "onset": slice(52, 53),
    "tempogram": slice(53, 181),
}
TEMPOGRAM_MODES = ("centered", "causal")

_HALF = DELTA_WIDTH // 2  # 4 frames each side
# onset_strength(center=True, lag=1) shifts the envelope by lag + n_fft // (2 * hop) frames
_ONSET_SHIFT = 1 + N_FFT // (2 * HOP)  # 3
_TINY = float(np.finfo(np.float64).tiny)
# let the compiler reorder sums (SIMD, several accumulators): results move by ~1e-16
# relative, while a strict left-to-right sum is bound by the add latency
_FASTMATH = {"reassoc", "contract"}


def num_frames(n_samples: int, sr: int) -> int:
    """Feature frames for ``n_samples`` at ``sr``: round(N * 30 / sr)."""
    return int(round(n_samples * FPS / sr))


def _check_mode(tempogram: str) -> None:
    if tempogram not in TEMPOGRAM_MODES:
        raise ConfigError(f"tempogram={tempogram!r}; expected one of {TEMPOGRAM_MODES}")


def _check_wave(wave: np.ndarray, sr: int) -> np.ndarray:
    if not (isinstance(sr, (int, np.integer)) and sr > 0):
        raise AudioError(None, f"sample rate must be a positive integer, got {sr!r}")
    x = np.asarray(wave, dtype=np.float64)
    if x.ndim != 1:
        raise AudioError(None, f"expected a mono wave of shape (N,), got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise AudioError(None, "wave contains NaN or Inf samples")
    return x


# ----------------------------------------------------------------------------- resampling
@dataclass(frozen=True)
class _Poly:
    """The polyphase low-pass filter scipy.signal.resample_poly designs for sr -> SR."""

    up: int
    down: int
    h: np.ndarray  # zero-prepadded filter, as resample_poly uses it
    pre_remove: int

    @property
    def identity(self) -> bool:
        return self.up == self.down == 1


@lru_cache(maxsize=16)
def _poly(sr: int) -> _Poly:
    g = math.gcd(SR, sr)
    up, down = SR // g, sr // g
    if up == down == 1:
        return _Poly(1, 1, np.ones(1), 0)
    signal = require("scipy.signal", "audio features")
    max_rate = max(up, down)
    half_len = 10 * max_rate
    h = signal.firwin(2 * half_len + 1, 1.0 / max_rate, window=("kaiser", 5.0)) * up
    n_pre_pad = down - half_len % down
    h = np.concatenate([np.zeros(n_pre_pad), h])
    return _Poly(up, down, h, (half_len + n_pre_pad) // down)


def resample(wave: np.ndarray, sr: int) -> np.ndarray:
    """(N,) at ``sr`` -> (ceil(N*SR/sr),) float64 at 15360 Hz (scipy resample_poly, Kaiser FIR)."""
    x = _check_wave(wave, sr)
    if _poly(int(sr)).identity:
        return x.copy()
    signal = require("scipy.signal", "audio features")
    return signal.resample_poly(x, SR, int(sr))


class _StreamResampler:
    """resample_poly computed chunk by chunk: output m is final once its FIR support is in.

    resample_poly(x)[m] = sum_i x[i] * h[(m + pre_remove) * down - i * up] with x = 0
    outside the signal, so keeping a window of inputs that starts at a multiple of
    ``down`` lets scipy's upfirdn compute exactly those outputs on the window alone.
    """

    def __init__(self, sr: int, jit: bool = True) -> None:
        self.p = _poly(sr)
        self._upfirdn = require("scipy.signal", "audio features").upfirdn
        # upfirdn re-derives its polyphase filter on every call, which costs more than the
        # filtering at one chunk per push; the compiled loop computes just the new outputs
        self._kernel = _polyphase_kernel() if jit else None
        if self._kernel is not None:
            nt = -(-len(self.p.h) // self.p.up)
            self._hp = np.zeros(self.p.up * nt)
            self._hp[: len(self.p.h)] = self.p.h
            self._hp = np.ascontiguousarray(self._hp.reshape(nt, self.p.up).T)  # (up, nt)
        self.reset()

    def reset(self) -> None:
        self.buf = np.zeros(0)
        self.i0 = 0  # global index of buf[0], a multiple of down
        self.n_in = 0
        self.m = 0  # next output index

    def _i_min(self, m: int) -> int:
        p = self.p
        return max(0, -((len(p.h) - 1 - (m + p.pre_remove) * p.down) // p.up))  # ceil

    def push(self, x: np.ndarray, final: bool = False) -> np.ndarray:
        p = self.p
        if p.identity:
            self.n_in += len(x)
            return x
        self.buf = np.concatenate([self.buf, x])  # a copy: callers may reuse their chunk array
        self.n_in += len(x)
        if final:
            m_end = -(-self.n_in * p.up // p.down)  # resample_poly's output length
        else:
            # output m needs inputs up to floor((m + pre_remove) * down / up)
            m_end = max(self.m, (self.n_in * p.up - 1) // p.down - p.pre_remove + 1)
        if m_end <= self.m or len(self.buf) == 0:
            return np.zeros(0)
        if self._kernel is not None:
            out = self._kernel(self.buf, self.i0, self.m, m_end, self._hp, p.up, p.down, p.pre_remove)
        else:
            z = self._upfirdn(p.h, self.buf, p.up, p.down)
            off = self.i0 * p.up // p.down - p.pre_remove  # z[j'] is output j' + off
            out = z[self.m - off : m_end - off]
            if len(out) < m_end - self.m:  # outputs whose support lies past the buffer are 0
                out = np.concatenate([out, np.zeros(m_end - self.m - len(out))])
        self.m = m_end
        new_i0 = (self._i_min(self.m) // p.down) * p.down
        if new_i0 > self.i0:
            self.buf = self.buf[new_i0 - self.i0 :]
            self.i0 = new_i0
        return out


@lru_cache(maxsize=16)
def _block_matrix(sr: int) -> tuple[np.ndarray, int, int] | None:
    """resample_poly as a matrix on blocks: (G (Q, up), q_lo, q_hi), or None if too large.

    With m = b*up + j and i = b*down + q, h[(m + r)*down - i*up] = h[(j + r)*down - q*up]
    does not depend on the block b, so `up` consecutive outputs are one row of inputs
    x[b*down + q_lo .. b*down + q_hi] times a fixed matrix: a BLAS matmul per chunk.
    """
    p = _poly(sr)
    L, r = len(p.h), p.pre_remove
    q_lo = -((L - 1 - r * p.down) // p.up)  # ceil((r*down - L + 1) / up)
    q_hi = ((p.up - 1 + r) * p.down) // p.up
    Q = q_hi - q_lo + 1
    if Q * p.up > 4_000_000 or Q * p.up > 8 * L:  # dense form too wasteful: use upfirdn
        return None
    q = np.arange(q_lo, q_hi + 1)[:, None]
    idx = (np.arange(p.up)[None, :] + r) * p.down - q * p.up
    G = np.where((idx >= 0) & (idx < L), p.h[np.clip(idx, 0, L - 1)], 0.0)
    return np.ascontiguousarray(G), q_lo, q_hi


class _BlockResampler:
    """The chunked resample_poly of :class:`_StreamResampler`, one matmul per push."""

    def __init__(self, sr: int) -> None:
        self.p = _poly(sr)
        blk = _block_matrix(sr)
        assert blk is not None
        self.G, self.q_lo, self.q_hi = blk
        self.reset()

    def reset(self) -> None:
        pad = max(0, -self.q_lo)  # zeros standing for the signal's left (x[i<0] = 0)
        self.buf = np.zeros(pad)
        self.g0 = -pad  # global index of buf[0]
        self.n_in = 0
        self.b = 0  # next block
        self.m = 0  # outputs returned

    def push(self, x: np.ndarray, final: bool = False) -> np.ndarray:
        p = self.p
        buf = np.concatenate([self.buf, x]) if len(x) else self.buf
        self.n_in += len(x)
        if final:
            n_out = -(-self.n_in * p.up // p.down)  # resample_poly's output length
            b_end = -(-n_out // p.up)
            need = (b_end - 1) * p.down + self.q_hi + 1 - self.g0  # right zero padding
            if need > len(buf):
                buf = np.concatenate([buf, np.zeros(need - len(buf))])
        else:
            # block b needs inputs up to b*down + q_hi
            b_end = (self.n_in - 1 - self.q_hi) // p.down + 1
        k = b_end - self.b
        if k <= 0:
            self.buf = buf
            return np.zeros(0)
        a = self.b * p.down + self.q_lo - self.g0
        s = buf.strides[0]
        X = np.ndarray((k, self.G.shape[0]), np.float64, buf, a * s, (p.down * s, s))
        out = (X @ self.G).reshape(-1)
        if final:
            out = out[: n_out - self.m]
        self.b = b_end
        self.m += len(out)
        drop = self.b * p.down + self.q_lo - self.g0
        self.buf = buf[drop:]
        self.g0 += drop
        return out


@lru_cache(maxsize=1)
def _polyphase_kernel() -> Any:
    """numba loop for outputs m0..m1-1 of resample_poly from the inputs buf (buf[0] = x[i0])."""
    try:
        import numba
    except ImportError:
        return None

    @numba.njit(cache=True, nogil=True, fastmath=_FASTMATH)
    def polyphase(buf, i0, m0, m1, hp, up, down, r):  # pragma: no cover - compiled
        # hp[phase, t] = h[phase + t*up]: the taps meeting inputs i, i-1, ... for one phase
        out = np.zeros(m1 - m0)
        n, ntaps = len(buf), hp.shape[1]
        for m in range(m0, m1):
            k0 = (m + r) * down
            i = k0 // up  # newest input in the support
            ph = k0 - i * up
            j = i - i0
            t_first = max(0, j - n + 1)  # inputs past the buffer are zeros
            t_last = min(ntaps, j + 1)  # inputs before it are not needed (or x[i<0] = 0)
            acc = 0.0
            for t in range(t_first, t_last):
                acc += buf[j - t] * hp[ph, t]
            out[m - m0] = acc
        return out

    return polyphase


def _stream_resampler(sr: int, jit: bool = True) -> _StreamResampler | _BlockResampler:
    if _poly(sr).identity or _block_matrix(sr) is None:
        return _StreamResampler(sr, jit=jit)
    return _BlockResampler(sr)


# ----------------------------------------------------------------------------- constants
@dataclass(frozen=True)
class _Banks:
    window: np.ndarray  # (N_FFT,) periodic Hann
    mel_idx: np.ndarray  # (nnz,) FFT bin of each non-zero mel weight, filter by filter
    mel_w: np.ndarray  # (nnz,) the weights
    mel_starts: np.ndarray  # (128,) offset of each filter's run in mel_idx
    mel_ends: np.ndarray  # (128,) one past its end
    chroma: np.ndarray  # (1025, 12) chroma filters, transposed
    dct: np.ndarray  # (128, 20) orthonormal DCT-II, transposed
    tempo_window: np.ndarray  # (128,) periodic Hann


@lru_cache(maxsize=1)
def _banks() -> _Banks:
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
    return _Banks(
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
def _fast_rfft():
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


def _delta_short(mfcc: np.ndarray) -> np.ndarray:
    """(T, 20) with T < 9: least-squares slope over all frames, repeated (0 for T == 1)."""
    t = len(mfcc)
    if t < 2:
        return np.zeros_like(mfcc)
    k = np.arange(t) - (t - 1) / 2
    return np.repeat((k @ mfcc / (k @ k))[None], t, axis=0)


# ----------------------------------------------------------------------------- offline
def extract_features(wave: np.ndarray, sr: int, *, tempogram: str = "centered") -> np.ndarray:
    """Whole-file features: (N,) float at ``sr`` -> (T, 181) float32, T = round(N*30/sr)."""
    _check_mode(tempogram)
    y = resample(wave, sr)
    n_out = num_frames(len(np.asarray(wave)), int(sr))
    if n_out == 0:
        return np.zeros((0, FEATURE_DIM), np.float32)
    librosa = require("librosa", "audio features")
    with warnings.catch_warnings():  # clips under 2048 samples: the zero padding is intended
        warnings.filterwarnings("ignore", message="n_fft=.* is too large")
        power = np.abs(librosa.stft(y, n_fft=N_FFT, hop_length=HOP, window="hann", center=True,
                                    pad_mode="constant")) ** 2
    mel = librosa.feature.melspectrogram(S=power, sr=SR, n_fft=N_FFT, n_mels=N_MELS, fmax=SR / 2)
    db = librosa.power_to_db(mel, ref=1.0, amin=AMIN, top_db=None)
    mfcc = librosa.feature.mfcc(S=db, n_mfcc=N_MFCC)
    if mfcc.shape[1] >= DELTA_WIDTH:
        delta = librosa.feature.delta(mfcc, width=DELTA_WIDTH, order=1, mode="interp")
    else:
        delta = _delta_short(mfcc.T).T
    chroma = librosa.feature.chroma_stft(S=power, sr=SR, n_fft=N_FFT, tuning=0.0, n_chroma=N_CHROMA)
    onset = librosa.onset.onset_strength(S=db, sr=SR, hop_length=HOP, n_fft=N_FFT, center=True)
    if tempogram == "centered":
        tg = librosa.feature.tempogram(onset_envelope=onset, sr=SR, hop_length=HOP,
                                       win_length=TEMPO_WIN, center=True)
    else:
        # window over onset[t-127 .. t]; onset[0] == 0, so zeros equal librosa's ramp pad
        padded = np.concatenate([np.zeros(TEMPO_WIN - 1), onset])
        tg = librosa.feature.tempogram(onset_envelope=padded, sr=SR, hop_length=HOP,
                                       win_length=TEMPO_WIN, center=False)
    feats = np.concatenate([mfcc, delta, chroma, onset[None], tg], axis=0).T
    assert feats.shape[0] >= n_out, (feats.shape, n_out)
    return np.ascontiguousarray(feats[:n_out], dtype=np.float32)


# ----------------------------------------------------------------------------- streaming
class _Ring:
    """Rows with global indices in one preallocated array: append, slice, forget the past.

    Compaction happens only when the array is full and moves only the rows still needed,
    so the amortised cost per row is constant however long the stream runs.
    """

    def __init__(self, dim: int, capacity: int = 512) -> None:
        self.a = np.zeros((capacity, dim))
        self.start = 0  # global index of a[0]
        self.end = 0  # one past the last global index held
        self.keep = 0  # rows before this global index may be dropped

    def reserve(self, k: int) -> np.ndarray:
        """Room for k new rows; returns the (k, dim) view to fill (global end .. end+k)."""
        n = self.end - self.start
        if n + k > len(self.a):
            lo = max(self.start, min(self.keep, self.end))
            m = self.end - lo
            if m + k > len(self.a):
                new = np.zeros((max(2 * len(self.a), 2 * (m + k)), self.a.shape[1]))
                new[:m] = self.a[lo - self.start : n]
                self.a = new
            else:
                self.a[:m] = self.a[lo - self.start : n].copy()
            self.start = lo
        i = self.end - self.start
        self.end += k
        return self.a[i : i + k]

    def rows(self, a: int, b: int) -> np.ndarray:
        return self.a[a - self.start : b - self.start]

    def windows(self, a: int, k: int, width: int) -> np.ndarray:
        """(k, width, dim) read-only view: window j is rows a+j .. a+j+width-1."""
        i = a - self.start
        s0, s1 = self.a.strides
        return np.ndarray((k, width, self.a.shape[1]), np.float64, self.a, i * s0, (s0, s0, s1))


def _autocorr_normalised(x: np.ndarray) -> np.ndarray:
    """(k, 128) windowed onset frames -> their autocorrelation (lags 0..127) / lag 0.

    Direct correlation instead of librosa's FFT route: same values to ~1e-16 and cheaper
    per frame. Lag 0 is the maximum of an autocorrelation (Cauchy-Schwarz), which is what
    librosa's max-norm divides by; all-zero windows stay zero as in librosa.
    """
    out = np.empty_like(x)
    for j in range(len(x)):
        ac = np.correlate(x[j], x[j], "full")[TEMPO_WIN - 1 :]
        peak = ac[0]
        out[j] = ac / peak if peak >= _TINY else ac
    return out


_DELTA_COEF = np.arange(-_HALF, _HALF + 1) / 60.0  # savgol(window 9, order 1, deriv 1)
_C_MFCC, _C_DELTA, _C_CHROMA, _C_ONSET, _C_TG = 0, 20, 40, 52, 53


@lru_cache(maxsize=1)
def _jit_kernels() -> tuple[Any, Any] | None:
    """numba versions of the per-frame arithmetic (one call per push instead of ~30 numpy
    calls, whose fixed cost dominates at one frame per push), or None without numba.

    Same formulas and order of operations as the numpy path; compiled once and cached on
    disk, so only the very first process pays the compile (a few seconds).
    """
    try:
        import numba
    except ImportError:
        return None
    amin, tiny, n_mels, n_mfcc, n_chroma = AMIN, _TINY, N_MELS, N_MFCC, N_CHROMA
    c_chroma, c_tg, win = _C_CHROMA, _C_TG, TEMPO_WIN

    @numba.njit(cache=True, nogil=True, fastmath=_FASTMATH)
    def frames(spec, mel_idx, mel_w, mel_starts, mel_ends, chroma_t, dct_t, prev, has_prev,
               rows, onset):  # pragma: no cover - compiled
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

    @numba.njit(cache=True, nogil=True, fastmath=_FASTMATH)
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


class StreamingFeatureExtractor:
    """Incremental 181-d features whose frames equal :func:`extract_features`'s.

    ``push(chunk)`` takes any number of samples at ``sr`` and returns the (k, 181) float32
    frames that became final; frame indices run from 0 with no gaps. ``flush()`` ends the
    stream and returns the rest, so the total is round(N * 30 / sr) frames, equal to the
    offline ones. Equality holds from the first frame (``warmup_frames == 0``): every start
    padding of the librosa pipeline is zeros and is reproduced. Frame t is returned once the
    audio up to about frame ``t + latency_frames`` has been pushed.

    Each stage runs once per new frame on bounded buffers: the resampler's FIR window, one
    2048-sample STFT frame, the mel/chroma filterbanks (librosa's own matrices), the onset
    difference to the previous frame, a 9-frame delta and one 128-frame autocorrelation.
    """

    warmup_frames = 0

    def __init__(self, sr: int, *, tempogram: str = "centered", jit: bool | None = None) -> None:
        _check_mode(tempogram)
        if not (isinstance(sr, (int, np.integer)) and sr > 0):
            raise AudioError(None, f"sample rate must be a positive integer, got {sr!r}")
        self.sr = int(sr)
        # jit=None: the numba kernels when numba is there; False: the numpy path
        self._jit = _jit_kernels() if jit is not False else None
        if jit and self._jit is None:
            raise MissingExtraError("numba", "motion", "compiled feature kernels")
        self.tempogram = tempogram
        self._b = _banks()
        self._rfft = _fast_rfft()
        # tempogram frame t covers onset[t - back .. t + ahead]
        if tempogram == "centered":
            self._back, self._ahead = TEMPO_WIN // 2, TEMPO_WIN // 2 - 1
        else:
            self._back, self._ahead = TEMPO_WIN - 1, 0
        self._rs = _stream_resampler(self.sr, jit=self._jit is not None)
        self.reset()

    @property
    def latency_frames(self) -> int:
        """Frames between the newest pushed audio and the newest returned frame.

        After pushing audio for n frames (n * sr / 30 samples), at least frames 0..n-1-latency
        are out: STFT frame t is complete one frame later (its 2048 window reaches 1024
        samples past the frame centre); delta needs 4 more frames; the centred tempogram needs
        63 onset frames ahead, less the onset's own 2-frame delay. The resampler's FIR
        look-ahead and block size cost 1 more (2 at rates such as 22050 Hz whose block is
        512 output samples). Centred: 62-64 frames, causal: 5-7 (plus, once at the start,
        4 frames: frames 0-3 take frame 4's delta, librosa's edge rule).
        """
        p = self._rs.p
        # resampled outputs trail the input by the FIR look-ahead plus one block (< up)
        extra = 0 if p.identity else -(-(p.up + p.pre_remove) // HOP)
        return 1 + max(_HALF, self._ahead - (_ONSET_SHIFT - 1)) + extra

    def reset(self) -> None:
        """Start a new stream (buffers cleared, frame index back to 0)."""
        self._rs.reset()
        self._y = np.zeros(N_FFT // 2)  # center=True zero padding before the signal
        self._y0 = 0  # padded-signal index of _y[0]
        self._n = 0  # STFT frames computed (rows of _F with mfcc and chroma)
        self._nd = 0  # frames with delta
        self._nt = 0  # frames with tempogram
        self._out = 0  # next frame to return
        self._prev_db: np.ndarray | None = None
        self._F = _Ring(FEATURE_DIM)  # staging rows, one per frame, in output layout
        # onset[-back .. 2]: the tempogram's left pad (a ramp from onset[0] == 0, i.e. zeros)
        # then librosa's 3 leading zeros of onset_strength
        self._on = _Ring(1)
        self._on.start = self._on.end = -self._back
        self._on.reserve(self._back + _ONSET_SHIFT)[:] = 0.0
        self._done = False

    # -- stages ---------------------------------------------------------------------------
    def _stft(self, y: np.ndarray) -> None:
        """Take new resampled samples; compute every STFT frame now complete."""
        buf = np.concatenate([self._y, y]) if len(y) else self._y
        k = (self._y0 + len(buf) - N_FFT) // HOP + 1 - self._n
        if k <= 0:
            self._y = buf
            return
        a = self._n * HOP - self._y0
        s = buf.strides[0]
        frames = np.ndarray((k, N_FFT), np.float64, buf, a * s, (HOP * s, s))
        b = self._b
        spec = self._rfft(frames * b.window)  # (k, 1025)
        rows = self._F.reserve(k)
        if self._jit is not None:
            onset = np.empty(k)
            has_prev = self._prev_db is not None
            if not has_prev:
                self._prev_db = np.zeros(N_MELS)
            n_on = self._jit[0](spec, b.mel_idx, b.mel_w, b.mel_starts, b.mel_ends, b.chroma,
                                b.dct, self._prev_db, has_prev, rows, onset)
            self._on.reserve(n_on)[:, 0] = onset[:n_on]
        else:
            self._frames_numpy(spec, rows)
        self._n += k
        keep = self._n * HOP - self._y0
        self._y = buf[keep:]
        self._y0 += keep

    def _frames_numpy(self, spec: np.ndarray, rows: np.ndarray) -> None:
        """(k, 1025) spectra -> mfcc and chroma into rows, onset values appended."""
        b = self._b
        power = np.abs(spec)
        power *= power
        mel = power[:, b.mel_idx]
        mel *= b.mel_w
        db = np.add.reduceat(mel, b.mel_starts, axis=1)  # (k, 128) mel power
        np.maximum(db, AMIN, out=db)
        np.log10(db, out=db)
        db *= 10.0
        np.matmul(db, b.dct, out=rows[:, _C_MFCC:_C_DELTA])
        chroma = power @ b.chroma
        peak = chroma.max(axis=1, keepdims=True)  # chroma >= 0: max == max-abs
        if peak.min() < _TINY:
            peak[peak < _TINY] = 1.0
        np.divide(chroma, peak, out=rows[:, _C_CHROMA:_C_ONSET])
        # onset[d + 2] = mean over mel bands of max(0, db[d] - db[d - 1])
        if self._prev_db is None:
            rise = db[1:] - db[:-1]
        elif len(db) == 1:
            rise = db - self._prev_db
        else:
            rise = db - np.concatenate([self._prev_db[None], db[:-1]])
        np.maximum(rise, 0.0, out=rise)
        self._on.reserve(len(rise))[:, 0] = rise.sum(axis=1) * (1.0 / N_MELS)
        self._prev_db = db[-1].copy()

    def _deltas(self, n_total: int | None) -> None:
        """Delta-MFCC of every frame whose 9-frame window is in; at the end (n_total = T')
        librosa's interp edge rule: the last 4 frames take frame T'-5's value."""
        F = self._F
        if n_total is not None and n_total < DELTA_WIDTH:
            if self._nd == 0 and n_total > 0:
                m = F.rows(0, n_total)
                m[:, _C_DELTA:_C_CHROMA] = _delta_short(m[:, _C_MFCC:_C_DELTA])
                self._nd = n_total
            return
        lo = max(self._nd, _HALF)
        hi = self._n - _HALF if n_total is None else min(self._n, n_total) - _HALF
        if hi > lo:
            win = F.windows(lo - _HALF, hi - lo, DELTA_WIDTH)[:, :, _C_MFCC:_C_DELTA]
            d = _DELTA_COEF @ win  # (k, 20)
            F.rows(lo, hi)[:, _C_DELTA:_C_CHROMA] = d
            if self._nd == 0:  # frames 0..3 take frame 4's slope (interp edge rule)
                F.rows(0, _HALF)[:, _C_DELTA:_C_CHROMA] = d[0]
            self._nd = hi
        if n_total is not None and self._nd < n_total:
            F.rows(self._nd, n_total)[:, _C_DELTA:_C_CHROMA] = F.rows(self._nd - 1, self._nd)[:, _C_DELTA:_C_CHROMA]
            self._nd = n_total

    def _tempogram(self, n_total: int | None) -> None:
        """Tempogram of every frame whose onset window is in (ramp-padded at the end)."""
        on = self._on
        if n_total is None:
            hi = min(on.end - self._ahead, self._n)
        else:
            hi = n_total
            # the offline envelope stops at T'; librosa pads it with a ramp down to 0
            on.end = min(on.end, n_total)
            last = on.rows(n_total - 1, n_total)[0, 0] if n_total > 0 else 0.0
            k = n_total + self._ahead - on.end
            if k > 0:
                on.reserve(k)[:, 0] = last * (1.0 - np.arange(1, k + 1) / (TEMPO_WIN // 2))
        lo = self._nt
        if hi <= lo:
            return
        if self._jit is not None:
            self._jit[1](on.a[:, 0], lo - self._back - on.start, hi - lo, self._b.tempo_window,
                         self._F.rows(lo, hi))
        else:
            x = on.windows(lo - self._back, hi - lo, TEMPO_WIN)[:, :, 0] * self._b.tempo_window
            self._F.rows(lo, hi)[:, _C_TG:] = _autocorr_normalised(x)
        self._nt = hi

    def _emit(self, limit: int | None) -> np.ndarray:
        hi = min(self._n, self._nd, self._nt)
        if limit is not None:
            hi = min(hi, limit)
        lo = self._out
        if hi <= lo:
            return np.zeros((0, FEATURE_DIM), np.float32)
        rows = self._F.rows(lo, hi)
        rows[:, _C_ONSET] = self._on.rows(lo, hi)[:, 0]
        out = rows.astype(np.float32)
        self._out = hi
        self._F.keep = hi - _HALF  # delta still reads 4 frames back
        self._on.keep = self._nt - self._back
        return out

    # -- public ---------------------------------------------------------------------------
    def push(self, chunk: np.ndarray) -> np.ndarray:
        """(n,) samples at ``sr`` -> (k, 181) float32 frames that became final."""
        if self._done:
            raise RuntimeError("push() after flush(); call reset() to start a new stream")
        x = np.asarray(chunk, dtype=np.float64)
        if x.ndim != 1:
            if x.size != max(x.shape, default=0):  # (C, n) with C > 1: not one stream
                raise AudioError(None, f"push() takes one stream of shape (n,), got {x.shape}")
            x = x.reshape(-1)
        if not math.isfinite(x.sum()) and not np.isfinite(x).all():  # the sum is the cheap test
            raise AudioError(None, f"chunk starting at sample {self._rs.n_in} contains NaN or Inf")
        self._stft(self._rs.push(x))
        self._deltas(None)
        self._tempogram(None)
        return self._emit(None)

    def flush(self) -> np.ndarray:
        """End the stream: the remaining frames, reproducing librosa's end padding."""
        if self._done:
            return np.zeros((0, FEATURE_DIM), np.float32)
        self._done = True
        n_target = num_frames(self._rs.n_in, self.sr)
        self._stft(self._rs.push(np.zeros(0), final=True))
        m = self._rs.n_in if self._rs.p.identity else self._rs.m  # resampled length
        n_total = 1 + m // HOP  # librosa's frame count T' before trimming to T
        self._stft(np.zeros(N_FFT // 2))  # center=True zero padding after the signal
        assert self._n == n_total, (self._n, n_total)
        self._deltas(n_total)
        self._tempogram(n_total)
        return self._emit(n_target)



# ----------------------------------------------------------------------------- WAV files
_PCM, _FLOAT, _EXTENSIBLE = 1, 3, 0xFFFE
#: largest |sample| accepted from a float WAV (+12 dBFS). Float masters may carry headroom
#: over full scale, and those samples are kept unscaled and unclipped; a peak beyond this is
#: a file written in PCM units (+-32768) or garbage, which no scaling could recover reliably.
FLOAT_WAV_MAX_PEAK = 4.0


def load_wav(
    path: str | PathLike[str], expect_channels: int | None = None, expect_sr: int | None = None
) -> tuple[np.ndarray, int]:
    """Read a RIFF/WAVE file -> (wave (C, N) float32, sr).

    PCM files decode to [-1, 1]. Float files are returned as stored: samples within
    ``+-FLOAT_WAV_MAX_PEAK`` are kept (headroom above 0 dBFS is legal in float audio),
    while a NaN/Inf sample or a peak beyond that raises AudioError naming the file, the
    channel and the first bad sample.

    Raises AudioError naming the file for a missing, truncated or corrupt file, an
    unsupported sample format, or a rate/channel count other than the expected one
    (``expect_channels=2`` is how callers say "agent and user streams").
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise AudioError(p, "file not found") from None
    except IsADirectoryError:
        raise AudioError(p, "is a directory, not a WAV file") from None
    except OSError as exc:
        raise AudioError(p, f"cannot read: {exc.strerror or exc}") from None
    if len(raw) < 12 or raw[:4] != b"RIFF" or raw[8:12] != b"WAVE":
        raise AudioError(p, "not a RIFF/WAVE file (missing 'RIFF....WAVE' header)")
    fmt = None
    data: bytes | None = None
    pos = 12
    while pos + 8 <= len(raw):
        cid, size = raw[pos : pos + 4], struct.unpack("<I", raw[pos + 4 : pos + 8])[0]
        body = pos + 8
        if cid == b"data":
            if size in (0, 0xFFFFFFFF):  # streaming writers leave the size open
                size = len(raw) - body
            if body + size > len(raw):
                raise AudioError(p, f"truncated: the data chunk declares {size} bytes but only "
                                    f"{len(raw) - body} are present")
            data = raw[body : body + size]
        elif cid == b"fmt ":
            if size < 16 or body + size > len(raw):
                raise AudioError(p, "corrupt or truncated 'fmt ' chunk")
            tag, ch, rate, _, align, bits = struct.unpack("<HHIIHH", raw[body : body + 16])
            if tag == _EXTENSIBLE and size >= 26:
                tag = struct.unpack("<H", raw[body + 24 : body + 26])[0]
            fmt = (tag, ch, rate, align, bits)
        pos = body + size + (size & 1)  # chunks are word aligned
    if fmt is None:
        raise AudioError(p, "no 'fmt ' chunk (corrupt or truncated header)")
    if data is None:
        raise AudioError(p, "no 'data' chunk (corrupt or truncated file)")
    tag, ch, rate, align, bits = fmt
    if ch < 1 or rate < 1 or bits < 8 or align != ch * (bits // 8):
        raise AudioError(p, f"corrupt 'fmt ' chunk: channels={ch}, rate={rate}, "
                            f"block_align={align}, bits={bits}")
    if len(data) % align:
        raise AudioError(p, f"truncated: {len(data)} data bytes is not a whole number of "
                            f"{align}-byte frames")
    wave = _decode(p, data, tag, bits).reshape(-1, ch).T
    if tag == _FLOAT:
        _check_float_wave(p, wave, rate)
    if expect_sr is not None and rate != expect_sr:
        raise AudioError(p, f"sample rate is {rate} Hz, expected {expect_sr} Hz")
    if expect_channels is not None and ch != expect_channels:
        what = "mono" if ch == 1 else f"{ch} channels"
        raise AudioError(p, f"{what} where {expect_channels} channels are expected"
                            + (" (one per stream: agent, user)" if expect_channels == 2 else ""))
    return np.ascontiguousarray(wave, dtype=np.float32), int(rate)


def _check_float_wave(p: Path, wave: np.ndarray, rate: int) -> None:
    """Refuse NaN/Inf and peaks over FLOAT_WAV_MAX_PEAK in a decoded ``(C, N)`` float wave."""
    finite = np.isfinite(wave)
    if not finite.all():
        c, i = (int(v) for v in np.argwhere(~finite)[0])
        raise AudioError(p, f"float samples contain NaN/Inf: channel {c}, sample {i} ({i / rate:.3f} s) is "
                            f"{wave[c, i]}; {int((~finite).sum())} non-finite sample(s) in all")
    peak = float(np.abs(wave).max()) if wave.size else 0.0
    if peak > FLOAT_WAV_MAX_PEAK:
        c, i = (int(v) for v in np.argwhere(np.abs(wave) > FLOAT_WAV_MAX_PEAK)[0])
        raise AudioError(p, f"float samples reach {peak:.4g}, far outside [-1, 1] (limit +-{FLOAT_WAV_MAX_PEAK:g}); "
                            f"first at channel {c}, sample {i} ({i / rate:.3f} s). Was it written in PCM units? "
                            "Rescale it to [-1, 1]")


def _decode(p: Path, data: bytes, tag: int, bits: int) -> np.ndarray:
    if tag == _PCM and bits == 8:
        return (np.frombuffer(data, np.uint8).astype(np.float32) - 128.0) / 128.0
    if tag == _PCM and bits == 16:
        return np.frombuffer(data, "<i2").astype(np.float32) / 32768.0
    if tag == _PCM and bits == 24:
        b = np.frombuffer(data, np.uint8).reshape(-1, 3).astype(np.int32)
        v = b[:, 0] | (b[:, 1] << 8) | (b[:, 2] << 16)
        v = np.where(v >= 1 << 23, v - (1 << 24), v)
        return v.astype(np.float32) / float(1 << 23)
    if tag == _PCM and bits == 32:
        return (np.frombuffer(data, "<i4").astype(np.float64) / 2147483648.0).astype(np.float32)
    if tag == _FLOAT and bits in (32, 64):
        # kept in the file's precision until checked: float64 beyond float32's range would
        # turn into inf and be misreported as non-finite
        return np.frombuffer(data, "<f4").astype(np.float32) if bits == 32 else np.frombuffer(data, "<f8").copy()
    raise AudioError(p, f"unsupported sample format (format tag {tag}, {bits} bits)")


def write_wav(path: str | PathLike[str], wave: np.ndarray, sr: int) -> Path:
    """Write (N,) or (C, N) float audio as 16-bit PCM WAV, clipping to [-1, 1]."""
    w = np.atleast_2d(np.asarray(wave, dtype=np.float64))
    if not np.all(np.isfinite(w)):
        raise AudioError(path, "refusing to write NaN/Inf samples")
    pcm = np.round(np.clip(w.T, -1.0, 1.0) * 32767.0).astype("<i2").tobytes()
    ch = w.shape[0]
    header = b"RIFF" + struct.pack("<I", 36 + len(pcm)) + b"WAVE"
    header += b"fmt " + struct.pack("<IHHIIHH", 16, _PCM, ch, int(sr), int(sr) * ch * 2, ch * 2, 16)
    header += b"data" + struct.pack("<I", len(pcm))
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(header + pcm)
    return out
