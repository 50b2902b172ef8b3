"""The generator speed suite runs end to end (tiny preset) and its ratios follow from its rows."""

from __future__ import annotations

import json
import re
from typing import Any

import pytest

from proact.errors import ConfigError
from proact.eval.speed import Timer, run_suite

# milliseconds per round (3 rounds) of each (variant, solver): medians 10, 13, 25 and 26 ms
PLANTED_MS = {
    ("audio-only", "euler"): [10.0, 12.0, 8.0],
    ("controlnet", "euler"): [13.0, 13.0, 13.0],
    ("audio-only", "ddim"): [25.0, 24.0, 30.0],
    ("controlnet-guided", "euler"): [26.0, 26.0, 26.0],
    ("audio-guided", "euler"): [12.0, 12.0, 12.0],
}
_LABEL = re.compile(r"^(\S+) (\S+) (\w+)-\d+ \S+ \(round (\d+)/\d+\)$")


class PlantedTimer(Timer):
    """Runs each timed chunk once (the real network), but reports the planted duration for
    its (variant, solver, round), so every figure of the summary is known in advance."""

    def median_time(self, fn: Any, repeats: int = 5, warmup: int = 1, label: str = "") -> dict[str, Any]:
        fn()
        m = _LABEL.match(label)
        assert m, label
        t = PLANTED_MS[(m.group(2), m.group(3))][int(m.group(4)) - 1] / 1e3
        rec = {
            "label": label,
            "repeats": repeats,
            "warmup": warmup,
            "median_s": t,
            "median_cpu_s": t,
            "samples_s": [t] * repeats,
            "samples_cpu_s": [t] * repeats,
        }
        self.records.append(rec)
        return rec


def test_generator_suite_tiny(tmp_path):
    doc = run_suite(
        "generator",
        {
            "preset": "tiny",
            "steps": 3,
            "ddim_steps": 12,
            "repeats": 2,
            "warmup": 1,
            "dtype": ["fp32"],
            "progress": False,
            "out_dir": str(tmp_path),
        },
    )
    saved = json.loads((tmp_path / "results.json").read_text())
    assert (tmp_path / "REPORT.md").read_text().count("ddim") >= 1
    rows = {(r["variant"], r["solver"]): r for r in saved["result"]["rows"]}
    assert set(rows) == {
        ("audio-only", "euler"),
        ("controlnet", "euler"),
        ("audio-only", "ddim"),
        ("controlnet-guided", "euler"),
        ("audio-guided", "euler"),
    }
    assert rows[("audio-only", "ddim")]["steps"] == 12
    s = doc["result"]["summary"]
    # the ratios' arithmetic is checked on planted timings (test_summary_ratios_from_planted_timings);
    # here: a real run fills every one of them
    for k in (
        "fm_vs_ddim_speedup",
        "controlnet_overhead",
        "rtf_audio",
        "guidance_overhead_vs_controlnet",
        "audio_guidance_overhead",
    ):
        assert s[f"fp32.{k}"] > 0, k
    assert saved["machine"]
    # 3 rounds of 1 repeat: later turns start warm (switch_warmup), and the per-round spread of
    # the FM vs DDIM ratio comes from those rounds' samples
    m = saved["measurements"]
    assert all(x["warmup"] == 1 for x in m if "(round 1/3)" not in x["label"])
    e = [x["samples_s"][0] for x in m if x["label"].startswith("fp32 audio-only euler")]
    d = [x["samples_s"][0] for x in m if x["label"].startswith("fp32 audio-only ddim")]
    assert len(e) == len(d) == 3
    assert s["fp32.fm_vs_ddim_round_min"] <= s["fp32.fm_vs_ddim_round_max"]
    plain = run_suite(
        "generator",
        {
            "preset": "tiny",
            "steps": 3,
            "ddim_steps": 4,
            "repeats": 1,
            "warmup": 0,
            "dtype": ["fp32"],
            "progress": False,
            "guidance": 1.0,
            "audio_guidance": 1.0,
            "out_dir": str(tmp_path / "plain"),
        },
    )
    assert not any(r["variant"].endswith("-guided") for r in plain["result"]["rows"])


def test_summary_ratios_from_planted_timings():
    """Medians 10 ms (FM), 13 ms (ControlNet), 25 ms (DDIM), 26 ms (guided) per 1 s chunk must
    read as a 2.5x FM vs DDIM speedup, 1.3x ControlNet overhead, 2.0x guidance overhead and
    RTF 0.010; the per-round FM vs DDIM ratios are 25/10, 24/12, 30/8."""
    from proact.eval import speed_generator as sg

    cfg = {
        **sg.DEFAULTS,
        "preset": "tiny",
        "steps": 2,
        "ddim_steps": 3,
        "repeats": 3,
        "rounds": 3,
        "warmup": 0,
        "switch_warmup": 0,
        "dtype": ["fp32"],
        "torch_threads": 1,
    }
    res = sg.run(cfg, PlantedTimer(progress=False, threads=1))
    rows = {(r["variant"], r["solver"]): r for r in res["rows"]}
    assert {k: r["median_ms"] for k, r in rows.items()} == pytest.approx(
        {
            ("audio-only", "euler"): 10.0,
            ("controlnet", "euler"): 13.0,
            ("audio-only", "ddim"): 25.0,
            ("controlnet-guided", "euler"): 26.0,
            ("audio-guided", "euler"): 12.0,
        }
    )
    s = res["summary"]
    assert s["T_motion_s"] == pytest.approx(1.0)
    assert s["fp32.fm_vs_ddim_speedup"] == pytest.approx(2.5)
    assert s["fp32.controlnet_overhead"] == pytest.approx(1.3)
    assert s["fp32.guidance_overhead_vs_controlnet"] == pytest.approx(2.0)
    assert s["fp32.rtf_audio"] == pytest.approx(0.010)
    assert s["fp32.rtf_controlnet_guided"] == pytest.approx(0.026)
    assert s["fp32.audio_guidance_overhead"] == pytest.approx(1.2)
    assert s["fp32.rtf_audio_guided"] == pytest.approx(0.012) and s["fp32.meets_rtf_audio_guided"] is True
    assert s["fp32.fm_vs_ddim_round_min"] == pytest.approx(2.0)
    assert s["fp32.fm_vs_ddim_round_max"] == pytest.approx(3.75)
    # the targets (RTF <= 0.20, FM vs DDIM >= 3.8) are read against those figures
    assert s["fp32.meets_rtf_audio"] is True and s["fp32.meets_fm_vs_ddim"] is False


