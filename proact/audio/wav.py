"""RIFF/WAVE files through libsndfile (``soundfile``): a checked reader for PCM and float
audio, and a 16-bit PCM writer. Every refusal is an :class:`~proact.errors.AudioError`
naming the file."""

from __future__ import annotations

import re
from os import PathLike
from pathlib import Path

import numpy as np
import soundfile as sf

from proact.errors import AudioError

_WAV_FORMATS = ("WAV", "WAVEX", "RF64")
_FLOAT_SUBTYPES = ("FLOAT", "DOUBLE")
#: libsndfile's header log line for the data chunk when the file holds less than it declares
_DATA_SIZE = re.compile(r"^data\s*:\s*(\d+)\s*\(should be (\d+)\)", re.M)
#: largest |sample| accepted from a float WAV (+12 dBFS). Float masters may carry headroom
#: over full scale, and those samples are kept unscaled and unclipped; a peak beyond this is
#: a file written in PCM units (+-32768) or garbage, which no scaling could recover reliably.
FLOAT_WAV_MAX_PEAK = 4.0


def load_wav(
    path: str | PathLike[str], expect_channels: int | None = None, expect_sr: int | None = None
) -> tuple[np.ndarray, int]:
    """Read a RIFF/WAVE file with libsndfile (``soundfile``) -> (wave (C, N) float32, sr).

    PCM files decode to [-1, 1] (a b-bit sample ``v`` is ``v / 2^(b-1)``; unsigned 8-bit is
    ``(v - 128) / 128``). Float files are returned as stored: samples within
    ``+-FLOAT_WAV_MAX_PEAK`` are kept (headroom above 0 dBFS is legal in float audio),
    while a NaN/Inf sample or a peak beyond that raises AudioError naming the file, the
    channel and the first bad sample.

    Raises AudioError naming the file for a missing, truncated or corrupt file, a file that
    is not WAV, or a rate/channel count other than the expected one (``expect_channels=2`` is
    how callers say "agent and user streams").
    """
    p = Path(path)
    if not p.exists():
        raise AudioError(p, "file not found")
    if p.is_dir():
        raise AudioError(p, "is a directory, not a WAV file")
    try:
        with sf.SoundFile(p) as f:
            if f.format not in _WAV_FORMATS:
                raise AudioError(p, f"not a RIFF/WAVE file (libsndfile reads it as {f.format})")
            is_float = f.subtype in _FLOAT_SUBTYPES
            # float files stay in their own precision until checked: float64 beyond float32's
            # range would turn into inf and be misreported as non-finite
            data = f.read(dtype="float64" if is_float else "float32", always_2d=True)
            rate, ch, log = int(f.samplerate), int(f.channels), f.extra_info
    except sf.LibsndfileError as exc:
        raise AudioError(p, _libsndfile_reason(exc)) from None
    except OSError as exc:
        raise AudioError(p, f"cannot read: {exc.strerror or exc}") from None
    _check_complete(p, log)
    wave = data.T
    if is_float:
        _check_float_wave(p, wave, rate)
    if expect_sr is not None and rate != expect_sr:
        raise AudioError(p, f"sample rate is {rate} Hz, expected {expect_sr} Hz")
    if expect_channels is not None and ch != expect_channels:
        what = "mono" if ch == 1 else f"{ch} channels"
        raise AudioError(
            p,
            f"{what} where {expect_channels} channels are expected"
            + (" (one per stream: agent, user)" if expect_channels == 2 else ""),
        )
    return np.ascontiguousarray(wave, dtype=np.float32), rate


def _libsndfile_reason(exc: Exception) -> str:
    """libsndfile's refusal in this module's words (the file is named by AudioError)."""
    msg = str(getattr(exc, "error_string", "") or exc)
    if "Format not recognised" in msg or "unknown format" in msg.lower():
        return "not a RIFF/WAVE file (missing 'RIFF....WAVE' header)"
    if "data' chunk" in msg or "No 'data' chunk" in msg:
        return "no 'data' chunk (corrupt or truncated file)"
    return f"corrupt or unsupported WAV: {msg}"


def _check_complete(p: Path, log: str) -> None:
    """libsndfile reads a truncated file without complaint, up to its last whole frame; its
    header log says so ("data : <declared> (should be <present>)"), and that is refused.
    A streaming writer's open size (0 or 0xFFFFFFFF) is not a truncation."""
    m = _DATA_SIZE.search(log)
    if m is None:
        return
    declared, present = int(m.group(1)), int(m.group(2))
    if declared > present and declared not in (0, 0xFFFFFFFF):
        raise AudioError(
            p, f"truncated: the data chunk declares {declared} bytes but only {present} are present"
        )


def _check_float_wave(p: Path, wave: np.ndarray, rate: int) -> None:
    """Refuse NaN/Inf and peaks over FLOAT_WAV_MAX_PEAK in a decoded ``(C, N)`` float wave."""
    finite = np.isfinite(wave)
    if not finite.all():
        c, i = (int(v) for v in np.argwhere(~finite)[0])
        raise AudioError(
            p,
            f"float samples contain NaN/Inf: channel {c}, sample {i} ({i / rate:.3f} s) is "
            f"{wave[c, i]}; {int((~finite).sum())} non-finite sample(s) in all",
        )
    peak = float(np.abs(wave).max()) if wave.size else 0.0
    if peak > FLOAT_WAV_MAX_PEAK:
        c, i = (int(v) for v in np.argwhere(np.abs(wave) > FLOAT_WAV_MAX_PEAK)[0])
        raise AudioError(
            p,
            f"float samples reach {peak:.4g}, far outside [-1, 1] (limit +-{FLOAT_WAV_MAX_PEAK:g}); "
            f"first at channel {c}, sample {i} ({i / rate:.3f} s). Was it written in PCM units? "
            "Rescale it to [-1, 1]",
        )


def write_wav(path: str | PathLike[str], wave: np.ndarray, sr: int) -> Path:
    """Write (N,) or (C, N) float audio as 16-bit PCM WAV (libsndfile), clipping to [-1, 1]."""
    w = np.atleast_2d(np.asarray(wave, dtype=np.float64))
    if not np.all(np.isfinite(w)):
        raise AudioError(path, "refusing to write NaN/Inf samples")
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    sf.write(out, np.clip(w.T, -1.0, 1.0), int(sr), subtype="PCM_16", format="WAV")
    return out
