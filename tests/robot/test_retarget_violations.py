"""Issue 27: violations measured on the output by one function, whatever the solver settings;
the whole-clip pass; every real BVH file within the limb and joint targets."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mink")

from proact.core.constants import FPS  # noqa: E402
from proact.data.bvh.parse import read_bvh  # noqa: E402
from proact.robot.retarget import RetargetConfig, Retargeter  # noqa: E402
from proact.robot.retarget.report import output_violations, report_verdict  # noqa: E402
from proact.robot.retarget.smooth import feasible_trajectory  # noqa: E402
from proact.robot.retarget.source import at_retarget_fps, auto_source_scale  # noqa: E402
from proact.robot.retarget.violations import JointCheck, count_joint_violations, violation_reasons  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
BVH_DIR = REPO.parent / "shared" / "data" / "bvh"
WALK = "pymo_AV_8Walk_Meredith.bvh"


def real(name: str) -> Path:
    p = BVH_DIR / name
    if not p.exists():
        pytest.skip(f"{p} not present (public third-party BVH, see ../shared/data/README.md)")
    return p


def _clip(name: str):
    m = at_retarget_fps(read_bvh(real(name)))
    return m.skeleton, m.local_rotmats(), m.root_positions()


def _independent_velocity_count(angles: np.ndarray, vel_limit: np.ndarray) -> int:
    """Joint-steps over 1.01 x the operating limit, written out here (not the library's function)."""
    return int(sum(abs(angles[t + 1, j] - angles[t, j]) * FPS > 1.01 * vel_limit[j]
                   for t in range(len(angles) - 1) for j in range(angles.shape[1])))  # fmt: skip


def test_joint_check_counts_what_it_says():
    check = JointCheck.load()
    assert check.vel_factor == 1.01 and check.acc_limit_rad_s2 == 80.0
    lo, hi, vmax = -np.ones(2), np.ones(2), np.array([3.0, 3.0])
    q = np.zeros((6, 2))
    q[1:, 0] = np.cumsum([1.02 * 3 / FPS] * 5)  # joint 0 at 1.02 x its limit: 5 velocity violations
    q[1:, 1] = np.cumsum([1.005 * 3 / FPS] * 5)  # joint 1 at 1.005 x: within the 1 % tolerance
    q[5, 1] = 1.2  # out of range, and a jump (velocity and acceleration)
    c = count_joint_violations(
        q, lo, hi, vmax, FPS, check, min_self_distance=np.array([0.1, 0, -0.001, 0, 0, 0.2])
    )
    assert c["range_violations"] == 1
    assert c["velocity_violations"] == 5 + 1
    acc = np.abs(np.diff(q, 2, axis=0)) * FPS**2
    assert c["acc_violations"] == int((acc > 80.8).sum()) >= 1
    assert c["self_contact_frames"] == 1 and c["min_self_distance_m"] == -0.001
    assert violation_reasons(c) and violation_reasons({k: 0 for k in c}) == []
    # one frame: nothing moves, nothing to count; not measured self-contact is a reason
    one = count_joint_violations(q[:1], lo, hi, vmax, FPS, check)
    assert one["velocity_violations"] == one["acc_violations"] == 0
    assert any("not measured" in w for w in violation_reasons(one))


def test_feasible_trajectory_is_the_constrained_least_squares_solution():
    qpsolvers = pytest.importorskip("qpsolvers")
    rng = np.random.default_rng(0)
    T = 30
    r = np.cumsum(rng.normal(0, 0.3, (T, 3)), axis=0)
    lo, hi, v, a = np.array([-1.0, -2, -1]), np.array([1.0, 2, 1]), np.array([0.2, 0.3, 0.25]), 0.1
    A = rng.normal(size=(T, 4, 2))
    H = np.einsum("tki,tkj->tij", A, A) + 0.1 * np.eye(2)
    q, st = feasible_trajectory(r, lo, hi, v, a, metric=[([0, 2], H)], tol=1e-9, max_iter=50000)
    # the same problem as one dense QP (time-major variables), solved by daqp
    P, c = np.zeros((3 * T, 3 * T)), np.zeros(3 * T)
    for t in range(T):
        Ht = np.eye(3)
        Ht[np.ix_([0, 2], [0, 2])] = H[t]
        P[3 * t : 3 * t + 3, 3 * t : 3 * t + 3] = Ht
        c[3 * t : 3 * t + 3] = -Ht @ r[t]
    D1 = np.kron(np.diff(np.eye(T), axis=0), np.eye(3))
    D2 = np.kron(np.diff(np.eye(T), 2, axis=0), np.eye(3))
    G = np.vstack([D1, -D1, D2, -D2])
    h = np.r_[np.tile(v, T - 1), np.tile(v, T - 1), np.full(6 * (T - 2), a)]
    x = qpsolvers.solve_qp(P, c, G, h, lb=np.tile(lo, T), ub=np.tile(hi, T), solver="daqp").reshape(T, 3)
    assert np.abs(x - q).max() < 1e-6 and st.residual < 1e-9
    assert np.abs(np.diff(q, axis=0)).max() <= 0.3 + 1e-8 and np.abs(np.diff(q, 2, axis=0)).max() <= a + 1e-8


@pytest.mark.parametrize("mode", ["whole_clip", "causal"])
def test_velocity_limits_off_reports_what_the_output_does(g1_mjcf, mode):
    """velocity_limits=false used to print 0 velocity violations and PASS (the count followed the
    solver's switch); now the count is the output's, and the verdict fails on it."""
    sk, rot, root = _clip(WALK)
    rt = Retargeter(sk, RetargetConfig(source_scale=auto_source_scale(sk), velocity_limits=False, mode=mode),
                    mjcf=str(g1_mjcf))  # fmt: skip
    res = rt.retarget(rot, root)
    measured = _independent_velocity_count(res.angles, rt.g1.vel_limit)
    assert measured > 0 and res.velocity_violations == measured
    assert output_violations([res])["velocity_violations"] == measured
    verdict, why = report_verdict(rt, [res], res.limb_check())
    assert verdict == "FAIL" and any("velocity violations" in w for w in why)
    # the deployment check counts the same frames with the same function
    from proact.runtime.check import commanded_joint_check

    class _Sim:  # the sim's model and joint box: the check reads nothing else
        g1 = rt.g1

    assert commanded_joint_check(_Sim, list(res.angles))["velocity_violations"] == measured


def test_a_looser_solver_is_counted_against_the_operating_limit(g1_mjcf):
    """vel_fraction loosens the solver's bound, not the check's: 0.4 of the motor maxima lets the
    walk's arms move faster than the robot's 0.2 operating limit, and that is counted."""
    from proact.robot.g1 import OPERATING_VEL_FRACTION

    sk, rot, root = _clip(WALK)
    rt = Retargeter(sk, RetargetConfig(source_scale=auto_source_scale(sk), vel_fraction=0.4, acc_limit=None),
                    mjcf=str(g1_mjcf))  # fmt: skip
    res = rt.retarget(rot, root)
    operating = rt.g1.vel_limit_hw * OPERATING_VEL_FRACTION
    assert res.velocity_violations == _independent_velocity_count(res.angles, operating) > 0


def test_speed_suite_counts_the_output(tmp_path, g1_mjcf):
    from proact.eval.speed import run_suite

    f = real(WALK)
    doc = run_suite("retarget", {"bvh": str(f), "repeats": 1, "warmup": 0, "configs": ["no_limits", "full"],
                                 "mjcf": str(g1_mjcf), "out_dir": str(tmp_path), "progress": False})  # fmt: skip
    rows = {r["config"]: r for r in doc["result"]["rows"]}
    sk, rot, root = _clip(WALK)
    rt = Retargeter(sk, RetargetConfig(source_scale=auto_source_scale(sk), collision_avoidance=False,
                                       velocity_limits=False), mjcf=str(g1_mjcf))  # fmt: skip
    res = rt.retarget(rot, root)
    assert (
        rows["no_limits"]["velocity_violations"]
        == _independent_velocity_count(res.angles, rt.g1.vel_limit)
        > 0
    )
    assert rows["full"]["velocity_violations"] == rows["full"]["range_violations"] == 0
    assert rows["full"]["acc_violations"] == rows["full"]["self_contact_frames"] == 0


@pytest.mark.parametrize("name", ["mocapbank.bvh", "pybvh_bvh_example.bvh", "pybvh_cmu_12_01_walk.bvh", WALK])
def test_every_real_file_meets_the_targets_with_defaults(g1_mjcf, name):
    """Issue 27's targets with CLI defaults: each limb's p95 <= 15 deg, 0 range / velocity /
    acceleration violations and 0 self-contact frames measured on the output."""
    sk, rot, root = _clip(name)
    rt = Retargeter(sk, RetargetConfig(source_scale=auto_source_scale(sk)), mjcf=str(g1_mjcf))
    res = rt.retarget(rot, root)
    lc = res.limb_check()
    assert lc["worst_p95_deg"] <= 15.0, {k: round(v["p95_deg"], 1) for k, v in lc["limbs"].items()}
    assert output_violations([res]) == {k: 0 for k in output_violations([res])}
    assert _independent_velocity_count(res.angles, rt.g1.vel_limit) == 0
    assert report_verdict(rt, [res], lc)[0] == "PASS"


def test_the_whole_clip_pass_follows_the_fast_swing_the_causal_solver_cannot(g1_mjcf):
    """pybvh_bvh_example's right-arm swing (17 rad/s at the upper arm): the causal solver,
    every bound in the per-frame IK, stays 40-63 deg p95 off; the whole-clip pass within 15."""
    sk, rot, root = _clip("pybvh_bvh_example.bvh")
    p95 = {}
    for mode in ("causal", "whole_clip"):
        rt = Retargeter(sk, RetargetConfig(source_scale=auto_source_scale(sk), mode=mode), mjcf=str(g1_mjcf))
        p95[mode] = rt.retarget(rot, root).limb_check()["limbs"]["right_forearm"]["p95_deg"]
    assert p95["causal"] > 40 and p95["whole_clip"] <= 15.0


def _script():
    spec = importlib.util.spec_from_file_location("retarget_to_g1", REPO / "data_prep" / "retarget_to_g1.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_report_with_velocity_limits_off_fails_on_the_measured_count(tmp_path, g1_mjcf):
    res = _script().main([f"bvh={real(WALK)}", f"out={tmp_path / 'o'}", "velocity_limits=false", "adversarial=0",
                          "sim_clips=0", "render_frames=1", "progress=false", f"mjcf={g1_mjcf}"])  # fmt: skip
    n = res["corpus_checks"]["velocity_violations"]
    assert (
        n > 0 and res["verdict"] == "FAIL" and f"{n} velocity violations" in " ".join(res["verdict_reasons"])
    )
    assert res["joint_check_thresholds"]["vel_factor"] == 1.01


@pytest.mark.usefixtures("one_torch_thread")
def test_deployment_check_counts_the_commanded_motion(tmp_path, g1_mjcf):
    """The check's commanded_* figures are the joint check of the frames the sim was sent:
    measured (not "not measured") on a real run, and a count > 0 fails whatever is waived."""
    from test_runtime_loop import export_tiny_g1_generator

    from proact.inference import load_generator
    from proact.runtime.check import FIGURES, evaluate, reports_of, run_check, thresholds_from
    from proact.runtime.session import synthesize_session

    ckpt = export_tiny_g1_generator(tmp_path / "model.pt")
    res = run_check(load_generator(ckpt, steps=4), synthesize_session(2.0, seed=0), tmp_path / "c",
                    sim_cfg={"meshes": False}, render=False)  # fmt: skip
    rows = {r["id"]: r for r in res["checks"]}
    cj = res["robot"]["commanded_joint_check"]
    assert cj["frames"] == res["exercised"]["frames_simulated"]
    for fid, key in (("commanded_range_violations", "range_violations"), ("commanded_vel_violations",
                     "velocity_violations"), ("commanded_acc_violations", "acc_violations"),
                     ("commanded_self_contact_frames", "self_contact_frames")):  # fmt: skip
        assert fid in FIGURES and rows[fid]["value"] == cj[key] and rows[fid]["status"] in ("pass", "FAIL")
    sim, rt = reports_of(res)
    row = next(
        r
        for r in evaluate(
            sim,
            rt,
            thresholds_from(None),
            substeps=res["substeps"],
            commanded=dict(cj, velocity_violations=3),
            ex=res["exercised"],
            waive=("commanded_vel_violations",),
        )
        if r["id"] == "commanded_vel_violations"
    )
    assert row["status"] == "FAIL" and not row["passed"]
    assert "commanded motion: velocity violations" in (tmp_path / "c" / "REPORT.md").read_text()
