"""The authors' predictions format: export from proact logs, and their decision metrics in proact.

Constructed prediction documents with answers computed by hand; an export of a real heuristic
replay of a fixture in the official format; refusals.
"""

from __future__ import annotations

import json

import pytest

from proact.bench.__main__ import main
from proact.bench.logs import read_log
from proact.bench.official_metrics import export_predictions, log_official_metrics, official_metrics
from proact.errors import DataError
from tests.bench.test_bench_official import _write, fixture

DIMS = ("visual_scene", "user_intent", "conversation_state", "social_protocol", "emotional_response")


def cyc(top=1, gesture="", dialogue="", loco="", interrupt=None):
    c = {
        "scores": {d: (top if i == 0 else 1) for i, d in enumerate(DIMS)},
        "actions": {"DialogueContext": dialogue, "GestureIntention": gesture, "LocomotionControl": loco},
    }
    if interrupt is not None:
        c["should_interrupt"] = interrupt
    return c


def doc(runs):
    return {
        "schema_version": "1.0.0",
        "kind": "cognitive_predictions",
        "runs": [{"session_id": s, "trial": t, "cycles": cs} for s, t, cs in runs],
    }


TRUTH = {"SES-01": True, "SES-02": True, "SES-03": False}


def test_hand_computed_counts_with_partial_coverage():
    runs = [
        ("SES-01", 1, [cyc(2), cyc(4, gesture="wave")]),  # TP
        ("SES-01", 2, [cyc(5, gesture="   ")]),  # blank action: FN
        ("SES-01", 3, [cyc(3, gesture="wave")]),  # below 4: FN + action_below_trigger_threshold
        ("SES-02", 1, [cyc(4, dialogue="idle attentive")]),  # official: TP (non-blank); proact: placeholder
        ("SES-03", 1, [cyc(5, loco="turn left 30deg", interrupt=True)]),  # FP
        ("SES-03", 2, [cyc(4, interrupt=True)]),  # no action: TN, interruption_requires_score_5
    ]
    m = official_metrics(doc(runs), TRUTH)
    assert m["counts"] == {"TP": 2, "FP": 1, "FN": 2, "TN": 1}
    assert m["precision"] == pytest.approx(2 / 3) and m["recall"] == pytest.approx(2 / 4)
    assert m["observed_runs"] == 6 and m["required_runs"] == 9 and not m["complete_coverage"]
    assert m["missing_runs"] == [["SES-02", 2], ["SES-02", 3], ["SES-03", 3]]
    assert m["policy_violations"] == [
        {"session_id": "SES-01", "trial": 3, "cycle": 0, "policy": "action_below_trigger_threshold"},
        {"session_id": "SES-03", "trial": 2, "cycle": 0, "policy": "interruption_requires_score_5"},
    ]
    # the proact reading of the same runs: placeholders are no action, dialogue only at 5, in-window only
    windows = {"SES-01": (0.0, 10.0), "SES-02": (0.0, 10.0), "SES-03": (5.0, 6.0)}
    ends = {
        ("SES-01", 1): [4.0, 8.0],
        ("SES-01", 2): [4.0],
        ("SES-01", 3): [4.0],
        ("SES-02", 1): [4.0],
        ("SES-03", 1): [4.0],
        ("SES-03", 2): [4.0],
    }
    p = official_metrics(doc(runs), TRUTH, rule="proact", windows=windows, cycle_ends=ends)
    assert p["counts"] == {
        "TP": 1,
        "FP": 0,
        "FN": 3,
        "TN": 2,
    }  # SES-02 placeholder; SES-03's trigger off-window
    assert p["precision"] == 1.0 and p["recall"] == pytest.approx(1 / 4)


def test_bad_documents_are_refused():
    with pytest.raises(DataError, match="cognitive_predictions"):
        official_metrics({"kind": "protocol_smoke", "schema_version": "1.0.0", "runs": []}, TRUTH)
    with pytest.raises(DataError, match="no cycles"):
        official_metrics(doc([("SES-01", 1, [])]), TRUTH)
    with pytest.raises(DataError, match="duplicate"):
        official_metrics(doc([("SES-01", 1, [cyc()]), ("SES-01", 1, [cyc()])]), TRUTH)
    bad = cyc()
    bad["scores"]["user_intent"] = True
    with pytest.raises(DataError, match="integers 1-5"):
        official_metrics(doc([("SES-01", 1, [bad])]), TRUTH)
    with pytest.raises(DataError, match="trial outside"):
        official_metrics(doc([("SES-01", 4, [cyc()])]), TRUTH)


