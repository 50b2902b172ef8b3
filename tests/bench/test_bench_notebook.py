"""notebooks/proactbench.ipynb runs top to bottom on logs this test records first."""

from __future__ import annotations

from pathlib import Path

import pytest

from proact.bench.__main__ import main
from tests.notebook_run import execute_notebook

NOTEBOOK = Path(__file__).resolve().parents[2] / "notebooks" / "proactbench.ipynb"


def test_notebook_executes_on_recorded_logs(tmp_path, monkeypatch):
    pytest.importorskip("nbformat")  # skip before the costly set-up, not after it
    pytest.importorskip("nbclient")
    run = tmp_path / "run"
    assert (
        main(
            [
                "proactbench",
                "cases=bag_reminder,fake_leaving,hot_kettle_warning",
                "repeats=2",
                f"out={run}",
                "llm=none",
                "plots=false",
            ]
        )
        == 0
    )
    monkeypatch.setenv("PROACT_BENCH_RUN", str(run))
    monkeypatch.delenv("MPLBACKEND", raising=False)  # the notebook draws inline
    text, images = execute_notebook(NOTEBOOK, tmp_path)
    assert "rescored metrics match results.json" in text
    assert "Fake leaving / Bag reminder" in text
    # score what fired: the heuristic speaks the kettle warning without the expected stop gesture
    assert "right behaviour" in text and "hot_kettle_warning r0: wrong gesture" in text
    assert len(images) >= 3
