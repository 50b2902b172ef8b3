"""`import proact` stays light, and a missing extra names the extra to install."""

from __future__ import annotations

import subprocess
import sys

import pytest

from proact._lazy import require
from proact.errors import DataError, MissingExtraError

HEAVY = ("torch", "librosa", "mujoco", "openai", "lightning", "transformers", "hydra", "scipy", "mink")


def test_import_proact_imports_nothing_heavy() -> None:
    code = (
        "import sys, proact, proact.errors, proact.motion, proact.cognitive, proact.robot, proact.eval;"
        f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"heavy modules imported by `import proact`: {out.stdout}"


def test_missing_extra_names_the_extra() -> None:
    with pytest.raises(MissingExtraError, match=r"proact\[robot\]"):
        _missing("mink")


def _missing(top: str) -> None:
    # simulate an uninstalled extra by hiding the module for the duration of the import
    saved = {k: v for k, v in sys.modules.items() if k == top or k.startswith(top + ".")}
    for k in saved:
        del sys.modules[k]
    sys.modules[top] = None  # type: ignore[assignment]  # makes `import top` raise ImportError
    try:
        require(top, "retargeting")
    finally:
        del sys.modules[top]
        sys.modules.update(saved)


def test_data_error_names_file_and_reason(tmp_path) -> None:
    err = DataError(tmp_path / "x.wav", "truncated after 10 bytes")
    assert str(tmp_path / "x.wav") in str(err) and "truncated" in str(err)
    assert isinstance(err, ValueError)
