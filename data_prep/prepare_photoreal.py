"""Photoreal speaker folder -> clips in the shared layout (idempotent).

    python data_prep/prepare_photoreal.py src=/path/to/PXB184 out=data/photoreal_pxb184

Checks every scene (``len(pose) * 1600 == len(audio)``, two channels at 48 kHz, finite
poses), splits the channels into the agent (channel 0, the speaker) and user streams,
extracts the 181-d features per stream and writes 150-frame clips with the official
scene split. Nothing is written if any scene is bad: the error names the file.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from proact.cli import parse_overrides, run_cli

DEFAULTS = {"src": None, "out": "data/photoreal", "clip_len": 150, "force": False}


def main(argv: list[str] | None = None) -> dict:
    from tqdm import tqdm

    from proact.data import photoreal as P
    from proact.data.clips import write_clips
    from proact.errors import ConfigError

    cfg = parse_overrides(sys.argv[1:] if argv is None else argv, DEFAULTS)
    if not cfg["src"]:
        raise ConfigError("src=<speaker folder> is required")
    src, out = Path(cfg["src"]), Path(cfg["out"])
    config = {"src": str(src.resolve()), "clip_len": cfg["clip_len"], "speaker": src.name}
    manifest = out / "manifest.json"
    if manifest.exists() and not cfg["force"] and json.loads(manifest.read_text()).get("config") == config:
        print(f"{out} is up to date (force=true rebuilds)")
        return json.loads(manifest.read_text())
    t0 = time.perf_counter()
    names = P.list_scenes(src)
    split = P.official_split(names)
    clips = []
    for n in tqdm(names, desc="scenes"):
        clips += P.scene_clips(P.read_scene(src, n, split[n]), cfg["clip_len"])
    m = write_clips(out, clips, corpus=f"photoreal_{src.name.lower()}", motion_format=P.PHOTOREAL_FORMAT,
                    config=config, clip_len=cfg["clip_len"])
    summary = {"scenes": len(names), "clips": len(clips), "seconds": round(time.perf_counter() - t0, 1),
               "splits": {s: v["n_clips"] for s, v in m["splits"].items()}}
    (out / "prepare_summary.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps(summary))
    return m


if __name__ == "__main__":
    run_cli(main)
