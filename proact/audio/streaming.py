"""Incremental 181-d audio features whose frames equal the offline ones.

:class:`StreamingFeatureExtractor` computes the quantities of
:func:`proact.audio.offline.extract_features` incrementally (each resampled sample, STFT
frame, mel/chroma/onset value and tempogram window once) on bounded rolling buffers, so the
cost per frame is O(1). Its frames equal the offline ones from the very first frame (every
start padding of the librosa pipeline is reproduced: warm-up 0 frames) and ``flush()``
reproduces the end padding, so push(all) + flush() gives ``extract_features``'s T frames
(max abs difference ~1e-13). The price is a fixed latency (``latency_frames``): the
centred 128-frame tempogram window needs 63 onset frames of look-ahead, 62-63 frames
(~2.1 s) in all. ``tempogram="causal"`` (the window ends at the current frame) cuts it to
5-7 frames (~0.2 s, set by delta's window and the STFT's half window) and is the default
(``proact.core.constants.DEFAULT_TEMPOGRAM``). The chosen mode must be the same for the
training data and at runtime: corpora and checkpoints record :attr:`features` and the
runtime compares them (``proact.core.export.check_features``).
"""

from __future__ import annotations

import math

import numpy as np

from proact.audio.kernels import DELTA_COEF, autocorr_normalised, banks, delta_short, fast_rfft, jit_kernels
from proact.audio.layout import (
    AMIN,
    C_CHROMA,
    C_DELTA,
    C_MFCC,
    C_ONSET,
    C_TG,
    DELTA_HALF,
    DELTA_WIDTH,
    FEATURE_DIM,
    HOP,
    N_FFT,
    N_MELS,
    ONSET_SHIFT,
    TEMPO_WIN,
    TINY,
    check_mode,
    feature_config,
    num_frames,
    tempogram_span,
)
from proact.audio.resample import stream_resampler
from proact.core.constants import DEFAULT_TEMPOGRAM
from proact.errors import AudioError, MissingExtraError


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

    def __init__(self, sr: int, *, tempogram: str = DEFAULT_TEMPOGRAM, jit: bool | None = None) -> None:
        check_mode(tempogram)
        if not (isinstance(sr, (int, np.integer)) and sr > 0):
            raise AudioError(None, f"sample rate must be a positive integer, got {sr!r}")
        self.sr = int(sr)
        # jit=None: the numba kernels when numba is there; False: the numpy path
        self._jit = jit_kernels() if jit is not False else None
        if jit and self._jit is None:
            raise MissingExtraError("numba", "motion", "compiled feature kernels")
        self.tempogram = tempogram
        self._b = banks()
        self._rfft = fast_rfft()
        # tempogram frame t covers onset[t - back .. t + ahead]
        self._back, self._ahead = tempogram_span(tempogram)
        self._rs = stream_resampler(self.sr, jit=self._jit is not None)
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
        return 1 + max(DELTA_HALF, self._ahead - (ONSET_SHIFT - 1)) + extra

    @property
    def features(self) -> dict[str, object]:
        """The recorded feature configuration (:func:`proact.audio.layout.feature_config`)."""
        return feature_config(self.tempogram)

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
        self._on.reserve(self._back + ONSET_SHIFT)[:] = 0.0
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
            n_on = self._jit[0](
                spec,
                b.mel_idx,
                b.mel_w,
                b.mel_starts,
                b.mel_ends,
                b.chroma,
                b.dct,
                self._prev_db,
                has_prev,
                rows,
                onset,
            )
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
        np.matmul(db, b.dct, out=rows[:, C_MFCC:C_DELTA])
        chroma = power @ b.chroma
        peak = chroma.max(axis=1, keepdims=True)  # chroma >= 0: max == max-abs
        if peak.min() < TINY:
            peak[peak < TINY] = 1.0
        np.divide(chroma, peak, out=rows[:, C_CHROMA:C_ONSET])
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
                m[:, C_DELTA:C_CHROMA] = delta_short(m[:, C_MFCC:C_DELTA])
                self._nd = n_total
            return
        lo = max(self._nd, DELTA_HALF)
        hi = self._n - DELTA_HALF if n_total is None else min(self._n, n_total) - DELTA_HALF
        if hi > lo:
            win = F.windows(lo - DELTA_HALF, hi - lo, DELTA_WIDTH)[:, :, C_MFCC:C_DELTA]
            d = DELTA_COEF @ win  # (k, 20)
            F.rows(lo, hi)[:, C_DELTA:C_CHROMA] = d
            if self._nd == 0:  # frames 0..3 take frame 4's slope (interp edge rule)
                F.rows(0, DELTA_HALF)[:, C_DELTA:C_CHROMA] = d[0]
            self._nd = hi
        if n_total is not None and self._nd < n_total:
            F.rows(self._nd, n_total)[:, C_DELTA:C_CHROMA] = F.rows(self._nd - 1, self._nd)[
                :, C_DELTA:C_CHROMA
            ]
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
            self._jit[1](
                on.a[:, 0], lo - self._back - on.start, hi - lo, self._b.tempo_window, self._F.rows(lo, hi)
            )
        else:
            x = on.windows(lo - self._back, hi - lo, TEMPO_WIN)[:, :, 0] * self._b.tempo_window
            self._F.rows(lo, hi)[:, C_TG:] = autocorr_normalised(x)
        self._nt = hi

    def _emit(self, limit: int | None) -> np.ndarray:
        hi = min(self._n, self._nd, self._nt)
        if limit is not None:
            hi = min(hi, limit)
        lo = self._out
        if hi <= lo:
            return np.zeros((0, FEATURE_DIM), np.float32)
        rows = self._F.rows(lo, hi)
        rows[:, C_ONSET] = self._on.rows(lo, hi)[:, 0]
        out = rows.astype(np.float32)
        self._out = hi
        self._F.keep = hi - DELTA_HALF  # delta still reads 4 frames back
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
