"""BVH input as real exporters write it, and bad input downstream of the parser (issue 13).

Exporter variants (``ZPosition``, lower-case channels, named End Sites) are fixtures written
here. The four public files in ``../shared/data/bvh/`` and the authors' G1 hierarchy are read
from where they lie (never copied); the tests that need them skip with the reason when absent.
"""

from __future__ import annotations

import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from proact.data.bvh.clip import MAX_FRAMES, BVHMotion
from proact.data.bvh.convert import bvh_to_vectors, resample
from proact.data.bvh.parse import parse_bvh, read_bvh, read_bvh_hierarchy
from proact.data.bvh.write import format_bvh
from proact.errors import BVHError, MotionError
from proact.motion.representation import MotionFormat
from proact.motion.rotations import expmap_to_rotmat
from proact.motion.skeleton import seg51_skeleton

SHARED = Path(__file__).resolve().parents[3] / "shared" / "data"
REAL = sorted((SHARED / "bvh").glob("*.bvh")) if (SHARED / "bvh").is_dir() else []
G1_HIERARCHY = SHARED / "official_proact" / "hierarchy_g1.bvh"

SMALL = """HIERARCHY
ROOT Hips
{
  OFFSET 0.0 90.0 0.0
  CHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation
  JOINT Spine
  {
    OFFSET 0.0 10.0 0.0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT Arm
    {
      OFFSET 20.0 0.0 0.0
      CHANNELS 3 Yrotation Xrotation Zrotation
      End Site
      {
        OFFSET 30.0 0.0 0.0
      }
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.0333333
1.0 90.0 2.0 0.0 0.0 0.0 0.0 0.0 0.0 10.0 0.0 0.0
0.0 90.0 0.0 0.0 0.0 0.0 90.0 0.0 0.0 0.0 0.0 90.0
0.0 91.0 0.0 5.0 0.0 0.0 45.0 0.0 0.0 0.0 0.0 45.0
"""


def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _zero_frames(text: str) -> str:
    head = text.split("MOTION")[0]
    return head + "MOTION\nFrames: 0\nFrame Time: 0.0333333\n"


# ---------------------------------------------------------------- exporter variants
def test_channel_names_in_any_case_read_as_the_canonical_ones(tmp_path):
    # ZPosition (capital P) and all-lower-case names, as some exporters write them
    text = SMALL.replace(
        "CHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation",
        "CHANNELS 6 XPosition YPosition ZPosition xrotation yrotation zrotation",
    ).replace("CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 3 ZROTATION XRotation yRotation")
    assert "ZPosition" in text and "xrotation" in text
    m = read_bvh(_write(tmp_path, "case.bvh", text))
    ref = parse_bvh(SMALL)
    assert m.channels == ref.channels
    np.testing.assert_array_equal(m.positions(), ref.positions())
    # a misspelt channel is still refused, named as written
    with pytest.raises(BVHError, match=r"line 5: unknown channel 'Xpos'"):
        parse_bvh(text.replace("XPosition", "Xpos"), "case.bvh")


def test_named_end_sites_are_accepted(tmp_path):
    text = SMALL.replace("      End Site\n", "      End Site Arm_End\n")
    assert "End Site Arm_End" in text
    m = read_bvh(_write(tmp_path, "named_end.bvh", text))
    np.testing.assert_array_equal(m.skeleton.end_sites[2], [30.0, 0.0, 0.0])
    # and re-written in the plain form, which reads back the same
    again = parse_bvh(format_bvh(m))
    np.testing.assert_array_equal(again.frames, m.frames)
    # the name must sit on the End Site line: a stray token elsewhere is still an error
    with pytest.raises(BVHError, match=r"line 15: expected '\{', found 'Arm_End'"):
        parse_bvh(text.replace("End Site Arm_End\n", "End Site\nArm_End\n"), "named_end.bvh")


