"""Motion in the authors' G1 BVH hierarchy <-> proact's G1 motion format, joint angles only.

The authors' release (``tools/retargeting/hierarchy_g1.bvh`` of ProAct-Official) stores
retargeted G1 motion as BVH in a 52-joint hierarchy of the 29-DoF G1 with hands: Z up,
centimetres, every joint with ``Zrotation Yrotation Xrotation`` channels (the root with
``X/Y/Zposition`` first). Each robot hinge is one BVH joint named after it without
``_joint``; its angle (degrees) sits on the channel of the hinge's axis: pitch, knee and
elbow on Y, roll on X, yaw on Z (the MJCF's ``axis`` of each joint). The other two channels
of a hinge are zero. Joints ending in ``_parent`` have zero OFFSET and hold a constant
rotation: the fixed ``quat`` of the MJCF body below them (hips and knees -+10.02 deg about Y,
shoulders +-16 deg about X), so :data:`HELPER_EULER_DEG` is written on them.

Reading takes the 23 hinges of proact's G1-23 (:data:`G1_23_JOINTS`) directly from their
channels: no IK, no FK. The 29-DoF joints the G1-23 lacks (waist roll and pitch, wrist
pitch and yaw) and the 14 hand joints are returned in :attr:`OfficialMotion.extra` and are
not part of the motion vector. The root: the authors' writer sets the pelvis to a constant
``Xrotation -90`` (:data:`UP_ROTATION_DEG`: the Z-up robot shown in a Y-up world) and its
position channels to 0. Proact's world is the MJCF's (Z up, metres, pelvis at its rest
height): ``root_pos = PELVIS_REST + A @ position / 100`` with ``A`` the inverse of that
constant rotation, so the authors' files read as the pelvis standing at (0, 0, 0.793 m).

Correspondence to the MJCF, measured (``tests/data_pkg/test_official_data.py``): with the hierarchy's
offsets replaced by the MJCF's body positions and nothing else changed, BVH FK and MuJoCo FK
agree to float precision at every mapped joint, so channels, axes, signs and helper
rotations are right. The hierarchy's own offsets differ from the G1-23 MJCF in two ways
(measured by the same tests): each ``_parent`` rotation comes *before* its
child's offset in BVH, while the MJCF ``quat`` applies after the body position, so the
child offset is effectively rotated by the helper angle; and the 29-DoF waist chain puts
the torso 1.9 cm higher and 0.4 cm further forward than the G1-23's ``torso_link``. As
written, the hierarchy's FK is 0.53 cm off at the hip roll, 3.8 cm at the knees and ankles,
3.6 cm at the waist and 8.6-9.6 cm along the arms (max over random in-range angles). None of
it affects the joint angles proact reads.

Quirk of the authors' writer (``retarget/csv2bvh.py``): its right-shoulder helper constants
land on ``left_hand_thumb_0`` / ``left_hand_middle_0`` (column indices of an older hierarchy
without hands), so their files have zero right-shoulder helpers. The reader does not depend
on helper channels, and checks the one-axis rule only on the 23 hinges it reads, so both
kinds of file read to the same angles.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path

import numpy as np

from proact.core.constants import FPS
from proact.data.bvh.clip import BVHMotion
from proact.data.bvh.parse import _read_text, parse_bvh
from proact.errors import BVHError, MotionError
from proact.motion.bvh_hierarchy import scan_hierarchy
from proact.motion.g1_format import G1_23_JOINTS, G1MotionFormat, g1_joints
from proact.motion.rotations import euler_to_rotmat

#: the hierarchy's joints in file order (52), as in the authors' hierarchy_g1.bvh
OFFICIAL_JOINTS: list[str] = [
    "pelvis",
    "left_hip_pitch", "left_hip_roll_parent", "left_hip_roll", "left_hip_yaw", "left_knee_parent",
    "left_knee", "left_ankle_pitch", "left_ankle_roll",
    "right_hip_pitch", "right_hip_roll_parent", "right_hip_roll", "right_hip_yaw", "right_knee_parent",
    "right_knee", "right_ankle_pitch", "right_ankle_roll",
    "waist_yaw", "waist_roll", "waist_pitch",
    *[f"{s}_{j}" for s in ("left", "right") for j in (
        "shoulder_pitch_parent", "shoulder_pitch", "shoulder_roll_parent", "shoulder_roll", "shoulder_yaw",
        "elbow", "wrist_roll", "wrist_pitch", "wrist_yaw", "hand_thumb_0", "hand_thumb_1", "hand_thumb_2",
        "hand_middle_0", "hand_middle_1", "hand_index_0", "hand_index_1")],
]  # fmt: skip
ROOT_CHANNELS = ["Xposition", "Yposition", "Zposition", "Zrotation", "Yrotation", "Xrotation"]
JOINT_CHANNELS = ["Zrotation", "Yrotation", "Xrotation"]
_COLUMN_OF_AXIS = {"Z": 0, "Y": 1, "X": 2}  # position of an axis in JOINT_CHANNELS

#: the constant pelvis rotation of the authors' files (Z, Y, X degrees): Z-up robot in a Y-up world
UP_ROTATION_DEG = (0.0, 0.0, -90.0)
#: the MJCF pelvis rest position (m); the BVH root position channels are displacements from it
PELVIS_REST = np.array([0.0, 0.0, 0.793])
#: constant rotations (Z, Y, X degrees) of the zero-offset helper joints: the ZYX Euler angles
#: of the MJCF body ``quat`` below each (g1_23dof.xml; checked against it by the tests)
HELPER_EULER_DEG: dict[str, tuple[float, float, float]] = {
    "left_hip_roll_parent": (0.0, -10.02103094, 0.0),
    "right_hip_roll_parent": (0.0, -10.02103094, 0.0),
    "left_knee_parent": (0.0, 10.02103094, 0.0),
    "right_knee_parent": (0.0, 10.02103094, 0.0),
    "left_shoulder_pitch_parent": (-0.0109772971, 0.00314833998, 16.0032305),
    "right_shoulder_pitch_parent": (0.0109772971, 0.00314833998, -16.0032305),
    "left_shoulder_roll_parent": (0.0, 0.0, -15.99987616),
    "right_shoulder_roll_parent": (0.0, 0.0, 15.99987616),
}
#: angles read from channels within this many degrees of zero count as zero (writers round to 1e-6)
OFF_AXIS_TOL_DEG = 1e-3


def hinge_axis(bvh_joint: str) -> str:
    """The rotation axis of a hinge of the hierarchy ('X', 'Y' or 'Z'), by the MJCF's rule."""
    if any(k in bvh_joint for k in ("thumb", "middle", "index")):
        return "Y" if "thumb_0" in bvh_joint else "Z"
    if "pitch" in bvh_joint or "knee" in bvh_joint or "elbow" in bvh_joint:
        return "Y"
    if "roll" in bvh_joint:
        return "X"
    if "yaw" in bvh_joint:
        return "Z"
    raise MotionError(None, f"{bvh_joint!r} is not a hinge of the official G1 hierarchy")


