"""Bench logs written before the typed log models still read and rescore to the same scores.

``tests/data/bench_log_v1/full.jsonl`` is a real log the bench wrote in format
``proactbench-log/1`` (condition full, loopback server with the scripted responder,
cases bag_reminder, fake_leaving and hot_kettle_warning, one repeat, cycle_s=8);
``expected_scores.json`` is what ``rescore`` computed from it with the code of that time.
"""

from __future__ import annotations

import json
from pathlib import Path

from proact.bench.logs import read_log
from proact.bench.scoring import score_logs

DATA = Path(__file__).parent / "data" / "bench_log_v1"


def _expected() -> dict:
    return json.loads((DATA / "expected_scores.json").read_text())["conditions"]


def test_v1_log_rescores_to_the_scores_it_had_when_written():
    results = score_logs([read_log(DATA / "full.jsonl")])
    expected = _expected()
    # the fixture is worth keeping only if it exercises hits, a false alarm and a trap
    full = expected["full"]
    assert full["TP"] >= 1 and full["FP"] >= 1 and full["n_trials"] == 3
    assert json.loads(json.dumps(results["conditions"])) == expected
