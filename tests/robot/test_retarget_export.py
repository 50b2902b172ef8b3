"""Issue 27: ``retarget_to_g1.py format=npz|csv|official_bvh`` -- the authors' joint CSV and
G1-hierarchy BVH beside the npz, each read back to the same angles."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from proact.data.official.g1_bvh import read_official_bvh
from proact.errors import ConfigError, DataError
from proact.motion.g1_format import G1_23_JOINTS
from proact.robot.retarget.export import (
    CSV_HEADER,
    CSV_JOINTS,
    parse_formats,
    read_joint_csv,
    write_joint_csv,
)

REPO = Path(__file__).resolve().parents[2]
SHARED = REPO.parent / "shared" / "data"
HIERARCHY = SHARED / "official_proact" / "hierarchy_g1.bvh"
WALK = SHARED / "bvh" / "pymo_AV_8Walk_Meredith.bvh"


def _script():
    spec = importlib.util.spec_from_file_location("retarget_to_g1", REPO / "data_prep" / "retarget_to_g1.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_csv_layout_is_the_authors_and_round_trips(tmp_path):
    rng = np.random.default_rng(0)
    angles, root = rng.uniform(-1, 1, (7, 23)), rng.normal(0, 0.1, (7, 3)) + [0, 0, 0.79]
    quat = rng.normal(size=(7, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    p = write_joint_csv(tmp_path / "m.csv", angles, root, quat)
    header = p.read_text().splitlines()[0].split(",")
    # the authors' solver.py: frame_idx, 7 floating-base dofs, then the 29-DoF + hands model's joints
    assert header[:9] == [
        "frame_idx",
        *(f"floating_base_joint_dof_{i}" for i in range(1, 8)),
        "left_hip_pitch_joint",
    ]
    assert len(header) == 1 + 7 + 43 and header[8 + 12 : 8 + 15] == [
        "waist_yaw_joint",
        "waist_roll_joint",
        "waist_pitch_joint",
    ]
    assert header[-1] == "right_hand_index_1_joint" and set(G1_23_JOINTS) <= set(CSV_JOINTS)
    back = read_joint_csv(p)
    assert np.array_equal(back["angles"], angles) and np.array_equal(back["root_pos"], root)
    assert np.array_equal(back["root_quat"], quat) and (back["extra"] == 0).all()
    assert back["frame_idx"].tolist() == list(range(7))


def test_bad_csv_names_the_file(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("frame,a,b\n0,1,2\n")
    with pytest.raises(DataError, match="bad.csv.*header"):
        read_joint_csv(bad)
    short = tmp_path / "short.csv"
    short.write_text(",".join(CSV_HEADER) + "\n0,1,2\n")
    with pytest.raises(DataError, match="short.csv"):
        read_joint_csv(short)
    with pytest.raises(ConfigError, match="unknown"):
        parse_formats("fbx")
    assert parse_formats("all") == parse_formats("csv,official_bvh") == ["npz", "csv", "official_bvh"]
    assert parse_formats("npz") == ["npz"]


def test_format_all_writes_three_files_that_read_back_to_the_same_angles(tmp_path, g1_mjcf):
    pytest.importorskip("mink")
    for p in (WALK, HIERARCHY):
        if not p.exists():
            pytest.skip(f"{p} not present (see ../shared/data/README.md)")
    out = tmp_path / "o"
    res = _script().main([f"bvh={WALK}", f"out={out}", "format=all", f"hierarchy={HIERARCHY}", "adversarial=0",
                          "sim_clips=0", "render_frames=1", "progress=false", f"mjcf={g1_mjcf}"])  # fmt: skip
    assert res["outputs"] == ["g1_motion.npz", "g1_motion.csv", "g1_motion_official.bvh"]
    npz = np.load(out / "g1_motion.npz")
    csv = read_joint_csv(out / "g1_motion.csv")
    assert np.array_equal(csv["angles"], npz["angles"]) and np.array_equal(csv["root_pos"], npz["root_pos"])
    official = read_official_bvh(out / "g1_motion_official.bvh")
    # the BVH holds degrees with 6 decimals: 1e-6 deg
    assert official.angles.shape == npz["angles"].shape
    assert np.abs(official.angles - npz["angles"]).max() < 1e-7
    assert np.abs(official.root_pos - npz["root_pos"]).max() < 1e-7


def test_format_errors_are_typed(tmp_path, g1_mjcf):
    with pytest.raises(ConfigError, match="hierarchy_g1.bvh.*does not exist"):
        _script().main([f"bvh={WALK}", f"out={tmp_path / 'o'}", "format=official_bvh",
                        f"hierarchy={tmp_path / 'missing.bvh'}", "adversarial=0", "sim_clips=0",
                        "progress=false", f"mjcf={g1_mjcf}"])  # fmt: skip
    with pytest.raises(ConfigError, match="for bvh= input"):
        _script().main([f"src={tmp_path}", f"out={tmp_path / 'o2'}", "format=csv"])
