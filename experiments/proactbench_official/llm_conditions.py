"""The LLM conditions on the authors' 40 sessions, and the authors' evaluator on their export.

No language model runs here: the loopback OpenAI-compatible server
(:mod:`proact.cognitive.llm.loopback`) answers with :func:`proact.bench.scripted.scripted_rule_breaker`,
a deterministic stand-in that breaks the official policy on purpose (it interrupts below
score 5 and acts below the threshold). Its precision and recall mean nothing about any model;
what this shows is that the whole LLM path (SDK -> HTTP -> schema -> policy -> cassette ->
logs -> export) reaches the authors' evaluator and that proact's official-metrics output
equals theirs, for enforced and for raw plans (where the violation lists are not empty).

    python experiments/proactbench_official/llm_conditions.py out=DIR [authors_eval=DIR] [src=proactbench_40.json]

``authors_eval``: a folder holding the authors' ``evaluate_predictions.py`` and
``benchmark.py`` (github.com/ProActRobot/ProAct-Official, tools/proactbench/scripts; MIT, not
part of proact). They are copied into a temporary folder and run there, never in this
repository. Writes ``<out>/comparison.json`` and prints a markdown table.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

LLM_CONDITIONS = ("full", "no_motivation", "direct_llm", "no_encoder", "direct_llm_rubric")
SAME_KEYS = (
    "counts",
    "precision",
    "recall",
    "policy_violations",
    "complete_coverage",
    "observed_runs",
    "required_runs",
    "missing_runs",
)


def _authors(evaluator: Path, predictions: Path, src: Path, out: Path) -> dict[str, Any]:
    with tempfile.TemporaryDirectory(prefix="authors_eval_") as tmp:
        for f in evaluator.glob("*.py"):
            shutil.copy(f, tmp)
        subprocess.run(
            [
                sys.executable,
                "evaluate_predictions.py",
                str(predictions.resolve()),
                "--data",
                str(src.resolve()),
                "--output",
                str(out.resolve()),
            ],
            cwd=tmp,
            check=True,
            capture_output=True,
            text=True,
        )
    return json.loads(out.read_text())


def main(argv: list[str]) -> int:
    from proact.bench.__main__ import main as bench
    from proact.bench.logs import read_log
    from proact.bench.official import official_path
    from proact.bench.official_metrics import log_official_metrics
    from proact.bench.scripted import scripted_rule_breaker
    from proact.cli import split_overrides
    from proact.cognitive.llm.loopback import LLMTestServer

    args = split_overrides(argv)
    out = Path(args.get("out", "outputs/proactbench_official/llm"))
    src = official_path(args.get("src", "official"))
    evaluator = Path(args["authors_eval"]) if args.get("authors_eval") else None
    with LLMTestServer(responder=scripted_rule_breaker) as srv:
        rc = bench(
            [
                "proactbench",
                "llm=openai",
                f"base_url={srv.url}",
                "model=loopback-scripted-rule-breaker",
                "token_unit=words",  # the loopback server counts whitespace words
                f"cassette={out / 'cassette'}",
                "cassette_mode=record",
                f"suite={src}",
                f"conditions={','.join(LLM_CONDITIONS)}",
                "repeats=3",
                f"out={out / 'run'}",
                "plots=false",
            ]
        )
    if rc:
        return rc
    results = json.loads((out / "run" / "results.json").read_text())["conditions"]
    rows: list[dict[str, Any]] = []
    for cond in LLM_CONDITIONS:
        log = read_log(out / "run" / "logs" / f"{cond}.jsonl")
        m = results[cond]
        for plan in ("enforced", "raw"):
            ours = log_official_metrics(log, plan)  # type: ignore[arg-type]
            row: dict[str, Any] = {
                "condition": cond,
                "plan": plan,
                "recall_in_window": m["recall"],
                "right_behaviour_rate": m["right_behaviour_rate"],
                "wrong_reason_hits": m["wrong_reason_hits"],
            }
            if "refused" in ours:
                rows.append({**row, "refused": ours["refused"]})
                continue
            pred = out / f"predictions_{cond}_{plan}.json"
            assert (
                bench(
                    [
                        "export-official",
                        f"run={out / 'run'}",
                        f"condition={cond}",
                        f"plan={plan}",
                        f"out={pred}",
                    ]
                )
                == 0
            )
            off = ours["official"]
            row["proact"] = {k: off[k] for k in ("counts", "precision", "recall", "violation_counts")}
            if evaluator is not None:
                theirs = _authors(evaluator, pred, src, out / f"authors_{cond}_{plan}.json")
                row["authors"] = {
                    "counts": theirs["counts"],
                    "precision": theirs["precision"],
                    "recall": theirs["recall"],
                    "violation_counts": {
                        p: sum(v["policy"] == p for v in theirs["policy_violations"])
                        for p in off["violation_counts"]
                    },
                }
                row["identical"] = (
                    all(off[k] == theirs[k] for k in SAME_KEYS) and off["decisions"] == theirs["decisions"]
                )
            rows.append(row)
    (out / "comparison.json").write_text(json.dumps(rows, indent=1) + "\n")
    print(
        "| condition | plan | proact TP FP FN TN, P, R, violations (interrupt, below) | authors' evaluator | "
        "identical |\n|---|---|---|---|---|"
    )
    for r in rows:
        if "refused" in r:
            print(f"| {r['condition']} | {r['plan']} | refused: no motivation scores | - | - |")
            continue

        def fmt(x: dict[str, Any]) -> str:
            c, v = x["counts"], x["violation_counts"]
            return (
                f"{c['TP']} {c['FP']} {c['FN']} {c['TN']}, {x['precision']:.4f}, {x['recall']:.4f}, "
                f"{v['interruption_requires_score_5']} / {v['action_below_trigger_threshold']}"
            )

        print(
            f"| {r['condition']} | {r['plan']} | {fmt(r['proact'])} | "
            f"{fmt(r['authors']) if 'authors' in r else 'not run'} | {r.get('identical', '-')} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
