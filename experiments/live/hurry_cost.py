"""What a hurried chunk costs (issue 26): every chunk of the test split generated with all
``steps`` Euler steps, then with the jump to t = 1 taken at step k for several k (what the
live loop does to a chunk that would miss its deadline, ``proact.motion.anytime``).

Per k, over the corpus' test clips (same noise seed as the full solve): the RMS difference
of the joint positions from the full solve's, relative to the full solve's own RMS motion
about its clip mean; the speed correlation with the ground truth (``proact.eval.metrics``)
beside the full solve's; and the jitter (mean |second frame difference| of the joint
positions) over the full solve's. Writes ``results.json`` and ``summary.md`` under ``out``.

    .venv/bin/python experiments/live/hurry_cost.py ckpt=<backbone model.pt> data=<corpus> out=<dir>
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from proact.cli import parse_overrides, run_cli  # noqa: E402

DEFAULTS = {
    "ckpt": None,
    "data": None,
    "out": "experiments/live/runs/hurry_cost",
    "steps": 50,
    "jumps": [5, 10, 20, 30, 40, 45, 48],
    "max_clips": 0,
    "seed": 0,
}


def jitter(pos: np.ndarray) -> float:
    return float(np.abs(np.diff(pos, 2, axis=0)).mean())


def run(cfg: dict) -> dict:
    import torch

    from proact.eval.metrics import speed_correlation
    from proact.eval.motion.corpus import load_corpus
    from proact.inference import load_generator
    from proact.motion.anytime import FixedJump
    from proact.motion.skeleton import upper_body_indices

    torch.set_num_threads(1)
    corpus = load_corpus(cfg["data"], "data", int(cfg["max_clips"]))
    upper = upper_body_indices(corpus.fmt.skeleton)
    gen = load_generator(cfg["ckpt"], steps=int(cfg["steps"]), seed=int(cfg["seed"]))

    def positions_of(jump: int | None) -> list[np.ndarray]:
        gen.set_deadline(None if jump is None else FixedJump(int(jump)))
        out = []
        for a, u in zip(corpus.audio_agent, corpus.audio_user, strict=True):
            out.append(np.asarray(corpus.fmt.positions(gen.generate(a, u).astype(np.float64))))
        return out

    gt = np.asarray(corpus.fmt.positions(np.asarray(corpus.motion, np.float64)))
    full = positions_of(None)
    rows = {"full": _row(full, full, gt, upper, speed_correlation)}
    print(f"full ({cfg['steps']} steps): {rows['full']}", flush=True)
    for k in cfg["jumps"]:
        rows[str(k)] = _row(positions_of(int(k)), full, gt, upper, speed_correlation)
        print(f"jump at step {k}: {rows[str(k)]}", flush=True)
    return {"config": cfg, "clips": corpus.n, "rows": rows}


def _row(pos: list[np.ndarray], full: list[np.ndarray], gt: np.ndarray, upper, speed_correlation) -> dict:
    rel, corr, jit = [], [], []
    for p, f, g in zip(pos, full, gt, strict=False):
        n = min(len(p), len(f))
        spread = np.sqrt(((f[:n] - f[:n].mean(0)) ** 2).mean())
        rel.append(float(np.sqrt(((p[:n] - f[:n]) ** 2).mean()) / spread))
        corr.append(speed_correlation(p, g, joints=upper))
        jit.append(jitter(p[:n]) / jitter(f[:n]))
    return {
        "rel_rms_vs_full": float(np.mean(rel)),
        "speed_corr": float(np.nanmean(corr)),
        "jitter_vs_full": float(np.mean(jit)),
    }


def summary_md(res: dict) -> str:
    steps = res["config"]["steps"]
    lines = [
        f"# What a hurried chunk costs ({res['clips']} test clips, {steps}-step Euler)",
        "",
        "| last step | steps run | RMS diff / full's RMS motion | speed corr. vs GT | jitter / full's |",
        "|---|---:|---:|---:|---:|",
    ]
    for k, r in res["rows"].items():
        ran = steps if k == "full" else int(k) + 1
        name = "all (full solve)" if k == "full" else f"jump at step {k} (t = {int(k) / steps:.2f})"
        lines.append(
            f"| {name} | {ran} | {r['rel_rms_vs_full']:.3f} | {r['speed_corr']:.3f} | {r['jitter_vs_full']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    cfg = parse_overrides(sys.argv[1:] if argv is None else argv, DEFAULTS)
    if not cfg["ckpt"] or not cfg["data"]:
        from proact.errors import ConfigError

        raise ConfigError("ckpt=<backbone model.pt> and data=<corpus folder> are required")
    res = run(cfg)
    out = Path(cfg["out"])
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(res, indent=1))
    (out / "summary.md").write_text(summary_md(res))
    print(summary_md(res))
    return 0


if __name__ == "__main__":
    run_cli(main)
