"""BVH motion files: reader, writer, resampling, unit/up-axis conversion, MotionFormat bridge.

Supported: one ROOT, any number of JOINTs, End Sites (named ``End Site LeftToe_End`` too, as
some exporters write them; the name is not kept), 0-6 channels per joint in any order
(``Xposition Yposition Zposition`` and ``Xrotation Yrotation Zrotation``, in any letter case:
``ZPosition`` and ``xrotation`` are read as ``Zposition`` and ``Xrotation``; angles in
degrees), one frame per line. Rotation channels compose intrinsically in channel order:
``Zrotation Xrotation Yrotation`` is ``R = Rz @ Rx @ Ry``.

Limits, checked before anything is allocated: a frame time in ``(0, MAX_FRAME_TIME]`` seconds
and at most ``MAX_FRAMES`` frames, declared or produced by :func:`resample`. A file with
``Frames: 0`` parses (its hierarchy is useful on its own), but every step that needs motion
(:func:`resample`, :func:`bvh_to_vectors`, retargeting, rendering) refuses it through
:meth:`BVHMotion.require_frames`. A hierarchy-only file (no MOTION section) is read with
:func:`read_bvh_hierarchy`.

Translation channels *replace* the corresponding OFFSET component of their joint (the
common reading in motion-capture tools); a ROOT without translation channels stays at its
OFFSET.

Every problem with a file raises :class:`proact.errors.BVHError` naming the file and, for
text problems, the line. Frames are kept in file units (usually centimetres and degrees);
:func:`bvh_to_vectors` converts to the metres/radians exp-map vectors of
:class:`proact.motion.representation.MotionFormat`.
"""

from __future__ import annotations

import logging
import math
import re
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path

import numpy as np

from proact.errors import BVHError, MotionError
from proact.motion.representation import (
    MotionFormat,
    check_finite_array,
    check_rotmats,
    euler_to_rotmat,
    quat_slerp,
    quat_to_rotmat,
    rotmat_to_euler,
    rotmat_to_expmap,
    rotmat_to_quat,
    unwrap_expmap,
)
from proact.motion.skeleton import Skeleton

log = logging.getLogger(__name__)

POSITION_CHANNELS = ("Xposition", "Yposition", "Zposition")
ROTATION_CHANNELS = ("Xrotation", "Yrotation", "Zrotation")
_AXIS = {"X": 0, "Y": 1, "Z": 2}
# exporters differ in case (``ZPosition``, ``xrotation``); channels are stored canonically
_CANONICAL_CHANNEL = {c.lower(): c for c in POSITION_CHANNELS + ROTATION_CHANNELS}
#: longest accepted frame time (s): 1 fps is already far below any capture rate, and a
#: larger value (a typo, or seconds and frames swapped) would resample into huge arrays
MAX_FRAME_TIME = 1.0
#: most frames a file may declare or a resample may produce: 9.2 h at 30 fps, 2.3 h at
#: 120 fps. Decoding is ~J*100 bytes a frame (local rotations in float64), so this caps one
#: clip near 5 GB for a 60-joint skeleton instead of letting a bad header exhaust memory.
MAX_FRAMES = 1_000_000
_MAX_CHANNELS = 6
DEFAULT_ROOT_CHANNELS = ["Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"]
DEFAULT_JOINT_CHANNELS = ["Zrotation", "Xrotation", "Yrotation"]
# a frame time within this relative distance of 1/integer fps is treated as exact, e.g.
# SeG's "0.016667" is 60 fps; otherwise 60 -> 30 would interpolate every frame
_FPS_SNAP = 1e-3
# tolerant of missing/extra blanks around the colon, as written by various exporters
_FRAMES_RE = re.compile(r"^\s*Frames\s*:\s*(\S+)\s*$")
_FRAME_TIME_RE = re.compile(r"^\s*Frame\s+Time\s*:\s*(\S+)\s*$")


