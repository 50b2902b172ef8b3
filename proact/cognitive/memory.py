"""The Context Encoder's memory bank B_k: three levels, six fields, each ONE sentence.

The bound is what keeps the prompt size flat however long the session is, so it is
enforced here in code and not only asked for in the prompt: a field with several
sentences is merged into one (clauses joined by ``;``) and an over-long field is cut at a
word boundary; both are counted in :data:`NORMALISATION_COUNTS` and logged.

``memory_schema()`` is the JSON schema sent to the LLM as structured output (see
:mod:`proact.cognitive.strict_schema`). Observations live in
:mod:`proact.cognitive.observations`, the plan in :mod:`proact.cognitive.plan`.
"""

from __future__ import annotations

import functools
import logging
import re
from collections import Counter
from typing import Any

from pydantic import BaseModel, ConfigDict, field_validator

from .strict_schema import strict_schema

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


@functools.cache
def memory_schema() -> dict[str, Any]:
    # built once (pydantic takes milliseconds per build); the dict is shared: read-only
    return strict_schema(MemoryBank)
