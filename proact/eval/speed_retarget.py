"""Speed suite ``retarget``: human -> G1 retargeting frames per second.

    python -m proact.eval speed suite=retarget [corpus=data/synthdyad max_clips=24 workers=2]
    python -m proact.eval speed suite=retarget bvh=../shared/data/bvh   # real BVH files (a file or a folder)

For each configuration -- ``full`` (joint + velocity + acceleration limits + capsule
collision avoidance, the shipped default, ``mode=whole_clip``) and, in the same run,
``baseline`` (the same without collision avoidance); also ``causal`` (every bound in the
per-frame IK, as streaming) and ``no_limits`` (no velocity bound, no avoidance) -- every clip is retargeted ``repeats`` times after ``warmup`` and
its frames/s taken from the median; the table reports the median over clips, from
wall-clock and from process CPU time (on a shared machine the CPU-time figure is what a
free core delivers). ``workers`` processes (one per core) then retarget all clips
concurrently, which gives the throughput of the whole machine. Quality figures (IK
error, the joint check's range / velocity / acceleration violations and self-contact
frames, measured on the output by :func:`proact.robot.retarget.violations.count_joint_violations`
whatever the configuration's switches, minimum self-distance) come with each
configuration so a speed-up that breaks the checks shows. With ``bvh=`` (a file, a folder of ``*.bvh`` or a
comma list) the clips are real motion capture files instead, each resampled to 30 fps
with its own skeleton, joint map and axes detected; every row then also gives the
limb-direction check's worst p95 and the QP solves per frame (a machine-independent
count of the solver's work: 1 per frame, the first frame's ``first_frame_iterations``
and any relaxed solve). ``target_fps`` defaults to 500 on the corpus and to issue 13's
1,000 frames/s on real BVH files.
"""

from __future__ import annotations

import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from proact.cli import load_defaults
from proact.core.constants import FPS
from proact.data.bvh.parse import read_bvh
from proact.data.clips import SPLITS, load_clips, read_manifest
from proact.errors import ConfigError
from proact.eval.speed import limit_threads
from proact.motion.representation import MotionFormat
from proact.robot.retarget import RetargetConfig, Retargeter
from proact.robot.retarget.report import output_violations
from proact.robot.retarget.source import at_retarget_fps, auto_source_scale
from proact.robot.retarget.violations import VIOLATION_KEYS

DEFAULTS: dict[str, Any] = load_defaults("eval/speed_retarget")

CONFIGS: dict[str, dict[str, Any]] = {
    "full": {},
    "baseline": {"collision_avoidance": False},
    "no_limits": {"collision_avoidance": False, "velocity_limits": False},
    "causal": {"mode": "causal"},  # every bound in the per-frame IK, as streaming does
}

_W: dict[str, Any] = {}  # per-worker state


def _load(corpus: str, max_clips: int | None) -> tuple[Any, list[np.ndarray]]:
    root = Path(corpus)
    if not (root / "manifest.json").exists() and root.name == "synthdyad":
        from proact.training.data import prepare_corpus  # imports lightning

        prepare_corpus(root)  # the built-in corpus is generated on first use
    manifest = read_manifest(root)  # DataError naming the file when the corpus is missing
    fmt = MotionFormat.from_dict(manifest["motion_format"], root / "manifest.json")
    xs = [c.motion.astype(np.float64) for s in SPLITS if s in manifest["splits"] for c in load_clips(root, s)]
    return fmt, xs[: int(max_clips)] if max_clips else xs


def _worker_init(corpus: str, max_clips: int | None, overrides: dict[str, Any], mjcf: str | None) -> None:
    limit_threads(1)
    fmt, xs = _load(corpus, max_clips)
    _W.update(fmt=fmt, xs=xs, rt=Retargeter(fmt.skeleton, RetargetConfig(**overrides), mjcf=mjcf))
    _W["rt"].retarget_vectors(xs[0][:30], fmt)  # warm-up


def _worker_run(i: int) -> int:
    return _W["rt"].retarget_vectors(_W["xs"][i], _W["fmt"]).frames


