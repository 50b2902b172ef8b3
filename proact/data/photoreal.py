"""Photoreal (audio2photoreal) speaker folders -> the shared clip layout.

A speaker folder (e.g. ``PXB184``) holds, per scene ``NN``::

    sceneNN_audio.wav                48 kHz, 2 channels: 0 = the speaker, 1 = the partner
    sceneNN_body_pose.npy            (T, 104) float at 30 fps: 0-2 translation,
                                     3-5 global rotation, 6-103 local joint parameters
    sceneNN_face_expression.npy      (unused here)
    sceneNN_missing_face_frames.npy  frame indices whose face tracking failed
    data_stats.pth                   waveform stats (not usable for librosa features)

Exactly 1600 audio samples belong to each motion frame; a scene that breaks this is
rejected naming the file, never trimmed silently. Scenes are sorted; the official split
takes the last 4 as test, the 2 before them as val, the rest as train.

The motion format is the native 104-d parameter vector (``PHOTOREAL_FORMAT``). The
body-model skeleton that turns the 98 local parameters into joint rotations is not public
in source form; when a user has it, :class:`ParamToJointRotations` converts with the
linear parameter transform exported from it (a ``(3J, 98)`` matrix plus joint names).
"""

from __future__ import annotations

import logging
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from proact.audio.offline import extract_features
from proact.audio.wav import load_wav
from proact.core.constants import FPS
from proact.data.clips import Clip
from proact.errors import AudioError, DataError, MotionError
from proact.motion.representation import MotionFormat
from proact.motion.rotations import euler_to_rotmat, rotmat_to_expmap
from proact.motion.skeleton import Skeleton

log = logging.getLogger(__name__)

SAMPLES_PER_FRAME = 1600
SAMPLE_RATE = 48_000
POSE_DIM = 104
N_VAL, N_TEST = 2, 4
PHOTOREAL_FORMAT: dict = {
    "name": "photoreal104",
    "kind": "params",
    "dim": POSE_DIM,
    "fps": FPS,
    "layout": {"translation": [0, 3], "global_rotation": [3, 6], "local_params": [6, 104]},
}
_SCENE_RE = re.compile(r"^(scene\d+)_body_pose\.npy$")


@dataclass
class Scene:
    """One scene in memory: pose (T, 104), audio (2, T*1600) float32 at 48 kHz."""

    name: str
    split: str
    pose: np.ndarray
    audio: np.ndarray
    missing_face_frames: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))


def list_scenes(folder: str | Path) -> list[str]:
    """Scene names (``sceneNN``) in sorted order; raises DataError if there are none."""
    root = Path(folder)
    if not root.is_dir():
        raise DataError(root, "Photoreal speaker folder does not exist")
    names = sorted(m.group(1) for p in root.iterdir() if (m := _SCENE_RE.match(p.name)))
    if not names:
        raise DataError(root, "no sceneNN_body_pose.npy files: not a Photoreal speaker folder")
    return names


def official_split(names: list[str]) -> dict[str, str]:
    """audio2photoreal's split over sorted scenes: train | last-6..last-4 val | last 4 test."""
    names = sorted(names)
    if len(names) < N_VAL + N_TEST + 1:
        raise DataError(
            None, f"{len(names)} scenes cannot make the official split (need >= {N_VAL + N_TEST + 1})"
        )
    out = {}
    for i, n in enumerate(names):
        back = len(names) - i
        out[n] = "test" if back <= N_TEST else "val" if back <= N_TEST + N_VAL else "train"
    return out


def wrap_global_rotation(pose: np.ndarray, speaker: str) -> np.ndarray:
    """PXB184's loader wraps dim 3 into [0, 2pi); do the same so stats match theirs."""
    if speaker.upper().startswith("PXB184"):
        pose = pose.copy()
        pose[:, 3] = np.mod(pose[:, 3], 2 * np.pi)
    return pose


