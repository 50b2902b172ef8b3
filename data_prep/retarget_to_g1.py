"""Retarget a human clip corpus (or a BVH file) to the Unitree G1-23, with a report.

    python data_prep/retarget_to_g1.py src=data/synthdyad out=data/synthdyad_g1
    python data_prep/retarget_to_g1.py src=data/seg out=data/seg_g1 joint_map=seg51
    python data_prep/retarget_to_g1.py bvh=clip.bvh out=outputs/clip_g1 source_scale=0.01
    python data_prep/retarget_to_g1.py bvh=clip.bvh out=o joint_map=map.json map.left_palm=LeftWrist
    python data_prep/retarget_to_g1.py bvh=clip.bvh out=o legs=false hip_joints=[\"LeftArm\",\"RightArm\"]

Joint map: ``joint_map=auto`` (detected from the names, see proact.robot.joint_maps), a
preset name, a JSON/YAML map file, or inline JSON; ``map.<robot_frame>=<joint>`` sets one
field (``map.<robot_frame>=-`` drops it), ``legs=false`` drops every leg frame (an
upper-body-only map), ``hip_joints=["L","R"]`` names the heading joints. Axes:
``source_up``/``source_forward`` (default: detected from the rest pose).

Clip corpora come out in the shared clip layout (``G1MotionFormat``, D = 29) with audio,
captions and splits copied, so they train with ``python -m proact.train
data=<corpus>_g1``. The report (``<out>/report/`` unless ``report=``) holds results.json,
REPORT.md, a plot of per-frame IK error and self-distance, a side-by-side stick-figure
render of source and G1 at 5 frames, the limb-direction check (p95 angle per limb
between human and robot bone, FAIL above ``limb_threshold_deg``), the side check
(mapped left joints on the source's left), the detected axes, the joint map and its
unmapped joints, and the same checks on adversarial poses (hands crossing the body
midline). The report's verdict is PASS only when every check passes. Bad input prints
one ``error:`` line and exits 2. Idempotent: an output whose manifest records the same configuration is
left alone (``force=true`` redoes it).
"""

from __future__ import annotations

import json
import logging
import sys
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from proact.cli import parse_overrides  # noqa: E402

log = logging.getLogger("retarget_to_g1")

from proact.robot.joint_maps import MAP_FIELDS  # noqa: E402

DEFAULTS: dict[str, Any] = {
    "src": None, "bvh": None, "out": None, "report": None, "joint_map": "auto", "hip_joints": None,
    "legs": True, "pelvis": "pinned", "source_up": None, "source_forward": None, "source_scale": "auto",
    "iterations": 1, "collision_avoidance": True, "velocity_limits": True, "filter_cutoff_hz": None,
    "limb_threshold_deg": 25.0, "max_clips": None, "adversarial": 4, "adversarial_frames": 150, "sim_clips": 3,
    "mujoco_render": False, "render_frames": 5, "mjcf": None, "force": False, "progress": True,
    **{f"map.{f}": None for f in MAP_FIELDS},
}  # fmt: skip
CFG_KEYS = ("pelvis", "source_up", "source_forward", "iterations", "collision_avoidance", "velocity_limits",
            "filter_cutoff_hz", "limb_threshold_deg")  # fmt: skip
_DROP = ("-", "drop")


def g1_stick(g1: Any, angles: Any, root: Any) -> tuple[Any, list[int], list[str]]:
    """G1 body positions (T, B, 3) by MuJoCo FK, the body parent list and body names."""
    import mujoco
    import numpy as np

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
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    err = np.concatenate([r.ik_error for r in results]) * 1000
    dist = np.concatenate([r.min_self_distance for r in results]) * 1000
    per = np.stack([np.linalg.norm(r.robot_pos - r.target_pos, axis=2).mean(0) for r in results]).mean(0) * 1000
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
    import numpy as np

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
        "acc_bound_relaxed_solves": sum(r.acc_relaxed for r in results),
        "max_acc_rad_s2": float(max(r.max_acc for r in results)),
    }  # fmt: skip


def sim_check(results: list[Any], n: int, mjcf: Any) -> dict[str, Any] | None:
    """Play the first ``n`` retargeted clips on the simulated G1 (proact.robot.sim)."""
    if n <= 0:
        return None
    from proact.robot.sim import SimG1

    sim = SimG1(mjcf=mjcf, meshes=False)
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


