"""Issue 27: Poser/DAZ names, case-insensitive preset matching, a closest-preset hint that
counts what differs. The files are written here from a public BVH file by renaming joints."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mink")

from proact.data.bvh.clip import BVHMotion  # noqa: E402
from proact.data.bvh.parse import read_bvh  # noqa: E402
from proact.data.bvh.write import write_bvh  # noqa: E402
from proact.errors import RetargetError  # noqa: E402
from proact.robot.joint_maps import PRESETS, detect_joint_map  # noqa: E402
from proact.robot.reexport import rename  # noqa: E402
from proact.robot.retarget import RetargetConfig, Retargeter  # noqa: E402
from proact.robot.retarget.source import at_retarget_fps, auto_source_scale  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
CMU = REPO.parent / "shared" / "data" / "bvh" / "pybvh_cmu_12_01_walk.bvh"

#: the CMU walk's joints under Poser/DAZ names (the joints between keep theirs)
POSER = {"Hips": "hip", "LowerBack": "abdomen", "Spine": "abdomen2", "Spine1": "chest", "Neck": "neck",
         "Neck1": "neck1", "Head": "head"} | {
    f"{S}{a}": f"{s}{b}" for S, s in (("Left", "l"), ("Right", "r"))
    for a, b in (("Shoulder", "Collar"), ("Arm", "Shldr"), ("ForeArm", "ForeArm"), ("Hand", "Hand"),
                 ("UpLeg", "Thigh"), ("Leg", "Shin"), ("Foot", "Foot"), ("ToeBase", "Toe"))} | {
    "LHipJoint": "lButtock", "RHipJoint": "rButtock"}  # fmt: skip


@pytest.fixture(scope="module")
def cmu():
    if not CMU.exists():
        pytest.skip(f"{CMU} not present (public third-party BVH, see ../shared/data/README.md)")
    m = at_retarget_fps(read_bvh(CMU))
    return m.skeleton, m.local_rotmats()[:90], m.root_positions()[:90]


def _written(tmp_path, name, sk, rot, root):
    """The motion written to a BVH file under ``name`` and read back (what a user's file is)."""
    path = tmp_path / f"{name}.bvh"
    write_bvh(path, BVHMotion.from_rotmats(sk, rot, root, frame_time=1 / 30))
    m = read_bvh(path)
    assert [n for n in m.skeleton.names] == list(sk.names)
    return m.skeleton, m.local_rotmats(), m.root_positions()


def _retarget(g1_mjcf, sk, rot, root):
    rt = Retargeter(sk, RetargetConfig(source_scale=auto_source_scale(sk)), mjcf=str(g1_mjcf))
    return rt, rt.retarget(rot, root)


@pytest.mark.parametrize("variant", ["poser", "mixamo_lower"])
def test_renamed_files_retarget_with_defaults_alone(tmp_path, g1_mjcf, cmu, variant):
    sk, rot, root = cmu
    new = rename(sk, POSER) if variant == "poser" else rename(sk, lambda n: "mixamorig:" + n.lower())
    s, r, p = _written(tmp_path, variant, new, rot, root)
    rt, res = _retarget(g1_mjcf, s, r, p)
    assert rt.map.name == ("poser" if variant == "poser" else "mixamo")
    assert rt.side_problems == [] and rt.axes_problems == []
    lc = res.limb_check()
    assert lc["verdict"] == "PASS" and lc["worst_p95_deg"] <= 15.0, lc
    # the same motion as the original names give
    _, orig = _retarget(g1_mjcf, sk, rot, root)
    assert float(np.sqrt(((res.angles - orig.angles) ** 2).mean())) < 0.01


def test_matching_ignores_case(cmu):
    sk = cmu[0]
    assert detect_joint_map(rename(sk, str.upper)) == detect_joint_map(rename(sk, str.lower)) == "cmu"
    assert (
        detect_joint_map(rename(sk, POSER))
        == detect_joint_map(rename(rename(sk, POSER), str.upper))
        == "poser"
    )


def test_closest_preset_counts_what_differs(cmu):
    """A Poser file lacking one joint: the hint names poser and that joint (it used to say
    mixamo, whose missing prefix counted as one item while the joints were not compared)."""
    sk = rename(cmu[0], POSER | {"LeftLeg": "lCalf"})
    with pytest.raises(RetargetError) as e:
        detect_joint_map(sk)
    assert "closest 'poser' lacks ['lShin']" in str(e.value)
    # a Mixamo-named file without its prefix: the hint counts the prefix as one difference
    sk = rename(cmu[0], lambda n: n.replace("LowerBack", "Lumbar").replace("Spine1", "Chest"))
    assert detect_joint_map(sk) == "arm_forearm"


def test_every_preset_is_documented_with_an_example_file_name():
    import proact.robot.joint_maps as jm

    rows = [line for line in jm.__doc__.splitlines() if line.strip()]
    for name in PRESETS:
        row = next((r for r in rows if r.split()[0] == name), None)
        assert row is not None and (".bvh" in row or "clips" in row), name
