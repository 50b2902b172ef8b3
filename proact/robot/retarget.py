"""Human motion -> Unitree G1-23 joint angles with mink differential IK.

Reading the source. Everything comes from the file, nothing from an assumed rest pose:

- joint map: detected from the joint names (:mod:`proact.robot.joint_maps`: CMU,
  Mixamo with any ``prefix:``, Shoulder/Elbow/Wrist, SeG-51, LAFAN1, BEAT) or given as a
  preset, a JSON/YAML map file or per-field overrides;
- axes: ``source_up``/``source_forward`` (None: detected from the rest pose, see
  :func:`proact.robot.rest.detect_axes`) give the rotation ``C`` from source to robot
  axes (x forward, y left, z up), applied to every FK position and rotation, i.e. to the
  whole rest frame;
- rest pose: limb targets are built from world-space bone directions, which do not
  depend on the rest pose, so T-pose, A-pose, arms-down and splayed-leg rests give the
  same robot pose for the same world pose.

Targets. Each mapped robot frame ``f`` takes its target from a source joint ``j``,
built down the mapped chain so the robot keeps its own proportions:

- limb frames (elbows, palms, knees, ankles): ``p_f = p_a + |r_f - r_a| u``, with ``a``
  the nearest mapped ancestor, ``r`` robot frame positions in a robot T-pose and ``u``
  the unit direction from ``a``'s source joint to ``j`` in world space (robot axes);
- trunk frames (torso, head, shoulder and hip anchors): ``p_f = p_a + R (r_f - r_a)``
  with ``R`` the heading of the source parent's world rotation (``trunk_yaw_only``: the
  23-DoF G1 has waist yaw only) or that full rotation;
- orientations: the source joint's world rotation relative to its rest, applied to the
  robot frame's T-pose orientation turned onto the source's rest bone direction
  (``A_f``, the smallest rotation taking the robot's T-pose bone onto the source's rest
  bone), so an arms-down rest does not turn the palms by 90 degrees.

Root. ``pelvis="pinned"`` fixes the pelvis at the standing pose and removes the source
pelvis orientation per frame, all of it (``limb_frame="pelvis"``, the default) or only its
heading (``"heading"``); ``"tracked"`` adds a floating base with a pelvis FrameTask, the
root translation scaled by the hip-height ratio, after an initial-yaw alignment of the
whole clip to face +X.

Limb frame. The limb-direction check and, with a pinned pelvis, the limb targets use the
pelvis frame: the human bone in the human's pelvis frame, the robot bone in the robot's.
A pinned G1 cannot tilt its pelvis, so a source that bends at the hips (a crouch with the
pelvis pitched 50 degrees) is copied as a posture relative to the pelvis, the way its
joints are set, not as world directions the upright robot could only reach with hip and
knee angles the human never had (the thigh of a crouch is horizontal in the world but
flexed 140 degrees from the pelvis). Legs: this is the pose a robot whose pelvis is
later tracked would need. Arms: a gesture is read against the body that makes it, so a
speaker leaning forward with the arms hanging gives a G1 with its arms raised by the lean
relative to its upright trunk; ``limb_frame="heading"`` keeps world directions (yaw
removed) instead, for pointing at things in the room. Measured on the real BVH files in
``experiments/retarget_real/README.md``.

Solve. Per 30 fps frame, ``iterations`` QP solves with ``dt = 1/(30 iterations)``. Tasks:
one stacked task (:mod:`proact.robot.ik_task`; ``ik_task="bone"``: limb frames as bone
vectors from their anchor, so a blocked or lagging joint does not drag the next bone's
direction; ``"position"``/``"frame"``: absolute positions, stacked or as mink FrameTasks)
and a posture task. Limits (passed to mink's ``solve_ik`` by keyword -- positional
``limits`` lands in ``safety_break``): one box per joint that intersects the joint range
(as mink's ConfigurationLimit), the velocity bound ``vmax dt`` (as its VelocityLimit, so
the frame-to-frame velocity is within ``vmax``) and the acceleration box; and a
CollisionAvoidanceLimit on the capsule proxies keeps arm-trunk, arm-arm and leg-leg
distances. mink bounds the normal displacement by ``gain (d - d_min) / dt``; to make that
a bound on the distance actually closed per step, the gain handed to mink is
``collision_gain dt``.

Post-solve check (every frame): clip to joint ranges, clip the frame step to ``vmax /
30``, and measure the proxy distances; a frame that still penetrates deeper than
``max_penetration`` is pulled back towards the previous (clear) frame by bisection.
Every correction is counted in :class:`RetargetResult`, and the limb-direction check
(:mod:`proact.robot.limbs`) compares every human and robot limb direction per frame.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from proact._lazy import require
from proact.errors import ConfigError, RetargetError
from proact.robot.g1 import G1Model, G1MotionFormat, load_g1
from proact.robot.joint_maps import (  # noqa: F401 - re-exported
    PRESETS,
    ROBOT_FRAMES,
    ResolvedMap,
    detect_joint_map,
    resolve_joint_map,
)
from proact.robot.limbs import (
    DEFAULT_THRESHOLD_DEG,
    bone_directions,
    limb_direction_errors,
    limb_pairs,
    summarize_limb_errors,
)
from proact.robot.rest import Axes, axes_problems, axis_change, detect_axes, side_problems

log = logging.getLogger(__name__)

FPS = 30

TRUNK_FRAMES = {"torso_link", "head", "left_shoulder_roll_link", "right_shoulder_roll_link",
                "left_hip_roll_link", "right_hip_roll_link"}  # fmt: skip
JOINT_MAPS = PRESETS  # the preset names (kept for callers of the old table)


@dataclass
class RetargetConfig:
    # "auto", a preset name, {"file": path}, or robot frame -> source joint (optional "base")
    joint_map: str | dict[str, Any] = "auto"
    hip_joints: tuple[str, str] | None = None  # (left, right) heading joints; from the map if None
    map_overrides: dict[str, str | None] = field(default_factory=dict)  # frame -> joint (None drops it)
    costs: dict[str, tuple[float, float]] = field(default_factory=dict)  # frame -> (pos, ori)
    source_up: str | None = None  # None: detected from the rest pose (root -> head)
    source_forward: str | None = None  # None: detected (ankle -> toe, else hips x up)
    source_scale: float = 1.0  # source units -> metres
    pelvis: str = "pinned"  # or "tracked"
    iterations: int = 1  # 2+ gives the same error on 30 fps input (warm start), at half the speed
    first_frame_iterations: int = 10  # from the standing pose; converged by ~8 on synthdyad
    posture_cost: float = 0.05
    damping: float = 1e-3
    velocity_limits: bool = True
    vel_fraction: float = 0.2  # of the URDF motor maxima (see proact.robot.g1)
    # per-joint acceleration bound on the output (rad/s^2, None: off): without it the IK
    # answers fast source strokes with velocity spikes no PD-tracked arm can follow
    acc_limit: float | None = 80.0
    # rad kept inside each joint range by the IK: a PD-tracked joint commanded to the end
    # of its range at speed overshoots it (the simulator counts beyond 0.01 rad)
    range_margin: float = 0.02
    collision_avoidance: bool = True
    collision_gain: float = 0.5
    min_distance: float = 0.01  # kept between proxies by the QP (m)
    detection_distance: float = 0.08  # pairs closer than this enter the QP (m)
    max_penetration: float = 0.0  # post-check repairs frames deeper than this (m)
    filter_cutoff_hz: float | None = None  # zero-phase low-pass of the source targets
    # the 23-DoF G1 has waist yaw only: build trunk targets (torso, head, shoulders, hip
    # anchors) from the heading of the source trunk, so a leaning speaker does not make
    # them unreachable and drag the arms; arm/leg segments keep their full rotations
    trunk_yaw_only: bool = True
    solver: str = "daqp"

    limb_threshold_deg: float = DEFAULT_THRESHOLD_DEG  # limb-direction check: p95 bound
    # frame of the limb check, and of the limb targets with a pinned pelvis: "pelvis"
    # (the source pelvis's full rotation) or "heading" (its yaw only)
    limb_frame: str = "pelvis"
    # IK tasks: "bone" (one stacked task, limb frames as bone vectors from their anchor),
    # "position" (stacked, absolute positions) or "frame" (one mink FrameTask per frame)
    ik_task: str = "bone"

    def resolve(self, skeleton: Any) -> ResolvedMap:
        """The joint map resolved against ``skeleton`` (see :mod:`proact.robot.joint_maps`)."""
        return resolve_joint_map(skeleton, self.joint_map, self.hip_joints, self.map_overrides)


@dataclass
class RetargetResult:
    """Output of one clip. Arrays are per frame."""

    angles: np.ndarray  # (T,23) G1_23_JOINTS order
    root_pos: np.ndarray  # (T,3) pelvis position (m)
    ik_error: np.ndarray  # (T,) mean position error over position-tracked frames (m)
    ik_error_max: np.ndarray  # (T,) worst frame
    min_self_distance: np.ndarray  # (T,) over the proxy pairs (m), after the post-check
    closest_pair: list[str]  # (T,) name of the closest proxy pair
    limit_clips: int  # joint values clipped back into range by the post-check
    velocity_clips: int  # joint steps clipped to vmax / 30 by the post-check
    collision_repairs: int  # frames pulled back towards the previous frame
    limit_violations: int  # after the post-check (must be 0)
    velocity_violations: int  # after the post-check, frames >= 1 (must be 0)
    collision_frames: int  # frames with min distance < 0
    max_penetration: float  # m (0 if none)
    seconds: float
    cpu_seconds: float = 0.0  # process CPU time (what one free core would take)
    acc_violations: int = 0  # joint-frames above acc_limit (the bound relaxed or a repair)
    acc_relaxed: int = 0  # solves where the acceleration bound had to be dropped
    max_acc: float = 0.0  # rad/s^2
    qp_solves: int = 0  # QP solves over the clip (the first frame takes first_frame_iterations)
    target_pos: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))  # (T,K,3)
    robot_pos: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))  # (T,K,3)
    frame_names: list[str] = field(default_factory=list)
    # limb-direction check (proact.robot.limbs): per limb, unit directions (T,3) of the
    # human and the robot bone, each in its own pelvis frame (``limb_frame``), and their
    # angle (T,) degrees
    human_limb_dirs: dict[str, np.ndarray] = field(repr=False, default_factory=dict)
    robot_limb_dirs: dict[str, np.ndarray] = field(repr=False, default_factory=dict)
    limb_threshold_deg: float = DEFAULT_THRESHOLD_DEG

    @property
    def limb_errors(self) -> dict[str, np.ndarray]:
        """Per limb (T,) angle in degrees between the human and the robot bone."""
        return limb_direction_errors(self.human_limb_dirs, self.robot_limb_dirs)

    def limb_check(self) -> dict[str, Any]:
        """:func:`proact.robot.limbs.summarize_limb_errors` of this clip (p95 per limb, verdict)."""
        return summarize_limb_errors(self.limb_errors, self.limb_threshold_deg)

    @property
    def frames(self) -> int:
        return len(self.angles)

    @property
    def fps(self) -> float:
        return self.frames / self.seconds if self.seconds > 0 else float("inf")

    def motion(self) -> np.ndarray:
        """(T,29) G1 motion vectors (:class:`G1MotionFormat`)."""
        return G1MotionFormat().encode(self.angles, self.root_pos)

    def summary(self) -> dict[str, Any]:
        lc = self.limb_check()
        return {
            "frames": self.frames, "seconds": self.seconds, "fps": self.fps,
            "ik_error_mean": float(self.ik_error.mean()), "ik_error_p95": float(np.percentile(self.ik_error, 95)),
            "ik_error_max": float(self.ik_error_max.max()),
            "min_self_distance": float(self.min_self_distance.min()),
            "limit_clips": self.limit_clips, "velocity_clips": self.velocity_clips,
            "collision_repairs": self.collision_repairs, "limit_violations": self.limit_violations,
            "velocity_violations": self.velocity_violations, "collision_frames": self.collision_frames,
            "max_penetration": self.max_penetration, "acc_violations": self.acc_violations,
            "acc_relaxed": self.acc_relaxed, "max_acc": self.max_acc,
            "limb_p95_deg": {k: v["p95_deg"] for k, v in lc["limbs"].items()},
            "limb_check": lc["verdict"],
        }  # fmt: skip


def _lowpass(x: np.ndarray, cutoff: float, fps: float = FPS) -> np.ndarray:
    signal = require("scipy.signal", "temporal filtering")
    if len(x) < 16:
        return x
    b, a = signal.butter(2, min(cutoff / (fps / 2), 0.99))
    return signal.filtfilt(b, a, x, axis=0)


def _rot_z(yaw: Any) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.zeros((*np.shape(yaw), 3, 3))
    R[..., 0, 0], R[..., 0, 1], R[..., 1, 0], R[..., 1, 1], R[..., 2, 2] = c, -s, s, c, 1.0
    return R


def _rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(3,3) the smallest rotation taking direction ``a`` (3,) onto ``b`` (3,) (I if either is 0)."""
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    if na < 1e-9 or nb < 1e-9:
        return np.eye(3)
    a, b = a / na, b / nb
    v, c = np.cross(a, b), float(a @ b)
    if c < -1 + 1e-9:  # opposite: any perpendicular axis, half a turn
        axis = np.cross(a, [1.0, 0, 0] if abs(a[0]) < 0.9 else [0, 1.0, 0])
        axis /= np.linalg.norm(axis)
        return 2 * np.outer(axis, axis) - np.eye(3)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1 + c)


