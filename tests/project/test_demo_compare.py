"""experiments/demo_compare/compare.py on planted demo folders: identical figures, a changed one,
timing left out, nothing found refused."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from proact.errors import ConfigError

REPO = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location(
    "demo_compare", REPO / "experiments" / "demo_compare" / "compare.py"
)
dc = importlib.util.module_from_spec(spec)
spec.loader.exec_module(dc)


def _demo(root: Path, fgd: float, wall: float) -> Path:
    (root / "eval_motion").mkdir(parents=True)
    doc = {
        "systems": {"backbone": {"audio": {"fgd": {"mean": fgd, "per_seed": [fgd, 1.0]}}}},
        "wall_s": wall,
        "machine": {"cpus": 2},
        "checks": {"ok": True},
    }
    (root / "eval_motion" / "results.json").write_text(json.dumps(doc))
    return root


def test_a_changed_figure_is_named_and_timing_is_not_compared(tmp_path: Path) -> None:
    a, b, c = (
        _demo(tmp_path / "a", 0.5, 10.0),
        _demo(tmp_path / "b", 0.5, 99.0),
        _demo(tmp_path / "c", 0.51, 10.0),
    )
    same = dc.main([f"before={a}", f"after={b}", f"out={tmp_path / 'o1'}"])["Table 2 + text control"]
    assert same["compared"] == 3 and same["identical"] == 3 and same["differ"] == {}
    assert same["timing_not_compared"] == 2  # wall_s, machine.cpus
    diff = dc.main([f"before={a}", f"after={c}", f"out={tmp_path / 'o2'}"])["Table 2 + text control"]
    assert diff["differ"] == {
        "systems.backbone.audio.fgd.mean": [0.5, 0.51],
        "systems.backbone.audio.fgd.per_seed[0]": [0.5, 0.51],
    }
    assert "| bench | not measured" in (tmp_path / "o2" / "REPORT.md").read_text()


def test_nothing_to_compare_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="nothing to compare"):
        dc.main([f"before={tmp_path}", f"after={tmp_path}", f"out={tmp_path / 'o'}"])
