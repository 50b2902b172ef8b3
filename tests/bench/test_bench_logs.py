"""Bench logs written before the typed log models still read and rescore to the same scores.

``tests/data/bench_log_v1/full.jsonl`` is a real log the bench wrote in format
``proactbench-log/1`` (condition full, loopback server with the scripted responder,
cases bag_reminder, fake_leaving and hot_kettle_warning, one repeat, cycle_s=8);
``expected_scores.json`` is what ``rescore`` computed from it with the code of that time.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from proact.bench.log_schema import LOG_FORMAT, LOG_FORMATS, SCHEMA_VERSION, LoggedCycle
from proact.bench.logs import read_log, write_log
from proact.bench.scoring import score_logs
from proact.errors import DataError

DATA = Path(__file__).parents[1] / "data" / "bench_log_v1"


def _expected() -> dict:
    return json.loads((DATA / "expected_scores.json").read_text())["conditions"]


def _as_then(now: object, then: object) -> object:
    """``now`` restricted to the keys ``then`` had: metrics added since (right behaviour, issue 14)
    are new keys; every old key must keep its old value."""
    if isinstance(now, dict) and isinstance(then, dict):
        return {k: _as_then(now[k], v) if k in now else "<missing>" for k, v in then.items()}
    if isinstance(now, list) and isinstance(then, list) and len(now) == len(then):
        return [_as_then(a, b) for a, b in zip(now, then, strict=True)]
    return now


def test_v1_log_rescores_to_the_scores_it_had_when_written():
    results = score_logs([read_log(DATA / "full.jsonl")])
    expected = _expected()
    # the fixture is worth keeping only if it exercises hits, a false alarm and a trap
    full = expected["full"]
    assert full["TP"] >= 1 and full["FP"] >= 1 and full["n_trials"] == 3
    assert _as_then(json.loads(json.dumps(results["conditions"])), expected) == expected


def test_v1_log_reads_into_the_typed_records():
    log = read_log(DATA / "full.jsonl")
    assert log.header.schema_version == 1 and log.header.log_format == LOG_FORMATS[1]
    assert set(log.cases) == {"bag_reminder", "fake_leaving", "hot_kettle_warning"}
    assert (
        log.cases["fake_leaving"].polarity == "negative"
        and log.cases["fake_leaving"].paired_with == "bag_reminder"
    )
    cycles = [c for t in log.trials.values() for c in t.cycles]
    assert all(isinstance(c, LoggedCycle) for c in cycles) and len(cycles) > 10
    assert any(c.action for c in cycles) and all(c.tokens is not None and c.tokens.prompt > 0 for c in cycles)


def test_v1_rewritten_as_current_version_keeps_every_cycle_and_score(tmp_path):
    old = read_log(DATA / "full.jsonl")
    path = write_log(tmp_path / "full.jsonl", old.header.model_dump(), old.trials.values())
    head = json.loads(path.read_text().splitlines()[0])
    assert (
        head["log_format"] == LOG_FORMAT == LOG_FORMATS[SCHEMA_VERSION]
        and head["schema_version"] == SCHEMA_VERSION
    )
    # the cycle and trial lines are byte for byte those of the version-1 file
    assert path.read_text().splitlines()[1:] == (DATA / "full.jsonl").read_text().splitlines()[1:]
    new = read_log(path)
    assert new.header.schema_version == SCHEMA_VERSION
    assert _as_then(json.loads(json.dumps(score_logs([new])["conditions"])), _expected()) == _expected()


def _lines(tmp_path) -> list[str]:
    old = read_log(DATA / "full.jsonl")
    return (
        write_log(tmp_path / "ok.jsonl", old.header.model_dump(), old.trials.values())
        .read_text()
        .splitlines()
    )


def test_bad_records_name_the_file_line_and_field(tmp_path):
    lines = _lines(tmp_path)
    bad = tmp_path / "bad.jsonl"
    head = json.loads(lines[0])
    head["schema_version"] = 1  # a version-2 format claiming version 1
    bad.write_text(json.dumps(head) + "\n")
    with pytest.raises(DataError, match="bad.jsonl.*schema_version 1 does not match"):
        read_log(bad)
    cyc = json.loads(lines[1])
    cyc["max_score"] = "high"
    bad.write_text("\n".join([lines[0], json.dumps(cyc), *lines[2:]]) + "\n")
    with pytest.raises(DataError, match="bad.jsonl.*line 2: bad cycle record: max_score"):
        read_log(bad)
    cyc = json.loads(lines[1])
    cyc["surprise"] = 1
    bad.write_text("\n".join([lines[0], json.dumps(cyc), *lines[2:]]) + "\n")
    with pytest.raises(DataError, match="line 2: bad cycle record: surprise"):
        read_log(bad)
    head = json.loads(lines[0])
    head["cases"]["bag_reminder"]["polarity"] = "maybe"
    bad.write_text(json.dumps(head) + "\n")
    with pytest.raises(DataError, match="line 1: bad header: cases.bag_reminder.polarity"):
        read_log(bad)


def test_v4_logs_should_interrupt_as_its_own_field_and_v3_still_reads(tmp_path):
    from proact.bench.__main__ import main
    from tests.bench.test_bench_official import _write, fixture

    run = tmp_path / "run"
    assert (
        main(
            [
                "proactbench",
                f"suite={_write(tmp_path, fixture())}",
                "conditions=heuristic",
                "repeats=1",
                f"out={run}",
                "plots=false",
            ]
        )
        == 0
    )
    path = run / "logs" / "heuristic.jsonl"
    lines = [json.loads(x) for x in path.read_text().splitlines()]
    cycles = [x for x in lines if x.get("type") == "cycle"]
    assert lines[0]["schema_version"] == 5 and cycles  # 5: the header cases add expected (issue 24)
    assert all(c["should_interrupt"] is c["plan"]["should_interrupt"] for c in cycles)
    # the same log as version 3 wrote it: no field; it reads, and falls back to the enforced plan
    lines[0].update(schema_version=3, log_format=LOG_FORMATS[3])
    for c in cycles:
        del c["should_interrupt"]
        c["plan"]["should_interrupt"] = c["k"] == 0  # distinguishable: only cycle 0 interrupts
    old = tmp_path / "v3.jsonl"
    old.write_text("".join(json.dumps(x) + "\n" for x in lines))
    log = read_log(old)
    got = [(c.should_interrupt, c.interrupts) for t in log.trials.values() for c in t.cycles]
    assert got == [(None, c["k"] == 0) for c in cycles]
