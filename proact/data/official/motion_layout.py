"""The authors' 31-value motion vector <-> the G1's joints: the one home of that mapping.

The released network (ProActRobot/ProAct-Official, commit 6b3affcc) emits 31 values per frame,
standardised by their ``output_scaler``; proact's :class:`~proact.motion.streaming.StreamingGenerator`
undoes the standardisation with the imported ``motion_mean`` / ``motion_std`` (the
``stats=stats.npz`` of ``data_prep/import_official_model.py``). The values are then the hinge
channels of their G1 BVH hierarchy (:mod:`proact.data.official.g1_bvh`), in degrees, in the
hierarchy's order with the legs, the root and the constant helper joints left out:

    waist yaw, roll, pitch                                               3
    left  shoulder pitch, roll, yaw, elbow, wrist roll, pitch, yaw       7
    left  hand thumb 0, 1, 2, middle 0, 1, index 0, 1 (Dex3)             7
    right arm (as left)                                                  7
    right hand (as left)                                                 7   = 31

A hinge's channel is its MJCF joint angle (the reader in :mod:`proact.data.official.g1_bvh`
takes it unchanged), so a value maps to the joint of the same name as ``radians(value)``.

Per robot option: ``g1_29dof`` takes all 17 waist and arm values; ``g1_23dof`` takes 11 of them
and leaves waist roll/pitch and wrist pitch/yaw unplayed (counted in :attr:`Split.unplayed`).
Neither MJCF has the Dex3 hands, so the 14 hand values are passed through, never played:
:class:`OfficialG1Stream` keeps them per frame for whoever drives real hands. The legs are not
in the vector; the simulator holds them standing.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from proact.data.official.g1_bvh import OFFICIAL_JOINTS
from proact.errors import MotionError
from proact.motion.g1_format import G1MotionFormat, g1_joints
from proact.motion.wrapped import GeneratorView

_LEGS = ("hip", "knee", "ankle")
#: the 31 values' names: the hierarchy's hinges without the legs and the ``_parent`` helpers
OFFICIAL_31: list[str] = [
    n for n in OFFICIAL_JOINTS[1:] if not n.endswith("_parent") and not any(k in n for k in _LEGS)
]
#: the Dex3 hand values (indices into the 31), passed through: no G1 MJCF here has hands
HAND_INDEX: list[int] = [i for i, n in enumerate(OFFICIAL_31) if "_hand_" in n]
#: the motion format the importer records for these vectors (``kind: params``)
FORMAT_NAME = "official_g1_31"
UNIT = "deg"


def joint_of(value_name: str) -> str:
    """The MJCF joint of one of the 31 values (``waist_yaw`` -> ``waist_yaw_joint``)."""
    return f"{value_name}_joint"


@dataclass
class Split:
    """One stretch of 31-value frames, split for a robot option.

    Attributes:
        angles: (T, J) joint angles (rad) of the option's joints; legs 0 (not in the vector).
        hands: (T, 14) the hand values as given (deg), in :data:`HAND_INDEX` order.
        unplayed: the arm/waist values the option has no joint for (g1_23dof: 6).
    """

    angles: np.ndarray
    hands: np.ndarray
    unplayed: list[str] = field(default_factory=list)


def _columns(robot: str) -> tuple[list[str], list[int], list[int], list[str]]:
    """(joints, value columns, joint columns, unplayed value names) of robot option ``robot``."""
    joints = g1_joints(robot)
    vals, cols, unplayed = [], [], []
    for i, name in enumerate(OFFICIAL_31):
        if i in HAND_INDEX:
            continue
        if joint_of(name) in joints:
            vals.append(i)
            cols.append(joints.index(joint_of(name)))
        else:
            unplayed.append(name)
    return joints, vals, cols, unplayed


def to_joints(values: np.ndarray, robot: str) -> Split:
    """(T, 31) values in degrees -> the robot option's (T, J) joint angles in radians.

    Raises:
        MotionError: not (T, 31), or NaN/Inf in it.
    """
    x = np.asarray(values, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != len(OFFICIAL_31):
        raise MotionError(None, f"the release's motion is (T, {len(OFFICIAL_31)}) values, got {x.shape}")
    if not np.isfinite(x).all():
        raise MotionError(None, "the release's motion holds NaN/Inf")
    joints, vals, cols, unplayed = _columns(robot)
    angles = np.zeros((len(x), len(joints)))
    angles[:, cols] = np.radians(x[:, vals])
    return Split(angles, x[:, HAND_INDEX].copy(), unplayed)


def from_joints(angles: np.ndarray, robot: str, hands: np.ndarray | None = None) -> np.ndarray:
    """The inverse: (T, J) joint angles (rad) of robot option ``robot`` (+ (T, 14) hand values in
    degrees, default 0) -> (T, 31) values in degrees; values the option has no joint for are 0."""
    joints, vals, cols, _ = _columns(robot)
    q = np.asarray(angles, dtype=np.float64)
    if q.ndim != 2 or q.shape[1] != len(joints):
        raise MotionError(None, f"{robot} joint angles are (T, {len(joints)}), got {q.shape}")
    out = np.zeros((len(q), len(OFFICIAL_31)))
    out[:, vals] = np.degrees(q[:, cols])
    if hands is not None:
        h = np.asarray(hands, dtype=np.float64)
        if h.shape != (len(q), len(HAND_INDEX)):
            raise MotionError(None, f"hand values are (T, {len(HAND_INDEX)}), got {h.shape}")
        out[:, HAND_INDEX] = h
    return out


def is_official_format(motion_format: Any) -> bool:
    """Whether a stored ``motion_format`` dict is the release's 31-value layout."""
    return (
        isinstance(motion_format, dict)
        and motion_format.get("name") == FORMAT_NAME
        and int(motion_format.get("dim", -1)) == len(OFFICIAL_31)
    )


