"""The retargeting report: check aggregates, the simulated-G1 check, the verdict, figures and REPORT.md.

``data_prep/retarget_to_g1.py`` writes it for a corpus or a BVH file; its docstring lists
what the report holds."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from proact._lazy import require
from proact.render import render_side_by_side
from proact.robot.limbs import summarize_limb_errors
from proact.robot.retarget.adversarial import adversarial_motion
from proact.robot.retarget.config import RetargetResult
from proact.robot.retarget.solver import Retargeter
from proact.robot.retarget.violations import VIOLATION_KEYS, violation_reasons
from proact.robot.sim import SimG1


@dataclass
class RetargetRun:
    """One input retargeted for the report: the retargeter (its skeleton), the first clip's source motion
    (rotations (T,J,3,3), root (T,3)) and result, every clip's result, the corpus name."""

    rt: Retargeter
    rot: np.ndarray
    root: np.ndarray
    first: RetargetResult
    results: list[RetargetResult]
    corpus: str
    resampling: dict[str, Any] | None = (
        None  # proact.robot.retarget.source.retarget_source's info (BVH input)
    )
    outputs: list[str] | None = None  # the motion files written (proact.robot.retarget.export)


ARM_FRAMES = ("left_shoulder_roll_link", "left_elbow_link", "right_shoulder_roll_link", "right_elbow_link")


def g1_stick(g1: Any, angles: Any, root: Any) -> tuple[Any, list[int], list[str]]:
    """G1 body positions (T, B, 3) by MuJoCo FK, the body parent list and body names."""
    mujoco = require("mujoco", "G1 stick figures")
    m = g1.model
    d = mujoco.MjData(m)
    bodies = [b for b in range(1, m.nbody)]
    parents = [bodies.index(m.body_parentid[b]) if m.body_parentid[b] in bodies else -1 for b in bodies]
    out = np.zeros((len(angles), len(bodies), 3))
    for t in range(len(angles)):
        d.qpos[:] = g1.qpos_from_joints(angles[t], root_pos=root[t] if g1.floating else None)
        mujoco.mj_kinematics(m, d)
        out[t] = d.xpos[bodies]
    return out, parents, [m.body(b).name for b in bodies]


