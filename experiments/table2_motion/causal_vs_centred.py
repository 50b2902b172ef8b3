"""Table 2 with causal vs centred audio features: two ``python -m proact.eval motion`` runs side
by side, and whether each quality figure agrees within one standard deviation over seeds.

    .venv/bin/python experiments/table2_motion/causal_vs_centred.py \\
        causal=outputs/demo/eval_motion centred=<centred demo>/eval_motion \\
        out=experiments/table2_motion/causal_vs_centred

Each run's models were trained on a corpus built with its tempogram mode (the demo's
backbone, ControlNet and FGD autoencoder; ``config.features`` of each model.pt says which), and
scored with the same protocol (checked here: seeds, steps, window, overlap, clip counts, the
corpus). A figure *agrees* when ``|mean_causal - mean_centred| <= max(std_causal,
std_centred)``; with a single seed there is no spread, and the figure reads "not measured".
The gate is the issue's pair, speed correlation and BeatAlign against the stressed syllables,
for the backbone; the other figures and systems are reported beside it.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from proact.cli import parse_overrides, run_cli  # noqa: E402
from proact.errors import ConfigError  # noqa: E402

PROTOCOL_KEYS = (
    "seeds",
    "steps",
    "window",
    "overlap",
    "max_clips",
    "max_text_clips",
    "sigma",
    "side",
    "fgd_hop",
)
GATED = ("speed_corr", "beat_align_stress")
FIGURES = ("fgd", "beat_align", "beat_align_stress", "speed_corr", "div_k")
SYSTEMS = ("backbone", "controlnet", "gt")


def _load(folder: str, name: str) -> dict[str, Any]:
    path = Path(folder) / "results.json"
    if not path.is_file():
        raise ConfigError(f"{name}={folder}: no results.json (run python -m proact.eval motion first)")
    return json.loads(path.read_text())


def compare(causal: dict[str, Any], centred: dict[str, Any]) -> dict[str, Any]:
    """The side-by-side figures of two eval-motion results and the agreement verdicts."""
    differ = {
        k: (causal["config"].get(k), centred["config"].get(k))
        for k in PROTOCOL_KEYS
        if causal["config"].get(k) != centred["config"].get(k)
    }
    if causal["corpus"].get("test_clips") != centred["corpus"].get("test_clips"):
        differ["test_clips"] = (causal["corpus"].get("test_clips"), centred["corpus"].get("test_clips"))
    if differ:
        raise ConfigError(f"the two runs used different protocols: {differ}")
    rows, verdicts = [], {}
    for system in SYSTEMS:
        a, b = (
            causal["systems"].get(system, {}).get("audio", {}),
            centred["systems"].get(system, {}).get("audio", {}),
        )
        for fig in FIGURES:
            if fig not in a or fig not in b:
                continue
            ma, sa, mb, sb = a[fig]["mean"], a[fig]["std"], b[fig]["mean"], b[fig]["std"]
            spread = max(sa, sb)
            n = min(a[fig]["n"], b[fig]["n"])
            agree = None if n < 2 else bool(abs(ma - mb) <= spread)
            row = {
                "system": system,
                "figure": fig,
                "causal_mean": ma,
                "causal_std": sa,
                "centred_mean": mb,
                "centred_std": sb,
                "delta": ma - mb,
                "one_std": spread,
                "seeds": n,
                "agree": agree,
            }
            rows.append(row)
            if system == "backbone" and fig in GATED:
                verdicts[fig] = agree
    passed = bool(verdicts) and all(v is True for v in verdicts.values())
    return {
        "rows": rows,
        "gate": verdicts,
        "passed": passed,
        "seeds": causal["config"].get("seeds"),
        "test_clips": causal["corpus"].get("test_clips"),
    }


def _markdown(res: dict[str, Any], src: dict[str, str]) -> str:
    lines = [
        "# Table 2: causal vs centred audio features",
        "",
        f"Runs: causal `{src['causal']}`, centred `{src['centred']}`; {res['seeds']} seeds, "
        f"{res['test_clips']} test clips. Agree: |Δ mean| <= max(std) over seeds.",
        "",
        "| system | figure | causal | centred | Δ | 1 std | agree |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in res["rows"]:
        agree = "not measured" if r["agree"] is None else ("yes" if r["agree"] else "**no**")
        lines.append(
            f"| {r['system']} | {r['figure']} | {r['causal_mean']:.4f} ± {r['causal_std']:.4f} | "
            f"{r['centred_mean']:.4f} ± {r['centred_std']:.4f} | {r['delta']:+.4f} | {r['one_std']:.4f} | {agree} |"
        )
    gate = ", ".join(
        f"{k} {'agrees' if v else 'not measured' if v is None else 'differs'}" for k, v in res["gate"].items()
    )
    lines += [
        "",
        f"**Verdict: {'PASS' if res['passed'] else 'FAIL'}** (backbone: {gate or 'nothing measured'}).",
    ]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> dict[str, Any]:
    cfg = parse_overrides(
        sys.argv[1:] if argv is None else argv,
        {"causal": None, "centred": None, "out": "experiments/table2_motion/causal_vs_centred"},
    )
    if not cfg["causal"] or not cfg["centred"]:
        raise ConfigError("need causal=<eval_motion folder> and centred=<eval_motion folder>")
    res = compare(_load(cfg["causal"], "causal"), _load(cfg["centred"], "centred"))
    res["sources"] = {"causal": str(cfg["causal"]), "centred": str(cfg["centred"])}
    out = Path(cfg["out"])
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(res, indent=1) + "\n")
    md = _markdown(res, res["sources"])
    (out / "REPORT.md").write_text(md)
    print(md)
    return res


if __name__ == "__main__":
    run_cli(main)
