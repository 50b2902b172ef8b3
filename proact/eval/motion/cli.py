"""``python -m proact.eval motion key=value ...``: parse the overrides, run, print the report."""

from __future__ import annotations

from pathlib import Path

from proact.cli import parse_command
from proact.eval.motion.protocol import evaluate


def main(argv: list[str] | None = None) -> int:
    cfg = parse_command(list(argv or []), "eval/motion")
    res = evaluate(cfg)
    print((Path(cfg["out"]) / "REPORT.md").read_text())
    print(f"wrote {Path(cfg['out']) / 'results.json'} in {res['wall_s']} s")
    return 0
