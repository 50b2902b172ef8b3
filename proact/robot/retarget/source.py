"""BVH input of the retargeter: the 30 fps clip it solves and the file's units."""

from __future__ import annotations

from typing import Any

import numpy as np

from proact.core.constants import FPS
from proact.data.bvh.clip import BVHMotion
from proact.data.bvh.convert import resample
from proact.errors import BVHError


def at_retarget_fps(motion: BVHMotion) -> BVHMotion:
    """``motion`` at the retargeter's 30 fps (see :func:`retarget_source`)."""
    return retarget_source(motion)[0]


def retarget_source(motion: BVHMotion) -> tuple[BVHMotion, dict[str, Any]]:
    """``motion`` at the retargeter's 30 fps and what resampling did, for the report.

    Resampling (:func:`proact.data.bvh.convert.resample`) puts output frame k at k/30 s
    within the clip. A clip of two or more poses spanning less than one output period
    (two frames at 120 fps) would keep only its first pose: instead every source pose
    becomes one output frame (the clip is played slower, ``poses_kept``), and the info says
    so. BVHError naming the file when it has no frames. The info: source frames and fps,
    output frames, the source time after the last output frame (covered by no frame but
    interpolated up to it), and a sentence."""
    if motion.num_frames == 0:
        raise BVHError(motion.path, "has no frames (Frames: 0): nothing to retarget")
    n, src_fps = motion.num_frames, motion.fps
    out, kept = motion, False
    if abs(src_fps - FPS) > 1e-6:
        out = resample(motion, FPS)
        if out.num_frames < 2 <= n:
            out, kept = motion.with_frames(motion.frames.copy(), 1.0 / FPS), True
    tail = 0.0 if kept else max(0.0, (n - 1) / src_fps - (out.num_frames - 1) / FPS)
    text = f"{n} frames at {src_fps:g} fps -> {out.num_frames} at {FPS:g} fps"
    if kept:
        text += (
            f"; the clip spans less than two output frames, so each of its {n} poses is one output "
            f"frame (played over {(n - 1) / FPS:.3f} s instead of {(n - 1) / src_fps:.3f} s)"
        )
    elif tail > 1e-9:
        text += f"; the last {tail * 1000:.1f} ms of the source lie after the last output frame"
    info = {"source_frames": n, "source_fps": src_fps, "frames": out.num_frames, "fps": FPS, "poses_kept": kept,
            "tail_not_covered_s": tail, "text": text}  # fmt: skip
    return out, info


def auto_source_scale(skeleton: Any) -> float:
    """Metres per source unit guessed from the rest skeleton: a figure taller than 5
    "metres" is in centimetres (SeG, Mixamo and CMU exports), 0.01; else 1."""
    return 0.01 if float(np.ptp(skeleton.rest_positions(), axis=0).max()) > 5.0 else 1.0
