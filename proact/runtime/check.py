"""Deployment check: stream a session through both systems into the simulated G1 and decide
pass/fail against thresholds before anything drives a real robot.

Measured (robot side, from :class:`~proact.robot.sim.SimG1`): joint-range, velocity and
acceleration violations, torque saturation, self-contacts by body pair on the capsule
proxies, per-joint tracking error, executed vs commanded locomotion (per command: the
pelvis displacement or yaw change against the plan's magnitude). Measured on the commanded
motion (the frames sent to the sim, before its shaping) by the one joint check of every G1
motion (:func:`proact.robot.retarget.violations.count_joint_violations`, also the retarget
report's and speed suite's): range, velocity, acceleration and self-contact counts
(``commanded_*``). Measured (runtime side,
from :class:`~proact.runtime.loop.DualSystemRuntime`): late chunks, dropped frames,
real-time factor, cognitive cycles and failures, and what became of every plan: gesture
intents injected and generated under, dialogue sent and delivered, locomotion commanded
and executed, plans rejected or dropped on the way.

A check cannot pass what it did not check:

* a session shorter than one chunk is refused (:class:`~proact.errors.ConfigError`);
* a NaN or infinite figure fails;
* a figure with nothing to measure (no locomotion executed, no gesture injected, a
  generator that does not report its limb directions, ...) reads "not measured" and fails
  unless waived by name (``waive=locomotion_pos_error,turn_error``); waivers are listed in
  the report. A waiver only excuses a figure that was not measured: a measured figure
  over its limit fails whatever is waived (change its ``threshold.<name>`` instead).

Everything goes to ``results.json``, a ``REPORT.md`` with the verdict per threshold, plots,
and a render of the robot.
"""

from __future__ import annotations

import json
import logging
import os
import time
from collections import deque
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from proact.core.constants import FPS
from proact.errors import ConfigError
from proact.eval.speed import machine_info
from proact.robot.locomotion import LocomotionCommand
from proact.runtime.load import CpuTimed, describe, real_time_under_load
from proact.runtime.loop import DualSystemRuntime, RuntimeConfig
from proact.runtime.sinks import LoggingVerbalSink, RecorderSink
from proact.runtime.types import RuntimeReport

if TYPE_CHECKING:
    from proact.robot.sim import SimReport

log = logging.getLogger(__name__)


@dataclass
class Thresholds:
    """A check passes only if every measured value is within its threshold."""

    max_targets_out_of_range: int = 0  # joint targets sent outside the joint range (frames x joints)
    max_range_violations: int = 0
    max_vel_violations: int = 0
    max_acc_violations: int = 0
    max_torque_saturation_frac: float = 0.01  # of physics steps x joints
    max_self_contact_frames: int = 0
    min_self_distance_m: float = -0.005  # proxies may touch, never interpenetrate > 5 mm
    max_tracking_rmse_rad: float = 0.15
    max_late_chunks: int = 0
    max_dropped_frames: int = 0
    min_real_time_factor: float = 1.0
    max_locomotion_pos_error_m: float = 0.10  # pelvis vs the integrated command, any frame
    max_locomotion_yaw_error_deg: float = 10.0
    max_move_error_m: float = 0.10  # per executed move: executed vs commanded displacement
    max_turn_error_deg: float = 10.0  # per executed turn: executed vs commanded yaw change
    # of the plans' channels: anything injected/sent/commanded that did not happen
    max_gestures_not_executed: int = 0
    max_dialogue_not_delivered: int = 0
    max_locomotion_not_executed: int = 0
    max_plans_rejected_or_dropped: int = 0
    # the motion the generator commanded (before the simulator's shaping), counted by the one
    # joint check of every G1 motion (proact.robot.retarget.violations, configs/robot/joint_check.yaml)
    max_commanded_range_violations: int = 0
    max_commanded_vel_violations: int = 0
    max_commanded_acc_violations: int = 0
    max_commanded_self_contact_frames: int = 0
    # human vs robot bone direction (upper arm, forearm, thigh, shin), worst limb's p95; read
    # from a generator that retargets (RetargetedGenerator.limb_direction_p95_deg)
    max_limb_direction_p95_deg: float = 25.0


