"""The stacked IK task (proact.robot.ik_task) on the real MuJoCo G1: error and Jacobian
against finite differences, the SO(3) helpers against closed forms, bad rows refused."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mink")

import mink  # noqa: E402
import mujoco  # noqa: E402

from proact.errors import ConfigError  # noqa: E402
from proact.robot.g1 import load_g1  # noqa: E402
from proact.robot.ik_task import TaskRow, so3_left_jacobian_inv, so3_log, stacked_frame_task  # noqa: E402


def _exp(v: np.ndarray) -> np.ndarray:
    R = np.zeros(9)
    q = np.zeros(4)
    mujoco.mju_axisAngle2Quat(q, v / max(np.linalg.norm(v), 1e-300), float(np.linalg.norm(v)))
    mujoco.mju_quat2Mat(R, q)
    return R.reshape(3, 3)


@pytest.mark.parametrize("angle", [0.0, 1e-8, 0.3, 2.0, np.pi - 1e-6, np.pi])
def test_so3_log_inverts_exp(angle):
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    v = axis * angle
    e = so3_log(_exp(v) if angle > 0 else np.eye(3))
    if np.pi - angle < 1e-5:  # axis * pi and -axis * pi are the same rotation
        assert np.isclose(np.linalg.norm(e), angle, atol=1e-4) and abs(abs(e @ axis) - angle) < 1e-4
    else:
        assert np.allclose(e, v, atol=1e-9)


def test_so3_helpers_work_on_batches():
    rng = np.random.default_rng(2)
    v = rng.normal(size=(4, 3))
    v[1] = 0.0
    v[2] *= np.pi / np.linalg.norm(v[2])  # half a turn in the batch
    R = np.stack([_exp(x) if np.linalg.norm(x) > 0 else np.eye(3) for x in v])
    e = so3_log(R)
    assert e.shape == (4, 3)
    for i in range(4):
        assert np.allclose(_exp(e[i]) if np.linalg.norm(e[i]) > 0 else np.eye(3), R[i], atol=1e-6)
        assert np.allclose(so3_left_jacobian_inv(e)[i], so3_left_jacobian_inv(e[i]))


def test_left_jacobian_inverse_matches_finite_differences():
    rng = np.random.default_rng(0)
    for _ in range(5):
        e = rng.normal(size=3) * 0.9
        R = _exp(e)
        num = np.zeros((3, 3))
        for i in range(3):
            d = np.zeros(3)
            d[i] = 1e-6
            num[:, i] = (so3_log(_exp(d) @ R) - so3_log(_exp(-d) @ R)) / 2e-6  # world-frame perturbation
        assert np.allclose(so3_left_jacobian_inv(e), num, atol=1e-5)


@pytest.mark.parametrize("floating", [False, True])
def test_stacked_task_jacobian_matches_finite_differences(g1_mjcf, floating):
    g = load_g1(str(g1_mjcf), floating=floating, proxies=False, meshes=False)
    m = g.model
    ids = {
        n: m.body(n).id
        for n in ("left_shoulder_roll_link", "left_elbow_link", "torso_link", "left_knee_link")
    }
    palm = m.site("left_palm").id
    rows = [
        TaskRow("bone", ("body", ids["left_elbow_link"]), 2.0, ("body", ids["left_shoulder_roll_link"])),
        TaskRow("bone", ("site", palm), 2.0, ("body", ids["left_elbow_link"])),
        TaskRow("pos", ("body", ids["left_knee_link"]), 1.0),
        TaskRow("rot", ("body", ids["torso_link"]), 1.0),
        TaskRow("rot", ("site", palm), 0.05),
    ]
    task = stacked_frame_task(mink, mujoco, m, rows)
    rng = np.random.default_rng(1)
    task.pos_target = rng.normal(size=(3, 3)) * 0.2
    task.rot_target = np.stack([_exp(rng.normal(size=3)), _exp(rng.normal(size=3))])
    q = g.qpos_from_joints(0.5 * (g.q_lower + g.q_upper) + 0.2 * rng.uniform(-1, 1, 23))
    cfg = mink.Configuration(m, q)
    e0 = task.compute_error(cfg)
    J = task.compute_jacobian(cfg)
    assert e0.shape == (15,) and J.shape == (15, m.nv)
    num = np.zeros_like(J)
    h = 1e-6
    for i in range(m.nv):
        dv = np.zeros(m.nv)
        dv[i] = h
        qp, qm = q.copy(), q.copy()
        mujoco.mj_integratePos(m, qp, dv, 1.0)
        mujoco.mj_integratePos(m, qm, -dv, 1.0)
        cfg.update(qp)
        ep = task.compute_error(cfg)
        cfg.update(qm)
        em = task.compute_error(cfg)
        num[:, i] = (ep - em) / (2 * h)
    assert np.abs(J - num).max() < 1e-4, np.abs(J - num).max()
    # the bone rows are frame minus anchor minus target, in world axes
    cfg.update(q)
    d = cfg.data
    bone = d.site_xpos[palm] - d.xpos[ids["left_elbow_link"]] - task.pos_target[1]
    assert np.allclose(task.compute_error(cfg)[3:6], bone)
    # the QP objective is mink's weighted least squares
    obj = task.compute_qp_objective(cfg)
    W = task.cost[:, None] * J
    we = task.cost * e0
    mu = task.lm_damping * float(we @ we)
    assert np.allclose(obj.H, W.T @ W + mu * np.eye(m.nv)) and np.allclose(obj.c, we @ W)


def test_bad_rows_are_refused(g1_mjcf):
    g = load_g1(str(g1_mjcf), floating=False, proxies=False, meshes=False)
    b = ("body", g.model.body("left_elbow_link").id)
    for row in (
        TaskRow("bone", b, 1.0),
        TaskRow("pos", b, -1.0),
        TaskRow("twist", b, 1.0),
        TaskRow("pos", b, 1.0, b),
    ):
        with pytest.raises(ConfigError, match="bad IK task row"):
            stacked_frame_task(mink, mujoco, g.model, [row])
