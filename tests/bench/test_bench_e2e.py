"""End to end through the real CLI: heuristic baseline, rescoring, ratings, and cassettes
recorded against the real loopback OpenAI-compatible server, then replayed without it."""

from __future__ import annotations

import asyncio
import csv
import json
from pathlib import Path

import pytest

from proact.bench.__main__ import main
from proact.bench.cases import load_suite
from proact.bench.logs import read_log
from proact.bench.replay import ReplayConfig, replay_suite
from proact.bench.scoring import score_log

PAIRS = "bag_reminder,fake_leaving,hot_kettle_warning"


def _conditions(path: Path) -> dict:
    res = json.loads((path / "results.json").read_text())
    return res["conditions"]


@pytest.fixture(scope="module")
def heuristic_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "run"
    rc = main(["proactbench", f"cases={PAIRS}", "repeats=3", f"out={out}", "llm=none"])
    assert rc == 0
    return out


def test_heuristic_end_to_end_writes_everything(heuristic_run, capsys):
    out = heuristic_run
    for f in (
        "results.json",
        "REPORT.md",
        "run.json",
        "annotation_sheet.csv",
        "logs/heuristic.jsonl",
        "logs/behavioral_only.jsonl",
        "plots/scores_heuristic.png",
        "plots/scores_behavioral_only.png",
    ):
        assert (out / f).is_file(), f
    conds = _conditions(out)
    assert set(conds) == {"heuristic", "behavioral_only"}
    for m in conds.values():
        assert m["TP"] + m["FN"] == 2 * 3 and m["FP"] + m["TN"] == 1 * 3
        assert m["n_trials"] == 9 and len(m["trials"]) == 9
    b = conds["behavioral_only"]
    assert b["TP"] == 0 and b["FP"] == 0 and b["precision"] is None and b["latency_s"] == 10.0
    # the pipeline can score a hit: the rule baseline reacts to the steaming kettle in its window
    assert conds["heuristic"]["TP"] >= 1
    report = (out / "REPORT.md").read_text()
    assert "| Heuristic (no LLM) |" in report and "Fake leaving / Bag reminder" in report