@dataclass
class BVHMotion:
    """A parsed BVH file.

    Attributes:
        skeleton: hierarchy with OFFSETs and End Sites in file units.
        channels: per joint, its channel names in file order.
        frame_time: seconds per frame.
        frames: ``(T, C)`` channel values in file units, C = total channel count.
        path: the file it came from (for error messages), if any.
    """

    skeleton: Skeleton
    channels: list[list[str]]
    frame_time: float
    frames: np.ndarray
    path: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        self.frames = np.asarray(self.frames, dtype=np.float64)
        if len(self.channels) != self.skeleton.num_joints:
            raise BVHError(self.path, f"{len(self.channels)} channel lists for {self.skeleton.num_joints} joints")
        c = sum(len(ch) for ch in self.channels)
        if self.frames.ndim != 2 or self.frames.shape[1] != c:
            raise BVHError(self.path, f"frames must be (T, {c}), got {self.frames.shape}")
        if not (math.isfinite(self.frame_time) and 0 < self.frame_time <= MAX_FRAME_TIME):
            raise BVHError(self.path, f"frame time must be in (0, {MAX_FRAME_TIME}] s, got {self.frame_time}")
        if self.frames.shape[0] > MAX_FRAMES:
            raise BVHError(self.path, f"{self.frames.shape[0]} frames is over the limit of {MAX_FRAMES}")

    # ---- basic properties -------------------------------------------------------------
    @property
    def num_frames(self) -> int:
        return int(self.frames.shape[0])

    @property
    def num_channels(self) -> int:
        return int(self.frames.shape[1])

    @property
    def fps(self) -> float:
        """Frames per second, snapped to an integer when the frame time is a rounded 1/n."""
        fps = 1.0 / self.frame_time
        r = round(fps)
        return float(r) if r > 0 and abs(fps - r) <= _FPS_SNAP * r else fps

    @property
    def duration(self) -> float:
        return max(self.num_frames - 1, 0) / self.fps

    def require_frames(self, what: str = "this step", minimum: int = 1) -> BVHMotion:
        """Return ``self`` if it has at least ``minimum`` frames, else raise :class:`BVHError`.

        Every consumer that needs motion (retargeting, rendering, conversion) calls this, so a
        ``Frames: 0`` file fails with the file named instead of producing an empty result or
        an ``IndexError`` later. ``what`` names the consumer in the message.
        """
        if self.num_frames < minimum:
            raise BVHError(self.path, f"{what} needs at least {minimum} frame(s) of motion, but the file has "
                                      f"{self.num_frames} (Frames: {self.num_frames})")
        return self

    def check_finite(self) -> BVHMotion:
        """Return ``self`` if every frame value is finite, else raise :class:`BVHError` naming
        the first bad frame, joint and channel (one vectorised test, no per-value loop)."""
        finite = np.isfinite(self.frames)
        if finite.all():
            return self
        t, c = (int(v) for v in np.argwhere(~finite)[0])
        starts = self.channel_starts()
        j = max(k for k, s0 in enumerate(starts) if s0 <= c and len(self.channels[k]) > c - s0)
        raise BVHError(self.path, f"frame {t}, joint {self.skeleton.names[j]!r} channel "
                                  f"{self.channels[j][c - starts[j]]}: value {self.frames[t, c]} is not finite "
                                  f"({int((~finite).sum())} non-finite value(s) in all)")

    def channel_starts(self) -> list[int]:
        starts, c = [], 0
        for ch in self.channels:
            starts.append(c)
            c += len(ch)
        return starts

    def rotation_orders(self) -> list[str]:
        """Per joint the rotation axes in channel order, e.g. ``'ZXY'`` ('' for none)."""
        return ["".join(c[0] for c in ch if c in ROTATION_CHANNELS) for ch in self.channels]

    def _rot_info(self, j: int) -> tuple[list[int], str]:
        start = self.channel_starts()[j]
        idx = [start + k for k, c in enumerate(self.channels[j]) if c in ROTATION_CHANNELS]
        order = "".join(self.channels[j][k - start][0] for k in idx)
        return idx, order

    def _pos_info(self, j: int) -> tuple[list[int], list[int]]:
        start = self.channel_starts()[j]
        idx = [start + k for k, c in enumerate(self.channels[j]) if c in POSITION_CHANNELS]
        axes = [_AXIS[self.channels[j][k - start][0]] for k in idx]
        return idx, axes

    # ---- kinematic views --------------------------------------------------------------
    def local_rotmats(self) -> np.ndarray:
        """``(T, J, 3, 3)`` local rotations (root: global orientation); NaN/Inf frames raise."""
        self.check_finite()
        t, j = self.num_frames, self.skeleton.num_joints
        out = np.broadcast_to(np.eye(3), (t, j, 3, 3)).copy()
        for ji in range(j):
            idx, order = self._rot_info(ji)
            if not idx:
                continue
            ang = np.deg2rad(self.frames[:, idx])
            if len(order) == 3 and len(set(order)) == 3:
                out[:, ji] = euler_to_rotmat(ang, order)
            else:  # fewer or repeated axes: compose one axis at a time, in channel order
                from proact.motion.representation import axis_rotmat

                r = out[:, ji]
                for k, ax in enumerate(order):
                    r = r @ axis_rotmat(ax, ang[:, k])
                out[:, ji] = r
        return out

    def local_translations(self) -> np.ndarray:
        """``(T, J, 3)`` per-frame joint translations: OFFSETs overridden by position channels."""
        self.check_finite()
        out = np.broadcast_to(self.skeleton.offsets, (self.num_frames, *self.skeleton.offsets.shape)).copy()
        for ji in range(self.skeleton.num_joints):
            idx, axes = self._pos_info(ji)
            if idx:
                out[:, ji, axes] = self.frames[:, idx]
        return out

    def root_positions(self) -> np.ndarray:
        """``(T, 3)`` root positions in file units."""
        return self.local_translations()[:, 0]

    def positions(self) -> np.ndarray:
        """``(T, J, 3)`` world joint positions in file units (FK with per-frame translations)."""
        tr = self.local_translations()
        # Euler channels always give rotations and check_finite ran: FK's own check is redundant
        return self.skeleton.fk(self.local_rotmats(), tr[:, 0], offsets=tr, check=False)

    # ---- construction -----------------------------------------------------------------
    @classmethod
    def from_rotmats(
        cls,
        skeleton: Skeleton,
        rotmats: np.ndarray,
        root_pos: np.ndarray,
        frame_time: float,
        channels: list[list[str]] | None = None,
        translations: np.ndarray | None = None,
    ) -> BVHMotion:
        """Build channel frames from ``rotmats (T, J, 3, 3)`` and ``root_pos (T, 3)``.

        ``channels`` defaults to the SeG layout (root: XYZ position + ZXY rotation, joints:
        ZXY rotation). Every joint's rotation channels must name three distinct axes.
        Euler angles are unwrapped over time so channels have no 360-degree jumps. NaN/Inf,
        non-orthonormal or reflected rotations raise :class:`MotionError` naming frame and joint:
        Euler extraction would turn them into plausible-looking angles.
        """
        rotmats = np.asarray(rotmats, dtype=np.float64)
        root_pos = np.asarray(root_pos, dtype=np.float64)
        j = skeleton.num_joints
        t = rotmats.shape[0]
        if rotmats.shape != (t, j, 3, 3) or root_pos.shape != (t, 3):
            raise MotionError(None, f"need rotmats (T, {j}, 3, 3) and root_pos (T, 3), got {rotmats.shape}, {root_pos.shape}")
        check_rotmats(rotmats, skeleton.names, what="BVH rotations")
        check_finite_array(root_pos, "BVH root positions")
        if translations is not None:
            check_finite_array(translations, "BVH joint translations", skeleton.names)
        if channels is None:
            channels = [list(DEFAULT_ROOT_CHANNELS)] + [list(DEFAULT_JOINT_CHANNELS) for _ in range(j - 1)]
        tr = np.broadcast_to(skeleton.offsets, (t, j, 3)).copy() if translations is None else np.asarray(translations)
        tr[:, 0] = root_pos
        cols: list[np.ndarray] = []
        for ji, ch in enumerate(channels):
            order = "".join(c[0] for c in ch if c in ROTATION_CHANNELS)
            euler = None
            if order:
                if len(order) != 3 or len(set(order)) != 3:
                    raise BVHError(None, f"joint {skeleton.names[ji]}: cannot write rotations to channels {ch}")
                euler = np.rad2deg(np.unwrap(rotmat_to_euler(rotmats[:, ji], order), axis=0))
            k_rot = 0
            for c in ch:
                if c in POSITION_CHANNELS:
                    cols.append(tr[:, ji, _AXIS[c[0]]])
                elif c in ROTATION_CHANNELS:
                    assert euler is not None
                    cols.append(euler[:, k_rot])
                    k_rot += 1
                else:
                    raise BVHError(None, f"joint {skeleton.names[ji]}: unknown channel {c!r}")
        frames = np.stack(cols, -1) if cols else np.zeros((t, 0))
        return cls(skeleton, [list(c) for c in channels], float(frame_time), frames)

    def with_frames(self, frames: np.ndarray, frame_time: float | None = None) -> BVHMotion:
        return BVHMotion(self.skeleton, [list(c) for c in self.channels],
                         self.frame_time if frame_time is None else frame_time, frames, self.path)


