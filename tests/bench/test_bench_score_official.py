"""``score-official``: any cognitive_predictions file by the authors' rule and proact's, coverage
named both ways; repeats other than 3 on official sessions (issue 24). Answers worked out by hand."""

from __future__ import annotations

import json

import pytest

from proact.bench.__main__ import main
from proact.bench.logs import read_log
from proact.bench.official_metrics import log_official_metrics
from tests.bench.test_bench_official import OFFICIAL, _write, fixture, needs_official
from tests.bench.test_bench_official_metrics import cyc, doc


def _score(capsys, tmp_path, predictions, suite, *extra):
    pred = tmp_path / "pred.json"
    pred.write_text(json.dumps(predictions))
    out = tmp_path / "eval.json"
    rc = main(["score-official", f"predictions={pred}", f"suite={suite}", f"out={out}", *extra])
    text = capsys.readouterr()
    return rc, (json.loads(out.read_text()) if rc == 0 else None), text


def test_known_answer_file_on_the_fixture_both_rules_and_both_coverages(tmp_path, capsys):
    """SES-01 t1 TP; t2 blank action FN; SES-02 t1 a placeholder at 4 (official TP, proact not: a
    placeholder is no action); SES-03 t1 turn at 5 (FP both); t2 interrupt at 4 (TN, a violation).
    4 of 9 runs missing: the authors' evaluator refuses it, proact scores the 5 observed."""
    runs = [
        ("SES-01", 1, [cyc(2), cyc(4, gesture="wave")]),
        ("SES-01", 2, [cyc(5, gesture="  ")]),
        ("SES-02", 1, [cyc(4, dialogue="idle attentive")]),
        ("SES-03", 1, [cyc(5, loco="turn left 30deg")]),
        ("SES-03", 2, [cyc(4, interrupt=True)]),
    ]
    rc, res, text = _score(capsys, tmp_path, doc(runs), _write(tmp_path, fixture()))
    assert rc == 0
    off, pro = res["official"], res["proact"]
    assert off["kind"] == "cognitive_evaluation" and off["dataset_id"] == "fixture-3"
    assert off["counts"] == {"TP": 2, "FP": 1, "FN": 1, "TN": 1}
    assert off["precision"] == pytest.approx(2 / 3) and off["recall"] == pytest.approx(2 / 3)
    assert off["observed_runs"] == 5 and off["required_runs"] == 9 and not off["complete_coverage"]
    assert off["missing_runs"] == [["SES-01", 3], ["SES-02", 2], ["SES-02", 3], ["SES-03", 3]]
    assert off["policy_violations"] == [
        {"session_id": "SES-03", "trial": 2, "cycle": 0, "policy": "interruption_requires_score_5"}
    ]
    assert pro["counts"] == {"TP": 1, "FP": 1, "FN": 2, "TN": 1} and not pro["window_applied"]
    assert "refuses" in res["coverage"]["authors"] and "4 of 9" in res["coverage"]["authors"]
    assert "5 observed runs are scored" in res["coverage"]["proact"]
    assert "authors' way" in text.out and "proact's way" in text.out
    # on proact's virtual clock (cycle_s=2): SES-01 t1's trigger ends at 4 s, inside its window
    rc, res2, _ = _score(capsys, tmp_path, doc(runs), _write(tmp_path, fixture()), "cycle_s=2")
    assert res2["proact"]["window_applied"] and "2 s" in res2["proact_window"]


def test_bad_files_are_typed_errors(tmp_path, capsys):
    src = _write(tmp_path, fixture())
    rc, _, text = _score(capsys, tmp_path, {"kind": "protocol_smoke"}, src)
    assert rc == 2 and "not a cognitive_predictions" in text.err
    rc, _, text = _score(capsys, tmp_path, doc([("SES-01", 4, [cyc()])]), src)
    assert rc == 2 and "trial outside 1-3" in text.err
    assert main(["score-official", f"predictions={tmp_path / 'nope.json'}", f"suite={src}"]) == 2
    assert "no such predictions file" in capsys.readouterr().err
    # proact's own suite holds no official sessions: nothing to score against
    rc, _, text = _score(capsys, tmp_path, doc([("SES-01", 1, [cyc()])]), "proactbench_v1")
    assert rc == 2 and "needs official sessions" in text.err


def test_heuristic_export_scores_the_same_as_the_bench(tmp_path, capsys):
    src, run = _write(tmp_path, fixture()), tmp_path / "run"
    assert (
        main(
            ["proactbench", f"suite={src}", "conditions=heuristic", "repeats=3", f"out={run}", "plots=false"]
        )
        == 0
    )
    pred = tmp_path / "heuristic.json"
    assert main(["export-official", f"run={run}", f"out={pred}"]) == 0
    out = tmp_path / "eval.json"
    assert main(["score-official", f"predictions={pred}", f"suite={src}", f"out={out}", "cycle_s=4"]) == 0
    res = json.loads(out.read_text())
    ours = log_official_metrics(read_log(run / "logs" / "heuristic.jsonl"))
    for k in (
        "counts",
        "precision",
        "recall",
        "policy_violations",
        "decisions",
        "complete_coverage",
        "observed_runs",
        "required_runs",
        "missing_runs",
    ):
        assert res["official"][k] == ours["official"][k], k
    # the export's cycles are on the virtual clock at 4 s: proact's in-window reading agrees too
    assert res["proact"]["decisions"] == ours["proact"]["decisions"]


