"""Generate the built-in synthdyad corpora.

    python data_prep/prepare_synthetic.py out=data seed=0 n_clips=200 n_text_clips=640 [tempogram=causal]

writes ``<out>/synthdyad`` (audio-motion: dyadic conversations, beat gestures, listening)
and ``<out>/synthdyad_text`` (text-motion: semantic gestures with captions, noise audio),
each in the clip layout of :mod:`proact.data.clips`, plus ``<out>/synthdyad_summary.md``
and ``results.json``. ``tempogram`` (causal, the default, or centered) picks the audio
features, recorded in the manifest's ``config.features``; a model trained on the corpus
records it too and the runtime refuses a mismatch. Idempotent: a corpus whose manifest
records the same configuration (features included) is left alone (``force=1`` regenerates).
"""

from __future__ import annotations

import json
import logging
import sys
import time
from functools import partial
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:  # runnable as a plain script from a checkout
    sys.path.insert(0, str(REPO))

from proact.audio.layout import check_mode, feature_config  # noqa: E402
from proact.cli import parse_command, run_cli  # noqa: E402
from proact.errors import ConfigError  # noqa: E402

log = logging.getLogger("prepare_synthetic")


def parse_args(argv: list[str]) -> dict[str, Any]:
    cfg = parse_command(argv, "data_prep/prepare_synthetic")
    check_mode(cfg["tempogram"])
    if cfg["n_clips"] < 1 or cfg["n_text_clips"] < 0:
        raise ConfigError("n_clips must be >= 1 and n_text_clips >= 0")
    return cfg


def _up_to_date(root: Path, config: dict[str, Any]) -> bool:
    path = root / "manifest.json"
    if not path.is_file():
        return False
    try:
        have = json.loads(path.read_text()).get("config", {})
    except (json.JSONDecodeError, OSError):
        return False
    return all(have.get(k) == v for k, v in config.items())


def _split_counts(manifest: dict[str, Any]) -> dict[str, int]:
    return {k: int(v["n_clips"]) for k, v in manifest["splits"].items()}


def main(argv: list[str] | None = None) -> dict[str, Any]:
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    cfg = parse_args(sys.argv[1:] if argv is None else argv)
    from proact.data import synthdyad as synthetic
    from proact.eval.synthdyad import beat_alignment_report

    out = Path(cfg["out"])
    if out.name in ("synthdyad", "synthdyad_text"):
        # out= names the folder that holds both corpora; accept the corpus folder too
        log.info("out=%s names a corpus folder; writing both corpora next to it in %s", out, out.parent)
        out = out.parent
    out.mkdir(parents=True, exist_ok=True)
    results: dict[str, Any] = {"config": cfg, "corpora": {}}
    jobs = [("synthdyad", cfg["n_clips"], partial(synthetic.build_synthdyad, tempogram=cfg["tempogram"]))]
    if cfg["text"] and cfg["n_text_clips"] > 0 and hasattr(synthetic, "build_synthdyad_text"):
        jobs.append(("synthdyad_text", cfg["n_text_clips"], synthetic.build_synthdyad_text))
    for name, n, build in jobs:
        root = out / name
        want = {
            "corpus": name,
            "seed": cfg["seed"],
            "n_clips": n,
            "generator_version": synthetic.GENERATOR_VERSION,
        }
        if name == "synthdyad":  # the text corpus has noise for audio: no features to record
            want["features"] = feature_config(cfg["tempogram"])
        if not cfg["force"] and _up_to_date(root, want):
            from proact.data.clips import read_manifest

            manifest = read_manifest(root)
            log.info("%s is up to date (%s); skipping (force=1 regenerates)", root, _split_counts(manifest))
            results["corpora"][name] = {"root": str(root), "skipped": True, "splits": _split_counts(manifest)}
            continue
        t0, c0 = time.perf_counter(), time.process_time()
        manifest = build(root, seed=cfg["seed"], n_clips=n, progress=bool(cfg["progress"]))
        dt, cpu = time.perf_counter() - t0, time.process_time() - c0
        log.info("%s: %d clips in %.1f s (%.1f s CPU)", root, len(manifest["clips"]), dt, cpu)
        results["corpora"][name] = {
            "root": str(root),
            "skipped": False,
            "seconds": round(dt, 2),
            "cpu_seconds": round(cpu, 2),
            "splits": _split_counts(manifest),
            "motion_dim": manifest["motion_dim"],
        }
        if name == "synthdyad":
            split = "test" if manifest["splits"]["test"]["n_clips"] else "train"
            results["corpora"][name]["beat_align"] = beat_alignment_report(root, split)
    (out / "synthdyad_results.json").write_text(json.dumps(results, indent=1))
    lines = [
        "# synthdyad corpora",
        "",
        f"seed {cfg['seed']}",
        "",
        "| corpus | train | val | test | generated in (wall / CPU) |",
        "|---|---|---|---|---|",
    ]
    for name, r in results["corpora"].items():
        s = r["splits"]
        when = "cached" if r["skipped"] else f"{r['seconds']:.1f} s / {r['cpu_seconds']:.1f} s"
        lines.append(f"| {name} | {s.get('train', 0)} | {s.get('val', 0)} | {s.get('test', 0)} | {when} |")
    ba = results["corpora"].get("synthdyad", {}).get("beat_align")
    if ba:
        lines += [
            "",
            f"Ground-truth BeatAlign of agent motion vs its stressed syllables ({ba['n_clips']} clips, "
            "sigma 0.1 s, project metric):",
            "",
            "| averaged over | aligned | motion shifted by 0.5 s |",
            "|---|---|---|",
            f"| motion beats | {ba['motion']:.3f} | {ba['motion_shifted']:.3f} |",
            f"| stresses | {ba['audio']:.3f} | {ba['audio_shifted']:.3f} |",
        ]
    (out / "synthdyad_summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return results


if __name__ == "__main__":
    run_cli(main)
