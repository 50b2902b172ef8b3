"""Two ``make demo`` outputs figure by figure: which numbers are identical, which differ.

    .venv/bin/python experiments/demo_compare/compare.py before=<demo out> after=<demo out> \\
        out=experiments/demo_compare/<name>

For each results file of the demo (Table 2 and text control: ``eval_motion/results.json``;
``bench/results.json``; ``check/results.json``; the training summaries) every numeric leaf is
compared exactly (to the last digit, as floats). Leaves that measure time or the machine
(wall/CPU seconds, ms, real-time factors, latency, load, paths) cannot be equal between two
runs and are counted apart as "timing", not compared. Writes ``results.json`` (every differing
figure with both values) and ``REPORT.md``.
"""

from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from proact.cli import parse_overrides, run_cli  # noqa: E402
from proact.errors import ConfigError  # noqa: E402

FILES = {
    "Table 2 + text control": "eval_motion/results.json",
    "bench": "bench/results.json",
    "check": "check/results.json",
    "train backbone": "train_backbone/results.json",
    "train ControlNet": "train_controlnet/results.json",
}
# what a second run on the same machine cannot reproduce: time, load, paths, hosts
TIMING = re.compile(
    r"(^|[._])(wall|cpu|seconds|time|times|elapsed|ms|_s|latency|rtf|real_time|load|machine|busy|"
    r"gen_ms|gen_start|gen_end|gen_s|budget|duration|started|finished|date|host|python|platform|path|dir|"
    r"checkpoint|sha)"
    r"|_ms($|[._])|_s($|[._])|timing|speed",
    re.I,
)


def leaves(node: Any, prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": [1, 2]}}`` -> ``{"a.b[0]": 1, "a.b[1]": 2}`` (numbers, bools, strings)."""
    out: dict[str, Any] = {}
    if isinstance(node, dict):
        for k, v in node.items():
            out.update(leaves(v, f"{prefix}.{k}" if prefix else str(k)))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out.update(leaves(v, f"{prefix}[{i}]"))
    else:
        out[prefix] = node
    return out


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def compare_file(before: Path, after: Path) -> dict[str, Any]:
    if not before.is_file() or not after.is_file():
        return {"compared": 0, "missing": [str(p) for p in (before, after) if not p.is_file()]}
    a, b = leaves(json.loads(before.read_text())), leaves(json.loads(after.read_text()))
    keys = sorted(set(a) | set(b))
    timing = [k for k in keys if TIMING.search(k)]
    figures = [
        k
        for k in keys
        if k not in set(timing)
        and isinstance(a.get(k, b.get(k)), (int, float))
        and not isinstance(a.get(k, b.get(k)), bool)
    ]
    differ = {k: [a.get(k), b.get(k)] for k in figures if not _same(a.get(k), b.get(k))}
    return {
        "compared": len(figures),
        "identical": len(figures) - len(differ),
        "differ": differ,
        "timing_not_compared": len(timing),
        "only_before": sorted(set(a) - set(b)),
        "only_after": sorted(set(b) - set(a)),
    }


def main(argv: list[str] | None = None) -> dict[str, Any]:
    cfg = parse_overrides(
        sys.argv[1:] if argv is None else argv,
        {"before": None, "after": None, "out": "experiments/demo_compare/latest"},
    )
    if not cfg["before"] or not cfg["after"]:
        raise ConfigError("need before=<demo output folder> and after=<demo output folder>")
    res = {
        name: compare_file(Path(cfg["before"]) / rel, Path(cfg["after"]) / rel) for name, rel in FILES.items()
    }
    if not any(r["compared"] for r in res.values()):
        raise ConfigError(
            f"nothing to compare: no results file found under {cfg['before']} and {cfg['after']}"
        )
    out = Path(cfg["out"])
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(res, indent=1) + "\n")
    lines = [
        "# make demo: before vs after",
        "",
        f"before `{cfg['before']}`, after `{cfg['after']}`",
        "",
        "| results | figures compared | identical | differ | timing (not compared) |",
        "|---|---|---|---|---|",
    ]
    for name, r in res.items():
        lines.append(
            f"| {name} | {r['compared']} | {r.get('identical', '-')} | {len(r.get('differ', {}))} | "
            f"{r.get('timing_not_compared', '-')} |"
            if r["compared"]
            else f"| {name} | not measured (missing: {', '.join(r.get('missing', []))}) | | | |"
        )
    for name, r in res.items():
        if r.get("differ"):
            lines += ["", f"## {name}: differing figures", "", "| figure | before | after |", "|---|---|---|"]
            lines += [f"| `{k}` | {v[0]} | {v[1]} |" for k, v in list(r["differ"].items())[:200]]
    (out / "REPORT.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines[: 12 + len(FILES)]))
    return res


if __name__ == "__main__":
    run_cli(main)