class OfficialG1Stream(GeneratorView):
    """A streaming generator of the release's 31 values, seen as a G1 generator of robot option
    ``robot``: ``step`` returns (n, J + 6) :class:`G1MotionFormat` vectors (joint angles, then
    root position and velocity, zero: the pelvis is the locomotion controller's); the hand
    values of every frame stepped since :meth:`reset` are in :meth:`hands`."""

    def __init__(self, gen: Any, robot: str) -> None:
        super().__init__(gen)
        self.robot = robot
        self.motion_format = G1MotionFormat.for_robot(robot)
        self.unplayed = _columns(robot)[3]
        self._hands: list[np.ndarray] = []

    def _vectors(self, values: Any) -> np.ndarray:
        split = to_joints(np.asarray(values), self.robot)
        self._hands.append(split.hands)
        return np.concatenate([split.angles, np.zeros((len(split.angles), 6))], axis=1)

    def step(self, audio_agent: Any, audio_user: Any) -> np.ndarray:
        return self._vectors(self.gen.step(audio_agent, audio_user))

    def generate(
        self, audio_agent: Any, audio_user: Any, intentions: Any = None, progress: bool = False
    ) -> np.ndarray:
        """A whole recorded pair of feature streams -> (T', J + 6) G1 vectors (the wrapped
        generator's ``generate``; its hands replace those kept so far)."""
        self._hands = []
        return self._vectors(
            self.gen.generate(audio_agent, audio_user, intentions=intentions, progress=progress)
        )

    @property
    def seed(self) -> int:
        return int(self.gen.seed)

    @seed.setter
    def seed(self, value: int) -> None:
        self.gen.seed = int(value)

    def __getattr__(self, name: str) -> Any:
        # what the evaluation and the reports read of a generator (stage, stats, steps, ...)
        if name.startswith("_") or name == "gen":
            raise AttributeError(name)
        return getattr(self.gen, name)

    def hands(self) -> np.ndarray:
        """(T, 14) the hand values (deg) of every frame stepped since :meth:`reset`."""
        return np.concatenate(self._hands) if self._hands else np.zeros((0, len(HAND_INDEX)))

    def reset(self) -> None:
        self.gen.reset()
        self._hands = []


__all__ = [
    "FORMAT_NAME",
    "HAND_INDEX",
    "OFFICIAL_31",
    "UNIT",
    "OfficialG1Stream",
    "Split",
    "from_joints",
    "is_official_format",
    "joint_of",
    "to_joints",
]
