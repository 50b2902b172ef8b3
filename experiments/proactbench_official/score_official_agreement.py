"""``score-official`` against the authors' evaluator, field by field, on three predictions files.

    python experiments/proactbench_official/score_official_agreement.py out=DIR authors_eval=DIR [src=...]

Files: the heuristic export (``proactbench suite=official conditions=heuristic repeats=3``, then
``export-official``), an *oracle* (every should-trigger run acts once at score 5, every trap
stays at 1) and a *known-answer* file (trial 3 left out, every run acts at 4, SES-01 trial 1
at 3 and a should_interrupt at 4 on SES-26 trial 2: 40 missing runs and one violation of each
kind). ``authors_eval``: a folder holding their ``evaluate_predictions.py`` (GitHub
ProActRobot/ProAct-Official, tools/proactbench/scripts; MIT, not part of proact), run in a
temporary copy outside this repository, with ``--allow-partial`` for the partial file (it
refuses it otherwise, which is checked too). Writes ``<out>/agreement.json`` and prints a table.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

FIELDS = (
    "kind",
    "dataset_id",
    "dataset_source_sha256",
    "complete_coverage",
    "observed_runs",
    "required_runs",
    "missing_runs",
    "counts",
    "precision",
    "recall",
    "policy_violations",
    "decisions",
    "scope",
)
DIMS = ("visual_scene", "user_intent", "conversation_state", "social_protocol", "emotional_response")


def _cycle(top: int, act: str = "", interrupt: bool = False) -> dict[str, Any]:
    return {
        "scores": {d: (top if i == 0 else 1) for i, d in enumerate(DIMS)},
        "actions": {"DialogueContext": "", "GestureIntention": act, "LocomotionControl": ""},
        "should_interrupt": interrupt,
    }


def _doc(runs: list[tuple[str, int, list[dict[str, Any]]]]) -> dict[str, Any]:
    return {
        "schema_version": "1.0.0",
        "kind": "cognitive_predictions",
        "runs": [{"session_id": s, "trial": t, "cycles": c} for s, t, c in runs],
    }


def hand_made(src: Path) -> dict[str, dict[str, Any]]:
    truth = {
        s["session_id"]: s["trigger_annotation"]["should_trigger"]
        for s in json.loads(src.read_text(encoding="utf-8"))["sessions"]
    }
    oracle = _doc(
        [
            (sid, t, [_cycle(1), _cycle(5, "point at it")] if pos else [_cycle(1)])
            for sid, pos in truth.items()
            for t in (1, 2, 3)
        ]
    )
    known = _doc(
        [
            (
                sid,
                t,
                [_cycle(3, "nod")]
                if (sid, t) == ("SES-01", 1)
                else [_cycle(4, "wave", interrupt=(sid, t) == ("SES-26", 2))],
            )
            for sid in truth
            for t in (1, 2)
        ]
    )
    return {"oracle": oracle, "known_answer": known}


def authors(evaluator: Path, pred: Path, src: Path, out: Path, partial: bool) -> dict[str, Any] | str:
    with tempfile.TemporaryDirectory(prefix="authors_eval_") as tmp:
        for f in evaluator.glob("*.py"):
            shutil.copy(f, tmp)
        cmd = [
            sys.executable,
            "evaluate_predictions.py",
            str(pred.resolve()),
            "--data",
            str(src.resolve()),
            "--output",
            str(out.resolve()),
            *(["--allow-partial"] if partial else []),
        ]
        run = subprocess.run(cmd, cwd=tmp, capture_output=True, text=True)
    if run.returncode:
        return "refused: " + (run.stderr.strip().splitlines() or ["?"])[-1]
    return json.loads(out.read_text())


def main(argv: list[str]) -> int:
    from proact.bench.__main__ import main as bench
    from proact.bench.official import official_path
    from proact.cli import split_overrides

    args = split_overrides(argv)
    out = Path(args.get("out", "outputs/proactbench_official/agreement"))
    src = official_path(args.get("src", "official"))
    evaluator = Path(args["authors_eval"])
    out.mkdir(parents=True, exist_ok=True)
    assert (
        bench(
            [
                "proactbench",
                f"suite={src}",
                "conditions=heuristic",
                "repeats=3",
                f"out={out / 'run'}",
                "plots=false",
            ]
        )
        == 0
    )
    files = {"heuristic_export": out / "heuristic.json"}
    assert bench(["export-official", f"run={out / 'run'}", f"out={files['heuristic_export']}"]) == 0
    for name, doc in hand_made(src).items():
        files[name] = out / f"{name}.json"
        files[name].write_text(json.dumps(doc) + "\n")
    rows = []
    for name, pred in files.items():
        ours_path = out / f"{name}_score_official.json"
        assert bench(["score-official", f"predictions={pred}", f"suite={src}", f"out={ours_path}"]) == 0
        ours = json.loads(ours_path.read_text())
        theirs = authors(evaluator, pred, src, out / f"{name}_authors.json", partial=False)
        if isinstance(theirs, str):  # their refusal of a partial file; compare their diagnostics
            refusal = theirs
            theirs = authors(evaluator, pred, src, out / f"{name}_authors.json", partial=True)
        else:
            refusal = None
        assert not isinstance(theirs, str), theirs
        same = {k: ours["official"][k] == theirs[k] for k in FIELDS}
        rows.append(
            {
                "file": name,
                "counts": theirs["counts"],
                "precision": theirs["precision"],
                "recall": theirs["recall"],
                "violations": len(theirs["policy_violations"]),
                "runs": f"{theirs['observed_runs']}/{theirs['required_runs']}",
                "authors_refusal": refusal,
                "proact_coverage": ours["coverage"],
                "all_fields_equal": all(same.values()),
                "fields": same,
            }
        )
    (out / "agreement.json").write_text(json.dumps(rows, indent=1) + "\n")
    print(
        "| file | runs | TP FP FN TN | P / R | violations | authors' evaluator without --allow-partial | "
        f"all {len(FIELDS)} fields equal |\n|---|---|---|---|---|---|---|"
    )
    for r in rows:
        c = r["counts"]
        print(
            f"| {r['file']} | {r['runs']} | {c['TP']} {c['FP']} {c['FN']} {c['TN']} | {r['precision']} / "
            f"{r['recall']} | {r['violations']} | {r['authors_refusal'] or 'accepted'} | {r['all_fields_equal']} |"
        )
    return 0 if all(r["all_fields_equal"] for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
