"""Retargeting reads the file: joint maps, axes, rest poses, limb-direction check, report.

Real BVH files come from ../shared/data/bvh/ (skipped with a reason where absent); the
re-exports of one motion with another rest pose, up axis and naming are written here.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mink")

from proact.data.bvh.clip import BVHMotion  # noqa: E402
from proact.data.bvh.convert import resample  # noqa: E402
from proact.data.bvh.parse import read_bvh  # noqa: E402
from proact.data.bvh.write import write_bvh  # noqa: E402
from proact.errors import BVHError, ConfigError  # noqa: E402
from proact.motion.skeleton import seg51_skeleton, synthetic_skeleton  # noqa: E402
from proact.robot.joint_maps import detect_joint_map, parse_map_arg, resolve_joint_map  # noqa: E402
from proact.robot.limbs import limb_direction_errors, summarize_limb_errors  # noqa: E402
from proact.robot.reexport import Y_UP_TO_Z_UP, axis_rotation, change_up, rename, turn_rest  # noqa: E402
from proact.robot.retarget import RetargetConfig, Retargeter  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
BVH_DIR = REPO.parent / "shared" / "data" / "bvh"
REAL = {"mocapbank.bvh": ("shoulder_elbow", "y", "z"), "pybvh_bvh_example.bvh": ("beat", "z", "y"),
        "pybvh_cmu_12_01_walk.bvh": ("cmu", "y", "z"), "pymo_AV_8Walk_Meredith.bvh": ("arm_forearm", "y", "z")}  # fmt: skip


def real(name: str) -> Path:
    p = BVH_DIR / name
    if not p.exists():
        pytest.skip(f"{p} not present (public third-party BVH, see ../shared/data/README.md)")
    return p


def _script():
    spec = importlib.util.spec_from_file_location("retarget_to_g1", REPO / "data_prep" / "retarget_to_g1.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _walkish(sk, T=90, seed=0):
    """Arm and leg swings around a lowered-arm pose on a T-pose Y-up skeleton."""
    from proact.motion.rotations import expmap_to_rotmat

    t = np.arange(T)[:, None] / 30
    ex = np.zeros((T, sk.num_joints, 3))
    for side, s in (("Left", -1), ("Right", 1)):
        ex[:, sk.index(f"{side}Shoulder"), 2] = s * 1.1
        ex[:, sk.index(f"{side}Shoulder"), 0] = 0.5 * np.sin(
            2 * np.pi * 0.7 * t[:, 0] + seed + (s > 0) * np.pi
        )
        ex[:, sk.index(f"{side}Elbow"), 1] = -s * (0.4 + 0.3 * np.sin(2 * np.pi * 0.5 * t[:, 0]))
        ex[:, sk.index(f"{side}Hip"), 0] = 0.35 * np.sin(2 * np.pi * 0.7 * t[:, 0] + (s < 0) * np.pi)
        ex[:, sk.index(f"{side}Knee"), 0] = 0.3 * (1 + np.sin(2 * np.pi * 0.7 * t[:, 0] + (s < 0) * np.pi))
    root = np.broadcast_to(np.asarray(sk.offsets[0], float), (T, 3)).copy()
    return expmap_to_rotmat(ex), root


# ---- joint maps and axes ------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(REAL))
def test_real_files_detect_preset_and_axes(name, g1_mjcf):
    m = read_bvh(real(name))
    preset, up, fwd = REAL[name]
    assert detect_joint_map(m.skeleton) == preset
    rt = Retargeter(m.skeleton, RetargetConfig(source_scale=0.01), mjcf=str(g1_mjcf))
    assert (rt.axes.up, rt.axes.forward) == (up, fwd)
    assert rt.side_problems == [] and rt.axes_problems == []


def test_presets_on_builtin_and_renamed_skeletons():
    assert detect_joint_map(synthetic_skeleton()) == "synthetic"
    assert detect_joint_map(seg51_skeleton()) == "seg51"
    m = read_bvh(real("pymo_AV_8Walk_Meredith.bvh"))
    mix = rename(m.skeleton, lambda n: "mixamorig:" + n)
    r = resolve_joint_map(mix)
    assert r.name == "mixamo" and r.joints["left_elbow_link"] == "mixamorig:LeftForeArm"
    assert "mixamorig:LeftToeBase" in r.unmapped


def test_map_arguments_files_and_upper_body(tmp_path, g1_mjcf):
    with pytest.raises(ConfigError, match="double quotes"):
        parse_map_arg("{'pelvis': 'Hips'}")
    with pytest.raises(ConfigError, match="neither"):
        parse_map_arg("cmuu")
    sk = synthetic_skeleton()
    f = tmp_path / "map.json"
    f.write_text(json.dumps({"base": "synthetic", "left_palm": "LeftWrist", "left_knee_link": None,
                             "right_knee_link": None, "left_ankle_roll_link": None, "right_ankle_roll_link": None,
                             "left_hip_roll_link": None, "right_hip_roll_link": None,
                             "hip_joints": ["LeftHip", "RightHip"]}))  # fmt: skip
    r = resolve_joint_map(sk, parse_map_arg(str(f)))
    assert (
        r.upper_body_only and r.joints["left_palm"] == "LeftWrist" and r.hip_joints == ("LeftHip", "RightHip")
    )
    rot, root = _walkish(sk, 30)
    rt = Retargeter(sk, RetargetConfig(joint_map=parse_map_arg(str(f))), mjcf=str(g1_mjcf))
    check = rt.retarget(rot, root).limb_check()
    assert set(check["not_measured"]) == {f"{s}_{b}" for s in ("left", "right") for b in ("thigh", "shin")}
    assert set(check["limbs"]) == {f"{s}_{b}" for s in ("left", "right") for b in ("upper_arm", "forearm")}
    bad = tmp_path / "bad.json"
    bad.write_text("{'pelvis': 'Hips'}")
    with pytest.raises(ConfigError, match="bad.json"):
        resolve_joint_map(sk, parse_map_arg(str(bad)))
    with pytest.raises(ConfigError, match="left_foot"):
        resolve_joint_map(sk, {"base": "synthetic", "left_foot": "LeftAnkle"})


# ---- the limb-direction check -----------------------------------------------------------------


def test_limb_check_measures_and_fails_on_nothing():
    h = {"left_upper_arm": np.array([[0, 0, -1.0], [0, 0, -1.0]])}
    r = {"left_upper_arm": np.array([[0, 0, -1.0], [np.sin(0.5), 0, -np.cos(0.5)]])}
    e = limb_direction_errors(h, r)
    assert np.allclose(e["left_upper_arm"], [0.0, np.degrees(0.5)])
    s = summarize_limb_errors(e, threshold_deg=25.0)
    assert s["verdict"] == "FAIL" and "left_upper_arm" in s["failures"][0]  # p95 ~27.3 deg
    assert summarize_limb_errors(e, threshold_deg=30.0)["verdict"] == "PASS"
    assert summarize_limb_errors({})["verdict"] == "FAIL"
    assert summarize_limb_errors({"left_thigh": np.array([np.nan])})["verdict"] == "FAIL"


# ---- rest pose, up axis and naming: one world motion, one robot motion -----------------------


def _variants(sk, rot, root, arm="Shoulder", leg="Hip"):
    down = {f"Left{arm}": axis_rotation("z", -80), f"Right{arm}": axis_rotation("z", 80),
            f"Left{leg}": axis_rotation("z", 15), f"Right{leg}": axis_rotation("z", -15)}  # fmt: skip
    out = {"original": (sk, rot, root), "arms_down_splayed": turn_rest(sk, rot, root, down),
           "z_up": change_up(sk, rot, root, Y_UP_TO_Z_UP)}  # fmt: skip
    s, r, p = turn_rest(
        *change_up(sk, rot, root, Y_UP_TO_Z_UP),
        {k: Y_UP_TO_Z_UP @ v @ Y_UP_TO_Z_UP.T for k, v in down.items()},
    )
    out["all_three_mixamo"] = (rename(s, lambda n: "mixamorig:" + n), r, p)
    return out


def _through_bvh(tmp_path, name, sk, rot, root):
    path = tmp_path / f"{name}.bvh"
    write_bvh(path, BVHMotion.from_rotmats(sk, rot, root, frame_time=1 / 30))
    m = read_bvh(path)
    return m.skeleton, m.local_rotmats(), m.root_positions()


def _agree(tmp_path, g1_mjcf, sk, rot, root, scale, arm, leg, max_p95):
    angles, checks = {}, {}
    for name, (s, r, p) in _variants(sk, rot, root, arm, leg).items():
        s, r, p = _through_bvh(tmp_path, name, s, r, p)
        rt = Retargeter(s, RetargetConfig(source_scale=scale), mjcf=str(g1_mjcf))
        res = rt.retarget(r, p)
        angles[name], checks[name] = res.angles, res.limb_check()
        assert res.limit_violations == 0 and res.velocity_violations == 0 and res.collision_frames == 0
        assert rt.side_problems == [] and rt.axes_problems == []
    for name, a in angles.items():
        rms = float(np.sqrt(((a - angles["original"]) ** 2).mean()))
        assert rms <= 0.05, f"{name}: {rms:.3f} rad RMS from the original"
        assert checks[name]["verdict"] == "PASS" and checks[name]["worst_p95_deg"] <= max_p95, (
            name,
            checks[name],
        )
    return angles


def test_reexports_of_a_written_motion_agree(tmp_path, g1_mjcf):
    sk = synthetic_skeleton()
    rot, root = _walkish(sk)
    _agree(tmp_path, g1_mjcf, sk, rot, root, 1.0, "Shoulder", "Hip", 15.0)


def test_reexports_of_a_real_walk_agree(tmp_path, g1_mjcf):
    m = resample(read_bvh(real("pymo_AV_8Walk_Meredith.bvh")), 30)
    sl = slice(0, 120)
    _agree(
        tmp_path,
        g1_mjcf,
        m.skeleton,
        m.local_rotmats()[sl],
        m.root_positions()[sl],
        0.01,
        "Arm",
        "UpLeg",
        15.0,
    )


def test_arms_down_rest_was_wrong_under_the_tpose_assumption(g1_mjcf):
    """The same world pose from an arms-down rest: the robot arm follows the world bone."""
    sk = synthetic_skeleton()
    rot, root = _walkish(sk, 20)
    s, r, p = turn_rest(
        sk, rot, root, {"LeftShoulder": axis_rotation("z", -80), "RightShoulder": axis_rotation("z", 80)}
    )
    assert (
        np.abs(r[:, s.index("LeftShoulder")] - rot[:, sk.index("LeftShoulder")]).max() > 0.5
    )  # locals differ
    a = Retargeter(sk, RetargetConfig(), mjcf=str(g1_mjcf)).retarget(rot, root)
    b = Retargeter(s, RetargetConfig(), mjcf=str(g1_mjcf)).retarget(r, p)
    assert np.sqrt(((a.angles - b.angles) ** 2).mean()) < 0.05


# ---- the pelvis frame -------------------------------------------------------------------------


def test_pinned_pelvis_removes_the_source_pelvis_tilt(g1_mjcf):
    """A source bending 35 deg forward at the hips, every joint below the pelvis as before:
    in the pelvis frame the human limbs are unchanged, so is the pinned robot; the heading
    frame (yaw only) sees different world directions and moves the robot."""
    sk = synthetic_skeleton()
    rot, root = _walkish(sk, 45)
    tilted = rot.copy()
    tilted[:, 0] = axis_rotation("x", 35) @ rot[:, 0]  # +x is the source's left: a forward pitch
    out = {}
    for frame in ("pelvis", "heading"):
        rt = Retargeter(sk, RetargetConfig(limb_frame=frame), mjcf=str(g1_mjcf))
        out[frame] = rt.retarget(rot, root), rt.retarget(tilted, root)
    a, b = out["pelvis"]
    for limb, d in a.human_limb_dirs.items():
        assert np.allclose(d, b.human_limb_dirs[limb], atol=1e-9), limb
    assert np.sqrt(((a.angles - b.angles) ** 2).mean()) < 0.01
    assert b.limb_check()["verdict"] == "PASS" and b.limb_check()["worst_p95_deg"] <= 15.0
    c, d = out["heading"]
    assert np.sqrt(((c.angles - d.angles) ** 2).mean()) > 0.1
    with pytest.raises(ConfigError, match="limb_frame"):
        Retargeter(sk, RetargetConfig(limb_frame="world"), mjcf=str(g1_mjcf))


def test_real_crouch_legs_follow_the_pelvis(g1_mjcf):
    """mocapbank.bvh crouches with the pelvis pitched ~50 deg for 7 s: the legs stay within
    15 deg of the human's in the pelvis frame (26 deg in the heading frame before)."""
    m = resample(read_bvh(real("mocapbank.bvh")), 30)
    rt = Retargeter(m.skeleton, RetargetConfig(source_scale=0.01), mjcf=str(g1_mjcf))
    res = rt.retarget(m.local_rotmats(), m.root_positions())
    limbs = res.limb_check()["limbs"]
    for s in ("left", "right"):
        for b in ("thigh", "shin"):
            assert limbs[f"{s}_{b}"]["p95_deg"] <= 15.0, (s, b, limbs[f"{s}_{b}"])
    assert res.limit_violations == res.velocity_violations == res.collision_frames == 0