def plot_checks(path: Path, results: list[Any], names: list[str]) -> None:
    # pyplot picks its backend at import: Agg first, no display needed
    matplotlib = require("matplotlib", "retargeting report plots")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    err = np.concatenate([r.ik_error for r in results]) * 1000
    dist = np.concatenate([r.min_self_distance for r in results]) * 1000
    per = (
        np.stack([np.linalg.norm(r.robot_pos - r.target_pos, axis=2).mean(0) for r in results]).mean(0) * 1000
    )
    fig, axs = plt.subplots(1, 3, figsize=(14, 3.6))
    axs[0].hist(err, bins=40, color="tab:blue")
    axs[0].set_xlabel("per-frame IK position error (mm)")
    axs[0].set_ylabel("frames")
    axs[1].plot(dist, lw=0.6, color="tab:green")
    axs[1].axhline(0, color="k", lw=0.8)
    axs[1].axhline(-5, color="tab:red", lw=0.8, ls="--", label="-5 mm")
    axs[1].set_xlabel("frame (clips concatenated)")
    axs[1].set_ylabel("min self-distance (mm)")
    axs[1].legend(fontsize=7)
    axs[2].barh(names, per, color="tab:purple")
    axs[2].set_xlabel("mean error per robot frame (mm)")
    axs[2].tick_params(axis="y", labelsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def aggregate(results: list[Any]) -> dict[str, Any]:
    frames = sum(r.frames for r in results)
    secs = sum(r.seconds for r in results)
    err = np.concatenate([r.ik_error for r in results])
    dist = np.concatenate([r.min_self_distance for r in results])
    return {
        "clips": len(results), "frames": frames, "solve_seconds": secs,
        "frames_per_s": frames / secs if secs else float("inf"),
        "frames_per_s_cpu": frames / cpu if (cpu := sum(r.cpu_seconds for r in results)) else float("inf"),
        "frames_per_s_median_clip": float(np.median([r.fps for r in results])),
        "ik_error_mean_m": float(err.mean()), "ik_error_p95_m": float(np.percentile(err, 95)),
        "ik_error_max_m": float(max(r.ik_error_max.max() for r in results)),
        "limit_violations": sum(r.limit_violations for r in results),
        "velocity_violations": sum(r.velocity_violations for r in results),
        "limit_clips": sum(r.limit_clips for r in results),
        "velocity_clips": sum(r.velocity_clips for r in results),
        "collision_repairs": sum(r.collision_repairs for r in results),
        "min_self_distance_m": float(dist.min()),
        "frames_in_collision": int((dist < 0).sum()),
        "frames_penetrating_over_5mm": int((dist < -0.005).sum()),
        "max_penetration_m": float(max(r.max_penetration for r in results)),
        "acc_violations": sum(r.acc_violations for r in results),
        "self_contact_frames": sum(r.collision_frames for r in results),
        "max_vel_ratio": float(max(r.joint_check.get("max_vel_ratio", 0.0) for r in results)),
        "acc_bound_relaxed_solves": sum(r.acc_relaxed for r in results),
        "max_acc_rad_s2": float(max(r.max_acc for r in results)),
    }  # fmt: skip


def sim_check(results: list[Any], n: int, mjcf: Any) -> dict[str, Any] | None:
    """Play the first ``n`` retargeted clips on the simulated G1 (proact.robot.sim)."""
    if n <= 0:
        return None
    from proact.motion.g1_format import robot_of_angles

    robot = robot_of_angles(results[0].angles.shape[1]) if results else None  # the clips' joints
    sim = SimG1(mjcf=mjcf, meshes=False, robot=robot) if robot else SimG1(mjcf=mjcf, meshes=False)
    reps = [sim.run_motion(r.angles).summary() for r in results[:n]]
    keys = ("range_violations", "targets_clipped", "vel_violations", "vel_violations_hw", "acc_violations",
            "torque_saturations", "self_contact_frames")  # fmt: skip
    out: dict[str, Any] = {"clips": len(reps)}
    out |= {k: sum(r[k] for r in reps) for k in keys}
    out["min_self_distance_m"] = min(r["min_self_distance"] for r in reps)
    out["tracking_rmse_max_rad"] = max(max(r["tracking_rmse_per_joint"].values()) for r in reps)
    out["max_lin_momentum"] = max(r["max_lin_momentum"] for r in reps)
    out["max_ang_momentum"] = max(r["max_ang_momentum"] for r in reps)
    out["real_time_factor_min"] = min(r["real_time_factor"] for r in reps)
    return out


def output_violations(results: list[Any]) -> dict[str, int]:
    """The joint check's counts (:func:`proact.robot.retarget.violations.count_joint_violations`,
    measured on each clip's output) summed over ``results``."""
    return {k: sum(int(r.joint_check[k]) for r in results) for k in VIOLATION_KEYS}


def report_verdict(rt: Any, results: list[Any], limb: dict[str, Any]) -> tuple[str, list[str]]:
    """PASS only when the limb check, the side check and every count of the joint check
    (range, velocity, acceleration, self-contact, measured on the output) pass."""
    why = list(limb["failures"]) + list(rt.side_problems) + list(rt.axes_problems)
    why += violation_reasons(output_violations(results))
    return ("FAIL" if why else "PASS"), why


def limb_check_of(results: list[Any], threshold: float) -> dict[str, Any]:
    errs: dict[str, list[Any]] = {}
    for r in results:
        for k, v in r.limb_errors.items():
            errs.setdefault(k, []).append(v)
    return summarize_limb_errors({k: np.concatenate(v) for k, v in errs.items()}, threshold)


def adversarial_runs(
    rt: Retargeter, skeleton: Any, n: int, frames: int
) -> list[tuple[np.ndarray, np.ndarray, RetargetResult]]:
    """``n`` seeds of :func:`adversarial_motion` retargeted by ``rt``: (rotations (T,J,3,3),
    root (T,3), result) each; none when the map lacks an upper arm or elbow."""
    if not n or not all(f in rt.map.joints for f in ARM_FRAMES):
        return []
    runs = []
    for seed in range(int(n)):
        ar, aroot = adversarial_motion(
            skeleton, int(frames), seed, rt.axes.up, rt.axes.forward, joints=rt.map.joints
        )
        runs.append((ar, aroot, rt.retarget(ar, aroot)))
    return runs


def render_pair(
    path: Path,
    rt: Retargeter,
    rot: np.ndarray,
    root: np.ndarray,
    res: RetargetResult,
    n_render: int,
    title: str,
) -> str:
    """Side-by-side stick figures of the source clip (rotations (T,J,3,3), root (T,3)) and
    its G1 result at ``n_render`` frames spread over the clip; returns the file name."""
    # each clip picks its own frames: the adversarial clip is shorter than a long file
    picks = np.linspace(0, res.frames - 1, n_render).round().astype(int).tolist()
    sk = rt.skeleton
    src = np.einsum("ab,tjb->tja", rt.C, sk.fk(rot, root)) * rt.cfg.source_scale
    rob, rpar, rnames = g1_stick(rt.g1, res.angles, res.root_pos)
    render_side_by_side(path, src, list(sk.parents), rob, rpar, picks,
                        human_names=sk.names, robot_names=rnames, title=title)  # fmt: skip
    return path.name


def _fmt_v(v: Any) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def report_markdown(res: dict[str, Any], rt: Retargeter, source: str, renders: list[str]) -> str:
    """REPORT.md of one run from its results.json dict ``res`` (``source``: the input named
    on the command line; ``renders``: the image files written)."""
    cfg, why, limb = rt.cfg, res["verdict_reasons"], res["limb_check"]
    lines = [f"# Retargeting report: {res['corpus']}", "", f"**Verdict: {res['verdict']}**" + (f" ({'; '.join(why)})" if why else ""), "",
             f"Source {source}, joint map `{rt.map.name}`, heading joints {list(rt.map.hip_joints)}, "
             f"pelvis {cfg.pelvis}, {cfg.iterations} QP solve(s)/frame, velocity limits "
             f"{'on' if cfg.velocity_limits else 'off'}, collision avoidance {'on' if cfg.collision_avoidance else 'off'}, "
             f"source_scale {cfg.source_scale:g}. Model {res['g1_model']}.", "",
             f"Solver: mode {cfg.mode}, acceleration bound {cfg.acc_limit if cfg.acc_limit is not None else 'off'} rad/s^2, "
             f"range margin {cfg.range_margin:g} rad. Joint check on the output, whatever the solver settings "
             f"(configs/robot/joint_check.yaml): range beyond {rt.joint_check.range_tol_rad:g} rad, velocity over "
             f"{rt.joint_check.vel_factor:g} x the operating limit, acceleration over "
             f"{rt.joint_check.acc_factor * rt.joint_check.acc_limit_rad_s2:g} rad/s^2, self-contact below "
             f"{rt.joint_check.contact_distance_m:g} m.", "",
             (f"Resampling: {res['resampling']['text']}." if res.get("resampling") else "Input at 30 fps (a clip corpus)."), "",
             f"Axes: {rt.axes.describe()}."
             + (f" **{'; '.join(rt.axes_problems)}**" if rt.axes_problems else " The rest skeleton stands and faces +x."), "",
             f"Side check: {'; '.join(rt.side_problems) if rt.side_problems else 'every mapped left joint lies on the left'}.", "",
             "Joint map: " + ", ".join(f"{f} <- `{j}`" for f, j in rt.map.joints.items()) + ".", "",
             f"Unmapped joints: {', '.join(rt.map.unmapped) or 'none'}."
             + (f" Notes: {'; '.join(rt.map.notes)}." if rt.map.notes else ""), "",
             f"## Limb directions (human vs G1 bone, each in its pelvis frame; FAIL above p95 {limb['threshold_deg']:g} deg)", "",
             "| limb | p95 (deg) | mean | max | frames |", "|---|---|---|---|---|"]  # fmt: skip
    for k, v in limb["limbs"].items():
        lines.append(
            f"| {k} | {v['p95_deg']:.1f} | {v['mean_deg']:.1f} | {v['max_deg']:.1f} | {v['frames']} |"
        )
    for k in limb["not_measured"]:
        lines.append(f"| {k} | not measured (not mapped) | | | |")
    lines += ["", f"Limb check: **{limb['verdict']}**" + (f" ({'; '.join(limb['failures'])})" if limb["failures"] else ""),
              "", "## Checks", "", "| check | corpus | adversarial |", "|---|---|---|"]  # fmt: skip
    cc, ac, sim = res["corpus_checks"], res["adversarial_checks"] or {}, res["sim_checks"]
    for k in cc:
        lines.append(f"| {k} | {_fmt_v(cc[k])} | {_fmt_v(ac[k]) if k in ac else '-'} |")
    if sim:
        lines += ["", f"Simulated G1 (proact.robot.sim) playing {sim['clips']} retargeted clip(s):", "",
                  "| check | value |", "|---|---|"] + [f"| {k} | {v:.4g} |" if isinstance(v, float) else f"| {k} | {v} |"
                                                    for k, v in sim.items()]  # fmt: skip
    lines += ["", "Distances are between capsule proxies (negative = penetration). frames_per_s is "
              "total frames / total solve wall time on this machine (shared CPU); frames_per_s_cpu "
              "divides by process CPU time instead, what one free core delivers.", "",
              "![checks](checks.png)", "", "![side by side](side_by_side.png)", ""]  # fmt: skip
    if "side_by_side_adversarial.png" in renders:
        lines += ["![adversarial](side_by_side_adversarial.png)", ""]
    if "mujoco_g1.png" in renders:
        lines += ["![MuJoCo render of the same frames](mujoco_g1.png)", ""]
    return "\n".join(lines)
