"""MuJoCo G1 driver and deployment measurements.

Upper-body targets (waist + arms) arrive at 30 fps. Each frame is split into
``substeps`` physics steps; within a frame the target is interpolated linearly from the
previous frame's target (one frame of latency, like any streaming receiver). A reference
``q_ref`` follows the interpolated target through a shaping chain applied every physics
step:

1. first-order approach with time constant ``smooth_tau``, capped by a braking curve
   ``sqrt(2 a |e|)`` so the acceleration limit never forces an overshoot,
2. per-joint velocity clip (``ref_vel_margin`` x ``G1Model.vel_limit``, headroom for the
   tracking overshoot),
3. per-joint acceleration clip (``acc_limit``),
4. upper-body momentum cap: the linear momentum of the torso subtree
   (``mj_jacSubtreeCom`` x subtree mass) and its angular momentum about its centre of
   mass (``mj_angmomMat``) produced by the reference joint velocities are computed, and
   the velocity step is scaled down when either exceeds its cap -- the paper's
   "smoothed and clipped based on linear and angular momentum".

Joints track ``q_ref`` with PD plus a torque feed-forward (inverse dynamics of the
reference by default), clipped to the actuator torque limits:
``tau = clip(kp (q_ref - q) + kd (v_ref - qdot) + M qdd_ref + bias, +-tau_max)``.
Tracking error is measured against the target as received, so it includes the one
frame of interpolation latency (about v * 33 ms). The legs
hold the standing pose. The pelvis is welded (soft weld equality) to a mocap body that
integrates the locomotion velocity commands, so locomotion is kinematic as in
unitree_mujoco without a policy, and the executed pelvis pose (which the arms' reaction
forces can push against the weld) is compared with the integrated command.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from proact._lazy import require
from proact.core.constants import FPS
from proact.errors import RobotError
from proact.robot.g1 import (
    DEFAULT_ROBOT,
    G1Model,
    default_gains,
    g1_from_spec,
    g1_spec,
    load_g1,
    resolve_g1_mjcf,
)
from proact.robot.locomotion import LocomotionAdapter, LocomotionBusy, LocomotionCommand, LocomotionConfig


@dataclass
class SimConfig:
    mjcf: str | None = None
    # the robot option (configs/robot/<name>.yaml): g1_23dof | g1_29dof; its joints are the
    # ones simulated, tracked and checked, the legs (the first 12) held standing either way
    robot: str = DEFAULT_ROBOT
    substeps: int = 16  # physics steps per 30 fps frame -> dt = 1/480 s
    smooth_tau: float = 0.02  # s
    vel_fraction: float = 0.2  # operating velocity limit as a fraction of motor maxima
    # the reference is shaped to this fraction of the operating limit: PD tracking of a
    # reference riding exactly at the limit overshoots it by ~1 %, which the check counts
    ref_vel_margin: float = 0.95
    acc_limit: float = 80.0  # rad/s^2, reference shaping (= RetargetConfig.acc_limit)
    lin_momentum_cap: float = 3.0  # kg m/s, torso subtree
    ang_momentum_cap: float = 1.0  # kg m^2/s, torso subtree about its COM
    kp_scale: float = 1.0
    kd_scale: float = 1.0
    # torque feed-forward added to PD: "inverse_dynamics" (M qdd_ref + bias, what a
    # model-based low-level controller sends as tau_ff), "gravity" (bias only) or "none"
    feedforward: str = "inverse_dynamics"
    range_tol: float = 0.01  # rad beyond the MJCF range counted as a violation
    acc_check: float = 200.0  # rad/s^2 measured joint acceleration counted as excessive
    contact_margin: float = 0.0  # proxy distance below which a pair counts as in contact
    meshes: bool = True  # keep meshes (renders); False compiles in ~0.1 s instead of ~2.5 s
    mesh_collisions: bool = False  # hull contacts are unreliable on the G1 (see g1.py)
    locomotion: dict = field(default_factory=dict)  # LocomotionConfig fields


@dataclass
class SimReport:
    """Deployment statistics of one simulated run; per-frame arrays are (T, ...)."""

    frames: int
    sim_time: float
    wall_time: float
    real_time_factor: float
    joint_names: list[str]
    range_violations: int  # physics steps x joints outside [lo - tol, hi + tol]
    range_violations_per_joint: dict[str, int]
    targets_clipped: int  # frame x joints whose incoming target was outside the range
    vel_violations: int  # steps x joints with |qdot| > operating limit
    vel_violations_hw: int  # ... > motor maximum
    acc_violations: int  # steps x joints with |qddot| > acc_check
    max_abs_qdot_ratio: float  # max |qdot| / operating limit
    max_abs_qddot: float
    torque_saturations: int  # steps x joints at the torque limit
    torque_saturations_per_joint: dict[str, int]
    self_contact_frames: int  # frames with any proxy pair below contact_margin
    self_contacts_by_pair: dict[str, int]  # frames per proxy pair
    min_self_distance: float | None  # None: no frame or no proxy pair to measure
    mesh_contacts_by_pair: dict[str, int]  # physics steps with a robot-robot mesh contact
    tracking_rmse_per_joint: dict[str, float]  # executed vs commanded target, rad
    tracking_max_per_joint: dict[str, float]
    momentum_scaled_steps: int
    max_lin_momentum: float
    max_ang_momentum: float
    locomotion_pos_error_max: float  # m, pelvis xy vs integrated command
    locomotion_yaw_error_max: float  # rad
    locomotion_final_pose: list[float]  # executed x, y, yaw
    locomotion_commanded_pose: list[float]
    # one entry per command the adapter scheduled: see SimG1.executed_locomotion
    locomotion: list[dict] = field(default_factory=list)
    per_frame: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    def summary(self) -> dict:
        """Everything but the per-frame arrays (JSON-serialisable)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name != "per_frame"}