def test_export_of_a_real_replay_and_refusals(tmp_path, capsys):
    src = _write(tmp_path, fixture())
    run = tmp_path / "run"
    assert (
        main(
            [
                "proactbench",
                f"suite={src}",
                "conditions=heuristic,behavioral_only",
                "repeats=3",
                f"out={run}",
                "plots=false",
            ]
        )
        == 0
    )
    out = tmp_path / "predictions.json"
    assert main(["export-official", f"run={run}", "condition=heuristic", f"out={out}"]) == 0
    d = json.loads(out.read_text(encoding="utf-8"))
    assert (
        d["schema_version"] == "1.0.0"
        and d["kind"] == "cognitive_predictions"
        and set(d) == {"schema_version", "kind", "runs"}
    )
    assert sorted((r["session_id"], r["trial"]) for r in d["runs"]) == [
        (s, t) for s in ("SES-01", "SES-02", "SES-03") for t in (1, 2, 3)
    ]
    log = read_log(run / "logs" / "heuristic.jsonl")
    for r in d["runs"]:
        trial = log.trials[(r["session_id"], r["trial"] - 1)]
        assert len(r["cycles"]) == len(trial.cycles) > 0
        for c, lc in zip(r["cycles"], trial.cycles, strict=True):
            assert set(c["scores"]) == set(DIMS) and max(c["scores"].values()) == lc.max_score
            assert c["actions"]["GestureIntention"] == lc.plan["motion_intent"]
            assert c["should_interrupt"] == lc.plan["should_interrupt"]
    # the results carry the same official figures the export gives
    res = json.loads((run / "results.json").read_text())["conditions"]
    ours = res["heuristic"]["official_metrics"]["official"]
    again = official_metrics(d, TRUTH)
    assert ours["counts"] == again["counts"] and ours["decisions"] == again["decisions"]
    assert "refused" in res["behavioral_only"]["official_metrics"]
    capsys.readouterr()
    assert main(["export-official", f"run={run}", "condition=behavioral_only", f"out={out}"]) == 2
    assert "produces no motivation scores" in capsys.readouterr().err
    assert main(["export-official", f"run={run}", f"out={out}"]) == 2  # two conditions: pick one
    # a log of proact's own suite is not an official run
    own = tmp_path / "own"
    assert (
        main(
            [
                "proactbench",
                "cases=hot_kettle_warning",
                "conditions=heuristic",
                "repeats=1",
                f"out={own}",
                "plots=false",
            ]
        )
        == 0
    )
    capsys.readouterr()
    assert main(["export-official", f"run={own}", f"out={out}"]) == 2
    assert "not official sessions" in capsys.readouterr().err


def test_failed_cycles_export_as_observed_no_decision(tmp_path):
    src = _write(tmp_path, fixture())
    run = tmp_path / "run"
    assert (
        main(
            ["proactbench", f"suite={src}", "conditions=heuristic", "repeats=1", f"out={run}", "plots=false"]
        )
        == 0
    )
    path = run / "logs" / "heuristic.jsonl"
    lines = path.read_text().splitlines()
    first = json.loads(lines[1])
    first.update(failed=True, failure="planner: 500", failure_kind="http_500")
    lines[1] = json.dumps(first)
    path.write_text("\n".join(lines) + "\n")
    d = export_predictions(read_log(path))
    c = d["runs"][0]["cycles"][0]
    assert (
        c["scores"] == dict.fromkeys(DIMS, 1) and not any(c["actions"].values()) and not c["should_interrupt"]
    )


def test_llm_condition_raw_plans_show_the_violations_the_policy_corrected(tmp_path):
    """The full condition through the real loopback server and openai SDK, answered by a scripted
    stand-in that breaks both official rules: the raw export lists violations of both kinds, the
    enforced export none, and both give the same official decisions."""
    from proact.bench.scripted import scripted_rule_breaker
    from proact.cognitive.llm.loopback import LLMTestServer

    src, run = _write(tmp_path, fixture()), tmp_path / "run"
    with LLMTestServer(responder=scripted_rule_breaker) as srv:
        assert (
            main(
                [
                    "proactbench",
                    "llm=openai",
                    f"base_url={srv.url}",
                    "model=loopback-test",
                    f"suite={src}",
                    "conditions=full",
                    "repeats=3",
                    f"out={run}",
                    "plots=false",
                    "cycle_s=1",
                ]
            )
            == 0
        )
    log = read_log(run / "logs" / "full.jsonl")
    raw, enforced = (log_official_metrics(log, p)["official"] for p in ("raw", "enforced"))
    assert raw["violation_counts"]["interruption_requires_score_5"] > 0
    assert raw["violation_counts"]["action_below_trigger_threshold"] > 0
    assert enforced["violation_counts"] == {
        "interruption_requires_score_5": 0,
        "action_below_trigger_threshold": 0,
    }
    assert all(
        c.interrupts is False or (c.max_score or 0) >= 5 for t in log.trials.values() for c in t.cycles
    )