# ---- wrong maps and wrong axes make the report FAIL ------------------------------------------


def test_wrong_map_and_wrong_axes_fail(tmp_path, g1_mjcf):
    sk = synthetic_skeleton()
    rot, root = _walkish(sk, 60)
    path = tmp_path / "clip.bvh"
    write_bvh(path, BVHMotion.from_rotmats(sk, rot, root, frame_time=1 / 30))
    mod = _script()
    base = [
        f"bvh={path}",
        "adversarial=0",
        "sim_clips=0",
        "render_frames=2",
        "progress=false",
        f"mjcf={g1_mjcf}",
    ]
    ok = mod.main(base + [f"out={tmp_path / 'ok'}"])
    assert ok["verdict"] == "PASS", ok["verdict_reasons"]
    swapped = {"base": "synthetic"} | {f"{a}_{j}": f"{b.capitalize()}{n}" for a, b in (("left", "right"), ("right", "left"))
                                       for j, n in (("shoulder_roll_link", "Shoulder"), ("elbow_link", "Elbow"), ("palm", "Hand"),
                                                    ("hip_roll_link", "Hip"), ("knee_link", "Knee"), ("ankle_roll_link", "Ankle"))}  # fmt: skip
    bad_map = mod.main(base + [f"out={tmp_path / 'swap'}", f"joint_map={json.dumps(swapped)}"])
    assert bad_map["verdict"] == "FAIL" and any("source's right" in w for w in bad_map["verdict_reasons"])
    bad_up = mod.main(base + [f"out={tmp_path / 'up'}", "source_up=z", "source_forward=x"])
    assert bad_up["verdict"] == "FAIL" and any("from up" in w for w in bad_up["verdict_reasons"])
    report = (tmp_path / "up" / "report" / "REPORT.md").read_text()
    assert "Verdict: FAIL" in report and "left_upper_arm" in report and "Unmapped joints" in report


