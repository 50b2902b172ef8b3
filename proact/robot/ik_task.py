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
    """(3,3) rotation -> (3,) rotation vector (axis * angle, angle in [0, pi])."""
    c = float(np.clip((np.trace(R) - 1.0) * 0.5, -1.0, 1.0))
    th = float(np.arccos(c))
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if th < 1e-6:
        return 0.5 * w
    if np.pi - th < 1e-4:  # the skew part vanishes: axis from the symmetric part
        B = 0.5 * (R + np.eye(3))
        i = int(np.argmax(np.diag(B)))
        axis = B[:, i] / np.sqrt(max(B[i, i], 1e-12))
        if axis @ w < 0:
            axis = -axis
        return th * axis
    return (th / (2.0 * np.sin(th))) * w


def so3_left_jacobian_inv(e: np.ndarray) -> np.ndarray:
    """(3,) rotation vector -> (3,3) inverse left Jacobian of SO(3)."""
    th = float(np.linalg.norm(e))
    K = np.array([[0.0, -e[2], e[1]], [e[2], 0.0, -e[0]], [-e[1], e[0], 0.0]])
    if th < 1e-6:
        return np.eye(3) - 0.5 * K + K @ K / 12.0
    if np.pi - th < 1e-4:
        th = np.pi - 1e-4  # the coefficient below diverges at pi
    a = 1.0 / th**2 - (1.0 + np.cos(th)) / (2.0 * th * np.sin(th))
    return np.eye(3) - 0.5 * K + a * (K @ K)


def stacked_frame_task(mink: Any, mujoco: Any, model: Any, rows: list[TaskRow], lm_damping: float = 1e-2) -> Any:
    """A mink Task over ``rows`` (see the module doc); set ``task.pos_target`` (P,3) (one
    row per "pos"/"bone" entry, in ``rows`` order) and ``task.rot_target`` (R,3,3)."""
    for r in rows:
        if r.kind not in ("pos", "bone", "rot") or r.cost < 0 or (r.kind == "bone") != (r.anchor is not None):
            raise ConfigError(f"bad IK task row {r}")
    nv = model.nv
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
    r_src = [(r.frame[0] == "site", r.frame[1]) for r in rot_rows]

    class StackedFrameTask(mink.Task):
        def __init__(self) -> None:
            super().__init__(cost=cost, gain=1.0, lm_damping=lm_damping)
            self.pos_target = np.zeros((len(pos_rows), 3))
            self.rot_target = np.broadcast_to(np.eye(3), (len(rot_rows), 3, 3)).copy()
            self._jp = np.zeros((len(frames), 3, nv))
            self._jr = np.zeros((len(frames), 3, nv))

        def _error_and_jacobian(self, configuration: Any) -> tuple[np.ndarray, np.ndarray]:
            d = configuration.data
            jp, jr = self._jp, self._jr
            pos = np.empty((len(frames), 3))
            pos[body_at] = d.xpos[body_ids]
            pos[site_at] = d.site_xpos[site_ids]
            for s, i in body_slots:
                mujoco.mj_jacBody(model, d, jp[s], jr[s] if s in need_rot else None, i)
            for s, i in site_slots:
                mujoco.mj_jacSite(model, d, jp[s], jr[s] if s in need_rot else None, i)
            err = np.empty(len(cost))
            jac = np.empty((len(cost), nv))
            ep = pos[p_f] - self.pos_target
            Jp = jp[p_f].copy()
            if bone.any():
                ep[bone] -= pos[p_a[bone]]
                Jp[bone] -= jp[p_a[bone]]
            err[:n_pos] = ep.ravel()
            jac[:n_pos] = Jp.reshape(-1, nv)
            for j, (s, (is_site, i), Rt) in enumerate(zip(r_f, r_src, self.rot_target, strict=True)):
                R = (d.site_xmat if is_site else d.xmat)[i].reshape(3, 3)
                e = so3_log(R @ Rt.T)
                err[n_pos + 3 * j : n_pos + 3 * j + 3] = e
                jac[n_pos + 3 * j : n_pos + 3 * j + 3] = so3_left_jacobian_inv(e) @ jr[s]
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