def read_scene(folder: str | Path, name: str, split: str = "train", speaker: str | None = None) -> Scene:
    """Read and check one scene; every inconsistency raises naming the file."""

    root = Path(folder)
    pose_path, wav_path = root / f"{name}_body_pose.npy", root / f"{name}_audio.wav"
    if not pose_path.exists():
        raise DataError(pose_path, "body pose file missing")
    try:
        pose = np.load(pose_path, allow_pickle=False)
    except (ValueError, OSError) as exc:
        raise MotionError(pose_path, f"unreadable .npy ({exc})") from None
    if pose.ndim != 2 or pose.shape[1] != POSE_DIM:
        raise MotionError(pose_path, f"body pose must be (T, {POSE_DIM}), got {pose.shape}")
    if not np.isfinite(pose).all():
        raise MotionError(pose_path, f"{int((~np.isfinite(pose)).sum())} NaN/Inf values in body pose")
    audio, sr = load_wav(wav_path, expect_channels=2, expect_sr=SAMPLE_RATE)
    if audio.shape[1] != len(pose) * SAMPLES_PER_FRAME:
        raise AudioError(
            wav_path,
            f"{audio.shape[1]} samples but {len(pose)} pose frames x {SAMPLES_PER_FRAME} = "
            f"{len(pose) * SAMPLES_PER_FRAME} expected",
        )
    miss_path = root / f"{name}_missing_face_frames.npy"
    missing = np.load(miss_path).astype(np.int64).ravel() if miss_path.exists() else np.zeros(0, np.int64)
    pose = wrap_global_rotation(pose.astype(np.float32), speaker or root.name)
    return Scene(name=name, split=split, pose=pose, audio=audio, missing_face_frames=missing)


def iter_scenes(folder: str | Path) -> Iterator[Scene]:
    names = list_scenes(folder)
    split = official_split(names)
    for n in names:
        yield read_scene(folder, n, split[n])


def scene_clips(scene: Scene, clip_len: int = 150, features=None) -> list:
    """Cut a scene into non-overlapping ``clip_len`` clips with both audio streams' features.

    The tail shorter than one clip is dropped and counted in the clip meta of the last clip
    (the official eval protocol also cuts non-overlapping chunks).
    """

    feats = features or extract_features
    agent = feats(scene.audio[0], SAMPLE_RATE)  # channel 0 = the speaker = the agent
    user = feats(scene.audio[1], SAMPLE_RATE)
    t = min(len(scene.pose), len(agent), len(user))
    if abs(len(agent) - len(scene.pose)) > 1:
        raise AudioError(scene.name, f"feature frames {len(agent)} vs pose frames {len(scene.pose)}")
    n = t // clip_len
    missing = set(scene.missing_face_frames.tolist())
    clips = []
    for k in range(n):
        a, b = k * clip_len, (k + 1) * clip_len
        clips.append(
            Clip(
                clip_id=f"{scene.name}_{k:03d}",
                split=scene.split,
                motion=scene.pose[a:b],
                audio_agent=agent[a:b],
                audio_user=user[a:b],
                meta={
                    "scene": scene.name,
                    "start_frame": a,
                    "missing_face_frames": int(sum(1 for f in range(a, b) if f in missing)),
                },
            )
        )
    if n and t - n * clip_len:
        clips[-1].meta["dropped_tail_frames"] = int(t - n * clip_len)
    if t - n * clip_len:
        log.info("%s: %d tail frames shorter than a clip were not used", scene.name, t - n * clip_len)
    return clips


#: metrics that need joint positions (a skeleton's parents and offsets), and why
SKELETON_METRICS: dict[str, str] = {
    "beat_align": "motion beats are upper-body joint-speed minima: needs joint positions (FK over parents + offsets)",
    "speed_corr": "correlates upper-body joint-speed envelopes: needs joint positions",
    "div_kinetic": "Bailando kinetic features are joint velocities/accelerations: needs joint positions",
}


def _skeleton(
    joint_names: list[str], parents: np.ndarray, offsets: np.ndarray, path: str | Path | None
) -> Skeleton:
    """``[root, *joint_names]`` with ``parents (J+1,)`` and ``offsets (J+1, 3)``, checked."""
    n = len(joint_names) + 1
    if parents.shape != (n,) or offsets.shape != (n, 3):
        raise DataError(
            path,
            f"parents must be ({n},) and offsets ({n}, 3) for root + {n - 1} joints, got "
            f"{parents.shape} and {offsets.shape}",
        )
    if not np.isfinite(offsets).all():
        raise DataError(path, "offsets contain NaN/Inf")
    par = [int(v) for v in parents]
    if par[0] != -1 or any(not 0 <= q < i for i, q in enumerate(par[1:], 1)):
        raise DataError(
            path, f"parents must be -1 for the root and an earlier joint for the rest, got {par[:8]}..."
        )
    return Skeleton(["root", *joint_names], par, offsets)