def _joint_box_limit(
    mink: Any, model: Any, g: G1Model, vstep: np.ndarray | None, gain: float = 0.95, margin: float = 0.0,
) -> Any:  # fmt: skip
    """One mink Limit for the three per-joint boxes on a solve's displacement ``dq``:

    - joint range, as mink's ConfigurationLimit (same ``gain``):
      ``gain (q_lower - q) <= dq <= gain (q_upper - q)``;
    - velocity, as mink's VelocityLimit: ``|dq| <= vstep`` (``vstep`` (23,) = vmax dt;
      None or ``velocity = False``: off);
    - acceleration: ``lo <= dq <= hi`` (set per frame; None: off).

    The range is narrowed by ``margin`` (rad) on both ends.

    Their intersection is one box, so the QP gets 2 x 23 rows instead of 6 x 23 and three
    Python limit evaluations become one (the same feasible set)."""
    from mink.limits.limit import Constraint

    dadr, qadr = g.dadr, g.qadr
    P = np.eye(model.nv)[dadr]
    G = np.vstack([P, -P])
    lower, upper = g.q_lower + margin, g.q_upper - margin

    class JointBoxLimit(mink.Limit):
        def __init__(self) -> None:
            self.lo: np.ndarray | None = None
            self.hi: np.ndarray | None = None
            self.velocity = vstep is not None

        def compute_qp_inequalities(self, configuration: Any, dt: float) -> Any:
            q = configuration.q[qadr]
            lo, hi = gain * (lower - q), gain * (upper - q)
            if self.velocity and vstep is not None:
                lo, hi = np.maximum(lo, -vstep), np.minimum(hi, vstep)
            if self.lo is not None and self.hi is not None:
                lo, hi = np.maximum(lo, self.lo), np.minimum(hi, self.hi)
            return Constraint(G=G, h=np.concatenate([hi, -lo]))

    return JointBoxLimit()


