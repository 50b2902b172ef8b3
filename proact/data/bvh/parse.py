"""Reading BVH text and files into :class:`proact.data.bvh.clip.BVHMotion`.

One frame per line; ``Frames:`` and ``Frame Time:`` tolerate blanks around the colon. A file
with ``Frames: 0`` parses (its hierarchy is useful on its own); a hierarchy-only file (no
MOTION section) is read with :func:`read_bvh_hierarchy`. Every problem raises
:class:`proact.errors.BVHError` naming the file and, for text problems, the line.
"""

from __future__ import annotations

import math
import re
from os import PathLike
from pathlib import Path

import numpy as np

from proact.data.bvh.clip import MAX_FRAME_TIME, MAX_FRAMES, BVHMotion
from proact.errors import BVHError
from proact.motion.bvh_hierarchy import scan_hierarchy
from proact.motion.skeleton import Skeleton

# the two MOTION header lines: label -> (pattern, placeholder in messages, type, its name,
# what the value must be); tolerant of missing/extra blanks around the colon, as written by
# various exporters
_HEADERS: dict[str, tuple[re.Pattern[str], str, type, str, str]] = {
    "Frames": (re.compile(r"^\s*Frames\s*:\s*(\S+)\s*$"), "count", int, "frame count", "an integer"),
    "Frame Time": (
        re.compile(r"^\s*Frame\s+Time\s*:\s*(\S+)\s*$"),
        "seconds",
        float,
        "frame time",
        "a number",
    ),
}


def _next_nonblank(lines: list[str], start: int) -> int:
    """Index of the first non-blank line at or after ``start`` (``len(lines)`` if none)."""
    while start < len(lines) and not lines[start].strip():
        start += 1
    return start


def _motion_header(p: str | None, lines: list[str], start: int, label: str) -> tuple[int, str, float]:
    """The next non-blank line must be ``<label>: <value>`` (a key of ``_HEADERS``): returns
    its index, the value's text and the value (int or float); BVHError naming file and line
    otherwise. Range checks are the caller's."""
    pattern, placeholder, kind, name, must_be = _HEADERS[label]
    i = _next_nonblank(lines, start)
    if i >= len(lines):
        raise BVHError(p, f"line {len(lines)}: MOTION section has no '{label}:' line")
    m = pattern.match(lines[i])
    if m is None:
        raise BVHError(
            p, f"line {i + 1}: expected '{label}: <{placeholder}>', found {lines[i].strip()[:60]!r}"
        )
    try:
        return i, m.group(1), kind(m.group(1))
    except ValueError:
        raise BVHError(p, f"line {i + 1}: {name} {m.group(1)!r} is not {must_be}") from None


def parse_hierarchy(text: str, path: str | PathLike[str] | None = None) -> tuple[Skeleton, list[list[str]]]:
    """Parse just the HIERARCHY of a BVH text: ``(skeleton, channels per joint)``."""
    h = scan_hierarchy(text.splitlines(), None if path is None else str(path))
    return Skeleton.from_bvh_hierarchy(h), h.channels


