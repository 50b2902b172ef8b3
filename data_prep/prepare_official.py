"""The authors' released layouts (ProAct-Official) -> G1-format clips (idempotent).

    python data_prep/prepare_official.py src=/path/to/audio_motion              # -> data/official_audio
    python data_prep/prepare_official.py src=/path/to/seg out=data/official_text  # SeG + text.json
    python data_prep/prepare_official.py src=... test='["pxb_fixed_scene01_body_pose"]'

``kind=auto`` reads ``src`` as the audio-motion layout when it has ``motion/`` and as the SeG
layout when it has ``text.json`` (the file layouts: :mod:`proact.data.official.layout`). Motion
is the official G1 hierarchy read as G1-23 joint angles (:mod:`proact.data.official.g1_bvh`),
clips are 150 frames at 30 fps with the 181-d features of both speakers (audio) or N(0, 1)
features and the three captions (text). Splits: names in ``test=`` / ``val=`` (recording names
for audio, BVH stems for text); by default the last recording is test and the one before it
val (audio, >= 3 recordings), and per label one take is test and one val (text, >= 3 takes),
as prepare_seg does. Bad input prints one ``error:`` line naming the file and exits 2;
nothing is written then.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from proact.cli import parse_command, run_cli


def _kind(src: Path, kind: str) -> str:
    from proact.errors import ConfigError, DataError

    if kind not in ("auto", "audio", "text"):
        raise ConfigError(f"kind must be auto, audio or text, got {kind!r}")
    if kind != "auto":
        return kind
    audio, text = (src / "motion").is_dir(), (src / "text.json").exists()
    if audio == text:
        raise DataError(
            src,
            "cannot tell the layout: expected motion/ (audio-motion) or text.json (SeG), "
            f"found {'both' if audio else 'neither'}; pass kind=audio|text",
        )
    return "audio" if audio else "text"


def _split(names: list[str], test: list[str], val: list[str], src: Path) -> dict[str, str]:
    from proact.errors import DataError

    unknown = sorted((set(test) | set(val)) - set(names))
    if unknown:
        raise DataError(src, f"test=/val= name(s) not in the layout: {unknown[:5]}")
    if not test and not val and len(names) >= 3:
        test, val = names[-1:], names[-2:-1]
    return {n: "test" if n in test else "val" if n in val else "train" for n in names}


def main(argv: list[str] | None = None) -> dict:
    import numpy as np

    from proact.data.clips import write_clips
    from proact.data.official import corpus as C
    from proact.data.official.layout import scan_audio_layout
    from proact.data.official.text import match_text_layout
    from proact.data.seg import assign_split
    from proact.errors import ConfigError

    cfg = parse_command(sys.argv[1:] if argv is None else argv, "data_prep/prepare_official")
    if not cfg["src"]:
        raise ConfigError("src=<folder in the authors' layout> is required")
    src = Path(cfg["src"])
    kind = _kind(src, cfg["kind"])
    out = Path(cfg["out"] or f"data/official_{kind}")
    config = {
        "src": str(src.resolve()),
        "kind": kind,
        "clip_len": cfg["clip_len"],
        "test": list(cfg["test"]),
        "val": list(cfg["val"]),
        "unannotated": cfg["unannotated"],
        "seed": cfg["seed"],
        "robot": str(cfg["robot"]),
    }
    from proact.motion.g1_format import G1MotionFormat

    fmt = G1MotionFormat.for_robot(str(cfg["robot"]))
    manifest = out / "manifest.json"
    if manifest.exists() and not cfg["force"] and json.loads(manifest.read_text()).get("config") == config:
        print(f"{out} is up to date (force=true rebuilds)")
        return json.loads(manifest.read_text())
    t0 = time.perf_counter()
    clips: list = []
    summary: dict = {"kind": kind}
    if kind == "audio":
        items = scan_audio_layout(src)
        split = _split([i.name for i in items], cfg["test"], cfg["val"], src)
        for it in items:
            clips += C.audio_motion_clips(it, split[it.name], cfg["clip_len"], fmt=fmt)
        summary["recordings"] = len(items)
        extra = {"layout": "proact-official audio-motion"}
    else:
        files, caps, skipped = match_text_layout(src, cfg["unannotated"])
        if cfg["test"] or cfg["val"]:
            split = _split([f.stem for f in files], cfg["test"], cfg["val"], src)
        else:
            by_label: dict[str, list[str]] = {}
            for f in files:
                by_label.setdefault(caps[f.stem]["label"], []).append(f.stem)
            split = {s: assign_split(k, len(v)) for v in by_label.values() for k, s in enumerate(v)}
        rng = np.random.default_rng(cfg["seed"])
        padded = 0
        for f in files:
            cs, pad = C.text_motion_clips(f, caps[f.stem], split[f.stem], rng, cfg["clip_len"], fmt=fmt)
            clips += cs
            padded += pad
        summary.update(
            files=len(files),
            unannotated_skipped=skipped,
            padded_frames=padded,
            labels=len({c["label"] for c in caps.values()}),
        )
        extra = {"layout": "proact-official seg text.json", "audio": "gaussian_noise"}
    m = write_clips(
        out,
        clips,
        corpus=f"official_{kind}",
        motion_format=fmt.to_dict(),
        config=config,
        clip_len=cfg["clip_len"],
        extra=extra,
    )
    summary.update(
        clips=len(clips),
        splits={s: v["n_clips"] for s, v in m["splits"].items()},
        seconds=round(time.perf_counter() - t0, 1),
    )
    (out / "prepare_summary.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps({k: v for k, v in summary.items() if not isinstance(v, list)}))
    return m


if __name__ == "__main__":
    run_cli(main)
