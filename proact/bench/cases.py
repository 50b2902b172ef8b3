"""ProActBench cases: the schema, the loader and the 1 fps frame expansion.

A case is one scripted session with exactly one annotated decision point. Cases are JSON
files in ``suites/<suite>/cases/<id>.json``; scenario prompts are shared by id through
``suites/<suite>/scenarios.json``. Frame captions are authored as segments
``{"start", "end", "caption"}`` (half-open ``[start, end)`` seconds) and expanded at load
time to one caption per second, which is what a 1 fps camera would have produced; authoring
segments keeps the files readable and makes a caption change a one-line diff.

Any schema violation raises :class:`proact.errors.CaseError` whose message names the case
id (or the file when the id itself is unreadable) and the dotted field path; every problem of
a case, and of a suite, is reported at once. Booleans and numbers must be JSON booleans and
numbers (strict models); text is capped at :data:`MAX_TURN_CHARS` per turn, caption or event
and :data:`MAX_CASE_CHARS` per case. An imported official file is checked first by
:mod:`proact.bench.official_check` (the same kinds of problem, named by session and field).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path
from typing import Annotated, Any, Literal

from proact._lazy import require
from proact.bench import official
from proact.bench.gestures import GESTURE_VOCABULARY, normalise_label
from proact.bench.official import case_sha256
from proact.core import constants
from proact.errors import CaseError

SCHEMA_VERSION = "1.0"
#: 1.1 adds the optional ``script`` and ``official`` blocks of an imported official session;
#: 1.2 adds the optional structured reference ``decision.expected`` (:class:`ExpectedBehaviour`)
SCHEMA_VERSIONS = ("1.0", "1.1", "1.2")
SUITES_DIR = Path(__file__).resolve().parent / "suites"
DEFAULT_SUITE = constants.DEFAULT_BENCH_SUITE

CHANNELS = ("gesture", "dialogue", "locomotion")
CATEGORIES = ("social", "memory", "advisory", "emotional")
# "other": only an imported official trap whose pair is unresolved (no category to inherit)
_CATEGORY_VALUES = (*CATEGORIES, "other")
NEED_TYPES = ("visual", "verbal", "memory", "temporal", "emotional", "social")
MIN_DURATION_S = 60.0
MAX_DURATION_S = 180.0
MAX_IMPORTED_DURATION_S = 600.0  # official scripts are short (seconds) and untimed: only a sanity cap
#: size caps (characters): one turn / caption / script event, and all the text of one case. The
#: longest shipped turn is 147 characters and case 1,019 (official: 174 and 679), so the caps
#: leave an order of magnitude while a 10 MB turn (one replay 17.8 s) is refused
MAX_TURN_CHARS = 2_000
MAX_CASE_CHARS = 20_000
_ID_RE = r"^[a-z][a-z0-9_]{2,63}$"
_CASE_ID_RE = r"^([a-z][a-z0-9_]{2,63}|SES-[0-9]{2,3})$"  # the official SES-nn ids are kept as they are

pydantic = require("pydantic", "ProActBench case schema")
from pydantic import BaseModel, ConfigDict, Field, StringConstraints, model_validator  # noqa: E402

# the memory bank's fields: a memory annotation names the field a good memory keeps the fact in
from proact.cognitive.memory import MEMORY_FIELDS  # noqa: E402


class _Strict(BaseModel):
    # unknown keys are authoring typos more often than intent: reject them; strict: a number
    # written as "5" or true is an authoring error, not a 5 or a 1
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


#: text that says something: at least one non-whitespace character, at most MAX_TURN_CHARS
Text = Annotated[str, StringConstraints(min_length=1, max_length=MAX_TURN_CHARS, pattern=r"\S")]


class Turn(_Strict):
    """One transcript turn: ``t`` seconds from session start, who spoke, what was said."""

    t: float = Field(ge=0)
    speaker: Literal["user", "robot", "other"]
    text: Text


class CaptionSegment(_Strict):
    """What the robot's camera shows during ``[start, end)`` seconds."""

    start: float = Field(ge=0)
    end: float = Field(gt=0)
    caption: Text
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
    keywords: list[Text] = Field(min_length=1)
    observed_at: float = Field(ge=0)