#: the figures a check reports, by the name a waiver uses, with their label
FIGURES: dict[str, str] = {
    "targets_out_of_range": "joint targets sent out of range (frames x joints)",
    "range_violations": "joint-range violations (steps x joints)",
    "vel_violations": "velocity-limit violations",
    "acc_violations": "acceleration violations",
    "torque_saturation": "torque saturation fraction",
    "self_contact_frames": "frames with self-contact",
    "min_self_distance": "minimum self-distance (m)",
    "tracking_rmse": "worst per-joint tracking RMSE (rad)",
    "late_chunks": "late chunks",
    "dropped_frames": "dropped frames",
    "real_time_factor": "runtime real-time factor",
    "locomotion_pos_error": "locomotion position error (m)",
    "locomotion_yaw_error": "locomotion yaw error (deg)",
    "move_error": "worst executed move error (m)",
    "turn_error": "worst executed turn error (deg)",
    "gestures": "gesture intents injected but not executed",
    "dialogue": "dialogue prefills sent but not delivered",
    "locomotion": "locomotion commands not executed",
    "plans_rejected_or_dropped": "plans or commands rejected or dropped",
    "limb_direction_p95": "worst limb direction p95 (deg)",
    "commanded_range_violations": "commanded motion: joint-range violations (joint-frames, joint check)",
    "commanded_vel_violations": "commanded motion: velocity violations (joint-steps, joint check)",
    "commanded_acc_violations": "commanded motion: acceleration violations (joint-frames, joint check)",
    "commanded_self_contact_frames": "commanded motion: self-contact frames (joint check)",
}

#: figure id -> the key of count_joint_violations it reads
_COMMANDED = {
    "commanded_range_violations": "range_violations",
    "commanded_vel_violations": "velocity_violations",
    "commanded_acc_violations": "acc_violations",
    "commanded_self_contact_frames": "self_contact_frames",
}


@dataclass
class SimSink:
    """Motion sink that plays every published frame on the simulated G1.

    Frames must be G1 motion vectors of the sim's robot option (its J = 23 or 29 angles first)
    or are mapped by ``to_joints``.
    Locomotion commands are queued with their session time and handed to the robot when
    the playback reaches that time, so the robot sees them when it would live.
    """

    sim: Any
    to_joints: Any = None
    record_bodies: bool = True
    times: list[float] = field(default_factory=list)
    bodies: list[np.ndarray] = field(default_factory=list)
    commands: list[tuple[float, LocomotionCommand, str]] = field(default_factory=list)
    commanded: list[np.ndarray] = field(
        default_factory=list
    )  # (J,) per frame, as the sim plays it, unclipped
    _pending: deque = field(default_factory=deque)
    _body_ids: Any = None
    _started: bool = False

    def submit_locomotion(self, cmd: LocomotionCommand, t: float) -> None:
        """Queue a (validated, typed) command to execute at session time ``t``."""
        self._pending.append((float(t), cmd))

    def push(self, t: float, frame: np.ndarray) -> None:
        from proact.robot.locomotion import LocomotionBusy, LocomotionError

        q = self.to_joints(frame) if self.to_joints is not None else np.asarray(frame)[: self.sim.g1.nj]
        if not self._started:
            first = self.sim.stand.copy()
            first[self.sim.upper] = np.clip(
                q[self.sim.upper], self.sim.g1.q_lower[self.sim.upper], self.sim.g1.q_upper[self.sim.upper]
            )
            self.sim.reset(first)
            self._started = True
        while self._pending and self._pending[0][0] <= t + 1e-9:
            tc, cmd = self._pending.popleft()
            try:
                self.sim.submit_locomotion(cmd)
                self.commands.append((tc, cmd, "accepted"))
            except (LocomotionBusy, LocomotionError) as exc:
                self.commands.append((tc, cmd, f"rejected: {exc}"))
        played = self.sim.stand.copy()  # the legs are held standing, the upper body follows the frame
        played[self.sim.upper] = q[self.sim.upper]
        self.commanded.append(played)
        self.sim.step_frame(q)
        self.times.append(t)
        if self.record_bodies:
            if self._body_ids is None:
                m = self.sim.model
                self._body_ids = [m.body("pelvis").id] + [
                    m.jnt_bodyid[m.joint(n).id] for n in self.sim.g1.joint_names
                ]
            self.bodies.append(self.sim.data.xpos[self._body_ids].copy())

    def close(self) -> None:
        # commands whose time never came: the session ended first (counted, not lost)
        while self._pending:
            tc, cmd = self._pending.popleft()
            self.commands.append((tc, cmd, "not submitted: the session ended first"))


