"""`python -m proact.eval speed suite=cognitive` end to end on a tiny configuration."""

from __future__ import annotations

import json

import pytest

from proact.eval.speed import run_suite


@pytest.mark.slow  # spawns the loopback server process and a 8-minute synthetic session (~16 s here)
def test_speed_cognitive_suite_writes_results_and_plot(tmp_path):
    doc = run_suite(
        "cognitive",
        {
            "out_dir": str(tmp_path),
            "progress": False,
            "session_minutes": 8,
            "token_cycle_s": 60.0,
            "latencies": [[0.05, 0.15]],
            "cycles": 2,
            "warmup": 1,
            "plot_path": str(tmp_path / "tokens.png"),
        },
    )
    res = json.loads((tmp_path / "results.json").read_text())["result"]
    assert (tmp_path / "REPORT.md").read_text().startswith("# Speed: cognitive")
    assert (tmp_path / "tokens.png").stat().st_size > 1000
    full, noenc = res["bounded_context"]["full"], res["bounded_context"]["no_encoder"]
    assert abs(full["change_pct"]) <= 5.0
    assert noenc["minute_8"] > noenc["minute_5"]
    row = res["rows"][0]
    # concurrency: the cycle costs about the slower call, the sequential baseline about the sum
    assert row["concurrent_cycle_s"] < row["sequential_cycle_s"]
    assert row["concurrent_cycle_s"] < 0.15 + 0.05 + 0.1
    assert row["sequential_cycle_s"] >= 0.2
    assert row["replay_cycle_ms"] > 0 and doc["result"]["summary"]["plot"] == str(tmp_path / "tokens.png")
    assert doc["result"]["summary"]["bounded_context_target_met (|full change| <= 5 %)"]
