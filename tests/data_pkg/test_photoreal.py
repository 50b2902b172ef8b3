"""Photoreal loader on speaker folders written by the test in the documented layout."""

from __future__ import annotations

import json
import wave
from pathlib import Path

import numpy as np
import pytest

from proact.data import photoreal as P
from proact.errors import AudioError, DataError, MotionError

FRAMES = 160  # 5.3 s per scene: one 150-frame clip and a 10-frame tail


def _write_wav(path: Path, audio: np.ndarray, sr: int = 48_000) -> None:
    pcm = (np.clip(audio.T, -1, 1) * 32767).astype("<i2")
    with wave.open(str(path), "wb") as w:
        w.setnchannels(audio.shape[0])
        w.setsampwidth(2)
        w.setframerate(sr)
        w.writeframes(pcm.tobytes())


def _scene(folder: Path, i: int, frames: int = FRAMES, channels: int = 2, extra_samples: int = 0) -> None:
    rng = np.random.default_rng(i)
    pose = rng.normal(size=(frames, 104)).astype(np.float32)
    pose[:, 3] = -1.0  # outside [0, 2pi): PXB184 wraps it
    np.save(folder / f"scene{i:02d}_body_pose.npy", pose)
    t = np.arange(frames * 1600 + extra_samples) / 48_000
    speaker = 0.5 * np.sin(2 * np.pi * 180 * t) * (np.sin(2 * np.pi * 4 * t) > 0)
    partner = 0.01 * rng.normal(size=t.shape)
    _write_wav(folder / f"scene{i:02d}_audio.wav", np.stack([speaker, partner][:channels]))
    np.save(folder / f"scene{i:02d}_missing_face_frames.npy", np.array([0, 1, 2, 155]))


@pytest.fixture(scope="module")
def speaker(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("PXB184")
    for i in range(8):
        _scene(folder, i)
    return folder


def test_official_split_takes_last_four_as_test() -> None:
    names = [f"scene{i:02d}" for i in range(10)]
    s = P.official_split(names[::-1])
    assert [n for n in names if s[n] == "test"] == names[-4:]
    assert [n for n in names if s[n] == "val"] == names[-6:-4]
    with pytest.raises(DataError):
        P.official_split(names[:5])


def test_scene_reads_checks_and_splits_channels(speaker: Path) -> None:
    sc = P.read_scene(speaker, "scene00")
    assert sc.pose.shape == (FRAMES, 104) and sc.audio.shape == (2, FRAMES * 1600)
    assert np.all((sc.pose[:, 3] >= 0) & (sc.pose[:, 3] < 2 * np.pi))  # wrapped
    clips = P.scene_clips(sc)
    assert len(clips) == 1 and clips[0].motion.shape == (150, 104)
    assert clips[0].meta["missing_face_frames"] == 3 and clips[0].meta["dropped_tail_frames"] == 10
    # channel 0 (the speaker, loud and voiced) becomes the agent stream
    assert not np.allclose(clips[0].audio_agent, clips[0].audio_user)
    assert clips[0].audio_agent[:, 40].std() > 0  # onset strength varies with the syllables


def test_prepare_writes_layout_and_is_idempotent(speaker: Path, tmp_path: Path) -> None:
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "prep", Path(__file__).parents[2] / "data_prep/prepare_photoreal.py"
    )
    prep = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(prep)
    out = tmp_path / "pr"
    m = prep.main([f"src={speaker}", f"out={out}"])
    assert m["splits"]["train"]["n_clips"] == 2 and m["splits"]["test"]["n_clips"] == 4
    assert m["motion_format"]["dim"] == 104
    mtime = (out / "manifest.json").stat().st_mtime_ns
    prep.main([f"src={speaker}", f"out={out}"])
    assert (out / "manifest.json").stat().st_mtime_ns == mtime
    assert json.loads((out / "prepare_summary.json").read_text())["clips"] == 8


def test_bad_scenes_name_the_file(tmp_path: Path) -> None:
    _scene(tmp_path, 0, extra_samples=7)
    with pytest.raises(AudioError, match=r"scene00_audio\.wav.*1600"):
        P.read_scene(tmp_path, "scene00")
    _scene(tmp_path, 1, channels=1)
    with pytest.raises(AudioError, match="scene01_audio.wav"):
        P.read_scene(tmp_path, "scene01")
    _scene(tmp_path, 2)
    bad = np.load(tmp_path / "scene02_body_pose.npy")
    bad[5, 7] = np.nan
    np.save(tmp_path / "scene02_body_pose.npy", bad)
    with pytest.raises(MotionError, match="scene02_body_pose.npy.*NaN"):
        P.read_scene(tmp_path, "scene02")
    with pytest.raises(DataError, match="not a Photoreal speaker folder"):
        P.list_scenes(_empty(tmp_path))


def _empty(tmp_path: Path) -> Path:
    d = tmp_path / "empty"
    d.mkdir()
    return d


def test_param_transform_converter(tmp_path: Path) -> None:
    names = ["a", "b"]
    tr = np.zeros((6, 98))
    tr[0, 0] = 1.0  # joint a's X angle = local param 0
    np.savez(tmp_path / "tr.npz", transform=tr, joint_names=np.array(names))
    conv = P.ParamToJointRotations.from_npz(tmp_path / "tr.npz")
    pose = np.zeros((4, 104))
    pose[:, 6] = 0.5
    pose[:, 0] = np.arange(4)
    root, rot, eul = conv(pose)
    assert eul.shape == (4, 2, 3) and np.allclose(eul[:, 0, 0], 0.5) and np.allclose(eul[:, 1], 0)
    x = conv.to_expmap(pose)
    assert x.shape == (4, 3 * 3 + 6)
    assert np.allclose(x[:, 3], 0.5, atol=1e-6)  # joint a's exp-map = 0.5 rad about X
    assert np.allclose(x[:, -3], 30.0)  # root velocity 1 unit/frame at 30 fps
    with pytest.raises(DataError):
        P.ParamToJointRotations(np.zeros((5, 98)), names)