def exercised(
    sim: SimReport, rt: RuntimeReport, commands: list[tuple[float, LocomotionCommand, str]]
) -> dict:
    """What the session actually drove through both systems (the counts the report states)."""
    plans = rt.plans_applied
    robot_rejected = sum(1 for _, _, st in commands if st.startswith("rejected"))
    ended_first = sum(1 for _, _, st in commands if st.startswith("not submitted"))
    in_progress = sum(1 for c in sim.locomotion if not c["finished"])
    return {
        "frames_simulated": int(sim.frames),
        "chunks_generated": int(rt.chunks),
        "cognitive_cycles": int(rt.cognitive_cycles),
        "plans_triggered": int(rt.plans_triggered),
        "plans_taken": int(rt.plans_taken),
        "plans_dropped": int(rt.plans_dropped),
        "plans_after_end": int(rt.plans_after_end),
        "gesture_intents_injected": int(plans.get("gesture", 0)),
        "gesture_intents_skipped": int(plans.get("gesture_skipped", 0)),
        "gesture_intents_executed": int(rt.gestures_executed),
        "dialogue_sent": int(plans.get("dialogue", 0)),
        "dialogue_delivered": int(rt.dialogue_delivered),
        # every non-idle command a plan routed: taken by the runtime, or refused there
        "locomotion_commanded": int(plans.get("locomotion", 0)) + int(rt.locomotion_rejected),
        "locomotion_rejected_by_runtime": int(rt.locomotion_rejected),
        "locomotion_rejected_by_robot": robot_rejected,
        "locomotion_executed": sum(1 for c in sim.locomotion if c["finished"] and c["action"] != "idle"),
        # cut short by the end of the session: neither executed nor failed
        "locomotion_in_progress_at_end": in_progress + ended_first,
    }


def _worst(values: list[float]) -> float | None:
    return max(values) if values else None


def check_waivers(waive: tuple[str, ...] | list[str]) -> tuple[str, ...]:
    """The waived figure names, each one of :data:`FIGURES` (:class:`ConfigError` otherwise)."""
    unknown = set(waive) - set(FIGURES)
    if unknown:
        raise ConfigError(f"waive: unknown figure(s) {sorted(unknown)}; known: {', '.join(FIGURES)}")
    return tuple(waive)


Row = tuple[str, Any, float, str]  # figure id, value (None: not measured), limit, op


def _robot_rows(sim: SimReport, th: Thresholds, substeps: int) -> list[Row]:
    """The simulator's figures. Torque saturations are counted per physics step and joint:
    the fraction is ``saturations / (frames x substeps x joints)``."""
    n_steps_joints = sim.frames * substeps * len(sim.joint_names)
    have = sim.frames > 0

    def robot(v: Any) -> Any:
        return v if have else None

    rows: list[Row] = [
        ("targets_out_of_range", robot(sim.targets_clipped), th.max_targets_out_of_range, "<="),
        ("range_violations", robot(sim.range_violations), th.max_range_violations, "<="),
        ("vel_violations", robot(sim.vel_violations), th.max_vel_violations, "<="),
        ("acc_violations", robot(sim.acc_violations), th.max_acc_violations, "<="),
        (
            "torque_saturation",
            sim.torque_saturations / n_steps_joints if n_steps_joints else None,
            th.max_torque_saturation_frac,
            "<=",
        ),
        ("self_contact_frames", robot(sim.self_contact_frames), th.max_self_contact_frames, "<="),
        ("min_self_distance", robot(sim.min_self_distance), th.min_self_distance_m, ">="),
        (
            "tracking_rmse",
            robot(_worst(list(sim.tracking_rmse_per_joint.values()))),
            th.max_tracking_rmse_rad,
            "<=",
        ),
    ]
    return rows


def _commanded_rows(sim: SimReport, th: Thresholds, commanded: dict | None) -> list[Row]:
    """The joint check of the commanded motion (nothing measured without a simulated frame)."""
    cj = commanded if sim.frames > 0 else None
    return [
        (fid, cj.get(key) if cj else None, getattr(th, f"max_{fid}"), "<=") for fid, key in _COMMANDED.items()
    ]


def _session_rows(sim: SimReport, rt: RuntimeReport, th: Thresholds, ex: dict) -> list[Row]:
    """The runtime's figures and what became of the plans' channels."""
    loco = [c for c in sim.locomotion if c["finished"] and "error" in c]
    moves = [c["error"] for c in loco if c["action"] == "move"]
    turns = [c["error"] for c in loco if c["action"] == "turn"]
    routed = ex["locomotion_commanded"] - ex["locomotion_in_progress_at_end"]
    ran = rt.chunks > 0
    return [
        ("late_chunks", rt.late_chunks if ran else None, th.max_late_chunks, "<="),
        ("dropped_frames", rt.dropped_frames if ran else None, th.max_dropped_frames, "<="),
        ("real_time_factor", rt.real_time_factor if ran else None, th.min_real_time_factor, ">="),
        # a pelvis that was never commanded to move tracks nothing: its error measures no locomotion
        (
            "locomotion_pos_error",
            sim.locomotion_pos_error_max if loco else None,
            th.max_locomotion_pos_error_m,
            "<=",
        ),
        (
            "locomotion_yaw_error",
            float(np.degrees(sim.locomotion_yaw_error_max)) if loco else None,
            th.max_locomotion_yaw_error_deg,
            "<=",
        ),
        ("move_error", _worst(moves), th.max_move_error_m, "<="),
        ("turn_error", _worst(turns), th.max_turn_error_deg, "<="),
        (
            "gestures",
            ex["gesture_intents_injected"] - ex["gesture_intents_executed"]
            if ex["gesture_intents_injected"]
            else None,
            th.max_gestures_not_executed,
            "<=",
        ),
        (
            "dialogue",
            ex["dialogue_sent"] - ex["dialogue_delivered"] if ex["dialogue_sent"] else None,
            th.max_dialogue_not_delivered,
            "<=",
        ),
        (
            "locomotion",
            routed - ex["locomotion_executed"] if ex["locomotion_commanded"] else None,
            th.max_locomotion_not_executed,
            "<=",
        ),
        (
            "plans_rejected_or_dropped",
            ex["plans_dropped"]
            + ex["locomotion_rejected_by_runtime"]
            + ex["locomotion_rejected_by_robot"]
            + ex["gesture_intents_skipped"]
            if ex["plans_triggered"]
            else None,
            th.max_plans_rejected_or_dropped,
            "<=",
        ),
    ]


