"""Re-export one motion with another rest pose, up axis or joint naming (same world motion).

Used to test that retargeting reads the file rather than an assumption: the robot output
of every re-export must agree with the original's.

Rest change. Each joint ``j`` gets a fixed turn ``B_j`` of its rest frame (world axes of
the source). With ``W'_j = W_j B_j^T`` the world positions stay the same when
``o'_j = B_parent o_j`` and ``R'_j = B_parent R_j B_j^T`` (``B`` of the world is I).
Turning a whole subtree by one ``B`` swings that limb in the rest pose (arms down, legs
splayed) and compensates every frame's local rotations.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from proact.errors import MotionError
from proact.motion.skeleton import Skeleton


def axis_rotation(axis: str, deg: float) -> np.ndarray:
    """(3,3) rotation by ``deg`` about 'x', 'y' or 'z'."""
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    i = "xyz".index(axis)
    j, k = (i + 1) % 3, (i + 2) % 3
    R = np.eye(3)
    R[j, j], R[j, k], R[k, j], R[k, k] = c, -s, s, c
    return R


def turn_rest(
    skeleton: Skeleton, rotmats: np.ndarray, root_pos: np.ndarray, turns: dict[str, np.ndarray],
) -> tuple[Skeleton, np.ndarray, np.ndarray]:  # fmt: skip
    """Turn the rest frame of each named joint and its whole subtree by ``turns[name]``
    (3,3); (T,J,3,3) local rotations are compensated so every world position is unchanged."""
    J = skeleton.num_joints
    B = np.broadcast_to(np.eye(3), (J, 3, 3)).copy()
    for name, R in turns.items():
        if name not in skeleton.names:
            raise MotionError(None, f"turn_rest: no joint {name!r}")
        i = skeleton.index(name)
        for j in [i, *skeleton.descendants(i)]:
            B[j] = np.asarray(R, float)
    par = [p for p in skeleton.parents]
    Bp = np.stack([B[p] if p >= 0 else np.eye(3) for p in par])
    off = np.einsum("jab,jb->ja", Bp, skeleton.offsets)
    off[0] = skeleton.offsets[0]
    ends = {k: B[k] @ v for k, v in skeleton.end_sites.items()}
    R2 = Bp[None] @ np.asarray(rotmats, float) @ np.swapaxes(B, -1, -2)[None]
    return Skeleton(skeleton.names, skeleton.parents, off, ends), R2, np.asarray(root_pos, float).copy()


def change_up(
    skeleton: Skeleton, rotmats: np.ndarray, root_pos: np.ndarray, M: np.ndarray,
) -> tuple[Skeleton, np.ndarray, np.ndarray]:  # fmt: skip
    """Re-express everything in axes ``x' = M x`` (e.g. Y-up -> Z-up)."""
    off = skeleton.offsets @ M.T
    ends = {k: M @ v for k, v in skeleton.end_sites.items()}
    R2 = M @ np.asarray(rotmats, float) @ M.T
    return Skeleton(skeleton.names, skeleton.parents, off, ends), R2, np.asarray(root_pos, float) @ M.T


def rename(skeleton: Skeleton, fn: Callable[[str], str] | dict[str, str]) -> Skeleton:
    """The same skeleton with joints renamed by ``fn`` (a function or a partial dict)."""
    names = [fn(n) for n in skeleton.names] if callable(fn) else [fn.get(n, n) for n in skeleton.names]
    return Skeleton(names, skeleton.parents, skeleton.offsets, skeleton.end_sites)


# Y-up, +Z forward -> Z-up, +Y forward (the pybvh example's convention): (x, y, z) -> (-x, z, y)
Y_UP_TO_Z_UP = np.array([[-1.0, 0, 0], [0, 0, 1.0], [0, 1.0, 0]])