# ---- the script: long clips, real files, bad input ----------------------------------------------


def test_script_long_seg_clip_and_zero_frames(tmp_path, g1_mjcf):
    """IndexError regression: a SeG-style clip longer than the 150-frame adversarial clip."""
    from proact.motion.skeleton import Skeleton, seg51_bvh_header

    sk = Skeleton.from_bvh_header(seg51_bvh_header())
    rot, root = _walkish(sk, 200)
    path = tmp_path / "seg.bvh"
    write_bvh(path, BVHMotion.from_rotmats(sk, rot, root, frame_time=1 / 30))
    res = _script().main([f"bvh={path}", f"out={tmp_path / 'o'}", "adversarial=1", "sim_clips=0", "progress=false",
                          f"mjcf={g1_mjcf}"])  # fmt: skip
    assert res["corpus_checks"]["frames"] == 200 and res["adversarial_checks"]["frames"] == 150
    assert (
        res["joint_map"] == "seg51"
        and (tmp_path / "o" / "report" / "side_by_side_adversarial.png").stat().st_size > 0
    )
    text = path.read_text().split("MOTION")[0] + "MOTION\nFrames: 0\nFrame Time: 0.033333\n"
    empty = tmp_path / "empty.bvh"
    empty.write_text(text)
    with pytest.raises(BVHError, match="empty.bvh.*no frames"):
        _script().main([f"bvh={empty}", f"out={tmp_path / 'e'}", "progress=false", f"mjcf={g1_mjcf}"])
    proc = subprocess.run([sys.executable, str(REPO / "data_prep" / "retarget_to_g1.py"), f"bvh={empty}",
                           f"out={tmp_path / 'e'}", f"mjcf={g1_mjcf}"], capture_output=True, text=True)  # fmt: skip
    assert proc.returncode == 2 and proc.stderr.strip().splitlines()[-1].startswith("error:")
    assert "Traceback" not in proc.stderr


