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

Solve. ``mode="whole_clip"`` (the default for a clip): an IK pass with the joint range and
collision avoidance only, then :func:`proact.robot.retarget.smooth.feasible_trajectory`: over
the whole clip, the joint trajectory nearest that pass within the range (less
``range_margin``), ``vel_margin`` x the operating velocity and ``acc_limit``, the error of
each arm and leg chain weighed by how much it turns the limb's bones (``limb_metric``: the
bone-direction Jacobians of the first pass, ``Retargeter._limb_metric``). A causal follower
brakes for a stroke only when it arrives; looking ahead, a joint starts early and stops
late, so a stroke faster than the robot costs the least its limits allow
(pybvh_bvh_example's right forearm: 63 deg p95 causal, 14.7 whole-clip). ``mode="causal"``
(and :meth:`Retargeter.step`, streaming): every bound in the per-frame IK. Per 30 fps frame,
``iterations`` QP solves with ``dt = 1/(30 iterations)``. Tasks:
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
(:mod:`proact.robot.limbs`) compares every human and robot limb direction per frame. The
whole-clip output goes through the same post-check frame by frame.

Joint check. The result's range, velocity, acceleration and self-contact counts are measured
on the output angles by :func:`proact.robot.retarget.violations.count_joint_violations`
(thresholds in ``configs/robot/joint_check.yaml``), never taken from the solver's switches:
``velocity_limits=False`` is counted against the same operating limits. The report, the
retarget speed suite and the deployment check's commanded-motion figures count with it.

Modules: ``config`` (RetargetConfig, RetargetResult), ``targets`` (TargetBuilder: the
mapping and the per-clip targets), ``solver`` (Retargeter: the IK loop and post-check),
``box_limit`` (the joint box), ``smooth`` (the whole-clip pass), ``violations`` (the joint
check), ``export`` (the authors' joint CSV and G1-hierarchy BVH), ``geometry`` (rotation
helpers, low-pass), ``source`` (BVH input at 30 fps, what resampling did, units), ``adversarial`` (midline-crossing sweeps), ``corpus`` (a clip
corpus retargeted), ``report`` (the checks report of ``data_prep/retarget_to_g1.py``).
"""

from __future__ import annotations

from proact.robot.joint_maps import (  # noqa: F401 - re-exported
    PRESETS,
    ROBOT_FRAMES,
    ResolvedMap,
    detect_joint_map,
    resolve_joint_map,
)
from proact.robot.retarget.adversarial import adversarial_motion
from proact.robot.retarget.config import RetargetConfig, RetargetResult
from proact.robot.retarget.corpus import json_safe, retarget_corpus
from proact.robot.retarget.solver import Retargeter
from proact.robot.retarget.targets import TRUNK_FRAMES, TargetBuilder

JOINT_MAPS = PRESETS  # the preset names (kept for callers of the old table)

__all__ = [
    "JOINT_MAPS", "PRESETS", "ROBOT_FRAMES", "TRUNK_FRAMES", "ResolvedMap", "RetargetConfig", "RetargetResult",
    "Retargeter", "TargetBuilder", "adversarial_motion", "detect_joint_map", "json_safe", "resolve_joint_map",
    "retarget_corpus",
]  # fmt: skip