def _verdict(fid: str, value: Any, limit: float, op: str, waive: tuple[str, ...]) -> dict:
    row: dict[str, Any] = {"id": fid, "check": FIGURES[fid], "limit": float(limit), "op": op}
    if value is None:
        row.update(value=None, status="waived" if fid in waive else "not measured", passed=fid in waive)
    elif not np.isfinite(float(value)):
        row.update(value=float(value), status="non-finite", passed=False)
    else:
        ok = float(value) <= limit if op == "<=" else float(value) >= limit
        row.update(value=float(value), status="pass" if ok else "FAIL", passed=bool(ok))
    return row


def evaluate(
    sim: SimReport,
    rt: RuntimeReport,
    th: Thresholds,
    *,
    substeps: int,
    commanded: dict | None = None,
    ex: dict | None = None,
    limb_p95: dict[str, float] | None | str = "n/a",
    waive: tuple[str, ...] = (),
) -> list[dict]:
    """One row per figure (see :data:`FIGURES`): id, check, value, limit, op, status, passed.

    ``sim``/``rt``: the simulator's and the runtime's reports; ``substeps``: physics steps per
    frame of that simulation (``SimConfig.substeps``); ``commanded``: the joint check of the
    commanded motion (:func:`commanded_joint_check`). ``value`` is ``None`` when there was
    nothing to measure; ``status`` is "pass", "FAIL", "not measured" (fails), "waived" (not
    measured, waived by name), "non-finite" (fails) or "not applicable" (the limb check for a
    generator emitting robot angles: no human motion exists to compare). ``ex``:
    :func:`exercised` counts; ``limb_p95``: per-limb p95 in degrees, ``None`` when the
    generator retargets but did not report it, "n/a" when it emits robot angles.
    """
    waive = check_waivers(waive)
    ex = ex if ex is not None else exercised(sim, rt, [])
    limb = _worst(list(limb_p95.values())) if isinstance(limb_p95, dict) else None
    rows = (
        _robot_rows(sim, th, substeps)
        + _session_rows(sim, rt, th, ex)
        + [("limb_direction_p95", limb, th.max_limb_direction_p95_deg, "<=")]
        + _commanded_rows(sim, th, commanded)
    )
    out = []
    for fid, value, limit, op in rows:
        if fid == "limb_direction_p95" and limb_p95 == "n/a":
            out.append(
                {
                    "id": fid,
                    "check": FIGURES[fid],
                    "limit": float(limit),
                    "op": op,
                    "value": None,
                    "status": "not applicable",
                    "passed": True,
                }
            )
        else:
            out.append(_verdict(fid, value, limit, op, waive))
    return out


REAL_TIME_FIGURES = ("late_chunks", "dropped_frames")


def _load_robust_checks(
    sim: SimReport, rt: RuntimeReport, th: Thresholds, load: dict, **kw: Any
) -> list[dict]:
    """:func:`evaluate` on the report as judged (:func:`judged_report`); ``load["rows"]`` gets,
    per real-time figure, the CPU- and wall-time values and whether the verdict holds under
    the load measured (:mod:`proact.runtime.load`)."""
    judged = evaluate(sim, judged_report(rt, load), th, **kw)
    if load.get("cpu_replay") is not None:
        wall = {r["id"]: r for r in evaluate(sim, rt, th, **kw) if r["id"] in REAL_TIME_FIGURES}
        load["rows"] = {
            r["id"]: {
                "cpu_time_value": r["value"],
                "wall_time_value": wall[r["id"]]["value"],
                "passed": r["passed"],
                "passed_at_wall_time": wall[r["id"]]["passed"],
            }
            for r in judged
            if r["id"] in wall
        }
    return judged


