"""Versioned JSONL replay logs: everything scoring needs, so a run can be rescored offline.

One file per condition, ``<out>/logs/<condition>.jsonl``:

* line 1, ``{"type": "header", "log_format": "proactbench-log/1", ...}``: suite name and
  version, condition, backend description (never a key), repeats, virtual-clock settings,
  policy threshold, and a snapshot of every case's annotation (polarity, pairing, decision
  window, channels, need, memory evidence) so rescoring does not need the suite files;
* one ``{"type": "cycle", ...}`` line per reasoning cycle, ordered by (case, repeat, k):
  virtual start/end times, the inputs the cycle saw (transcript turns, frame times and
  captions, the memory the planner read), the raw and the enforced plan, the memory
  written, the rules the policy applied, tokens and backend-reported latency, and the
  failure kind of a failed cycle;
* one ``{"type": "trial", ...}`` line after each (case, repeat) with its cycle count.

Nothing wall-clock-dependent goes into these files (run times are in ``run.json``), so the
same inputs give byte-identical logs.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from proact.errors import DataError

LOG_FORMAT = "proactbench-log/1"


@dataclass
class Trial:
    """One replay of one case under one condition."""

    condition: str
    case: str
    repeat: int
    cycles: list[dict[str, Any]] = field(default_factory=list)


@dataclass
class RunLog:
    """A parsed log file: its header and its trials keyed by (case, repeat)."""

    path: Path
    header: dict[str, Any]
    trials: dict[tuple[str, int], Trial]

    @property
    def condition(self) -> str:
        return self.header["condition"]

    @property
    def cases(self) -> dict[str, dict[str, Any]]:
        return self.header["cases"]


def _dumps(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, ensure_ascii=False, separators=(",", ":"))


def write_log(path: Path, header: dict[str, Any], trials: list[Trial]) -> Path:
    """Write one condition's log with a deterministic line order."""
    path.parent.mkdir(parents=True, exist_ok=True)
    head = {"type": "header", "log_format": LOG_FORMAT, **header}
    with path.open("w", encoding="utf-8") as fh:
        fh.write(_dumps(head) + "\n")
        for trial in sorted(trials, key=lambda tr: (tr.case, tr.repeat)):
            for cyc in sorted(trial.cycles, key=lambda c: c["k"]):
                fh.write(_dumps({"type": "cycle", "case": trial.case, "repeat": trial.repeat, **cyc}) + "\n")
            fh.write(_dumps({"type": "trial", "case": trial.case, "repeat": trial.repeat,
                             "n_cycles": len(trial.cycles)}) + "\n")
    return path


def read_log(path: Path | str) -> RunLog:
    """Parse one log; a malformed file raises DataError naming the file and line."""
    path = Path(path)
    if not path.is_file():
        raise DataError(path, "no such log file")
    header: dict[str, Any] | None = None
    trials: dict[tuple[str, int], Trial] = {}
    counted: dict[tuple[str, int], int] = {}
    with path.open(encoding="utf-8") as fh:
        for lineno, line in enumerate(fh, 1):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
            except json.JSONDecodeError as exc:
                raise DataError(path, f"line {lineno}: not JSON ({exc.msg})") from None
            kind = rec.get("type")
            if lineno == 1:
                if kind != "header":
                    raise DataError(path, "line 1: expected the header record")
                if rec.get("log_format") != LOG_FORMAT:
                    raise DataError(path, f"line 1: log_format {rec.get('log_format')!r} is not {LOG_FORMAT!r}")
                for need in ("condition", "cases", "repeats"):
                    if need not in rec:
                        raise DataError(path, f"line 1: header lacks {need!r}")
                header = rec
                continue
            assert header is not None
            try:
                key = (rec["case"], int(rec["repeat"]))
            except (KeyError, TypeError, ValueError):
                raise DataError(path, f"line {lineno}: record lacks case/repeat") from None
            if key[0] not in header["cases"]:
                raise DataError(path, f"line {lineno}: case {key[0]!r} is not in the header's case list")
            if kind == "cycle":
                for req in ("k", "t_start", "t_end", "plan", "failed"):
                    if req not in rec:
                        raise DataError(path, f"line {lineno}: cycle record lacks {req!r}")
                trials.setdefault(key, Trial(header["condition"], key[0], key[1])).cycles.append(rec)
            elif kind == "trial":
                counted[key] = int(rec.get("n_cycles", -1))
                trials.setdefault(key, Trial(header["condition"], key[0], key[1]))
            else:
                raise DataError(path, f"line {lineno}: unknown record type {kind!r}")
    if header is None:
        raise DataError(path, "empty log")
    for key, trial in trials.items():
        if counted.get(key) != len(trial.cycles):
            raise DataError(path, f"trial {key[0]} repeat {key[1]}: {len(trial.cycles)} cycle lines but the "
                                  f"trial record says {counted.get(key)} (truncated log?)")
    return RunLog(path=path, header=header, trials=trials)


def find_logs(where: Path | str) -> list[Path]:
    """``where`` is a log file, a ``logs/`` folder, or a run folder containing ``logs/``."""
    p = Path(where)
    if p.is_file():
        return [p]
    for cand in (p / "logs", p):
        files = sorted(cand.glob("*.jsonl")) if cand.is_dir() else []
        if files:
            return files
    raise DataError(p, "no *.jsonl replay logs here (expected a log file, a logs/ folder or a run folder)")