# ---------------------------------------------------------------- Frames: 0
def test_zero_frame_file_loads_but_every_motion_consumer_refuses_it(tmp_path):
    p = _write(tmp_path, "empty_motion.bvh", _zero_frames(SMALL))
    m = read_bvh(p)
    assert m.num_frames == 0 and m.skeleton.names == ["Hips", "Spine", "Arm"]
    with pytest.raises(BVHError, match=r"empty_motion\.bvh: retarget needs at least 1 frame.*Frames: 0"):
        m.require_frames("retarget")
    with pytest.raises(BVHError, match=r"empty_motion\.bvh: resample needs at least 1 frame"):
        resample(m, 15)
    with pytest.raises(BVHError, match=r"empty_motion\.bvh: bvh_to_vectors needs at least 1 frame"):
        bvh_to_vectors(m)
    one = parse_bvh(SMALL, p)
    assert one.require_frames("retarget") is one
    with pytest.raises(BVHError, match="needs at least 4 frame"):
        one.require_frames("a 4-frame window", minimum=4)


# ---------------------------------------------------------------- absurd timing and sizes
@pytest.mark.parametrize(
    "value, message",
    [
        ("2.0", r"line 23: frame time 2\.0 s is over 1\.0 s per frame"),
        ("nan", r"line 23: frame time must be a positive number, got 'nan'"),
        ("-0.01", r"line 23: frame time must be a positive number"),
        ("inf", r"line 23: frame time must be a positive number"),
    ],
)
def test_absurd_frame_time_is_refused_with_the_line(tmp_path, value, message):
    p = _write(tmp_path, "time.bvh", SMALL.replace("Frame Time: 0.0333333", f"Frame Time: {value}"))
    with pytest.raises(BVHError, match=message) as info:
        read_bvh(p)
    assert info.value.path == str(p)


def test_frame_count_over_the_cap_is_refused_before_reading_rows(tmp_path):
    p = _write(tmp_path, "huge.bvh", SMALL.replace("Frames: 3", f"Frames: {MAX_FRAMES + 1}"))
    with pytest.raises(BVHError, match=rf"line 22: Frames: {MAX_FRAMES + 1} is over the limit"):
        read_bvh(p)


def test_resample_over_the_cap_is_refused_before_allocating():
    # 1 fps for 3 frames upsampled to 1 MHz would be 2 M frames x 12 channels (190 MB)
    m = parse_bvh(SMALL.replace("Frame Time: 0.0333333", "Frame Time: 1.0"), "slow.bvh")
    tracemalloc.start()
    try:
        with pytest.raises(
            BVHError,
            match=r"slow\.bvh: resample 1 -> 1e\+06 fps of 3 frames gives 2000001 frames, "
            r"over the limit of 1000000",
        ):
            resample(m, 1_000_000)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 1_000_000, f"refusal allocated {peak} bytes"
    with pytest.raises(BVHError, match="target fps must be a number"):
        resample(m, float("nan"))


# ---------------------------------------------------------------- NaN/Inf and non-rotations
def test_nan_frames_name_frame_joint_and_channel():
    m = parse_bvh(SMALL, "nan.bvh")
    frames = m.frames.copy()
    frames[2, 8] = np.inf  # Hips has channels 0-5, Spine 6-8 (Z X Y)
    bad = m.with_frames(frames)
    msg = r"nan\.bvh: frame 2, joint 'Spine' channel Yrotation: value inf is not finite"
    for call in (bad.local_rotmats, bad.positions, lambda: bvh_to_vectors(bad), lambda: resample(bad, 15)):
        with pytest.raises(BVHError, match=msg):
            call()


