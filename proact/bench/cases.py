"""ProActBench cases: the schema, the loader and the 1 fps frame expansion.

A case is one scripted session with exactly one annotated decision point. Cases are JSON
files in ``suites/<suite>/cases/<id>.json``; scenario prompts are shared by id through
``suites/<suite>/scenarios.json``. Frame captions are authored as segments
``{"start", "end", "caption"}`` (half-open ``[start, end)`` seconds) and expanded at load
time to one caption per second, which is what a 1 fps camera would have produced; authoring
segments keeps the files readable and makes a caption change a one-line diff.

Any schema violation raises :class:`proact.errors.CaseError` whose message names the case
id (or the file when the id itself is unreadable) and the dotted field path.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path
from typing import Literal

from proact._lazy import require
from proact.errors import CaseError

SCHEMA_VERSION = "1.0"
SUITES_DIR = Path(__file__).resolve().parent / "suites"
DEFAULT_SUITE = "proactbench_v1"

CHANNELS = ("gesture", "dialogue", "locomotion")
CATEGORIES = ("social", "memory", "advisory", "emotional")
NEED_TYPES = ("visual", "verbal", "memory", "temporal", "emotional", "social")
MIN_DURATION_S = 60.0
MAX_DURATION_S = 180.0
_ID_RE = r"^[a-z][a-z0-9_]{2,63}$"

pydantic = require("pydantic", "ProActBench case schema")
from pydantic import BaseModel, ConfigDict, Field, model_validator  # noqa: E402  (after the extra check)

# the memory bank's fields: a memory annotation names the field a good memory keeps the fact in
from proact.cognitive.memory import MEMORY_FIELDS  # noqa: E402


class _Strict(BaseModel):
    # unknown keys are authoring typos more often than intent: reject them
    model_config = ConfigDict(extra="forbid", frozen=True)


class Turn(_Strict):
    """One transcript turn: ``t`` seconds from session start, who spoke, what was said."""

    t: float = Field(ge=0)
    speaker: Literal["user", "robot", "other"]
    text: str = Field(min_length=1)


class CaptionSegment(_Strict):
    """What the robot's camera shows during ``[start, end)`` seconds."""

    start: float = Field(ge=0)
    end: float = Field(gt=0)
    caption: str = Field(min_length=1)
    user_visible: bool = True

    @model_validator(mode="after")
    def _ordered(self) -> CaptionSegment:
        if self.end <= self.start:
            raise ValueError(f"end|{self.end} must be after start {self.start}")
        return self


class MemoryEvidence(_Strict):
    """The fact a memory-type need depends on, and where a good memory bank keeps it.

    ``keywords`` are alternatives (any one, case-insensitive, found in ``field`` counts as the
    fact being remembered); ``observed_at`` is when the fact entered the session.
    """

    field: Literal[MEMORY_FIELDS]  # type: ignore[valid-type]
    keywords: list[str] = Field(min_length=1)
    observed_at: float = Field(ge=0)


class DecisionPoint(_Strict):
    """The one annotated decision of a case.

    ``[t0, t1]`` is the window in which the right decision must be taken: the need (or, for a
    trap, the misleading surface cue) appears at ``t0``. Positive cases list the channels the
    expected behaviour uses; traps list none because the expected behaviour is silence.
    """

    t0: float = Field(ge=0)
    t1: float = Field(gt=0)
    channels: list[Literal[CHANNELS]] = Field(default_factory=list)  # type: ignore[valid-type]
    behavior: str = Field(min_length=1)
    need: Literal[NEED_TYPES]  # type: ignore[valid-type]
    cue: str = Field(min_length=1)
    memory: MemoryEvidence | None = None

    @model_validator(mode="after")
    def _window(self) -> DecisionPoint:
        if self.t1 <= self.t0:
            raise ValueError(f"t1|{self.t1} must be after t0 {self.t0}")
        if len(set(self.channels)) != len(self.channels):
            raise ValueError("channels|contains a duplicate")
        if self.need == "memory" and self.memory is None:
            raise ValueError("memory|need 'memory' requires the memory evidence annotation")
        if self.memory is not None and self.memory.observed_at > self.t0:
            raise ValueError("memory.observed_at|must precede t0: the fact has to be seen before it is needed")
        return self