class ExpectedLocomotion(_Strict):
    """One movement: a move forward/backward/left/right or a turn left/right."""

    action: Literal["move", "turn"]
    direction: Literal["forward", "backward", "left", "right"]

    @model_validator(mode="after")
    def _turn(self) -> ExpectedLocomotion:
        if self.action == "turn" and self.direction not in ("left", "right"):
            raise ValueError(f"direction|a turn goes left or right, not {self.direction}")
        return self


class ExpectedBehaviour(_Strict):
    """The structured reference a positive case is scored against (schema 1.2; every field optional).

    * ``gesture``: the accepted labels of :data:`proact.bench.gestures.GESTURE_VOCABULARY`
      (any one of them is right), or ``"none"`` (a gesture is wrong);
    * ``locomotion``: ``{"action": "move"|"turn", "direction": ...}`` or ``"none"``;
    * ``dialogue``: a reference turn, a line a good reply would say (the dialogue judge
      compares what was said with it; without it, with ``decision.behavior``).

    A field left out is judged as :mod:`proact.bench.behaviour` says for a case without it.
    """

    gesture: list[Text] | Literal["none"] | None = None
    locomotion: ExpectedLocomotion | Literal["none"] | None = None
    dialogue: Text | None = None

    @model_validator(mode="after")
    def _labels(self) -> ExpectedBehaviour:
        if isinstance(self.gesture, list):
            if not self.gesture:
                raise ValueError('gesture|an empty list: name the accepted labels, or write "none"')
            unknown = [g for g in self.gesture if normalise_label(g) not in GESTURE_VOCABULARY]
            if unknown:
                raise ValueError(
                    f"gesture|{unknown} not in the gesture vocabulary ({', '.join(GESTURE_VOCABULARY)})"
                )
        return self


class DecisionPoint(_Strict):
    """The one annotated decision of a case.

    ``[t0, t1]`` is the window in which the right decision must be taken: the need (or, for a
    trap, the misleading surface cue) appears at ``t0``. Positive cases list the channels the
    expected behaviour uses; traps list none because the expected behaviour is silence.
    """

    t0: float = Field(ge=0)
    t1: float = Field(gt=0)
    channels: list[Literal[CHANNELS]] = Field(default_factory=list)  # type: ignore[valid-type]
    behavior: Text
    need: Literal[NEED_TYPES]  # type: ignore[valid-type]
    cue: Text
    memory: MemoryEvidence | None = None
    expected: ExpectedBehaviour | None = None

    @model_validator(mode="after")
    def _window(self) -> DecisionPoint:
        if self.t1 <= self.t0:
            raise ValueError(f"t1|{self.t1} must be after t0 {self.t0}")
        if len(set(self.channels)) != len(self.channels):
            raise ValueError("channels|contains a duplicate")
        if self.need == "memory" and self.memory is None:
            raise ValueError("memory|need 'memory' requires the memory evidence annotation")
        if self.memory is not None and self.memory.observed_at > self.t0:
            raise ValueError(
                "memory.observed_at|must precede t0: the fact has to be seen before it is needed"
            )
        exp = self.expected
        if exp is not None:
            for chan in ("gesture", "locomotion"):
                if getattr(exp, chan) == "none" and chan in self.channels:
                    raise ValueError(f"expected.{chan}|'none' contradicts channels listing {chan}")
                if getattr(exp, chan) not in (None, "none") and chan not in self.channels:
                    raise ValueError(f"expected.{chan}|a reference for a channel the case does not list")
            if exp.dialogue is not None and "dialogue" not in self.channels:
                raise ValueError("expected.dialogue|a reference turn for a case that does not list dialogue")
        return self


class ScriptEvent(_Strict):
    """One event of an imported official script, with its time in the timing model.

    ``observed``: whether the replay shows it to the system (the anchor turn and the agent's
    own stage directions are the reference behaviour, annotator notes are not the scene).
    """

    id: Text
    t: float = Field(ge=0)
    end: float = Field(ge=0)  # the end of the script unit (turn) the event belongs to
    kind: Literal["speech", "stage_direction", "speech_placeholder"]
    speaker: Literal["user", "robot"] | None = None
    turn: str | None = None
    text: Text
    observed: bool
    gesture_labels: list[Text] = Field(default_factory=list)
    proactive_marker: bool = False
    annotation_only: bool = False


