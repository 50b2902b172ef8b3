"""Versioned JSONL replay logs: everything scoring needs, so a run can be rescored offline.

One file per condition, ``<out>/logs/<condition>.jsonl``, made of the typed records of
:mod:`proact.bench.log_schema`:

* line 1, the :class:`LogHeader` (``log_format``, ``schema_version``): suite name and
  version, condition, backend description (never a key), repeats, virtual-clock settings,
  policy threshold, and a snapshot of every case's annotation (polarity, pairing, decision
  window, channels, need, memory evidence) so rescoring does not need the suite files;
* one :class:`LoggedCycle` line (``type: "cycle"``, ``case``, ``repeat`` added) per reasoning
  cycle, ordered by (case, repeat, k): virtual start/end times, the inputs the cycle saw
  (transcript turns, frame times and captions, the memory the planner read), the raw and
  the enforced plan, the memory written, the rules the policy applied, tokens and
  backend-reported latency, and the failure kind of a failed cycle;
* one :class:`TrialRecord` line after each (case, repeat) with its cycle count.

:func:`read_log` reads every schema version in ``LOG_FORMATS`` (version 1: the untyped logs
written before the typed records) into the same models; :func:`write_log` writes the current
one. Nothing wall-clock-dependent goes into these files (run times are in ``run.json``),
so the same inputs give byte-identical logs.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from proact.bench.log_schema import (
    LOG_FORMAT,
    LOG_FORMATS,
    SCHEMA_VERSION,
    CaseAnnotation,
    LoggedCycle,
    LogHeader,
    TrialRecord,
)
from proact.errors import DataError

__all__ = ["LOG_FORMAT", "SCHEMA_VERSION", "RunLog", "Trial", "find_logs", "read_log", "write_log"]


@dataclass
class Trial:
    """One replay of one case under one condition (cycle mappings are validated into records)."""

    condition: str
    case: str
    repeat: int
    cycles: list[LoggedCycle] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.cycles = [_as_cycle(c) for c in self.cycles]


def _as_cycle(c: LoggedCycle | Mapping[str, Any]) -> LoggedCycle:
    """A cycle record; hand-built mappings (tests, notebooks) are validated on the way in."""
    return c if isinstance(c, LoggedCycle) else LoggedCycle.model_validate(c)


@dataclass
class RunLog:
    """A parsed log file: its header and its trials keyed by (case, repeat)."""

    path: Path
    header: LogHeader
    trials: dict[tuple[str, int], Trial]

    @property
    def condition(self) -> str:
        return self.header.condition

    @property
    def cases(self) -> dict[str, CaseAnnotation]:
        return self.header.cases


def _dumps(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, ensure_ascii=False, separators=(",", ":"))


def write_log(path: Path, header: LogHeader | Mapping[str, Any], trials: Iterable[Trial]) -> Path:
    """Write one condition's log (current schema version) with a deterministic line order."""
    head = (
        header
        if isinstance(header, LogHeader)
        else LogHeader.model_validate({**header, "log_format": LOG_FORMAT, "schema_version": SCHEMA_VERSION})
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", encoding="utf-8") as fh:
        fh.write(_dumps(head.model_dump(mode="json")) + "\n")
        for trial in sorted(trials, key=lambda tr: (tr.case, tr.repeat)):
            for cyc in sorted(map(_as_cycle, trial.cycles), key=lambda c: c.k):
                # a cycle of an older log never had the field: rewriting it does not invent one
                drop = {"should_interrupt"} if cyc.should_interrupt is None else set()
                line = {
                    "type": "cycle",
                    "case": trial.case,
                    "repeat": trial.repeat,
                    **cyc.model_dump(mode="json", exclude=drop),
                }
                fh.write(_dumps(line) + "\n")
            rec = TrialRecord(case=trial.case, repeat=trial.repeat, n_cycles=len(trial.cycles))
            fh.write(_dumps(rec.model_dump(mode="json")) + "\n")
    return path


def _problem(exc: ValidationError) -> str:
    """The first validation error as 'field.path: message'."""
    err = exc.errors()[0]
    where = ".".join(str(x) for x in err["loc"]) or "record"
    return f"{where}: {err['msg']}"


def _header(path: Path, rec: dict[str, Any]) -> LogHeader:
    """Line 1 of any readable version, as the current header model."""
    if rec.get("type") != "header":
        raise DataError(path, "line 1: expected the header record")
    fmt = rec.get("log_format")
    version = next((v for v, f in LOG_FORMATS.items() if f == fmt), None)
    if version is None:
        older = ", ".join(repr(f) for v, f in sorted(LOG_FORMATS.items()) if v != SCHEMA_VERSION)
        raise DataError(
            path, f"line 1: log_format {fmt!r} is not {LOG_FORMAT!r} (nor an older readable one: {older})"
        )
    for need in ("condition", "cases", "repeats"):
        if need not in rec:
            raise DataError(path, f"line 1: header lacks {need!r}")
    if version == 1:
        # version 1 had no schema_version field; its fields are otherwise version 2's
        rec = {**rec, "schema_version": 1}
    elif rec.get("schema_version") != version:
        raise DataError(
            path, f"line 1: schema_version {rec.get('schema_version')!r} does not match log_format {fmt!r}"
        )
    try:
        return LogHeader.model_validate(rec)
    except ValidationError as exc:
        raise DataError(path, f"line 1: bad header: {_problem(exc)}") from None


def read_log(path: Path | str) -> RunLog:
    """Parse one log of any readable schema version; a malformed file raises DataError naming the file and line."""
    path = Path(path)
    if not path.is_file():
        raise DataError(path, "no such log file")
    header: LogHeader | None = None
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
            if lineno == 1:
                header = _header(path, rec)
                continue
            assert header is not None
            kind = rec.pop("type", None)
            try:
                key = (rec.pop("case"), int(rec.pop("repeat")))
            except (KeyError, TypeError, ValueError):
                raise DataError(path, f"line {lineno}: record lacks case/repeat") from None
            if key[0] not in header.cases:
                raise DataError(path, f"line {lineno}: case {key[0]!r} is not in the header's case list")
            trial = trials.setdefault(key, Trial(header.condition, key[0], key[1]))
            try:
                if kind == "cycle":
                    for req in ("k", "t_start", "t_end", "plan", "failed"):
                        if req not in rec:
                            raise DataError(path, f"line {lineno}: cycle record lacks {req!r}")
                    trial.cycles.append(LoggedCycle.model_validate(rec))
                elif kind == "trial":
                    counted[key] = TrialRecord.model_validate(
                        {"case": key[0], "repeat": key[1], **rec}
                    ).n_cycles
                else:
                    raise DataError(path, f"line {lineno}: unknown record type {kind!r}")
            except ValidationError as exc:
                raise DataError(path, f"line {lineno}: bad {kind} record: {_problem(exc)}") from None
    if header is None:
        raise DataError(path, "empty log")
    for key, trial in trials.items():
        if counted.get(key) != len(trial.cycles):
            raise DataError(
                path,
                f"trial {key[0]} repeat {key[1]}: {len(trial.cycles)} cycle lines but the "
                f"trial record says {counted.get(key)} (truncated log?)",
            )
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