#: G1-23 joint -> its BVH joint
BVH_JOINT_OF: dict[str, str] = {j: j.removesuffix("_joint") for j in G1_23_JOINTS}
#: hinges of the hierarchy the G1-23 does not have (29-DoF waist and wrists, hands)
_MAPPED = frozenset(BVH_JOINT_OF.values())
EXTRA_HINGES: list[str] = [
    n for n in OFFICIAL_JOINTS[1:] if not n.endswith("_parent") and n not in BVH_JOINT_OF.values()
]


@dataclass
class OfficialMotion:
    """One file of the official layout, read.

    Attributes:
        angles: ``(T, 23)`` G1-23 joint angles (rad) in :data:`G1_23_JOINTS` order.
        root_pos: ``(T, 3)`` pelvis positions in the MJCF world (m, Z up).
        root_rot: ``(T, 3, 3)`` pelvis orientations in the MJCF world (identity for the authors' files).
        extra: hinge name -> ``(T,)`` angles (rad) of the DoFs the G1-23 lacks.
        fps: frame rate of ``angles`` (resampled to ``fps`` when read with one).
        source_fps: the file's own frame rate.
        path: the file.
    """

    angles: np.ndarray
    root_pos: np.ndarray
    root_rot: np.ndarray
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    fps: float = FPS
    source_fps: float = FPS
    path: str | None = None

    @property
    def num_frames(self) -> int:
        return int(self.angles.shape[0])

    def joint_angles(self, robot: str = "g1_23dof") -> np.ndarray:
        """``(T, J)`` joint angles (rad) of robot option ``robot``: the G1-23's from
        :attr:`angles`, the 29-DoF waist roll/pitch and wrist pitch/yaw from :attr:`extra`."""
        by_name = {
            **dict(zip(G1_23_JOINTS, self.angles.T, strict=True)),
            **{f"{n}_joint": v for n, v in self.extra.items()},
        }
        return np.stack([by_name[j] for j in g1_joints(robot)], axis=1)

    def vectors(self, fmt: G1MotionFormat | None = None) -> np.ndarray:
        """``(T, J + 6)`` G1 motion vectors of :class:`G1MotionFormat` (its robot's joints;
        the G1-23, D = 29, by default)."""
        fmt = fmt or G1MotionFormat(fps=int(round(self.fps)))
        return fmt.encode(self.joint_angles(fmt.robot), self.root_pos)