@needs_official
def test_oracle_and_known_answer_files_on_the_official_40(tmp_path, capsys):
    sessions = json.loads(OFFICIAL.read_text(encoding="utf-8"))["sessions"]
    truth = {s["session_id"]: s["trigger_annotation"]["should_trigger"] for s in sessions}
    oracle = doc(
        [
            (sid, t, [cyc(1), cyc(5, gesture="point", dialogue="Look.")] if pos else [cyc(1)])
            for sid, pos in truth.items()
            for t in (1, 2, 3)
        ]
    )
    rc, res, _ = _score(capsys, tmp_path, oracle, OFFICIAL)
    assert rc == 0 and res["official"]["counts"] == {"TP": 90, "FP": 0, "FN": 0, "TN": 30}
    assert res["official"]["precision"] == res["official"]["recall"] == 1.0
    assert res["official"]["complete_coverage"] and res["official"]["required_runs"] == 120
    assert res["coverage"] == {"authors": "complete: all 120 runs", "proact": "complete: all 120 runs"}
    # known answer: every run fires once at 4 with a gesture, trial 3 left out (40 missing): 30 positives x 2
    # trials = 60 hits but
    # SES-01 t1, which acts at 3 (FN + action_below_trigger_threshold); 10 traps x 2 = 20 FP
    known = doc(
        [
            (sid, t, [cyc(3, gesture="nod")] if sid == "SES-01" and t == 1 else [cyc(4, gesture="wave")])
            for sid in truth
            for t in (1, 2)
        ]
    )
    rc, res, _ = _score(capsys, tmp_path, known, OFFICIAL)
    off = res["official"]
    assert off["counts"] == {"TP": 59, "FP": 20, "FN": 1, "TN": 0} and off["observed_runs"] == 80
    assert len(off["missing_runs"]) == 40 and off["policy_violations"] == [
        {"session_id": "SES-01", "trial": 1, "cycle": 0, "policy": "action_below_trigger_threshold"}
    ]
    assert "40 of 120 runs missing" in res["coverage"]["authors"]


def test_repeats_5_on_official_sessions_scores_every_trial_and_keeps_the_logs(tmp_path, capsys):
    src, run = _write(tmp_path, fixture()), tmp_path / "run"
    assert (
        main(
            ["proactbench", f"suite={src}", "conditions=heuristic", "repeats=5", f"out={run}", "plots=false"]
        )
        == 0
    )
    res = json.loads((run / "results.json").read_text())["conditions"]["heuristic"]
    om = res["official_metrics"]
    assert om["official"]["required_runs"] == 15 and om["official"]["complete_coverage"]
    assert sorted({d["trial"] for d in om["official"]["decisions"]}) == [1, 2, 3, 4, 5]
    assert "not comparable" in om["authors_evaluator"]
    capsys.readouterr()
    assert main(["export-official", f"run={run}", f"out={tmp_path / 'p.json'}"]) == 2
    assert "accept trials 1-3 only" in capsys.readouterr().err
    assert main(["rescore", f"logs={run}", f"out={tmp_path / 're'}"]) == 0
    again = json.loads((tmp_path / "re" / "results.json").read_text())["conditions"]["heuristic"]
    assert again["official_metrics"] == om


def test_a_scoring_failure_keeps_the_replayed_logs_rescorable(tmp_path, monkeypatch, caplog):
    import proact.bench.__main__ as cli

    real = cli.score_logs

    def broken(logs, *a, **k):
        raise RuntimeError("a scorer bug")

    monkeypatch.setattr(cli, "score_logs", broken)
    src, run = _write(tmp_path, fixture()), tmp_path / "run"
    with pytest.raises(RuntimeError, match="a scorer bug"):
        main(
            ["proactbench", f"suite={src}", "conditions=heuristic", "repeats=2", f"out={run}", "plots=false"]
        )
    assert (run / "logs" / "heuristic.jsonl").is_file() and not (run / "results.json").exists()
    assert f"rescore logs={run}" in caplog.text
    monkeypatch.setattr(cli, "score_logs", real)
    assert main(["rescore", f"logs={run}", f"out={tmp_path / 're'}"]) == 0
    assert (
        json.loads((tmp_path / "re" / "results.json").read_text())["conditions"]["heuristic"]["n_trials"] == 6
    )