def build_config(a: dict[str, Any]) -> Any:
    """RetargetConfig from the parsed options (joint map fields, axes, checks)."""
    from proact.errors import ConfigError
    from proact.robot.joint_maps import LEG_FRAMES, parse_map_arg
    from proact.robot.retarget import RetargetConfig

    overrides: dict[str, str | None] = {}
    if not a["legs"]:
        overrides |= {f: None for f in LEG_FRAMES}
    for f in MAP_FIELDS:
        v = a[f"map.{f}"]
        if v is not None:
            overrides[f] = None if str(v) in _DROP else str(v)
    hips = a["hip_joints"]
    if hips is not None and (not isinstance(hips, list) or len(hips) != 2):
        raise ConfigError(f'hip_joints must be a JSON list ["Left", "Right"], got {hips!r}')
    return RetargetConfig(joint_map=parse_map_arg(a["joint_map"]), hip_joints=tuple(hips) if hips else None,
                          map_overrides=overrides, **{k: a[k] for k in CFG_KEYS})  # fmt: skip


def report_verdict(rt: Any, results: list[Any], limb: dict[str, Any]) -> tuple[str, list[str]]:
    """PASS only when the limb check, the side check and every violation count pass."""
    why = list(limb["failures"]) + list(rt.side_problems) + list(rt.axes_problems)
    for key, label in (("limit_violations", "joint-limit violations"), ("velocity_violations", "velocity violations"),
                       ("collision_frames", "self-contact frames")):  # fmt: skip
        n = sum(getattr(r, key) for r in results)
        if n:
            why.append(f"{n} {label}")
    return ("FAIL" if why else "PASS"), why


