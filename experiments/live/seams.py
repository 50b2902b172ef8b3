"""Seams at 0.5 s vs 1 s chunks: the same trained backbone streamed with 15 and 30 new frames.

    .venv/bin/python experiments/live/seams.py out=experiments/live/runs/seams [n_clips=48] [clips=8]

Builds a causal-feature synthdyad corpus (``data_prep/prepare_synthetic.py``), trains the
``small`` backbone on it with the default CPU recipe (``python -m proact.train``), then streams
the test clips through the StreamingGenerator with overlap 30 and 30 or 15 new frames per
chunk and measures the seams with :func:`proact.motion.streaming.seam_metric` (what
``python -m proact.eval seams`` reports): boundary jump max / within-chunk p99 per clip.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from proact.cli import parse_overrides, run_cli  # noqa: E402

DEFAULTS = {
    "out": "experiments/live/runs/seams",
    "n_clips": 48,
    "clips": 8,
    "steps": 50,
    "seed": 0,
    "train": 1,
    "max_steps": 0,
}


def main(argv: list[str] | None = None) -> int:
    cfg = parse_overrides(sys.argv[1:] if argv is None else argv, DEFAULTS)
    out = Path(cfg["out"]).resolve()
    data, run = out / "data", out / "train_backbone"
    if cfg["train"]:
        subprocess.run(
            [
                sys.executable,
                "data_prep/prepare_synthetic.py",
                f"out={data}",
                f"n_clips={cfg['n_clips']}",
                "text=0",
                "progress=0",
                f"seed={cfg['seed']}",
            ],
            cwd=REPO,
            check=True,
        )
        extra = [f"trainer.max_steps={cfg['max_steps']}"] if cfg["max_steps"] else []
        subprocess.run(
            [
                sys.executable,
                "-m",
                "proact.train",
                f"paths.data_dir={data}",
                f"hydra.run.dir={run}",
                "callbacks.render_samples=null",
                *extra,
            ],
            cwd=REPO,
            check=True,
        )
    from proact.eval.seams import seams_on_corpus
    from proact.inference import load_generator

    res = {"config": cfg, "model": str(run)}  # model.pt, or checkpoints/last.ckpt of a stopped run
    for new in (30, 15):
        gen = load_generator(run, window=30 + new, overlap=30, steps=int(cfg["steps"]))
        r = seams_on_corpus(gen, data / "synthdyad", "test", int(cfg["clips"]))
        res[f"chunk_{new}"] = {
            k: r[k] for k in ("ratio_max", "ratio_median", "frac_above_p99", "ok_fraction", "clips")
        }
        res[f"chunk_{new}"]["features"] = gen.features
    (out / "results.json").write_text(json.dumps(res, indent=1))
    print(json.dumps({k: v for k, v in res.items() if k.startswith("chunk")}, indent=1))
    return 0


if __name__ == "__main__":
    run_cli(main)
