"""Resampling, unit and up-axis conversion, and BVH <-> MotionFormat vectors.

Frames are kept in file units (usually centimetres and degrees); :func:`bvh_to_vectors`
converts to the metres/radians exp-map vectors of
:class:`proact.motion.representation.MotionFormat` and :func:`vectors_to_bvh` back.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from proact.core.constants import FPS
from proact.data.bvh.clip import MAX_FRAME_TIME, MAX_FRAMES, BVHMotion
from proact.errors import BVHError, MotionError
from proact.motion.bvh_hierarchy import POSITION_CHANNELS, ROTATION_CHANNELS
from proact.motion.representation import MotionFormat
from proact.motion.rotations import (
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
        raise BVHError(
            motion.path, f"resample: target fps must be a number >= {1.0 / MAX_FRAME_TIME:g}, got {fps}"
        )
    motion.require_frames("resample")
    motion.check_finite()
    src = motion.fps
    t = motion.num_frames
    # refuse before allocating: a huge target rate would build (n_out, C) arrays first
    n_out = int(math.floor((t - 1) * fps / src + 1e-9)) + 1
    if n_out > MAX_FRAMES:
        raise BVHError(
            motion.path,
            f"resample {src:g} -> {fps:g} fps of {t} frames gives {n_out} frames, "
            f"over the limit of {MAX_FRAMES}",
        )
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
            idx, order = motion.rotation_indices(j)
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
        idx, _ = motion.position_indices(j)
        frames[:, idx] *= factor
    return BVHMotion(
        motion.skeleton.scaled(factor),
        [list(c) for c in motion.channels],
        motion.frame_time,
        frames,
        motion.path,
    )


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
            raise BVHError(
                motion.path,
                f"joint {sk.names[j]!r}: up-axis conversion needs 0 or 3 channels per kind, got {ch}",
            )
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
    fps: float = FPS,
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
        raise MotionError(
            motion.path,
            f"BVH joints do not match motion format {fmt.name!r}: "
            f"{sk.names[:5]}... vs {fmt.skeleton.names[:5]}...",
        )
    moving = [sk.names[j] for j in range(1, sk.num_joints) if motion.position_indices(j)[0]]
    if moving:
        log.warning(
            "%s: dropping translation channels of %d non-root joint(s): %s",
            motion.path or "<bvh>",
            len(moving),
            moving[:5],
        )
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
    "bvh_to_vectors",
    "convert_up_axis",
    "resample",
    "scale_units",
    "up_axis_matrix",
    "vectors_to_bvh",
]
