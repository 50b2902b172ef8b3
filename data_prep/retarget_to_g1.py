"""Retarget a human clip corpus (or a BVH file) to the Unitree G1-23, with a report.

    python data_prep/retarget_to_g1.py src=data/synthdyad out=data/synthdyad_g1
    python data_prep/retarget_to_g1.py src=data/seg out=data/seg_g1 joint_map=seg51
    python data_prep/retarget_to_g1.py bvh=clip.bvh out=outputs/clip_g1 source_scale=0.01
    python data_prep/retarget_to_g1.py bvh=clip.bvh out=o joint_map=map.json map.left_palm=LeftWrist
    python data_prep/retarget_to_g1.py bvh=clip.bvh out=o legs=false hip_joints=[\"LeftArm\",\"RightArm\"]
    python data_prep/retarget_to_g1.py bvh=clip.bvh out=o format=csv,official_bvh   # + the authors' formats
    python data_prep/retarget_to_g1.py --help                                      # every option, its default

Joint map: ``joint_map=auto`` (detected from the names, see proact.robot.joint_maps), a
preset name, a JSON/YAML map file, or inline JSON; ``map.<robot_frame>=<joint>`` sets one
field (``map.<robot_frame>=-`` drops it), ``legs=false`` drops every leg frame (an
upper-body-only map), ``hip_joints=["L","R"]`` names the heading joints. Axes:
``source_up``/``source_forward`` (default: detected from the rest pose).

Clip corpora come out in the shared clip layout (``G1MotionFormat``, D = 29; 35 with robot=g1_29dof) with audio,
captions and splits copied, so they train with ``python -m proact.train
data=<corpus>_g1``. The report (``<out>/report/`` unless ``report=``) holds results.json,
REPORT.md, a plot of per-frame IK error and self-distance, a side-by-side stick-figure
render of source and G1 at 5 frames, the limb-direction check (p95 angle per limb
between human and robot bone, FAIL above ``limb_threshold_deg``), the side check
(mapped left joints on the source's left), the detected axes, the joint map and its
unmapped joints, and the same checks on adversarial poses (hands crossing the body
midline), what resampling to 30 fps did (a clip shorter than two output frames keeps
each pose as one frame), and the joint check of the output (range, velocity, acceleration
and self-contact counts measured on the angles written, whatever the solver switches:
:mod:`proact.robot.retarget.violations`, ``configs/robot/joint_check.yaml``). The report's
verdict is PASS only when every check passes. ``format=csv|official_bvh|all`` also writes
the authors' joint CSV and G1-hierarchy BVH beside ``g1_motion.npz``
(:mod:`proact.robot.retarget.export`). ``--help`` lists every option with its default. Bad
input prints one ``error:`` line and exits 2. Idempotent: an output whose manifest records the same configuration is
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

import numpy as np  # noqa: E402

from proact.cli import parse_command, run_cli  # noqa: E402
from proact.data.bvh.parse import read_bvh  # noqa: E402
from proact.errors import ConfigError, RobotError  # noqa: E402
from proact.motion.representation import MotionFormat  # noqa: E402
from proact.robot.joint_maps import LEG_FRAMES, MAP_FIELDS, parse_map_arg  # noqa: E402
from proact.robot.retarget import RetargetConfig, Retargeter, json_safe, retarget_corpus  # noqa: E402
from proact.robot.retarget.export import hierarchy_path, parse_formats, write_outputs  # noqa: E402
from proact.robot.retarget.report import (  # noqa: E402
    RetargetRun,
    adversarial_runs,
    aggregate,
    limb_check_of,
    plot_checks,
    render_pair,
    report_markdown,
    report_verdict,
    sim_check,
)
from proact.robot.retarget.source import auto_source_scale, retarget_source  # noqa: E402
from proact.robot.sim import render_strip  # noqa: E402

log = logging.getLogger("retarget_to_g1")

CFG_KEYS = ("pelvis", "source_up", "source_forward", "iterations", "mode", "collision_avoidance", "velocity_limits",
            "vel_fraction", "acc_limit", "vel_margin", "range_margin", "min_distance", "detection_distance",
            "max_penetration", "limb_metric", "limb_metric_eps", "filter_cutoff_hz", "limb_threshold_deg",
            "robot")  # fmt: skip
_DROP = ("-", "drop")


def build_config(a: dict[str, Any]) -> Any:
    """RetargetConfig from the parsed options (joint map fields, axes, checks)."""
    overrides: dict[str, str | None] = {}
    if not a["legs"]:
        overrides |= {f: None for f in LEG_FRAMES}
    unknown = sorted(set(a["map"]) - set(MAP_FIELDS))
    if unknown:
        raise ConfigError(
            f"unknown map field(s) {', '.join(unknown)}; the G1 frames are {', '.join(MAP_FIELDS)}"
        )
    for f in MAP_FIELDS:
        v = a["map"].get(f)
        if v is not None:
            overrides[f] = None if str(v) in _DROP else str(v)
    hips = a["hip_joints"]
    if hips is not None and (not isinstance(hips, list) or len(hips) != 2):
        raise ConfigError(f'hip_joints must be a JSON list ["Left", "Right"], got {hips!r}')
    return RetargetConfig(joint_map=parse_map_arg(a["joint_map"]), hip_joints=tuple(hips) if hips else None,
                          map_overrides=overrides, **{k: a[k] for k in CFG_KEYS})  # fmt: skip


def retarget_clip_corpus(a: dict[str, Any], cfg: RetargetConfig, out: Path) -> RetargetRun:
    """src=<corpus>: every clip retargeted into ``out`` (the shared clip layout)."""
    cfg.source_scale = 1.0 if a["source_scale"] == "auto" else float(a["source_scale"])
    manifest, pairs = retarget_corpus(
        a["src"], out, cfg, max_clips=a["max_clips"], mjcf=a["mjcf"], progress=a["progress"]
    )
    fmt = MotionFormat.from_dict(json.loads((Path(a["src"]) / "manifest.json").read_text())["motion_format"])
    first_clip, first = pairs[0]
    rot, root = fmt.decode_rotmats(first_clip.motion.astype(np.float64))
    rt = Retargeter(fmt.skeleton, cfg, mjcf=a["mjcf"])
    return RetargetRun(rt, rot, root, first, [r for _, r in pairs], manifest["corpus"])


def retarget_bvh_file(a: dict[str, Any], cfg: RetargetConfig, out: Path) -> RetargetRun:
    """bvh=<file>: the file resampled to 30 fps, retargeted into ``out/g1_motion.npz``."""
    motion, resampling = retarget_source(read_bvh(a["bvh"]))
    log.info("resampling: %s", resampling["text"])
    skeleton = motion.skeleton
    rot, root = motion.local_rotmats(), motion.root_positions()
    if a["source_scale"] == "auto":
        cfg.source_scale = auto_source_scale(skeleton)
        log.info("BVH units: source_scale=%s (from the rest skeleton's extent)", cfg.source_scale)
    else:
        cfg.source_scale = float(a["source_scale"])
    rt = Retargeter(skeleton, cfg, mjcf=a["mjcf"])
    first = rt.retarget(rot, root, progress=f"retarget {Path(a['bvh']).name}" if a["progress"] else False)
    outputs = write_outputs(out, parse_formats(a["format"]), first.angles, first.root_pos,
                                          first.motion(), first.root_quat, a["hierarchy"])  # fmt: skip
    return RetargetRun(rt, rot, root, first, [first], Path(a["bvh"]).stem + "_g1", resampling, outputs)


def write_figures(a: dict[str, Any], report: Path, src: RetargetRun, adv: list[Any]) -> list[str]:
    """Side-by-side renders, check plots and (``mujoco_render``) a MuJoCo strip; the render file names."""
    rt, first, n_render = src.rt, src.first, max(1, int(a["render_frames"]))
    renders = [
        render_pair(
            report / "side_by_side.png", rt, src.rot, src.root, first, n_render, f"{src.corpus} clip 0"
        )
    ]
    if adv:
        renders.append(
            render_pair(report / "side_by_side_adversarial.png", rt, *adv[0], n_render, "adversarial seed 0")
        )
    plot_checks(report / "checks.png", src.results, first.frame_names)
    if adv:
        plot_checks(report / "checks_adversarial.png", [r for *_, r in adv], first.frame_names)
    if a["mujoco_render"]:
        picks = np.linspace(0, first.frames - 1, n_render).round().astype(int).tolist()
        try:
            render_strip(
                first.angles[picks], str(report / "mujoco_g1.png"), mjcf=a["mjcf"], robot=str(a["robot"])
            )
            renders.append("mujoco_g1.png")
        except RobotError as exc:
            log.warning("no MuJoCo render: %s", exc)
    return renders


def results_of(
    src: RetargetRun, adv: list[Any], sim: dict[str, Any] | None, stamp: dict[str, Any]
) -> dict[str, Any]:
    """results.json of one run, without wall_seconds and files."""
    rt, cfg = src.rt, src.rt.cfg
    limb = limb_check_of(src.results, cfg.limb_threshold_deg)
    verdict, why = report_verdict(rt, src.results, limb)
    return {
        "corpus": src.corpus, "config": stamp, "verdict": verdict, "verdict_reasons": why,
        "joint_map": rt.map.name, "joint_map_joints": rt.map.joints, "hip_joints": list(rt.map.hip_joints),
        "unmapped_joints": rt.map.unmapped, "joint_map_notes": rt.map.notes, "axes": vars(rt.axes),
        "side_problems": rt.side_problems, "axes_problems": rt.axes_problems, "source_scale": cfg.source_scale,
        "limb_check": limb, "g1_model": str(rt.g1.source.name),
        "velocity_limits_rad_s": dict(zip(rt.g1.joint_names, np.round(rt.g1.vel_limit, 3).tolist(), strict=True)),
        "joint_check_thresholds": vars(rt.joint_check), "resampling": src.resampling, "outputs": src.outputs,
        "corpus_checks": aggregate(src.results),
        "adversarial_checks": aggregate([r for *_, r in adv]) if adv else None,
        "sim_checks": sim,
    }  # fmt: skip


def main(argv: list[str] | None = None) -> dict[str, Any]:
    a = parse_command(sys.argv[1:] if argv is None else argv, "data_prep/retarget_to_g1")
    if bool(a["src"]) == bool(a["bvh"]):
        raise ConfigError("give exactly one of src=<clip corpus> or bvh=<file.bvh>")
    if not a["out"]:
        raise ConfigError("out=<folder> is required")
    out = Path(a["out"])
    report = Path(a["report"]) if a["report"] else out / "report"
    cfg = build_config(a)
    formats = parse_formats(a["format"])
    if a["src"] and formats != ["npz"]:
        raise ConfigError(
            "format=csv|official_bvh is for bvh= input (a clip corpus is written in the clip layout)"
        )
    if "official_bvh" in formats:
        hierarchy_path(a["hierarchy"])  # before minutes of retargeting, not after
    stamp = json_safe({k: v for k, v in a.items() if k not in ("force", "progress", "report")})
    done = out / "manifest.json" if a["src"] else out / "g1_motion.npz"
    if done.exists() and (report / "results.json").exists() and not a["force"]:
        prev = json.loads((report / "results.json").read_text())
        if prev.get("config") == stamp:
            print(f"{out} is up to date (force=true redoes it); report: {report / 'REPORT.md'}")
            return prev
    t0 = time.perf_counter()
    src = (retarget_clip_corpus if a["src"] else retarget_bvh_file)(a, cfg, out)
    report.mkdir(parents=True, exist_ok=True)
    adv = adversarial_runs(src.rt, src.rt.skeleton, a["adversarial"], a["adversarial_frames"])
    renders = write_figures(a, report, src, adv)
    res = results_of(src, adv, sim_check(src.results, int(a["sim_clips"]), a["mjcf"]), stamp)
    res["wall_seconds"] = time.perf_counter() - t0
    res["files"] = ["checks.png", *renders] + (["checks_adversarial.png"] if adv else [])
    (report / "results.json").write_text(json.dumps(json_safe(res), indent=1))
    (report / "REPORT.md").write_text(report_markdown(res, src.rt, a["src"] or a["bvh"], renders))
    cc, limb = res["corpus_checks"], res["limb_check"]
    print(f"{res['verdict']}: retargeted {cc['clips']} clip(s), {cc['frames']} frames at {cc['frames_per_s']:.0f} frames/s; "
          f"worst limb p95 {limb['worst_p95_deg']:.1f} deg; report: {report / 'REPORT.md'}")  # fmt: skip
    return res


if __name__ == "__main__":
    run_cli(main)