def judged_report(rt: RuntimeReport, load: dict | None) -> RuntimeReport:
    """``rt`` with its late chunks and dropped frames from the CPU-time replay when the check
    has one (fast clock): the figures its real-time verdict is judged on."""
    from dataclasses import replace

    cpu = (load or {}).get("cpu_replay")
    if cpu is None:
        return rt
    return replace(rt, late_chunks=int(cpu["late_chunks"]), dropped_frames=int(cpu["dropped_frames"]))


def reports_of(res: dict) -> tuple[SimReport, RuntimeReport]:
    """The typed reports back from a check's ``results.json`` (to re-evaluate a saved check), the
    runtime's as judged (:func:`judged_report`)."""
    from proact.robot.sim import SimReport

    robot = res["robot"]
    sim = SimReport(**{f.name: robot[f.name] for f in fields(SimReport) if f.name in robot})
    return sim, judged_report(RuntimeReport(**res["runtime"]), res.get("load"))


def parse_waivers(spec: Any) -> tuple[str, ...]:
    """``waive=a,b``, ``waive=[a,b]`` or a JSON list -> ("a", "b"); names checked by evaluate."""
    if spec in (None, "", False):
        return ()
    items = spec if isinstance(spec, (list, tuple)) else str(spec).strip().strip("[]").split(",")
    return tuple(str(x).strip().strip("'\"") for x in items if str(x).strip())


def _plots(out: Path, sim_report: Any, rt: Any, budget_s: float) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    pf = sim_report.per_frame
    names = sim_report.joint_names
    if len(pf.get("q", [])):
        t = np.arange(len(pf["q"])) / FPS
        upper = [i for i, n in enumerate(names) if n in sim_report.tracking_rmse_per_joint]
        fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
        for i in upper[:6]:
            axes[0].plot(t, pf["target"][:, i], "--", lw=0.8)
            axes[0].plot(t, pf["q"][:, i], lw=0.8, label=names[i].replace("_joint", ""))
        axes[0].set_ylabel("rad (dashed: target)")
        axes[0].legend(fontsize=6, ncol=3)
        axes[1].plot(t, pf["min_self_dist"])
        axes[1].axhline(0, color="r", lw=0.8)
        axes[1].set_ylabel("min self-distance (m)")
        axes[2].plot(t, pf["max_qdot_ratio"])
        axes[2].axhline(1, color="r", lw=0.8)
        axes[2].set_ylabel("max |qdot| / limit")
        axes[2].set_xlabel("s")
        fig.tight_layout()
        fig.savefig(out / "robot.png", dpi=100)
        plt.close(fig)
        files.append("robot.png")
        fig, ax = plt.subplots(figsize=(10, 3))
        keys = list(sim_report.tracking_rmse_per_joint)
        ax.bar(range(len(keys)), [sim_report.tracking_rmse_per_joint[k] for k in keys])
        ax.set_xticks(range(len(keys)), [k.replace("_joint", "") for k in keys], rotation=60, fontsize=6)
        ax.set_ylabel("tracking RMSE (rad)")
        fig.tight_layout()
        fig.savefig(out / "tracking.png", dpi=100)
        plt.close(fig)
        files.append("tracking.png")
    if rt.chunk_log:
        fig, ax = plt.subplots(figsize=(10, 3))
        g = [c["gen_s"] * 1e3 for c in rt.chunk_log]
        ax.plot(g, ".-", lw=0.6)
        ax.axhline(budget_s * 1e3, color="r", lw=0.8, label="budget")
        ax.set_xlabel("chunk")
        ax.set_ylabel("T_gen (ms)")
        ax.legend()
        fig.tight_layout()
        fig.savefig(out / "chunks.png", dpi=100)
        plt.close(fig)
        files.append("chunks.png")
    return files