# --------------------------------------------------------------------------------------
# parsing
# --------------------------------------------------------------------------------------
class _Tokens:
    """Whitespace tokens of the HIERARCHY part with their 1-based line numbers."""

    def __init__(self, lines: list[str], path: str | None) -> None:
        self.path = path
        self.toks: list[tuple[str, int]] = []
        self.motion_line: int | None = None  # 0-based index of the MOTION line
        for i, line in enumerate(lines):
            parts = line.split()
            if parts and parts[0] == "MOTION":
                self.motion_line = i
                break
            self.toks.extend((p, i + 1) for p in parts)
        self.pos = 0
        self.last_line = len(lines) if self.motion_line is None else self.motion_line + 1

    def error(self, reason: str, line: int | None = None) -> BVHError:
        if line is None:
            line = self.toks[self.pos][1] if self.pos < len(self.toks) else self.last_line
        return BVHError(self.path, f"line {line}: {reason}")

    def next(self, what: str) -> tuple[str, int]:
        if self.pos >= len(self.toks):
            where = "before MOTION" if self.motion_line is not None else "at end of file"
            raise self.error(f"hierarchy ends {where}; expected {what}")
        tok = self.toks[self.pos]
        self.pos += 1
        return tok

    def expect(self, word: str) -> int:
        tok, line = self.next(repr(word))
        if tok != word:
            raise self.error(f"expected {word!r}, found {tok!r}", line)
        return line

    def number(self, what: str) -> float:
        tok, line = self.next(what)
        try:
            v = float(tok)
        except ValueError:
            raise self.error(f"{what}: {tok!r} is not a number", line) from None
        if not math.isfinite(v):
            raise self.error(f"{what}: {tok!r} is not finite", line)
        return v