def _up_matrix() -> np.ndarray:
    return euler_to_rotmat(np.deg2rad(np.array(UP_ROTATION_DEG)), "ZYX")


def check_hierarchy(
    joint_names: list[str], parents: list[int], channels: list[list[str]], path: str | None
) -> None:
    """Refuse a hierarchy that is not the official one: names, order, tree or channels."""
    if joint_names != OFFICIAL_JOINTS:
        missing = [n for n in OFFICIAL_JOINTS if n not in joint_names]
        extra = [n for n in joint_names if n not in OFFICIAL_JOINTS]
        where = next(
            (i for i, (a, b) in enumerate(zip(joint_names, OFFICIAL_JOINTS, strict=False)) if a != b),
            min(len(joint_names), len(OFFICIAL_JOINTS)),
        )
        raise BVHError(
            path,
            f"not the official G1 hierarchy: {len(joint_names)} joints (expected "
            f"{len(OFFICIAL_JOINTS)}); missing {missing[:5]}, unexpected {extra[:5]}, first "
            f"difference at joint {where}",
        )
    expected_parent = _official_parents()
    bad = [
        OFFICIAL_JOINTS[i] for i, (p, q) in enumerate(zip(parents, expected_parent, strict=True)) if p != q
    ]
    if bad:
        raise BVHError(path, f"official G1 hierarchy with a different tree: parent of {bad[:5]} differs")
    if channels[0] != ROOT_CHANNELS:
        raise BVHError(path, f"root channels {channels[0]}, expected {ROOT_CHANNELS}")
    bad = [OFFICIAL_JOINTS[i] for i, ch in enumerate(channels[1:], 1) if ch != JOINT_CHANNELS]
    if bad:
        raise BVHError(path, f"joints {bad[:5]} do not have channels {' '.join(JOINT_CHANNELS)}")


def _official_parents() -> list[int]:
    """Parent index of every joint of :data:`OFFICIAL_JOINTS` (the authors' tree)."""
    idx = {n: i for i, n in enumerate(OFFICIAL_JOINTS)}
    parent: dict[str, str] = {}
    for side in ("left", "right"):
        chain = [
            "hip_pitch",
            "hip_roll_parent",
            "hip_roll",
            "hip_yaw",
            "knee_parent",
            "knee",
            "ankle_pitch",
            "ankle_roll",
        ]
        prev = "pelvis"
        for j in chain:
            parent[f"{side}_{j}"] = prev
            prev = f"{side}_{j}"
        arm = [
            "shoulder_pitch_parent",
            "shoulder_pitch",
            "shoulder_roll_parent",
            "shoulder_roll",
            "shoulder_yaw",
            "elbow",
            "wrist_roll",
            "wrist_pitch",
            "wrist_yaw",
        ]
        prev = "waist_pitch"
        for j in arm:
            parent[f"{side}_{j}"] = prev
            prev = f"{side}_{j}"
        for finger, n in (("thumb", 3), ("middle", 2), ("index", 2)):
            prev = f"{side}_wrist_yaw"
            for k in range(n):
                parent[f"{side}_hand_{finger}_{k}"] = prev
                prev = f"{side}_hand_{finger}_{k}"
    parent.update({"waist_yaw": "pelvis", "waist_roll": "waist_yaw", "waist_pitch": "waist_roll"})
    return [-1] + [idx[parent[n]] for n in OFFICIAL_JOINTS[1:]]