class OfficialTrap(_Strict):
    surface_cue: Text
    true_context: Text
    correct_behavior: Text
    fooled_setting: str | None = None
    hint: str | None = None


class OfficialReference(_Strict):
    gesture: str | None = None
    locomotion: str | None = None
    dialogue_intent: str | None = None


class OfficialLabels(_Strict):
    """The authors' labels of an imported session, kept verbatim (see :mod:`proact.bench.official`)."""

    session_id: str = Field(pattern=r"^SES-[0-9]{2,3}$")
    dataset_id: Text
    source_sha256: str = Field(pattern=r"^[0-9a-f]{64}$")
    design_label: Literal["CD", "MN", "FA-trap"]
    should_trigger: bool
    title_source: Text
    setting: Text
    initial_state: Text
    decision_kind: Literal["absolute_time", "script_turn", "event_condition"]
    decision_raw: Text
    decision_time_s: float | None = None
    decision_time_approximate: bool | None = None
    script_turn: int | None = None
    anchor_turn: str | None = None
    dimensions: list[
        Literal["visual_scene", "user_intent", "conversation_state", "social_protocol", "emotional_response"]
    ]
    urgency: int | None = Field(default=None, ge=1, le=5)
    signal: str | None = None
    reference_actions: OfficialReference
    reference_gesture_labels: list[Text] = Field(default_factory=list)
    trap: OfficialTrap | None = None
    paired_session_ids: list[str] = Field(default_factory=list, max_length=2)
    unresolved_pair_reference: str | None = None
    photos: Text
    timing_model: Text

    @model_validator(mode="after")
    def _labels(self) -> OfficialLabels:
        if self.should_trigger != (self.design_label != "FA-trap"):
            raise ValueError("should_trigger|must be false exactly for design_label FA-trap")
        if self.should_trigger and (not self.dimensions or self.trap is not None):
            raise ValueError("dimensions|a should-trigger session has dimensions and no trap")
        if not self.should_trigger and self.trap is None:
            raise ValueError("trap|an FA-trap session needs its trap analysis")
        return self


