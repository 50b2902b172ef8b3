"""MuJoCo G1 driver: shaping, PD, measurements and kinematic locomotion (real MuJoCo)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

from proact.errors import RobotError  # noqa: E402
from proact.robot.locomotion import LocomotionCommand  # noqa: E402
from proact.robot.sim import SimG1  # noqa: E402


@pytest.fixture(scope="module")
def sim(g1_mjcf):
    return SimG1(mjcf=str(g1_mjcf), meshes=False)


def _gesture(sim, T=60, amp=0.6, hz=1.0):
    g = sim.g1
    t = np.arange(T) / 30
    x = np.tile(g.standing_pose(), (T, 1))
    x[:, g.joint_index("left_shoulder_pitch_joint")] = -amp * np.sin(2 * np.pi * hz * t)
    x[:, g.joint_index("right_elbow_joint")] = 0.6 + amp * np.sin(2 * np.pi * hz * t)
    return x


def test_gesture_is_tracked_within_limits(sim):
    r = sim.run_motion(_gesture(sim))
    assert r.frames == 60 and r.real_time_factor > 0
    assert r.range_violations == 0 and r.vel_violations == 0 and r.torque_saturations == 0
    assert r.self_contact_frames == 0 and r.min_self_distance > 0
    # lag of the smoothing + one frame of latency, but it follows
    assert r.tracking_rmse_per_joint["left_shoulder_pitch_joint"] < 0.15
    assert r.per_frame["q"].shape == (60, 23)
    held = r.per_frame["q"][:, 3]  # left knee stays at the standing pose
    assert np.abs(held - sim.stand[3]).max() < 0.02


def test_jittery_targets_stay_under_the_velocity_limit(g1_mjcf):
    """Targets that jump every frame saturate the reference velocity; the reference rides
    at ref_vel_margin x the limit, so PD overshoot never reaches the checked limit, while
    a reference at the limit itself does overshoot (what the margin is for)."""
    g = SimG1(mjcf=str(g1_mjcf), meshes=False).g1
    T = 90
    x = np.tile(g.standing_pose(), (T, 1))
    rng = np.random.default_rng(0)
    for name in ("left_shoulder_roll_joint", "right_shoulder_yaw_joint", "right_wrist_roll_joint"):
        j = g.joint_index(name)
        x[:, j] = np.clip(0.3 + 0.4 * rng.standard_normal(T), g.q_lower[j] + 0.1, g.q_upper[j] - 0.1)
    at_limit = SimG1(mjcf=str(g1_mjcf), meshes=False, ref_vel_margin=1.0).run_motion(x)
    shaped = SimG1(mjcf=str(g1_mjcf), meshes=False).run_motion(x)
    assert at_limit.vel_violations > 0 and at_limit.max_abs_qdot_ratio > 1.0  # overshoot at the limit
    assert shaped.vel_violations == 0 and shaped.max_abs_qdot_ratio < 1.0
    with pytest.raises(RobotError, match="ref_vel_margin"):
        SimG1(mjcf=str(g1_mjcf), meshes=False, ref_vel_margin=0.0)


def test_momentum_cap_binds(sim):
    free = sim.run_motion(_gesture(sim, T=45))
    capped = SimG1(mjcf=sim.cfg.mjcf, meshes=False, lin_momentum_cap=0.3, ang_momentum_cap=0.1)
    r = capped.run_motion(_gesture(sim, T=45))
    assert free.momentum_scaled_steps == 0 and r.momentum_scaled_steps > 0
    assert r.max_lin_momentum <= 0.3 + 1e-9 and r.max_ang_momentum <= 0.1 + 1e-9
    assert free.max_lin_momentum > 0.3


def test_out_of_range_targets_are_clipped_and_counted(sim):
    x = _gesture(sim, T=30)
    x[:, sim.g1.joint_index("left_elbow_joint")] = 5.0  # beyond the 2.09 rad limit
    r = sim.run_motion(x)
    assert r.targets_clipped == 30 and r.range_violations == 0


def test_self_contact_is_detected(sim):
    g = sim.g1
    x = np.tile(g.standing_pose(), (45, 1))
    x[15:, g.joint_index("left_shoulder_pitch_joint")] = -0.6
    x[15:, g.joint_index("left_shoulder_roll_joint")] = -1.2
    x[15:, g.joint_index("left_elbow_joint")] = 1.2
    r = sim.run_motion(x)
    assert r.self_contact_frames > 0 and r.min_self_distance < 0
    assert any(k.startswith("left_") for k in r.self_contacts_by_pair)


def test_torque_saturation_counted(g1_mjcf):
    stiff = SimG1(mjcf=str(g1_mjcf), meshes=False, kp_scale=20.0, acc_limit=1e4, smooth_tau=0.0)
    x = np.tile(stiff.stand, (20, 1))
    x[1:, stiff.g1.joint_index("right_shoulder_pitch_joint")] = -1.5
    r = stiff.run_motion(x)
    assert r.torque_saturations_per_joint.get("right_shoulder_pitch_joint", 0) > 0


def test_locomotion_executes_command(sim):
    T = 150
    x = np.tile(sim.stand, (T, 1))
    r = sim.run_motion(x, [(0.1, LocomotionCommand.move(0.5)), (0.2, LocomotionCommand.turn(30))])
    # the turn arrives while the move runs -> rejected, the move starts at t=1 s, lasts 2 s
    assert len(sim.loco.rejected) == 1
    assert r.locomotion_commanded_pose[0] == pytest.approx(0.5, abs=1e-6)
    assert r.locomotion_final_pose[0] == pytest.approx(0.5, abs=0.02)
    assert r.locomotion_pos_error_max < 0.05
    px = r.per_frame["pelvis_pose"][:, 0]
    assert abs(px[25] - px[0]) < 0.005  # nothing moves before the gait boundary


def test_step_api_and_bad_targets(sim):
    sim.reset()
    out = sim.step_frame(sim.stand[sim.upper])
    assert out["frame"] == 0 and out["q"].shape == (23,)
    with pytest.raises(RobotError):
        sim.step_frame(np.zeros(5))
    bad = sim.stand.copy()
    bad[14] = np.nan
    with pytest.raises(RobotError):
        sim.step_frame(bad)


def test_retargeted_motion_is_deployable(sim, g1_mjcf):
    """Retarget (real mink) then simulate: nothing the retargeter emits breaks a limit."""
    from proact.motion.skeleton import synthetic_skeleton
    from proact.robot.retarget import RetargetConfig, Retargeter, adversarial_motion

    sk = synthetic_skeleton()
    rot, root = adversarial_motion(sk, 60, seed=3)
    res = Retargeter(sk, RetargetConfig(), mjcf=str(g1_mjcf)).retarget(rot, root)
    r = sim.run_motion(res.angles)
    assert r.targets_clipped == 0 and r.range_violations == 0
    assert r.vel_violations_hw == 0 and r.torque_saturations == 0


@pytest.mark.slow  # mesh compile + software EGL: ~20 s on a loaded 2-core machine
def test_offscreen_render(tmp_path, g1_mjcf):
    import os

    if os.environ.get("MUJOCO_GL") != "egl":
        pytest.skip("offscreen renders need MUJOCO_GL=egl")
    from proact.robot.sim import render_strip

    q = np.zeros((2, 23))
    q[1, 13] = -1.2  # left arm raised forward
    try:
        out = render_strip(q, str(tmp_path / "g1.png"), mjcf=str(g1_mjcf), width=96, height=72)
    except RobotError as exc:
        pytest.skip(f"no GL here: {exc}")
    import matplotlib.image as mpimg

    img = mpimg.imread(out)
    assert img.shape[:2] == (72, 192)
    assert np.abs(img[:, :96].astype(float) - img[:, 96:].astype(float)).mean() > 0.001  # the poses differ