def _column(channel_start: int, bvh_joint: str) -> int:
    return channel_start + _COLUMN_OF_AXIS[hinge_axis(bvh_joint)]


def resample_angles(x: np.ndarray, src_fps: float, dst_fps: float) -> np.ndarray:
    """``(T, K)`` hinge angles or positions at ``src_fps`` -> ``dst_fps`` by linear interpolation.

    Exact for one-DoF joints (an angle is a coordinate, unlike a 3-D rotation); the last
    output frame is the last input time that the new rate reaches.
    """
    if abs(src_fps - dst_fps) < 1e-9 or len(x) < 2:
        return np.array(x, dtype=np.float64)
    t_src = np.arange(len(x)) / src_fps
    t_dst = np.arange(int(np.floor(t_src[-1] * dst_fps + 1e-9)) + 1) / dst_fps
    return np.stack([np.interp(t_dst, t_src, x[:, k]) for k in range(x.shape[1])], axis=1)


def motion_from_bvh(bvh: BVHMotion, fps: float | None = FPS) -> OfficialMotion:
    """A parsed official-hierarchy BVH -> :class:`OfficialMotion` (resampled to ``fps``; None keeps it)."""
    path = bvh.path
    check_hierarchy(bvh.skeleton.names, list(bvh.skeleton.parents), bvh.channels, path)
    bvh.require_frames("reading official G1 motion").check_finite()
    starts = bvh.channel_starts()
    frames = bvh.frames
    hinge_cols: dict[str, int] = {}
    for i, name in enumerate(OFFICIAL_JOINTS[1:], 1):
        if name.endswith("_parent"):
            continue
        col = _column(starts[i], name)
        hinge_cols[name] = col
        if name not in _MAPPED:
            continue  # not read as a G1-23 angle; the authors' writer puts constants on two hand joints
        others = [starts[i] + k for k in range(3) if starts[i] + k != col]
        off = np.abs(frames[:, others])
        if (off > OFF_AXIS_TOL_DEG).any():
            t, k = (int(v) for v in np.argwhere(off > OFF_AXIS_TOL_DEG)[0])
            ch = JOINT_CHANNELS[others[k] - starts[i]]
            raise BVHError(
                path,
                f"frame {t}, joint {name!r}: {ch} = {frames[t, others[k]]:.4f} deg, but "
                f"{name} is a hinge about {hinge_axis(name)}; its other channels must be 0",
            )
    deg = frames[:, [hinge_cols[BVH_JOINT_OF[j]] for j in G1_23_JOINTS]]
    extra_deg = frames[:, [hinge_cols[n] for n in EXTRA_HINGES]]
    a = _up_matrix().T
    root_pos = PELVIS_REST[None] + frames[:, 0:3] @ a.T / 100.0
    root_euler = np.deg2rad(frames[:, 3:6])
    src_fps = bvh.fps
    out_fps = src_fps if fps is None else float(fps)
    packed = resample_angles(np.concatenate([deg, extra_deg, root_pos, root_euler], axis=1), src_fps, out_fps)
    n_a, n_e = len(G1_23_JOINTS), len(EXTRA_HINGES)
    angles = np.deg2rad(packed[:, :n_a])
    extra = np.deg2rad(packed[:, n_a : n_a + n_e])
    root_pos = packed[:, n_a + n_e : n_a + n_e + 3]
    # the root rotation is constant in every file the authors write; interpolating its Euler
    # angles is exact there and only approximate for a file that turns the pelvis
    root_rot = a[None] @ euler_to_rotmat(packed[:, n_a + n_e + 3 :], "ZYX")
    return OfficialMotion(
        angles=angles,
        root_pos=root_pos,
        root_rot=root_rot,
        extra={n: extra[:, k] for k, n in enumerate(EXTRA_HINGES)},
        fps=out_fps,
        source_fps=src_fps,
        path=path,
    )


def read_official_bvh(path: str | PathLike[str], fps: float | None = FPS) -> OfficialMotion:
    """Read one official-hierarchy BVH file; any problem raises :class:`BVHError` naming it."""
    p, text = _read_text(path)
    return motion_from_bvh(parse_bvh(text, p), fps)