def render_robot(out: Path, sim: Any, sink: SimSink, n_frames: int = 4) -> str | None:
    """A MuJoCo offscreen strip where an OpenGL backend exists, else a skeleton strip."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not sink.bodies:
        return None
    idx = np.linspace(0, len(sink.bodies) - 1, n_frames).round().astype(int)
    try:
        import mujoco

        renderer = mujoco.Renderer(sim.model, 240, 320)
        data = mujoco.MjData(sim.model)
        q = sim.report().per_frame["q"]
        imgs = []
        for i in idx:
            data.qpos[:] = sim.data.qpos
            data.qpos[sim.g1.qadr] = q[i]
            mujoco.mj_forward(sim.model, data)
            renderer.update_scene(data)
            imgs.append(renderer.render())
        renderer.close()
        fig, axes = plt.subplots(1, n_frames, figsize=(3 * n_frames, 2.6))
        for ax, im, i in zip(np.atleast_1d(axes), imgs, idx, strict=True):
            ax.imshow(im)
            ax.set_title(f"t = {i / FPS:.1f} s", fontsize=8)
            ax.axis("off")
        name = "render.png"
    except Exception as exc:  # no OpenGL context here: fall back to a skeleton render
        log.info("MuJoCo offscreen render unavailable (%s); drawing the skeleton instead", exc)
        parents = [-1] + [0] * (len(sink.bodies[0]) - 1)
        m = sim.model
        ids = [m.body("pelvis").id] + [m.jnt_bodyid[m.joint(n).id] for n in sim.g1.joint_names]
        for k, b in enumerate(ids[1:], start=1):
            p = m.body_parentid[b]
            while p not in ids and p > 0:
                p = m.body_parentid[p]
            parents[k] = ids.index(p) if p in ids else 0
        fig, axes = plt.subplots(1, n_frames, figsize=(3 * n_frames, 3))
        for ax, i in zip(np.atleast_1d(axes), idx, strict=True):
            pos = sink.bodies[i]
            for j, par in enumerate(parents):
                if par >= 0:
                    ax.plot([pos[par, 1], pos[j, 1]], [pos[par, 2], pos[j, 2]], "k-")
            ax.set_aspect("equal")
            ax.set_title(f"t = {i / FPS:.1f} s", fontsize=8)
            ax.axis("off")
        name = "render_skeleton.png"
    fig.tight_layout()
    fig.savefig(out / name, dpi=100)
    plt.close(fig)
    return name


def _fmt(r: dict) -> str:
    return "not measured" if r["value"] is None else f"{r['value']:.4g}"


def _load_lines(load: dict) -> list[str]:
    """The report's machine-load section: the verdict on CPU time and whether it holds at wall time."""
    rows = load.get("rows") or {}
    cpu_ok = all(r["passed"] for r in rows.values())
    wall_ok = all(r["passed_at_wall_time"] for r in rows.values()) if rows else None
    return ["", "## Machine load", "", describe(load, cpu_ok, wall_ok)]


def _exercised_lines(ex: dict) -> list[str]:
    """The report's table of what the session exercised."""
    lines: list[str] = []
    lines += [
        "",
        "## What the session exercised",
        "",
        "| item | count |",
        "| --- | ---: |",
        f"| frames simulated | {ex['frames_simulated']} |",
        f"| chunks generated | {ex['chunks_generated']} |",
        f"| cognitive cycles (plans triggered / taken / dropped / after the end) | {ex['cognitive_cycles']} "
        f"({ex['plans_triggered']} / {ex['plans_taken']} / {ex['plans_dropped']} / {ex['plans_after_end']}) |",
        f"| gesture intents injected / executed (skipped: no ControlNet) | {ex['gesture_intents_injected']} / "
        f"{ex['gesture_intents_executed']} ({ex['gesture_intents_skipped']}) |",
        f"| dialogue sent / delivered | {ex['dialogue_sent']} / {ex['dialogue_delivered']} |",
        f"| locomotion commanded / executed (rejected by runtime, by robot; in progress at the end) | "
        f"{ex['locomotion_commanded']} / {ex['locomotion_executed']} ({ex['locomotion_rejected_by_runtime']}, "
        f"{ex['locomotion_rejected_by_robot']}; {ex['locomotion_in_progress_at_end']}) |",
    ]
    return lines


def _robot_lines(res: dict) -> list[str]:
    """The report's robot section: simulator figures and each locomotion command's outcome."""
    lines: list[str] = []
    sim = res["robot"]
    lines += [
        f"- frames simulated: {sim['frames']}, simulator real-time factor {sim['real_time_factor']:.1f}",
        f"- targets clipped to the joint range before sending: {sim['targets_clipped']}",
        f"- self-contacts by pair: {sim['self_contacts_by_pair'] or 'none'}",
        f"- torque saturations by joint: {sim['torque_saturations_per_joint'] or 'none'}",
        f"- locomotion: final pelvis pose {sim['locomotion_final_pose']} vs integrated command "
        f"{sim['locomotion_commanded_pose']}",
    ]
    for c in sim.get("locomotion", []):
        unit = "m" if c["action"] == "move" else "deg" if c["action"] == "turn" else "s"
        done = (
            f"executed {c['executed']:.3f} {unit}, error {c['error']:.3f} {unit}"
            if "executed" in c
            else "finished"
            if c["finished"]
            else "still running at the end"
        )
        lines.append(
            f"  - t={c['start']:.1f}-{c['end']:.1f} s: {c['action']} {c['direction']} {c['magnitude']:g} "
            f"{unit}: {done}"
        )
    for cmd in res.get("locomotion_commands", []):
        if cmd["status"] != "accepted":
            lines.append(
                f"  - t={cmd['t']:.1f} s: {cmd['cmd'].get('action')} {cmd['cmd'].get('direction')} "
                f"{cmd['cmd'].get('magnitude')}: {cmd['status']}"
            )
    return lines