def _parse_hierarchy(lines: list[str], path: str | None) -> tuple[Skeleton, list[list[str]], _Tokens]:
    tk = _Tokens(lines, path)
    if not tk.toks:
        if tk.motion_line is not None:
            raise BVHError(path, f"line {tk.motion_line + 1}: MOTION before any HIERARCHY")
        raise BVHError(path, "file is empty (no HIERARCHY)")
    tok, line = tk.next("'HIERARCHY'")
    if tok != "HIERARCHY":
        raise tk.error(f"file must start with HIERARCHY, found {tok!r}", line)
    tok, line = tk.next("'ROOT'")
    if tok != "ROOT":
        raise tk.error(f"expected ROOT, found {tok!r}", line)

    names: list[str] = []
    parents: list[int] = []
    offsets: list[list[float] | None] = []
    channels: list[list[str]] = []
    end_sites: dict[int, np.ndarray] = {}
    stack: list[int] = []  # open joints; explicit stack so deep files cannot overflow recursion

    def open_joint(parent: int, kw_line: int) -> None:
        name, nline = tk.next("a joint name")
        if name in ("{", "}"):
            raise tk.error(f"joint name missing after {'ROOT' if parent < 0 else 'JOINT'}", nline)
        if name in names:
            raise tk.error(f"duplicate joint name {name!r}", nline)
        tk.expect("{")
        names.append(name)
        parents.append(parent)
        offsets.append(None)
        channels.append([])
        stack.append(len(names) - 1)

    open_joint(-1, line)
    while stack:
        cur = stack[-1]
        tok, line = tk.next(f"the body of joint {names[cur]!r} or '}}'")
        if tok == "OFFSET":
            if offsets[cur] is not None:
                raise tk.error(f"joint {names[cur]!r} has two OFFSETs", line)
            offsets[cur] = [tk.number(f"OFFSET of {names[cur]!r}") for _ in range(3)]
        elif tok == "CHANNELS":
            if channels[cur]:
                raise tk.error(f"joint {names[cur]!r} has two CHANNELS lines", line)
            ctok, cline = tk.next("a channel count")
            try:
                n = int(ctok)
            except ValueError:
                raise tk.error(f"channel count {ctok!r} of {names[cur]!r} is not an integer", cline) from None
            if not 0 <= n <= _MAX_CHANNELS:
                raise tk.error(f"joint {names[cur]!r} declares {n} channels; a joint has 0 to 6", cline)
            got: list[str] = []
            for k in range(n):
                if tk.pos >= len(tk.toks) or tk.toks[tk.pos][1] != cline:
                    raise tk.error(
                        f"joint {names[cur]!r} declares {n} channels but lists {k}: mismatched channel count", cline
                    )
                raw, _ = tk.next("a channel name")
                c = _CANONICAL_CHANNEL.get(raw.lower(), "")
                if not c:
                    raise tk.error(f"unknown channel {raw!r} for joint {names[cur]!r}", cline)
                if c in got:
                    raise tk.error(f"channel {c!r} repeated for joint {names[cur]!r}", cline)
                got.append(c)
            if tk.pos < len(tk.toks) and tk.toks[tk.pos][1] == cline:
                extra = tk.toks[tk.pos][0]
                raise tk.error(
                    f"joint {names[cur]!r} declares {n} channels but lists more ({extra!r}): mismatched channel count",
                    cline,
                )
            channels[cur] = got
        elif tok == "JOINT":
            if offsets[cur] is None:
                raise tk.error(f"joint {names[cur]!r} has no OFFSET before its children", line)
            open_joint(cur, line)
        elif tok == "End":
            site, sline = tk.next("'Site'")
            if site.lower() != "site":
                raise tk.error(f"expected 'Site' after 'End', found {site!r}", sline)
            if cur in end_sites:
                raise tk.error(f"joint {names[cur]!r} has more than one End Site", line)
            # some exporters name the site on its line ("End Site LeftToe_End"); skip the name
            if tk.pos < len(tk.toks) and tk.toks[tk.pos][1] == sline and tk.toks[tk.pos][0] != "{":
                tk.pos += 1
            tk.expect("{")
            tk.expect("OFFSET")
            end_sites[cur] = np.array([tk.number(f"End Site OFFSET of {names[cur]!r}") for _ in range(3)])
            tk.expect("}")
        elif tok == "}":
            if offsets[cur] is None:
                raise tk.error(f"joint {names[cur]!r} has no OFFSET", line)
            stack.pop()
        elif tok == "ROOT":
            raise tk.error("ROOT inside a joint", line)
        else:
            raise tk.error(f"unexpected {tok!r} in joint {names[cur]!r}", line)
    if tk.pos < len(tk.toks):
        tok, line = tk.toks[tk.pos]
        if tok == "ROOT":
            raise tk.error("more than one ROOT: only single-hierarchy files are supported", line)
        raise tk.error(f"unexpected {tok!r} after the hierarchy", line)
    skel = Skeleton(names, parents, np.array(offsets, dtype=np.float64), end_sites)
    return skel, channels, tk