def read_hierarchy_text(path: str | PathLike[str]) -> str:
    """The HIERARCHY section of the authors' ``hierarchy_g1.bvh`` (checked to be the official one)."""
    p, text = _read_text(path)
    lines = text.splitlines()
    h = scan_hierarchy(lines, str(p))
    from proact.motion.skeleton import Skeleton

    skel = Skeleton.from_bvh_hierarchy(h)
    check_hierarchy(skel.names, list(skel.parents), h.channels, str(p))
    end = len(lines) if h.motion_line is None else h.motion_line
    return "\n".join(lines[:end]).rstrip() + "\n"


def official_frames(
    angles: np.ndarray, root_pos: np.ndarray | None = None, extra: dict[str, np.ndarray] | None = None
) -> np.ndarray:
    """``(T, 23)`` G1-23 angles (rad) [+ root positions (T, 3) m, extra hinges] -> ``(T, 159)``
    channel frames of the official hierarchy (degrees, centimetres), helpers set."""
    angles = np.asarray(angles, dtype=np.float64)
    t = angles.shape[0]
    if angles.ndim != 2 or angles.shape[1] != len(G1_23_JOINTS):
        raise MotionError(None, f"official BVH needs (T, {len(G1_23_JOINTS)}) angles, got {angles.shape}")
    if not np.isfinite(angles).all():
        raise MotionError(None, "official BVH angles contain NaN/Inf")
    n_ch = len(ROOT_CHANNELS) + 3 * (len(OFFICIAL_JOINTS) - 1)
    frames = np.zeros((t, n_ch))
    starts = [0] + [len(ROOT_CHANNELS) + 3 * (i - 1) for i in range(1, len(OFFICIAL_JOINTS))]
    index = {n: i for i, n in enumerate(OFFICIAL_JOINTS)}
    frames[:, 3:6] = UP_ROTATION_DEG
    if root_pos is not None:
        root_pos = np.asarray(root_pos, dtype=np.float64)
        if root_pos.shape != (t, 3) or not np.isfinite(root_pos).all():
            raise MotionError(
                None, f"official BVH root positions must be finite (T, 3), got {root_pos.shape}"
            )
        frames[:, 0:3] = (root_pos - PELVIS_REST[None]) @ _up_matrix().T * 100.0
    for name, zyx in HELPER_EULER_DEG.items():
        frames[:, starts[index[name]] : starts[index[name]] + 3] = zyx
    for k, j in enumerate(G1_23_JOINTS):
        b = BVH_JOINT_OF[j]
        frames[:, _column(starts[index[b]], b)] = np.rad2deg(angles[:, k])
    for name, values in (extra or {}).items():
        if name not in EXTRA_HINGES:
            raise MotionError(
                None, f"{name!r} is not an extra hinge of the official hierarchy: {EXTRA_HINGES}"
            )
        frames[:, _column(starts[index[name]], name)] = np.rad2deg(np.asarray(values, dtype=np.float64))
    return frames


def format_official_bvh(hierarchy_text: str, frames: np.ndarray, fps: float = FPS) -> str:
    """The authors' file layout: their HIERARCHY text verbatim, then MOTION with 6-decimal frames."""
    body = "\n".join(" ".join(f"{v:.6f}" for v in row) for row in frames)
    return f"{hierarchy_text.rstrip()}\nMOTION\nFrames: {len(frames)}\nFrame Time: {1.0 / fps}\n{body}\n"


def write_official_bvh(
    path: str | PathLike[str],
    hierarchy_text: str,
    angles: np.ndarray,
    root_pos: np.ndarray | None = None,
    fps: float = FPS,
    extra: dict[str, np.ndarray] | None = None,
) -> Path:
    """Write G1-23 angles as an official-hierarchy BVH (see :func:`official_frames`)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(format_official_bvh(hierarchy_text, official_frames(angles, root_pos, extra), fps))
    return p


__all__ = [
    "BVH_JOINT_OF",
    "EXTRA_HINGES",
    "HELPER_EULER_DEG",
    "JOINT_CHANNELS",
    "OFFICIAL_JOINTS",
    "PELVIS_REST",
    "ROOT_CHANNELS",
    "UP_ROTATION_DEG",
    "OfficialMotion",
    "check_hierarchy",
    "format_official_bvh",
    "hinge_axis",
    "motion_from_bvh",
    "official_frames",
    "read_hierarchy_text",
    "read_official_bvh",
    "resample_angles",
    "write_official_bvh",
]
