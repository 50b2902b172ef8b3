"""Skeleton renders: MP4 (with and without audio), GIF and PNG strip are real, readable files."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")
iio = pytest.importorskip("imageio.v2")
pytest.importorskip("imageio_ffmpeg")

from proact.errors import MotionError  # noqa: E402
from proact.render import render_motion, render_skeleton, render_strip  # noqa: E402

# a 4-joint arm swinging in the x-y plane
PARENTS = [-1, 0, 1, 2]


def _positions(t: int = 30) -> np.ndarray:
    ang = np.linspace(0, np.pi / 2, t)
    pos = np.zeros((t, 4, 3))
    pos[:, 1] = [0.0, 0.5, 0.0]
    pos[:, 2, 0] = 0.5 * np.cos(ang)
    pos[:, 2, 1] = 0.5 + 0.5 * np.sin(ang)
    pos[:, 3] = pos[:, 2] + [0.2, 0.0, 0.1]
    return pos


def test_gif_frames_follow_the_motion(tmp_path: Path) -> None:
    out = render_skeleton(
        _positions(), PARENTS, tmp_path / "a.gif", names=["Hips", "Spine", "LeftArm", "LeftHand"]
    )
    frames = iio.mimread(out)
    assert len(frames) == 30
    first, last = np.asarray(frames[0])[..., :3], np.asarray(frames[-1])[..., :3]
    assert first.shape == last.shape and first.std() > 0  # something is drawn
    assert np.abs(first.astype(int) - last.astype(int)).sum() > 1000  # and it moves


def test_mp4_with_audio_has_both_streams(tmp_path: Path) -> None:
    import imageio_ffmpeg

    sr = 24000
    audio = np.stack([np.sin(np.linspace(0, 200 * np.pi, sr)), np.zeros(sr)]) * 0.3
    out = render_skeleton(_positions(), PARENTS, tmp_path / "a.mp4", audio=audio, sr=sr, title="unit")
    assert out.stat().st_size > 1000
    info = subprocess.run(
        [imageio_ffmpeg.get_ffmpeg_exe(), "-i", str(out)], capture_output=True, text=True
    ).stderr
    assert "Video: h264" in info and "Audio: aac" in info and "Duration: 00:00:01.0" in info
    reader = iio.get_reader(out)
    assert reader.count_frames() == 30
    silent = render_skeleton(_positions(), PARENTS, tmp_path / "b.mp4", stride=2)
    info = subprocess.run(
        [imageio_ffmpeg.get_ffmpeg_exe(), "-i", str(silent)], capture_output=True, text=True
    ).stderr
    assert "Audio" not in info and "15 fps" in info


def test_png_strip(tmp_path: Path) -> None:
    out = render_strip(_positions(), PARENTS, tmp_path / "s.png", k=4, title="strip")
    img = iio.imread(out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert img.shape[1] > 2.5 * img.shape[0]  # four panels side by side


def test_bad_input(tmp_path: Path) -> None:
    bad = _positions()
    bad[3, 2, 1] = np.nan
    with pytest.raises(MotionError, match="NaN"):
        render_skeleton(bad, PARENTS, tmp_path / "x.gif")
    with pytest.raises(MotionError, match="joints"):
        render_strip(_positions(), PARENTS[:3], tmp_path / "x.png")
    with pytest.raises(ValueError, match="mp4 or .gif"):
        render_skeleton(_positions(), PARENTS, tmp_path / "x.avi")


def test_render_synthdyad_clip(tmp_path: Path) -> None:
    from proact.data import synthdyad as sd

    fmt = sd.motion_format()
    vec, truth = sd.make_gesture_clip(0, 0, "wave", sd.BodyRig(fmt.skeleton), fmt)
    out = render_motion(vec, fmt.to_dict(), tmp_path / "wave.png", strip=True, k=5)
    assert out.stat().st_size > 2000


def test_side_colours_for_prefixed_names():
    from proact.render import joint_side

    assert [
        joint_side(n)
        for n in (
            "mixamorig:LeftArm",
            "l_elbow",
            "L_Hip",
            "LHipJoint",
            "Left",
            "RightHand",
            "r_knee",
            "Spine",
            "Head",
            "Lowerback",
        )
    ] == [  # fmt: skip
        "left",
        "left",
        "left",
        "left",
        "left",
        "right",
        "right",
        "mid",
        "mid",
        "mid",
    ]


def test_side_by_side_frames_a_walk(tmp_path: Path) -> None:
    from proact.render import render_side_by_side

    walk = _positions()
    walk[..., 0] += np.linspace(0, 5.0, 30)[:, None]  # the root travels 5 m
    robot = _positions()
    out = render_side_by_side(
        tmp_path / "s.png",
        walk[..., [2, 0, 1]],
        PARENTS,
        robot[..., [2, 0, 1]],
        PARENTS,
        [0, 29],
        human_names=["Hips", "Spine", "mixamorig:LeftArm", "mixamorig:LeftHand"],
    )
    img = iio.imread(out)[..., :3].astype(int)
    # drawn in both frames (the last frame is not outside the panel: root-following)
    w = img.shape[1] // 2
    assert (img[:, :w] < 200).any() and (img[:, w:] < 200).any()
    blue = (np.abs(img - [31, 119, 180]).sum(-1) < 60).sum()
    assert blue > 20  # the prefixed left arm is coloured as left
    with pytest.raises(MotionError, match="no frames"):
        render_side_by_side(tmp_path / "e.png", np.zeros((0, 4, 3)), PARENTS, robot, PARENTS, [0])
    with pytest.raises(MotionError, match="outside"):
        render_side_by_side(tmp_path / "e.png", walk, PARENTS, robot, PARENTS, [30])
