"""BVH reading/writing, resampling, conversions and bad input.

Every file here is written by the tests (SeG-layout files come from the module's own
header generator): no third-party motion data is read.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from proact.data.bvh.clip import BVHMotion
from proact.data.bvh.convert import (
    bvh_to_vectors,
    convert_up_axis,
    resample,
    scale_units,
    up_axis_matrix,
    vectors_to_bvh,
)
from proact.data.bvh.parse import parse_bvh, read_bvh
from proact.data.bvh.write import format_bvh, write_bvh
from proact.errors import BVHError
from proact.motion.representation import MotionFormat
from proact.motion.rotations import axis_rotmat, euler_to_rotmat, expmap_to_rotmat
from proact.motion.skeleton import seg51_bvh_header, seg51_skeleton

RNG = np.random.default_rng(99)

SMALL = """HIERARCHY
ROOT Hips
{
  OFFSET 0.0 90.0 0.0
  CHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation
  JOINT Spine
  {
    OFFSET 0.0 10.0 0.0
    CHANNELS 6 Zrotation Xrotation Yrotation Xposition Yposition Zposition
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
Frames: 2
Frame Time: 0.0333333
1.0 90.0 2.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 10.0 0.0 0.0 0.0 0.0
0.0 90.0 0.0 0.0 0.0 0.0 90.0 0.0 0.0 0.0 12.0 0.0 0.0 0.0 90.0
"""


def seg_text(frames: np.ndarray, frame_time: str = "0.016667") -> str:
    rows = "\n".join(" ".join(f"{v:.6f}" for v in r) for r in frames)
    return f"{seg51_bvh_header()}MOTION\nFrames: {len(frames)}\nFrame Time: {frame_time}\n{rows}\n"


def random_seg_frames(t: int) -> np.ndarray:
    f = RNG.uniform(-170.0, 170.0, size=(t, 6 + 50 * 3))
    f[:, 0:3] = RNG.normal(size=(t, 3)) * 20 + [0, 89.5, 0]
    f[:, 4::3] = RNG.uniform(-85, 85, size=(t, 51))  # middle Euler angle (X) inside its range
    return f


# ---------------------------------------------------------------- reading
def test_read_small_file_structure(tmp_path):
    p = tmp_path / "small.bvh"
    p.write_text(SMALL)
    m = read_bvh(p)
    assert m.skeleton.names == ["Hips", "Spine", "Arm"]
    assert m.skeleton.parents == [-1, 0, 1]
    assert m.channels[2] == ["Yrotation", "Xrotation", "Zrotation"]
    assert m.rotation_orders() == ["XYZ", "ZXY", "YXZ"]
    assert m.num_frames == 2 and m.num_channels == 15 and m.fps == 30.0
    np.testing.assert_array_equal(m.skeleton.end_sites[2], [30.0, 0, 0])
    assert m.path == str(p)


def test_small_file_kinematics_hand_computed():
    m = parse_bvh(SMALL)
    pos = m.positions()
    # frame 0: rest pose, root translated to (1, 90, 2): translation channels replace the OFFSET
    np.testing.assert_allclose(pos[0], [[1, 90, 2], [1, 100, 2], [21, 100, 2]], atol=1e-12)
    # frame 1: spine rotated 90 deg about z and translated 12 up; the arm then points up (+y)
    np.testing.assert_allclose(pos[1], [[0, 90, 0], [0, 102, 0], [0, 122, 0]], atol=1e-12)
    r = m.local_rotmats()
    np.testing.assert_allclose(r[1, 1], axis_rotmat("Z", np.pi / 2), atol=1e-15)
    np.testing.assert_allclose(r[1, 2], axis_rotmat("Z", np.pi / 2), atol=1e-15)
    # channel order Yrotation Xrotation Zrotation composes as Ry @ Rx @ Rz
    one = m.with_frames(np.array([[0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 10, 0, 30.0, 20.0, 10.0]]))
    expected = euler_to_rotmat(np.deg2rad([30.0, 20.0, 10.0]), "YXZ")
    np.testing.assert_allclose(one.local_rotmats()[0, 2], expected, atol=1e-15)


def test_root_without_translation_channels_stays_at_its_offset():
    text = SMALL.replace(
        "CHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation",
        "CHANNELS 3 Xrotation Yrotation Zrotation",
    )
    rows = (
        text.split("MOTION")[0] + "MOTION\nFrames: 1\nFrame Time: 0.0333333\n" + " ".join(["0"] * 12) + "\n"
    )
    m = parse_bvh(rows)
    np.testing.assert_allclose(m.root_positions(), [[0.0, 90.0, 0.0]])


# ---------------------------------------------------------------- round trips
def test_seg_layout_read_write_read_round_trip(tmp_path):
    frames = random_seg_frames(12)
    src = tmp_path / "ARM_FLEX-1.bvh"
    src.write_text(seg_text(frames))
    m1 = read_bvh(src)
    assert m1.skeleton.num_joints == 51 and len(m1.skeleton.end_sites) == 13 and m1.fps == 60.0
    out = write_bvh(tmp_path / "out" / "copy.bvh", m1)
    m2 = read_bvh(out)
    assert m2.skeleton.names == m1.skeleton.names and m2.skeleton.parents == m1.skeleton.parents
    assert m2.channels == m1.channels
    np.testing.assert_allclose(m2.frames, m1.frames, atol=1e-5, rtol=0)
    np.testing.assert_allclose(m2.skeleton.offsets, m1.skeleton.offsets, atol=1e-5)
    for j, off in m1.skeleton.end_sites.items():
        np.testing.assert_allclose(m2.skeleton.end_sites[j], off, atol=1e-5)
    assert m2.frame_time == pytest.approx(m1.frame_time, abs=1e-8)
    np.testing.assert_allclose(m2.positions(), m1.positions(), atol=1e-4)


def test_vectors_to_bvh_and_back_round_trip_and_fk_agree(tmp_path):
    fmt = MotionFormat(seg51_skeleton(), "seg")
    t = 15
    e = RNG.normal(size=(t, 51, 3)) * 0.5
    p = np.cumsum(RNG.normal(size=(t, 3)) * 0.02, 0) + [0, 0.9, 0]
    x = fmt.encode(e, p)
    m = vectors_to_bvh(x, fmt)  # centimetres, SeG channel layout, 30 fps
    path = write_bvh(tmp_path / "gen.bvh", m)
    back = read_bvh(path)
    np.testing.assert_allclose(back.positions() * 0.01, fmt.positions(x), atol=1e-6)
    x2, fmt2 = bvh_to_vectors(back, fmt)
    assert fmt2 is fmt and x2.shape == x.shape
    # exp-maps can differ by 2 pi turns; compare rotations, and positions/velocities directly
    np.testing.assert_allclose(expmap_to_rotmat(fmt.decode(x2)[0]), expmap_to_rotmat(e), atol=1e-6)
    np.testing.assert_allclose(x2[:, fmt.root_pos_slice], p, atol=1e-7)
    np.testing.assert_allclose(x2[:, fmt.root_vel_slice], x[:, fmt.root_vel_slice], atol=1e-5)


def test_bvh_to_vectors_resamples_60_to_30_and_checks_the_format():
    m = parse_bvh(seg_text(random_seg_frames(121) * 0.2))
    x, fmt = bvh_to_vectors(m, name="seg")
    assert x.shape == (61, 51 * 3 + 6) and fmt.fps == 30
    np.testing.assert_allclose(x[:, fmt.root_pos_slice], m.root_positions()[::2] * 0.01, atol=1e-12)
    other = MotionFormat(parse_bvh(SMALL).skeleton)
    with pytest.raises(Exception, match="do not match"):
        bvh_to_vectors(m, other)


# ---------------------------------------------------------------- resampling
def constant_velocity_motion(fps: float, seconds: float, omega: np.ndarray, vel: np.ndarray) -> BVHMotion:
    """SeG skeleton whose root and left elbow turn at constant angular velocity ``omega``."""
    sk = seg51_skeleton().scaled(100.0)
    t = np.arange(int(round(seconds * fps)) + 1) / fps
    rot = np.broadcast_to(np.eye(3), (len(t), 51, 3, 3)).copy()
    turn = expmap_to_rotmat(t[:, None] * omega)
    rot[:, 0] = turn
    rot[:, sk.index("LeftElbow")] = turn
    root = t[:, None] * vel + [0, 89.5, 0]
    return BVHMotion.from_rotmats(sk, rot, root, 1.0 / fps)


@pytest.mark.parametrize("dst", [30.0, 45.0, 25.0])
def test_resample_keeps_constant_velocity_rotation_exact(dst):
    omega = np.array([0.3, 2.0, -1.2])  # rad/s, > 360 degrees over the clip on one axis
    vel = np.array([30.0, 0.0, -12.0])  # cm/s
    src = constant_velocity_motion(60.0, 4.0, omega, vel)
    m = parse_bvh(format_bvh(src))  # through text, so frame time is a rounded 1/60
    out = resample(m, dst)
    n = int(np.floor(4.0 * dst + 1e-9)) + 1
    assert out.num_frames == n and out.fps == pytest.approx(dst)
    t = np.arange(n) / dst
    r = out.local_rotmats()
    exp = expmap_to_rotmat(t[:, None] * omega)
    np.testing.assert_allclose(r[:, 0], exp, atol=1e-6)
    np.testing.assert_allclose(r[:, m.skeleton.index("LeftElbow")], exp, atol=1e-6)
    np.testing.assert_allclose(out.root_positions(), t[:, None] * vel + [0, 89.5, 0], atol=1e-5)
    # Euler channels stay continuous (no 360 jumps) although the rotation passes 180
    assert np.abs(np.diff(out.frames[:, 3:6], axis=0)).max() < 20.0
    if dst == 30.0:  # every other source frame, copied exactly
        np.testing.assert_array_equal(out.frames, m.frames[::2])


def test_resample_interpolates_halfway_with_slerp_not_euler_lerp():
    frames = np.zeros((2, 156))
    frames[:, 1] = 89.5
    frames[:, 6:8] = [[170.0, 10.0], [-170.0, 10.0]]  # Chest: Zrotation, Xrotation
    m = parse_bvh(seg_text(frames, frame_time="0.5"))
    out = resample(m, 4.0)
    assert out.num_frames == 3
    mid = out.local_rotmats()[1, 1]
    # the short way from 170 to -170 about z passes through 180 (a linear blend of the
    # channels would pass through 0 and spin the chest the long way round)
    np.testing.assert_allclose(mid, euler_to_rotmat(np.deg2rad([180.0, 10.0, 0.0]), "ZXY"), atol=1e-9)
    np.testing.assert_allclose(out.frames[1, 6:9] % 360, [180.0, 10.0, 0.0], atol=1e-6)


# ---------------------------------------------------------------- units and axes
def test_scale_units_and_up_axis_conversion():
    m = parse_bvh(seg_text(random_seg_frames(5)))
    metres = scale_units(m, 0.01)
    np.testing.assert_allclose(metres.positions(), m.positions() * 0.01, atol=1e-12)
    np.testing.assert_allclose(metres.local_rotmats(), m.local_rotmats(), atol=1e-12)
    c = up_axis_matrix("y", "z")
    np.testing.assert_allclose(c @ [0, 1.0, 0], [0, 0, 1.0])  # up goes to up
    zup = convert_up_axis(m, "y", "z")
    np.testing.assert_allclose(zup.positions(), m.positions() @ c.T, atol=1e-9)
    np.testing.assert_allclose(zup.skeleton.offsets[0], [0.0, 0.0, 89.5], atol=1e-12)
    back = convert_up_axis(zup, "z", "y")
    np.testing.assert_allclose(back.positions(), m.positions(), atol=1e-9)
    np.testing.assert_allclose(back.local_rotmats(), m.local_rotmats(), atol=1e-9)
    with pytest.raises(ValueError):
        up_axis_matrix("x", "y")


# ---------------------------------------------------------------- bad input
def write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(BVHError, match=r"nothere\.bvh: file does not exist"):
        read_bvh(tmp_path / "nothere.bvh")
    with pytest.raises(BVHError, match="not a regular file"):
        read_bvh(tmp_path)


def test_binary_garbage(tmp_path):
    p = tmp_path / "garbage.bvh"
    p.write_bytes(b"\xff\xfe\x00HIER")
    with pytest.raises(BVHError, match=r"garbage\.bvh: not a text BVH"):
        read_bvh(p)


@pytest.mark.parametrize(
    "name, mutate, message",
    [
        (
            "channels_short.bvh",
            lambda s: s.replace("CHANNELS 3 Yrotation Xrotation Zrotation", "CHANNELS 3 Yrotation Xrotation"),
            r"line 13: .*mismatched channel count",
        ),
        (
            "channels_long.bvh",
            lambda s: s.replace(
                "CHANNELS 3 Yrotation Xrotation Zrotation", "CHANNELS 2 Yrotation Xrotation Zrotation"
            ),
            "mismatched channel count",
        ),
        ("truncated.bvh", lambda s: s.rsplit("\n", 2)[0] + "\n", r"truncated frame data.*only 1 frame"),
        (
            "short_row.bvh",
            lambda s: s.replace("0.0 90.0 0.0 0.0 0.0 0.0 90.0", "0.0 90.0 0.0 0.0 0.0 90.0"),
            r"line 25: frame 1 has 14 values but the hierarchy has 15 channels",
        ),
        (
            "bad_number.bvh",
            lambda s: s.replace("12.0 0.0", "12.O 0.0"),
            r"line 25: frame 1 has a bad number '12\.O'",
        ),
        ("nan.bvh", lambda s: s.replace("12.0 0.0", "nan 0.0"), "not finite"),
        ("no_motion.bvh", lambda s: s.split("MOTION")[0], "missing MOTION"),
        ("bad_frame_time.bvh", lambda s: s.replace("0.0333333", "0"), "frame time must be a positive"),
        ("bad_frames.bvh", lambda s: s.replace("Frames: 2", "Frames: two"), "frame count 'two'"),
        ("extra.bvh", lambda s: s + "1 2 3\n", "data after the 2 declared frames"),
        ("no_offset.bvh", lambda s: s.replace("OFFSET 20.0 0.0 0.0", ""), "no OFFSET"),
        (
            "unknown_channel.bvh",
            lambda s: s.replace("Yrotation Xrotation Zrotation", "Wrotation Xrotation Zrotation"),
            "unknown channel 'Wrotation'",
        ),
        ("unbalanced.bvh", lambda s: s.replace("      }\n    }\n  }\n}", "      }\n    }\n  }"), "line 20"),
        ("empty.bvh", lambda s: "", "empty"),
        (
            "two_roots.bvh",
            lambda s: s.split("MOTION")[0] + "ROOT B\n{\nOFFSET 0 0 0\n}\nMOTION" + s.split("MOTION")[1],
            "more than one ROOT",
        ),
        (
            "bad_offset.bvh",
            lambda s: s.replace("OFFSET 20.0 0.0 0.0", "OFFSET 20.0 zero 0.0"),
            "'zero' is not a number",
        ),
    ],
)
def test_bad_files_raise_bvh_error_naming_file_and_reason(tmp_path, name, mutate, message):
    p = write(tmp_path, name, mutate(SMALL))
    with pytest.raises(BVHError) as info:
        read_bvh(p)
    assert str(p) in str(info.value)
    assert info.value.path == str(p)

    assert re.search(message, str(info.value)), str(info.value)


def test_write_refuses_nan(tmp_path):
    m = parse_bvh(SMALL)
    bad = m.with_frames(np.where(np.arange(15) == 3, np.nan, m.frames))
    with pytest.raises(BVHError, match="NaN"):
        write_bvh(tmp_path / "x.bvh", bad)


# ---------------------------------------------------------------- fuzzing
_NOISE = [
    "{",
    "}",
    "JOINT",
    "ROOT",
    "End",
    "Site",
    "OFFSET",
    "CHANNELS",
    "MOTION",
    "Frames:",
    "Frame",
    "Time:",
    "nan",
    "inf",
    "1e999",
    "-",
    "0",
    "-3",
    "7",
    "99999999999",
    "Xrotation",
    "Zposition",
    "\n",
    "\t",
    "é",
    "\x00",
]


@st.composite
def mutated_bvh(draw):
    text = SMALL
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(
            st.sampled_from(["truncate", "delete", "insert", "replace_token", "dup_line", "drop_line"])
        )
        if not text:
            break
        i = draw(st.integers(0, len(text)))
        if kind == "truncate":
            text = text[:i]
        elif kind == "delete":
            j = draw(st.integers(i, min(len(text), i + 20)))
            text = text[:i] + text[j:]
        elif kind == "insert":
            ins = draw(st.one_of(st.sampled_from(_NOISE), st.text(max_size=8)))
            text = text[:i] + " " + ins + " " + text[i:]
        else:
            lines = text.split("\n")
            k = draw(st.integers(0, len(lines) - 1))
            if kind == "dup_line":
                lines.insert(k, lines[k])
            elif kind == "drop_line":
                del lines[k]
            else:
                toks = lines[k].split()
                if toks:
                    toks[draw(st.integers(0, len(toks) - 1))] = draw(st.sampled_from(_NOISE))
                    lines[k] = " ".join(toks)
            text = "\n".join(lines)
    return text


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated_bvh())
def test_fuzz_reader_raises_only_bvh_error(text):
    try:
        m = parse_bvh(text, path="fuzz.bvh")
    except BVHError as exc:
        assert "fuzz.bvh" in str(exc)
        return
    # whatever parsed must be usable
    assert np.isfinite(m.frames).all()
    m.positions()
    parse_bvh(format_bvh(m))


def test_tolerated_variants_bom_crlf_and_colon_spacing(tmp_path):
    text = SMALL.replace("Frames: 2", "Frames:2").replace("Frame Time: 0.0333333", "Frame Time :\t0.0333333")
    p = tmp_path / "variant.bvh"
    p.write_bytes(b"\xef\xbb\xbf" + text.replace("\n", "\r\n").encode())
    m = read_bvh(p)
    np.testing.assert_array_equal(m.frames, parse_bvh(SMALL).frames)


def test_z_up_files_convert_to_the_y_up_format():
    fmt = MotionFormat(seg51_skeleton(), "seg")
    e = RNG.normal(size=(6, 51, 3)) * 0.4
    p = np.cumsum(RNG.normal(size=(6, 3)) * 0.02, 0) + [0, 0.9, 0]
    x = fmt.encode(e, p)
    zup = vectors_to_bvh(x, fmt, up_axis="z")
    # heights are along z in the file
    np.testing.assert_allclose(zup.positions()[:, 0, 2], p[:, 1] * 100, atol=1e-9)
    np.testing.assert_allclose(
        zup.skeleton.offsets[1], fmt.skeleton.offsets[1][[0, 2, 1]] * [100, -100, 100], atol=1e-9
    )
    back, _ = bvh_to_vectors(parse_bvh(format_bvh(zup)), fmt, up_axis="z")
    np.testing.assert_allclose(fmt.positions(back), fmt.positions(x), atol=1e-6)


def test_from_rotmats_reproduces_mixed_channel_layouts():
    m = parse_bvh(SMALL)
    again = BVHMotion.from_rotmats(
        m.skeleton,
        m.local_rotmats(),
        m.root_positions(),
        m.frame_time,
        m.channels,
        translations=m.local_translations(),
    )
    np.testing.assert_allclose(again.frames, m.frames, atol=1e-9)
    with pytest.raises(BVHError, match="cannot write rotations"):
        BVHMotion.from_rotmats(
            m.skeleton,
            m.local_rotmats(),
            m.root_positions(),
            m.frame_time,
            [["Xposition", "Yposition", "Zposition", "Xrotation"], ["Zrotation"], []],
        )