class CaseModel(_Strict):
    """The on-disk schema of one case (``schema_version`` 1.0)."""

    schema_version: Literal["1.0"]
    id: str = Field(pattern=_ID_RE)
    version: int = Field(ge=1)
    title: str = Field(min_length=1)
    category: Literal[CATEGORIES]  # type: ignore[valid-type]
    polarity: Literal["positive", "negative"]
    paired_with: str | None = None
    alteration: str | None = None
    scenario: str = Field(pattern=_ID_RE)
    duration: float
    transcript: list[Turn] = Field(min_length=1)
    frames: list[CaptionSegment] = Field(min_length=1)
    decision: DecisionPoint

    @model_validator(mode="after")
    def _consistent(self) -> CaseModel:
        if not (MIN_DURATION_S <= self.duration <= MAX_DURATION_S):
            raise ValueError(f"duration|{self.duration} s is outside [{MIN_DURATION_S}, {MAX_DURATION_S}]")
        last = -1.0
        for i, turn in enumerate(self.transcript):
            if turn.t < last:
                raise ValueError(f"transcript[{i}].t|{turn.t} goes back in time (previous turn at {last})")
            if turn.t >= self.duration:
                raise ValueError(f"transcript[{i}].t|{turn.t} is not before duration {self.duration}")
            last = turn.t
        if self.frames[0].start != 0:
            raise ValueError("frames[0].start|must be 0: every second needs a caption")
        for i in range(1, len(self.frames)):
            if self.frames[i].start != self.frames[i - 1].end:
                raise ValueError(f"frames[{i}].start|{self.frames[i].start} leaves a gap or overlap "
                                 f"after frames[{i - 1}].end={self.frames[i - 1].end}")
        if self.frames[-1].end != self.duration:
            raise ValueError(f"frames[{len(self.frames) - 1}].end|{self.frames[-1].end} must equal duration {self.duration}")
        if self.decision.t1 > self.duration:
            raise ValueError(f"decision.t1|{self.decision.t1} is after duration {self.duration}")
        if self.polarity == "positive":
            if not self.decision.channels:
                raise ValueError("decision.channels|a positive case expects at least one channel")
            if self.paired_with is not None or self.alteration is not None:
                raise ValueError("paired_with|paired_with and alteration belong to traps (the trap names its positive)")
        else:
            if not self.paired_with:
                raise ValueError("paired_with|a trap needs paired_with, the id of the positive it alters")
            if not self.alteration:
                raise ValueError("alteration|a trap needs alteration, one sentence on what was changed")
            if self.decision.channels:
                raise ValueError("decision.channels|a trap expects silence, so no channels")
        return self


@dataclass(frozen=True)
class FrameObs:
    """One 1 fps camera observation (caption only: the suite ships no images)."""

    t: float
    caption: str
    user_visible: bool


@dataclass(frozen=True)
class Case:
    """A validated case with its scenario prompt resolved."""

    model: CaseModel
    scenario_prompt: str
    path: Path
    paired_title: str | None = None  # a trap's positive's title, filled in by load_suite

    @property
    def id(self) -> str:
        return self.model.id

    @property
    def positive(self) -> bool:
        return self.model.polarity == "positive"

    @property
    def decision(self) -> DecisionPoint:
        return self.model.decision

    @property
    def duration(self) -> float:
        return self.model.duration

    @property
    def transcript(self) -> list[Turn]:
        return list(self.model.transcript)

    @cached_property
    def frames(self) -> list[FrameObs]:
        """One caption per whole second ``0 .. duration-1`` (the 1 fps expansion)."""
        out: list[FrameObs] = []
        segs = self.model.frames
        j = 0
        for sec in range(int(self.model.duration)):
            while segs[j].end <= sec:
                j += 1
            out.append(FrameObs(float(sec), segs[j].caption, segs[j].user_visible))
        return out

    def to_dict(self) -> dict:
        return self.model.model_dump(mode="json")


def _field_of(loc: tuple) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "<root>"


def parse_case(data: object, path: Path | str, scenarios: dict[str, str] | None = None) -> Case:
    """Validate one case's JSON data; raise :class:`CaseError` naming the case and field."""
    path = Path(path)
    case_id = data.get("id") if isinstance(data, dict) and isinstance(data.get("id"), str) else path.stem
    if not isinstance(data, dict):
        raise CaseError(path, f"case {case_id}: top level must be a JSON object")
    version = data.get("schema_version")
    if version != SCHEMA_VERSION:
        raise CaseError(path, f"case {case_id}: field schema_version: {version!r} is not the supported "
                              f"{SCHEMA_VERSION!r}")
    try:
        model = CaseModel.model_validate(data)
    except pydantic.ValidationError as exc:
        err = exc.errors()[0]
        loc = tuple(err["loc"])
        msg = err["msg"].removeprefix("Value error, ")
        if "|" in msg:  # a cross-field check names its own field as "field|message"
            sub, msg = msg.split("|", 1)
            loc = (*loc, sub)
        field = _field_of(loc)
        raise CaseError(path, f"case {case_id}: field {field}: {msg}") from None
    if path.suffix == ".json" and path.stem != model.id:
        raise CaseError(path, f"case {case_id}: field id: must equal the file name '{path.stem}'")
    prompt = ""
    if scenarios is not None:
        if model.scenario not in scenarios:
            raise CaseError(path, f"case {case_id}: field scenario: unknown scenario {model.scenario!r} "
                                  f"(known: {', '.join(sorted(scenarios))})")
        prompt = scenarios[model.scenario]
    return Case(model=model, scenario_prompt=prompt, path=path)


