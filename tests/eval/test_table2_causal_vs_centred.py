"""experiments/table2_motion/causal_vs_centred.py: the agreement rule on planted results."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from proact.errors import ConfigError

REPO = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location(
    "causal_vs_centred", REPO / "experiments" / "table2_motion" / "causal_vs_centred.py"
)
cvc = importlib.util.module_from_spec(spec)
spec.loader.exec_module(cvc)


def _fig(values: list[float]) -> dict:
    mean = sum(values) / len(values)
    std = (sum((v - mean) ** 2 for v in values) / len(values)) ** 0.5
    return {"per_seed": values, "mean": mean, "std": std, "n": len(values)}


def _results(speed: list[float], stress: list[float], seeds: int = 3) -> dict:
    audio = {"speed_corr": _fig(speed), "beat_align_stress": _fig(stress), "fgd": _fig([1.0] * len(speed))}
    return {
        "config": {"seeds": seeds, "steps": 50, "window": 60, "overlap": 30, "max_clips": 0},
        "corpus": {"test_clips": 14},
        "systems": {"backbone": {"audio": audio}},
    }


def test_agreement_within_one_std_passes_and_a_shift_fails(tmp_path: Path) -> None:
    base = _results([0.30, 0.32, 0.34], [0.50, 0.52, 0.54])
    near = _results([0.31, 0.33, 0.35], [0.51, 0.53, 0.55])  # shifted by 0.01 < std 0.016
    far = _results([0.40, 0.42, 0.44], [0.51, 0.53, 0.55])  # speed shifted by 0.10
    assert cvc.compare(near, base)["passed"] is True
    res = cvc.compare(far, base)
    assert res["passed"] is False and res["gate"] == {"speed_corr": False, "beat_align_stress": True}
    for name, doc in (("c", far), ("n", base)):
        (tmp_path / name).mkdir()
        (tmp_path / name / "results.json").write_text(json.dumps(doc))
    out = cvc.main([f"causal={tmp_path / 'c'}", f"centred={tmp_path / 'n'}", f"out={tmp_path / 'o'}"])
    assert not out["passed"] and "**Verdict: FAIL**" in (tmp_path / "o" / "REPORT.md").read_text()


def test_one_seed_is_not_measured_and_different_protocols_are_refused() -> None:
    one = _results([0.3], [0.5], seeds=1)
    res = cvc.compare(one, one)
    assert res["gate"] == {"speed_corr": None, "beat_align_stress": None} and res["passed"] is False
    with pytest.raises(ConfigError, match="different protocols.*seeds"):
        cvc.compare(_results([0.3, 0.3], [0.5, 0.5], seeds=2), _results([0.3, 0.3, 0.3], [0.5, 0.5, 0.5]))
