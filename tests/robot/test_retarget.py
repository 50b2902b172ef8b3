"""Human -> G1 retargeting with real mink/MuJoCo: limits, collisions, scaling, errors."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mink")

from proact.errors import ConfigError, RetargetError  # noqa: E402
from proact.motion.rotations import expmap_to_rotmat  # noqa: E402
from proact.motion.skeleton import Skeleton, seg51_skeleton, synthetic_skeleton  # noqa: E402
from proact.robot.retarget import (  # noqa: E402
    RetargetConfig,
    Retargeter,
    adversarial_motion,
)

SK = synthetic_skeleton()


ARMS = [f"{s}{j}" for s in ("Left", "Right") for j in ("Collar", "Shoulder", "Elbow", "Wrist")]


def smooth_motion(sk, T=60, amp=0.35, seed=0, hz=0.8, only=None):
    """Smooth random local rotations around the rest pose, arms lowered (``only``: the
    joints that move)."""
    rng = np.random.default_rng(seed)
    t = np.arange(T)[:, None, None] / 30
    ph = rng.uniform(0, 2 * np.pi, (1, sk.num_joints, 3))
    a = rng.uniform(0.3, 1.0, (1, sk.num_joints, 3)) * amp
    if only is not None:
        a[:, [i for i, n in enumerate(sk.names) if n not in only]] = 0.0
    ex = a * np.sin(2 * np.pi * hz * t + ph)
    ex[:, 0] *= 0.2
    for side, s in (("Left", -1), ("Right", 1)):  # arms down from the T-pose (about +Z fwd)
        if f"{side}Shoulder" in sk.names:
            ex[:, sk.index(f"{side}Shoulder"), 2] += s * 1.2
    root = np.broadcast_to(np.asarray(sk.offsets[0], float), (T, 3)).copy()
    return expmap_to_rotmat(ex), root


@pytest.fixture(scope="module")
def rt(g1_mjcf):
    return Retargeter(SK, RetargetConfig(), mjcf=str(g1_mjcf))


def test_smooth_motion_within_limits(rt):
    rot, root = smooth_motion(SK)
    r = rt.retarget(rot, root)
    assert r.angles.shape == (60, 23) and r.motion().shape == (60, 29)
    assert r.limit_violations == 0 and r.velocity_violations == 0
    assert r.max_penetration <= 0.005
    assert r.ik_error.mean() < 0.05
    g = rt.g1
    assert np.all(r.angles >= g.q_lower - 1e-9) and np.all(r.angles <= g.q_upper + 1e-9)
    assert np.all(np.abs(np.diff(r.angles, axis=0)) * 30 <= g.vel_limit + 1e-6)


def test_tpose_targets_use_robot_proportions(rt):
    rot = np.broadcast_to(np.eye(3), (1, SK.num_joints, 3, 3)).copy()
    root = np.asarray(SK.offsets[0], float)[None]
    tp, _ = rt.targets(rot, root)
    k = rt.frame_names.index
    arm = np.linalg.norm(tp[0, k("left_palm")] - tp[0, k("left_shoulder_roll_link")])
    robot_arm = np.linalg.norm(rt.r_pos[k("left_palm")] - rt.r_pos[k("left_shoulder_roll_link")])
    human_arm = np.linalg.norm(
        SK.rest_positions()[SK.index("LeftHand")] - SK.rest_positions()[SK.index("LeftShoulder")]
    )
    # limb targets follow the human bone directions with the robot's segment lengths: the
    # robot's T-pose elbow offset (~1 mm off the shoulder-palm line) is not reproduced
    assert arm == pytest.approx(robot_arm, rel=5e-3) and abs(arm - human_arm) > 0.1
    assert tp[0, k("left_palm"), 1] > 0.3  # left of the robot (+Y), at its shoulder height
    # the human arm is horizontal; the G1's T-pose arm droops ~1 degree (its own geometry)
    assert tp[0, k("left_palm"), 2] == pytest.approx(rt.r_pos[k("left_shoulder_roll_link"), 2], abs=1e-6)
    assert tp[0, k("left_palm"), 2] == pytest.approx(rt.r_pos[k("left_palm"), 2], abs=0.02)


@pytest.mark.parametrize("seed", [0, 1])
def test_adversarial_midline_crossing(rt, g1_mjcf, seed):
    rot, root = adversarial_motion(SK, 90, seed)
    r = rt.retarget(rot, root)
    assert r.limit_violations == 0 and r.velocity_violations == 0
    assert r.max_penetration <= 0.005 and r.min_self_distance.min() >= -0.005
    # the same motion without avoidance and without the post-check really collides
    raw = Retargeter(SK, RetargetConfig(collision_avoidance=False, max_penetration=1.0), mjcf=str(g1_mjcf))
    assert raw.retarget(rot, root).min_self_distance.min() < -0.005


def test_velocity_limit_binds(rt, g1_mjcf):
    rot, root = smooth_motion(SK, T=40, amp=1.0, hz=3.0, only=ARMS)
    fast = rt.retarget(rot, root)
    assert fast.velocity_violations == 0
    free = Retargeter(SK, RetargetConfig(velocity_limits=False, acc_limit=None), mjcf=str(g1_mjcf)).retarget(
        rot, root
    )
    speed = np.abs(np.diff(free.angles, axis=0)) * 30
    assert (speed > rt.g1.vel_limit).any()  # the limit had something to do
    # the acceleration bound holds except where it contradicts a clearance (counted)
    free_acc = int((np.abs(np.diff(free.angles, 2, axis=0)) * 900 > 80.0 + 1e-6).sum())
    assert fast.acc_violations * 4 < free_acc and fast.max_acc < free.max_acc / 2


def test_tracked_pelvis_yaw_alignment(g1_mjcf):
    T = 45
    heading = np.deg2rad(90)  # source faces +X (its left is -Z) and walks 0.6 m forward
    ex = np.zeros((T, SK.num_joints, 3))
    ex[:, 0, 1] = heading
    for side, s in (("Left", -1), ("Right", 1)):
        ex[:, SK.index(f"{side}Shoulder"), 2] = s * 1.2
    root = np.asarray(SK.offsets[0], float) + np.linspace(0, 0.6, T)[:, None] * np.array([1.0, 0, 0])
    r = Retargeter(SK, RetargetConfig(pelvis="tracked"), mjcf=str(g1_mjcf)).retarget(
        expmap_to_rotmat(ex), root
    )
    d = r.root_pos[-1] - r.root_pos[0]
    assert d[0] > 0.3 and abs(d[1]) < 0.05  # moves along the robot's forward axis, scaled
    assert r.limit_violations == 0 and r.velocity_violations == 0


def test_seg51_preset(g1_mjcf):
    sk = seg51_skeleton()
    rot, root = smooth_motion(sk, T=20)
    r = Retargeter(sk, RetargetConfig(joint_map="seg51"), mjcf=str(g1_mjcf)).retarget(rot, root)
    assert r.limit_violations == 0 and r.ik_error.mean() < 0.06


def test_missing_joint_named(g1_mjcf):
    names = [n if n != "LeftElbow" else "LeftForeArm" for n in SK.names]
    sk = Skeleton(names, list(SK.parents), np.asarray(SK.offsets))
    with pytest.raises(RetargetError, match="LeftElbow"):
        Retargeter(sk, RetargetConfig(), mjcf=str(g1_mjcf))
    with pytest.raises(ConfigError):
        Retargeter(SK, RetargetConfig(joint_map="nope"), mjcf=str(g1_mjcf))
    with pytest.raises(ConfigError):
        Retargeter(
            SK, RetargetConfig(joint_map={"left_foot": "LeftAnkle", "pelvis": "Hips"}), mjcf=str(g1_mjcf)
        )


def test_bad_shapes_and_nan(rt):
    rot, root = smooth_motion(SK, T=5)
    with pytest.raises(RetargetError):
        rt.retarget(rot[:, :3], root)
    rot[2, 3, 0, 0] = np.nan
    with pytest.raises(RetargetError):
        rt.retarget(rot, root)


# ---- corpus script and speed suite on a tiny corpus written here ---------------------


@pytest.fixture(scope="module")
def tiny_corpus(tmp_path_factory):
    from proact.data.clips import Clip, write_clips
    from proact.motion.representation import MotionFormat
    from proact.motion.rotations import rotmat_to_expmap

    root = tmp_path_factory.mktemp("tiny") / "tinyhuman"
    fmt = MotionFormat(SK, name="synthetic")
    rng = np.random.default_rng(0)
    clips = []
    for i, split in enumerate(["train", "train", "val", "test"]):
        rot, pos = smooth_motion(SK, T=30, amp=0.25, seed=i)
        x = fmt.encode(rotmat_to_expmap(rot), pos)
        clips.append(
            Clip(
                f"c{i}",
                split,
                x.astype(np.float32),
                rng.normal(size=(30, 181)).astype(np.float32),
                rng.normal(size=(30, 181)).astype(np.float32),
                label=f"l{i}",
                captions=[f"cap {i}"],
            )
        )
    write_clips(root, clips, corpus="tinyhuman", motion_format=fmt.to_dict(), clip_len=30)
    return root


def test_retarget_corpus_keeps_audio_captions_splits(tiny_corpus, tmp_path, g1_mjcf):
    from proact.data.clips import ClipDataset
    from proact.robot.retarget import RetargetConfig, retarget_corpus

    out = tmp_path / "g1"
    manifest, pairs = retarget_corpus(tiny_corpus, out, RetargetConfig(), mjcf=str(g1_mjcf), progress=False)
    assert manifest["corpus"] == "tinyhuman_g1" and manifest["motion_dim"] == 29
    src, dst = ClipDataset(tiny_corpus, "val"), ClipDataset(out, "val")
    assert np.array_equal(src[0]["audio_user"], dst[0]["audio_user"]) and dst[0]["captions"] == ["cap 2"]
    assert dst[0]["meta"]["retarget"]["limit_violations"] == 0
    assert np.allclose(dst[0]["motion"][:, :23], pairs[2][1].angles, atol=1e-6)


@pytest.mark.slow  # matplotlib 3-D renders: ~10 s on a loaded 2-core machine
def test_retarget_script_writes_trainable_corpus_and_report(tiny_corpus, tmp_path, g1_mjcf, capsys):
    import importlib.util

    from proact.data.clips import ClipDataset
    from proact.robot.g1 import G1MotionFormat

    path = __import__("pathlib").Path(__file__).resolve().parents[2] / "data_prep" / "retarget_to_g1.py"
    spec = importlib.util.spec_from_file_location("retarget_to_g1", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = tmp_path / "tiny_g1"
    args = [
        f"src={tiny_corpus}",
        f"out={out}",
        "adversarial=1",
        "adversarial_frames=40",
        "render_frames=2",
        "progress=false",
        f"mjcf={g1_mjcf}",
    ]
    res = mod.main(args)
    ds = ClipDataset(out, "train")
    assert len(ds) == 2 and ds[0]["motion"].shape == (30, 29)
    assert ds[0]["caption"] == "cap 0" and ds[0]["label"] == "l0"
    assert G1MotionFormat.from_dict(ds.motion_format).dim == 29
    cc = res["corpus_checks"]
    assert cc["frames"] == 120 and cc["limit_violations"] == 0 and cc["velocity_violations"] == 0
    assert cc["frames_penetrating_over_5mm"] == 0 and res["adversarial_checks"]["max_penetration_m"] <= 0.005
    for f in ("REPORT.md", "results.json", "checks.png", "side_by_side.png", "side_by_side_adversarial.png"):
        assert (out / "report" / f).stat().st_size > 0
    capsys.readouterr()
    mod.main(args)  # idempotent: nothing redone
    assert "up to date" in capsys.readouterr().out


def test_retarget_script_bad_input(tmp_path):
    import importlib.util

    from proact.errors import ConfigError, DataError

    path = __import__("pathlib").Path(__file__).resolve().parents[2] / "data_prep" / "retarget_to_g1.py"
    spec = importlib.util.spec_from_file_location("retarget_to_g1", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    with pytest.raises(DataError, match="manifest"):
        mod.main([f"src={tmp_path / 'nothing'}", f"out={tmp_path / 'o'}", "progress=false"])
    with pytest.raises(ConfigError):
        mod.main([f"out={tmp_path / 'o'}"])


def test_speed_suite_retarget(tiny_corpus, tmp_path, g1_mjcf):
    from proact.eval.speed import run_suite

    doc = run_suite(
        "retarget",
        {
            "corpus": str(tiny_corpus),
            "max_clips": 2,
            "repeats": 1,
            "warmup": 0,
            "workers": 1,
            "mjcf": str(g1_mjcf),
            "out_dir": str(tmp_path),
            "progress": False,
        },
    )
    rows = {r["config"]: r for r in doc["result"]["rows"]}
    assert set(rows) == {"full", "baseline"}
    assert rows["full"]["collision_avoidance"] and not rows["baseline"]["collision_avoidance"]
    assert rows["full"]["median_fps_cpu"] > 0 and rows["full"]["range_violations"] == 0
    assert (tmp_path / "results.json").exists() and (tmp_path / "REPORT.md").exists()


def test_bvh_input_seg_layout_60fps_cm(tmp_path, g1_mjcf):
    """A SeG-layout BVH (centimetres, 60 fps) written here -> resampled and retargeted."""
    from proact.data.bvh.clip import BVHMotion
    from proact.data.bvh.parse import read_bvh
    from proact.data.bvh.write import format_bvh
    from proact.motion.skeleton import Skeleton

    sk_cm = Skeleton.from_bvh_header(__import__("proact.motion.skeleton", fromlist=["x"]).seg51_bvh_header())
    rot, root = smooth_motion(sk_cm, T=40, amp=0.2, hz=0.5, only=ARMS)
    path = tmp_path / "clip.bvh"
    path.write_text(format_bvh(BVHMotion.from_rotmats(sk_cm, rot, root, frame_time=1 / 60)))
    motion = read_bvh(path)
    rt = Retargeter(motion.skeleton, RetargetConfig(joint_map="seg51", source_scale=0.01), mjcf=str(g1_mjcf))
    r = rt.retarget_bvh(motion)
    assert r.frames == 20  # 40 frames at 60 fps -> 20 at 30 fps
    assert r.limit_violations == 0 and r.velocity_violations == 0 and r.ik_error.mean() < 0.05


def test_temporal_filter_removes_source_jitter(g1_mjcf):
    from proact.motion.rotations import rotmat_to_expmap

    rot, root = smooth_motion(SK, T=60, amp=0.3, hz=0.5, only=ARMS)
    ex = rotmat_to_expmap(rot) + np.random.default_rng(1).normal(0, 0.04, (60, SK.num_joints, 3))
    noisy = expmap_to_rotmat(ex)
    plain = Retargeter(SK, RetargetConfig(), mjcf=str(g1_mjcf)).retarget(noisy, root)
    filt = Retargeter(SK, RetargetConfig(filter_cutoff_hz=4.0), mjcf=str(g1_mjcf)).retarget(noisy, root)
    jitter = lambda r: np.abs(np.diff(r.angles, 2, axis=0)).mean()  # noqa: E731
    assert jitter(filt) < 0.3 * jitter(plain)  # measured ~0.11
    assert filt.limit_violations == 0 and filt.velocity_violations == 0


@pytest.mark.parametrize("pelvis", ["pinned", "tracked"])
def test_streaming_step_matches_clip(g1_mjcf, pelvis):
    rot, root = smooth_motion(SK, T=20, amp=0.3, only=ARMS)
    root = root + np.linspace(0, 0.2, 20)[:, None] * np.array([0, 0, 1.0])
    # streaming is the causal mode; a clip's default whole-clip pass looks ahead (issue 27)
    rt = Retargeter(SK, RetargetConfig(pelvis=pelvis, mode="causal"), mjcf=str(g1_mjcf))
    clip = rt.retarget(rot, root)
    rt.reset()
    streamed = np.stack([rt.step(rot[t], root[t]) for t in range(20)])
    assert np.allclose(streamed, clip.angles, atol=1e-9)
    assert rt.last["min_self_distance"] == pytest.approx(clip.min_self_distance[-1])
    with pytest.raises(RetargetError):
        rt.step(rot[0, :3], root[0])
