"""docs/ARCHITECTURE.md cannot rot silently: every module and file it names exists, its layer
list is the import-linter contract of pyproject.toml, and the README's layout names the
same top-level packages."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    tomllib = pytest.importorskip("tomli")

REPO = Path(__file__).resolve().parents[2]
DOC = REPO / "docs" / "ARCHITECTURE.md"
# `proact.x.y` in backticks, optionally followed by a parenthesised note
MODULE = re.compile(r"`(proact(?:\.[A-Za-z_][A-Za-z0-9_]*)*)`")
# a repository path in backticks: data_prep/x.py, configs/runtime/, tests/test_x.py, ...
PATH = re.compile(r"`((?:proact|data_prep|configs|tests|docs|notebooks|experiments)/[^`\s]*)`")


def _module_file(dotted: str, root: Path) -> Path | None:
    base = root.joinpath(*dotted.split("."))
    for f in (base.with_suffix(".py"), base / "__init__.py"):
        if f.is_file():
            return f
    return None


def module_exists(dotted: str, root: Path = REPO) -> bool:
    """``proact.robot.retarget`` -> proact/robot/retarget.py or proact/robot/retarget/__init__.py;
    ``proact.cli.parse_overrides`` -> a function, class or constant defined in proact/cli.py."""
    if _module_file(dotted, root) is not None:
        return True
    parent, _, name = dotted.rpartition(".")
    f = _module_file(parent, root) if parent else None
    return (
        f is not None
        and re.search(rf"^(?:def |class ){name}\b|^{name}\b.*=", f.read_text(), re.M) is not None
    )


def named_modules(text: str) -> list[str]:
    return sorted(set(MODULE.findall(text)))


def named_paths(text: str) -> list[str]:
    return sorted(set(PATH.findall(text)))


def doc_layers(text: str) -> list[str]:
    """The fenced block after the ``<!-- layers`` marker, one layer a line."""
    after = text.split("<!-- layers", 1)[1]
    block = after.split("```", 2)[1]
    return [ln.strip() for ln in block.strip().splitlines()]


def contract_layers() -> list[str]:
    cfg = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"]
    (layers,) = [c["layers"] for c in cfg if c["type"] == "layers"]
    return [" | ".join(p.strip() for p in layer.split("|")) for layer in layers]


def test_every_named_module_exists() -> None:
    text = DOC.read_text()
    mods = named_modules(text)
    # the doc names the paper's components by module: far more than a handful, or the regex broke
    assert len(mods) >= 40, mods
    missing = [m for m in mods if not module_exists(m)]
    assert not missing, f"docs/ARCHITECTURE.md names modules that do not exist: {missing}"


def test_every_named_path_exists() -> None:
    paths = named_paths(DOC.read_text())
    assert "data_prep/prepare_synthetic.py" in paths and "configs/runtime/" in paths, paths
    missing = [p for p in paths if not (REPO / p).exists()]
    assert not missing, f"docs/ARCHITECTURE.md names paths that do not exist: {missing}"


def test_layers_are_the_import_linter_contract() -> None:
    assert doc_layers(DOC.read_text()) == contract_layers()


def test_checks_catch_a_rotten_doc(tmp_path: Path) -> None:
    # the same checks on a planted doc: a missing module, a moved file and a reordered layer are caught
    text = (
        "`proact.motion.dit` `proact.motion.no_such_module` `proact.cli.parse_overrides` `proact.cli.nope`\n"
        "`data_prep/gone.py`\n"
        "<!-- layers -->\n```\nproact.runtime\nproact.demo | proact.train\n```\n"
    )
    assert [m for m in named_modules(text) if not module_exists(m)] == [
        "proact.cli.nope",
        "proact.motion.no_such_module",
    ]
    assert [p for p in named_paths(text) if not (REPO / p).exists()] == ["data_prep/gone.py"]
    assert doc_layers(text) != contract_layers()
    assert module_exists("proact.robot", REPO) and not module_exists("proact.robot", tmp_path)


def test_readme_layout_matches_the_layers() -> None:
    readme = (REPO / "README.md").read_text()
    layout = readme.split("## Layout", 1)[1].split("```", 2)[1]
    listed = set(re.findall(r"^  ([a-z_]+)(?:/|\.py)", layout, flags=re.M))
    packages = {m.split(".")[1] for layer in contract_layers() for m in layer.split(" | ")}
    # every layer's package or module is in the README layout (errors.py, cli.py, core/ ...)
    assert packages - {"_lazy"} <= listed, sorted(packages - listed)
    assert "docs/ARCHITECTURE.md" in readme
