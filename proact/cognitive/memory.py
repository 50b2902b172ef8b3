"""Data models of the Cognitive System: observations, the memory bank and the behaviour plan.

* Observations: :class:`TranscriptTurn` (``t`` seconds since session start, speaker, text)
  and :class:`Frame` (``t``, JPEG bytes and/or a scene caption).
* :class:`MemoryBank`: the Context Encoder's bounded state, three levels and six fields, each
  held to ONE sentence. The bound is what keeps the prompt size flat however long the
  session is, so it is enforced here in code and not only asked for in the prompt: a field
  with several sentences is merged into one (clauses joined by ``;``) and an over-long field
  is cut at a word boundary; both are counted in :data:`NORMALISATION_COUNTS` and logged.
* :class:`BehaviorPlan`: the Behavior Planner's output: five 1-5 motivation scores, the
  triggered dimensions, the three channels (gesture intent, dialogue, locomotion) and the
  reasoning. Its locomotion commands are :class:`proact.robot.locomotion.LocomotionCommand`,
  the one schema the runtime and the robot adapter also use. ``scores`` is ``None`` for the "w/o motivation assessment" condition.

``plan_schema()``/``memory_schema()`` give the JSON schemas sent to the LLM as structured
output (every property required, no extra properties, as OpenAI's strict mode wants).
Servers differ in enforcing ``minimum``/``maximum``, so callers re-validate with these models.
"""

from __future__ import annotations

import copy
import functools
import logging
import re
from collections import Counter
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

# the one locomotion command schema: the planner emits exactly what the robot adapter runs
from proact.robot.locomotion import LocomotionCommand

log = logging.getLogger(__name__)

#: longest memory field kept, in characters (a long sentence; ~80 tokens)
MAX_FIELD_CHARS = 400
#: how often normalisation changed model output, by kind ("merged_sentences", "truncated")
NORMALISATION_COUNTS: Counter[str] = Counter()
_WARNED: set[tuple[str, str]] = set()


def _note(kind: str, field: str, msg: str, *args: object) -> None:
    """Count every normalisation; warn once per (kind, field), then log at debug level."""
    NORMALISATION_COUNTS[kind] += 1
    if (kind, field) in _WARNED:
        log.debug(msg, *args)
    else:
        _WARNED.add((kind, field))
        log.warning(msg + " (further ones are counted in NORMALISATION_COUNTS)", *args)

# abbreviations whose full stop does not end a sentence
_ABBREV = ("mr", "mrs", "ms", "dr", "prof", "st", "vs", "etc", "e.g", "i.e", "a.m", "p.m", "approx", "no")
_SENT_SPLIT = re.compile(r"(?<=[.!?])\s+(?=[\"'(\[]?[A-Z0-9])")


def split_sentences(text: str) -> list[str]:
    """Split ``text`` into sentences (a full stop after a known abbreviation does not split)."""
    text = " ".join(text.split())
    if not text:
        return []
    parts = _SENT_SPLIT.split(text)
    out: list[str] = []
    for part in parts:
        if out:
            prev_word = out[-1].rsplit(" ", 1)[-1].rstrip(".").lower()
            if prev_word in _ABBREV or re.fullmatch(r"[a-z]", prev_word):
                out[-1] = f"{out[-1]} {part}"
                continue
        out.append(part)
    return out


def one_sentence(text: str, field: str = "field", max_chars: int = MAX_FIELD_CHARS) -> str:
    """Normalise ``text`` to a single sentence of at most ``max_chars`` characters."""
    sentences = split_sentences(text)
    if not sentences:
        return ""
    if len(sentences) > 1:
        _note("merged_sentences", field, "memory %s had %d sentences; merged into one", field, len(sentences))
        head = [s.rstrip(" .!?;") for s in sentences[:-1]]
        sentences = ["; ".join(head + [sentences[-1]])]
    sent = sentences[0]
    if len(sent) > max_chars:
        _note("truncated", field, "memory %s was %d characters; cut to %d", field, len(sent), max_chars)
        cut = sent[: max_chars - 1].rsplit(" ", 1)[0].rstrip(" ,;:")
        sent = cut + "."
    return sent


# ----------------------------------------------------------------------------- observations


class TranscriptTurn(BaseModel):
    """One timestamped speaker turn. ``speaker`` is "user", "agent" or another name."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    t: float = Field(ge=0.0, description="seconds since session start")
    speaker: str = Field(min_length=1)
    text: str

    def line(self) -> str:
        return f"[{self.t:6.1f}s] {self.speaker}: {self.text}"


class Frame(BaseModel):
    """One camera frame: JPEG bytes, a scene caption, or both (at least one)."""

    model_config = ConfigDict(frozen=True, extra="forbid", ser_json_bytes="base64", val_json_bytes="base64")
    t: float = Field(ge=0.0)
    jpeg: bytes | None = None
    caption: str | None = None

    @model_validator(mode="after")
    def _has_content(self) -> Frame:
        if self.jpeg is None and not self.caption:
            raise ValueError("a frame needs JPEG bytes or a caption")
        if self.jpeg is not None and not self.jpeg.startswith(b"\xff\xd8"):
            raise ValueError("frame jpeg does not start with the JPEG SOI marker")
        return self


# ----------------------------------------------------------------------------- memory bank

#: the three levels and their fields, in prompt order
LEVELS: dict[str, tuple[str, ...]] = {
    "user_analysis": ("user_profile", "user_mental_state"),
    "situation_tracking": ("event_timeline", "workspace_status", "unresolved_tasks"),
    "robot_action_history": ("robot_actions",),
}
MEMORY_FIELDS: tuple[str, ...] = tuple(f for fields in LEVELS.values() for f in fields)


class MemoryBank(BaseModel):
    """The bounded memory B_k: six one-sentence fields in three levels (see LEVELS)."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True)
    user_profile: str = ""
    user_mental_state: str = ""
    event_timeline: str = ""
    workspace_status: str = ""
    unresolved_tasks: str = ""
    robot_actions: str = ""

    @field_validator(*MEMORY_FIELDS, mode="before")
    @classmethod
    def _one_sentence(cls, value: Any, info: Any) -> str:
        if value is None:
            return ""
        if not isinstance(value, str):
            raise ValueError(f"{info.field_name} must be a string, got {type(value).__name__}")
        return one_sentence(value, info.field_name)

    def levels(self) -> dict[str, dict[str, str]]:
        return {lvl: {f: getattr(self, f) for f in fields} for lvl, fields in LEVELS.items()}

    def is_empty(self) -> bool:
        return not any(getattr(self, f) for f in MEMORY_FIELDS)

    def char_size(self) -> int:
        return sum(len(getattr(self, f)) for f in MEMORY_FIELDS)