def _yaw_of(quat: np.ndarray) -> float:
    w, x, y, z = quat
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


class SimG1:
    """Step-wise G1 simulator: ``reset()``, then ``step_frame(target)`` once per 30 fps
    frame (the runtime's API), ``submit_locomotion(cmd)`` any time; ``report()`` at the
    end. :meth:`run_motion` does all of it for a recorded motion."""

    def __init__(self, cfg: SimConfig | None = None, **overrides: Any) -> None:
        cfg = cfg or SimConfig()
        for k, v in overrides.items():
            if not hasattr(cfg, k):
                raise RobotError(f"unknown SimConfig field '{k}'")
            setattr(cfg, k, v)
        if cfg.substeps < 1:
            raise RobotError("SimConfig.substeps must be >= 1")
        self.cfg = cfg
        self.mujoco = mujoco = require("mujoco", "the G1 simulator")
        self.dt = 1.0 / (FPS * cfg.substeps)
        self.g1 = self._build()
        self.model = self.g1.model
        self.data = mujoco.MjData(self.model)
        g = self.g1
        self.upper = np.array([g.joint_index(n) for n in g.upper_joints])
        self.legs = np.setdiff1d(np.arange(g.nj), self.upper)
        if not 0.0 < cfg.ref_vel_margin <= 1.0:
            raise RobotError(f"SimConfig.ref_vel_margin must be in (0, 1], got {cfg.ref_vel_margin}")
        self._vmax_u = cfg.ref_vel_margin * g.vel_limit[self.upper]
        self._lo_u, self._hi_u = g.q_lower[self.upper], g.q_upper[self.upper]
        self._inv_vlim = 1.0 / g.vel_limit
        ff = {"none": 0, "gravity": 1, "inverse_dynamics": 2}
        if cfg.feedforward not in ff:
            raise RobotError(f"SimConfig.feedforward must be one of {sorted(ff)}, got {cfg.feedforward!r}")
        self._ff = ff[cfg.feedforward]
        self._acc_full = np.zeros(self.model.nv)
        self._mq = np.zeros(self.model.nv)
        kp, kd = default_gains(g.joint_names)
        self.kp = kp * cfg.kp_scale
        self.kd = kd * cfg.kd_scale
        self.stand = g.standing_pose()
        self.torso_id = self.model.body("torso_link").id
        self.pelvis_id = self.model.body("pelvis").id
        self.mocap_id = self.model.body_mocapid[self.model.body("pelvis_anchor").id]
        self.upper_mass = float(self.model.body_subtreemass[self.torso_id])
        self._jp = np.zeros((3, self.model.nv))
        self._jl = np.zeros((3, self.model.nv))
        self.reset()

    # -- model -------------------------------------------------------------------------
    def _build(self) -> G1Model:
        mujoco = self.mujoco
        spec = g1_spec(
            self.cfg.mjcf, floating=True, proxies=True, proxy_bits=0, light=True,
            meshes=self.cfg.meshes, mesh_collisions=self.cfg.mesh_collisions, robot=self.cfg.robot,
        )  # fmt: skip
        spec.option.timestep = self.dt
        pelvis = spec.body("pelvis")
        anchor = spec.worldbody.add_body(name="pelvis_anchor", mocap=True, pos=list(pelvis.pos))
        anchor.add_site(name="pelvis_anchor_site", size=[0.01, 0, 0])
        spec.add_equality(
            type=mujoco.mjtEq.mjEQ_WELD, name1="pelvis_anchor", name2="pelvis",
            objtype=mujoco.mjtObj.mjOBJ_BODY, solref=[0.01, 1.0],
        )  # fmt: skip
        return g1_from_spec(
            spec,
            resolve_g1_mjcf(self.cfg.mjcf, self.cfg.robot),
            floating=True,
            vel_fraction=self.cfg.vel_fraction,
            robot=self.cfg.robot,
        )

    # -- state ---------------------------------------------------------------------------
    def reset(self, q23: np.ndarray | None = None) -> None:
        mujoco, m, d, g = self.mujoco, self.model, self.data, self.g1
        mujoco.mj_resetData(m, d)
        q0 = self.stand.copy() if q23 is None else np.clip(np.asarray(q23, float), g.q_lower, g.q_upper)
        self._root0 = m.body_pos[self.pelvis_id].copy()
        d.qpos[:] = g.qpos_from_joints(q0, root_pos=self._root0, root_quat=np.array([1.0, 0, 0, 0]))
        d.mocap_pos[self.mocap_id] = self._root0
        d.mocap_quat[self.mocap_id] = [1.0, 0, 0, 0]
        mujoco.mj_forward(m, d)
        self.q_ref = q0.copy()
        self.q_ref[self.legs] = self.stand[self.legs]
        self.v_ref = np.zeros(g.nj)
        self._qacc_ref = np.zeros(g.nj)
        self.prev_target = q0.copy()
        self.cmd_pose = np.array([self._root0[0], self._root0[1], 0.0])
        self.loco = LocomotionAdapter(LocomotionConfig(**self.cfg.locomotion))
        self.t = 0.0
        self.frame = 0
        self._wall = 0.0
        self._prev_qdot = d.qvel[g.dadr].copy()
        nj = g.nj
        self._acc: dict[str, Any] = {
            "range": np.zeros(nj, int), "vel": np.zeros(nj, int), "vel_hw": np.zeros(nj, int),
            "accv": np.zeros(nj, int), "sat": np.zeros(nj, int), "scaled": 0, "clipped_targets": 0,
            "max_qdot_ratio": 0.0, "max_qddot": 0.0, "max_p": 0.0, "max_l": 0.0,
        }  # fmt: skip
        self._mesh_pairs: dict[str, int] = {}
        self._pf: dict[str, list] = {k: [] for k in (
            "q", "target", "q_ref", "track_err", "min_self_dist", "self_dist", "pelvis_pose",
            "cmd_pose", "lin_momentum", "ang_momentum", "torque_sat", "max_qdot_ratio",
        )}  # fmt: skip

    # -- locomotion ------------------------------------------------------------------------
    def submit_locomotion(self, cmd: LocomotionCommand | dict):
        """Schedule a locomotion command at the current sim time (see LocomotionAdapter)."""
        return self.loco.submit(cmd, self.t)

    def executed_locomotion(self) -> list[dict]:
        """What the pelvis did over each scheduled command, against what was asked.

        One dict per command in the adapter's history: ``action``, ``direction``,
        ``magnitude`` (as commanded), ``start``/``end`` (s, sim time), ``finished`` (the
        simulation ran past ``end``) and, for a finished move or turn, ``executed``: the
        pelvis displacement between ``start`` and ``end`` along the commanded direction in
        the heading it had at ``start`` (m), or its yaw change (deg, left +); ``error``:
        for a move the distance (m) between the executed and the commanded displacement
        vectors, for a turn ``|executed - commanded|`` wrapped to [0, 180] (deg).
        """
        poses = [np.array([self._root0[0], self._root0[1], 0.0])] + list(self._pf["pelvis_pose"])

        def at(t: float) -> np.ndarray:
            # pose i is the pose after i frames: sim time i / FPS
            return poses[min(len(poses) - 1, max(0, int(round(t * FPS))))]

        out = []
        for h in self.loco.history:
            c = h.cmd
            row: dict[str, Any] = {
                "action": c.action,
                "direction": c.direction,
                "magnitude": c.magnitude,
                "start": h.start,
                "end": h.end,
                "finished": self.t >= h.end - 1e-9,
            }
            if row["finished"] and c.action in ("move", "turn"):
                p0, p1 = at(h.start), at(h.end)
                if c.action == "move":
                    cy, sy = math.cos(p0[2]), math.sin(p0[2])
                    dx, dy = p1[0] - p0[0], p1[1] - p0[1]
                    local = np.array([cy * dx + sy * dy, -sy * dx + cy * dy])  # pelvis frame at start
                    unit = {"forward": (1, 0), "backward": (-1, 0), "left": (0, 1), "right": (0, -1)}[
                        c.direction
                    ]
                    row["executed"] = float(local @ np.array(unit, float))
                    row["error"] = float(np.linalg.norm(local - c.magnitude * np.array(unit, float)))
                else:
                    dyaw = math.degrees((p1[2] - p0[2] + math.pi) % (2 * math.pi) - math.pi)
                    want = c.magnitude if c.direction == "left" else -c.magnitude
                    row["executed"] = float(dyaw)
                    row["error"] = float(
                        abs((dyaw - want + 180.0) % 360.0 - 180.0)
                    )  # a 180 deg turn may read -180
            out.append(row)
        return out

    def _advance_mocap(self) -> None:
        vx, vy, wz = self.loco.velocity_at(self.t)
        x, y, yaw = self.cmd_pose
        c, s = math.cos(yaw), math.sin(yaw)
        x += (c * vx - s * vy) * self.dt
        y += (s * vx + c * vy) * self.dt
        yaw += wz * self.dt
        self.cmd_pose = np.array([x, y, yaw])
        d = self.data
        d.mocap_pos[self.mocap_id, :2] = (x, y)
        d.mocap_quat[self.mocap_id] = [math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)]

    # -- shaping -------------------------------------------------------------------------
    def _momentum_mats(self) -> tuple[np.ndarray, np.ndarray]:
        mujoco, m, d, g = self.mujoco, self.model, self.data, self.g1
        mujoco.mj_jacSubtreeCom(m, d, self._jp, self.torso_id)
        mujoco.mj_angmomMat(m, d, self._jl, self.torso_id)
        cols = g.dadr[self.upper]
        return self.upper_mass * self._jp[:, cols], self._jl[:, cols]

    def _shape(self, q_int: np.ndarray, P: np.ndarray, L: np.ndarray) -> None:
        # called every physics step: plain ufuncs (np.clip/np.linalg.norm cost ~10 us each)
        cfg, dt, u = self.cfg, self.dt, self.upper
        vmax = self._vmax_u
        e = q_int[u] - self.q_ref[u]
        v = e * (1.0 / max(cfg.smooth_tau, dt))
        # braking curve: never faster than what the acceleration limit can stop in |e|
        vb = np.sqrt(2.0 * cfg.acc_limit * np.abs(e))
        v = np.minimum(np.maximum(v, -vb), vb)
        v = np.minimum(np.maximum(v, -vmax), vmax)
        v_prev = self.v_ref[u]
        da = cfg.acc_limit * dt
        v = v_prev + np.minimum(np.maximum(v - v_prev, -da), da)
        pv, lv = P @ v, L @ v
        p, l_ = math.sqrt(pv @ pv), math.sqrt(lv @ lv)
        s = 1.0
        if p > cfg.lin_momentum_cap:
            s = cfg.lin_momentum_cap / p
        if l_ > cfg.ang_momentum_cap:
            s = min(s, cfg.ang_momentum_cap / l_)
        if s < 1.0:
            v = v * s
            self._acc["scaled"] += 1
        a = self._acc
        if p * s > a["max_p"]:
            a["max_p"] = p * s
        if l_ * s > a["max_l"]:
            a["max_l"] = l_ * s
        self._qacc_ref[u] = (v - self.v_ref[u]) * (1.0 / dt)
        self.v_ref[u] = v
        self.q_ref[u] = np.minimum(np.maximum(self.q_ref[u] + v * dt, self._lo_u), self._hi_u)

    # -- stepping ------------------------------------------------------------------------
    def step_frame(self, target: np.ndarray | None = None) -> dict:
        """Advance one 30 fps frame. ``target``: (J,) joint angles of the robot option (J = 23
        or 29; legs ignored, held standing) or its upper-body angles (11 or 17, in
        ``G1Model.upper_joints`` order); None holds the last.

        Returns this frame's measurements (a dict of floats/arrays)."""
        t_wall = time.perf_counter()
        full = self._frame_target(target)
        P, L = self._momentum_mats()
        sat_frame = 0
        qdot_ratio_frame = 0.0
        n = self.cfg.substeps
        for k in range(n):
            sat, ratio = self._substep(full, (k + 1) / n, P, L)
            sat_frame += sat
            qdot_ratio_frame = max(qdot_ratio_frame, ratio)
        self._acc["max_qdot_ratio"] = max(self._acc["max_qdot_ratio"], qdot_ratio_frame)
        self.prev_target = full
        q, pelvis = self._record_frame(full, P, L, sat_frame, qdot_ratio_frame)
        self.frame += 1
        self._wall += time.perf_counter() - t_wall
        return {"frame": self.frame - 1, "t": self.t, "q": q, "min_self_dist": self._pf["min_self_dist"][-1],
                "torque_saturations": sat_frame, "pelvis_pose": pelvis}  # fmt: skip

    def _frame_target(self, target: np.ndarray | None) -> np.ndarray:
        """The frame's (J,) target: the last one with ``target``'s upper body, checked, clipped
        to the joint range (the clipped joint-frames counted)."""
        g = self.g1
        full = self.prev_target.copy()
        if target is not None:
            target = np.asarray(target, dtype=float)
            if target.shape == (g.nj,):
                full[self.upper] = target[self.upper]
            elif target.shape == (len(self.upper),):
                full[self.upper] = target
            else:
                raise RobotError(
                    f"target must be ({g.nj},) or ({len(self.upper)},) on {g.robot}, got {target.shape}"
                )
            if not np.isfinite(full).all():
                raise RobotError(f"frame {self.frame}: target contains NaN/Inf")
        out_of_range = (full < g.q_lower) | (full > g.q_upper)
        self._acc["clipped_targets"] += int(out_of_range[self.upper].sum())
        full = np.clip(full, g.q_lower, g.q_upper)
        return full

    def _substep(self, full: np.ndarray, frac: float, P: np.ndarray, L: np.ndarray) -> tuple[int, float]:
        """One physics step toward ``prev + (full - prev) * frac`` under the PD (+ feed-forward)
        law, torques clipped at the limit; the violations counted -> (saturated joints, max
        |qdot| / limit)."""
        mujoco, m, d, g, cfg, a = self.mujoco, self.model, self.data, self.g1, self.cfg, self._acc
        q_int = self.prev_target + (full - self.prev_target) * frac
        self._shape(q_int, P, L)
        self._advance_mocap()
        q = d.qpos[g.qadr]
        qd = d.qvel[g.dadr]
        tau = self.kp * (self.q_ref - q) + self.kd * (self.v_ref - qd)
        if self._ff == 2:
            self._acc_full[g.dadr] = self._qacc_ref
            mujoco.mj_mulM(m, d, self._mq, self._acc_full)
            tau = tau + self._mq[g.dadr] + d.qfrc_bias[g.dadr]
        elif self._ff == 1:
            tau = tau + d.qfrc_bias[g.dadr]
        sat = np.abs(tau) >= g.tau_max
        a["sat"] += sat
        d.ctrl[g.actuator_of_joint] = np.minimum(np.maximum(tau, -g.tau_max), g.tau_max)
        mujoco.mj_step(m, d)
        self.t += self.dt
        q = d.qpos[g.qadr]
        qd = d.qvel[g.dadr]
        a["range"] += (q < g.q_lower - cfg.range_tol) | (q > g.q_upper + cfg.range_tol)
        a["vel"] += np.abs(qd) > g.vel_limit
        a["vel_hw"] += np.abs(qd) > g.vel_limit_hw
        qdd = (qd - self._prev_qdot) / self.dt
        self._prev_qdot = qd.copy()
        a["accv"] += np.abs(qdd) > cfg.acc_check
        a["max_qddot"] = max(a["max_qddot"], float(np.abs(qdd).max()))
        r = float((np.abs(qd) * self._inv_vlim).max())
        for c in range(d.ncon):
            con = d.contact[c]
            b1, b2 = m.geom_bodyid[con.geom1], m.geom_bodyid[con.geom2]
            if b1 and b2:
                key = "|".join(sorted((m.body(b1).name, m.body(b2).name)))
                self._mesh_pairs[key] = self._mesh_pairs.get(key, 0) + 1
        return int(sat.sum()), r

    def _record_frame(
        self, full: np.ndarray, P: np.ndarray, L: np.ndarray, sat_frame: int, qdot_ratio_frame: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Append the frame's per-frame measurements -> (q, pelvis pose x, y, yaw)."""
        d, g = self.data, self.g1
        dist = g.self_distances(d)
        q = d.qpos[g.qadr].copy()
        pelvis = np.array([d.qpos[0], d.qpos[1], _yaw_of(d.qpos[3:7])])
        v = d.qvel[g.dadr][self.upper]
        pf = self._pf
        pf["q"].append(q)
        pf["target"].append(full.copy())
        pf["q_ref"].append(self.q_ref.copy())
        pf["track_err"].append(q - full)
        pf["self_dist"].append(dist)
        pf["min_self_dist"].append(float(dist.min()) if len(dist) else np.inf)
        pf["pelvis_pose"].append(pelvis)
        pf["cmd_pose"].append(self.cmd_pose.copy())
        pf["lin_momentum"].append(float(np.linalg.norm(P @ v)))
        pf["ang_momentum"].append(float(np.linalg.norm(L @ v)))
        pf["torque_sat"].append(sat_frame)
        pf["max_qdot_ratio"].append(qdot_ratio_frame)
        return q, pelvis

    def run_motion(
        self,
        joint_targets: np.ndarray,
        locomotion_cmds: list[tuple[float, LocomotionCommand | dict]] | None = None,
        reset: bool = True,
    ) -> SimReport:
        """Play (T,J) (or (T,J-12) upper-body) joint targets at 30 fps (J = 23 or 29).

        ``locomotion_cmds``: (time in s, command) pairs submitted when the sim clock
        passes their time; commands the adapter refuses are recorded in
        ``self.loco.rejected`` and do not stop the run.
        """
        x = np.asarray(joint_targets, dtype=float)
        if x.ndim != 2 or x.shape[1] not in (self.g1.nj, len(self.upper)):
            raise RobotError(
                f"joint_targets must be (T,{self.g1.nj}) or (T,{len(self.upper)}) on {self.g1.robot}, "
                f"got {x.shape}"
            )
        if reset:
            first = self.stand.copy()
            if x.shape[1] == self.g1.nj:
                first[self.upper] = x[0, self.upper]
            else:
                first[self.upper] = x[0]
            self.reset(first)
        pending = sorted(locomotion_cmds or [], key=lambda tc: tc[0])
        for i in range(len(x)):
            while pending and pending[0][0] <= self.t + 1e-9:
                _, cmd = pending.pop(0)
                try:
                    self.submit_locomotion(cmd)
                except LocomotionBusy:
                    pass
            self.step_frame(x[i])
        return self.report()

    def report(self) -> SimReport:
        g, a, pf = self.g1, self._acc, self._pf
        names = g.joint_names
        T = self.frame
        arr = {k: np.asarray(v) for k, v in pf.items()}
        err = arr["track_err"] if T else np.zeros((0, g.nj))
        up = [names[i] for i in self.upper]
        rmse = {
            n: float(np.sqrt(np.mean(err[:, i] ** 2))) if T else 0.0 for i, n in enumerate(names) if n in up
        }
        mx = {n: float(np.abs(err[:, i]).max()) if T else 0.0 for i, n in enumerate(names) if n in up}
        sd = arr["self_dist"] if T else np.zeros((0, len(g.proxy_pairs)))
        touching = sd < self.cfg.contact_margin
        by_pair = {
            f"{p[0]}|{p[1]}": int(touching[:, i].sum())
            for i, p in enumerate(g.proxy_pair_names)
            if touching[:, i].any()
        }
        pe = arr["pelvis_pose"] - arr["cmd_pose"] if T else np.zeros((0, 3))
        yaw_err = np.abs((pe[:, 2] + np.pi) % (2 * np.pi) - np.pi) if T else np.zeros(0)
        sim_time = T / FPS
        return SimReport(
            frames=T,
            sim_time=sim_time,
            wall_time=self._wall,
            real_time_factor=sim_time / self._wall if self._wall > 0 else float("inf"),
            joint_names=names,
            range_violations=int(a["range"].sum()),
            range_violations_per_joint={n: int(c) for n, c in zip(names, a["range"], strict=True) if c},
            targets_clipped=int(a["clipped_targets"]),
            vel_violations=int(a["vel"].sum()),
            vel_violations_hw=int(a["vel_hw"].sum()),
            acc_violations=int(a["accv"].sum()),
            max_abs_qdot_ratio=float(a["max_qdot_ratio"]),
            max_abs_qddot=float(a["max_qddot"]),
            torque_saturations=int(a["sat"].sum()),
            torque_saturations_per_joint={n: int(c) for n, c in zip(names, a["sat"], strict=True) if c},
            self_contact_frames=int(touching.any(axis=1).sum()) if T else 0,
            self_contacts_by_pair=by_pair,
            min_self_distance=float(sd.min()) if sd.size else None,
            mesh_contacts_by_pair=dict(self._mesh_pairs),
            tracking_rmse_per_joint=rmse,
            tracking_max_per_joint=mx,
            momentum_scaled_steps=int(a["scaled"]),
            max_lin_momentum=float(a["max_p"]),
            max_ang_momentum=float(a["max_l"]),
            locomotion_pos_error_max=float(np.linalg.norm(pe[:, :2], axis=1).max()) if T else 0.0,
            locomotion_yaw_error_max=float(yaw_err.max()) if T else 0.0,
            locomotion_final_pose=[float(v) for v in arr["pelvis_pose"][-1]] if T else [],
            locomotion_commanded_pose=[float(v) for v in arr["cmd_pose"][-1]] if T else [],
            locomotion=self.executed_locomotion(),
            per_frame=arr,
        )


def render_strip(
    angles: np.ndarray,
    out_png: str,
    *,
    pelvis_poses: np.ndarray | None = None,
    mjcf: str | None = None,
    width: int = 320,
    height: int = 240,
    robot: str = DEFAULT_ROBOT,
) -> str:
    """MuJoCo offscreen render of (N,J) joint poses of robot option ``robot`` side by side into one PNG.

    Needs an OpenGL backend (``MUJOCO_GL=egl`` works headless; software EGL draws about 2
    frames/s here): raises RobotError when none is available so callers can fall back
    to a skeleton render. ``pelvis_poses``: optional (N,3) x, y, yaw.
    """
    mujoco = require("mujoco", "G1 renders")

    angles = np.atleast_2d(np.asarray(angles, dtype=float))
    g = load_g1(mjcf, floating=True, proxies=False, floor=True, light=True, robot=robot)
    m = g.model
    d = mujoco.MjData(m)
    try:
        renderer = mujoco.Renderer(m, height, width)
    except Exception as exc:  # noqa: BLE001 - GL context creation fails in many ways
        raise RobotError(f"no OpenGL backend for MuJoCo renders (set MUJOCO_GL=egl): {exc}") from exc
    cam = mujoco.MjvCamera()
    cam.distance, cam.azimuth, cam.elevation = 2.4, 180.0, -8.0
    tiles = []
    root0 = m.body_pos[m.body("pelvis").id].copy()
    try:
        for i, q in enumerate(angles):
            pos, quat = root0.copy(), np.array([1.0, 0, 0, 0])
            if pelvis_poses is not None:
                x, y, yaw = pelvis_poses[i]
                pos[:2] = (x, y)
                quat = np.array([math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)])
            d.qpos[:] = g.qpos_from_joints(q, root_pos=pos, root_quat=quat)
            mujoco.mj_forward(m, d)
            cam.lookat[:] = [pos[0], pos[1], 0.75]
            renderer.update_scene(d, cam)
            tiles.append(renderer.render().copy())
    finally:
        renderer.close()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.imsave(out_png, np.concatenate(tiles, axis=1))
    return out_png
