"""Resampling any rate to the feature rate (15360 Hz), whole-file and chunk by chunk.

:func:`resample` is scipy's ``resample_poly`` (Kaiser FIR). :func:`stream_resampler` gives
an object whose ``push(chunk)`` returns exactly the samples ``resample_poly`` of the whole
signal would have at those positions, as soon as their FIR support is in: a dense block
matrix (one BLAS matmul per push) where it is compact, else a polyphase loop (numba when
available, scipy's ``upfirdn`` otherwise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from proact._lazy import require
from proact.audio.layout import FASTMATH, SR, check_wave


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
    x = check_wave(wave, sr)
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

    @numba.njit(cache=True, nogil=True, fastmath=FASTMATH)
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


def stream_resampler(sr: int, jit: bool = True) -> _StreamResampler | _BlockResampler:
    if _poly(sr).identity or _block_matrix(sr) is None:
        return _StreamResampler(sr, jit=jit)
    return _BlockResampler(sr)
