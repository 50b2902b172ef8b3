"""RIFF/WAVE files: a checked reader for PCM and float audio, and a 16-bit PCM writer."""

from __future__ import annotations

import struct
from os import PathLike
from pathlib import Path

import numpy as np

from proact.errors import AudioError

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
