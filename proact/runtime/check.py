"""Deployment check: stream a session through both systems into the simulated G1 and decide
pass/fail against thresholds before anything drives a real robot.

Measured (robot side, from :class:`~proact.robot.sim.SimG1`): joint-range, velocity and
acceleration violations, torque saturation, self-contacts by body pair on the capsule
proxies, per-joint tracking error, executed vs commanded locomotion. Measured (runtime
side, from :class:`~proact.runtime.loop.DualSystemRuntime`): late chunks, dropped frames,
real-time factor, cognitive cycles and failures. Everything goes to ``results.json``, a
``REPORT.md`` with the verdict per threshold, plots, and a render of the robot.
"""

from __future__ import annotations

import json
import logging
import time
from collections import deque
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from proact import FPS
from proact.errors import ConfigError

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
    max_locomotion_pos_error_m: float = 0.10


@dataclass
class SimSink:
    """Motion sink that plays every published frame on the simulated G1.

    Frames must be G1 motion vectors (23 angles first) or are mapped by ``to_joints``.
    Locomotion commands are queued with their session time and handed to the robot when
    the playback reaches that time, so the robot sees them when it would live.
    """

    sim: Any
    to_joints: Any = None
    record_bodies: bool = True
    times: list[float] = field(default_factory=list)
    bodies: list[np.ndarray] = field(default_factory=list)
    commands: list[tuple[float, dict, str]] = field(default_factory=list)
    _pending: deque = field(default_factory=deque)
    _body_ids: Any = None
    _started: bool = False

    def submit_locomotion(self, cmd: dict, t: float) -> None:
        """Validate now (a bad command is the caller's error), execute at session time ``t``."""
        from proact.robot.locomotion import LocomotionCommand

        LocomotionCommand.from_dict(dict(cmd))
        self._pending.append((float(t), dict(cmd)))

    def push(self, t: float, frame: np.ndarray) -> None:
        from proact.robot.locomotion import LocomotionBusy, LocomotionError

        q = self.to_joints(frame) if self.to_joints is not None else np.asarray(frame)[:23]
        if not self._started:
            first = self.sim.stand.copy()
            first[self.sim.upper] = np.clip(q[self.sim.upper], self.sim.g1.q_lower[self.sim.upper],
                                            self.sim.g1.q_upper[self.sim.upper])
            self.sim.reset(first)
            self._started = True
        while self._pending and self._pending[0][0] <= t + 1e-9:
            tc, cmd = self._pending.popleft()
            try:
                self.sim.submit_locomotion(cmd)
                self.commands.append((tc, cmd, "accepted"))
            except (LocomotionBusy, LocomotionError) as exc:
                self.commands.append((tc, cmd, f"rejected: {exc}"))
        self.sim.step_frame(q)
        self.times.append(t)
        if self.record_bodies:
            if self._body_ids is None:
                m = self.sim.model
                self._body_ids = [m.body("pelvis").id] + [m.jnt_bodyid[m.joint(n).id] for n in self.sim.g1.joint_names]
            self.bodies.append(self.sim.data.xpos[self._body_ids].copy())

    def close(self) -> None:
        pass


def evaluate(sim_summary: dict, rt_summary: dict, th: Thresholds) -> list[dict]:
    """One row per threshold: name, value, limit, passed."""
    n_steps_joints = max(1, sim_summary["frames"] * 16 * len(sim_summary["joint_names"]))
    rows = [
        ("joint targets sent out of range (frames x joints)", sim_summary["targets_clipped"],
         th.max_targets_out_of_range, "<="),
        ("joint-range violations (steps x joints)", sim_summary["range_violations"], th.max_range_violations, "<="),
        ("velocity-limit violations", sim_summary["vel_violations"], th.max_vel_violations, "<="),
        ("acceleration violations", sim_summary["acc_violations"], th.max_acc_violations, "<="),
        ("torque saturation fraction", sim_summary["torque_saturations"] / n_steps_joints,
         th.max_torque_saturation_frac, "<="),
        ("frames with self-contact", sim_summary["self_contact_frames"], th.max_self_contact_frames, "<="),
        ("minimum self-distance (m)", sim_summary["min_self_distance"], th.min_self_distance_m, ">="),
        ("worst per-joint tracking RMSE (rad)", max(sim_summary["tracking_rmse_per_joint"].values() or [0.0]),
         th.max_tracking_rmse_rad, "<="),
        ("late chunks", rt_summary["late_chunks"], th.max_late_chunks, "<="),
        ("dropped frames", rt_summary["dropped_frames"], th.max_dropped_frames, "<="),
        ("runtime real-time factor", rt_summary["real_time_factor"], th.min_real_time_factor, ">="),
        ("locomotion position error (m)", sim_summary["locomotion_pos_error_max"], th.max_locomotion_pos_error_m, "<="),
    ]
    out = []
    for name, value, limit, op in rows:
        ok = value <= limit if op == "<=" else value >= limit
        out.append({"check": name, "value": float(value), "limit": float(limit), "op": op, "passed": bool(ok)})
    return out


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