class ParamToJointRotations:
    """Native 104-d vector -> per-joint XYZ Euler angles through the body model's linear
    parameter transform, for users who have the body-model assets.

    Args:
        transform: ``(3J, 98)`` matrix mapping local parameters (dims 6-103) to per-joint
            XYZ Euler radians, as exported from the body model.
        joint_names: the J joint names, in the transform's order.
        parents: optional ``(J + 1,)`` parent indices of the skeleton ``[root, *joints]``
            (-1 for the root), and
        offsets: optional ``(J + 1, 3)`` rest offsets (m) of the same joints. With both, the
            converter has a skeleton (:meth:`motion_format`), so joint positions and the
            skeleton metrics (BeatAlign, speed correlation, Div_kin) exist for the motion.

    The ``.npz`` of :meth:`from_npz` holds the same arrays under the same names.
    """

    def __init__(
        self,
        transform: np.ndarray,
        joint_names: list[str],
        parents: np.ndarray | None = None,
        offsets: np.ndarray | None = None,
        path: str | Path | None = None,
    ) -> None:
        transform = np.asarray(transform, dtype=np.float64)
        if transform.shape != (3 * len(joint_names), POSE_DIM - 6):
            raise DataError(
                path, f"transform must be (3*{len(joint_names)}, {POSE_DIM - 6}), got {transform.shape}"
            )
        self.transform = transform
        self.joint_names = list(joint_names)
        self.skeleton = None
        if (parents is None) != (offsets is None):
            raise DataError(path, "needs both 'parents' and 'offsets' for a skeleton, or neither")
        if parents is not None and offsets is not None:
            self.skeleton = _skeleton(
                self.joint_names, np.asarray(parents), np.asarray(offsets, np.float64), path
            )

    @classmethod
    def from_npz(cls, path: str | Path) -> ParamToJointRotations:
        p = Path(path)
        if not p.exists():
            raise DataError(p, "parameter-transform file missing (export it from the body-model assets)")
        try:
            z = np.load(p, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise DataError(p, f"not a readable .npz ({exc})") from None
        with z:
            if "transform" not in z or "joint_names" not in z:
                raise DataError(p, "needs arrays 'transform' (3J, 98) and 'joint_names' (J,)")
            get = {k: z[k] if k in z else None for k in ("parents", "offsets")}
            return cls(
                z["transform"], [str(n) for n in z["joint_names"]], get["parents"], get["offsets"], path=p
            )

    def motion_format(self) -> MotionFormat | None:
        """The exp-map format of :meth:`to_expmap` on this skeleton, or None without one."""
        return MotionFormat(self.skeleton, "photoreal_joints") if self.skeleton is not None else None

    def __call__(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """pose (T, 104) -> (root_pos (T, 3), root_rot_xyz (T, 3), joint_euler_xyz (T, J, 3))."""
        pose = np.asarray(pose, dtype=np.float64)
        euler = pose[:, 6:] @ self.transform.T
        return pose[:, :3], pose[:, 3:6], euler.reshape(len(pose), len(self.joint_names), 3)

    def to_expmap(self, pose: np.ndarray) -> np.ndarray:
        """pose (T, 104) -> exp-map joint vectors (T, (J+1)*3 + 6) in the library layout
        (root exp-map first, then joints, then root position and root velocity)."""

        root_pos, root_xyz, joints = self(pose)
        rots = np.concatenate([root_xyz[:, None], joints], axis=1)
        ex = rotmat_to_expmap(euler_to_rotmat(rots, order="XYZ"))
        vel = np.gradient(root_pos, axis=0) * FPS
        return np.concatenate([ex.reshape(len(pose), -1), root_pos, vel], axis=1).astype(np.float32)