@pytest.mark.slow
@pytest.mark.parametrize("name", ["mocapbank.bvh", "pybvh_bvh_example.bvh"])
def test_script_on_real_file(tmp_path, g1_mjcf, name):
    res = _script().main([f"bvh={real(name)}", f"out={tmp_path / 'o'}", "adversarial=1", "sim_clips=0",
                          "progress=false", f"mjcf={g1_mjcf}"])  # fmt: skip
    assert res["joint_map"] == REAL[name][0]
    assert set(res["limb_check"]["limbs"]) == {f"{s}_{b}" for s in ("left", "right")
                                               for b in ("upper_arm", "forearm", "thigh", "shin")}  # fmt: skip
    assert res["corpus_checks"]["limit_violations"] == 0 and res["corpus_checks"]["frames_in_collision"] == 0
    assert (tmp_path / "o" / "report" / "side_by_side.png").stat().st_size > 5000


def test_speed_suite_on_a_real_file_counts_qp_solves(tmp_path, g1_mjcf):
    from proact.eval.speed import run_suite

    f = real("pybvh_bvh_example.bvh")
    doc = run_suite("retarget", {"bvh": str(f), "repeats": 1, "warmup": 0, "configs": ["full"],
                                 "mjcf": str(g1_mjcf), "out_dir": str(tmp_path), "progress": False})  # fmt: skip
    row = doc["result"]["rows"][0]
    m = resample(read_bvh(f), 30)
    rt = Retargeter(m.skeleton, RetargetConfig(source_scale=0.01), mjcf=str(g1_mjcf))
    res = rt.retarget(m.local_rotmats(), m.root_positions())
    # one solve per frame, the first frame's first_frame_iterations, relaxed solves on top
    assert res.qp_solves >= res.frames - 1 + rt.cfg.first_frame_iterations
    assert row["qp_solves_per_frame"] == pytest.approx(res.qp_solves / res.frames)
    assert doc["result"]["summary"]["target_fps"] == 1000.0 and row["median_fps_cpu"] > 0