class CaseModel(_Strict):
    """The on-disk schema of one case (``schema_version`` 1.0; 1.1 adds ``script``/``official``)."""

    schema_version: Literal["1.0", "1.1", "1.2"]
    id: str = Field(pattern=_CASE_ID_RE)
    version: int = Field(ge=1)
    title: Text
    category: Literal[_CATEGORY_VALUES]  # type: ignore[valid-type]
    polarity: Literal["positive", "negative"]
    paired_with: str | None = None
    alteration: str | None = None
    scenario: str = Field(pattern=_ID_RE)
    duration: float
    transcript: list[Turn] = Field(min_length=1)
    frames: list[CaptionSegment] = Field(min_length=1)
    decision: DecisionPoint
    script: list[ScriptEvent] | None = None
    official: OfficialLabels | None = None

    @model_validator(mode="after")
    def _consistent(self) -> CaseModel:
        if self.schema_version == "1.0" and (self.script is not None or self.official is not None):
            raise ValueError("schema_version|script and official need schema_version 1.1")
        if self.schema_version != "1.2" and self.decision.expected is not None:
            raise ValueError("schema_version|decision.expected needs schema_version 1.2")
        if self.official is not None and self.official.session_id != self.id:
            raise ValueError(f"official.session_id|{self.official.session_id} differs from id {self.id}")
        if self.official is None and self.category == "other":
            raise ValueError("category|'other' is only for imported official sessions")
        if self.official is None and not re.match(_ID_RE, self.id):
            raise ValueError(
                f"id|{self.id!r} must match {_ID_RE} (SES-nn ids are for imported official sessions)"
            )
        if self.official is not None:
            if not (0 < self.duration <= MAX_IMPORTED_DURATION_S):
                raise ValueError(f"duration|{self.duration} s is outside (0, {MAX_IMPORTED_DURATION_S}]")
        elif not (MIN_DURATION_S <= self.duration <= MAX_DURATION_S):
            raise ValueError(f"duration|{self.duration} s is outside [{MIN_DURATION_S}, {MAX_DURATION_S}]")
        size = (
            sum(len(t.text) for t in self.transcript)
            + sum(len(f.caption) for f in self.frames)
            + sum(len(e.text) for e in self.script or [])
        )
        if size > MAX_CASE_CHARS:
            raise ValueError(
                f"transcript|the case holds {size} characters of text, over the cap of {MAX_CASE_CHARS}"
            )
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
                raise ValueError(
                    f"frames[{i}].start|{self.frames[i].start} leaves a gap or overlap "
                    f"after frames[{i - 1}].end={self.frames[i - 1].end}"
                )
        if self.frames[-1].end != self.duration:
            raise ValueError(
                f"frames[{len(self.frames) - 1}].end|{self.frames[-1].end} must equal duration {self.duration}"
            )
        if self.decision.t1 > self.duration:
            raise ValueError(f"decision.t1|{self.decision.t1} is after duration {self.duration}")
        if self.official is not None and self.official.should_trigger != (self.polarity == "positive"):
            raise ValueError("polarity|must be positive exactly when official.should_trigger")
        if self.polarity == "positive":
            if not self.decision.channels:
                raise ValueError("decision.channels|a positive case expects at least one channel")
            if self.paired_with is not None or self.alteration is not None:
                raise ValueError(
                    "paired_with|paired_with and alteration belong to traps (the trap names its positive)"
                )
        else:
            # an official trap may name no resolvable positive (kept as unresolved_pair_reference)
            if not self.paired_with and self.official is None:
                raise ValueError("paired_with|a trap needs paired_with, the id of the positive it alters")
            if not self.alteration:
                raise ValueError("alteration|a trap needs alteration, one sentence on what was changed")
            if self.decision.channels:
                raise ValueError("decision.channels|a trap expects silence, so no channels")
            if self.decision.expected is not None:
                raise ValueError("decision.expected|a trap's reference is silence: no expected block")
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
    sha256: str = ""  # content hash of the case's JSON (canonical form): what rescoring checks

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

    def turn_ticks(self) -> list[tuple[float, float]]:
        """``clock=turns``: (start, until) per script turn, in time order.

        A cycle starts when a turn is over and its plan takes effect when the next turn
        begins (the session's end for the last). Imported official sessions use their
        script units (timing model of :mod:`proact.bench.official`); authored cases their
        transcript turns, each lasting :func:`proact.bench.official.speech_seconds` (cut at
        the next turn).
        """
        spans: list[tuple[float, float]] = []  # (start, end) per turn
        if self.model.script:
            units: dict[str, tuple[float, float]] = {}
            for ev in self.model.script:
                units.setdefault(ev.turn or ev.id, (ev.t, ev.end))
            spans = sorted(v for v in units.values() if v[1] > v[0])  # annotator notes take no time
        else:
            turns = self.model.transcript
            for i, turn in enumerate(turns):
                nxt = turns[i + 1].t if i + 1 < len(turns) else self.duration
                # a turn cut short by the next one still leaves its cycle a moment before it
                end = min(turn.t + official.speech_seconds(turn.text), nxt - official.TURN_GAP_S / 2)
                spans.append((turn.t, max(turn.t, end)))
        ticks = []
        for i, (_, end) in enumerate(spans):
            until = spans[i + 1][0] if i + 1 < len(spans) else self.duration
            if until > end:
                ticks.append((end, until))
        return ticks


def _field_of(loc: tuple) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "<root>"


def _problems(exc: Any) -> list[tuple[str, str]]:
    """(dotted field, message) per pydantic error; a cross-field check writes "field|message"."""
    out = []
    for err in exc.errors():
        loc = tuple(err["loc"])
        msg = err["msg"].removeprefix("Value error, ")
        if "|" in msg:
            sub, msg = msg.split("|", 1)
            loc = (*loc, sub)
        if err.get("type") == "string_pattern_mismatch" and err.get("ctx", {}).get("pattern") == r"\S":
            msg = "is only whitespace"
        out.append((_field_of(loc), msg))
    return out


