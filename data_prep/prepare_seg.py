"""SeG BVH folder + SeG_list.xlsx -> text-motion clips (idempotent).

    python data_prep/prepare_seg.py src=/path/to/SeG out=data/seg [captions=data/seg_captions.jsonl]

``src`` holds the BVH files and ``SeG_list.xlsx`` (or pass ``sheet=``). Files are resampled
60 -> 30 fps, encoded in the SeG-51 exp-map format and cut to 150-frame clips; the audio
channels are Gaussian-noise features, as the paper trains the ControlNet. Captions come
from the re-annotation cache (``data_prep/annotate_seg.py``); clips not annotated yet fall
back to captions built from the sheet, and the count of each kind is reported.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from proact.cli import parse_command, run_cli


def main(argv: list[str] | None = None) -> dict:
    from tqdm import tqdm

    from proact.data import seg as S
    from proact.data.clips import Clip, write_clips
    from proact.errors import ConfigError
    from proact.motion.representation import MotionFormat
    from proact.motion.skeleton import seg51_skeleton

    cfg = parse_command(sys.argv[1:] if argv is None else argv, "data_prep/prepare_seg")
    if not cfg["src"]:
        raise ConfigError("src=<SeG folder> is required")
    src, out = Path(cfg["src"]), Path(cfg["out"])
    sheet = Path(cfg["sheet"]) if cfg["sheet"] else src / "SeG_list.xlsx"
    config = {k: str(v) for k, v in cfg.items() if k != "force"}
    manifest = out / "manifest.json"
    if manifest.exists() and not cfg["force"] and json.loads(manifest.read_text()).get("config") == config:
        print(f"{out} is up to date (force=true rebuilds)")
        return json.loads(manifest.read_text())
    t0 = time.perf_counter()
    entries, unclaimed = S.match_files(S.read_sheet(sheet), src)
    annotated = S.load_captions(cfg["captions"])
    fmt = MotionFormat(seg51_skeleton(), name="seg51")
    rng = np.random.default_rng(cfg["seed"])
    clips, n_annot, n_sheet, padded = [], 0, 0, 0
    for e in tqdm([e for e in entries if e.files], desc="gesture types"):
        for k, f in enumerate(e.files):
            windows, pad = S.bvh_to_clips(f, fmt, cfg["clip_len"])
            padded += pad
            caps = annotated.get(f.stem)
            n_annot += caps is not None
            n_sheet += caps is None
            caps = caps or S.sheet_captions(e)
            for w_i, w in enumerate(windows):
                t = len(w)
                clips.append(
                    Clip(
                        clip_id=f"{f.stem}_{w_i:02d}",
                        split=S.assign_split(k, len(e.files)),
                        motion=w,
                        # SeG has no speech: both streams are noise, resampled per clip
                        audio_agent=rng.standard_normal((t, 181)).astype(np.float32),
                        audio_user=rng.standard_normal((t, 181)).astype(np.float32),
                        label=e.stem,
                        captions=[caps[c] for c in S.CAPTION_KEYS],
                        meta={
                            "file": f.name,
                            "sheet_row": e.row,
                            "index": e.index,
                            "padded_frames": pad,
                            "caption_source": "annotation" if f.stem in annotated else "sheet",
                        },
                    )
                )
    m = write_clips(
        out,
        clips,
        corpus="seg",
        motion_format=fmt.to_dict(),
        config=config,
        clip_len=cfg["clip_len"],
        extra={"audio": "gaussian_noise"},
    )
    summary = {
        "gesture_types": sum(1 for e in entries if e.files),
        "files": sum(len(e.files) for e in entries),
        "clips": len(clips),
        "unclaimed_files": [f.name for f in unclaimed],
        "types_without_files": [e.label for e in entries if not e.files],
        "captions_from_annotation": n_annot,
        "captions_from_sheet": n_sheet,
        "padded_frames": padded,
        "seconds": round(time.perf_counter() - t0, 1),
    }
    (out / "prepare_summary.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps({k: v for k, v in summary.items() if not isinstance(v, list)}))
    return m


if __name__ == "__main__":
    run_cli(main)
