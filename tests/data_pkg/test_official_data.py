"""The authors' G1 BVH hierarchy <-> proact's G1 format (joint angles), against the real MJCF.

Reads the authors' ``hierarchy_g1.bvh`` from ../shared/data/official_proact (never copied into
the repository); the tests that need it skip with the reason when it is absent.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import REPO

from proact.data.bvh.parse import parse_bvh
from proact.data.official.g1_bvh import (
    BVH_JOINT_OF,
    HELPER_EULER_DEG,
    OFFICIAL_JOINTS,
    format_official_bvh,
    motion_from_bvh,
    official_frames,
    read_hierarchy_text,
    read_official_bvh,
    resample_angles,
)
from proact.errors import BVHError, ProactError
from proact.motion.g1_format import G1_23_JOINTS

HIERARCHY = REPO.parent / "shared" / "data" / "official_proact" / "hierarchy_g1.bvh"


@pytest.fixture(scope="module")
def hierarchy() -> str:
    if not HIERARCHY.exists():
        pytest.skip(f"the authors' G1 hierarchy is not at {HIERARCHY}")
    return read_hierarchy_text(HIERARCHY)


@pytest.fixture(scope="module")
def g1(g1_mjcf):
    from proact.robot.g1 import load_g1

    return load_g1(floating=False, proxies=False, meshes=False)


def _mujoco_positions(g1, q: np.ndarray) -> np.ndarray:
    """(T, 23) angles -> (T, 23, 3) MuJoCo body positions of each joint's body, pelvis-relative."""
    import mujoco

    m, d = g1.model, mujoco.MjData(g1.model)
    bodies = [m.jnt_bodyid[m.joint(j).id] for j in G1_23_JOINTS]
    out = np.empty((len(q), len(bodies), 3))
    for t in range(len(q)):
        d.qpos[g1.qadr] = q[t]
        mujoco.mj_kinematics(m, d)
        out[t] = d.xpos[bodies] - d.xpos[m.body("pelvis").id]
    return out


def _bvh_positions(bvh, offsets: np.ndarray | None = None) -> np.ndarray:
    """FK of the parsed BVH (proact's Skeleton FK, metres) in the robot's Z-up pelvis frame,
    at the 23 mapped joints: (T, 23, 3)."""
    skel = bvh.skeleton.scaled(0.01)
    rot = bvh.local_rotmats()
    rot[:, 0] = np.eye(3)  # the pelvis frame: undo the constant Y-up display rotation
    pos = skel.fk(rot, np.zeros((bvh.num_frames, 3)), offsets=offsets)
    idx = [OFFICIAL_JOINTS.index(BVH_JOINT_OF[j]) for j in G1_23_JOINTS]
    return pos[:, idx]


def _mjcf_offsets(g1, bvh) -> np.ndarray:
    """The hierarchy's offsets with every mapped joint moved to its MJCF body position (m),
    helpers, channels and everything else unchanged."""
    q0 = _mujoco_positions(g1, np.zeros((1, 23)))[0]
    target = {BVH_JOINT_OF[j]: q0[k] for k, j in enumerate(G1_23_JOINTS)}
    # the G1-23 has no waist roll/pitch: they sit on its one waist joint
    target["waist_roll"] = target["waist_pitch"] = target["waist_yaw"]
    skel = bvh.skeleton.scaled(0.01)
    r0 = bvh.with_frames(official_frames(np.zeros((1, 23)))).local_rotmats()[0]
    r0[0] = np.eye(3)
    off = skel.offsets.copy()
    wr, wp = np.zeros((len(off), 3, 3)), np.zeros((len(off), 3))
    for i, n in enumerate(OFFICIAL_JOINTS):
        p = skel.parents[i]
        if p < 0:
            wr[i] = r0[i]
            continue
        if n in target:
            off[i] = wr[p].T @ (target[n] - wp[p])
        wp[i] = wp[p] + wr[p] @ off[i]
        wr[i] = wr[p] @ r0[i]
    return off


