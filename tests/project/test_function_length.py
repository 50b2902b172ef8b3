"""No function in proact/ over 80 lines (issue 25): long functions hide several jobs.

A function's length is its ``def`` line through its last line (decorators, docstring and
comments included), as Python's ``ast`` gives them; a nested function counts inside its
parent and on its own.
"""

from __future__ import annotations

import ast
from pathlib import Path

MAX_LINES = 80
ROOT = Path(__file__).resolve().parents[2] / "proact"
#: long functions in files another change owns (issue 25's split left proact/eval/speed_*.py to
#: its owner); an entry that is no longer long fails the test, so the list can only shrink
NOT_YET_SPLIT: set[str] = set()


def long_functions(source: str, name: str, limit: int = MAX_LINES) -> list[str]:
    """``name:function (lines)`` for every function of ``source`` longer than ``limit`` lines."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            start = min([node.lineno, *(d.lineno for d in node.decorator_list)])
            n = (node.end_lineno or node.lineno) - start + 1
            if n > limit:
                out.append(f"{name}:{node.name} ({n})")
    return out


def test_the_checker_finds_a_planted_long_function() -> None:
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_LINES))
    planted = f"def short():\n    return 1\n\n\nasync def planted():\n{body}\n    return x0\n"
    assert long_functions(planted, "planted.py") == [f"planted.py:planted ({MAX_LINES + 2})"]
    ok = "def f():\n" + "\n".join(f"    y{i} = {i}" for i in range(MAX_LINES - 1)) + "\n"
    assert long_functions(ok, "ok.py") == []


def test_no_function_in_proact_is_over_80_lines() -> None:
    offenders = [
        hit
        for path in sorted(ROOT.rglob("*.py"))
        for hit in long_functions(path.read_text(), str(path.relative_to(ROOT.parent)))
    ]
    named = {hit.rsplit(" (", 1)[0] for hit in offenders}
    new = [hit for hit in offenders if hit.rsplit(" (", 1)[0] not in NOT_YET_SPLIT]
    assert not new, "functions over 80 lines:\n" + "\n".join(new)
    assert NOT_YET_SPLIT <= named, (
        f"split already, remove from NOT_YET_SPLIT: {sorted(NOT_YET_SPLIT - named)}"
    )
