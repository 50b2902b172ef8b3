"""Offset blending at a streamed chunk's first frames (inertialization).

A chunk continues the cached frames it was clamped to, but its first new frame can still land
off the path the cache was on: a position step and a velocity kink at every chunk boundary
(the recipe README's "streaming seams"). Game animation removes such a transition pop by
*inertialization*: keep the new motion, add the offset between where the old motion was
heading and where the new one starts, and let that offset decay to zero over a few frames.

With the cache ``p`` (its last two frames) and the new frames ``y_0 .. y_{n-1}``::

    e     = p[-1] + (p[-1] - p[-2])               the constant-velocity continuation
    o_0   = e - y_0                               the chunk's offset at its first frame
    out_i = y_i + P(i) o_0                        (P(i) = 0 from k - 1 on)

``P`` is the cubic in the frame index with ``P(0) = P(1) = 1`` and ``P(k - 1) = P(k) = 0``. So
``out_0 = e`` (the position runs on across the boundary), ``out_1 - out_0 = y_1 - y_0`` (the
chunk keeps its own first velocity: a stroke the audio starts there still starts there), and
from frame ``k - 1`` on the chunk is exactly the sampler's. The step the boundary had is spread
over the blend: the largest second difference the offset adds is ~6 |o_0| / k^2 instead of
|o_0|, so a seam figure should count the blend's frames as the boundary's
(:func:`proact.motion.streaming.seam_metric`'s ``halo``). Also matching the velocity (a second
cubic on ``(p[-1] - p[-2]) - (y_1 - y_0)``) was measured and not kept: on the demo's backbone it
cost more stress BeatAlign (0.370 -> 0.340 at k = 8, 0.345 position only) for the same seams
(recipe README, sixth round). ``k = 0`` is off; a blend needs ``k >= 3`` frames.
"""

from __future__ import annotations

import functools

import numpy as np
import torch
from torch import Tensor

from proact.errors import ConfigError


def check_seam_blend(frames: object) -> int:
    """A validated blend length: 0 (off) or an integer number of frames >= 3."""
    msg = f"seam_blend must be 0 (off) or an integer number of frames >= 3, got {frames!r}"
    try:
        k = int(frames)  # type: ignore[call-overload]
    except (TypeError, ValueError):
        raise ConfigError(msg) from None
    if k != frames or k < 0 or k in (1, 2):
        raise ConfigError(msg)
    return k


@functools.cache
def _basis(k: int) -> np.ndarray:
    """(k,) values of ``P`` at frames ``0 .. k-1`` (module docstring); solved once per ``k``."""
    knots = np.array([0.0, 1.0, k - 1.0, k])
    coef = np.linalg.solve(np.vander(knots, 4, increasing=True), np.array([1.0, 1.0, 0.0, 0.0]))
    return np.vander(np.arange(k, dtype=np.float64), 4, increasing=True) @ coef


def blend_seam(prefix: Tensor, new: Tensor, frames: int) -> Tensor:
    """``new`` (n, D) with the decaying offset above added to its first ``frames`` frames.

    ``prefix`` (l, D) are the frames the chunk continues (the stream's cache); with fewer than
    2 of them, fewer than 3 new frames or ``frames = 0``, ``new`` comes back unchanged.
    """
    k = min(check_seam_blend(frames), int(new.shape[0]))
    if k < 3 or prefix.shape[0] < 2:
        return new
    o0 = 2 * prefix[-1] - prefix[-2] - new[0]
    out = new.clone()
    out[:k] += torch.as_tensor(_basis(k), dtype=new.dtype, device=new.device)[:, None] * o0
    return out