def test_generator_suite_rejects_bad_config(tmp_path):
    with pytest.raises(ConfigError, match="dtype"):
        run_suite("generator", {"preset": "tiny", "dtype": "int8", "out_dir": str(tmp_path)})
    with pytest.raises(ConfigError, match="unknown"):
        run_suite("generator", {"preset": "tiny", "colour": 1, "out_dir": str(tmp_path)})


def test_rows_time_the_streaming_generator_and_the_paper_like_row(tmp_path):
    """Rows carry the run's preset; the like-for-like row runs its own preset, window and full
    prefix attention; every chunk is a StreamingGenerator step (its monitor counts them)."""
    from proact.eval import speed_generator as sg

    seen: list[Any] = []
    real = sg._StreamChunk.__init__

    def spy(self, *args, **kw):
        real(self, *args, **kw)
        seen.append(self)

    cfg = {
        **sg.DEFAULTS,
        "preset": "tiny",
        "steps": 2,
        "ddim_steps": 3,
        "repeats": 1,
        "rounds": 1,
        "warmup": 0,
        "dtype": ["fp32"],
        "torch_threads": 1,
        "paper_row": True,
        "paper_preset": "tiny",
        "paper_window": 40,
        "paper_overlap": 10,
    }
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(sg._StreamChunk, "__init__", spy)
        res = sg.run(cfg, Timer(progress=False, threads=1))
    rows = res["rows"]
    assert {r["preset"] for r in rows} == {"tiny"} and res["summary"]["preset"] == "tiny"
    paper = [r for r in rows if r["setting"] == "paper-like"]
    assert {(r["variant"], r["window"], r["overlap"]) for r in paper} == {
        ("audio-only", 40, 10),
        ("controlnet", 40, 10),
    }
    assert [g.gen.cfg.prefix_attention for g in seen if g.gen.window == 40] == ["full", "full"]
    assert all(g.gen.cfg.prefix_attention == "isolated" for g in seen if g.gen.window != 40)
    assert all(g.gen.monitor.chunks == 1 for g in seen)  # one timed step each, through the generator
    s = res["summary"]
    assert s["fp32.paper_like_ms_audio"] == pytest.approx(paper[0]["median_ms"])
    assert s["fp32.paper_rtx4090_ms_audio"] == 425.0 and s["fp32.paper_rtx4090_ms_controlnet"] == 648.0
    assert "median_cpu_ms" in res["columns"] and "median_gpu_ms" not in res["columns"]
    assert all(len(r["round_ms"]) == 1 for r in rows)


def test_verdicts_read_the_gpu_targets_on_cuda_and_the_cpu_targets_on_the_cpu():
    from proact.eval import speed_generator as sg

    # 14 ms audio-only, 26 ms with the ControlNet per 1 s chunk: both far inside the CPU's
    # RTF targets, but the ControlNet misses the GPU's 25 ms
    s = {
        "ms_audio": 14.0,
        "ms_controlnet": 26.0,
        "rtf_audio": 0.014,
        "rtf_controlnet": 0.026,
        "controlnet_overhead": 26.0 / 14.0,
        "fm_vs_ddim_speedup": 4.0,
    }
    gpu = sg.verdicts(s, sg.DEFAULTS, cuda=True)
    assert gpu == {
        "meets_ms_audio_gpu": True,
        "meets_ms_controlnet_gpu": False,
        "meets_cn_overhead_gpu": False,
        "meets_fm_vs_ddim": True,
    }
    cpu = sg.verdicts(s, sg.DEFAULTS, cuda=False)
    assert cpu == {"meets_rtf_audio": True, "meets_rtf_controlnet": True, "meets_fm_vs_ddim": True}
    assert sg.verdicts({**s, "ms_audio": 15.5}, sg.DEFAULTS, cuda=True)["meets_ms_audio_gpu"] is False


def test_cuda_only_settings_are_refused_clearly(tmp_path):
    with pytest.raises(ConfigError, match="batch 1"):
        run_suite("generator", {"preset": "tiny", "batch": 2, "out_dir": str(tmp_path)})
    import torch

    if not torch.cuda.is_available():
        with pytest.raises(ConfigError, match="no CUDA device"):
            run_suite("generator", {"preset": "tiny", "device": "cuda", "out_dir": str(tmp_path)})
    with pytest.raises(ConfigError, match="paper_row"):
        run_suite("generator", {"preset": "tiny", "paper_row": "sometimes", "out_dir": str(tmp_path)})