# ----------------------------------------------------------------------------- behaviour plan

Dimension = Literal["visual_scene_change", "user_intent", "conversation_state", "social_protocol", "emotional_need"]
DIMENSIONS: tuple[str, ...] = (
    "visual_scene_change",
    "user_intent",
    "conversation_state",
    "social_protocol",
    "emotional_need",
)
Score = Annotated[int, Field(ge=1, le=5)]


class MotivationScores(BaseModel):
    """Five 1-5 salience scores; the cycle's motivation score is their maximum."""

    model_config = ConfigDict(extra="forbid")
    visual_scene_change: Score
    user_intent: Score
    conversation_state: Score
    social_protocol: Score
    emotional_need: Score

    @property
    def max(self) -> int:
        return max(getattr(self, d) for d in DIMENSIONS)

    def at_least(self, threshold: int) -> list[str]:
        return [d for d in DIMENSIONS if getattr(self, d) >= threshold]

    @classmethod
    def baseline(cls) -> MotivationScores:
        return cls(**{d: 1 for d in DIMENSIONS})


class BehaviorPlan(BaseModel):
    """The plan P_k. Channels empty ("" / false / []) mean no proactive action there."""

    model_config = ConfigDict(extra="forbid")
    scores: MotivationScores | None = None
    triggered: list[Dimension] = Field(default_factory=list)
    motion_intent: str = Field(default="", description="body part + action, e.g. 'raise right hand and wave'")
    should_interrupt: bool = False
    dialogue_prefill: str = ""
    locomotion: list[LocomotionCommand] = Field(default_factory=list)
    reasoning: str = ""

    @property
    def motivation_score(self) -> int | None:
        return None if self.scores is None else self.scores.max

    @property
    def moving_commands(self) -> list[LocomotionCommand]:
        return [c for c in self.locomotion if c.action != "idle"]

    def has_action(self) -> bool:
        """True if any channel carries a proactive action."""
        return bool(self.motion_intent.strip() or self.dialogue_prefill.strip() or self.moving_commands)

    def channels(self) -> list[str]:
        out = []
        if self.motion_intent.strip():
            out.append("gesture")
        if self.dialogue_prefill.strip():
            out.append("dialogue")
        if self.moving_commands:
            out.append("locomotion")
        return out

    @classmethod
    def no_action(cls, reasoning: str = "", with_scores: bool = True) -> BehaviorPlan:
        return cls(scores=MotivationScores.baseline() if with_scores else None, reasoning=reasoning)


# ----------------------------------------------------------------------------- LLM schemas


def _strictify(schema: dict[str, Any]) -> dict[str, Any]:
    """Make every object closed with all properties required (OpenAI strict mode)."""

    def walk(node: Any) -> None:
        if isinstance(node, dict):
            node.pop("title", None)
            node.pop("default", None)
            if node.get("type") == "object" and "properties" in node:
                node["additionalProperties"] = False
                node["required"] = list(node["properties"])
            for v in node.values():
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)

    schema = copy.deepcopy(schema)
    walk(schema)
    return schema


class _PlanOut(BehaviorPlan):
    scores: MotivationScores  # type: ignore[assignment]  # required when motivation is assessed


class _PlanNoScoresOut(BaseModel):
    model_config = ConfigDict(extra="forbid")
    motion_intent: str
    should_interrupt: bool
    dialogue_prefill: str
    locomotion: list[LocomotionCommand]
    reasoning: str


# Schemas are built once (pydantic takes milliseconds per build, every cycle would pay it);
# the returned dicts are shared: treat them as read-only.
@functools.cache
def memory_schema() -> dict[str, Any]:
    return _strictify(MemoryBank.model_json_schema())


@functools.cache
def plan_schema(with_scores: bool = True) -> dict[str, Any]:
    model = _PlanOut if with_scores else _PlanNoScoresOut
    return _strictify(model.model_json_schema())


def parse_plan(data: dict[str, Any], with_scores: bool = True) -> BehaviorPlan:
    """Validate an LLM's plan JSON (raises pydantic.ValidationError on a bad one)."""
    if with_scores:
        return BehaviorPlan.model_validate(_PlanOut.model_validate(data).model_dump())
    return BehaviorPlan.model_validate(_PlanNoScoresOut.model_validate(data).model_dump())
