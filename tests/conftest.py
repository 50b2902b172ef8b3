"""Shared fixtures for every folder of tests/. Tests write their own data; nothing third-party is read.

tests/ is laid out like proact/: a test of ``proact/<package>/`` lives in ``tests/<package>/``
(``proact/data/`` -> ``tests/data_pkg/``, since ``tests/data/`` holds fixtures; whole-repository
checks in ``tests/project/``). The full rule is ``tests/README.md``; ``tests/project/test_layout.py``
refuses a test file at the top of tests/.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
_G1 = REPO.parent / "shared" / "assets" / "unitree_g1" / "g1_23dof.xml"

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("TRANSFORMERS_OFFLINE", "1")
os.environ.setdefault("MUJOCO_GL", "egl")
if _G1.exists():
    os.environ.setdefault("PROACT_G1_MJCF", str(_G1))


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO


@pytest.fixture(scope="session")
def g1_mjcf() -> Path:
    path = os.environ.get("PROACT_G1_MJCF")
    if not path or not Path(path).exists():
        pytest.skip("PROACT_G1_MJCF does not point at a G1 model")
    return Path(path)


@pytest.fixture
def one_torch_thread():
    """Tiny models on a shared 2-core machine: a second intra-op thread only adds barrier
    waits. Test modules opt in with ``pytestmark = pytest.mark.usefixtures(...)``."""
    import torch

    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)
