"""G1 model loading, stripping, limits, proxies and motion format (real MuJoCo)."""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from proact.errors import MotionError, RobotError  # noqa: E402
from proact.robot import g1 as G  # noqa: E402


@pytest.fixture(scope="module")
def g1(g1_mjcf):
    return G.load_g1(g1_mjcf, meshes=False)


def test_stripped_to_23(g1, g1_mjcf):
    m = g1.model
    assert m.nu == 23 and m.nv == 29 and m.nq == 30
    names = [m.joint(i).name for i in range(1, m.njnt)]
    assert names == G.G1_23_JOINTS
    assert all(m.body(b).name not in ("waist_roll", "left_wrist_pitch") for b in range(m.nbody))
    # actuator for each joint drives that joint
    for i, a in enumerate(g1.actuator_of_joint):
        assert m.actuator_trnid[a, 0] == m.joint(G.G1_23_JOINTS[i]).id
    raw = mujoco.MjModel.from_xml_path(str(g1_mjcf))
    assert raw.nu == 29  # the padding really was there


def test_limits_match_mjcf(g1):
    i = g1.joint_index("left_knee_joint")
    assert g1.q_lower[i] == pytest.approx(-0.087267) and g1.q_upper[i] == pytest.approx(2.8798)
    assert g1.tau_max[i] == 139
    assert g1.tau_max[g1.joint_index("right_elbow_joint")] == 25
    assert np.all(g1.vel_limit < g1.vel_limit_hw) and np.all(g1.vel_limit > 0)
    q = g1.standing_pose()
    assert np.all(q >= g1.q_lower) and np.all(q <= g1.q_upper)


def test_29dof_file_gives_same_joints(g1_mjcf):
    p29 = g1_mjcf.parent / "g1_29dof.xml"
    if not p29.exists():
        pytest.skip("no 29-DoF file next to the 23-DoF one")
    g = G.load_g1(p29, meshes=False)
    assert g.model.nu == 23 and g.nj == 23


def test_missing_model_is_a_robot_error(tmp_path, monkeypatch):
    monkeypatch.setenv(G.ENV_VAR, str(tmp_path / "nope.xml"))
    with pytest.raises(RobotError, match="nope.xml"):
        G.resolve_g1_mjcf()
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body name='x'/></worldbody></mujoco>")
    with pytest.raises(RobotError, match="missing joints"):
        G.load_g1(bad)


def test_sites_and_proxies(g1):
    m = g1.model
    d = mujoco.MjData(m)
    d.qpos[:] = g1.qpos_from_joints(g1.standing_pose())
    mujoco.mj_kinematics(m, d)
    head = d.site_xpos[m.site("head").id]
    lp, rp = d.site_xpos[m.site("left_palm").id], d.site_xpos[m.site("right_palm").id]
    assert head[2] > lp[2] + 0.3 and lp[1] > 0 > rp[1]
    assert (m.geom_contype[list(g1.proxy_geoms.values())] == 0).all()
    dist = g1.self_distances(d)
    assert dist.min() > 0.02  # standing pose is clear
    # hand across the body midline: shoulder pitched forward, adducted, elbow bent
    q = g1.standing_pose()
    q[g1.joint_index("left_shoulder_pitch_joint")] = -0.6
    q[g1.joint_index("left_shoulder_roll_joint")] = -1.2
    q[g1.joint_index("left_elbow_joint")] = 1.2
    d.qpos[:] = g1.qpos_from_joints(q)
    mujoco.mj_kinematics(m, d)
    assert g1.self_distances(d).min() < 0


def test_motion_format_roundtrip():
    f = G.G1MotionFormat()
    assert f.dim == 29
    a = np.random.default_rng(0).normal(size=(10, 23))
    r = np.cumsum(np.full((10, 3), 0.01), axis=0)
    x = f.encode(a, r)
    assert x.shape == (10, 29)
    a2, r2 = f.decode(x)
    assert np.allclose(a2, a, atol=1e-6) and np.allclose(r2, r, atol=1e-6)
    assert np.allclose(x[:, 26:], 0.3, atol=1e-5)
    assert G.G1MotionFormat.from_dict(f.to_dict()).dim == 29
    with pytest.raises(MotionError):
        f.decode(np.zeros((3, 28)))
    with pytest.raises(MotionError):
        f.encode(np.full((2, 23), np.nan), np.zeros((2, 3)))


def test_skeleton_preset(g1_mjcf):
    pytest.importorskip("proact.motion.skeleton")
    sk = G.g1_23_skeleton()
    assert sk.num_joints == 24 and sk.parents[0] == -1
    assert sk.parents[sk.index("left_knee_link")] == sk.index("left_hip_yaw_link")
    assert sk.parents[sk.index("left_shoulder_pitch_link")] == sk.index("torso_link")


def test_leg_crossing_pairs(g1):
    names = G.proxy_pair_names()
    for a, b in (("left_thigh", "right_thigh"), ("left_shin", "right_shin"), ("left_foot", "right_foot")):
        assert (a, b) in names
    m = g1.model
    d = mujoco.MjData(m)
    d.qpos[:] = g1.qpos_from_joints(g1.standing_pose())
    mujoco.mj_kinematics(m, d)
    legs = [
        i
        for i, (a, b) in enumerate(g1.proxy_pair_names)
        if a.startswith("left_") and b.startswith("right_") and a.split("_")[1] in ("thigh", "shin", "foot")
    ]
    assert g1.self_distances(d)[legs].min() > 0.1  # standing: legs apart
    q = g1.standing_pose()  # left leg swung across in front of the right one
    q[g1.joint_index("left_hip_roll_joint")] = -0.5
    q[g1.joint_index("left_hip_yaw_joint")] = -0.8
    q[g1.joint_index("right_hip_roll_joint")] = 0.5
    d.qpos[:] = g1.qpos_from_joints(q)
    mujoco.mj_kinematics(m, d)
    assert g1.self_distances(d)[legs].min() < 0


def test_closest_pair_is_the_exact_minimum_of_all_pairs(g1_mjcf):
    """The pruned search returns what the full scan does, on random poses (many in contact)."""
    mujoco = pytest.importorskip("mujoco")
    g = G.load_g1(str(g1_mjcf), floating=False, proxies=True, meshes=False)
    d = mujoco.MjData(g.model)
    rng = np.random.default_rng(0)
    hits = 0
    for _ in range(200):
        d.qpos[:] = g.qpos_from_joints(rng.uniform(g.q_lower, g.q_upper))
        mujoco.mj_kinematics(g.model, d)
        full = g.self_distances(d)
        dmin, i = g.closest_pair(d)
        assert dmin == pytest.approx(full.min(), abs=1e-12) and full[i] == pytest.approx(
            full.min(), abs=1e-12
        )
        hits += dmin < 0
    assert hits > 10  # the poses did reach penetrating pairs
