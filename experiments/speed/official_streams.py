"""The two streaming paths on the same trained weights and the same audio (issue 28, item 3):
the release's server loop (:class:`~proact.motion.official.sampler.ReleaseServerStream`) and
proact's overlap-and-cache :class:`~proact.motion.streaming.StreamingGenerator`, both driving
one :class:`~proact.motion.official.OfficialFlowNet` trained briefly by ``proact.train
model=official`` (see README.md for the command).

    PYTHONPATH=. python experiments/speed/official_streams.py model=RUN/model.pt data=CORPUS [out=FILE.json]

The test split's clips are joined into one pair of feature streams (agent, user) and streamed
by each path with 50 Euler steps; each output is denormalised with the checkpoint's
statistics. Measured, per path:

* per-frame difference to the release's default (4 s windows, seed 0): d_t = RMS over the
  motion values of (m_t - m'_t) / std (the corpus std, so 1 = one standard deviation), its
  median and p95 over frames; beside it the same path with another noise seed, the
  difference that sampling noise alone makes;
* seams: :func:`~proact.motion.streaming.seam_metric` on FK joint positions with the path's
  chunk length (jump of the velocity at chunk boundaries over the within-chunk p99);
* mean joint speed (ground truth beside it) so a frozen path shows;
* latency: each window's process CPU time (one torch thread) and the audio-to-motion latency of
  its first frame = new frames / 30 fps (the window's audio must have arrived) + that time.
"""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np
import torch

from proact.core.constants import FPS

RELEASE_WINDOW = 150
STEPS = 50


