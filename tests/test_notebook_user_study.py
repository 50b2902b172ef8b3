"""The user-study notebook runs top to bottom on generated ratings."""

from __future__ import annotations

from pathlib import Path

import pytest

NB = Path(__file__).resolve().parents[1] / "notebooks" / "user_study.ipynb"


@pytest.mark.timeout(300)
def test_user_study_notebook_executes(monkeypatch) -> None:
    import nbformat
    from nbclient import NotebookClient

    monkeypatch.delenv("PROACT_RATINGS", raising=False)
    nb = nbformat.read(NB, as_version=4)
    NotebookClient(nb, timeout=240, kernel_name="python3", resources={"metadata": {"path": str(NB.parent)}}).execute()
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))
    assert "highest-rated configuration: full" in text