def test_prepare_photoreal_cli_on_a_nan_float_wav_is_one_error_line(speaker: Path, tmp_path: Path) -> None:
    import os
    import shutil
    import subprocess
    import sys

    sf = pytest.importorskip("soundfile")
    src = tmp_path / "PXB184"
    shutil.copytree(speaker, src)
    wav = src / "scene03_audio.wav"
    audio, sr = sf.read(wav, dtype="float32", always_2d=True)
    audio[4800, 0] = np.nan
    sf.write(wav, audio, sr, subtype="FLOAT")
    out = tmp_path / "out"
    repo = Path(__file__).resolve().parents[2]
    proc = subprocess.run(
        [sys.executable, str(repo / "data_prep/prepare_photoreal.py"), f"src={src}", f"out={out}"],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "PYTHONPATH": str(repo)},
    )
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    errors = [ln for ln in proc.stderr.splitlines() if ln.startswith("error: ")]
    assert len(errors) == 1, proc.stderr
    assert errors[0].startswith(
        f"error: {wav}: float samples contain NaN/Inf: channel 0, sample 4800 (0.100 s)"
    )
    assert not (out / "manifest.json").exists()


def _fake_body_model(path: Path, skeleton: bool = True) -> Path:
    """A tiny stand-in for the body-model export in the documented .npz format (not the real
    body model, which is not public): 3 joints in a chain, each X angle = one local parameter."""
    names = ["spine", "neck", "head"]
    tr = np.zeros((9, 98))
    for j in range(3):
        tr[3 * j, j] = 0.1
    arrays = {"transform": tr, "joint_names": np.array(names)}
    if skeleton:
        arrays |= {
            "parents": np.array([-1, 0, 1, 2]),
            "offsets": np.array([[0.0, 1.0, 0.0], [0.0, 0.2, 0.0], [0.0, 0.3, 0.0], [0.0, 0.1, 0.0]]),
        }
    np.savez(path, **arrays)
    return path


def _prep():
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "prep", Path(__file__).parents[2] / "data_prep/prepare_photoreal.py"
    )
    prep = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(prep)
    return prep


def test_prepare_with_joints_gives_a_skeleton_format(speaker: Path, tmp_path: Path) -> None:
    from proact.data.clips import ClipDataset
    from proact.motion.formats import get_motion_format

    prep = _prep()
    m = prep.main(
        [f"src={speaker}", f"out={tmp_path / 'pj'}", f"joints={_fake_body_model(tmp_path / 'bm.npz')}"]
    )
    assert m["motion_format"]["kind"] == "human_expmap" and m["motion_format"]["joint_names"][0] == "root"
    summary = json.loads((tmp_path / "pj" / "prepare_summary.json").read_text())
    assert "metrics_not_measurable" not in summary and summary["motion_format"] == "photoreal_joints"
    ds = ClipDataset(tmp_path / "pj", "train")
    fmt = get_motion_format(ds.motion_format)
    x = ds[0]["motion"]
    pose = P.read_scene(speaker, "scene00").pose[:150]
    # joint 1 (spine) turns about X by 0.1 x local parameter 0, through the converter
    rot, root = fmt.decode_rotmats(np.asarray(x, np.float64))
    np.testing.assert_allclose(np.arctan2(rot[:, 1, 2, 1], rot[:, 1, 1, 1]), 0.1 * pose[:, 6], atol=1e-5)
    np.testing.assert_allclose(root, pose[:, :3], atol=1e-5)
    pos = np.asarray(fmt.positions(np.asarray(x, np.float64)))  # what BeatAlign and Div_kin need
    assert pos.shape == (150, 4, 3) and np.isfinite(pos).all() and pos[:, 3].std(0).max() > 0


def test_prepare_without_joints_says_which_metrics_cannot_be_measured(speaker: Path, tmp_path: Path) -> None:
    prep = _prep()
    prep.main([f"src={speaker}", f"out={tmp_path / 'p0'}"])
    why = json.loads((tmp_path / "p0" / "prepare_summary.json").read_text())["metrics_not_measurable"]
    assert set(why) == {"beat_align", "speed_corr", "div_kinetic"} and "no joints=" in why["beat_align"]
    prep.main(
        [
            f"src={speaker}",
            f"out={tmp_path / 'p1'}",
            f"joints={_fake_body_model(tmp_path / 'rot_only.npz', skeleton=False)}",
        ]
    )
    why = json.loads((tmp_path / "p1" / "prepare_summary.json").read_text())["metrics_not_measurable"]
    assert "rot_only.npz has no 'parents'/'offsets'" in why["div_kinetic"]
    bad = tmp_path / "bad.npz"
    np.savez(
        bad,
        transform=np.zeros((9, 98)),
        joint_names=np.array(["a", "b", "c"]),
        parents=np.array([-1, 0, 5, 1]),
        offsets=np.zeros((4, 3)),
    )
    with pytest.raises(DataError, match=r"bad\.npz.*parents"):
        prep.main([f"src={speaker}", f"out={tmp_path / 'p2'}", f"joints={bad}"])
    (tmp_path / "junk.npz").write_text("not a zip")
    with pytest.raises(DataError, match=r"junk\.npz.*not a readable"):
        prep.main([f"src={speaker}", f"out={tmp_path / 'p3'}", f"joints={tmp_path / 'junk.npz'}"])
    assert not (tmp_path / "p2").exists() and not (tmp_path / "p3").exists()