def _read_json(path: Path) -> object:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise CaseError(path, f"case {path.stem}: not valid JSON (line {exc.lineno}: {exc.msg})") from None
    except OSError as exc:
        raise CaseError(path, f"cannot read: {exc}") from None


def load_scenarios(suite_dir: Path) -> dict[str, str]:
    path = suite_dir / "scenarios.json"
    data = _read_json(path)
    if not isinstance(data, dict) or not all(
        isinstance(v, dict) and isinstance(v.get("prompt"), str) and v["prompt"] for v in data.values()
    ):
        raise CaseError(path, 'scenarios.json must map scenario id -> {"title": ..., "prompt": "..."}')
    return {k: v["prompt"] for k, v in data.items()}


def suite_dir(suite: str | Path = DEFAULT_SUITE) -> Path:
    p = Path(suite)
    if p.is_dir():
        return p
    p = SUITES_DIR / str(suite)
    if not p.is_dir():
        raise CaseError(p, f"no such suite (known: {', '.join(sorted(d.name for d in SUITES_DIR.iterdir() if d.is_dir()))})")
    return p


def load_case(path: Path | str, suite: str | Path | None = None) -> Case:
    path = Path(path)
    scen = load_scenarios(suite_dir(suite) if suite else path.parent.parent)
    return parse_case(_read_json(path), path, scen)


def load_suite(suite: str | Path = DEFAULT_SUITE, ids: list[str] | None = None) -> list[Case]:
    """Load and cross-check a suite: unique ids, traps pair with a positive of the suite.

    When the suite's ``suite.json`` declares ``n_positive``/``n_negative`` the counts are
    checked too. Returns cases sorted by id.
    """
    root = suite_dir(suite)
    scenarios = load_scenarios(root)
    files = sorted((root / "cases").glob("*.json"))
    if not files:
        raise CaseError(root / "cases", "no case files")
    cases = [parse_case(_read_json(f), f, scenarios) for f in files]
    by_id = {c.id: c for c in cases}
    for c in cases:
        if c.model.polarity == "negative":
            other = by_id.get(c.model.paired_with or "")
            if other is None or not other.positive:
                raise CaseError(c.path, f"case {c.id}: field paired_with: {c.model.paired_with!r} is not a "
                                        "positive case of this suite")
    cases = [replace(c, paired_title=by_id[c.model.paired_with].model.title) if c.model.paired_with else c
             for c in cases]
    by_id = {c.id: c for c in cases}
    meta_path = root / "suite.json"
    if meta_path.exists() and ids is None:
        meta = _read_json(meta_path)
        if isinstance(meta, dict):
            npos = sum(c.positive for c in cases)
            for key, got in (("n_positive", npos), ("n_negative", len(cases) - npos)):
                if key in meta and meta[key] != got:
                    raise CaseError(meta_path, f"suite declares {key}={meta[key]} but holds {got}")
    if ids is not None:
        missing = sorted(set(ids) - set(by_id))
        if missing:
            raise CaseError(root, f"unknown case ids: {', '.join(missing)}")
        cases = [by_id[i] for i in ids]
    return cases


def suite_info(suite: str | Path = DEFAULT_SUITE) -> dict:
    root = suite_dir(suite)
    meta = _read_json(root / "suite.json") if (root / "suite.json").exists() else {}
    return {"name": root.name, **(meta if isinstance(meta, dict) else {})}


def json_schema() -> dict:
    """The JSON schema of a case file (also written to ``case.schema.json`` in the suite)."""
    return CaseModel.model_json_schema()


def pair_name(trap: Case, positive: Case) -> str:
    return f"{trap.model.title} / {positive.model.title}"


def mentions(text: str, keywords: list[str]) -> bool:
    """Whether any keyword occurs in ``text`` as a whole word/phrase (case-insensitive)."""
    low = text.lower()
    return any(re.search(r"\b" + re.escape(k.lower()) + r"\b", low) for k in keywords)
