"""The G1's motion vectors, the format a generator trained on retargeted robot motion emits.

It lives in the motion layer, not in :mod:`proact.robot.g1`, because checkpoints, corpora and
the motion-format registry (:mod:`proact.motion.formats`) need it without MuJoCo; the robot
model itself (joint limits, kinematics) stays in :mod:`proact.robot`.
"""

from __future__ import annotations

from os import PathLike

import numpy as np

from proact.core.constants import FPS
from proact.errors import MotionError

G1_23_JOINTS: list[str] = [
    "left_hip_pitch_joint", "left_hip_roll_joint", "left_hip_yaw_joint",
    "left_knee_joint", "left_ankle_pitch_joint", "left_ankle_roll_joint",
    "right_hip_pitch_joint", "right_hip_roll_joint", "right_hip_yaw_joint",
    "right_knee_joint", "right_ankle_pitch_joint", "right_ankle_roll_joint",
    "waist_yaw_joint",
    "left_shoulder_pitch_joint", "left_shoulder_roll_joint", "left_shoulder_yaw_joint",
    "left_elbow_joint", "left_wrist_roll_joint",
    "right_shoulder_pitch_joint", "right_shoulder_roll_joint", "right_shoulder_yaw_joint",
    "right_elbow_joint", "right_wrist_roll_joint",
]  # fmt: skip


class G1MotionFormat:
    """Motion vectors for the G1: ``[23 joint angles, root_pos (3), root_vel (3)]``, D = 29.

    Same root convention as the human :class:`MotionFormat`: root_vel is the per-frame
    root displacement times the frame rate (m/s), the first frame copying the second.
    The root orientation is not part of the vector: on the robot the pelvis heading is
    owned by the locomotion controller, the generator only drives joint angles.
    """

    kind = "g1_joint_angles"

    def __init__(self, name: str = "g1_23", fps: int = FPS) -> None:
        self.name = name
        self.fps = fps
        self.joint_names = list(G1_23_JOINTS)

    @property
    def num_joints(self) -> int:
        return len(self.joint_names)

    @property
    def dim(self) -> int:
        return self.num_joints + 6

    def encode(self, angles: np.ndarray, root_pos: np.ndarray) -> np.ndarray:
        """(T,23) angles + (T,3) root positions -> (T,29) float32."""
        angles = np.asarray(angles, dtype=np.float64)
        root_pos = np.asarray(root_pos, dtype=np.float64)
        T = angles.shape[0]
        if angles.shape != (T, self.num_joints) or root_pos.shape != (T, 3):
            raise MotionError(None, f"G1 encode expects (T,23) and (T,3), got {angles.shape} and {root_pos.shape}")
        vel = np.zeros_like(root_pos)
        if T > 1:
            vel[1:] = np.diff(root_pos, axis=0) * self.fps
            vel[0] = vel[1]
        x = np.concatenate([angles, root_pos, vel], axis=1).astype(np.float32)
        if not np.isfinite(x).all():
            raise MotionError(None, "G1 motion contains NaN/Inf")
        return x

    def decode(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(T,29) -> (angles (T,23), root_pos (T,3))."""
        x = np.asarray(x)
        if x.ndim != 2 or x.shape[1] != self.dim:
            raise MotionError(None, f"G1 motion must be (T,{self.dim}), got {x.shape}")
        return x[:, : self.num_joints].copy(), x[:, self.num_joints : self.num_joints + 3].copy()

    def to_dict(self) -> dict:
        return {"kind": self.kind, "name": self.name, "fps": self.fps, "joint_names": self.joint_names, "dim": self.dim}

    @classmethod
    def from_dict(cls, d: dict, path: str | PathLike[str] | None = None) -> G1MotionFormat:
        if d.get("kind") != cls.kind:
            raise MotionError(path, f"not a G1 motion format: {d.get('kind')!r}")
        if list(d.get("joint_names", G1_23_JOINTS)) != G1_23_JOINTS:
            raise MotionError(path, "G1 motion format with a different joint order")
        return cls(d.get("name", "g1_23"), int(d.get("fps", FPS)))
