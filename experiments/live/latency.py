"""End-to-end audio -> motion latency of the runtime, measured from its stamps.

    .venv/bin/python experiments/live/latency.py chunk_frames=30 seconds=60 clock=wall out=experiments/live/runs/c30

Runs :class:`proact.runtime.loop.DualSystemRuntime` on a synthesised session with a
``small``-preset DiT in the G1 format (50 Euler steps, causal features, the measured
generation budget) and writes ``results.json``: the runtime summary (latency median/p95 from
the stamps, late chunks, dropped frames, T_gen), the chunk log and the machine's load.

The network is untrained (``ckpt=`` takes a trained one): latency depends on the compute
of the preset and the schedule, not on the weights, and no small-preset G1 model is
trained in this checkout.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402

from proact.audio.layout import feature_config  # noqa: E402
from proact.cli import parse_overrides, run_cli  # noqa: E402
from proact.core.constants import DEFAULT_CHUNK_FRAMES, DEFAULT_OVERLAP  # noqa: E402

DEFAULTS = {
    "chunk_frames": DEFAULT_CHUNK_FRAMES,
    "overlap": DEFAULT_OVERLAP,
    "seconds": 60.0,
    "clock": "wall",
    "steps": 50,
    "preset": "small",
    "ckpt": None,
    "out": "experiments/live/runs/latency",
    "seed": 1,
    "budget_s": None,
    "tempogram": "causal",
    "compile": False,
}


def export_untrained(path: Path, preset: str, tempogram: str) -> Path:
    """A ``preset`` DiT in the G1 format with standing-pose stats, as model.pt."""
    import torch

    from proact.core.export import make_export, save_export
    from proact.robot.g1 import G1MotionFormat, load_g1
    from proact.training.nets import build_dit

    torch.manual_seed(0)
    net = build_dit(preset, motion_dim=29)
    stand = load_g1(floating=False, proxies=False, meshes=False).standing_pose()
    mean = np.concatenate([stand, [0.0, 0.0, 0.79], np.zeros(3)]).astype(np.float32)
    stats = {
        "motion_mean": mean,
        "motion_std": np.full(29, 0.01, np.float32),
        "audio_mean": np.zeros(362, np.float32),
        "audio_std": np.ones(362, np.float32),
    }
    cfg = {
        "stage": "backbone",
        "preset": preset,
        "features": feature_config(tempogram),
        "net": {
            "_target_": "proact.training.nets.build_dit",
            "preset": preset,
            "motion_dim": 29,
            "audio_dim": 362,
            "overrides": {},
        },
    }
    return save_export(path, make_export(net.state_dict(), cfg, G1MotionFormat().to_dict(), stats))


def main(argv: list[str] | None = None) -> int:
    cfg = parse_overrides(sys.argv[1:] if argv is None else argv, DEFAULTS)
    from proact.inference import load_generator
    from proact.runtime.loop import DualSystemRuntime, RuntimeConfig
    from proact.runtime.session import synthesize_session
    from proact.runtime.sinks import RecorderSink

    out = Path(cfg["out"])
    out.mkdir(parents=True, exist_ok=True)
    ckpt = cfg["ckpt"] or export_untrained(out / "model.pt", str(cfg["preset"]), str(cfg["tempogram"]))
    n, lap = int(cfg["chunk_frames"]), int(cfg["overlap"])
    gen = load_generator(
        ckpt, steps=int(cfg["steps"]), window=lap + n, overlap=lap, compile=bool(cfg["compile"])
    )
    sess = synthesize_session(float(cfg["seconds"]), seed=int(cfg["seed"]))
    rcfg = RuntimeConfig(
        clock=str(cfg["clock"]),
        chunk_frames=n,
        tempogram=str(cfg["tempogram"]),
        budget_s=float(cfg["budget_s"]) if cfg["budget_s"] else None,
    )
    load0 = os.getloadavg()
    t0 = time.time()
    rep = DualSystemRuntime(gen, sess, motion_sinks=[RecorderSink()], cfg=rcfg).run()
    res = {
        "config": cfg,
        "runtime": rep.summary(),
        "chunk_log": rep.chunk_log,
        "machine": {
            "cpus": os.cpu_count(),
            "loadavg_before": load0,
            "loadavg_after": os.getloadavg(),
            "wall_s": time.time() - t0,
        },
    }
    (out / "results.json").write_text(json.dumps(res, indent=1))
    s = rep.summary()
    print(
        json.dumps(
            {
                k: s[k]
                for k in (
                    "clock",
                    "chunk_frames",
                    "chunks",
                    "late_chunks",
                    "dropped_frames",
                    "latency_median_s",
                    "latency_p95_s",
                    "latency_frames",
                    "budget_s",
                    "gen_ms_median",
                    "gen_ms_p95",
                )
            }
            | {k: v for k, v in s["budget"].items() if k != "raises"}
            | {"load": res["machine"]},
            indent=1,
        )
    )
    return 0


if __name__ == "__main__":
    run_cli(main)