def limb_check_of(results: list[Any], threshold: float) -> dict[str, Any]:
    import numpy as np

    from proact.robot.limbs import summarize_limb_errors

    errs: dict[str, list[Any]] = {}
    for r in results:
        for k, v in r.limb_errors.items():
            errs.setdefault(k, []).append(v)
    return summarize_limb_errors({k: np.concatenate(v) for k, v in errs.items()}, threshold)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    import numpy as np

    from proact.errors import BVHError, ConfigError
    from proact.render import render_side_by_side
    from proact.robot.retarget import Retargeter, adversarial_motion, json_safe, retarget_corpus

    a = parse_overrides(sys.argv[1:] if argv is None else argv, DEFAULTS)
    if bool(a["src"]) == bool(a["bvh"]):
        raise ConfigError("give exactly one of src=<clip corpus> or bvh=<file.bvh>")
    if not a["out"]:
        raise ConfigError("out=<folder> is required")
    out = Path(a["out"])
    report = Path(a["report"]) if a["report"] else out / "report"
    cfg = build_config(a)
    stamp = json_safe({k: a[k] for k in DEFAULTS if k not in ("force", "progress", "report")})
    done = out / "manifest.json" if a["src"] else out / "g1_motion.npz"
    if done.exists() and (report / "results.json").exists() and not a["force"]:
        prev = json.loads((report / "results.json").read_text())
        if prev.get("config") == stamp:
            print(f"{out} is up to date (force=true redoes it); report: {report / 'REPORT.md'}")
            return prev
    t0 = time.perf_counter()
    if a["src"]:
        from proact.motion.representation import MotionFormat

        cfg.source_scale = 1.0 if a["source_scale"] == "auto" else float(a["source_scale"])
        manifest, pairs = retarget_corpus(a["src"], out, cfg, max_clips=a["max_clips"], mjcf=a["mjcf"], progress=a["progress"])
        fmt = MotionFormat.from_dict(json.loads((Path(a["src"]) / "manifest.json").read_text())["motion_format"])
        skeleton = fmt.skeleton
        results = [r for _, r in pairs]
        first_clip, first = pairs[0]
        rot, root = fmt.decode_rotmats(first_clip.motion.astype(np.float64))
        corpus = manifest["corpus"]
        rt = Retargeter(skeleton, cfg, mjcf=a["mjcf"])
    else:
        from proact.data.bvh.convert import resample
        from proact.data.bvh.parse import read_bvh

        motion = read_bvh(a["bvh"])
        if motion.num_frames == 0:
            raise BVHError(a["bvh"], "has no frames (Frames: 0): nothing to retarget")
        if abs(motion.fps - 30) > 1e-6:
            motion = resample(motion, 30)
        skeleton = motion.skeleton
        rot, root = motion.local_rotmats(), motion.root_positions()
        if a["source_scale"] == "auto":
            rest = skeleton.rest_positions()
            # a figure taller than 5 "metres" is in centimetres (SeG, Mixamo, CMU exports)
            cfg.source_scale = 0.01 if float(np.ptp(rest, axis=0).max()) > 5.0 else 1.0
            log.info("BVH units: source_scale=%s (from the rest skeleton's extent)", cfg.source_scale)
        else:
            cfg.source_scale = float(a["source_scale"])
        rt = Retargeter(skeleton, cfg, mjcf=a["mjcf"])
        first = rt.retarget(rot, root, progress=f"retarget {Path(a['bvh']).name}" if a["progress"] else False)
        results = [first]
        out.mkdir(parents=True, exist_ok=True)
        np.savez(out / "g1_motion.npz", motion=first.motion(), angles=first.angles, root_pos=first.root_pos)
        corpus = Path(a["bvh"]).stem + "_g1"
    report.mkdir(parents=True, exist_ok=True)

    adv = []
    arms = ("left_shoulder_roll_link", "left_elbow_link", "right_shoulder_roll_link", "right_elbow_link")
    if a["adversarial"] and all(f in rt.map.joints for f in arms):
        for seed in range(int(a["adversarial"])):
            ar, aroot = adversarial_motion(skeleton, int(a["adversarial_frames"]), seed, rt.axes.up, rt.axes.forward,
                                           joints=rt.map.joints)  # fmt: skip
            adv.append((ar, aroot, rt.retarget(ar, aroot)))

    C = rt.C
    n_render = max(1, int(a["render_frames"]))

    def render(rot_: Any, root_: Any, res: Any, name: str, title: str) -> str:
        # each clip picks its own frames: the adversarial clip is shorter than a long file
        picks = np.linspace(0, res.frames - 1, n_render).round().astype(int).tolist()
        src = np.einsum("ab,tjb->tja", C, skeleton.fk(rot_, root_)) * cfg.source_scale
        rob, rpar, rnames = g1_stick(rt.g1, res.angles, res.root_pos)
        render_side_by_side(report / name, src, list(skeleton.parents), rob, rpar, picks,
                            human_names=skeleton.names, robot_names=rnames, title=title)  # fmt: skip
        return name

    renders = [render(rot, root, first, "side_by_side.png", f"{corpus} clip 0")]
    if adv:
        renders.append(render(adv[0][0], adv[0][1], adv[0][2], "side_by_side_adversarial.png", "adversarial seed 0"))
    plot_checks(report / "checks.png", results, first.frame_names)
    if adv:
        plot_checks(report / "checks_adversarial.png", [r for *_, r in adv], first.frame_names)

    sim = sim_check(results, int(a["sim_clips"]), a["mjcf"])
    if a["mujoco_render"]:
        from proact.errors import RobotError
        from proact.robot.sim import render_strip

        picks = np.linspace(0, first.frames - 1, n_render).round().astype(int).tolist()
        try:
            render_strip(first.angles[picks], str(report / "mujoco_g1.png"), mjcf=a["mjcf"])
            renders.append("mujoco_g1.png")
        except RobotError as exc:
            log.warning("no MuJoCo render: %s", exc)
    limb = limb_check_of(results, cfg.limb_threshold_deg)
    verdict, why = report_verdict(rt, results, limb)
    res = {
        "corpus": corpus,
        "config": stamp,
        "verdict": verdict,
        "verdict_reasons": why,
        "joint_map": rt.map.name,
        "joint_map_joints": rt.map.joints,
        "hip_joints": list(rt.map.hip_joints),
        "unmapped_joints": rt.map.unmapped,
        "joint_map_notes": rt.map.notes,
        "axes": vars(rt.axes),
        "side_problems": rt.side_problems,
        "axes_problems": rt.axes_problems,
        "source_scale": cfg.source_scale,
        "limb_check": limb,
        "g1_model": str(rt.g1.source.name),
        "velocity_limits_rad_s": dict(zip(rt.g1.joint_names, np.round(rt.g1.vel_limit, 3).tolist(), strict=True)),
        "corpus_checks": aggregate(results),
        "adversarial_checks": aggregate([r for *_, r in adv]) if adv else None,
        "sim_checks": sim,
        "wall_seconds": time.perf_counter() - t0,
        "files": ["checks.png", *renders] + (["checks_adversarial.png"] if adv else []),
    }
    (report / "results.json").write_text(json.dumps(json_safe(res), indent=1))
    lines = [f"# Retargeting report: {corpus}", "", f"**Verdict: {verdict}**" + (f" ({'; '.join(why)})" if why else ""), "",
             f"Source {a['src'] or a['bvh']}, joint map `{rt.map.name}`, heading joints {list(rt.map.hip_joints)}, "
             f"pelvis {cfg.pelvis}, {cfg.iterations} QP solve(s)/frame, velocity limits "
             f"{'on' if cfg.velocity_limits else 'off'}, collision avoidance {'on' if cfg.collision_avoidance else 'off'}, "
             f"source_scale {cfg.source_scale:g}. Model {res['g1_model']}.", "",
             f"Axes: {rt.axes.describe()}."
             + (f" **{'; '.join(rt.axes_problems)}**" if rt.axes_problems else " The rest skeleton stands and faces +x."), "",
             f"Side check: {'; '.join(rt.side_problems) if rt.side_problems else 'every mapped left joint lies on the left'}.", "",
             "Joint map: " + ", ".join(f"{f} <- `{j}`" for f, j in rt.map.joints.items()) + ".", "",
             f"Unmapped joints: {', '.join(rt.map.unmapped) or 'none'}."
             + (f" Notes: {'; '.join(rt.map.notes)}." if rt.map.notes else ""), "",
             f"## Limb directions (human vs G1 bone, each in its pelvis frame; FAIL above p95 {limb['threshold_deg']:g} deg)", "",
             "| limb | p95 (deg) | mean | max | frames |", "|---|---|---|---|---|"]  # fmt: skip
    for k, v in limb["limbs"].items():
        lines.append(f"| {k} | {v['p95_deg']:.1f} | {v['mean_deg']:.1f} | {v['max_deg']:.1f} | {v['frames']} |")
    for k in limb["not_measured"]:
        lines.append(f"| {k} | not measured (not mapped) | | | |")
    lines += ["", f"Limb check: **{limb['verdict']}**" + (f" ({'; '.join(limb['failures'])})" if limb["failures"] else ""),
              "", "## Checks", "", "| check | corpus | adversarial |", "|---|---|---|"]  # fmt: skip
    cc, ac = res["corpus_checks"], res["adversarial_checks"] or {}

    def fmt_v(v: Any) -> str:
        return f"{v:.4g}" if isinstance(v, float) else str(v)

    for k in cc:
        lines.append(f"| {k} | {fmt_v(cc[k])} | {fmt_v(ac[k]) if k in ac else '-'} |")
    if sim:
        lines += ["", f"Simulated G1 (proact.robot.sim) playing {sim['clips']} retargeted clip(s):", "",
                  "| check | value |", "|---|---|"] + [f"| {k} | {v:.4g} |" if isinstance(v, float) else f"| {k} | {v} |"
                                                    for k, v in sim.items()]  # fmt: skip
    lines += ["", "Distances are between capsule proxies (negative = penetration). frames_per_s is "
              "total frames / total solve wall time on this machine (shared CPU); frames_per_s_cpu "
              "divides by process CPU time instead, what one free core delivers.", "",
              "![checks](checks.png)", "", "![side by side](side_by_side.png)", ""]  # fmt: skip
    if adv:
        lines += ["![adversarial](side_by_side_adversarial.png)", ""]
    if "mujoco_g1.png" in renders:
        lines += ["![MuJoCo render of the same frames](mujoco_g1.png)", ""]
    (report / "REPORT.md").write_text("\n".join(lines))
    print(f"{verdict}: retargeted {cc['clips']} clip(s), {cc['frames']} frames at {cc['frames_per_s']:.0f} frames/s; "
          f"worst limb p95 {limb['worst_p95_deg']:.1f} deg; report: {report / 'REPORT.md'}")  # fmt: skip
    return res


if __name__ == "__main__":
    from proact.cli import run_cli

    run_cli(main)
