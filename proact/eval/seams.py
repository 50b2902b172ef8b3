"""Seam continuity of streamed generation on a corpus: ``python -m proact.eval seams``.

Streams the first clips of a corpus split chunk by chunk through a
:class:`~proact.motion.streaming.StreamingGenerator` and measures the jumps at chunk
boundaries with :func:`~proact.motion.streaming.seam_metric`. It lives in eval, not in
:mod:`proact.motion.streaming`, because it reads corpora and checkpoints (data and training
layers); it was ``python -m proact.motion.streaming`` before.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

from proact.cli import parse_command, run_cli
from proact.core.constants import DEFAULT_CHUNK_FRAMES
from proact.data.clips import ClipDataset
from proact.errors import ConfigError
from proact.inference import load_generator
from proact.motion.streaming import StreamingGenerator, seam_metric


def seams_on_corpus(
    gen: StreamingGenerator,
    root: str | Path,
    split: str = "test",
    clips: int = 8,
    intentions: Mapping[int, str | None] | None = None,
) -> dict[str, Any]:
    """Stream the first ``clips`` clips of a corpus split and measure their seams.

    Each clip's two audio streams are streamed as one recording; the seam metric runs on FK
    joint positions when the generator's motion format can do FK, else on the motion vectors.
    The boundary frames are the transition's two, and with a seam blend also the blend's
    (``halo = gen.seam_blend``, so the figure includes where a blend moved the jump to);
    ``transition_only`` has the two-frame figures beside them.
    """
    ds = ClipDataset(root, split)
    per, bare = [], []
    for i in range(min(clips, len(ds))):
        motion = gen.generate(ds.audio_agent[i], ds.audio_user[i], intentions=intentions)
        x = motion
        fmt = gen.motion_format
        if fmt is not None and hasattr(fmt, "positions"):
            x = fmt.positions(motion)
        per.append(seam_metric(x, chunk=gen.new, halo=gen.seam_blend))
        bare.append(seam_metric(x, chunk=gen.new))
    out: dict[str, Any] = _mean_ratios(per)
    out.update(
        clips=len(per),
        halo=gen.seam_blend,
        transition_only=_mean_ratios(bare),
        per_clip=per,
        deadline=gen.monitor.summary(),
    )
    return out


def _mean_ratios(per: list[dict[str, Any]]) -> dict[str, float]:
    keys = ("ratio_max", "ratio_median", "frac_above_p99")
    out = {k: float(np.mean([r[k] for r in per])) for k in keys}
    out["ok_fraction"] = float(np.mean([r["ok"] for r in per]))
    return out


def main(argv: list[str] | None = None) -> int:
    """``python -m proact.eval seams model=<model.pt> data=<corpus> [split=test clips=8 steps=50
    overlap=30 clamp=clean prefix_attention=isolated|full intention="..." at_chunk=2 ramp=0 seam_blend=<frames> out=<dir>]``:
    seam continuity of streamed clips."""
    args = parse_command(sys.argv[1:] if argv is None else argv, "eval/seams")
    if args["model"] is None or args["data"] is None:
        raise ConfigError("usage: python -m proact.eval seams model=<model.pt> data=<corpus folder> [...]")
    torch.set_num_threads(int(args["threads"]))
    overlap = int(args["overlap"])
    gen = load_generator(
        args["model"],
        window=overlap + DEFAULT_CHUNK_FRAMES,
        overlap=overlap,
        steps=int(args["steps"]),
        clamp=args["clamp"],
        control_ramp_chunks=int(args["ramp"]),
        seam_blend=None if args["seam_blend"] is None else int(args["seam_blend"]),
    )
    if args["prefix_attention"] is not None:  # e.g. a checkpoint trained before isolated prefix attention
        base = gen.model.base if hasattr(gen.model, "base") else gen.model
        base.cfg.prefix_attention = args["prefix_attention"]
    intentions = None
    if args["intention"]:
        k = int(args["at_chunk"])
        intentions = {k: args["intention"], k + 2: None}
    res = seams_on_corpus(gen, args["data"], args["split"], int(args["clips"]), intentions)
    res["config"] = dict(args)
    out = Path(args["out"])
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(res, indent=2) + "\n")
    lines = [
        "# Streaming seams",
        "",
        f"model: {args['model']}, data: {args['data']}, overlap {overlap}, intentions: {intentions}",
        "",
        "| metric | value |",
        "|---|---|",
    ]
    keys = ("ratio_max", "ratio_median", "frac_above_p99", "ok_fraction")
    lines[-2:] = [
        f"| metric | boundary + {res['halo']} blend frames | transition frames only |",
        "|---|---|---|",
    ]
    lines += [f"| {k} | {res[k]:.4g} | {res['transition_only'][k]:.4g} |" for k in keys]
    (out / "REPORT.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    run_cli(main)
