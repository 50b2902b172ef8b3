"""One home per setting: no value written both as a Python default and in a YAML config, and
no command-line script keeping its defaults in a Python dict.

A Python keyword default may stay beside a config that sets the same key only when it is the
*off* value (``None``, ``False``, ``0``, ``0.0``, ``""``, or ``1.0`` for a ``*_scale`` /
``*_weight`` multiplier): those say "not configured", not a hyperparameter. Any other equal
pair is a duplicate, and the two would drift.
"""

from __future__ import annotations

import ast
import importlib
import inspect
from pathlib import Path
from typing import Any

import pytest
import yaml

REPO = Path(__file__).resolve().parents[2]


def _is_off(name: str, value: Any) -> bool:
    if value is None or value is False or value == "" or (type(value) in (int, float) and value == 0):
        return True
    return value == 1.0 and type(value) in (int, float) and name.endswith(("_scale", "_weight"))


def _python_defaults(target: Any) -> dict[str, Any]:
    """Keyword defaults of ``target`` (a function, or a class through its ``__init__`` chain)."""
    out: dict[str, Any] = {}
    for owner in getattr(target, "__mro__", (target,)):
        if owner is object:
            break
        fn = owner.__init__ if isinstance(owner, type) else owner
        try:
            params = inspect.signature(fn).parameters.values()
        except (TypeError, ValueError):
            continue
        for p in params:
            if p.default is not inspect.Parameter.empty:
                out.setdefault(p.name, p.default)
    return out


def duplicated_defaults(node: Any, where: str) -> list[str]:
    """Every ``key: value`` under a ``_target_: proact...`` node of ``node`` (a loaded YAML tree)
    equal to the target's own Python default for ``key``, unless that default is off."""
    found: list[str] = []
    if isinstance(node, dict):
        target = node.get("_target_")
        if isinstance(target, str) and target.startswith("proact."):
            module, _, attr = target.rpartition(".")
            defaults = _python_defaults(getattr(importlib.import_module(module), attr))
            for key, value in node.items():
                if (
                    key in defaults
                    and not isinstance(value, (dict, list))
                    and type(value) is type(defaults[key])
                    and value == defaults[key]
                    and not _is_off(key, value)
                ):
                    found.append(f"{where}: {target}({key}={value!r}) is also the Python default")
        for value in node.values():
            found += duplicated_defaults(value, where)
    elif isinstance(node, list):
        for value in node:
            found += duplicated_defaults(value, where)
    return found


def test_no_config_value_repeats_its_python_default() -> None:
    configs = sorted((REPO / "configs").rglob("*.yaml"))
    assert len(configs) > 40, "the config tree was not found"
    found = [
        hit
        for path in configs
        for hit in duplicated_defaults(yaml.safe_load(path.read_text()), str(path.relative_to(REPO)))
    ]
    assert not found, "\n".join(found)


def test_the_duplicate_check_catches_a_planted_pair() -> None:
    planted = {
        "model": {"_target_": "proact.training.modules.DiffusionModule", "num_timesteps": 1000},
        "cb": {"_target_": "proact.training.callbacks.RenderSamples", "every_n_epochs": 0, "fmt": "gif"},
    }
    found = duplicated_defaults(planted, "planted.yaml")
    # fmt="gif" restates RenderSamples' default; every_n_epochs=0 is its off value; DiffusionModule
    # has no num_timesteps default any more, so 1000 is the config's alone
    assert found == [
        "planted.yaml: proact.training.callbacks.RenderSamples(fmt='gif') is also the Python default"
    ]


def _scripts() -> list[Path]:
    return sorted([*(REPO / "data_prep").glob("*.py"), *(REPO / "proact").rglob("*.py")])


def dict_defaults(path: Path) -> list[str]:
    """Module-level ``DEFAULTS = {...}`` literals of a script (its settings kept in Python)."""
    hits = []
    for stmt in ast.parse(path.read_text()).body:
        targets = (
            stmt.targets
            if isinstance(stmt, ast.Assign)
            else [stmt.target]
            if isinstance(stmt, ast.AnnAssign)
            else []
        )
        value = getattr(stmt, "value", None)
        if any(isinstance(t, ast.Name) and t.id.endswith("DEFAULTS") for t in targets) and isinstance(
            value, ast.Dict
        ):
            hits.append(f"{path.relative_to(REPO) if path.is_relative_to(REPO) else path.name}:{stmt.lineno}")
    return hits


def test_no_script_keeps_its_defaults_in_a_python_dict() -> None:
    scripts = _scripts()
    assert len(scripts) > 100
    found = [hit for path in scripts for hit in dict_defaults(path)]
    assert not found, "defaults belong in configs/ (load them with proact.cli.parse_command): " + ", ".join(
        found
    )


def test_the_dict_check_catches_a_planted_one(tmp_path: Path) -> None:
    script = tmp_path / "planted.py"
    script.write_text('"""A script."""\nSUITE_DEFAULTS: dict = {"out": "data"}\nOTHER = {"a": 1}\n')
    assert dict_defaults(script) == ["planted.py:2"]


@pytest.mark.parametrize(
    "name",
    [
        "bench/proactbench",
        "bench/rescore",
        "bench/export_official",
        "demo",
        "data_prep/retarget_to_g1",
        "data_prep/prepare_synthetic",
        "runtime/receive",
        "eval/speed_generator",
        "eval/speed_retarget",
    ],
)
def test_every_command_config_loads(name: str) -> None:
    from proact.cli import load_defaults

    cfg = load_defaults(name)
    assert cfg and not any(isinstance(v, str) and v.startswith("${") for v in cfg.values()), cfg
