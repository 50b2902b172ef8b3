"""How far can a frozen text encoder carry caption -> gesture on synthdyad_text's wordings?

No motion involved. For every gesture, caption kind (intent / pose / motion) and side, the
corpus has six wordings; the benchmark holds out wording 2 and trains on the other five.
This script fits the deterministic linear probe of ``proact.eval.retrieval`` on pooled text
features:

* ``official``: train on the five train wordings, test on the held-out one (the split the
  ControlNet is judged on), per caption kind, with the misread captions listed;
* ``curve``: leave-one-wording-out with k = 1..5 train wordings (every held-out position,
  every k-subset of the others): how the text side's accuracy grows with the number of
  paraphrases a corpus has.

A generator that sees the caption only through this encoder has no reason to follow more
held-out captions than this probe places.

    python experiments/table2_motion/text_ceiling.py                      # packaged MiniLM
    python experiments/table2_motion/text_ceiling.py path=/models/all-mpnet-base-v2 out=...

Writes ``results.json`` and ``summary.md`` to ``out`` (default
``outputs/text_ceiling/<encoder>``).
"""

from __future__ import annotations

import itertools
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from proact.data.synthdyad import CAPTION_KINDS, GESTURES, HELD_OUT_PARAPHRASE
from proact.errors import ConfigError
from proact.eval.retrieval import text_probe_accuracy
from proact.eval.speed import machine_info, parse_overrides
from proact.motion.text import build_text_encoder


def wordings() -> list[tuple[str, str, str, int]]:
    """(caption, gesture, kind, wording index) for every side of every gesture."""
    rows = []
    for name, spec in GESTURES.items():
        for side in ["left", "right"] if spec.sided else [spec.side or "right"]:
            for kind in CAPTION_KINDS:
                for j, text in enumerate(spec.captions[kind]):
                    rows.append((text.format(side=side, hand=f"{side} hand"), name, kind, j))
    return rows


def probe(enc: Any, rows: list, train: set[int], test: int) -> dict[str, Any]:
    tr = [r for r in rows if r[3] in train]
    te = [r for r in rows if r[3] == test]
    res = text_probe_accuracy(
        enc, [r[0] for r in tr], [r[1] for r in tr], [r[0] for r in te], [r[1] for r in te]
    )
    pred = res["predicted_labels"]
    res["per_kind"] = {
        k: float(np.mean([p == r[1] for p, r in zip(pred, te, strict=True) if r[2] == k]))
        for k in CAPTION_KINDS
    }
    res["misread"] = [
        {"caption": r[0], "gesture": r[1], "kind": r[2], "read_as": p}
        for p, r in zip(pred, te, strict=True)
        if p != r[1]
    ]
    return res


def main(argv: list[str]) -> int:
    cfg = {"name": "minilm", "path": None, "out": None}
    given = parse_overrides(argv)
    if set(given) - set(cfg):
        raise ConfigError(f"text_ceiling: unknown keys {sorted(set(given) - set(cfg))}; known: {sorted(cfg)}")
    cfg.update(given)
    enc = build_text_encoder(cfg["name"], path=cfg["path"])
    label = Path(cfg["path"]).name if cfg["path"] else cfg["name"]
    out = Path(cfg["out"] or f"outputs/text_ceiling/{label}")
    out.mkdir(parents=True, exist_ok=True)
    rows = wordings()
    n_wordings = max(r[3] for r in rows) + 1
    official = probe(enc, rows, set(range(n_wordings)) - {HELD_OUT_PARAPHRASE}, HELD_OUT_PARAPHRASE)
    jobs = [
        (k, test, set(sub))
        for k in range(1, n_wordings)
        for test in range(n_wordings)
        for sub in itertools.combinations([j for j in range(n_wordings) if j != test], k)
    ]
    accs: dict[int, list[float]] = {}
    for k, test, sub in tqdm(jobs, desc="leave-one-wording-out", file=sys.stderr):
        accs.setdefault(k, []).append(probe(enc, rows, sub, test)["accuracy"])
    curve = [
        {"train_wordings": k, "mean": float(np.mean(v)), "std": float(np.std(v)), "fits": len(v)}
        for k, v in sorted(accs.items())
    ]
    doc = {
        "encoder": label,
        "classes": len(GESTURES),
        "wordings_per_kind": n_wordings,
        "held_out_wording": HELD_OUT_PARAPHRASE,
        "official": official,
        "curve": curve,
        "machine": machine_info(),
    }
    (out / "results.json").write_text(json.dumps(doc, indent=1))
    lines = [
        f"# Text-only ceiling on synthdyad_text: {label}",
        "",
        f"Linear probe on pooled {label} features ({len(GESTURES)} gestures, chance {1 / len(GESTURES):.3f}).",
        "",
        f"Official split (train on the other {n_wordings - 1} wordings, test on wording {HELD_OUT_PARAPHRASE}): "
        f"**{official['accuracy']:.3f}** of {official['n_test_captions']} captions; "
        + ", ".join(f"{k} {v:.3f}" for k, v in official["per_kind"].items()),
        "",
        "| train wordings per kind | accuracy on a left-out wording | std | fits |",
        "|---|---|---|---|",
    ]
    lines += [f"| {c['train_wordings']} | {c['mean']:.3f} | {c['std']:.3f} | {c['fits']} |" for c in curve]
    print("\n".join(lines))  # the misread captions only go to the file
    lines += ["", "Misread held-out captions (official split):", ""]
    lines += [
        f'- {m["kind"]}, {m["gesture"]} read as {m["read_as"]}: "{m["caption"]}"' for m in official["misread"]
    ]
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    print(f"-> {out}/results.json, {out}/summary.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