def _random_angles(g1, n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(g1.q_lower, g1.q_upper, size=(n, len(G1_23_JOINTS)))


def test_angles_bvh_angles_round_trip(hierarchy, g1) -> None:
    q = _random_angles(g1, 40)
    text = format_official_bvh(hierarchy, official_frames(q, root_pos=np.array([[0.1, -0.2, 0.75]] * 40)))
    back = motion_from_bvh(parse_bvh(text))
    # 6 decimals of a degree in the file: 1e-6 deg = 1.7e-8 rad
    np.testing.assert_allclose(back.angles, q, atol=2e-8, rtol=0)
    np.testing.assert_allclose(back.root_pos, [[0.1, -0.2, 0.75]] * 40, atol=1e-7)
    np.testing.assert_allclose(back.root_rot, np.broadcast_to(np.eye(3), (40, 3, 3)), atol=1e-9)
    assert back.vectors().shape == (40, 29)


def test_fk_of_the_hierarchy_matches_mujoco_with_the_mjcf_offsets(hierarchy, g1) -> None:
    """Channels, axes, signs and helper rotations are right: with only the offsets taken from
    the MJCF, BVH FK equals MuJoCo FK at every mapped joint for random in-range angles."""
    q = _random_angles(g1, 60, seed=1)
    bvh = parse_bvh(format_official_bvh(hierarchy, official_frames(q)))
    err = np.linalg.norm(_bvh_positions(bvh, _mjcf_offsets(g1, bvh)) - _mujoco_positions(g1, q), axis=-1)
    assert err.max() < 1e-5, f"max {err.max() * 100:.5f} cm at {G1_23_JOINTS[int(err.max(0).argmax())]}"
    # a swapped sign on one joint is caught
    q_bad = q.copy()
    q_bad[:, G1_23_JOINTS.index("left_elbow_joint")] *= -1
    bad = parse_bvh(format_official_bvh(hierarchy, official_frames(q_bad)))
    err_bad = np.linalg.norm(_bvh_positions(bad, _mjcf_offsets(g1, bvh)) - _mujoco_positions(g1, q), axis=-1)
    assert err_bad.max() > 0.01


def test_the_hierarchys_own_offsets_differ_as_explained(hierarchy, g1) -> None:
    """As written, the hierarchy is not the G1-23's geometry (figures in the module docstring
    and the experiments README); the difference at the hip roll is exactly the helper applied
    before the offset: |R_y(-10.02 deg) o - o|, with o the hip-roll offset."""
    q = _random_angles(g1, 60, seed=2)
    bvh = parse_bvh(format_official_bvh(hierarchy, official_frames(q)))
    err = np.linalg.norm(_bvh_positions(bvh) - _mujoco_positions(g1, q), axis=-1).max(0) * 100
    o = bvh.skeleton.offsets[OFFICIAL_JOINTS.index("left_hip_roll")]
    a = np.deg2rad(HELPER_EULER_DEG["left_hip_roll_parent"][1])
    expected = 2 * abs(np.sin(a / 2)) * np.hypot(o[0], o[2])
    assert err[G1_23_JOINTS.index("left_hip_roll_joint")] == pytest.approx(expected, abs=1e-6)
    assert err[G1_23_JOINTS.index("left_hip_pitch_joint")] < 1e-9  # no helper above it


def test_helper_constants_are_the_mjcf_body_quats(g1) -> None:
    from proact.motion.rotations import euler_to_rotmat, quat_to_rotmat

    m = g1.model
    below = {
        "hip_roll_parent": "hip_roll_link",
        "knee_parent": "knee_link",
        "shoulder_pitch_parent": "shoulder_pitch_link",
        "shoulder_roll_parent": "shoulder_roll_link",
    }
    for helper, zyx in HELPER_EULER_DEG.items():
        side, kind = helper.split("_", 1)
        r_mj = quat_to_rotmat(np.asarray(m.body(f"{side}_{below[kind]}").quat))
        np.testing.assert_allclose(euler_to_rotmat(np.deg2rad(np.array(zyx)), "ZYX"), r_mj, atol=1e-6)


def test_authors_helper_quirk_reads_the_same_angles(hierarchy, g1) -> None:
    """The authors' csv2bvh leaves the right-shoulder helpers at 0 and writes those constants
    on left_hand_thumb_0 (Z, Y, X) and left_hand_middle_0 (X) instead; such a file reads to
    the same G1-23 angles, while off-axis rotation on a hinge that is read is refused."""
    q = _random_angles(g1, 5, seed=3)
    frames = official_frames(q)
    start = {n: 6 + 3 * (i - 1) for i, n in enumerate(OFFICIAL_JOINTS) if i}
    for helper in ("right_shoulder_pitch_parent", "right_shoulder_roll_parent"):
        frames[:, start[helper] : start[helper] + 3] = 0
    frames[:, start["left_hand_thumb_0"]] = 0.0114198554
    frames[:, start["left_hand_thumb_0"] + 2] = -16.0032308
    frames[:, start["left_hand_middle_0"] + 2] = 15.99987616
    np.testing.assert_allclose(
        motion_from_bvh(parse_bvh(format_official_bvh(hierarchy, frames))).angles, q, atol=2e-8
    )
    frames[:, start["right_elbow"] + 2] = 1.0  # X on the right elbow, a Y hinge
    with pytest.raises(BVHError, match="right_elbow"):
        motion_from_bvh(parse_bvh(format_official_bvh(hierarchy, frames)))


def test_reader_resamples_and_refuses_bad_files(hierarchy, tmp_path) -> None:
    q = np.linspace(0, 1, 61)[:, None] * np.full((1, 23), 0.2)
    p = tmp_path / "m60.bvh"
    p.write_text(format_official_bvh(hierarchy, official_frames(q), fps=60))
    m = read_official_bvh(p)
    assert m.source_fps == 60 and m.fps == 30 and m.num_frames == 31
    np.testing.assert_allclose(m.angles, q[::2], atol=2e-8)
    np.testing.assert_allclose(resample_angles(q, 60, 30), q[::2], atol=1e-12)

    other = tmp_path / "other.bvh"
    other.write_text(
        hierarchy.replace("left_knee_parent", "left_knee_helper") + "MOTION\nFrames: 0\nFrame Time: 0.0333\n"
    )
    with pytest.raises(BVHError, match="other.bvh.*not the official G1 hierarchy"):
        read_official_bvh(other)
    empty = tmp_path / "empty.bvh"
    empty.write_text(hierarchy + "MOTION\nFrames: 0\nFrame Time: 0.0333333\n")
    with pytest.raises(BVHError, match="empty.bvh"):
        read_official_bvh(empty)
    nan = tmp_path / "nan.bvh"
    nan.write_text(format_official_bvh(hierarchy, official_frames(q)).replace("0.000000", "nan", 1))
    with pytest.raises(ProactError, match="nan.bvh"):
        read_official_bvh(nan)
    twisted = official_frames(q)
    twisted[3, 6 + 3 * (OFFICIAL_JOINTS.index("left_elbow") - 1)] = 5.0  # Z on a Y hinge
    bad = tmp_path / "twisted.bvh"
    bad.write_text(format_official_bvh(hierarchy, twisted))
    with pytest.raises(BVHError, match="twisted.bvh.*frame 3.*left_elbow"):
        read_official_bvh(bad)


# ---- the layouts and data_prep/prepare_official.py -------------------------------------------


def _write_audio_layout(
    root,
    hierarchy,
    names=("pxb_fixed_scene01_body_pose", "pxb_fixed_scene02_body_pose", "pxb_fixed_scene03_body_pose"),
    seconds=10.0,
    sr=16000,
):
    from proact.audio.wav import write_wav

    rng = np.random.default_rng(0)
    angles = {}
    for n in names:
        t = int(seconds * 30)
        q = 0.3 * np.sin(np.linspace(0, 6, t)[:, None] + rng.uniform(0, 6, 23))
        angles[n] = q
        (root / "motion").mkdir(parents=True, exist_ok=True)
        (root / "motion" / f"{n}.bvh").write_text(format_official_bvh(hierarchy, official_frames(q)))
        idx = n.split("_")[2]
        for side in ("left", "right"):
            write_wav(
                root / "audio" / f"{idx}_audio_{side}.wav",
                (0.1 * rng.standard_normal((1, int(seconds * sr)))).astype(np.float32),
                sr,
            )
        (root / "state").mkdir(parents=True, exist_ok=True)
        (root / "state" / f"{n}.txt").write_text(
            "\n".join(["stand"] * (t // 2) + ["sit"] * (t - t // 2)) + "\n"
        )
    return angles


def test_prepare_official_audio_layout(hierarchy, tmp_path) -> None:
    import importlib.util

    from proact.data.clips import ClipDataset, read_manifest

    spec = importlib.util.spec_from_file_location(
        "prepare_official", REPO / "data_prep" / "prepare_official.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    src = tmp_path / "raw"
    angles = _write_audio_layout(src, hierarchy)
    m = mod.main([f"src={src}", f"out={tmp_path / 'official_audio'}"])
    assert m["motion_format"]["kind"] == "g1_joint_angles" and m["motion_dim"] == 29
    assert {s: v["n_clips"] for s, v in m["splits"].items()} == {"train": 2, "val": 2, "test": 2}
    ds = ClipDataset(tmp_path / "official_audio", "train")
    item = ds[0]
    first = read_manifest(tmp_path / "official_audio")["clips"][0]
    np.testing.assert_allclose(item["motion"][:, :23], angles[first["meta"]["recording"]][:150], atol=1e-6)
    assert item["audio_agent"].shape == (150, 181) and first["meta"]["state"][:3] == [0, 0, 0]

    (src / "state" / "stray.txt").write_text("stand\n")
    with pytest.raises(ProactError, match="stray.txt.*extra file"):
        mod.main([f"src={src}", f"out={tmp_path / 'x'}"])
    (src / "state" / "stray.txt").unlink()
    (src / "audio" / "scene02_audio_right.wav").unlink()
    with pytest.raises(ProactError, match="scene02_audio_right.wav.*missing"):
        mod.main([f"src={src}", f"out={tmp_path / 'x'}"])
    assert not (tmp_path / "x").exists()


def test_prepare_official_text_layout(hierarchy, tmp_path) -> None:
    import importlib.util
    import json

    spec = importlib.util.spec_from_file_location(
        "prepare_official", REPO / "data_prep" / "prepare_official.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    src = tmp_path / "seg"
    (src / "bvh").mkdir(parents=True)
    recs = []
    for label in ("HAND_WAG", "ARMS_REACH"):
        for k in (1, 2, 3):
            q = 0.2 * np.sin(np.linspace(0, 3, 90)[:, None] * k) * np.ones((1, 23))
            (src / "bvh" / f"{label}-{k}.bvh").write_text(
                format_official_bvh(hierarchy, official_frames(q), fps=60)
            )
            recs.append(
                {
                    "file_name": f"{label}-{k}.bvh",
                    "label": label,
                    "annotation_intent": f"intent {label} {k}",
                    "annotation_structure_pose": "pose",
                    "annotation_structure_motion": "motion",
                }
            )
    (src / "text.json").write_text(json.dumps(recs + recs[:1]))  # a verbatim repeat is kept once
    m = mod.main([f"src={src}", f"out={tmp_path / 'official_text'}"])
    assert m["motion_format"]["kind"] == "g1_joint_angles"
    assert {s: v["n_clips"] for s, v in m["splits"].items()} == {"train": 2, "val": 2, "test": 2}
    c = m["clips"][0]
    assert c["captions"] == ["intent ARMS_REACH 1", "pose", "motion"] and c["meta"]["padded_frames"] == 105

    (src / "text.json").write_text(json.dumps(recs[:-1]))
    with pytest.raises(ProactError, match="ARMS_REACH-3.bvh.*no text.json record"):
        mod.main([f"src={src}", f"out={tmp_path / 'y'}"])
    bad = [dict(r) for r in recs]
    bad[2]["label"] = "WAVE"
    (src / "text.json").write_text(json.dumps(bad))
    with pytest.raises(ProactError, match="text.json.*record 2.*label"):
        mod.main([f"src={src}", f"out={tmp_path / 'y'}"])
    bad = [dict(r) for r in recs]
    bad[1]["annotation_intent"] = "different"
    (src / "text.json").write_text(json.dumps(recs + bad[1:2]))
    with pytest.raises(ProactError, match="conflicting annotations"):
        mod.main([f"src={src}", f"out={tmp_path / 'y'}"])