def parse_hierarchy(text: str, path: str | PathLike[str] | None = None) -> tuple[Skeleton, list[list[str]]]:
    """Parse just the HIERARCHY of a BVH text: ``(skeleton, channels per joint)``."""
    skel, channels, _ = _parse_hierarchy(text.splitlines(), None if path is None else str(path))
    return skel, channels


def parse_bvh(text: str, path: str | PathLike[str] | None = None) -> BVHMotion:
    """Parse a whole BVH text; ``path`` only names the source in errors."""
    p = None if path is None else str(path)
    lines = text.splitlines()
    skel, channels, tk = _parse_hierarchy(lines, p)
    if tk.motion_line is None:
        raise BVHError(p, f"line {len(lines)}: missing MOTION section after the hierarchy "
                          "(a hierarchy-only file is read with read_bvh_hierarchy)")
    n_ch = sum(len(c) for c in channels)
    if n_ch == 0:
        raise BVHError(p, "the hierarchy declares no channels")
    i = tk.motion_line
    if len(lines[i].split()) != 1:
        raise BVHError(p, f"line {i + 1}: unexpected text after MOTION")

    def next_nonblank(start: int) -> int:
        while start < len(lines) and not lines[start].strip():
            start += 1
        return start

    i = next_nonblank(i + 1)
    if i >= len(lines):
        raise BVHError(p, f"line {len(lines)}: MOTION section has no 'Frames:' line")
    m = _FRAMES_RE.match(lines[i])
    if m is None:
        raise BVHError(p, f"line {i + 1}: expected 'Frames: <count>', found {lines[i].strip()[:60]!r}")
    try:
        n_frames = int(m.group(1))
    except ValueError:
        raise BVHError(p, f"line {i + 1}: frame count {m.group(1)!r} is not an integer") from None
    if n_frames < 0:
        raise BVHError(p, f"line {i + 1}: negative frame count {n_frames}")
    if n_frames > MAX_FRAMES:
        raise BVHError(p, f"line {i + 1}: Frames: {n_frames} is over the limit of {MAX_FRAMES} frames")
    i = next_nonblank(i + 1)
    if i >= len(lines):
        raise BVHError(p, f"line {len(lines)}: MOTION section has no 'Frame Time:' line")
    m = _FRAME_TIME_RE.match(lines[i])
    if m is None:
        raise BVHError(p, f"line {i + 1}: expected 'Frame Time: <seconds>', found {lines[i].strip()[:60]!r}")
    try:
        frame_time = float(m.group(1))
    except ValueError:
        raise BVHError(p, f"line {i + 1}: frame time {m.group(1)!r} is not a number") from None
    if not (math.isfinite(frame_time) and frame_time > 0):
        raise BVHError(p, f"line {i + 1}: frame time must be a positive number, got {m.group(1)!r}")
    if frame_time > MAX_FRAME_TIME:
        raise BVHError(p, f"line {i + 1}: frame time {m.group(1)} s is over {MAX_FRAME_TIME} s per frame "
                          f"({1.0 / frame_time:.3g} fps); 'Frame Time' is seconds per frame, e.g. 0.033333 for 30 fps")

    rows: list[np.ndarray] = []
    i += 1
    while len(rows) < n_frames:
        i = next_nonblank(i)
        if i >= len(lines):
            raise BVHError(
                p, f"line {len(lines)}: truncated frame data: 'Frames: {n_frames}' but only {len(rows)} frame line(s)"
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
    i = next_nonblank(i)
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
    skel, channels, _ = _parse_hierarchy(text.splitlines(), str(p))
    return skel, channels


# --------------------------------------------------------------------------------------
# writing
# --------------------------------------------------------------------------------------
def format_bvh(motion: BVHMotion, precision: int = 6) -> str:
    """BVH text of ``motion`` (tabs, one frame per line, ``precision`` decimals)."""
    sk = motion.skeleton
    children = sk.children
    out: list[str] = ["HIERARCHY"]

    def num(v: float) -> str:
        s = f"{v:.{precision}f}"
        return "0." + "0" * precision if s.lstrip("-").strip("0.") == "" else s

    def vec(v: np.ndarray) -> str:
        return " ".join(num(float(c)) for c in v)

    # iterative DFS: (joint, depth, entering?)
    todo: list[tuple[int, int, bool]] = [(0, 0, True)]
    while todo:
        j, d, entering = todo.pop()
        ind = "\t" * d
        if not entering:
            if j in sk.end_sites:
                out += [f"{ind}\tEnd Site", f"{ind}\t{{", f"{ind}\t\tOFFSET {vec(sk.end_sites[j])}", f"{ind}\t}}"]
            out.append(f"{ind}}}")
            continue
        out += [f"{ind}{'ROOT' if j == 0 else 'JOINT'} {sk.names[j]}", f"{ind}{{", f"{ind}\tOFFSET {vec(sk.offsets[j])}"]
        if motion.channels[j]:
            out.append(f"{ind}\tCHANNELS {len(motion.channels[j])} {' '.join(motion.channels[j])}")
        todo.append((j, d, False))
        for c in reversed(children[j]):
            todo.append((c, d + 1, True))
    out += ["MOTION", f"Frames: {motion.num_frames}", f"Frame Time: {motion.frame_time:.8g}"]
    fmt = f"%.{precision}f"
    for row in motion.frames:
        out.append(" ".join(fmt % v for v in row))
    return "\n".join(out) + "\n"


def write_bvh(path: str | PathLike[str], motion: BVHMotion, precision: int = 6) -> Path:
    """Write ``motion`` to ``path`` (parent folders created); returns the path."""
    if not np.isfinite(motion.frames).all():
        raise BVHError(path, "refusing to write NaN/Inf frame values")
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(format_bvh(motion, precision), encoding="utf-8")
    return p


# --------------------------------------------------------------------------------------
# resampling and conversions
# --------------------------------------------------------------------------------------
def _nearest_equivalent(angles_deg: np.ndarray, ref_deg: np.ndarray) -> np.ndarray:
    """Shift each angle by multiples of 360 to lie closest to ``ref``."""
    return angles_deg + 360.0 * np.round((ref_deg - angles_deg) / 360.0)


def resample(motion: BVHMotion, fps: float) -> BVHMotion:
    """Resample to ``fps``: slerp on each joint's rotation, lerp on translations.

    Output frame k is at time k/fps, for every such time within the clip. Frames that
    fall on a source frame (e.g. every other frame for 60 -> 30) are copied exactly.
    Euler channels of interpolated frames take the 360-degree branch nearest to a
    linear blend of the source channels, so channel curves stay continuous.
    """
    if not (math.isfinite(fps) and fps >= 1.0 / MAX_FRAME_TIME):
        raise BVHError(motion.path, f"resample: target fps must be a number >= {1.0 / MAX_FRAME_TIME:g}, got {fps}")
    motion.require_frames("resample")
    motion.check_finite()
    src = motion.fps
    t = motion.num_frames
    # refuse before allocating: a huge target rate would build (n_out, C) arrays first
    n_out = int(math.floor((t - 1) * fps / src + 1e-9)) + 1
    if n_out > MAX_FRAMES:
        raise BVHError(motion.path, f"resample {src:g} -> {fps:g} fps of {t} frames gives {n_out} frames, "
                                    f"over the limit of {MAX_FRAMES}")
    if abs(src - fps) < 1e-9:
        return motion.with_frames(motion.frames.copy(), 1.0 / fps)
    u = np.arange(n_out) * (src / fps)
    i0 = np.minimum(np.floor(u + 1e-9).astype(int), t - 1)
    frac = np.clip(u - i0, 0.0, 1.0)
    frac[frac < 1e-9] = 0.0
    i1 = np.minimum(i0 + 1, t - 1)
    f0, f1 = motion.frames[i0], motion.frames[i1]
    out = f0 + (f1 - f0) * frac[:, None]  # lerp everything, then redo full 3-axis rotations
    interp = frac > 0
    if interp.any():
        for j in range(motion.skeleton.num_joints):
            idx, order = motion._rot_info(j)
            if len(order) != 3 or len(set(order)) != 3:
                continue  # one or two rotation axes: the lerp above is the right blend
            q0 = rotmat_to_quat(euler_to_rotmat(np.deg2rad(f0[interp][:, idx]), order))
            q1 = rotmat_to_quat(euler_to_rotmat(np.deg2rad(f1[interp][:, idx]), order))
            q = quat_slerp(q0, q1, frac[interp])
            ang = np.rad2deg(rotmat_to_euler(quat_to_rotmat(q), order))
            out[np.ix_(interp, idx)] = _nearest_equivalent(ang, out[np.ix_(interp, idx)])
    return motion.with_frames(out, 1.0 / fps)


def scale_units(motion: BVHMotion, factor: float) -> BVHMotion:
    """Multiply OFFSETs, End Sites and translation channels by ``factor`` (0.01: cm -> m)."""
    frames = motion.frames.copy()
    for j in range(motion.skeleton.num_joints):
        idx, _ = motion._pos_info(j)
        frames[:, idx] *= factor
    return BVHMotion(motion.skeleton.scaled(factor), [list(c) for c in motion.channels],
                     motion.frame_time, frames, motion.path)


def up_axis_matrix(src: str, dst: str) -> np.ndarray:
    """Proper rotation taking ``src``-up coordinates to ``dst``-up ('y' or 'z')."""
    src, dst = src.lower(), dst.lower()
    if {src, dst} - {"y", "z"}:
        raise ValueError(f"up axes must be 'y' or 'z', got {src!r} -> {dst!r}")
    if src == dst:
        return np.eye(3)
    # Z-up -> Y-up: (x, y, z) -> (x, z, -y), a -90 degree turn about X (forward stays -y -> +z)
    m = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])
    return m if src == "z" else m.T


