"""The speed harness and ``python -m proact.eval speed`` (tiny config; no timing thresholds)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from proact.errors import ConfigError
from proact.eval import __main__ as eval_main
from proact.eval import speed

REPO = Path(__file__).resolve().parents[2]


def test_cli_features_tiny_run_writes_results_and_report(tmp_path):
    pytest.importorskip("librosa")
    out = tmp_path / "speed"
    cmd = [
        sys.executable,
        "-m",
        "proact.eval",
        "speed",
        "suite=features",
        "duration_s=1.5",
        "rates=[16000]",
        "repeats=1",
        "warmup=0",
        "baseline_window_s=1.0",
        f"out_dir={out}",
        "progress=false",
    ]
    proc = subprocess.run(
        cmd,
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    doc = json.loads((out / "results.json").read_text())
    assert doc["suite"] == "features" and doc["config"]["duration_s"] == 1.5
    assert doc["threads"]["requested"] == 1 and doc["threads"]["blas"] == 1
    assert doc["machine"]["cpu_model"] and doc["machine"]["logical_cores"] >= 1
    rows = doc["result"]["rows"]
    assert [r["mode"] for r in rows] == ["offline", "streaming", "streaming_numpy", "baseline"]
    for r in rows:
        assert r["input_hz"] == 16000 and len(r["samples_wall_s"]) == 1
        assert r["x_realtime_wall"] == pytest.approx(1.5 / r["median_wall_s"])
        assert r["median_cpu_s"] > 0
    per = doc["result"]["per_rate"]["16000"]
    assert per["latency_frames"] == 63 and per["push_cpu_ms_p99"] >= per["push_cpu_ms_p50"] > 0
    report = (out / "REPORT.md").read_text()
    assert "| mode | input_hz |" in report and "| streaming | 16000 |" in report
    assert "## Machine" in report and doc["machine"]["cpu_model"] in report
    assert "> x_realtime = seconds of audio" in report


def test_median_time_counts_calls_and_separates_cpu_from_wall():
    calls = []
    res = speed.median_time(lambda: (calls.append(1), time.sleep(0.02)), repeats=3, warmup=2)
    assert len(calls) == 5 and len(res["samples_s"]) == 3
    assert res["median_s"] == sorted(res["samples_s"])[1] >= 0.02
    assert res["median_cpu_s"] < 0.01  # sleeping holds no CPU
    with pytest.raises(ConfigError):
        speed.median_time(lambda: None, repeats=0)


def test_overrides_and_config_errors(monkeypatch, tmp_path):
    assert speed.parse_overrides(["a=3", "b=[1, 2]", "c=x", "d=false", "e=0.5"]) == {
        "a": 3,
        "b": [1, 2],
        "c": "x",
        "d": False,
        "e": 0.5,
    }
    with pytest.raises(ConfigError, match="key=value"):
        speed.parse_overrides(["repeats"])
    with pytest.raises(ConfigError, match=r"unknown speed suite 'nope'; available: .*features"):
        speed.run_suite("nope")
    monkeypatch.setitem(speed.SUITES, "ghost", "proact.eval.speed_ghost_not_written")
    with pytest.raises(ConfigError, match="'ghost' .* not implemented yet; available: .*features"):
        speed.run_suite("ghost")
    with pytest.raises(ConfigError, match="unknown key.*repeets"):
        speed.run_suite("features", {"repeets": 1, "out_dir": str(tmp_path)})
    with pytest.raises(ConfigError, match="missing suite"):
        speed.main(["repeats=1"])


def test_eval_dispatch(capsys):
    assert eval_main.main(["bogus"]) == 2
    assert "unknown command 'bogus'" in capsys.readouterr().err
    assert eval_main.main(["speed", "suite=nope"]) == 2
    assert "available: " in capsys.readouterr().err
    assert eval_main.main([]) == 0
    assert "speed" in capsys.readouterr().out
    assert eval_main.COMMANDS["motion"] == "proact.eval.motion:main"


def test_machine_info_and_report_rendering():
    info = speed.machine_info()
    assert info["python"] and "numpy" in info["libraries"]
    doc = {
        "suite": "x",
        "started_utc": "t",
        "elapsed_s": 1.0,
        "threads": {"requested": 1},
        "machine": info,
        "config": {"k": 1},
        "result": {
            "rows": [{"a": 1.23456, "b": "p|q", "skip": [1]}],
            "summary": {"ok": True},
            "per": {"r1": {"v": 2.0}},
        },
    }
    md = speed.render_report(doc)
    assert "| a | b |" in md and "| 1.235 | p\\|q |" in md and "- ok: yes" in md
    assert "## per" in md and "| r1 | 2 |" in md


def test_features_suite_defaults_come_from_its_yaml():
    # configs/eval/speed_features.yaml repeats one core fact, the streaming chunk = one frame
    from proact.cli import load_defaults
    from proact.core.constants import FPS
    from proact.eval import speed_features

    assert speed_features.DEFAULTS == load_defaults("eval/speed_features")
    assert speed_features.DEFAULTS["chunk_s"] == 1.0 / FPS


def test_suite_overrides_are_typed_by_the_suite_defaults() -> None:
    from proact.eval.speed import run_suite

    # refused before any timing: a word for a number, a number for a switch
    with pytest.raises(ConfigError, match=r"repeats must be a number \(its default is the integer"):
        run_suite("features", {"repeats": "x"})
    with pytest.raises(ConfigError, match=r"numpy_path is a switch: give true or false, got 1"):
        run_suite("features", {"numpy_path": 1})