def _bvh_paths(spec: Any) -> list[Path]:
    out: list[Path] = []
    for part in str(spec).split(","):
        p = Path(part.strip())
        out += sorted(p.glob("*.bvh")) if p.is_dir() else [p]
    missing = [str(p) for p in out if not p.is_file()]
    if missing or not out:
        raise ConfigError(f"bvh={spec!r}: no such BVH file(s) {missing or '(folder has no *.bvh)'}")
    return out


def _run_bvh(cfg: dict[str, Any], timer: Any, names: list[str]) -> list[dict[str, Any]]:
    """One row per configuration over the real files (median fps over files)."""
    clips = []
    for p in _bvh_paths(cfg["bvh"]):
        m = at_retarget_fps(read_bvh(p))
        scale = auto_source_scale(m.skeleton)
        clips.append((p.name, m.skeleton, m.local_rotmats(), m.root_positions(), scale))
    rows = []
    reps, warm = int(cfg["repeats"]), int(cfg["warmup"])
    for name in names:
        wall, cpu, results = [], [], []
        for fname, sk, rot, root, scale in clips:
            rt = Retargeter(sk, RetargetConfig(source_scale=scale, **CONFIGS[name]), mjcf=cfg["mjcf"])
            holder: dict[str, Any] = {}

            def once(rt: Any = rt, rot: Any = rot, root: Any = root, holder: dict[str, Any] = holder) -> None:
                holder["r"] = rt.retarget(rot, root)

            m_ = timer.median_time(once, repeats=reps, warmup=warm, label=f"{name} {fname}")
            wall.append(len(rot) / m_["median_s"])
            cpu.append(len(rot) / m_["median_cpu_s"] if m_["median_cpu_s"] > 0 else float("inf"))
            results.append(holder["r"])
        rows.append({
            "config": name, "collision_avoidance": RetargetConfig(**CONFIGS[name]).collision_avoidance,
            "velocity_limits": RetargetConfig(**CONFIGS[name]).velocity_limits, "clips": len(clips),
            "files": [c[0] for c in clips], "median_fps_wall": float(np.median(wall)),
            "median_fps_cpu": float(np.median(cpu)), "min_fps_cpu": float(np.min(cpu)),
            "ik_error_mean_mm": float(np.concatenate([r.ik_error for r in results]).mean() * 1000),
            **output_violations(results),
            "min_self_distance_mm": float(min(r.min_self_distance.min() for r in results) * 1000),
            "collision_repairs": sum(r.collision_repairs for r in results),
            "qp_solves_per_frame": sum(r.qp_solves for r in results) / sum(r.frames for r in results),
            "worst_limb_p95_deg": float(max(r.limb_check()["worst_p95_deg"] for r in results)),
        })  # fmt: skip
    return rows


def _check_names(names: list[str]) -> None:
    unknown = [n for n in names if n not in CONFIGS]
    if unknown:
        raise ConfigError(f"unknown retarget configs {unknown}; have {sorted(CONFIGS)}")


def _bvh_result(cfg: dict[str, Any], timer: Any, names: list[str]) -> dict[str, Any]:
    """The suite on the user's BVH files: rows, columns and the single-core target."""
    rows: list[dict[str, Any]] = _run_bvh(cfg, timer, names)
    by = {r["config"]: r for r in rows}
    target = float(cfg["target_fps"] or 1000.0)
    summary: dict[str, Any] = {"target_fps": target}
    if "full" in by:
        summary |= {"full_median_fps_cpu": by["full"]["median_fps_cpu"], "full_min_fps_cpu": by["full"]["min_fps_cpu"],
                    "meets_target_single_core_cpu": by["full"]["median_fps_cpu"] >= target}  # fmt: skip
    return {"rows": rows, "columns": ["config", "collision_avoidance", "velocity_limits", "clips", "median_fps_wall",
                                      "median_fps_cpu", "min_fps_cpu", "ik_error_mean_mm", *VIOLATION_KEYS,
                                      "min_self_distance_mm", "qp_solves_per_frame",
                                      "worst_limb_p95_deg"],
            "summary": summary, "corpus": str(cfg["bvh"])}  # fmt: skip