def convert_up_axis(motion: BVHMotion, src: str = "z", dst: str = "y") -> BVHMotion:
    """Re-express the whole file in another up-axis convention.

    Offsets, End Sites and translations are rotated by ``C``; every local rotation becomes
    ``C R C^T``, so world positions map exactly to ``C p`` and the rest pose is expressed in
    the new axes. Needs full (3-axis) rotation and translation channels where present.
    """
    c = up_axis_matrix(src, dst)
    sk = motion.skeleton
    for j, ch in enumerate(motion.channels):
        n_rot = sum(x in ROTATION_CHANNELS for x in ch)
        n_pos = sum(x in POSITION_CHANNELS for x in ch)
        if n_rot not in (0, 3) or n_pos not in (0, 3):
            raise BVHError(motion.path, f"joint {sk.names[j]!r}: up-axis conversion needs 0 or 3 channels per kind, got {ch}")
    rot = motion.local_rotmats()
    rot = c @ rot @ c.T
    tr = motion.local_translations() @ c.T
    new_sk = Skeleton(sk.names, sk.parents, sk.offsets @ c.T, {k: c @ v for k, v in sk.end_sites.items()})
    out = BVHMotion.from_rotmats(new_sk, rot, tr[:, 0], motion.frame_time, motion.channels, translations=tr)
    out.path = motion.path
    return out


