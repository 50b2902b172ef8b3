"""The body rig of synthdyad: body-axis joint angles <-> local rotations of synthetic_skeleton().

Also the angle-track accumulator (:class:`Tracks`) that beat motion and semantic gestures
both draw into, and the conversion of finished angle tracks to motion vectors.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from proact.motion.representation import MotionFormat
from proact.motion.rotations import rotmat_to_expmap
from proact.motion.skeleton import synthetic_skeleton

# Every joint is driven by three angles (a, b, c) about *body* axes of the neutral pose:
#   a: about the body's right axis  (arm/elbow: forward flexion; spine/neck/head: + leans back)
#   b: about the forward axis, mirrored per side (arm: abduction; collar: elevation;
#      head/spine: + tilts towards the body's right for a centre joint)
#   c: about the up axis, mirrored per side (arm: external rotation; head: + turns left)
# composed as G = R_r(a) R_f(b) R_u(c): twist first, then abduction, then flexion, which is
# how shoulder poses are usually described and keeps each angle meaningful on its own.
# "Mirrored per side" means a right-side joint uses -b and -c, so one gesture definition
# drives either arm.
LEFT = np.array([1.0, 0.0, 0.0])
UP = np.array([0.0, 1.0, 0.0])
FORWARD = np.array([0.0, 0.0, 1.0])
RIGHT = -LEFT

# (a, b, c) ranges in degrees of the offsets from the neutral pose; the generator soft-limits
# every angle into these, tests check them on the decoded motion
JOINT_LIMITS_DEG: dict[str, tuple[tuple[float, float], tuple[float, float], tuple[float, float]]] = {
    "Hips": ((-10, 10), (-8, 8), (-20, 20)),
    "Spine": ((-25, 12), (-10, 10), (-20, 20)),
    "Chest": ((-20, 12), (-10, 10), (-20, 20)),
    "UpperChest": ((-15, 10), (-10, 10), (-15, 15)),
    "Neck": ((-30, 25), (-20, 20), (-35, 35)),
    "Head": ((-35, 30), (-25, 25), (-45, 45)),
    "Collar": ((-10, 10), (-10, 25), (-15, 15)),
    "Shoulder": ((-45, 170), (-25, 170), (-100, 100)),
    "Elbow": ((0, 150), (-5, 5), (-90, 90)),
    "Wrist": ((-70, 70), (-30, 30), (-20, 20)),
    "Hand": ((-10, 70), (-10, 10), (-10, 10)),
    "Hip": ((-15, 15), (-10, 10), (-10, 10)),
    "Knee": ((-15, 15), (-5, 5), (-5, 5)),
    "Ankle": ((-15, 15), (-10, 10), (-10, 10)),
    "Toe": ((-10, 10), (-5, 5), (-5, 5)),
}

# the neutral (relaxed standing) pose as offsets from the skeleton's T-pose: arms down with
# 8 degrees of abduction, elbows slightly bent, fingers a little curled
NEUTRAL_ARM_DOWN_DEG = 82.0
NEUTRAL_DEG: dict[str, tuple[float, float, float]] = {
    "Shoulder": (4.0, 0.0, 0.0),
    "Elbow": (12.0, 0.0, 0.0),
    "Hand": (12.0, 0.0, 0.0),
}


def _joint_kind(name: str) -> tuple[str, float]:
    """('Shoulder', +1) for 'LeftShoulder'; centre joints get side +1."""
    for side, sign in (("Left", 1.0), ("Right", -1.0)):
        if name.startswith(side):
            return name[len(side) :], sign
    return name, 1.0


def _axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotation about a fixed unit ``axis`` by ``angle (...)`` radians -> (..., 3, 3).

    Rodrigues with the axis's K and K^2 precomputed: this runs for every joint of every
    frame of the corpus, where a general exp-map conversion costs several times more."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    angle = np.asarray(angle, dtype=np.float64)[..., None, None]
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def compose_body_rotation(abc: np.ndarray, side: float | np.ndarray) -> np.ndarray:
    """(..., 3) angles (a, b, c) in radians -> (..., 3, 3) body-frame rotation G.

    ``side`` (+1 left/centre, -1 right) broadcasts against the leading dims."""
    side = np.asarray(side, dtype=np.float64)
    a, b, c = abc[..., 0], abc[..., 1] * side, abc[..., 2] * side
    return _axis_angle(RIGHT, a) @ _axis_angle(FORWARD, b) @ _axis_angle(UP, c)


def decompose_body_rotation(g: np.ndarray, side: float) -> np.ndarray:
    """Inverse of :func:`compose_body_rotation`: (..., 3, 3) -> (..., 3) angles (a, b, c).

    In the basis (x=right, y=forward, z=up) G = Rx(a) Ry(b) Rz(c); the standard XYZ
    intrinsic decomposition applies (b within +-90 degrees).
    """
    basis = np.stack([RIGHT, FORWARD, UP], -1)  # columns
    m = np.swapaxes(basis, -1, -2) @ g @ basis
    # (x=right, y=forward, z=up) is left-handed (right x forward = -up), so flip z:
    # conjugating with diag(1,1,-1) turns it into a right-handed frame in which the
    # rotations about x and y change sign and the one about z keeps it.
    flip = np.diag([1.0, 1.0, -1.0])
    m = flip @ m @ flip
    b = np.arcsin(np.clip(m[..., 0, 2], -1.0, 1.0))
    a = np.arctan2(-m[..., 1, 2], m[..., 2, 2])
    c = np.arctan2(-m[..., 0, 1], m[..., 0, 0])
    return np.stack([-a, -b * side, c * side], -1)


class BodyRig:
    """Maps body-axis angle tracks to local rotations of a skeleton, and back.

    local R_j = C_j^T G_j C_j N_j, with N_j the neutral local rotation and C_j the neutral
    world orientation of j's parent: G_j then acts about body axes at the joint as if the
    parent were in its neutral pose, so the angles keep their meaning down the chain.
    """

    def __init__(self, skeleton: Any) -> None:
        self.skeleton = skeleton
        j = skeleton.num_joints
        self.kinds = [_joint_kind(n) for n in skeleton.names]
        neutral = np.broadcast_to(np.eye(3), (j, 3, 3)).copy()
        for i, (kind, side) in enumerate(self.kinds):
            if kind == "Shoulder":  # T-pose arm along +-X -> hanging down
                neutral[i] = _axis_angle(FORWARD, np.asarray(-side * np.deg2rad(NEUTRAL_ARM_DOWN_DEG)))
        world = np.empty_like(neutral)
        for i in range(j):
            p = skeleton.parents[i]
            world[i] = neutral[i] if p < 0 else world[p] @ neutral[i]
        self.parent_world = np.stack(
            [np.eye(3) if skeleton.parents[i] < 0 else world[skeleton.parents[i]] for i in range(j)]
        )
        self.neutral_local = neutral
        self.neutral_offsets = np.zeros((j, 3))
        for i, (kind, _) in enumerate(self.kinds):
            if kind in NEUTRAL_DEG:
                self.neutral_offsets[i] = np.deg2rad(NEUTRAL_DEG[kind])

    def limits(self) -> np.ndarray:
        """(J, 3, 2) radians: [lo, hi] of the absolute angles (neutral + offset) per joint."""
        out = np.zeros((self.skeleton.num_joints, 3, 2))
        for i, (kind, _) in enumerate(self.kinds):
            out[i] = np.deg2rad(np.asarray(JOINT_LIMITS_DEG.get(kind, ((-10, 10),) * 3), dtype=float))
        return out

    def to_local(self, angles: np.ndarray) -> np.ndarray:
        """angles (T, J, 3) absolute body-axis angles (radians) -> local rotmats (T, J, 3, 3)."""
        sides = np.array([side for _, side in self.kinds])
        g = compose_body_rotation(angles, sides)
        c = self.parent_world
        # C^T G C N per joint, all frames at once
        return np.swapaxes(c, -1, -2)[None] @ g @ (c @ self.neutral_local)[None]

    def from_local(self, rotmats: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`to_local`: (T, J, 3, 3) -> (T, J, 3) angles (radians)."""
        out = np.empty(rotmats.shape[:-2] + (3,))
        for i, (_, side) in enumerate(self.kinds):
            c = self.parent_world[i]
            g = c @ rotmats[..., i, :, :] @ self.neutral_local[i].T @ c.T
            out[..., i, :] = decompose_body_rotation(g, side)
        return out