def to_markdown(res: dict) -> str:
    v = "PASS" if res["passed"] else "FAIL"
    rt = res["runtime"]
    ex = res["exercised"]
    lines = [
        f"# Deployment check: **{v}**",
        "",
        f"Session {res['session']} ({rt['session_s']:.0f} s), checkpoint {res['ckpt']}, clock {rt['clock']}, "
        f"cognitive {res['cognitive']}, generator dtype {res.get('generator_dtype', 'unknown')}. "
        f"Machine: {res['machine']}.",
        "",
        "| check | value | limit | result |",
        "| --- | ---: | ---: | --- |",
    ]
    for r in res["checks"]:
        result = {"pass": "pass", "waived": "waived (not measured)", "not applicable": "not applicable"}.get(
            r["status"], f"**{r['status'].upper() if r['status'] == 'FAIL' else 'FAIL: ' + r['status']}**"
        )
        lines.append(f"| {r['check']} (`{r['id']}`) | {_fmt(r)} | {r['op']} {r['limit']:.4g} | {result} |")
    waived = [r["id"] for r in res["checks"] if r["status"] == "waived"]
    unused = [w for w in res.get("waived", []) if w not in waived]
    lines += [
        "",
        f"Waived (not measured, by name): {', '.join(waived) if waived else 'none'}."
        + (f" Waivers not needed (the figure was measured): {', '.join(unused)}." if unused else ""),
    ]
    if res.get("load"):
        lines += _load_lines(res["load"])
    lines += _exercised_lines(ex)
    lines += [
        "",
        "## Runtime",
        "",
        f"- chunks: {rt['chunks']}, T_gen median {rt['gen_ms_median']:.1f} ms, p95 {rt['gen_ms_p95']:.1f} ms "
        f"(budget {res['budget_s'] * 1e3:.0f} ms"
        + (
            f", raised {rt['budget']['budget_raises']} times to {rt['budget']['budget_final_s'] * 1e3:.0f} ms, "
            f"{rt['budget']['budget_hold_frames']} frames held for it)"
            if rt.get("budget", {}).get("budget_raises")
            else ")"
        ),
        f"- hurried chunks (solver took its last step early to meet the deadline; wall clock only): "
        f"{rt.get('hurried_chunks', 0)}",
        f"- audio -> motion latency (measured from stamps, proact.runtime.latency): median "
        f"{rt['latency_median_s']:.2f} s, p95 {rt['latency_p95_s']:.2f} s over {rt['latency_frames']} frames "
        f"(feature look-ahead {rt['feature_latency_frames']} frames + chunk of {rt['chunk_frames']} + budget; "
        f"tempogram={rt['features'].get('tempogram')})",
        f"- cognitive cycles: {rt['cognitive_cycles']} ({rt['cognitive_failures']} failed); plans applied: "
        f"{rt['plans_applied']}; locomotion rejected: {rt['locomotion_rejected']}",
        "",
        "## Robot",
        "",
    ]
    lines += _robot_lines(res)
    lines += [""] + [f"![{f}]({f})" for f in res["figures"]]
    return "\n".join(lines) + "\n"


def _build_runtime(
    generator: Any, session: Any, cognitive: Any, runtime_cfg: Any, sim_cfg: dict | None, to_joints: Any
) -> tuple[Any, SimSink, RecorderSink, DualSystemRuntime]:
    """The simulated G1, its sink, a recorder and the runtime that feeds them."""
    from proact.robot.sim import SimG1

    sim = SimG1(**(sim_cfg or {}))
    sim_sink = SimSink(sim, to_joints=to_joints)
    recorder = RecorderSink()
    runtime = DualSystemRuntime(
        generator,
        session,
        cognitive=cognitive,
        motion_sinks=[recorder, sim_sink],
        verbal_sink=LoggingVerbalSink(),
        robot=sim_sink,
        cfg=runtime_cfg or RuntimeConfig(),
    )
    return sim, sim_sink, recorder, runtime


def _write_figures(
    out: Path,
    sim: Any,
    sim_sink: SimSink,
    recorder: RecorderSink,
    sim_report: Any,
    rt: Any,
    runtime: Any,
    render: bool,
) -> list[str]:
    """The check's plots, the robot's render and ``motion.npy`` -> the figures' file names."""
    # run() warmed the runtime up, which measures the budget when the config gave none
    figures = _plots(out, sim_report, rt, cast(float, runtime.budget_s))
    if render and (name := render_robot(out, sim, sim_sink)):
        figures.append(name)
    np.save(out / "motion.npy", recorder.frames())
    return figures