def bvh_to_vectors(
    motion: BVHMotion,
    fmt: MotionFormat | None = None,
    scale: float = 0.01,
    fps: float = 30,
    name: str = "motion",
    up_axis: str = "y",
) -> tuple[np.ndarray, MotionFormat]:
    """BVH -> MotionFormat vectors ``(T', D)`` at ``fps`` in metres (``scale`` from file units).

    Resamples when the file's rate differs, converts rotations to exp-maps made continuous
    over time. With ``fmt`` given, the file's joints must match its skeleton by name and
    order. ``up_axis`` names the file's up axis; a Z-up file is turned Y-up first.
    Translation channels of non-root joints are not part of the format and are dropped
    (counted in a warning). ``Frames: 0`` and NaN/Inf frames raise :class:`BVHError` naming
    the file (and the frame and joint).
    """
    motion.require_frames("bvh_to_vectors").check_finite()
    if up_axis.lower() != "y":
        motion = convert_up_axis(motion, up_axis, "y")
    if abs(motion.fps - fps) > 1e-6:
        motion = resample(motion, fps)
    sk = motion.skeleton.scaled(scale)
    if fmt is None:
        fmt = MotionFormat(sk, name, int(round(fps)))
    elif fmt.skeleton.names != sk.names:
        raise MotionError(motion.path, f"BVH joints do not match motion format {fmt.name!r}: "
                          f"{sk.names[:5]}... vs {fmt.skeleton.names[:5]}...")
    moving = [sk.names[j] for j in range(1, sk.num_joints) if motion._pos_info(j)[0]]
    if moving:
        log.warning("%s: dropping translation channels of %d non-root joint(s): %s",
                    motion.path or "<bvh>", len(moving), moving[:5])
    expmap = unwrap_expmap(rotmat_to_expmap(motion.local_rotmats()), axis=0)
    return fmt.encode(expmap, motion.root_positions() * scale), fmt


