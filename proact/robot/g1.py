"""The Unitree G1 as the library sees it: model loading, joints, limits, proxies.

Two robot options (``robot=``, configs/robot/<name>.yaml): ``g1_23dof`` (the default) and
``g1_29dof`` (the authors' robot: waist roll and pitch, wrist pitch and yaw on top).
The shipped ``g1_23dof.xml`` pads its actuator list to the 29 DDS motor slots with six
dummy bodies at z = 20 m; everything here works on a stripped model whose joints are the
option's (:data:`~proact.motion.g1_format.G1_23_JOINTS` or ``G1_29_JOINTS``, the MJCF tree
order), so "joint index" means the same thing in retargeting, motion vectors and the
simulator. Loading ``g1_29dof.xml`` as ``g1_23dof`` locks its six extra joints; asking a
23-DoF file for ``g1_29dof`` is a :class:`RobotError` naming the missing joints.

Velocity limits: the MJCF carries none. :data:`G1_HW_VEL_LIMITS` are the motor maxima of
Unitree's G1 URDF (``unitree_ros/robots/g1_description``: hips/waist yaw 32 rad/s, knees
20 rad/s, ankles, waist roll/pitch and arm joints 37 rad/s, the 29-DoF wrists' pitch and
yaw 22 rad/s). Those are no-load motor speeds, far above
anything safe for gestures, so the operating limits used by default
(:data:`G1_VEL_LIMITS`) are :data:`OPERATING_VEL_FRACTION` (20 %) of them; pass
``vel_fraction`` to :func:`load_g1` to change that.

Self-collision uses capsule proxies (``proxy_*`` geoms, group 4): the torso's convex
hull overlaps the shoulder links in ordinary poses, so mesh distances are useless for
arm-torso checks. In the simulator the proxies never collide (contype = conaffinity = 0)
and are only queried with ``mj_geomDistance``; the IK model gives them a private
collision bit because mink's collision limit filters pairs by contype/conaffinity.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from proact._lazy import require
from proact.errors import RobotError
from proact.motion.g1_format import G1_23_JOINTS, g1_joints
from proact.motion.g1_format import G1MotionFormat as G1MotionFormat  # re-exported: moved to the motion layer
from proact.motion.skeleton import Skeleton

if TYPE_CHECKING:  # pragma: no cover
    import mujoco

ENV_VAR = "PROACT_G1_MJCF"
DEFAULT_ROBOT = "g1_23dof"

LEG_JOINTS = G1_23_JOINTS[:12]
UPPER_JOINTS = G1_23_JOINTS[12:]  # waist + both arms: what gestures drive

# motor maxima from Unitree's G1 URDF <limit velocity=...> (rad/s)
G1_HW_VEL_LIMITS: dict[str, float] = {
    **{f"{s}_{j}_joint": 32.0 for s in ("left", "right") for j in ("hip_pitch", "hip_roll", "hip_yaw")},
    **{f"{s}_knee_joint": 20.0 for s in ("left", "right")},
    **{f"{s}_ankle_{j}_joint": 37.0 for s in ("left", "right") for j in ("pitch", "roll")},
    "waist_yaw_joint": 32.0,
    **{
        f"{s}_{j}_joint": 37.0
        for s in ("left", "right")
        for j in ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow", "wrist_roll")
    },
    # g1_29dof only: waist roll/pitch (50 N m motors), wrist pitch/yaw (5 N m motors)
    "waist_roll_joint": 37.0, "waist_pitch_joint": 37.0,
    **{f"{s}_wrist_{j}_joint": 22.0 for s in ("left", "right") for j in ("pitch", "yaw")},
}  # fmt: skip
OPERATING_VEL_FRACTION = 0.2
G1_VEL_LIMITS = {k: OPERATING_VEL_FRACTION * v for k, v in G1_HW_VEL_LIMITS.items()}

# Unitree example PD gains (unitree_mujoco / sdk2 examples): legs 60/60/60/100/40/40,
# waist 60, arms 40; kd 1-2
_KP_LEG = [60.0, 60.0, 60.0, 100.0, 40.0, 40.0]


def default_gains(joints: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """(kp, kd) per joint of ``joints``: legs 60/60/60/100/40/40 kd 2, waist 60 kd 2, arms
    (wrists included) 40 kd 1.5 (Unitree's example gains; the 29-DoF wrists as the arms)."""
    leg = dict(zip(G1_23_JOINTS[:12], _KP_LEG * 2, strict=True))
    kp = [leg.get(j, 60.0 if j.startswith("waist") else 40.0) for j in joints]
    kd = [2.0 if (j in leg or j.startswith("waist")) else 1.5 for j in joints]
    return np.array(kp), np.array(kd)


DEFAULT_KP, DEFAULT_KD = default_gains(G1_23_JOINTS)

# A relaxed standing pose (knees slightly bent, arms down beside the body). The G1's
# zero pose has the forearms pointing forward; elbow 0.3 lowers them a little without
# bringing the hands against the thighs.
STANDING_POSE: dict[str, float] = {
    "left_hip_pitch_joint": -0.1, "left_knee_joint": 0.3, "left_ankle_pitch_joint": -0.2,
    "right_hip_pitch_joint": -0.1, "right_knee_joint": 0.3, "right_ankle_pitch_joint": -0.2,
    "left_shoulder_roll_joint": 0.15, "right_shoulder_roll_joint": -0.15,
    "left_elbow_joint": 0.6, "right_elbow_joint": 0.6,
}  # fmt: skip

PALM_OFFSET = (0.10, 0.0, 0.0)  # palm centre in the wrist-roll frame
HEAD_OFFSET = (0.0, 0.0, 0.40)  # between the eyes, in the torso_link frame

# Capsule proxies: (name, body given by the joint that moves it, or a body name,
# fromto in that body's frame, radius). Sized from the mesh extents of g1_23dof.
_PROXIES: list[tuple[str, str, tuple[float, ...], float]] = [
    ("torso", "torso_link", (0.008, 0.0, 0.03, 0.008, 0.0, 0.22), 0.075),
    ("head", "torso_link", (0.01, 0.0, 0.35, 0.01, 0.0, 0.40), 0.075),
    ("pelvis", "pelvis", (0.0, -0.05, -0.09, 0.0, 0.05, -0.09), 0.065),
    ("left_thigh", "left_hip_yaw_joint", (0.0, 0.0, -0.02, -0.078, 0.0, -0.177), 0.05),
    ("right_thigh", "right_hip_yaw_joint", (0.0, 0.0, -0.02, -0.078, 0.0, -0.177), 0.05),
]
for _s in ("left", "right"):
    # shin and foot: knee to ankle along the shank, heel to toe along the sole
    _PROXIES += [
        (f"{_s}_shin", f"{_s}_knee_joint", (0.0, 0.0, -0.05, 0.0, 0.0, -0.25), 0.045),
        (f"{_s}_foot", f"{_s}_ankle_roll_joint", (-0.04, 0.0, -0.02, 0.13, 0.0, -0.02), 0.03),
    ]
for _s in ("left", "right"):
    _PROXIES += [
        (f"{_s}_upper_arm", f"{_s}_shoulder_yaw_joint", (0.0, 0.0, 0.02, 0.0158, 0.0, -0.075), 0.038),
        (f"{_s}_forearm", f"{_s}_elbow_joint", (0.0, 0.0, 0.0, 0.09, 0.0, -0.01), 0.033),
        (f"{_s}_hand", f"{_s}_wrist_roll_joint", (0.03, 0.0, 0.01, 0.17, 0.0, 0.01), 0.035),
    ]  # fmt: skip
#: where the hand hangs on each option: (the wrist hinge whose body carries it, that body's
#: origin along the wrist-roll x axis, m). On the 29-DoF arm the wrist pitch and yaw bodies
#: follow the roll body at 0.038 + 0.046 m (g1_29dof.xml), so the hand proxy and the palm site
#: sit on the yaw body, shifted back by that much to stay where the G1-23's are at zero angles.
HAND_BODY: dict[str, tuple[str, float]] = {"g1_23dof": ("wrist_roll", 0.0), "g1_29dof": ("wrist_yaw", 0.084)}
ARM_PROXIES = {s: [f"{s}_upper_arm", f"{s}_forearm", f"{s}_hand"] for s in ("left", "right")}
BODY_PROXIES = ["torso", "head", "pelvis", "left_thigh", "right_thigh"]
LEG_PROXIES = {s: [f"{s}_thigh", f"{s}_shin", f"{s}_foot"] for s in ("left", "right")}
PROXY_GROUP = 4


def proxy_pair_names() -> list[tuple[str, str]]:
    """Proxy pairs checked for self-collision: each arm against the trunk and thighs,
    the two arms against each other (upper arm vs torso included: adduction), and the
    legs against each other (thigh, shin and foot, left vs right: crossed legs and feet)."""
    pairs = [(a, b) for s in ("left", "right") for a in ARM_PROXIES[s] for b in BODY_PROXIES]
    pairs += [(a, b) for a in ARM_PROXIES["left"] for b in ARM_PROXIES["right"]]
    pairs += [(a, b) for a in LEG_PROXIES["left"] for b in LEG_PROXIES["right"]]
    return pairs


def robot_settings(robot: str) -> dict[str, Any]:
    """configs/robot/<robot>.yaml (``mjcf_env``, ``mjcf_file``), the joint set checked."""
    from proact.cli import load_defaults
    from proact.errors import ConfigError, MotionError

    try:
        g1_joints(robot)
    except MotionError:
        raise RobotError(f"unknown robot {robot!r}; known: g1_23dof, g1_29dof (configs/robot/)") from None
    try:
        return load_defaults(f"robot/{robot}")
    except ConfigError as exc:
        raise RobotError(f"robot={robot}: {exc}") from None


def resolve_g1_mjcf(path: str | os.PathLike[str] | None = None, robot: str = DEFAULT_ROBOT) -> Path:
    """The G1 MJCF to load: ``path``, else the robot option's environment variable
    (``mjcf_env`` of configs/robot/<robot>.yaml: ``PROACT_G1_MJCF`` for g1_23dof,
    ``PROACT_G1_29DOF_MJCF`` for g1_29dof), else (g1_29dof) its ``mjcf_file`` next to
    ``$PROACT_G1_MJCF``, else MuJoCo Menagerie.

    Menagerie's ``unitree_g1`` downloads on first use; where that is impossible the error
    says how to point the library at a local copy instead.
    """
    settings = robot_settings(robot)
    env = str(settings["mjcf_env"])
    candidates = [(path, "argument"), (os.environ.get(env), env)]
    if env != ENV_VAR and os.environ.get(ENV_VAR):
        sibling = Path(os.environ[ENV_VAR]).expanduser().parent / str(settings["mjcf_file"])
        if sibling.is_file():
            candidates.append((str(sibling), f"{settings['mjcf_file']} beside ${ENV_VAR}"))
    for candidate, origin in candidates:
        if candidate:
            p = Path(candidate).expanduser()
            if not p.is_file():
                raise RobotError(f"G1 model from {origin} does not exist: {p}")
            return p
    try:
        menagerie = require("mujoco_menagerie", "the G1 model from MuJoCo Menagerie")
        return Path(menagerie.get("unitree_g1").xml("g1"))
    except Exception as exc:  # noqa: BLE001 - any download/cache failure means the same
        raise RobotError(
            f"no G1 model for robot={robot}: set {env} to a {settings['mjcf_file']} "
            f"(unitree_mujoco) or let mujoco_menagerie download 'unitree_g1' "
            f"(failed here: {type(exc).__name__}: {exc})"
        ) from exc


def _body_of(spec: Any, ref: str) -> Any:
    """A body named ``ref``, or the body moved by the joint named ``ref``."""
    if ref.endswith("_joint"):
        j = spec.joint(ref)
        if j is None:
            raise RobotError(f"G1 model has no joint '{ref}'")
        return j.parent
    b = spec.body(ref)
    if b is None:
        raise RobotError(f"G1 model has no body '{ref}'")
    return b


def g1_spec(
    path: str | os.PathLike[str] | None = None,
    *,
    floating: bool = True,
    proxies: bool = True,
    proxy_bits: int = 0,
    floor: bool = False,
    light: bool = False,
    meshes: bool = True,
    mesh_collisions: bool = True,
    robot: str = DEFAULT_ROBOT,
) -> mujoco.MjSpec:
    """Parse the G1 MJCF and strip it to the joints of robot option ``robot``.

    Args:
        floating: keep the pelvis free joint; ``False`` pins the pelvis to the world.
        proxies: add the capsule proxies (group 4, massless).
        proxy_bits: contype/conaffinity of the proxies (0: never collide).
        floor, light: add a ground plane / a light (for simulation and renders).
        meshes: keep the mesh geoms; ``False`` drops them (IK needs only frames and
            proxies, and hull computation dominates compile time). Inertias are
            explicit in the MJCF, so dynamics do not change.
        mesh_collisions: ``False`` makes the kept meshes visual only (contype 0).
    """
    mujoco = require("mujoco", "the G1 model")
    src = resolve_g1_mjcf(path, robot)
    try:
        spec = mujoco.MjSpec.from_file(str(src))
    except Exception as exc:  # noqa: BLE001
        raise RobotError(f"{src}: cannot parse MJCF: {exc}") from exc

    _strip_to(mujoco, spec, src, robot)
    _filter_geoms(mujoco, spec, meshes=meshes, mesh_collisions=mesh_collisions, floating=floating)
    _add_sites_and_proxies(mujoco, spec, proxies=proxies, proxy_bits=proxy_bits, robot=robot)
    if floor:
        spec.worldbody.add_geom(
            name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[10, 10, 0.1], rgba=[0.8, 0.8, 0.8, 1]
        )
    if light:
        spec.worldbody.add_light(pos=[0, -2, 4], dir=[0, 0.4, -1], diffuse=[0.8, 0.8, 0.8])
    spec.meshdir = str((src.parent / (spec.meshdir or "")).resolve())
    return spec


def _strip_to(mujoco: Any, spec: Any, src: Path, robot: str) -> None:
    """Delete every joint outside the option's joint set with its actuators and sensors."""
    joints = g1_joints(robot)
    keep = set(joints)
    # the 23-DoF file's padding joints carry the 29-DoF names but move bare bodies at 20 m
    missing = [j for j in joints if spec.joint(j) is None or _is_padding(spec.joint(j).parent)]
    if missing:
        hint = (
            f" (robot={robot} needs a {robot}.xml: see configs/robot/{robot}.yaml)"
            if len(missing) < len(joints)
            else ""
        )
        raise RobotError(f"{src}: not a {robot} G1 model, missing joints {missing}{hint}")
    extra = [j for j in spec.joints if j.type != mujoco.mjtJoint.mjJNT_FREE and j.name not in keep]
    extra_names = {j.name for j in extra}
    _delete_joints(spec, extra, extra_names)


def _is_padding(body: Any) -> bool:
    """A bare body at world level holding only a joint: the 23-DoF file's motor-slot padding."""
    return body.parent is not None and body.parent.name == "world" and not body.geoms and not body.bodies


def _delete_joints(spec: Any, extra: list, extra_names: set[str]) -> None:
    """Delete ``extra`` joints with their actuators and sensors (padding bodies with them)."""
    for act in list(spec.actuators):
        if act.target in extra_names:
            spec.delete(act)
    for sen in list(spec.sensors):
        if sen.objname in extra_names:
            spec.delete(sen)
    for j in extra:
        body = j.parent
        if _is_padding(body):
            spec.delete(body)
        else:
            spec.delete(j)  # the 29-DoF file: lock the joint (its body becomes rigid)


def _filter_geoms(mujoco: Any, spec: Any, *, meshes: bool, mesh_collisions: bool, floating: bool) -> None:
    """Drop the meshes (``meshes=False``) or their collisions, and the free joint when pinned."""
    if not meshes:
        for geom in list(spec.geoms):
            if geom.type == mujoco.mjtGeom.mjGEOM_MESH:
                spec.delete(geom)
        for mesh in list(spec.meshes):
            spec.delete(mesh)
    elif not mesh_collisions:
        for geom in spec.geoms:
            if geom.type == mujoco.mjtGeom.mjGEOM_MESH:
                geom.contype = 0
                geom.conaffinity = 0
    if not floating:
        for j in list(spec.joints):
            if j.type == mujoco.mjtJoint.mjJNT_FREE:
                for sen in list(spec.sensors):
                    if sen.objname == j.name:
                        spec.delete(sen)
                spec.delete(j)


def _hand_proxy(name: str, ref: str, fromto: tuple[float, ...], robot: str) -> tuple[str, tuple[float, ...]]:
    """A proxy's body and fromto on robot option ``robot``: hands move to the last wrist body."""
    wrist, shift = HAND_BODY[robot]
    if not name.endswith("_hand"):
        return ref, fromto
    x0, y0, z0, x1, y1, z1 = fromto
    return ref.replace("wrist_roll", wrist), (x0 - shift, y0, z0, x1 - shift, y1, z1)


def _add_sites_and_proxies(
    mujoco: Any, spec: Any, *, proxies: bool, proxy_bits: int, robot: str = DEFAULT_ROBOT
) -> None:
    """The head and palm sites, the capsule proxies, the pelvis-hip contact exclusions."""
    torso = _body_of(spec, "torso_link")
    torso.add_site(name="head", pos=list(HEAD_OFFSET), size=[0.02, 0, 0])
    wrist, shift = HAND_BODY[robot]
    for s in ("left", "right"):
        _body_of(spec, f"{s}_{wrist}_joint").add_site(
            name=f"{s}_palm", pos=[PALM_OFFSET[0] - shift, *PALM_OFFSET[1:]], size=[0.02, 0, 0]
        )
    if proxies:
        for name, ref0, fromto0, radius in _PROXIES:
            ref, fromto = _hand_proxy(name, ref0, fromto0, robot)
            _body_of(spec, ref).add_geom(
                name=f"proxy_{name}",
                type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                fromto=list(fromto),
                size=[radius, 0, 0],
                contype=proxy_bits,
                conaffinity=proxy_bits,
                group=PROXY_GROUP,
                density=0.0,
                mass=0.0,
                rgba=[0.2, 0.6, 1.0, 0.3],
            )
    # hull-vs-hull contacts between the pelvis and the hip links are constant false
    # positives when the pelvis is welded
    for s in ("left", "right"):
        spec.add_exclude(bodyname1="pelvis", bodyname2=_body_of(spec, f"{s}_hip_pitch_joint").name)
        spec.add_exclude(bodyname1="pelvis", bodyname2=_body_of(spec, f"{s}_hip_roll_joint").name)


@dataclass
class G1Model:
    """A compiled, stripped G1 and the index maps everything else uses.

    Arrays indexed by joint follow ``joint_names`` (:data:`G1_23_JOINTS` or ``G1_29_JOINTS``).
    """

    model: Any  # mujoco.MjModel
    source: Path
    floating: bool
    joint_names: list[str]
    qadr: np.ndarray  # (23,) qpos addresses
    dadr: np.ndarray  # (23,) dof addresses
    q_lower: np.ndarray
    q_upper: np.ndarray
    vel_limit: np.ndarray  # operating limits (rad/s)
    vel_limit_hw: np.ndarray  # URDF motor maxima (rad/s)
    tau_max: np.ndarray  # from actuator ctrlrange / joint actuatorfrcrange (N m)
    actuator_of_joint: np.ndarray  # (23,) actuator id driving each joint
    proxy_geoms: dict[str, int] = field(default_factory=dict)
    proxy_pairs: list[tuple[int, int]] = field(default_factory=list)
    proxy_pair_names: list[tuple[str, str]] = field(default_factory=list)
    robot: str = DEFAULT_ROBOT

    @property
    def nj(self) -> int:
        return len(self.joint_names)

    @property
    def upper_joints(self) -> list[str]:
        """Waist and arms (what gestures drive): every joint after the 12 leg joints."""
        return self.joint_names[12:]

    def joint_index(self, name: str) -> int:
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise RobotError(f"G1 has no joint '{name}'") from None

    def standing_pose(self) -> np.ndarray:
        """(J,) the default standing joint angles, inside the limits."""
        q = np.array([STANDING_POSE.get(n, 0.0) for n in self.joint_names])
        return np.clip(q, self.q_lower, self.q_upper)

    def qpos_from_joints(self, q23: np.ndarray, root_pos=None, root_quat=None) -> np.ndarray:
        """Full qpos for this model from (J,) joint angles (+ root pose when floating)."""
        qpos = self.model.qpos0.copy()
        qpos[self.qadr] = q23
        if self.floating:
            if root_pos is not None:
                qpos[0:3] = root_pos
            if root_quat is not None:
                qpos[3:7] = root_quat
        return qpos

    def self_distances(self, data: Any, max_dist: float = 1.0) -> np.ndarray:
        """(P,) signed distances between the proxy pairs (negative: penetration), m.

        ``data`` must have up-to-date geom poses (after mj_kinematics / mj_forward).
        """
        mujoco = require("mujoco")
        fromto = np.empty(6)
        out = np.empty(len(self.proxy_pairs))
        for i, (g1, g2) in enumerate(self.proxy_pairs):
            out[i] = mujoco.mj_geomDistance(self.model, data, g1, g2, max_dist, fromto)
        return out

    def closest_pair(self, data: Any, max_dist: float = 1.0) -> tuple[float, int]:
        """The minimum of :meth:`self_distances` and its pair index, exactly, computing
        few of them: pairs are visited in the order of a lower bound (centre distance
        minus both bounding-sphere radii, half length + radius of each capsule) and the
        search stops when the bound passes the best distance found."""
        mujoco = require("mujoco")
        if not self.proxy_pairs:
            raise RobotError("this G1 model has no proxy pairs (load_g1(proxies=True))")
        if not hasattr(self, "_pair_a"):
            pa = np.array([a for a, _ in self.proxy_pairs])
            pb = np.array([b for _, b in self.proxy_pairs])
            reach = self.model.geom_size[:, 0] + self.model.geom_size[:, 1]  # capsule: radius, half length
            self._pair_a, self._pair_b, self._pair_reach = pa, pb, reach[pa] + reach[pb]
        pa, pb = self._pair_a, self._pair_b  # type: ignore[attr-defined]
        c = data.geom_xpos
        bound = np.linalg.norm(c[pa] - c[pb], axis=1) - self._pair_reach  # type: ignore[attr-defined]
        fromto = np.empty(6)
        best, best_i = np.inf, -1
        for i in np.argsort(bound):
            if bound[i] >= best:
                break
            d = mujoco.mj_geomDistance(self.model, data, int(pa[i]), int(pb[i]), max_dist, fromto)
            if d < best:
                best, best_i = d, int(i)
        return float(best), best_i


def load_g1(
    path: str | os.PathLike[str] | None = None,
    *,
    floating: bool = True,
    proxies: bool = True,
    proxy_bits: int = 0,
    floor: bool = False,
    light: bool = False,
    meshes: bool = True,
    mesh_collisions: bool = True,
    vel_fraction: float = OPERATING_VEL_FRACTION,
    timestep: float | None = None,
    robot: str = DEFAULT_ROBOT,
) -> G1Model:
    """Compile the stripped G1 (see :func:`g1_spec`) and collect its joint tables."""
    spec = g1_spec(
        path, floating=floating, proxies=proxies, proxy_bits=proxy_bits, floor=floor,
        light=light, meshes=meshes, mesh_collisions=mesh_collisions, robot=robot,
    )  # fmt: skip
    if timestep is not None:
        spec.option.timestep = timestep
    return g1_from_spec(
        spec, resolve_g1_mjcf(path, robot), floating=floating, vel_fraction=vel_fraction, robot=robot
    )


def g1_from_spec(
    spec: Any,
    src: Path,
    *,
    floating: bool,
    vel_fraction: float = OPERATING_VEL_FRACTION,
    robot: str = DEFAULT_ROBOT,
) -> G1Model:
    """Compile a (possibly extended) :func:`g1_spec` and build its :class:`G1Model`."""
    try:
        model = spec.compile()
    except Exception as exc:  # noqa: BLE001
        raise RobotError(f"{src}: stripped G1 does not compile: {exc}") from exc
    if not 0 < vel_fraction <= 1:
        raise RobotError(f"vel_fraction must be in (0, 1], got {vel_fraction}")

    joints = g1_joints(robot)
    jids = [model.joint(n).id for n in joints]
    qadr = np.array([model.jnt_qposadr[j] for j in jids])
    dadr = np.array([model.jnt_dofadr[j] for j in jids])
    rng = np.array([model.jnt_range[j] for j in jids])
    if not all(model.jnt_limited[j] for j in jids):
        raise RobotError(f"{src}: every G1 joint must have a range")
    act_of = np.full(len(jids), -1)
    tau = np.zeros(len(jids))
    for a in range(model.nu):
        j = model.actuator_trnid[a, 0]
        if j in jids:
            i = jids.index(j)
            act_of[i] = a
            if model.actuator_ctrllimited[a]:
                tau[i] = np.max(np.abs(model.actuator_ctrlrange[a]))
    for i, j in enumerate(jids):
        if model.jnt_actfrclimited[j]:
            lim = np.max(np.abs(model.jnt_actfrcrange[j]))
            tau[i] = lim if tau[i] == 0 else min(tau[i], lim)
    if np.any(act_of < 0) or np.any(tau <= 0):
        bad = [joints[i] for i in np.where((act_of < 0) | (tau <= 0))[0]]
        raise RobotError(f"{src}: joints without a torque-limited actuator: {bad}")
    hw = np.array([G1_HW_VEL_LIMITS[n] for n in joints])
    g = G1Model(
        model=model,
        source=src,
        floating=floating,
        joint_names=joints,
        qadr=qadr,
        dadr=dadr,
        q_lower=rng[:, 0].copy(),
        q_upper=rng[:, 1].copy(),
        vel_limit=vel_fraction * hw,
        vel_limit_hw=hw,
        tau_max=tau,
        actuator_of_joint=act_of,
        robot=robot,
    )
    names = [model.geom(i).name for i in range(model.ngeom)]
    if any(n.startswith("proxy_") for n in names):
        g.proxy_geoms = {n: model.geom(f"proxy_{n}").id for n, *_ in _PROXIES}
        g.proxy_pair_names = proxy_pair_names()
        g.proxy_pairs = [(g.proxy_geoms[a], g.proxy_geoms[b]) for a, b in g.proxy_pair_names]
    return g


def g1_23_skeleton(robot: str = DEFAULT_ROBOT):
    """A :class:`proact.motion.skeleton.Skeleton` of the G1 kinematic tree of robot option
    ``robot`` (the G1-23 by default).

    Joint 0 is the pelvis, joint i >= 1 is the body moved by the option's joint i-1
    (``G1_23_JOINTS[i-1]``), so the skeleton's joints line up with :class:`G1MotionFormat`
    angles. Offsets are rest (zero-angle) positions relative to the parent, in world axes
    (Z up, metres).
    """
    mujoco = require("mujoco")
    g = load_g1(floating=False, proxies=False, meshes=False, robot=robot)
    m = g.model
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    bodies = [m.body("pelvis").id] + [m.jnt_bodyid[m.joint(n).id] for n in g.joint_names]
    names = ["pelvis"] + [m.body(b).name for b in bodies[1:]]
    parents = [-1]
    for b in bodies[1:]:
        p = m.body_parentid[b]
        while p not in bodies:  # skip rigid intermediate bodies (29-DoF files)
            p = m.body_parentid[p]
        parents.append(bodies.index(p))
    pos = d.xpos[bodies]
    offsets = np.zeros((len(bodies), 3))
    offsets[0] = pos[0]
    for i in range(1, len(bodies)):
        offsets[i] = pos[i] - pos[parents[i]]
    return Skeleton(names, parents, offsets)
