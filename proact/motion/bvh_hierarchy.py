"""The HIERARCHY part of BVH text: joints, OFFSETs, End Sites and channel names.

This is the one BVH reader the motion core needs (its skeleton presets are written as BVH
hierarchies); whole files, with their MOTION section, are read in :mod:`proact.data.bvh`.

Supported: one ROOT, any number of JOINTs, End Sites (named ``End Site LeftToe_End`` too, as
some exporters write them; the name is not kept), 0-6 channels per joint in any order
(``Xposition Yposition Zposition`` and ``Xrotation Yrotation Zrotation``, in any letter case:
``ZPosition`` and ``xrotation`` are read as ``Zposition`` and ``Xrotation``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from proact.errors import BVHError

POSITION_CHANNELS = ("Xposition", "Yposition", "Zposition")
ROTATION_CHANNELS = ("Xrotation", "Yrotation", "Zrotation")
# exporters differ in case (``ZPosition``, ``xrotation``); channels are stored canonically
_CANONICAL_CHANNEL = {c.lower(): c for c in POSITION_CHANNELS + ROTATION_CHANNELS}
_MAX_CHANNELS = 6


@dataclass
class BVHHierarchy:
    """A parsed HIERARCHY, before it becomes a :class:`proact.motion.skeleton.Skeleton`.

    Attributes:
        names: joint names in file order (root first).
        parents: parent index per joint (-1 for the root).
        offsets: ``(J, 3)`` OFFSETs in file units.
        end_sites: ``{joint index: (3,) End Site OFFSET}``.
        channels: per joint, its canonical channel names in file order.
        motion_line: 0-based index of the ``MOTION`` line, or None when the text has none.
    """

    names: list[str]
    parents: list[int]
    offsets: np.ndarray
    end_sites: dict[int, np.ndarray]
    channels: list[list[str]]
    motion_line: int | None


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


def scan_hierarchy(lines: list[str], path: str | None) -> BVHHierarchy:
    """The HIERARCHY part of BVH ``lines`` (the MOTION part, if any, is not read).

    Every problem raises :class:`BVHError` naming ``path`` and the line.
    """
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
            channels[cur] = _read_channels(tk, names[cur])
        elif tok == "JOINT":
            if offsets[cur] is None:
                raise tk.error(f"joint {names[cur]!r} has no OFFSET before its children", line)
            open_joint(cur, line)
        elif tok == "End":
            end_sites[cur] = _read_end_site(tk, names[cur], line, again=cur in end_sites)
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
    return BVHHierarchy(
        names, parents, np.array(offsets, dtype=np.float64), end_sites, channels, tk.motion_line
    )


def _read_channels(tk: _Tokens, name: str) -> list[str]:
    """The rest of joint ``name``'s CHANNELS line: a count (0 to 6) and that many known,
    distinct channel names on the same line."""
    ctok, cline = tk.next("a channel count")
    try:
        n = int(ctok)
    except ValueError:
        raise tk.error(f"channel count {ctok!r} of {name!r} is not an integer", cline) from None
    if not 0 <= n <= _MAX_CHANNELS:
        raise tk.error(f"joint {name!r} declares {n} channels; a joint has 0 to 6", cline)
    got: list[str] = []
    for k in range(n):
        if tk.pos >= len(tk.toks) or tk.toks[tk.pos][1] != cline:
            raise tk.error(
                f"joint {name!r} declares {n} channels but lists {k}: mismatched channel count", cline
            )
        raw, _ = tk.next("a channel name")
        c = _CANONICAL_CHANNEL.get(raw.lower(), "")
        if not c:
            raise tk.error(f"unknown channel {raw!r} for joint {name!r}", cline)
        if c in got:
            raise tk.error(f"channel {c!r} repeated for joint {name!r}", cline)
        got.append(c)
    if tk.pos < len(tk.toks) and tk.toks[tk.pos][1] == cline:
        extra = tk.toks[tk.pos][0]
        raise tk.error(
            f"joint {name!r} declares {n} channels but lists more ({extra!r}): mismatched channel count",
            cline,
        )
    return got


def _read_end_site(tk: _Tokens, name: str, line: int, again: bool) -> np.ndarray:
    """``Site [name] { OFFSET x y z }`` after joint ``name``'s ``End`` (on ``line``) -> the
    site's offset; ``again``: the joint already has one (refused)."""
    site, sline = tk.next("'Site'")
    if site.lower() != "site":
        raise tk.error(f"expected 'Site' after 'End', found {site!r}", sline)
    if again:
        raise tk.error(f"joint {name!r} has more than one End Site", line)
    # some exporters name the site on its line ("End Site LeftToe_End"); skip the name
    if tk.pos < len(tk.toks) and tk.toks[tk.pos][1] == sline and tk.toks[tk.pos][0] != "{":
        tk.pos += 1
    tk.expect("{")
    tk.expect("OFFSET")
    site_offset = np.array([tk.number(f"End Site OFFSET of {name!r}") for _ in range(3)])
    tk.expect("}")
    return site_offset


__all__ = [
    "POSITION_CHANNELS",
    "ROTATION_CHANNELS",
    "BVHHierarchy",
    "scan_hierarchy",
]