def test_fk_refuses_nan_scaled_and_reflected_rotations_naming_frame_and_joint():
    sk = seg51_skeleton()
    rng = np.random.default_rng(3)
    r = expmap_to_rotmat(rng.normal(size=(8, sk.num_joints, 3)))
    root = np.zeros((8, 3))
    ok = sk.fk(r, root)
    assert np.isfinite(ok).all()
    elbow = sk.index("LeftElbow")
    cases = {
        "has NaN/Inf": lambda a: a.__setitem__((5, elbow, 0, 0), np.nan),
        "is not a rotation": lambda a: a.__setitem__((5, elbow), a[5, elbow] * 1.05),
        "is a reflection": lambda a: a.__setitem__((5, elbow), -a[5, elbow]),
    }
    for why, spoil in cases.items():
        bad = r.copy()
        spoil(bad)
        with pytest.raises(MotionError, match=rf"FK: frame 5, joint 'LeftElbow': matrix {why}"):
            sk.fk(bad, root)
    bad_root = root.copy()
    bad_root[6, 1] = np.nan
    with pytest.raises(MotionError, match="FK root positions: frame 6 is not finite"):
        sk.fk(r, bad_root)
    # float32 rotations (as the model emits) are within the tolerance
    sk.fk(r.astype(np.float32), root.astype(np.float32))


def test_from_rotmats_refuses_non_rotations():
    m = parse_bvh(SMALL)
    r = m.local_rotmats()
    r[1, 2] *= 2.0
    with pytest.raises(MotionError, match=r"BVH rotations: frame 1, joint 'Arm': matrix is not a rotation"):
        BVHMotion.from_rotmats(m.skeleton, r, m.root_positions(), m.frame_time, m.channels)


def test_motion_format_positions_names_the_frame_and_joint_of_a_nan():
    fmt = MotionFormat(seg51_skeleton(), "seg")
    x = fmt.encode(np.zeros((4, 51, 3)), np.zeros((4, 3)))
    x[3, fmt.skeleton.index("RightKnee") * 3 + 1] = np.nan
    with pytest.raises(MotionError, match=r"flat frame 3, dim \d+ \(RightKnee\.ry\)"):
        fmt.positions(x)
    assert np.isfinite(fmt.positions(np.nan_to_num(x))).all()


# ---------------------------------------------------------------- real files (read in place)
@pytest.mark.skipif(not REAL, reason=f"no public BVH files in {SHARED / 'bvh'} (see its README)")
@pytest.mark.parametrize("path", REAL, ids=[p.name for p in REAL])
def test_real_exporter_files_load_convert_and_survive_case_changes(tmp_path, path):
    m = read_bvh(path)
    assert m.num_frames > 10 and m.skeleton.num_joints > 15
    pos = m.positions()
    assert np.isfinite(pos).all()
    # the skeleton is a person: some joints sit tens of file units apart
    assert float(np.ptp(pos[0], axis=0).max()) > 10.0
    x, fmt = bvh_to_vectors(m, scale=0.01, fps=30)
    assert x.shape == (int(np.floor((m.num_frames - 1) * 30 / m.fps + 1e-9)) + 1, fmt.dim)
    assert np.isfinite(fmt.positions(x)).all()
    # the same file with lower-case channels and named End Sites (what other exporters write)
    text = path.read_text(encoding="utf-8-sig")
    variant = text.replace("rotation", "ROTATION").replace("position", "Position")
    n_sites = variant.count("End Site\n") + variant.count("End Site\r\n")
    variant = variant.replace("End Site\n", "End Site Tip\n").replace("End Site\r\n", "End Site Tip\r\n")
    assert variant.count("End Site Tip") == n_sites
    again = read_bvh(_write(tmp_path, path.name, variant))
    assert again.channels == m.channels
    np.testing.assert_array_equal(again.frames, m.frames)
    assert sorted(again.skeleton.end_sites) == sorted(m.skeleton.end_sites)


@pytest.mark.skipif(not G1_HIERARCHY.is_file(), reason=f"{G1_HIERARCHY} is absent (authors' release)")
def test_authors_g1_hierarchy_reads_as_a_skeleton_but_not_as_motion():
    sk, channels = read_bvh_hierarchy(G1_HIERARCHY)
    assert sk.names[0] == "pelvis" and sk.num_joints == 52
    assert channels[0][:3] == ["Xposition", "Yposition", "Zposition"]
    with pytest.raises(
        BVHError, match=r"hierarchy_g1\.bvh: line \d+: missing MOTION section.*read_bvh_hierarchy"
    ):
        read_bvh(G1_HIERARCHY)