def test_no_model_prints_how_to_point_at_one(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("PROACT_LLM_MODEL", raising=False)
    monkeypatch.delenv("PROACT_LLM_BASE_URL", raising=False)
    assert (
        main(["proactbench", "cases=hot_kettle_warning", "repeats=1", f"out={tmp_path}", "plots=false"]) == 0
    )
    text = capsys.readouterr().out
    assert "PROACT_LLM_BASE_URL" in text and "PROACT_LLM_MODEL" in text
    assert main(["proactbench", "conditions=full", "cases=hot_kettle_warning", f"out={tmp_path}"]) == 2
    assert "need a model" in capsys.readouterr().err


def test_rescore_equals_original(heuristic_run, tmp_path, capsys):
    assert main(["rescore", f"logs={heuristic_run}", f"out={tmp_path}"]) == 0
    assert _conditions(tmp_path) == _conditions(heuristic_run)
    assert "changed in the suite" not in capsys.readouterr().out
    # a log recorded against an older version of a case is still scored, with a note
    src = heuristic_run / "logs" / "heuristic.jsonl"
    lines = src.read_text().splitlines()
    head = json.loads(lines[0])
    head["cases"]["fake_leaving"]["version"] = 0
    old = tmp_path / "old.jsonl"
    old.write_text("\n".join([json.dumps(head)] + lines[1:]) + "\n")
    assert main(["rescore", f"logs={old}", f"out={tmp_path / 'old'}"]) == 0
    assert "changed in the suite since these logs were recorded" in capsys.readouterr().out
    assert _conditions(tmp_path / "old")["heuristic"]["TP"] == _conditions(heuristic_run)["heuristic"]["TP"]


def test_same_inputs_give_identical_logs(heuristic_run, tmp_path):
    assert (
        main(
            [
                "proactbench",
                f"cases={PAIRS}",
                "repeats=3",
                f"out={tmp_path}",
                "llm=none",
                "plots=false",
                "concurrency=2",
            ]
        )
        == 0
    )
    for name in ("heuristic.jsonl", "behavioral_only.jsonl"):
        assert (tmp_path / "logs" / name).read_bytes() == (heuristic_run / "logs" / name).read_bytes()


def test_annotation_sheet_round_trip(heuristic_run, tmp_path):
    import shutil

    run = tmp_path / "run"
    shutil.copytree(heuristic_run, run)
    rows = list(csv.DictReader((run / "annotation_sheet.csv").open()))
    assert len(rows) == 18
    for i, row in enumerate(rows):  # two annotators' worth of ratings, made up for the arithmetic
        row.update(
            gesture=str(1 + i % 5),
            dialogue="4",
            locomotion="",
            overall="3" if row["condition"] == "heuristic" else "2",
            matches_expected="y" if row["outcome"] in ("TP", "TN") else "n",
            annotator="a1",
        )
    sheet = tmp_path / "filled.csv"
    with sheet.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    assert main(["import-ratings", f"sheet={sheet}", f"results={run}"]) == 0
    conds = _conditions(run)
    h = [r for r in rows if r["condition"] == "heuristic"]
    r = conds["heuristic"]["ratings"]
    assert r["gesture"] == pytest.approx(sum(int(x["gesture"]) for x in h) / len(h))
    assert r["dialogue"] == 4 and r["overall"] == 3 and r["locomotion"] is None
    fails = sum(x["matches_expected"] == "n" for x in h) / len(h)
    assert r["annotated_failure_rate"] == pytest.approx(fails)
    assert r["annotated_failure_rate"] == pytest.approx(conds["heuristic"]["decision_failure_rate"])
    assert "| 4.00 |" in (run / "REPORT.md").read_text()
    rows[0]["overall"] = "7"
    with sheet.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    assert main(["import-ratings", f"sheet={sheet}", f"results={run}"]) == 2


# ----------------------------------------------------------------------------- loopback + cassettes

LLM_CASES = "hot_kettle_warning"
LLM_CONDS = "full,no_motivation,direct_llm,no_encoder"
SECRET = "sk-test-DO-NOT-LEAK-4242"


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    from proact.bench.scripted import scripted_responder
    from proact.cognitive.llm.loopback import LLMTestServer

    root = tmp_path_factory.mktemp("llm")
    mp = pytest.MonkeyPatch()
    mp.setenv("OPENAI_API_KEY", SECRET)
    try:
        with LLMTestServer(responder=scripted_responder) as srv:
            rc = main(
                [
                    "proactbench",
                    "llm=openai",
                    f"base_url={srv.url}",
                    "model=loopback-test",
                    f"cassette={root / 'cas'}",
                    "cassette_mode=record",
                    f"cases={LLM_CASES}",
                    "repeats=2",
                    f"conditions={LLM_CONDS}",
                    f"out={root / 'rec'}",
                    "plots=false",
                    "cycle_s=20",
                ]
            )
            n_requests = len(srv.requests)
            auth = (
                {r.get("headers", {}).get("Authorization", "") for r in srv.requests}
                if srv.requests and isinstance(srv.requests[0], dict)
                else set()
            )
    finally:
        mp.undo()
    assert rc == 0
    return root, n_requests, auth


def _cycle_lines(path: Path) -> list[str]:
    return path.read_text().splitlines()[1:]


def test_replay_from_cassette_without_server(recorded, tmp_path):
    root, n_requests, _ = recorded
    assert n_requests > 0
    assert (
        main(
            [
                "proactbench",
                "llm=replay",
                f"cassette={root / 'cas'}",
                f"cases={LLM_CASES}",
                "repeats=2",
                f"conditions={LLM_CONDS}",
                f"out={tmp_path}",
                "plots=false",
                "cycle_s=20",
            ]
        )
        == 0
    )
    for cond in LLM_CONDS.split(","):
        rec = root / "rec" / "logs" / f"{cond}.jsonl"
        rep = tmp_path / "logs" / f"{cond}.jsonl"
        assert _cycle_lines(rep) == _cycle_lines(rec), cond
    a, b = _conditions(root / "rec"), _conditions(tmp_path)
    for cond in a:
        a[cond].pop("backend"), b[cond].pop("backend")
    assert a == b

    # tokens per cycle over session time: the uncompressed history grows, the memory bank does not
    def growth(cond):
        bins = b[cond]["tokens_per_cycle"]["bins"]
        return bins[-1]["mean"] - bins[1]["mean"]

    assert growth("no_encoder") > 0 and growth("no_encoder") > 2 * abs(growth("full"))
    # the scripted responder acts on some cycles, so the LLM path really produced actions
    log = read_log(tmp_path / "logs" / "full.jsonl")
    assert any(c.action for t in log.trials.values() for c in t.cycles)
    assert all(c.tokens is not None and c.tokens.prompt > 0 for t in log.trials.values() for c in t.cycles)


def test_strict_replay_miss_is_an_error(recorded, tmp_path, capsys):
    root, _, _ = recorded
    rc = main(
        [
            "proactbench",
            "llm=replay",
            f"cassette={root / 'cas'}",
            "cases=bag_reminder",
            "repeats=1",
            "conditions=full",
            f"out={tmp_path}",
            "plots=false",
        ]
    )
    assert rc == 2 and "cassette" in capsys.readouterr().err.lower()


def test_key_never_written(recorded):
    root, _, _ = recorded
    for f in root.rglob("*"):
        if f.is_file():
            assert SECRET not in f.read_text(errors="ignore"), f


def test_failed_llm_cycles_are_counted_not_fatal(tmp_path):
    from proact.bench.scripted import scripted_responder
    from proact.cognitive.llm.loopback import LLMTestServer
    from proact.cognitive.llm.openai_backend import OpenAIBackend

    cases = load_suite(ids=["hot_kettle_warning"])
    cfg = ReplayConfig(conditions=["full"], repeats=1, concurrency=1)
    with LLMTestServer(responder=scripted_responder) as srv:
        backend = OpenAIBackend(model="loopback-test", base_url=srv.url, max_retries=0, timeout_s=5)
        srv.fail_next("500", n=2, schema="behavior_plan")
        srv.fail_next("malformed_json", n=1, schema="behavior_plan")
        trials, _ = asyncio.run(replay_suite(cases, cfg, lambda c, i, r: backend))
    from proact.bench.replay import write_logs

    (path,) = write_logs(tmp_path, trials, cases, cfg, {"kind": "openai"}, "proactbench_v1")
    m = score_log(read_log(path))
    assert m["failed_cycles"] == 3 and m["n_cycles"] == 20
    assert m["system_failure_rate"] == pytest.approx(3 / 20)


def test_cases_replay_in_parallel_under_the_limit():
    from proact.bench.scripted import scripted_responder
    from proact.cognitive.llm.loopback import LLMTestServer
    from proact.cognitive.llm.openai_backend import OpenAIBackend

    cases = load_suite(
        ids=["hot_kettle_warning", "trip_hazard_cable", "celebrate_success", "farewell_departing_user"]
    )
    cfg = ReplayConfig(conditions=["full"], repeats=1, concurrency=2, cycle_s=20.0)
    with LLMTestServer(responder=scripted_responder, latency=0.05) as srv:
        backend = OpenAIBackend(model="loopback-test", base_url=srv.url, max_retries=0, timeout_s=5)
        trials, timing = asyncio.run(replay_suite(cases, cfg, lambda c, i, r: backend))
    assert timing["max_tasks_in_flight"] == 2  # parallel, and never above the semaphore
    assert sorted(t.case for t in trials["full"]) == sorted(c.id for c in cases)


def test_validate_and_schema_commands(tmp_path, capsys):
    assert main(["validate"]) == 0
    assert "40 cases valid (30 positive, 10 traps)" in capsys.readouterr().out
    assert main(["schema", f"out={tmp_path / 's.json'}"]) == 0
    assert json.loads((tmp_path / "s.json").read_text())["properties"]["decision"]
    assert main(["proactbench", "repeats=0", f"out={tmp_path}"]) == 2
    assert main(["nonsense"]) == 2


@pytest.mark.slow
def test_replay_40_cases_3_repeats_from_cassette_within_60s(tmp_path):
    """The replay-speed target, end to end (records ~6,000 loopback requests first: minutes)."""
    import subprocess
    import sys

    script = Path(__file__).resolve().parents[2] / "experiments" / "proactbench_ablation" / "replay_timing.py"
    proc = subprocess.run(
        [sys.executable, str(script), "conditions=full", f"out={tmp_path}"], capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    res = json.loads((tmp_path / "results.json").read_text())
    assert res["replay_logs_identical_to_recording"] is True
    assert res["command_wall_s"] <= 60.0, res


def test_model_free_conditions_beside_llm_ones_replay_strictly(tmp_path):
    """A strict replay gives heuristic/behavioral_only no backend: no cassette is looked up for them
    (it used to fail on heuristic/<case>.json, a file a recording never writes)."""
    from proact.bench.scripted import scripted_responder
    from proact.cognitive.llm.loopback import LLMTestServer

    conds = "full,heuristic,behavioral_only"
    with LLMTestServer(responder=scripted_responder) as srv:
        assert (
            main(
                [
                    "proactbench",
                    "llm=openai",
                    f"base_url={srv.url}",
                    "model=loopback-test",
                    f"cassette={tmp_path / 'cas'}",
                    "cassette_mode=record",
                    "cases=hot_kettle_warning",
                    "repeats=1",
                    f"conditions={conds}",
                    f"out={tmp_path / 'rec'}",
                    "plots=false",
                ]
            )
            == 0
        )
    assert sorted(p.name for p in (tmp_path / "cas").iterdir()) == ["cassette.json", "full"]
    assert (
        main(
            [
                "proactbench",
                "llm=replay",
                f"cassette={tmp_path / 'cas'}",
                "cases=hot_kettle_warning",
                "repeats=1",
                f"conditions={conds}",
                f"out={tmp_path / 'rep'}",
                "plots=false",
            ]
        )
        == 0
    )
    for c in conds.split(","):
        rec, rep = (
            (tmp_path / d / "logs" / f"{c}.jsonl").read_text().splitlines()[1:] for d in ("rec", "rep")
        )
        assert rec == rep and rec, c


@pytest.mark.slow
def test_replay_official_40_every_condition_3_trials_within_60s(tmp_path):
    """The issue-14 target: the authors' 40 sessions x every condition x 3 trials, recorded once
    against the loopback server, then replayed strictly from the cassettes in <= 60 s."""
    import subprocess
    import sys

    from tests.bench.test_bench_official import OFFICIAL

    if not OFFICIAL.is_file():
        pytest.skip(f"official ProActBench not present at {OFFICIAL}")
    script = Path(__file__).resolve().parents[2] / "experiments" / "proactbench_ablation" / "replay_timing.py"
    proc = subprocess.run(
        [sys.executable, str(script), "conditions=all", "suite=official", f"out={tmp_path}"],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    res = json.loads((tmp_path / "results.json").read_text())
    assert len(res["conditions"]) == 7 and res["replay_logs_identical_to_recording"] is True
    assert res["command_wall_s"] <= 60.0, res