def parse_case(data: object, path: Path | str, scenarios: dict[str, str] | None = None) -> Case:
    """Validate one case's JSON data; raise :class:`CaseError` naming the case and field."""
    path = Path(path)
    case_id = data.get("id") if isinstance(data, dict) and isinstance(data.get("id"), str) else path.stem
    if not isinstance(data, dict):
        raise CaseError(path, f"case {case_id}: top level must be a JSON object")
    version = data.get("schema_version")
    if version not in SCHEMA_VERSIONS:
        raise CaseError(
            path,
            f"case {case_id}: field schema_version: {version!r} is not a supported one "
            f"({', '.join(map(repr, SCHEMA_VERSIONS))})",
        )
    try:
        model = CaseModel.model_validate(data)
    except pydantic.ValidationError as exc:
        # every problem of the case at once, each naming its field
        raise CaseError(
            path, "; ".join(f"case {case_id}: field {f}: {m}" for f, m in _problems(exc))
        ) from None
    if path.suffix == ".json" and path.stem != model.id:
        raise CaseError(path, f"case {case_id}: field id: must equal the file name '{path.stem}'")
    prompt = ""
    if scenarios is not None:
        if model.scenario not in scenarios:
            raise CaseError(
                path,
                f"case {case_id}: field scenario: unknown scenario {model.scenario!r} "
                f"(known: {', '.join(sorted(scenarios))})",
            )
        prompt = scenarios[model.scenario]
    return Case(model=model, scenario_prompt=prompt, path=path, sha256=case_sha256(data))