def _joined(data: str, split: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    from proact.data.clips import ClipDataset

    ds = ClipDataset(data, split)
    return (
        np.concatenate(ds.audio_agent).astype(np.float32),
        np.concatenate(ds.audio_user).astype(np.float32),
        np.concatenate(ds.motion).astype(np.float32),
    )


def release_path(net, stats, agent: np.ndarray, user: np.ndarray, new: int, seed: int) -> dict[str, Any]:
    """The server loop: ``new`` new frames per 150-frame window, the cached trajectory as prior."""
    from proact.motion.official import OfficialGestureNet
    from proact.motion.official.sampler import ReleaseServerStream

    audio = (np.concatenate([agent, user], -1) - stats.audio_mean) / stats.audio_std
    audio_t = torch.from_numpy(audio.astype(np.float32))[None]

    def velocity_for(window_audio):
        state = torch.full((1, window_audio.shape[1]), net.state, dtype=torch.long)
        return lambda x, s, keep: OfficialGestureNet.forward(net, x, s, window_audio, state)

    st = ReleaseServerStream(velocity_for, RELEASE_WINDOW, net.cfg.motion_dim, steps=STEPS, seed=seed)
    out, ms = [], []
    with torch.inference_mode():
        for i in range(audio_t.shape[1] // new):
            t = time.process_time()
            out.append(st.step(audio_t[:, i * new : (i + 1) * new]).numpy())
            ms.append((time.process_time() - t) * 1e3)
    motion = np.concatenate(out) * stats.motion_std + stats.motion_mean
    return {"motion": motion, "window_ms": ms, "new": new}


def proact_path(
    net, fmt, stats, agent: np.ndarray, user: np.ndarray, window: int, overlap: int, seed: int
) -> dict[str, Any]:
    """proact's StreamingGenerator: ``window`` frames, ``overlap`` cached (clamped clean)."""
    from proact.motion.streaming import StreamingGenerator

    gen = StreamingGenerator(net, fmt, stats, window=window, overlap=overlap, steps=STEPS, seed=seed)
    new, out, ms = window - overlap, [], []
    for i in range(agent.shape[0] // new):
        t = time.process_time()
        out.append(gen.step(agent[i * new : (i + 1) * new], user[i * new : (i + 1) * new]))
        ms.append((time.process_time() - t) * 1e3)
    return {"motion": np.concatenate(out), "window_ms": ms, "new": new}


def frame_difference(a: np.ndarray, b: np.ndarray, std: np.ndarray) -> dict[str, float]:
    """d_t = sqrt(mean_d ((a_td - b_td) / std_d)^2) over the common frames: median, p95, mean."""
    n = min(len(a), len(b))
    d = np.sqrt((((a[:n] - b[:n]) / std) ** 2).mean(axis=1))
    return {
        "frames": int(n),
        "median": float(np.median(d)),
        "p95": float(np.percentile(d, 95)),
        "mean": float(d.mean()),
    }


def describe(run: dict[str, Any], fmt, gt_speed: float) -> dict[str, Any]:
    """Seams, mean joint speed and latency of one path's output."""
    from proact.motion.streaming import seam_metric

    pos = fmt.positions(run["motion"])
    seams = seam_metric(pos, chunk=run["new"])
    speed = float(np.linalg.norm(np.diff(pos, axis=0), axis=-1).mean() * FPS)
    ms = np.asarray(run["window_ms"][1:] or run["window_ms"])  # the first window warms caches
    return {
        "new_frames": run["new"],
        "frames": int(len(run["motion"])),
        "seams": {
            k: seams[k]
            for k in (
                "boundaries",
                "ratio_median",
                "ratio_max",
                "frac_above_p99",
                "boundary_median",
                "within_median",
                "within_p99",
            )
        },
        "mean_joint_speed": speed,
        "speed_vs_gt": speed / gt_speed,
        "window_cpu_ms_median": float(np.median(ms)),
        "cpu_ms_per_s": float(np.median(ms) * FPS / run["new"]),
        "latency_s": float(run["new"] / FPS + np.median(ms) / 1e3),
    }


PATHS = {  # name -> (kind, new frames or (window, overlap), seed)
    "release_4s": ("release", 120, 0),
    "release_4s_seed1": ("release", 120, 1),
    "release_2s": ("release", 60, 0),
    "proact_60_30": ("proact", (60, 30), 0),
    "proact_60_30_seed1": ("proact", (60, 30), 1),
    "proact_150_30": ("proact", (150, 30), 0),
}


def main(model: str, data: str, out: str | None = None, split: str = "test") -> dict[str, Any]:
    from official_vs_release import (  # this folder's speed script (sys.path[0] when run as a script)
        machine,
        report,
    )

    from proact.motion.formats import get_motion_format
    from proact.motion.streaming import StreamStats
    from proact.training.checkpoint import load_model

    torch.set_num_threads(1)
    m = load_model(model, expect_stage="backbone")
    net, stats = m.net.eval(), StreamStats.from_any(m.stats)
    fmt = get_motion_format(m.motion_format, model)
    agent, user, gt = _joined(data, split)
    runs: dict[str, dict[str, Any]] = {}
    for name, (kind, arg, seed) in PATHS.items():
        if kind == "release":
            runs[name] = release_path(net, stats, agent, user, int(arg), seed)  # type: ignore[call-overload]
        else:
            window, overlap = arg  # type: ignore[misc]
            runs[name] = proact_path(net, fmt, stats, agent, user, window, overlap, seed)
    gt_pos = fmt.positions(gt)
    gt_speed = float(np.linalg.norm(np.diff(gt_pos, axis=0), axis=-1).mean() * FPS)
    ref = runs["release_4s"]["motion"]
    result: dict[str, Any] = {
        "model": model,
        "data": data,
        "split": split,
        "audio_frames": int(agent.shape[0]),
        "steps": STEPS,
        "machine": machine(),
        "gt_mean_joint_speed": gt_speed,
        "paths": {},
    }
    for name, run in runs.items():
        row = describe(run, fmt, gt_speed)
        if name != "release_4s":
            row["vs_release_4s"] = frame_difference(run["motion"], ref, stats.motion_std)
        result["paths"][name] = row
    result["proact_60_30_vs_its_seed1"] = frame_difference(
        runs["proact_60_30"]["motion"], runs["proact_60_30_seed1"]["motion"], stats.motion_std
    )
    return report(result, summary(result), out)


def summary(r: dict[str, Any]) -> str:
    lines = [
        "| path | new frames | per-frame diff to release 4 s (median / p95, std units) | seam ratio median / max "
        "| mean joint speed / GT | window CPU ms | latency s |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, p in r["paths"].items():
        d = p.get("vs_release_4s")
        diff = f"{d['median']:.3f} / {d['p95']:.3f}" if d else "(reference)"
        s = p["seams"]
        lines.append(
            f"| {name} | {p['new_frames']} | {diff} | {s['ratio_median']:.2f} / {s['ratio_max']:.2f} | "
            f"{p['speed_vs_gt']:.2f} | {p['window_cpu_ms_median']:.0f} | {p['latency_s']:.2f} |"
        )
    f = r["proact_60_30_vs_its_seed1"]
    lines.append(f"\nproact 60/30 seed 0 vs seed 1: {f['median']:.3f} / {f['p95']:.3f}")
    return "\n".join(lines)


if __name__ == "__main__":
    kv = dict(a.split("=", 1) for a in sys.argv[1:])
    main(kv["model"], kv["data"], kv.get("out"), kv.get("split", "test"))
