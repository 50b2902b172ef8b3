"""The bottom layer: proact.core loads nothing above it, the motion-format registry, and the
constants the YAML configs repeat."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from proact.core import constants as C
from proact.errors import MotionError
from proact.motion.formats import get_motion_format
from proact.motion.g1_format import G1_23_JOINTS, G1MotionFormat
from proact.motion.representation import MotionFormat
from proact.motion.skeleton import seg51_skeleton

REPO = Path(__file__).resolve().parents[2]


def _loaded_proact_packages(module: str) -> set[str]:
    code = (
        f"import sys, {module}; "
        "print(' '.join(sorted({k.split('.')[1] for k in sys.modules if k.startswith('proact.')})))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return set(out.stdout.split())


def test_core_loads_only_errors_and_no_torch() -> None:
    assert _loaded_proact_packages("proact.core.export") == {"core", "errors"}
    code = "import sys, proact.core.export, proact.core.constants; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_motion_format_registry_loads_without_data_training_or_robot() -> None:
    assert _loaded_proact_packages("proact.motion.formats") == {"core", "errors", "motion"}


def test_registry_rebuilds_human_and_g1_formats_from_their_dicts() -> None:
    human = MotionFormat(seg51_skeleton(), name="seg51")
    back = get_motion_format(human.to_dict())
    assert isinstance(back, MotionFormat) and back == human and back.dim == human.dim
    g1 = get_motion_format(G1MotionFormat().to_dict())
    assert isinstance(g1, G1MotionFormat) and g1.dim == len(G1_23_JOINTS) + 6 == 29
    assert get_motion_format(human) is human  # an object passes through


def test_registry_params_kind_is_vectors_only() -> None:
    assert get_motion_format({"kind": "params", "name": "photoreal", "dim": 104}) is None


def test_registry_refuses_unknown_kinds_and_non_dicts_naming_the_file() -> None:
    with pytest.raises(MotionError, match=r"corpus/manifest.json: unknown motion format kind 'quaternion'"):
        get_motion_format({"kind": "quaternion"}, "corpus/manifest.json")
    with pytest.raises(MotionError, match="got list"):
        get_motion_format([1, 2, 3])
    bad = {**G1MotionFormat().to_dict(), "joint_names": list(reversed(G1_23_JOINTS))}
    with pytest.raises(MotionError, match="m.pt: G1 motion format with a different joint order"):
        get_motion_format(bad, "m.pt")


def test_g1_format_root_velocity_uses_the_library_frame_rate() -> None:
    root = np.cumsum(np.full((4, 3), 0.01), axis=0)
    x = G1MotionFormat().encode(np.zeros((4, 23)), root)
    np.testing.assert_allclose(x[1:, 26:], 0.01 * C.FPS, rtol=1e-6)


def test_constants_agree_with_what_derives_them() -> None:
    from proact.audio.layout import FEATURE_DIM, FPS, HOP, SR

    assert FEATURE_DIM == C.FEATURES_PER_STREAM == 181 and C.AUDIO_DIM == 362
    assert SR == HOP * C.FPS and FPS is C.FPS
    assert C.DEFAULT_OVERLAP < C.DEFAULT_WINDOW


def test_yaml_configs_name_the_core_constants() -> None:
    """YAML cannot import Python: a config names a shared value as ``${core:NAME}`` (resolved by
    proact.cli.register_core_resolver), and where it still writes the number it must be the same."""
    from omegaconf import OmegaConf

    from proact.training.resolvers import register_resolvers

    register_resolvers()
    expect = {"audio_dim": "AUDIO_DIM", "text_dim": "TEXT_DIM", "window": "DEFAULT_WINDOW"}
    seen: dict[str, int] = {}
    for path in sorted(
        [*(REPO / "configs" / "model").glob("*.yaml"), *(REPO / "configs" / "data").glob("*.yaml")]
    ):
        stack = [yaml.safe_load(path.read_text()) or {}]
        while stack:
            node = stack.pop()
            if isinstance(node, dict):
                for key, name in expect.items():
                    value = node.get(key)
                    if isinstance(value, int):
                        assert value == getattr(C, name), (path, key)
                    elif isinstance(value, str) and value.startswith("${core:"):
                        assert value == f"${{core:{name}}}", (path, key, value)
                        assert OmegaConf.create({"v": value}).v == getattr(C, name)
                    else:
                        continue
                    seen[key] = seen.get(key, 0) + 1
                stack.extend(node.values())
            elif isinstance(node, list):
                stack.extend(node)
    assert set(seen) == set(expect), seen


def _lint_imports(src_root: Path) -> subprocess.CompletedProcess[str]:
    exe = Path(sys.executable).with_name("lint-imports")
    if not exe.exists():
        pytest.skip("import-linter is not installed (the dev extra)")
    env = {**os.environ, "PYTHONPATH": str(src_root)}
    return subprocess.run(
        [str(exe), "--config", str(REPO / "pyproject.toml"), "--no-cache"],
        capture_output=True,
        text=True,
        cwd=src_root,
        env=env,
    )


def test_layer_contracts_hold_on_the_tree() -> None:
    res = _lint_imports(REPO)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "0 broken" in res.stdout and "KEPT" in res.stdout


def test_layer_contracts_catch_a_planted_upward_import(tmp_path: Path) -> None:
    import shutil

    shutil.copytree(REPO / "proact", tmp_path / "proact", ignore=shutil.ignore_patterns("__pycache__"))
    with (tmp_path / "proact" / "motion" / "formats.py").open("a") as fh:
        fh.write("\n\ndef _planted():\n    from proact.data.clips import ClipDataset  # noqa: F401\n")
    res = _lint_imports(tmp_path)
    assert res.returncode != 0
    assert "proact.motion.formats -> proact.data.clips" in res.stdout
    assert "BROKEN" in res.stdout
