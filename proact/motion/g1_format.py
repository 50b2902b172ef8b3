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
#: the 29-DoF G1 (g1_29dof.xml, the authors' robot): the G1-23's joints plus waist roll and
#: pitch and each wrist's pitch and yaw, in the MJCF's tree order (legs 12, waist 3, two 7-DoF arms)
G1_29_JOINTS: list[str] = [
    *G1_23_JOINTS[:13], "waist_roll_joint", "waist_pitch_joint",
    *[f"{s}_{j}_joint" for s in ("left", "right") for j in (
        "shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow", "wrist_roll", "wrist_pitch", "wrist_yaw")],
]  # fmt: skip
#: joint set of each robot option (``robot=`` of the runtime, configs/robot/<name>.yaml)
G1_JOINT_SETS: dict[str, list[str]] = {"g1_23dof": G1_23_JOINTS, "g1_29dof": G1_29_JOINTS}
#: the motion-format name of each joint set (a format records it, the robot option is chosen by it)
G1_FORMAT_NAMES: dict[str, str] = {"g1_23dof": "g1_23", "g1_29dof": "g1_29"}


def g1_joints(robot: str) -> list[str]:
    """The joint names of robot option ``robot`` (``g1_23dof`` | ``g1_29dof``)."""
    try:
        return list(G1_JOINT_SETS[robot])
    except KeyError:
        raise MotionError(None, f"unknown robot {robot!r}; known: {', '.join(G1_JOINT_SETS)}") from None


def robot_of_angles(n_joints: int) -> str:
    """The robot option whose joint set has ``n_joints`` joints (23 -> g1_23dof, 29 -> g1_29dof)."""
    for robot, joints in G1_JOINT_SETS.items():
        if len(joints) == int(n_joints):
            return robot
    raise MotionError(None, f"{n_joints} joint angles are no G1 option's ({', '.join(G1_JOINT_SETS)})")


class G1MotionFormat:
    """Motion vectors for the G1: ``[J joint angles, root_pos (3), root_vel (3)]``: J = 23,
    D = 29 for the G1-23 (the default); J = 29, D = 35 for ``robot="g1_29dof"``.

    Same root convention as the human :class:`MotionFormat`: root_vel is the per-frame
    root displacement times the frame rate (m/s), the first frame copying the second.
    The root orientation is not part of the vector: on the robot the pelvis heading is
    owned by the locomotion controller, the generator only drives joint angles.
    """

    kind = "g1_joint_angles"

    def __init__(self, name: str = "g1_23", fps: int = FPS, robot: str = "g1_23dof") -> None:
        self.name = name
        self.fps = fps
        self.robot = robot
        self.joint_names = g1_joints(robot)

    @classmethod
    def for_robot(cls, robot: str, fps: int = FPS) -> G1MotionFormat:
        """The format of robot option ``robot`` under its own name (``g1_23`` / ``g1_29``)."""
        g1_joints(robot)  # the typed error for an unknown option
        return cls(G1_FORMAT_NAMES[robot], fps, robot=robot)

    @property
    def num_joints(self) -> int:
        return len(self.joint_names)

    @property
    def dim(self) -> int:
        return self.num_joints + 6

    def encode(self, angles: np.ndarray, root_pos: np.ndarray) -> np.ndarray:
        """(T,J) angles + (T,3) root positions -> (T,J+6) float32."""
        angles = np.asarray(angles, dtype=np.float64)
        root_pos = np.asarray(root_pos, dtype=np.float64)
        T = angles.shape[0]
        if angles.shape != (T, self.num_joints) or root_pos.shape != (T, 3):
            raise MotionError(
                None,
                f"G1 encode expects (T,{self.num_joints}) and (T,3), got {angles.shape} and {root_pos.shape}",
            )
        vel = np.zeros_like(root_pos)
        if T > 1:
            vel[1:] = np.diff(root_pos, axis=0) * self.fps
            vel[0] = vel[1]
        x = np.concatenate([angles, root_pos, vel], axis=1).astype(np.float32)
        if not np.isfinite(x).all():
            raise MotionError(None, "G1 motion contains NaN/Inf")
        return x

    def decode(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(T,J+6) -> (angles (T,J), root_pos (T,3))."""
        x = np.asarray(x)
        if x.ndim != 2 or x.shape[1] != self.dim:
            raise MotionError(None, f"G1 motion must be (T,{self.dim}), got {x.shape}")
        return x[:, : self.num_joints].copy(), x[:, self.num_joints : self.num_joints + 3].copy()

    def to_dict(self) -> dict:
        return {
            "kind": self.kind,
            "name": self.name,
            "fps": self.fps,
            "joint_names": self.joint_names,
            "dim": self.dim,
        }

    @classmethod
    def from_dict(cls, d: dict, path: str | PathLike[str] | None = None) -> G1MotionFormat:
        if d.get("kind") != cls.kind:
            raise MotionError(path, f"not a G1 motion format: {d.get('kind')!r}")
        names = list(d.get("joint_names", G1_23_JOINTS))
        robot = next((r for r, js in G1_JOINT_SETS.items() if js == names), None)
        if robot is None:
            raise MotionError(
                path,
                f"G1 motion format with a different joint order ({len(names)} joints, "
                f"the order of none of {', '.join(G1_JOINT_SETS)})",
            )
        return cls(d.get("name", G1_FORMAT_NAMES[robot]), int(d.get("fps", FPS)), robot=robot)
