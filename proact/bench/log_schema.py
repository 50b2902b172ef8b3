"""Typed records of a ProActBench replay log, shared by replay (writes), scoring and rescoring (read).

A log file (``<out>/logs/<condition>.jsonl``) is one :class:`LogHeader` line, then per
(case, repeat) its :class:`LoggedCycle` lines (each with ``type``, ``case`` and ``repeat``
added) and one :class:`TrialRecord` line.

Versions (``schema_version``; :mod:`proact.bench.logs` reads every one listed here):

* 1: ``log_format: "proactbench-log/1"``, no ``schema_version`` field: the untyped dicts the
  bench wrote before these models existed. Its records have the same fields as version 2.
* 2: ``log_format: "proactbench-log/2"``, ``schema_version: 2``: written from these models.
* 3: ``log_format: "proactbench-log/3"``: the header adds ``suite_path`` and ``clock``; each
  case annotation adds ``sha256`` (its content hash, what rescoring checks) and, for an
  imported official session, ``official`` (its labels). Cycle lines are unchanged
  (``should_interrupt`` is in the logged ``raw`` and enforced ``plan``). Older logs read with
  these fields empty.
* 4: ``log_format: "proactbench-log/4"``: each cycle adds ``should_interrupt`` (the enforced
  plan's, on which the official rule "interrupt only at score 5" is enforced), its own field
  so that scoring and export need not dig into the plan. Older logs read with it ``None``
  (not recorded); :attr:`LoggedCycle.interrupts` then falls back to the enforced plan.
* 5: ``log_format: "proactbench-log/5"``: each case annotation adds ``expected`` (the
  structured reference right behaviour is scored against: the case's ``decision.expected``,
  for an official session with its anchor turn's speech as the reference turn). Older logs
  read with it ``None``: gesture and locomotion come from the official labels as before,
  dialogue is judged against ``behavior``. The header adds ``token_unit`` (what the token
  counts count: ``tokens`` or ``words``; older logs read it ``None``, "not recorded").

Free-form snapshots of the Cognitive System's own records stay mappings: ``plan``/``raw``
are ``BehaviorPlan.model_dump()`` output, ``inputs`` the cycle's input summary, ``rules``
the policy's rule applications.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from proact.bench.cases import ExpectedBehaviour, MemoryEvidence, OfficialLabels
from proact.cognitive.trigger import TRIGGER_THRESHOLD

SCHEMA_VERSION = 5
LOG_FORMATS: dict[int, str] = {v: f"proactbench-log/{v}" for v in (1, 2, 3, 4, 5)}
LOG_FORMAT = LOG_FORMATS[SCHEMA_VERSION]


class _Record(BaseModel):
    model_config = ConfigDict(extra="forbid")


class CaseAnnotation(_Record):
    """The slice of a case that scoring needs, snapshotted into the header (no suite files needed)."""

    version: int
    title: str
    category: str
    polarity: Literal["positive", "negative"]
    paired_with: str | None = None
    paired_title: str | None = None
    scenario: str = ""
    duration: float
    t0: float
    t1: float
    channels: list[str] = Field(default_factory=list)
    need: str
    behavior: str = ""
    memory: MemoryEvidence | None = None
    sha256: str | None = None  # the case file's content hash (None: written before version 3)
    official: OfficialLabels | None = None  # an imported official session's labels
    expected: ExpectedBehaviour | None = None  # the structured reference (None: written before version 5)


class LogHeader(_Record):
    """Line 1: what was run (never a key), and every case's annotation."""

    type: Literal["header"] = "header"
    log_format: str = LOG_FORMAT
    schema_version: int = SCHEMA_VERSION
    condition: str
    repeats: int = Field(ge=1)
    cases: dict[str, CaseAnnotation]
    suite: str | None = None
    suite_version: str | None = None
    suite_path: str | None = None  # where the suite was read from (a folder or the official JSON)
    clock: Literal["virtual", "turns"] = "virtual"
    backend: dict[str, Any] | None = None
    cycle_s: float | Literal["measured"] | None = None
    temperature: float | None = None
    threshold: int = TRIGGER_THRESHOLD
    proact_version: str | None = None
    #: what the cycles' token counts count: "tokens" (the backend's reported usage or its
    #: tokenizer) or "words" (whitespace counts, the loopback test server's default); None:
    #: not recorded (before version 5, or no LLM calls)
    token_unit: Literal["tokens", "words"] | None = None


class CycleTokens(_Record):
    """Prompt and completion tokens of one cycle, summed and per call (encoder, planner, direct)."""

    prompt: int = 0
    completion: int = 0
    by_call: dict[str, dict[str, int]] = Field(default_factory=dict)


class LoggedCycle(_Record):
    """One reasoning cycle on the virtual clock: inputs seen, plans, memory, tokens, failure."""

    k: int = Field(ge=0)
    t_start: float
    t_end: float
    plan: dict[str, Any]  # the enforced plan
    failed: bool
    raw: dict[str, Any] | None = None  # the plan as the model gave it (None: no model output)
    inputs: dict[str, Any] = Field(default_factory=dict)
    memory_in: dict[str, str] | None = None  # the memory the planner read
    memory: dict[str, str] = Field(default_factory=dict)  # the memory written
    rules: list[dict[str, str]] = Field(default_factory=list)
    max_score: int | None = None
    action: bool = False
    channels: list[str] = Field(default_factory=list)
    triggered: bool = False
    should_interrupt: bool | None = None  # the enforced plan's (None: a log before version 4)
    failure: str | None = None
    failure_kind: str | None = None
    tokens: CycleTokens | None = None
    latency_s: dict[str, float] = Field(default_factory=dict)
    attempts: dict[str, int] = Field(default_factory=dict)

    @property
    def interrupts(self) -> bool:
        """Whether this cycle's enforced plan interrupts the user (any schema version)."""
        if self.should_interrupt is not None:
            return self.should_interrupt
        return bool(self.plan.get("should_interrupt", False))


class TrialRecord(_Record):
    """Closes one (case, repeat): its cycle count, so a truncated log is detected."""

    type: Literal["trial"] = "trial"
    case: str
    repeat: int = Field(ge=0)
    n_cycles: int = Field(ge=0)