def soft_limit(x: np.ndarray, lo: Any, hi: Any) -> np.ndarray:
    """Identity inside [lo+m, hi-m], exponential approach to the bound outside (C1).

    ``lo``/``hi`` broadcast against ``x`` (per-joint, per-angle limits)."""
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    m = np.minimum(0.1 * (hi - lo), np.deg2rad(8.0))
    top, bot = hi - m, lo + m
    y = np.where(x > top, hi - m * np.exp(-np.maximum(x - top, 0.0) / m), x)
    return np.where(x < bot, lo + m * np.exp(np.minimum(x - bot, 0.0) / m), y)


def smoothstep(x: np.ndarray) -> np.ndarray:
    """Minimum-jerk ramp 0 -> 1 on [0, 1] (zero velocity and acceleration at both ends)."""
    x = np.clip(x, 0.0, 1.0)
    return x**3 * (10 - 15 * x + 6 * x**2)


class Tracks:
    """Accumulates angle offsets (degrees) per joint over T frames."""

    def __init__(self, skeleton: Any, n: int) -> None:
        self.names = list(skeleton.names)
        self.index = {n: i for i, n in enumerate(self.names)}
        self.deg = np.zeros((n, len(self.names), 3))
        self.root = np.zeros((n, 3))

    def add(self, joint: str, comp: int, values: np.ndarray, frames: slice | None = None) -> None:
        sl = frames if frames is not None else slice(None)
        self.deg[sl, self.index[joint], comp] += values


def finish_angles(tr: Tracks, rig: BodyRig) -> np.ndarray:
    """Offsets (degrees) + neutral pose, soft-limited per joint -> absolute angles (radians)."""
    ang = np.deg2rad(tr.deg) + rig.neutral_offsets[None]
    lim = rig.limits()
    return soft_limit(ang, lim[None, :, :, 0], lim[None, :, :, 1])


def motion_format() -> Any:
    """The MotionFormat of synthdyad (synthetic_skeleton, D = 24*3 + 6 = 78)."""

    return MotionFormat(synthetic_skeleton(), "synthdyad")


def angles_to_vectors(rig: BodyRig, angles: np.ndarray, root_pos: np.ndarray, fmt: Any) -> np.ndarray:
    """(T, J, 3) body-axis angles + (T, 3) root -> (T, D) motion vectors (float32)."""

    # every synthdyad rotation stays well below pi from the T-pose, so the exp-maps are
    # continuous in time without unwrapping
    expmap = rotmat_to_expmap(rig.to_local(angles))
    return np.asarray(fmt.encode(expmap, root_pos), dtype=np.float32)


def vectors_to_angles(rig: BodyRig, x: np.ndarray, fmt: Any) -> np.ndarray:
    """(T, D) motion vectors -> (T, J, 3) body-axis angles (radians), e.g. for limit checks."""
    rot, _ = fmt.decode_rotmats(np.asarray(x, dtype=np.float64))
    return rig.from_local(rot)
