"""One mink task for every tracked G1 frame: positions, bone vectors and orientations.

mink's ``FrameTask`` costs one SE(3) log map, one frame Jacobian and one QP objective
assembly per frame and per solve, in Python; with ten tracked frames that was half of a
retargeting frame. :func:`stacked_frame_task` builds a single task whose error stacks,
in world axes:

- ``"pos"`` rows: the frame's position minus its target (3,);
- ``"bone"`` rows: the frame's position minus its anchor frame's, minus the target bone
  vector (3,). The limb-direction check measures exactly this vector's direction, and an
  elbow that cannot reach its target (a hand blocked by the pelvis, a velocity-limited
  swing) no longer drags the forearm's direction with it, as an absolute palm target does;
- ``"rot"`` rows: ``log(R R*^T)`` (3,), the world-axes rotation vector from the target to
  the frame, with the exact Jacobian ``J_l^{-1}(e) J_rot`` (the inverse left Jacobian of
  SO(3)), so a large orientation error does not distort the step.

Position errors are plain world-axes differences: ``FrameTask``'s se(3) log couples the
translation error to the orientation error, so a frame with a zero orientation cost but
an orientation target 90 degrees off steps along a rotated direction.

The objective is mink's: ``|| W (J dq + e) ||^2`` with ``W`` the per-row costs and the
Levenberg-Marquardt term ``lm_damping |W e|^2 I`` (the sum of the per-frame tasks' terms).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from proact.errors import ConfigError


@dataclass(frozen=True)
class TaskRow:
    """One block of three rows: ``kind`` "pos", "bone" or "rot"; ``frame`` and, for
    "bone", ``anchor``: (type "body"/"site", MuJoCo id); ``cost`` >= 0."""

    kind: str
    frame: tuple[str, int]
    cost: float
    anchor: tuple[str, int] | None = None


def so3_log(R: np.ndarray) -> np.ndarray:
    """Rotations (..., 3, 3) -> rotation vectors (..., 3) (axis * angle, angle in [0, pi])."""
    R = np.asarray(R, dtype=np.float64)
    c = np.clip((np.trace(R, axis1=-2, axis2=-1) - 1.0) * 0.5, -1.0, 1.0)
    th = np.arccos(c)
    w = np.empty(R.shape[:-1])
    w[..., 0] = R[..., 2, 1] - R[..., 1, 2]
    w[..., 1] = R[..., 0, 2] - R[..., 2, 0]
    w[..., 2] = R[..., 1, 0] - R[..., 0, 1]
    s = np.sin(th)
    # th / (2 sin th) -> 1/2 at 0 (series); near pi the skew part vanishes (handled below)
    k = np.where(th < 1e-6, 0.5 + th**2 / 12.0, th / (2.0 * np.where(s > 1e-12, s, 1.0)))
    out = k[..., None] * w
    near_pi = np.pi - th < 1e-4
    if near_pi.any():  # the axis from the symmetric part, its sign from the skew part
        for i in map(tuple, np.argwhere(near_pi)):  # () for a single rotation
            B = 0.5 * (R[i] + np.eye(3))
            j = int(np.argmax(np.diag(B)))
            axis = B[:, j] / np.sqrt(max(B[j, j], 1e-12))
            out[i] = th[i] * (axis if axis @ w[i] >= 0 else -axis)
    return out


def so3_left_jacobian_inv(e: np.ndarray) -> np.ndarray:
    """Rotation vectors (..., 3) -> inverse left Jacobians of SO(3) (..., 3, 3)."""
    e = np.asarray(e, dtype=np.float64)
    th = np.linalg.norm(e, axis=-1)
    K = np.zeros(e.shape + (3,))  # [e]x
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -e[..., 2], e[..., 1], -e[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = e[..., 2], -e[..., 1], e[..., 0]
    tc = np.minimum(th, np.pi - 1e-4)  # the coefficient diverges at pi
    small = th < 1e-6
    ts = np.where(small, 1.0, tc)
    a = np.where(small, 1.0 / 12.0, 1.0 / ts**2 - (1.0 + np.cos(ts)) / (2.0 * ts * np.sin(ts)))
    return np.eye(3) - 0.5 * K + a[..., None, None] * (K @ K)


def _row_layout(rows: list[TaskRow]) -> dict[str, Any]:
    """Where each row's frame sits in the stacked Jacobian: one slot per distinct frame (rows'
    frames and bone anchors), the position rows ("pos", "bone": 3 each, a bone's error is the
    frame minus its anchor) before the rotation rows ("rot": 3 each, the SO(3) log error)."""
    frames = sorted({r.frame for r in rows} | {r.anchor for r in rows if r.anchor is not None})
    slot = {f: i for i, f in enumerate(frames)}
    pos_rows = [r for r in rows if r.kind != "rot"]
    rot_rows = [r for r in rows if r.kind == "rot"]
    p_f = np.array([slot[r.frame] for r in pos_rows], dtype=int)
    p_a = np.array([slot[r.anchor] if r.anchor is not None else -1 for r in pos_rows], dtype=int)
    bone = p_a >= 0
    r_f = np.array([slot[r.frame] for r in rot_rows], dtype=int)
    cost = np.repeat([r.cost for r in pos_rows + rot_rows], 3).astype(np.float64)
    n_pos = 3 * len(pos_rows)
    body_slots = [(slot[f], f[1]) for f in frames if f[0] == "body"]
    site_slots = [(slot[f], f[1]) for f in frames if f[0] == "site"]
    body_ids = np.array([i for _, i in body_slots], dtype=int)
    site_ids = np.array([i for _, i in site_slots], dtype=int)
    body_at = np.array([s for s, _ in body_slots], dtype=int)
    site_at = np.array([s for s, _ in site_slots], dtype=int)
    need_rot = set(r_f.tolist())
    n_rot = len(rot_rows)
    rot_site = np.array([r.frame[0] == "site" for r in rot_rows], dtype=bool)
    rot_body_at, rot_site_at = np.flatnonzero(~rot_site), np.flatnonzero(rot_site)
    rot_body_ids = np.array([r.frame[1] for r in rot_rows if r.frame[0] != "site"], dtype=int)
    rot_site_ids = np.array([r.frame[1] for r in rot_rows if r.frame[0] == "site"], dtype=int)
    bone_at = np.flatnonzero(bone)
    bone_anchor = p_a[bone_at]

    return {
        "frames": frames,
        "pos_rows": pos_rows,
        "rot_rows": rot_rows,
        "p_f": p_f,
        "bone_anchor": bone_anchor,
        "bone_at": bone_at,
        "r_f": r_f,
        "cost": cost,
        "n_pos": n_pos,
        "body_slots": body_slots,
        "site_slots": site_slots,
        "body_ids": body_ids,
        "site_ids": site_ids,
        "body_at": body_at,
        "site_at": site_at,
        "need_rot": need_rot,
        "n_rot": n_rot,
        "rot_body_at": rot_body_at,
        "rot_site_at": rot_site_at,
        "rot_body_ids": rot_body_ids,
        "rot_site_ids": rot_site_ids,
    }


def stacked_frame_task(
    mink: Any, mujoco: Any, model: Any, rows: list[TaskRow], lm_damping: float = 1e-2
) -> Any:
    """A mink Task over ``rows`` (see the module doc); set ``task.pos_target`` (P,3) (one
    row per "pos"/"bone" entry, in ``rows`` order) and ``task.rot_target`` (R,3,3)."""
    for r in rows:
        if r.kind not in ("pos", "bone", "rot") or r.cost < 0 or (r.kind == "bone") != (r.anchor is not None):
            raise ConfigError(f"bad IK task row {r}")
    nv = model.nv
    lay = _row_layout(rows)
    frames, pos_rows, rot_rows, cost, n_pos, n_rot = (
        lay[k] for k in ("frames", "pos_rows", "rot_rows", "cost", "n_pos", "n_rot")
    )
    p_f, bone_anchor, bone_at, r_f, need_rot = (
        lay[k] for k in ("p_f", "bone_anchor", "bone_at", "r_f", "need_rot")
    )
    body_slots, site_slots, body_ids, site_ids, body_at, site_at = (
        lay[k] for k in ("body_slots", "site_slots", "body_ids", "site_ids", "body_at", "site_at")
    )
    rot_body_at, rot_site_at, rot_body_ids, rot_site_ids = (
        lay[k] for k in ("rot_body_at", "rot_site_at", "rot_body_ids", "rot_site_ids")
    )

    class StackedFrameTask(mink.Task):
        def __init__(self) -> None:
            super().__init__(cost=cost, gain=1.0, lm_damping=lm_damping)
            self.pos_target = np.zeros((len(pos_rows), 3))
            self.rot_target = np.broadcast_to(np.eye(3), (len(rot_rows), 3, 3)).copy()
            self._jp = np.zeros((len(frames), 3, nv))
            self._jr = np.zeros((len(frames), 3, nv))
            # views into _jp/_jr that mj_jac* fills in place
            jp, jr = self._jp, self._jr
            self._body_calls = [(jp[s], jr[s] if s in need_rot else None, i) for s, i in body_slots]
            self._site_calls = [(jp[s], jr[s] if s in need_rot else None, i) for s, i in site_slots]

        def _error_and_jacobian(self, configuration: Any) -> tuple[np.ndarray, np.ndarray]:
            d = configuration.data
            jp, jr = self._jp, self._jr
            pos = np.empty((len(frames), 3))
            pos[body_at] = d.xpos[body_ids]
            pos[site_at] = d.site_xpos[site_ids]
            for a, b, i in self._body_calls:
                mujoco.mj_jacBody(model, d, a, b, i)
            for a, b, i in self._site_calls:
                mujoco.mj_jacSite(model, d, a, b, i)
            err = np.empty(len(cost))
            jac = np.empty((len(cost), nv))
            ep = pos[p_f] - self.pos_target
            Jp = jp[p_f]
            if bone_at.size:
                ep[bone_at] -= pos[bone_anchor]
                Jp[bone_at] -= jp[bone_anchor]
            err[:n_pos] = ep.ravel()
            jac[:n_pos] = Jp.reshape(-1, nv)
            if n_rot:
                Rc = np.empty((n_rot, 3, 3))
                Rc[rot_body_at] = d.xmat[rot_body_ids].reshape(-1, 3, 3)
                Rc[rot_site_at] = d.site_xmat[rot_site_ids].reshape(-1, 3, 3)
                e = so3_log(Rc @ np.swapaxes(self.rot_target, -1, -2))
                err[n_pos:] = e.ravel()
                jac[n_pos:] = (so3_left_jacobian_inv(e) @ jr[r_f]).reshape(-1, nv)
            return err, jac

        def compute_error(self, configuration: Any) -> np.ndarray:
            return self._error_and_jacobian(configuration)[0]

        def compute_jacobian(self, configuration: Any) -> np.ndarray:
            return self._error_and_jacobian(configuration)[1]

        def compute_qp_objective(self, configuration: Any) -> Any:
            e, J = self._error_and_jacobian(configuration)
            return self._assemble_qp(e, J, configuration._eye_nv)

        def compute_qp_residual(self, configuration: Any) -> tuple[np.ndarray, np.ndarray, float]:
            e, J = self._error_and_jacobian(configuration)
            return self._weighted_residual(e, J)

    return StackedFrameTask()