class Retargeter:
    """Retarget clips of one source skeleton to the G1 (reuse it across clips)."""

    def __init__(self, skeleton: Any, cfg: RetargetConfig | None = None, mjcf: str | None = None) -> None:
        self.cfg = cfg = cfg or RetargetConfig()
        self.mujoco = require("mujoco", "G1 retargeting")
        self.mink = require("mink", "G1 retargeting")
        if cfg.pelvis not in ("pinned", "tracked"):
            raise ConfigError(f"pelvis must be 'pinned' or 'tracked', got {cfg.pelvis!r}")
        if cfg.limb_frame not in ("pelvis", "heading"):
            raise ConfigError(f"limb_frame must be 'pelvis' or 'heading', got {cfg.limb_frame!r}")
        if cfg.ik_task not in ("bone", "position", "frame"):
            raise ConfigError(f"ik_task must be 'bone', 'position' or 'frame', got {cfg.ik_task!r}")
        if cfg.iterations < 1:
            raise ConfigError("iterations must be >= 1")
        self.skeleton = skeleton
        self.map: ResolvedMap = cfg.resolve(skeleton)
        jmap, hips = self.map.joints, self.map.hip_joints
        self.axes: Axes = detect_axes(skeleton, jmap, hips, cfg.source_up, cfg.source_forward)
        self.C = axis_change(self.axes.up, self.axes.forward)
        # a swapped map or a flipped forward axis puts mapped left joints on the right
        self.side_problems = side_problems(skeleton, self.C, jmap, hips)
        self.axes_problems = axes_problems(skeleton, self.C, jmap)
        self.hips = (skeleton.index(hips[0]), skeleton.index(hips[1]))
        # proxies carry a private collision bit in the IK model: mink filters pairs by
        # contype/conaffinity
        self.g1: G1Model = load_g1(
            mjcf, floating=cfg.pelvis == "tracked", proxies=True, proxy_bits=8, meshes=False,
            vel_fraction=cfg.vel_fraction,
        )  # fmt: skip
        self._setup_frames(jmap)
        self._setup_ik()
        self.reset()

    # -- geometry of the mapping ---------------------------------------------------------
    def _robot_tpose(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World positions/rotations of the mapped robot frames in a T-pose (FK only:
        the straight elbow is outside the G1's range), and the standing pelvis position."""
        mujoco, g = self.mujoco, self.g1
        m = g.model
        d = mujoco.MjData(m)
        q = np.zeros(23)
        q[g.joint_index("left_shoulder_roll_joint")] = math.pi / 2
        q[g.joint_index("right_shoulder_roll_joint")] = -math.pi / 2
        q[g.joint_index("left_elbow_joint")] = math.pi / 2
        q[g.joint_index("right_elbow_joint")] = math.pi / 2
        d.qpos[:] = g.qpos_from_joints(q)
        mujoco.mj_kinematics(m, d)
        pos, rot = [], []
        for f in self.frame_names:
            if ROBOT_FRAMES[f][0] == "site":
                i = m.site(f).id
                pos.append(d.site_xpos[i].copy())
                rot.append(d.site_xmat[i].reshape(3, 3).copy())
            else:
                i = m.body(f).id
                pos.append(d.xpos[i].copy())
                rot.append(d.xmat[i].reshape(3, 3).copy())
        return np.array(pos), np.array(rot), d.xpos[m.body("pelvis").id].copy()

    def _setup_frames(self, jmap: dict[str, str]) -> None:
        sk = self.skeleton
        if "pelvis" not in jmap:
            raise ConfigError("joint_map must map 'pelvis' (the chain root)")
        # order frames by source depth so anchors come first
        depth = {}
        for i in range(sk.num_joints):
            p, k = sk.parents[i], 0
            while p >= 0:
                p, k = sk.parents[p], k + 1
            depth[i] = k
        names = sorted(jmap, key=lambda f: depth[sk.index(jmap[f])])
        self.frame_names = names
        self.src_idx = np.array([sk.index(jmap[f]) for f in names])
        src_set = {int(j): k for k, j in enumerate(self.src_idx)}
        anchor = []
        for k, j in enumerate(self.src_idx):
            if k == 0:
                anchor.append(-1)
                continue
            p = sk.parents[j]
            while p >= 0 and p not in src_set:
                p = sk.parents[p]
            if p < 0:
                raise RetargetError(f"source joint '{jmap[names[k]]}' is not below the mapped root '{jmap[names[0]]}'")
            anchor.append(src_set[p])
        self.anchor = anchor
        self.src_parent = np.array([max(sk.parents[j], 0) for j in self.src_idx])
        self.r_pos, self.r_rot, self.pelvis0 = self._robot_tpose()
        costs = {f: (ROBOT_FRAMES[f][1], ROBOT_FRAMES[f][2]) for f in names}
        for f, c in self.cfg.costs.items():
            if f not in costs:
                raise ConfigError(f"costs given for unmapped frame {f!r}")
            costs[f] = (float(c[0]), float(c[1]))
        if self.cfg.pelvis == "pinned":
            costs["pelvis"] = (0.0, 0.0)
        self.costs = costs
        rest = sk.rest_positions() @ self.C.T * self.cfg.source_scale  # (J,3) robot axes
        # hip height ratio for the tracked root translation: root above the lowest joint
        src_h = float(rest[self.src_idx[0], 2] - rest[:, 2].min())
        self.height_ratio = self.pelvis0[2] / src_h if src_h > 0.1 else 1.0
        K = len(names)
        self.is_limb = np.array([k > 0 and f not in TRUNK_FRAMES and f != "pelvis" for k, f in enumerate(names)])
        self.src_anchor = np.array([self.src_idx[max(a, 0)] for a in anchor])
        self.seg_len = np.array([np.linalg.norm(self.r_pos[k] - self.r_pos[max(a, 0)]) for k, a in enumerate(anchor)])
        # A_k: the robot's T-pose bone turned onto the source's rest bone, so orientation
        # targets do not assume the source rests in a T-pose
        A = np.broadcast_to(np.eye(3), (K, 3, 3)).copy()
        for k in np.flatnonzero(self.is_limb):
            A[k] = _rotation_between(self.r_pos[k] - self.r_pos[anchor[k]], rest[self.src_idx[k]] - rest[self.src_anchor[k]])
        self.rest_align = A
        self.r_rot_aligned = A @ self.r_rot
        self.limb_pairs = limb_pairs(names)

    def _setup_ik(self) -> None:
        mink, g, cfg = self.mink, self.g1, self.cfg
        m = g.model
        self.config = mink.Configuration(m)
        self.tasks: list[Any] = []
        self.task_frames: list[int] = []
        for k, f in enumerate(self.frame_names):
            pc, oc = self.costs[f]
            if pc <= 0 and oc <= 0:
                continue
            if cfg.ik_task == "frame":
                t = mink.FrameTask(f, ROBOT_FRAMES[f][0], position_cost=pc, orientation_cost=oc, lm_damping=1e-2)
                self.tasks.append(t)
            self.task_frames.append(k)
        self.pos_tracked = [k for k in self.task_frames if self.costs[self.frame_names[k]][0] > 0]
        self.stacked = None
        if cfg.ik_task != "frame":
            self._setup_stacked(m)
            self.tasks.append(self.stacked)
        self._is_site = np.array([ROBOT_FRAMES[f][0] == "site" for f in self.frame_names])
        self._site_ids = [m.site(f).id for f in self.frame_names if ROBOT_FRAMES[f][0] == "site"]
        self._body_ids = [m.body(f).id for f in self.frame_names if ROBOT_FRAMES[f][0] != "site"]
        self._pelvis_id = m.body("pelvis").id
        self.posture = mink.PostureTask(m, cost=cfg.posture_cost)
        q0 = g.qpos_from_joints(g.standing_pose(), root_pos=self.pelvis0, root_quat=np.array([1.0, 0, 0, 0]))
        self.q_stand = q0
        self.posture.set_target(q0)
        self.tasks.append(self.posture)
        self.dt = 1.0 / (FPS * cfg.iterations)
        if cfg.acc_limit is not None and cfg.acc_limit <= 0:
            raise ConfigError(f"acc_limit must be > 0 or None, got {cfg.acc_limit}")
        # joint range, velocity and acceleration: one box (see _joint_box_limit)
        self.joint_box = _joint_box_limit(
            mink, m, g, g.vel_limit * self.dt if cfg.velocity_limits else None, margin=cfg.range_margin
        )
        self.limits: list[Any] = [self.joint_box]
        if cfg.collision_avoidance:
            pairs = [([f"proxy_{a}"], [f"proxy_{b}"]) for a, b in g.proxy_pair_names]
            self.collision = mink.CollisionAvoidanceLimit(
                m, pairs, gain=cfg.collision_gain * self.dt,
                minimum_distance_from_collisions=cfg.min_distance,
                collision_detection_distance=cfg.detection_distance,
            )  # fmt: skip
            self.limits.append(self.collision)
        else:
            self.collision = None

    def _setup_stacked(self, m: Any) -> None:
        """One :func:`proact.robot.ik_task.stacked_frame_task` for every tracked frame:
        limb frames as bone vectors from their anchor (``ik_task="bone"``) or absolute
        positions (``"position"``), the other frames absolute, orientations where costed."""
        from proact.robot.ik_task import TaskRow, stacked_frame_task

        def ref(k: int) -> tuple[str, int]:
            f = self.frame_names[k]
            kind = ROBOT_FRAMES[f][0]
            return (kind, m.site(f).id if kind == "site" else m.body(f).id)

        rows, pos_k, pos_a, rot_k = [], [], [], []
        for k in self.task_frames:
            pc, _ = self.costs[self.frame_names[k]]
            if pc > 0:
                as_bone = self.cfg.ik_task == "bone" and self.is_limb[k]
                a = self.anchor[k] if as_bone else -1
                rows.append(TaskRow("bone" if as_bone else "pos", ref(k), pc, ref(a) if as_bone else None))
                pos_k.append(k)
                pos_a.append(a)
        for k in self.task_frames:
            _, oc = self.costs[self.frame_names[k]]
            if oc > 0:
                rows.append(TaskRow("rot", ref(k), oc))
                rot_k.append(k)
        self.stacked = stacked_frame_task(self.mink, self.mujoco, m, rows)
        self._st_pos_k = np.array(pos_k, dtype=int)
        self._st_pos_a = np.array(pos_a, dtype=int)
        self._st_bone = self._st_pos_a >= 0
        self._st_rot_k = np.array(rot_k, dtype=int)

    # -- targets ---------------------------------------------------------------------------
    def _alignment(self, rotmats: np.ndarray, root_pos: np.ndarray) -> tuple[float, np.ndarray]:
        """Heading (rad) and root position (robot axes, m) of the first frame."""
        pos = np.einsum("ab,jb->ja", self.C, self.skeleton.fk(rotmats[0], root_pos[0])) * self.cfg.source_scale
        left = pos[self.hips[0]] - pos[self.hips[1]]
        fwd = np.cross(left, np.array([0.0, 0.0, 1.0]))
        return float(np.arctan2(fwd[1], fwd[0])), pos[self.src_idx[0]].copy()

    def targets(
        self, rotmats: np.ndarray, root_pos: np.ndarray, align: tuple[float, np.ndarray] | None = None,
        filtered: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
        """Robot-frame targets (T,K,3) positions and (T,K,3,3) rotations for a source clip
        of local rotations (T,J,3,3) and root positions (T,3) (source units).

        ``align``: (heading, root position) the tracked pelvis is aligned to (default:
        the clip's first frame)."""
        sk, C, cfg = self.skeleton, self.C, self.cfg
        pos, wrot = sk.fk(rotmats, root_pos, return_rotations=True)
        pos = np.einsum("ab,tjb->tja", C, pos) * cfg.source_scale
        wrot = C @ wrot @ C.T  # (T,J,3,3) rotation relative to rest, in robot axes
        T = len(pos)
        left = pos[:, self.hips[0]] - pos[:, self.hips[1]]
        fwd = np.cross(left, np.array([0.0, 0.0, 1.0]))
        heading = np.arctan2(fwd[:, 1], fwd[:, 0])
        root = pos[:, self.src_idx[0]]
        if align is None:
            align = (float(heading[0]), root[0].copy())
        Rc = self._source_frame_inv(wrot, heading)  # (T,3,3) world -> source pelvis frame
        if cfg.pelvis == "pinned":
            Rh = Rc  # per frame: remove the source pelvis orientation (or its heading)
            wrot = Rh[:, None] @ wrot
            root_t = np.broadcast_to(self.pelvis0, (T, 3)).copy()
        else:
            Rh = np.broadcast_to(_rot_z(-align[0]), (T, 3, 3))  # initial-yaw alignment
            wrot = Rh[:, None] @ wrot
            rel = np.einsum("tab,tb->ta", Rh, root - align[1])
            root_t = self.pelvis0 + rel * self.height_ratio
            root_t[:, 2] = self.pelvis0[2] + (root[:, 2] - align[1][2]) * self.height_ratio
        K = len(self.frame_names)
        # human frame positions in its pelvis frame (limb-direction check)
        self.last_human_pos = np.einsum("tab,tkb->tka", Rc, pos[:, self.src_idx] - root[:, None])
        tp = np.zeros((T, K, 3))
        tp[:, 0] = root_t
        for k in range(1, K):
            a = self.anchor[k]
            if self.is_limb[k]:  # world-space bone direction: independent of the rest pose
                u = pos[:, self.src_idx[k]] - pos[:, self.src_anchor[k]]
                u = np.einsum("tab,tb->ta", Rh, u)
                u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-12)
                tp[:, k] = tp[:, a] + self.seg_len[k] * u
                continue
            seg = self.r_pos[k] - self.r_pos[a]
            R = wrot[:, self.src_parent[k]]
            if cfg.trunk_yaw_only and self.frame_names[k] in TRUNK_FRAMES:
                R = _rot_z(np.arctan2(R[:, 1, 0], R[:, 0, 0]))
            tp[:, k] = tp[:, a] + np.einsum("tab,b->ta", R, seg)
        tr = wrot[:, self.src_idx] @ self.r_rot_aligned[None]
        if cfg.filter_cutoff_hz and filtered:
            tp = _lowpass(tp, cfg.filter_cutoff_hz)
            # rotations: low-pass the matrix entries, then project back onto SO(3)
            u, _, vt = np.linalg.svd(_lowpass(tr, cfg.filter_cutoff_hz))
            fix = np.ones(u.shape[:-1])
            fix[..., -1] = np.sign(np.linalg.det(u @ vt))
            tr = (u * fix[..., None, :]) @ vt
        return tp, tr

    def _source_frame_inv(self, wrot: np.ndarray, heading: np.ndarray) -> np.ndarray:
        """(T,3,3) rotation from robot axes into the source pelvis frame: the inverse of
        the source pelvis joint's world rotation (``limb_frame="pelvis"``; its rest is
        upright and facing forward, as the axes check requires) or of its heading only
        (``"heading"``). ``wrot`` (T,J,3,3) world rotations, ``heading`` (T,) rad."""
        if self.cfg.limb_frame == "heading":
            return _rot_z(-heading)
        return np.swapaxes(wrot[:, self.src_idx[0]], -1, -2)

    # -- solving ---------------------------------------------------------------------------
    def _solve_frame(self, tp: np.ndarray, tr: np.ndarray, iterations: int, limits: list[Any]) -> None:
        from proact.motion.rotations import rotmat_to_quat

        mink = self.mink
        st = self.stacked
        if st is not None:
            pt = tp[self._st_pos_k]
            if self._st_bone.any():
                pt[self._st_bone] -= tp[self._st_pos_a[self._st_bone]]
            st.pos_target = pt
            st.rot_target = tr[self._st_rot_k]
        else:
            # one vectorised conversion, then assign: SE3.from_rotation_and_translation +
            # set_target's copy cost ~20 % of the frame when done task by task
            k = self.task_frames
            poses = np.concatenate([rotmat_to_quat(tr[k]), tp[k]], axis=1)
            for t, pose in zip(self.tasks[: len(k)], poses, strict=True):  # posture is last
                t.transform_target_to_world = mink.SE3(wxyz_xyz=pose)
        for _ in range(iterations):
            self.n_solves += 1
            try:
                v = mink.solve_ik(
                    self.config, self.tasks, self.dt, self.cfg.solver, damping=self.cfg.damping, limits=limits
                )
            except mink.NoSolutionFound:
                # the acceleration box can contradict a collision bound (a limb arriving
                # fast at its clearance): widen it step by step, drop it last; counted
                box = self.joint_box
                if box.lo is None:
                    raise RetargetError("IK QP infeasible without an acceleration bound") from None
                self.acc_relaxed += 1
                lo, hi = box.lo.copy(), box.hi.copy()
                mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
                v = None
                for widen in (4.0, 16.0):
                    box.lo, box.hi = mid - widen * half, mid + widen * half
                    self.n_solves += 1
                    try:
                        v = mink.solve_ik(self.config, self.tasks, self.dt, self.cfg.solver,
                                          damping=self.cfg.damping, limits=limits)  # fmt: skip
                        break
                    except mink.NoSolutionFound:
                        continue
                if v is None:
                    box.lo = box.hi = None
                    self.n_solves += 1
                    v = mink.solve_ik(self.config, self.tasks, self.dt, self.cfg.solver,
                                      damping=self.cfg.damping, limits=limits)  # fmt: skip
                box.lo, box.hi = lo, hi
            self.config.integrate_inplace(v, self.dt)

    def _frame_positions(self) -> np.ndarray:
        d = self.config.data
        out = np.empty((len(self.frame_names), 3))
        out[self._is_site] = d.site_xpos[self._site_ids]
        out[~self._is_site] = d.xpos[self._body_ids]
        return out

    def reset(self) -> None:
        """Start a new clip/stream: standing pose, no history, counters at zero."""
        self.config.update(self.q_stand.copy())
        self._prev_q: np.ndarray | None = None
        self._prev_step = np.zeros(23)
        self._align: tuple[float, np.ndarray] | None = None
        self.acc_relaxed = 0
        self.n_lim = self.n_vel = self.n_rep = 0
        self.n_solves = 0  # QP solves (mink.solve_ik calls), relaxations included
        self.frame = 0

    def _step(self, tp: np.ndarray, tr: np.ndarray) -> tuple[np.ndarray, float, str, np.ndarray]:
        """Solve one frame from targets (K,3), (K,3,3); post-check; returns the full
        qpos, the smallest proxy distance (m), its pair and the robot frame positions (K,3)."""
        g, cfg = self.g1, self.cfg
        qadr, lo, hi = g.qadr, g.q_lower, g.q_upper
        prev_q = self._prev_q
        data = self.config.data
        anchor_q = self.q_stand if prev_q is None else prev_q
        box = self.joint_box
        box.lo = box.hi = None
        box.velocity = cfg.velocity_limits and prev_q is not None  # the first frame starts from standing
        if cfg.acc_limit is not None:
            if prev_q is not None:  # frame step within prev_step +- a dt^2, split over the iterations
                qj_now = prev_q[qadr]
                amax_step = float(cfg.acc_limit or 0.0) / FPS**2  # change of the per-frame step
                # widened where the joint range ends sooner than the joint can brake,
                # so the box never contradicts the ConfigurationLimit
                m_ = cfg.range_margin
                up, dn = 0.9 * (hi - m_ - qj_now), 0.9 * (lo + m_ - qj_now)
                box.lo = np.minimum(self._prev_step - amax_step, up) / cfg.iterations
                box.hi = np.maximum(self._prev_step + amax_step, dn) / cfg.iterations
        if prev_q is None:
            self._solve_frame(tp, tr, cfg.first_frame_iterations, self.limits)
        else:
            self._solve_frame(tp, tr, cfg.iterations, self.limits)
        q = self.config.q.copy()
        qj = q[qadr]
        clipped = np.clip(qj, lo, hi)
        self.n_lim += int((np.abs(clipped - qj) > 1e-9).sum())
        qj = clipped
        if prev_q is not None and cfg.velocity_limits:
            vstep = g.vel_limit / FPS
            step = np.clip(qj - prev_q[qadr], -vstep, vstep)
            self.n_vel += int((np.abs(prev_q[qadr] + step - qj) > 1e-9).sum())
            qj = prev_q[qadr] + step
        if np.any(qj != q[qadr]):  # the solver's own state is current otherwise
            q[qadr] = qj
            self.config.update(q)
        dmin, i = g.closest_pair(data)
        if dmin < -cfg.max_penetration:
            # bisect back towards the previous frame (the standing pose for the first
            # frame), which was clear
            good, bad = 0.0, 1.0
            for _ in range(12):
                mid = 0.5 * (good + bad)
                qm = q.copy()  # the root keeps its new pose: only relative limb poses collide
                qm[qadr] = anchor_q[qadr] + mid * (qj - anchor_q[qadr])
                self.config.update(qm)
                if g.closest_pair(data)[0] >= -cfg.max_penetration:
                    good = mid
                else:
                    bad = mid
            q = q.copy()
            q[qadr] = anchor_q[qadr] + good * (qj - anchor_q[qadr])
            self.config.update(q)
            dmin, i = g.closest_pair(data)
            self.n_rep += 1
        if prev_q is not None:
            self._prev_step = q[qadr] - prev_q[qadr]
        self._prev_q = q
        self.frame += 1
        return q, dmin, "|".join(g.proxy_pair_names[i]), self._frame_positions()

    def step(self, rotmats: np.ndarray, root_pos: np.ndarray) -> np.ndarray:
        """Streaming use: one frame of local rotations (J,3,3) + root (3,) -> (23,) angles.

        Call :meth:`reset` before a new stream. The tracked-pelvis alignment is fixed on
        the first frame; ``filter_cutoff_hz`` (zero-phase, needs the whole clip) is not
        applied here. ``self.last`` holds the frame's IK error and self-distance.
        """
        rot = np.asarray(rotmats, dtype=np.float64)[None]
        root = np.asarray(root_pos, dtype=np.float64)[None]
        J = self.skeleton.num_joints
        if rot.shape != (1, J, 3, 3) or root.shape != (1, 3):
            raise RetargetError(f"expected one frame (J={J},3,3) and (3,), got {rot.shape[1:]} and {root.shape[1:]}")
        if not (np.isfinite(rot).all() and np.isfinite(root).all()):
            raise RetargetError(f"frame {self.frame}: source motion contains NaN/Inf")
        if self._align is None:
            self._align = self._alignment(rot, root)
        tp, tr = self.targets(rot, root, align=self._align, filtered=False)
        q, dmin, pair, rp = self._step(tp[0], tr[0])
        e = np.linalg.norm(rp[self.pos_tracked] - tp[0, self.pos_tracked], axis=1)
        hd = bone_directions(self.last_human_pos[0], self.limb_pairs)
        rd = bone_directions(self._robot_pelvis_frame(rp[None], self._pelvis_rot()[None])[0], self.limb_pairs)
        self.last = {
            "ik_error": float(e.mean()), "min_self_distance": dmin, "closest_pair": pair,
            "human_limb_dirs": hd, "robot_limb_dirs": rd,
            "limb_errors_deg": {k: float(v[0]) for k, v in limb_direction_errors(hd, rd).items()},
        }  # fmt: skip
        return q[self.g1.qadr].copy()

    def _pelvis_rot(self) -> np.ndarray:
        """(3,3) the robot pelvis's world rotation now (its heading only for ``limb_frame="heading"``)."""
        R = self.config.data.xmat[self._pelvis_id].reshape(3, 3)
        if self.cfg.limb_frame == "heading":
            return _rot_z(float(np.arctan2(R[1, 0], R[0, 0])))
        return R.copy()

    def _robot_pelvis_frame(self, rp: np.ndarray, R: np.ndarray) -> np.ndarray:
        """Robot frame positions (T,K,3) -> relative to the pelvis, in its frame ``R`` (T,3,3)."""
        return np.einsum("tba,tkb->tka", R, rp - rp[:, :1])

    def retarget(self, rotmats: np.ndarray, root_pos: np.ndarray, progress: bool | str = False) -> RetargetResult:
        """(T,J,3,3) local rotations + (T,3) root positions (source units) -> G1 clip.

        ``progress``: a tqdm bar over frames (a string names it)."""
        rotmats = np.asarray(rotmats, dtype=np.float64)
        root_pos = np.asarray(root_pos, dtype=np.float64)
        J = self.skeleton.num_joints
        if rotmats.ndim != 4 or rotmats.shape[1:] != (J, 3, 3) or root_pos.shape != (len(rotmats), 3):
            raise RetargetError(f"expected rotations (T,{J},3,3) and root (T,3), got {rotmats.shape} and {root_pos.shape}")
        if len(rotmats) == 0:
            raise RetargetError("source motion has no frames: nothing to retarget")
        if not (np.isfinite(rotmats).all() and np.isfinite(root_pos).all()):
            raise RetargetError("source motion contains NaN/Inf")
        t0, c0 = time.perf_counter(), time.process_time()
        g, cfg = self.g1, self.cfg
        tp, tr = self.targets(rotmats, root_pos)
        T = len(tp)
        lo, hi = g.q_lower, g.q_upper
        angles = np.zeros((T, 23))
        roots = np.zeros((T, 3))
        err = np.zeros(T)
        err_max = np.zeros(T)
        min_d = np.zeros(T)
        closest: list[str] = []
        rpos = np.zeros_like(tp)
        human_pos = self.last_human_pos
        pelvis_rot = np.zeros((T, 3, 3))
        self.reset()
        data = self.config.data
        frames: Any = range(T)
        if progress:
            from tqdm import tqdm

            frames = tqdm(frames, desc=progress if isinstance(progress, str) else "retarget", unit="frame")
        for t in frames:
            q, dmin, pair, rp = self._step(tp[t], tr[t])
            min_d[t] = dmin
            closest.append(pair)
            rpos[t] = rp
            e = np.linalg.norm(rp[self.pos_tracked] - tp[t, self.pos_tracked], axis=1)
            err[t], err_max[t] = e.mean(), e.max()
            angles[t] = q[g.qadr]
            roots[t] = data.xpos[self._pelvis_id]
            pelvis_rot[t] = self._pelvis_rot()
        seconds, cpu_seconds = time.perf_counter() - t0, time.process_time() - c0
        vstep = g.vel_limit / FPS
        lim_v = int(((angles < lo - 1e-9) | (angles > hi + 1e-9)).sum())
        vel_v = int((np.abs(np.diff(angles, axis=0)) > vstep + 1e-9).sum()) if cfg.velocity_limits else 0
        acc = np.abs(np.diff(angles, 2, axis=0)) * FPS**2
        acc_v = int((acc > cfg.acc_limit + 1e-6).sum()) if cfg.acc_limit is not None and T > 2 else 0
        pen = float(max(0.0, -min_d.min()))
        return RetargetResult(
            angles=angles, root_pos=roots, ik_error=err, ik_error_max=err_max, min_self_distance=min_d,
            closest_pair=closest, limit_clips=self.n_lim, velocity_clips=self.n_vel, collision_repairs=self.n_rep,
            limit_violations=lim_v, velocity_violations=vel_v, collision_frames=int((min_d < 0).sum()),
            acc_violations=acc_v, acc_relaxed=self.acc_relaxed, qp_solves=self.n_solves, max_acc=float(acc.max()) if T > 2 else 0.0,
            max_penetration=pen, seconds=seconds, cpu_seconds=cpu_seconds, target_pos=tp, robot_pos=rpos, frame_names=list(self.frame_names),
            human_limb_dirs=bone_directions(human_pos, self.limb_pairs),
            robot_limb_dirs=bone_directions(self._robot_pelvis_frame(rpos, pelvis_rot), self.limb_pairs),
            limb_threshold_deg=cfg.limb_threshold_deg,
        )  # fmt: skip

    def retarget_vectors(self, x: np.ndarray, motion_format: Any) -> RetargetResult:
        """(T,D) motion vectors of a human :class:`MotionFormat` -> G1 clip."""
        rot, root = motion_format.decode_rotmats(np.asarray(x, dtype=np.float64))
        return self.retarget(rot, root)

    def retarget_bvh(self, motion: Any, progress: bool | str = False) -> RetargetResult:
        """A :class:`proact.data.bvh.BVHMotion` (any frame rate; resampled to 30 fps)."""
        from proact.data.bvh import convert as bvh_mod
        from proact.errors import BVHError

        if motion.num_frames == 0:
            raise BVHError(motion.path, "has no frames (Frames: 0): nothing to retarget")
        if abs(motion.fps - FPS) > 1e-6:
            motion = bvh_mod.resample(motion, FPS)
        return self.retarget(motion.local_rotmats(), motion.root_positions(), progress=progress)


def adversarial_motion(
    skeleton: Any, frames: int = 150, seed: int = 0, up: str = "y", forward: str = "z",
    joints: dict[str, str] | None = None,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Arm sweeps that cross the body midline, for collision tests and reports.

    Both upper arms swing forward and across the chest past the other side (so the hands
    and forearms cross each other and pass over the torso), elbows flex, and some frames
    hold the forearm against the belly. The upper-arm and elbow joints come from ``joints``
(a resolved joint map: robot frame -> source joint), else the names
``{Left,Right}{Shoulder,Elbow}``; RetargetError when the skeleton lacks them.
    Returns local rotations (T,J,3,3) and root positions (T,3) in skeleton units.
    """
    from proact.motion.rotations import expmap_to_rotmat

    rng = np.random.default_rng(seed)
    C = axis_change(up, forward)
    J = skeleton.num_joints
    ex = np.zeros((frames, J, 3))
    t = np.linspace(0.0, 1.0, frames)
    # in robot axes (x fwd, y left, z up), mapped back to source axes with C^T
    for side, sgn in (("Left", 1.0), ("Right", -1.0)):
        phase = rng.uniform(0, 2 * np.pi)
        sweep = 0.5 * (1 - np.cos(2 * np.pi * (1.5 * t) + phase))  # 0..1..0
        yaw = sgn * np.deg2rad(-170) * sweep  # rotate the arm from sideways to across
        drop = np.deg2rad(35) * np.sin(2 * np.pi * 2 * t + phase) * sgn  # up/down wobble
        sh = np.stack([drop, np.zeros(frames), yaw], -1)  # roll about x, yaw about z
        el = np.stack([np.zeros(frames), np.zeros(frames), sgn * np.deg2rad(rng.uniform(40, 110)) * sweep], -1)
        s = side.lower()
        names = ((joints or {}).get(f"{s}_shoulder_roll_link", f"{side}Shoulder"),
                 (joints or {}).get(f"{s}_elbow_link", f"{side}Elbow"))  # fmt: skip
        for n in names:
            if n not in skeleton.names:
                raise RetargetError(f"adversarial motion needs the {s} upper arm and elbow; the skeleton has no '{n}'")
        ex[:, skeleton.index(names[0])] = sh @ C  # C^T v per frame
        ex[:, skeleton.index(names[1])] = el @ C
    rot = expmap_to_rotmat(ex)
    root = np.broadcast_to(np.asarray(skeleton.offsets[0], float), (frames, 3)).copy()
    return rot, root


def retarget_corpus(
    src: Any,
    out: Any,
    cfg: RetargetConfig | None = None,
    *,
    corpus: str | None = None,
    max_clips: int | None = None,
    mjcf: str | None = None,
    progress: bool = True,
) -> tuple[dict[str, Any], list[tuple[Any, RetargetResult]]]:
    """Retarget every clip of a human clip corpus (:mod:`proact.data.clips`) to the G1.

    Audio, captions, labels and splits are copied; motion becomes :class:`G1MotionFormat`
    vectors (D = 29) and each clip's ``meta["retarget"]`` holds its check figures.
    Returns the new manifest and the (clip, result) pairs.
    """
    from pathlib import Path

    from proact.data.clips import SPLITS, Clip, load_clips, read_manifest, write_clips
    from proact.errors import DataError
    from proact.motion.representation import MotionFormat

    src, out = Path(src), Path(out)
    manifest = read_manifest(src)
    fmt_d = manifest["motion_format"]
    if fmt_d.get("kind", MotionFormat.kind) != MotionFormat.kind:
        raise DataError(src / "manifest.json", f"motion format {fmt_d.get('kind')!r} is not a human skeleton format")
    fmt = MotionFormat.from_dict(fmt_d, src / "manifest.json")
    cfg = cfg or RetargetConfig()
    rt = Retargeter(fmt.skeleton, cfg, mjcf=mjcf)
    clips = [c for split in SPLITS if split in manifest["splits"] for c in load_clips(src, split)]
    if max_clips is not None:
        clips = clips[: int(max_clips)]
    if not clips:
        raise DataError(src, "corpus has no clips")
    it: Any = clips
    if progress:
        from tqdm import tqdm

        it = tqdm(clips, desc=f"retarget {src.name}", unit="clip")
    pairs: list[tuple[Any, RetargetResult]] = []
    new: list[Any] = []
    for c in it:
        r = rt.retarget_vectors(c.motion, fmt)
        pairs.append((c, r))
        meta = dict(c.meta)
        meta["retarget"] = {k: (round(v, 6) if isinstance(v, float) else v) for k, v in r.summary().items()}
        new.append(Clip(c.clip_id, c.split, r.motion(), c.audio_agent, c.audio_user, c.label, list(c.captions), meta))
    name = corpus or f"{manifest.get('corpus', src.name)}_g1"
    cfg_d = {k: v for k, v in vars(cfg).items()}
    out_manifest = write_clips(
        out, new, corpus=name, motion_format=G1MotionFormat().to_dict(),
        config={"source": str(manifest.get("corpus", src.name)), "retarget": json_safe(cfg_d),
                "max_clips": max_clips, "source_config": manifest.get("config", {})},
        clip_len=int(manifest["clip_len"]), feature_dim=int(manifest["feature_dim"]),
    )  # fmt: skip
    return out_manifest, pairs


def json_safe(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    return x
