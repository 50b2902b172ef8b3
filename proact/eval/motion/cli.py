"""``python -m proact.eval motion key=value ...``: parse the overrides, run, print the report."""

from __future__ import annotations

from pathlib import Path

from proact.cli import parse_overrides
from proact.eval.motion.protocol import evaluate
from proact.eval.motion.settings import DEFAULTS


def main(argv: list[str] | None = None) -> int:
    cfg = parse_overrides(list(argv or []), DEFAULTS)
    res = evaluate(cfg)
    print((Path(cfg["out"]) / "REPORT.md").read_text())
    print(f"wrote {Path(cfg['out']) / 'results.json'} in {res['wall_s']} s")
    return 0
