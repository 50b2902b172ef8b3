"""Settings of the G1 retargeter and the per-clip result with its check figures."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from proact.motion.g1_format import G1MotionFormat, robot_of_angles
from proact.robot.joint_maps import ResolvedMap, resolve_joint_map
from proact.robot.limbs import DEFAULT_THRESHOLD_DEG, limb_direction_errors, summarize_limb_errors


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
    # "whole_clip": an IK pass with the range and collision bounds, then the joint
    # trajectory nearest it within every bound over the whole clip (look-ahead, see
    # proact.robot.retarget.smooth); "causal": every bound in the per-frame IK (streaming)
    mode: str = "whole_clip"
    vel_margin: float = 0.99  # the whole-clip pass plans within this fraction of the velocity/acc bounds
    # rad, the whole-clip pass's largest residual: well inside the 2 % between the planned
    # bounds (vel_margin) and the joint check's (1.01 x): 0.0018 rad on the acceleration step
    smooth_tol: float = 3e-4
    smooth_max_iter: int = 400
    smooth_rho: float = 3.0  # the ADMM penalty (convergence speed only, not the solution)
    # weigh the whole-clip pass's joint error by how much it turns the limbs (see
    # Retargeter._limb_metric); eps (per rad^2) keeps joints that turn no bone in place
    limb_metric: bool = True
    limb_metric_eps: float = 0.2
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
    # the robot option solved for (configs/robot/<name>.yaml): g1_29dof adds waist roll/pitch
    # and wrist pitch/yaw to the IK (the palm site then sits on the wrist-yaw body)
    robot: str = "g1_23dof"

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

    angles: np.ndarray  # (T,J) in the robot option's joint order (G1_23_JOINTS for g1_23dof)
    root_pos: np.ndarray  # (T,3) pelvis position (m)
    ik_error: np.ndarray  # (T,) mean position error over position-tracked frames (m)
    ik_error_max: np.ndarray  # (T,) worst frame
    min_self_distance: np.ndarray  # (T,) over the proxy pairs (m), after the post-check
    closest_pair: list[str]  # (T,) name of the closest proxy pair
    limit_clips: int  # joint values clipped back into range by the post-check
    velocity_clips: int  # joint steps clipped to vmax / 30 by the post-check
    collision_repairs: int  # frames pulled back towards the previous frame
    # measured on the output angles (count_joint_violations), whatever the solver settings
    limit_violations: int  # joint-frames outside the range
    velocity_violations: int  # joint-steps over vel_factor x the operating limit
    collision_frames: int  # frames with min proxy distance < contact_distance_m
    max_penetration: float  # m (0 if none)
    seconds: float
    cpu_seconds: float = 0.0  # process CPU time (what one free core would take)
    acc_violations: int = 0  # joint-frames above the joint check's acceleration threshold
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
    # count_joint_violations of the output (proact.robot.retarget.violations)
    joint_check: dict[str, Any] = field(default_factory=dict)
    smooth_iterations: int = 0  # of the whole-clip pass (0: causal)
    smooth_residual: float = 0.0  # rad
    root_quat: np.ndarray | None = field(
        repr=False, default=None
    )  # (T,4) w x y z, floating base (None: pinned, upright)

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
        """(T,J+6) G1 motion vectors (:class:`G1MotionFormat` of the robot whose joints
        ``angles`` holds: 23 -> D 29, 29 -> D 35)."""
        return G1MotionFormat.for_robot(robot_of_angles(self.angles.shape[1])).encode(
            self.angles, self.root_pos
        )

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