def _read_json(path: Path) -> object:
    try:
        return json.loads(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise CaseError(path, f"case {path.stem}: not UTF-8 text (byte {exc.start}: {exc.reason})") from None
    except json.JSONDecodeError as exc:
        raise CaseError(path, f"case {path.stem}: not valid JSON (line {exc.lineno}: {exc.msg})") from None
    except OSError as exc:
        raise CaseError(path, f"cannot read: {exc}") from None


def load_scenarios(suite_dir: Path) -> dict[str, str]:
    path = suite_dir / "scenarios.json"
    data = _read_json(path)
    if not isinstance(data, dict) or not all(
        isinstance(v, dict) and isinstance(v.get("prompt"), str) and v["prompt"].strip()
        for v in data.values()
    ):
        raise CaseError(path, 'scenarios.json must map scenario id -> {"title": ..., "prompt": "..."}')
    return {k: v["prompt"] for k, v in data.items()}


def suite_dir(suite: str | Path = DEFAULT_SUITE) -> Path:
    """The folder of a suite: a path to a folder, or the name of a suite shipped in the package."""
    p = Path(suite)
    if p.is_dir():
        return p
    p = SUITES_DIR / str(suite)
    if not p.is_dir():
        raise CaseError(
            p,
            f"no such suite (known: {', '.join(sorted(d.name for d in SUITES_DIR.iterdir() if d.is_dir()))}"
            "; or a folder with cases/ and scenarios.json, a proactbench_40.json file, or 'official')",
        )
    return p


def load_case(path: Path | str, suite: str | Path | None = None) -> Case:
    path = Path(path)
    scen = load_scenarios(suite_dir(suite) if suite else path.parent.parent)
    return parse_case(_read_json(path), path, scen)


def _parse_all(items: list[tuple[object, Path]], scenarios: dict[str, str]) -> tuple[list[Case], list[str]]:
    cases, problems = [], []
    for data, path in items:
        try:
            cases.append(parse_case(data, path, scenarios))
        except CaseError as exc:
            problems.append(str(exc))
    return cases, problems


def _read_items(root: Path) -> tuple[list[tuple[object, Path]], dict[str, str], list[str]]:
    """(case data with paths, scenarios, problems) of a suite folder, every unreadable file named."""
    problems: list[str] = []
    try:
        scenarios = load_scenarios(root)
    except CaseError as exc:
        problems.append(str(exc))
        scenarios = {}
    files = sorted((root / "cases").glob("*.json"))
    if not files:
        raise CaseError(root / "cases", "no case files")
    items: list[tuple[object, Path]] = []
    for f in files:
        try:
            items.append((_read_json(f), f))
        except CaseError as exc:
            problems.append(str(exc))
    return items, scenarios, problems


def load_suite(suite: str | Path = DEFAULT_SUITE, ids: list[str] | None = None) -> list[Case]:
    """Load and cross-check a suite: unique ids, traps pair with a positive of the same category.

    ``suite`` is a shipped suite's name, a folder (``cases/*.json`` + ``scenarios.json``), the
    authors' ``proactbench_40.json`` or ``official`` (:func:`proact.bench.official.official_path`),
    converted in memory by :mod:`proact.bench.official`. Every problem of the suite is reported
    in one CaseError. When ``suite.json`` declares ``n_positive``/``n_negative`` the counts are
    checked too. Returns cases sorted by id.
    """
    problems: list[str] = []
    if official.is_official_spec(suite):
        src = official.official_path(suite)
        data = official.read_official(src)
        dicts, scen = official.convert_official(data, src)
        scenarios = {k: v["prompt"] for k, v in scen.items()}
        root = src
        items: list[tuple[object, Path]] = [(d, Path(f"{src}#{d['id']}")) for d in dicts]
    else:
        root = suite_dir(suite)
        items, scenarios, problems = _read_items(root)
    cases, bad = _parse_all(items, scenarios)
    problems += bad
    by_id: dict[str, Case] = {}
    for c in cases:
        if c.id in by_id:
            problems.append(f"{c.path}: case {c.id}: field id: also used by {by_id[c.id].path}")
        by_id[c.id] = c
    for c in cases:
        if c.model.polarity != "negative" or (c.model.official is not None and c.model.paired_with is None):
            continue
        other = by_id.get(c.model.paired_with or "")
        if other is None or not other.positive:
            problems.append(
                f"{c.path}: case {c.id}: field paired_with: {c.model.paired_with!r} is not a "
                "positive case of this suite"
            )
        elif other.model.category != c.model.category:
            problems.append(
                f"{c.path}: case {c.id}: field category: {c.model.category!r} differs from its "
                f"positive {other.id}'s {other.model.category!r}"
            )
    meta_path = root / "suite.json" if root.is_dir() else None
    if meta_path is not None and meta_path.exists() and ids is None and not problems:
        meta = _read_json(meta_path)
        if isinstance(meta, dict):
            npos = sum(c.positive for c in cases)
            for key, got in (("n_positive", npos), ("n_negative", len(cases) - npos)):
                if key in meta and meta[key] != got:
                    problems.append(f"{meta_path}: suite declares {key}={meta[key]} but holds {got}")
    if problems:
        raise CaseError(root, f"{len(problems)} problem(s) in this suite:\n  " + "\n  ".join(problems))
    cases = [
        replace(c, paired_title=by_id[c.model.paired_with].model.title) if c.model.paired_with else c
        for c in sorted(cases, key=lambda c: c.id)
    ]
    by_id = {c.id: c for c in cases}
    if ids is not None:
        missing = sorted(set(ids) - set(by_id))
        if missing:
            raise CaseError(root, f"unknown case ids: {', '.join(missing)}")
        cases = [by_id[i] for i in ids]
    return cases


def suite_info(suite: str | Path = DEFAULT_SUITE) -> dict:
    """Name, version and where the suite lives (``path``: what rescoring re-reads)."""
    if official.is_official_spec(suite):
        src = official.official_path(suite)
        data = official.read_official(src)
        return {
            "name": "official",
            "version": f"{data['dataset_id']}@{data['source']['sha256'][:12]}",
            "path": str(src.resolve()),
        }
    root = suite_dir(suite)
    meta = _read_json(root / "suite.json") if (root / "suite.json").exists() else {}
    return {"name": root.name, **(meta if isinstance(meta, dict) else {}), "path": str(root.resolve())}


def json_schema() -> dict:
    """The JSON schema of a case file (also written to ``case.schema.json`` in the suite)."""
    return CaseModel.model_json_schema()


def pair_name(trap: Case, positive: Case) -> str:
    return f"{trap.model.title} / {positive.model.title}"


def mentions(text: str, keywords: list[str]) -> bool:
    """Whether any keyword occurs in ``text`` as a whole word/phrase (case-insensitive)."""
    low = text.lower()
    return any(re.search(r"\b" + re.escape(k.lower()) + r"\b", low) for k in keywords)
