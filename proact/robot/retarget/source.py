"""BVH input of the retargeter: the 30 fps clip it solves and the file's units."""

from __future__ import annotations

from typing import Any

import numpy as np

from proact.core.constants import FPS
from proact.data.bvh.clip import BVHMotion
from proact.data.bvh.convert import resample
from proact.errors import BVHError


def at_retarget_fps(motion: BVHMotion) -> BVHMotion:
    """``motion`` at the retargeter's 30 fps (resampled unless already there); BVHError
    naming the file when it has no frames."""
    if motion.num_frames == 0:
        raise BVHError(motion.path, "has no frames (Frames: 0): nothing to retarget")
    if abs(motion.fps - FPS) > 1e-6:
        motion = resample(motion, FPS)
    return motion


def auto_source_scale(skeleton: Any) -> float:
    """Metres per source unit guessed from the rest skeleton: a figure taller than 5
    "metres" is in centimetres (SeG, Mixamo and CMU exports), 0.01; else 1."""
    return 0.01 if float(np.ptp(skeleton.rest_positions(), axis=0).max()) > 5.0 else 1.0
