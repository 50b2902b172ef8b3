"""Issue 27: resampling never drops a source pose silently. A clip shorter than two output
frames keeps each pose as one 30 fps frame, and the retarget report says so."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from proact.data.bvh.clip import BVHMotion
from proact.data.bvh.parse import read_bvh
from proact.data.bvh.write import write_bvh
from proact.motion.rotations import expmap_to_rotmat
from proact.motion.skeleton import synthetic_skeleton
from proact.robot.retarget.source import retarget_source

REPO = Path(__file__).resolve().parents[2]


def _file(tmp_path: Path, frames: int, fps: float) -> Path:
    """A synthetic-skeleton BVH whose every frame is a different pose (the right arm rising)."""
    sk = synthetic_skeleton()
    ex = np.zeros((frames, sk.num_joints, 3))
    ex[:, sk.index("RightShoulder"), 0] = np.linspace(0.0, 1.2, frames)
    root = np.broadcast_to(np.asarray(sk.offsets[0], float), (frames, 3)).copy()
    path = tmp_path / f"short_{frames}_{int(fps)}.bvh"
    write_bvh(path, BVHMotion.from_rotmats(sk, expmap_to_rotmat(ex), root, frame_time=1 / fps))
    return path


@pytest.mark.parametrize("frames", [2, 3])
def test_a_clip_shorter_than_two_output_frames_keeps_every_pose(tmp_path, frames):
    src = read_bvh(_file(tmp_path, frames, 120.0))
    out, info = retarget_source(src)
    assert out.num_frames == frames and info["poses_kept"] and abs(out.fps - 30.0) < 1e-9
    assert np.array_equal(out.frames, src.frames)  # the poses themselves, none dropped
    assert f"each of its {frames} poses is one output frame" in info["text"]


def test_longer_clips_resample_and_state_the_uncovered_tail(tmp_path):
    src = read_bvh(_file(tmp_path, 11, 120.0))  # 10/120 s: output frames at 0, 1/30, 2/30
    out, info = retarget_source(src)
    assert out.num_frames == 3 and not info["poses_kept"]
    assert info["tail_not_covered_s"] == pytest.approx(10 / 120 - 2 / 30)
    assert "16.7 ms of the source lie after the last output frame" in info["text"]
    same, info30 = retarget_source(read_bvh(_file(tmp_path, 4, 30.0)))
    assert same.num_frames == 4 and info30["tail_not_covered_s"] == 0.0


def test_the_report_states_the_kept_poses(tmp_path, g1_mjcf):
    pytest.importorskip("mink")
    spec = importlib.util.spec_from_file_location("retarget_to_g1", REPO / "data_prep" / "retarget_to_g1.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    path = _file(tmp_path, 2, 120.0)
    res = mod.main([f"bvh={path}", f"out={tmp_path / 'o'}", "adversarial=0", "sim_clips=0", "render_frames=1",
                    "progress=false", f"mjcf={g1_mjcf}"])  # fmt: skip
    assert res["corpus_checks"]["frames"] == 2 and res["resampling"]["poses_kept"]
    assert "each of its 2 poses is one output frame" in (tmp_path / "o" / "report" / "REPORT.md").read_text()
    angles = np.load(tmp_path / "o" / "g1_motion.npz")["angles"]
    assert (
        angles.shape == (2, 23) and np.abs(angles[1] - angles[0]).max() > 0.05
    )  # the second pose reached the robot