def _throughput(cfg: dict[str, Any], name: str, n_clips: int) -> float | None:
    """Frames/s of the whole corpus over ``workers`` forked processes (None for one worker)."""
    workers = int(cfg["workers"])
    if workers <= 1:
        return None
    with ProcessPoolExecutor(
        workers, mp_context=get_context("fork"), initializer=_worker_init,
        initargs=(cfg["corpus"], cfg["max_clips"], CONFIGS[name], cfg["mjcf"]),
    ) as pool:  # fmt: skip
        list(pool.map(_worker_run, range(min(workers, n_clips))))  # all workers up
        t0 = time.perf_counter()
        frames = sum(pool.map(_worker_run, range(n_clips)))
        return frames / (time.perf_counter() - t0)


def _corpus_row(cfg: dict[str, Any], timer: Any, name: str, fmt: Any, xs: list[np.ndarray]) -> dict[str, Any]:
    rt = Retargeter(fmt.skeleton, RetargetConfig(**CONFIGS[name]), mjcf=cfg["mjcf"])
    reps, warm = int(cfg["repeats"]), int(cfg["warmup"])
    wall, cpu, results = [], [], []
    for k, x in enumerate(xs):
        holder: dict[str, Any] = {}

        def once(x: np.ndarray = x, holder: dict[str, Any] = holder, rt: Any = rt) -> None:
            holder["r"] = rt.retarget_vectors(x, fmt)

        m = timer.median_time(once, repeats=reps, warmup=warm, label=f"{name} clip {k}")
        wall.append(len(x) / m["median_s"])
        cpu.append(len(x) / m["median_cpu_s"] if m["median_cpu_s"] > 0 else float("inf"))
        results.append(holder["r"])
    err = np.concatenate([r.ik_error for r in results])
    return {
        "config": name,
        "collision_avoidance": RetargetConfig(**CONFIGS[name]).collision_avoidance,
        "velocity_limits": RetargetConfig(**CONFIGS[name]).velocity_limits,
        "clips": len(xs),
        "median_fps_wall": float(np.median(wall)),
        "median_fps_cpu": float(np.median(cpu)),
        f"throughput_fps_{int(cfg['workers'])}proc": _throughput(cfg, name, len(xs)),
        "ik_error_mean_mm": float(err.mean() * 1000),
        **output_violations(results),
        "min_self_distance_mm": float(min(r.min_self_distance.min() for r in results) * 1000),
        "collision_repairs": sum(r.collision_repairs for r in results),
    }  # fmt: skip


def _corpus_summary(cfg: dict[str, Any], rows: list[dict[str, Any]], clip_frames: int) -> dict[str, Any]:
    by = {r["config"]: r for r in rows}
    target = float(cfg["target_fps"] or 500.0)
    summary: dict[str, Any] = {"target_fps": target, "clip_frames": clip_frames}
    if "full" in by:
        f = by["full"]
        tp = f[f"throughput_fps_{int(cfg['workers'])}proc"]
        summary |= {
            "full_median_fps_wall": f["median_fps_wall"],
            "full_median_fps_cpu": f["median_fps_cpu"],
            "full_throughput_fps_all_cores": tp,
            "x_realtime_single_core_cpu": f["median_fps_cpu"] / FPS,
            "meets_target_single_core_cpu": f["median_fps_cpu"] >= target,
            "meets_target_all_cores_wall": tp is not None and tp >= target,
        }
        if "baseline" in by:
            summary["full_over_baseline_cpu"] = f["median_fps_cpu"] / by["baseline"]["median_fps_cpu"]
    return summary


def run(cfg: dict[str, Any], timer: Any) -> dict[str, Any]:
    names = [cfg["configs"]] if isinstance(cfg["configs"], str) else list(cfg["configs"])
    if cfg.get("bvh"):
        _check_names(names)
        return _bvh_result(cfg, timer, names)
    fmt, xs = _load(cfg["corpus"], cfg["max_clips"])
    _check_names(names)
    rows = [_corpus_row(cfg, timer, name, fmt, xs) for name in names]
    return {
        "rows": rows,
        "columns": ["config", "collision_avoidance", "velocity_limits", "clips", "median_fps_wall",
                    "median_fps_cpu", f"throughput_fps_{int(cfg['workers'])}proc", "ik_error_mean_mm",
                    *VIOLATION_KEYS, "min_self_distance_mm", "collision_repairs"],
        "summary": _corpus_summary(cfg, rows, int(len(xs[0]))),
        "corpus": str(cfg["corpus"]),
    }  # fmt: skip
