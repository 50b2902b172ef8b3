"""One BVH clip in file units: hierarchy, channels, frame time and channel frames.

Limits, checked before anything is allocated: a frame time in ``(0, MAX_FRAME_TIME]`` seconds
and at most ``MAX_FRAMES`` frames. Rotation channels compose intrinsically in channel order
(``Zrotation Xrotation Yrotation`` is ``R = Rz @ Rx @ Ry``, angles in degrees); translation
channels *replace* the corresponding OFFSET component of their joint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from proact.errors import BVHError, MotionError
from proact.motion.bvh_hierarchy import POSITION_CHANNELS, ROTATION_CHANNELS
from proact.motion.rotations import (
    axis_rotmat,
    check_finite_array,
    check_rotmats,
    euler_to_rotmat,
    rotmat_to_euler,
)
from proact.motion.skeleton import Skeleton

_AXIS = {"X": 0, "Y": 1, "Z": 2}
#: longest accepted frame time (s): 1 fps is already far below any capture rate, and a
#: larger value (a typo, or seconds and frames swapped) would resample into huge arrays
MAX_FRAME_TIME = 1.0
#: most frames a file may declare or a resample may produce: 9.2 h at 30 fps, 2.3 h at
#: 120 fps. Decoding is ~J*100 bytes a frame (local rotations in float64), so this caps one
#: clip near 5 GB for a 60-joint skeleton instead of letting a bad header exhaust memory.
MAX_FRAMES = 1_000_000
DEFAULT_ROOT_CHANNELS = ["Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"]
DEFAULT_JOINT_CHANNELS = ["Zrotation", "Xrotation", "Yrotation"]
# a frame time within this relative distance of 1/integer fps is treated as exact, e.g.
# SeG's "0.016667" is 60 fps; otherwise 60 -> 30 would interpolate every frame
_FPS_SNAP = 1e-3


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
            raise BVHError(
                self.path, f"{len(self.channels)} channel lists for {self.skeleton.num_joints} joints"
            )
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
            raise BVHError(
                self.path,
                f"{what} needs at least {minimum} frame(s) of motion, but the file has "
                f"{self.num_frames} (Frames: {self.num_frames})",
            )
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
        raise BVHError(
            self.path,
            f"frame {t}, joint {self.skeleton.names[j]!r} channel "
            f"{self.channels[j][c - starts[j]]}: value {self.frames[t, c]} is not finite "
            f"({int((~finite).sum())} non-finite value(s) in all)",
        )

    def channel_starts(self) -> list[int]:
        starts, c = [], 0
        for ch in self.channels:
            starts.append(c)
            c += len(ch)
        return starts

    def rotation_orders(self) -> list[str]:
        """Per joint the rotation axes in channel order, e.g. ``'ZXY'`` ('' for none)."""
        return ["".join(c[0] for c in ch if c in ROTATION_CHANNELS) for ch in self.channels]

    def rotation_indices(self, j: int) -> tuple[list[int], str]:
        start = self.channel_starts()[j]
        idx = [start + k for k, c in enumerate(self.channels[j]) if c in ROTATION_CHANNELS]
        order = "".join(self.channels[j][k - start][0] for k in idx)
        return idx, order

    def position_indices(self, j: int) -> tuple[list[int], list[int]]:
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
            idx, order = self.rotation_indices(ji)
            if not idx:
                continue
            ang = np.deg2rad(self.frames[:, idx])
            if len(order) == 3 and len(set(order)) == 3:
                out[:, ji] = euler_to_rotmat(ang, order)
            else:  # fewer or repeated axes: compose one axis at a time, in channel order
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
            idx, axes = self.position_indices(ji)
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
            raise MotionError(
                None,
                f"need rotmats (T, {j}, 3, 3) and root_pos (T, 3), got {rotmats.shape}, {root_pos.shape}",
            )
        check_rotmats(rotmats, skeleton.names, what="BVH rotations")
        check_finite_array(root_pos, "BVH root positions")
        if translations is not None:
            check_finite_array(translations, "BVH joint translations", skeleton.names)
        if channels is None:
            channels = [list(DEFAULT_ROOT_CHANNELS)] + [list(DEFAULT_JOINT_CHANNELS) for _ in range(j - 1)]
        tr = (
            np.broadcast_to(skeleton.offsets, (t, j, 3)).copy()
            if translations is None
            else np.asarray(translations)
        )
        tr[:, 0] = root_pos
        cols: list[np.ndarray] = []
        for ji, ch in enumerate(channels):
            order = "".join(c[0] for c in ch if c in ROTATION_CHANNELS)
            euler = None
            if order:
                if len(order) != 3 or len(set(order)) != 3:
                    raise BVHError(
                        None, f"joint {skeleton.names[ji]}: cannot write rotations to channels {ch}"
                    )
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
        return BVHMotion(
            self.skeleton,
            [list(c) for c in self.channels],
            self.frame_time if frame_time is None else frame_time,
            frames,
            self.path,
        )


__all__ = [
    "DEFAULT_JOINT_CHANNELS",
    "DEFAULT_ROOT_CHANNELS",
    "MAX_FRAMES",
    "MAX_FRAME_TIME",
    "BVHMotion",
]
