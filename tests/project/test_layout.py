"""tests/ is laid out like proact/ (issue 25): the rule of tests/README.md, checked here so a
new flat ``tests/test_*.py`` fails instead of waiting for someone to notice."""

from __future__ import annotations

from pathlib import Path

TESTS = Path(__file__).resolve().parents[1]
PROACT = TESTS.parent / "proact"
#: folders that are not a proact package: data_pkg/ (proact/data; tests/data/ holds fixtures),
#: project/ (whole-repository checks and the top-level modules demo.py and render.py)
EXTRA = {"data_pkg", "project"}
#: not tests: the fixtures folder and helpers shared by several folders
NOT_TEST_FOLDERS = {"data", "__pycache__"}


def layout_problems(tests: Path, proact: Path) -> list[str]:
    """Every way ``tests`` breaks the rule: a test file at its top, or a folder of tests named
    after no proact package (and not one of :data:`EXTRA`)."""
    packages = {p.name for p in proact.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    problems = [
        f"{p.name}: a test at the top of tests/ (move it to its package's folder)"
        for p in sorted(tests.glob("test_*.py"))
    ]
    for d in sorted(p for p in tests.iterdir() if p.is_dir() and p.name not in NOT_TEST_FOLDERS):
        if d.name not in packages | EXTRA:
            problems.append(
                f"{d.name}/: no proact package of that name (known: {', '.join(sorted(packages | EXTRA))})"
            )
    return problems


def test_tests_mirror_proact() -> None:
    assert not layout_problems(TESTS, PROACT), "\n".join(layout_problems(TESTS, PROACT))


def test_the_layout_check_catches_a_flat_test_and_a_stray_folder(tmp_path: Path) -> None:
    (tmp_path / "proact" / "runtime").mkdir(parents=True)
    (tmp_path / "proact" / "runtime" / "__init__.py").write_text("")
    tests = tmp_path / "tests"
    (tests / "runtime").mkdir(parents=True)
    (tests / "runtime" / "test_ok.py").write_text("")
    (tests / "data").mkdir()
    assert layout_problems(tests, tmp_path / "proact") == []
    (tests / "test_flat.py").write_text("")
    (tests / "runtimes").mkdir()
    assert layout_problems(tests, tmp_path / "proact") == [
        "test_flat.py: a test at the top of tests/ (move it to its package's folder)",
        "runtimes/: no proact package of that name (known: data_pkg, project, runtime)",
    ]
