"""The user-study notebook runs top to bottom on generated ratings."""

from __future__ import annotations

from pathlib import Path

import pytest

NB = Path(__file__).resolve().parents[2] / "notebooks" / "user_study.ipynb"


@pytest.mark.timeout(300)
def test_user_study_notebook_executes(monkeypatch) -> None:
    import nbformat
    from nbclient import NotebookClient

    monkeypatch.delenv("PROACT_RATINGS", raising=False)
    nb = nbformat.read(NB, as_version=4)
    NotebookClient(
        nb, timeout=240, kernel_name="python3", resources={"metadata": {"path": str(NB.parent)}}
    ).execute()
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))
    assert "highest-rated configuration: full" in text
    # the notebook's 1,000 simulated null studies: every test family at alpha = 0.05 +- 0.015
    worst = float(text.split("largest distance of a false-positive rate from 0.05: ")[1].split()[0])
    assert worst <= 0.015
    agency_b = float(text.split("power, agency b vs d: ")[1].split()[0])
    assert agency_b > 0.8