def parse_bvh(text: str, path: str | PathLike[str] | None = None) -> BVHMotion:
    """Parse a whole BVH text; ``path`` only names the source in errors."""
    p = None if path is None else str(path)
    lines = text.splitlines()
    h = scan_hierarchy(lines, p)
    skel, channels = Skeleton.from_bvh_hierarchy(h), h.channels
    if h.motion_line is None:
        raise BVHError(
            p,
            f"line {len(lines)}: missing MOTION section after the hierarchy "
            "(a hierarchy-only file is read with read_bvh_hierarchy)",
        )
    n_ch = sum(len(c) for c in channels)
    if n_ch == 0:
        raise BVHError(p, "the hierarchy declares no channels")
    i = h.motion_line
    if len(lines[i].split()) != 1:
        raise BVHError(p, f"line {i + 1}: unexpected text after MOTION")

    i, _, n_frames = _motion_header(p, lines, i + 1, "Frames")
    if n_frames < 0:
        raise BVHError(p, f"line {i + 1}: negative frame count {n_frames}")
    if n_frames > MAX_FRAMES:
        raise BVHError(p, f"line {i + 1}: Frames: {n_frames} is over the limit of {MAX_FRAMES} frames")
    i, seconds, frame_time = _motion_header(p, lines, i + 1, "Frame Time")
    if not (math.isfinite(frame_time) and frame_time > 0):
        raise BVHError(p, f"line {i + 1}: frame time must be a positive number, got {seconds!r}")
    if frame_time > MAX_FRAME_TIME:
        raise BVHError(
            p,
            f"line {i + 1}: frame time {seconds} s is over {MAX_FRAME_TIME} s per frame "
            f"({1.0 / frame_time:.3g} fps); 'Frame Time' is seconds per frame, e.g. 0.033333 for 30 fps",
        )

    rows: list[np.ndarray] = []
    i += 1
    while len(rows) < n_frames:
        i = _next_nonblank(lines, i)
        if i >= len(lines):
            raise BVHError(
                p,
                f"line {len(lines)}: truncated frame data: 'Frames: {n_frames}' but only {len(rows)} frame line(s)",
            )
        vals = lines[i].split()
        if len(vals) != n_ch:
            raise BVHError(
                p,
                f"line {i + 1}: frame {len(rows)} has {len(vals)} values but the hierarchy has {n_ch} channels",
            )
        try:
            row = np.array([float(v) for v in vals], dtype=np.float64)
        except ValueError:
            bad = next(v for v in vals if not _is_float(v))
            raise BVHError(p, f"line {i + 1}: frame {len(rows)} has a bad number {bad[:40]!r}") from None
        if not np.isfinite(row).all():
            k = int(np.flatnonzero(~np.isfinite(row))[0])
            raise BVHError(p, f"line {i + 1}: frame {len(rows)} value {k} is not finite ({vals[k]!r})")
        rows.append(row)
        i += 1
    i = _next_nonblank(lines, i)
    if i < len(lines):
        raise BVHError(p, f"line {i + 1}: data after the {n_frames} declared frames (frame count mismatch)")
    frames = np.stack(rows) if rows else np.zeros((0, n_ch))
    return BVHMotion(skel, channels, frame_time, frames, p)


def _is_float(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def _read_text(path: str | PathLike[str]) -> tuple[Path, str]:
    p = Path(path)
    if not p.exists():
        raise BVHError(p, "file does not exist")
    if not p.is_file():
        raise BVHError(p, "not a regular file")
    try:
        text = p.read_text(encoding="utf-8-sig")  # -sig: tolerate a byte-order mark
    except UnicodeDecodeError as exc:
        raise BVHError(p, f"not a text BVH file (byte {exc.start} is not UTF-8)") from None
    except OSError as exc:
        raise BVHError(p, f"cannot read: {exc.strerror or exc}") from None
    return p, text


def read_bvh(path: str | PathLike[str]) -> BVHMotion:
    """Read a BVH file; any problem raises :class:`BVHError` naming the file.

    ``Frames: 0`` files load; consumers that need motion call :meth:`BVHMotion.require_frames`.
    """
    p, text = _read_text(path)
    return parse_bvh(text, p)


def read_bvh_hierarchy(path: str | PathLike[str]) -> tuple[Skeleton, list[list[str]]]:
    """The HIERARCHY of a BVH file, with or without a MOTION section: ``(skeleton, channels)``.

    For skeleton-only files such as the authors' ``hierarchy_g1.bvh``; errors name the file.
    """
    p, text = _read_text(path)
    h = scan_hierarchy(text.splitlines(), str(p))
    return Skeleton.from_bvh_hierarchy(h), h.channels


__all__ = [
    "parse_bvh",
    "parse_hierarchy",
    "read_bvh",
    "read_bvh_hierarchy",
]
