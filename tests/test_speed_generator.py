"""The generator speed suite runs end to end (tiny preset) and its ratios follow from its rows."""

from __future__ import annotations

import json

import pytest

from proact.errors import ConfigError
from proact.eval.speed import run_suite


def test_generator_suite_tiny(tmp_path):
    doc = run_suite("generator", {"preset": "tiny", "steps": 3, "ddim_steps": 12, "repeats": 2, "warmup": 1,
                                  "dtype": ["fp32"], "progress": False, "out_dir": str(tmp_path)})
    saved = json.loads((tmp_path / "results.json").read_text())
    assert (tmp_path / "REPORT.md").read_text().count("ddim") >= 1
    rows = {(r["variant"], r["solver"]): r for r in saved["result"]["rows"]}
    assert set(rows) == {("audio-only", "euler"), ("controlnet", "euler"), ("audio-only", "ddim"),
                         ("controlnet-guided", "euler")}
    assert rows[("audio-only", "ddim")]["steps"] == 12
    s = doc["result"]["summary"]
    fm, cn, dd = (rows[k]["median_ms"] for k in [("audio-only", "euler"), ("controlnet", "euler"), ("audio-only", "ddim")])
    assert s["fp32.fm_vs_ddim_speedup"] == pytest.approx(dd / fm)
    assert s["fp32.controlnet_overhead"] == pytest.approx(cn / fm)
    assert s["fp32.rtf_audio"] == pytest.approx(fm / 1000.0)
    assert s["fp32.guidance_overhead_vs_controlnet"] == pytest.approx(rows[("controlnet-guided", "euler")]["median_ms"] / cn)
    assert saved["machine"]
    # 3 rounds of 1 repeat: later turns start warm (switch_warmup), and the per-round spread of
    # the FM vs DDIM ratio comes from those rounds' samples
    m = saved["measurements"]
    assert all(x["warmup"] == 1 for x in m if "(round 1/3)" not in x["label"])
    e = [x["samples_s"][0] for x in m if x["label"].startswith("fp32 audio-only euler")]
    d = [x["samples_s"][0] for x in m if x["label"].startswith("fp32 audio-only ddim")]
    assert len(e) == len(d) == 3
    assert s["fp32.fm_vs_ddim_round_min"] == pytest.approx(min(b / a for a, b in zip(e, d, strict=True)))
    assert s["fp32.fm_vs_ddim_round_max"] == pytest.approx(max(b / a for a, b in zip(e, d, strict=True)))
    plain = run_suite("generator", {"preset": "tiny", "steps": 3, "ddim_steps": 4, "repeats": 1, "warmup": 0,
                                    "dtype": ["fp32"], "progress": False, "guidance": 1.0,
                                    "out_dir": str(tmp_path / "plain")})
    assert not any(r["variant"] == "controlnet-guided" for r in plain["result"]["rows"])


def test_generator_suite_rejects_bad_config(tmp_path):
    with pytest.raises(ConfigError, match="dtype"):
        run_suite("generator", {"preset": "tiny", "dtype": "int8", "out_dir": str(tmp_path)})
    with pytest.raises(ConfigError, match="unknown"):
        run_suite("generator", {"preset": "tiny", "colour": 1, "out_dir": str(tmp_path)})