def vectors_to_bvh(
    x: np.ndarray,
    fmt: MotionFormat,
    scale: float = 100.0,
    fps: float | None = None,
    channels: list[list[str]] | None = None,
    integrate_velocity: bool = False,
    up_axis: str = "y",
) -> BVHMotion:
    """MotionFormat vectors ``(T, D)`` -> BVH (file units = metres * ``scale``, default cm).

    ``channels`` defaults to the SeG layout (root 6 channels, joints ZXY); ``up_axis="z"``
    writes a Z-up file.
    """
    x = fmt.validate(np.asarray(x, dtype=np.float64))
    if x.ndim != 2:
        raise MotionError(None, f"vectors_to_bvh needs one sequence (T, D), got {x.shape}")
    rot, pos = fmt.decode_rotmats(x, integrate_velocity)
    sk = fmt.skeleton.scaled(scale)
    out = BVHMotion.from_rotmats(sk, rot, pos * scale, 1.0 / (fps or fmt.fps), channels)
    return out if up_axis.lower() == "y" else convert_up_axis(out, "y", up_axis)


__all__ = [
    "MAX_FRAMES",
    "MAX_FRAME_TIME",
    "BVHMotion",
    "bvh_to_vectors",
    "convert_up_axis",
    "format_bvh",
    "parse_bvh",
    "parse_hierarchy",
    "read_bvh",
    "read_bvh_hierarchy",
    "resample",
    "scale_units",
    "up_axis_matrix",
    "vectors_to_bvh",
    "write_bvh",
]
