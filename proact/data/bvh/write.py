"""Writing :class:`proact.data.bvh.clip.BVHMotion` as BVH text and files."""

from __future__ import annotations

from os import PathLike
from pathlib import Path

import numpy as np

from proact.data.bvh.clip import BVHMotion
from proact.errors import BVHError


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
                out += [
                    f"{ind}\tEnd Site",
                    f"{ind}\t{{",
                    f"{ind}\t\tOFFSET {vec(sk.end_sites[j])}",
                    f"{ind}\t}}",
                ]
            out.append(f"{ind}}}")
            continue
        out += [
            f"{ind}{'ROOT' if j == 0 else 'JOINT'} {sk.names[j]}",
            f"{ind}{{",
            f"{ind}\tOFFSET {vec(sk.offsets[j])}",
        ]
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


__all__ = [
    "format_bvh",
    "write_bvh",
]