def _generator_dtype(generator: Any) -> str:
    """The generator network's dtype as the report names it (``bfloat16``, ``float32``)."""
    return str(getattr(getattr(generator, "gen", generator), "dtype", "unknown")).removeprefix("torch.")


def run_check(
    generator: Any,
    session: Any,
    out_dir: str | Path,
    *,
    cognitive: Any = None,
    cognitive_name: str = "none",
    ckpt: str = "",
    thresholds: Thresholds | None = None,
    runtime_cfg: Any = None,
    sim_cfg: dict | None = None,
    to_joints: Any = None,
    render: bool = True,
    waive: tuple[str, ...] | list[str] = (),
) -> dict:
    """Run the check and write its report; returns the results dict (``passed`` inside).

    ``waive``: figure names (:data:`FIGURES`) allowed to be "not measured". Raises
    :class:`ConfigError` for an unknown name or a session shorter than one chunk.
    """
    waive = check_waivers(waive)  # before minutes of simulation, not after
    out = Path(out_dir)
    th = thresholds or Thresholds()
    timed = CpuTimed(generator)  # wall and CPU time per call: the verdict under load (proact.runtime.load)
    sim, sim_sink, recorder, runtime = _build_runtime(
        timed, session, cognitive, runtime_cfg, sim_cfg, to_joints
    )
    out.mkdir(parents=True, exist_ok=True)
    t0, load0 = time.perf_counter(), os.getloadavg()
    rt = runtime.run()
    load = real_time_under_load(runtime, timed, rt, load0)
    sim_report = sim.report()
    commanded = commanded_joint_check(sim, sim_sink.commanded)
    sim_summary, rt_summary = sim_report.summary(), rt.summary()
    sim_summary["commanded_joint_check"] = commanded
    ex = exercised(sim_report, rt, sim_sink.commands)
    limb_p95 = generator.limb_direction_p95_deg() if hasattr(generator, "limb_direction_p95_deg") else "n/a"
    checks = _load_robust_checks(
        sim_report,
        rt,
        th,
        load,
        substeps=sim.cfg.substeps,
        commanded=commanded,
        ex=ex,
        limb_p95=limb_p95,
        waive=waive,
    )
    figures = _write_figures(out, sim, sim_sink, recorder, sim_report, rt, runtime, render)
    res = {
        "passed": all(c["passed"] for c in checks),
        "checks": checks,
        "waived": list(waive),
        "exercised": ex,
        "limb_direction_p95_deg": limb_p95,
        "session": str(getattr(session, "path", None) or "synthetic"),
        "ckpt": ckpt,
        "cognitive": cognitive_name,
        "generator_dtype": _generator_dtype(generator),
        "budget_s": runtime.budget_s,
        "thresholds": asdict(th),
        "runtime": rt_summary,
        "robot": sim_summary,
        "substeps": sim.cfg.substeps,
        "locomotion_commands": [
            {"t": t, "cmd": c.model_dump(), "status": s} for t, c, s in sim_sink.commands
        ],
        "chunk_log": rt.chunk_log,
        "cycle_log": rt.cycle_log,
        "verbal": rt.verbal,
        "figures": figures,
        "machine": machine_info().get("cpu_model", "unknown"),
        "wall_s": time.perf_counter() - t0,
        "load": load,
    }
    (out / "results.json").write_text(json.dumps(res, indent=1, default=float))
    (out / "REPORT.md").write_text(to_markdown(res))
    return res


def commanded_joint_check(sim: Any, commanded: list[np.ndarray]) -> dict | None:
    """:func:`proact.robot.retarget.violations.count_joint_violations` of the frames the sim was
    sent (``commanded``, (23,) each, at 30 fps), the self-distances by forward kinematics of
    those frames on a copy of the sim's model; None when no frame was sent."""
    from proact._lazy import require
    from proact.robot.g1 import OPERATING_VEL_FRACTION
    from proact.robot.retarget.violations import JointCheck, count_joint_violations, self_distances

    mujoco = require("mujoco", "the deployment check")
    if not commanded:
        return None
    g = sim.g1
    q = np.stack(commanded)
    dist = self_distances(g, mujoco.MjData(g.model), q) if g.proxy_pairs else None
    vmax = g.vel_limit_hw * OPERATING_VEL_FRACTION  # the operating limit, whatever the sim was given
    return count_joint_violations(q, g.q_lower, g.q_upper, vmax, FPS, JointCheck.load(), dist)


def thresholds_from(d: dict | None) -> Thresholds:
    th = Thresholds()
    for k, v in (d or {}).items():
        if not hasattr(th, k):
            raise ConfigError(f"unknown deployment-check threshold {k!r}; known: {', '.join(asdict(th))}")
        setattr(th, k, type(getattr(th, k))(v))
    return th
