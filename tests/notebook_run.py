"""Run a notebook top to bottom for the notebook tests (real kernel, nothing mocked)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest


def execute_notebook(path: Path, workdir: Path, timeout: int = 180) -> tuple[str, list[dict[str, Any]]]:
    """Execute every cell of ``path`` in a python3 kernel started in ``workdir``.

    Returns the text of every code cell's outputs joined by newlines, and the outputs that
    carry a PNG. Skips (with the reason) when nbformat or nbclient is not installed.
    """
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    nb = nbformat.read(path, as_version=4)
    nbclient.NotebookClient(
        nb, timeout=timeout, kernel_name="python3", resources={"metadata": {"path": str(workdir)}}
    ).execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    text = "\n".join(o.get("text", "") for o in outputs)
    return text, [o for o in outputs if "image/png" in o.get("data", {})]