def to_markdown(res: dict) -> str:
    v = "PASS" if res["passed"] else "FAIL"
    rt = res["runtime"]
    lines = [f"# Deployment check: **{v}**", "",
             f"Session {res['session']} ({rt['session_s']:.0f} s), checkpoint {res['ckpt']}, clock {rt['clock']}, "
             f"cognitive {res['cognitive']}, generator dtype {res.get('generator_dtype', 'unknown')}. "
             f"Machine: {res['machine']}.", "",
             "| check | value | limit | result |", "| --- | ---: | ---: | --- |"]
    for r in res["checks"]:
        val = f"{r['value']:.4g}"
        lines.append(f"| {r['check']} | {val} | {r['op']} {r['limit']:.4g} | {'pass' if r['passed'] else '**FAIL**'} |")
    lines += ["", "## Runtime", "",
              f"- chunks: {rt['chunks']}, T_gen median {rt['gen_ms_median']:.1f} ms, p95 {rt['gen_ms_p95']:.1f} ms "
              f"(budget {res['budget_s'] * 1e3:.0f} ms)",
              f"- audio -> motion latency: {rt['motion_latency_s']:.2f} s (feature look-ahead "
              f"{rt['feature_latency_frames']} frames + chunk + budget)",
              f"- cognitive cycles: {rt['cognitive_cycles']} ({rt['cognitive_failures']} failed); plans applied: "
              f"{rt['plans_applied']}; locomotion rejected: {rt['locomotion_rejected']}",
              "", "## Robot", ""]
    sim = res["robot"]
    lines += [f"- frames simulated: {sim['frames']}, simulator real-time factor {sim['real_time_factor']:.1f}",
              f"- targets clipped to the joint range before sending: {sim['targets_clipped']}",
              f"- self-contacts by pair: {sim['self_contacts_by_pair'] or 'none'}",
              f"- torque saturations by joint: {sim['torque_saturations_per_joint'] or 'none'}",
              f"- locomotion: executed {sim['locomotion_final_pose']} vs commanded {sim['locomotion_commanded_pose']}",
              ""]
    lines += [f"![{f}]({f})" for f in res["figures"]]
    return "\n".join(lines) + "\n"


def run_check(generator: Any, session: Any, out_dir: str | Path, *, cognitive: Any = None, cognitive_name: str = "none",
              ckpt: str = "", thresholds: Thresholds | None = None, runtime_cfg: Any = None,
              sim_cfg: dict | None = None, to_joints: Any = None, render: bool = True) -> dict:
    """Run the check and write its report; returns the results dict (``passed`` inside)."""
    from proact.eval.speed import machine_info
    from proact.robot.sim import SimG1
    from proact.runtime.loop import DualSystemRuntime, RuntimeConfig
    from proact.runtime.sinks import LoggingVerbalSink, RecorderSink

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    th = thresholds or Thresholds()
    rcfg = runtime_cfg or RuntimeConfig()
    sim = SimG1(**(sim_cfg or {}))
    sim_sink = SimSink(sim, to_joints=to_joints)
    recorder = RecorderSink()
    verbal = LoggingVerbalSink()
    runtime = DualSystemRuntime(generator, session, cognitive=cognitive, motion_sinks=[recorder, sim_sink],
                                verbal_sink=verbal, robot=sim_sink, cfg=rcfg)
    t0 = time.perf_counter()
    rt = runtime.run()
    sim_report = sim.report()
    sim_summary, rt_summary = sim_report.summary(), rt.summary()
    checks = evaluate(sim_summary, rt_summary, th)
    figures = _plots(out, sim_report, rt, rcfg.budget_s)
    if render:
        name = render_robot(out, sim, sim_sink)
        if name:
            figures.append(name)
    np.save(out / "motion.npy", recorder.frames())
    res = {
        "passed": all(c["passed"] for c in checks), "checks": checks,
        "session": str(getattr(session, "path", None) or "synthetic"), "ckpt": ckpt, "cognitive": cognitive_name,
        "generator_dtype": str(getattr(getattr(generator, "gen", generator), "dtype", "unknown")).removeprefix("torch."),
        "budget_s": rcfg.budget_s, "thresholds": asdict(th), "runtime": rt_summary, "robot": sim_summary,
        "locomotion_commands": [{"t": t, "cmd": c, "status": s} for t, c, s in sim_sink.commands],
        "chunk_log": rt.chunk_log, "cycle_log": rt.cycle_log, "verbal": rt.verbal, "figures": figures,
        "machine": machine_info().get("cpu_model", "unknown"), "wall_s": time.perf_counter() - t0,
    }
    (out / "results.json").write_text(json.dumps(res, indent=1, default=float))
    (out / "REPORT.md").write_text(to_markdown(res))
    return res


def thresholds_from(d: dict | None) -> Thresholds:
    th = Thresholds()
    for k, v in (d or {}).items():
        if not hasattr(th, k):
            raise ConfigError(f"unknown deployment-check threshold {k!r}; known: {', '.join(asdict(th))}")
        setattr(th, k, type(getattr(th, k))(v))
    return th
