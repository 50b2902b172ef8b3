"""Re-annotate SeG clips with a vision LLM (paper Appendix B): resumable, validated, costed.

    OPENAI_API_KEY=... python data_prep/annotate_seg.py src=/path/to/SeG out=data/seg_captions.jsonl \
        model=gpt-4.1-mini [base_url=http://127.0.0.1:8000/v1] [frames=6] [limit=0]

Each BVH is rendered to ``frames`` stick-figure JPEGs and sent with its sheet entry; the
answer is checked in code (one sentence per field, "The person"/"The individual", sides
named when the gesture is one-sided) and retried with the reason when it fails. Accepted
captions are appended to ``out`` as they arrive, so a rerun skips finished clips.
A summary with the tokens used is written next to ``out``.
"""

from __future__ import annotations

import asyncio
import json
import sys
from pathlib import Path

from proact.cli import parse_command, run_cli


def items_from_seg(src: Path, sheet: Path, n_frames: int, limit: int = 0) -> list:
    from proact.data import seg as S
    from proact.data.annotate import AnnotationItem, skeleton_frames_jpeg
    from proact.data.bvh.parse import read_bvh

    entries, _ = S.match_files(S.read_sheet(sheet), src)
    items = []
    for e in entries:
        for f in e.files:
            motion = read_bvh(f).require_frames("annotation (rendering frames to caption)")
            pos = motion.positions()
            items.append(
                AnnotationItem(
                    clip_id=f.stem,
                    frames=skeleton_frames_jpeg(pos, motion.skeleton.parents, n_frames),
                    metadata={
                        "label": e.label,
                        "description": e.description,
                        "contextual meaning": e.contextual_meaning,
                    },
                )
            )
            if limit and len(items) >= limit:
                return items
    return items


async def run(cfg: dict) -> dict:
    from tqdm import tqdm

    from proact.cognitive.llm.openai_backend import OpenAIBackend
    from proact.eval.annotate import annotate

    src = Path(cfg["src"])
    items = items_from_seg(
        src, Path(cfg["sheet"]) if cfg["sheet"] else src / "SeG_list.xlsx", cfg["frames"], cfg["limit"]
    )
    backend = OpenAIBackend(
        model=cfg["model"],
        base_url=cfg["base_url"],
        api_key_env=cfg["api_key_env"],
        timeout_s=cfg["timeout_s"],
    )
    bar = tqdm(total=len(items), desc="annotating")
    try:
        report = await annotate(
            items, backend, cfg["out"], concurrency=cfg["concurrency"], progress=bar.update
        )
    finally:
        bar.close()
        await backend.aclose()
    summary = report.to_dict() | {"clips": len(items), "model": cfg["model"]}
    Path(cfg["out"]).with_suffix(".summary.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps(summary))
    return summary


def main(argv: list[str] | None = None) -> dict:
    from proact.errors import ConfigError

    cfg = parse_command(sys.argv[1:] if argv is None else argv, "data_prep/annotate_seg")
    if not cfg["src"]:
        raise ConfigError("src=<SeG folder> is required")
    return asyncio.run(run(cfg))


if __name__ == "__main__":
    run_cli(main)
