"""The gesture vocabulary of ProActBench, and reading *one intended gesture* out of free text.

A plan's ``motion_intent`` is free text ("point at the bag on the chair"); the references are
labels. :func:`read_gesture` maps the text onto :data:`GESTURE_VOCABULARY`:

* a label is *named* when its own words or one of its phrases occur as whole words (``*``
  marks a stem, ``~`` joins two parts up to three words apart: ``cross*~arms`` matches
  "cross both arms");
* a mention is *negated* when a negation cue (:data:`NEGATION_CUES`: not, no, never, don't,
  without, avoid, instead of, rather than, ...) stands among the four words before it in the
  same clause (clauses end at ``. , ; : ! ?`` and at "but"/"then"), e.g. "do not point";
* the reading's :attr:`GestureReading.intended` is the one label named when exactly one
  distinct label is named and nothing is negated; otherwise ``None`` (several different
  gestures, a negated one, or none at all: no single intended gesture).

The vocabulary holds the authors' nine official labels and the few gestures proact's own
suite expects that the nine do not cover (a wave, a stop palm, both arms raised, calming
palms down, a stretch). A label outside it matches its own words only (:func:`label_phrases`).
The tables are written from what each gesture is, not fitted to any case's text.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass

#: the authors' nine official labels (normalised: lower case, single spaces) -> phrases describing each
OFFICIAL_GESTURES: dict[str, tuple[str, ...]] = {
    "arms welcome": ("welcom*", "open arms", "arms open", "open*~arms", "spread*~arms", "arms wide"),
    "hand shake": ("handshake*", "shake*~hand*", "hand shake"),
    "forefinger point": ("point*", "forefinger", "index finger"),
    "palms up-high": (
        "palms up",
        "palm up",
        "palms upward",
        "palms facing up",
        "raise*~palms",
        "lift*~palms",
    ),
    "fingers beckon": ("beckon*", "curl*~fingers", "come-here gesture", "come here gesture"),
    "hands cross": ("cross*~hands", "cross*~arms", "cross*~wrists", "hands crossed", "arms crossed"),
    "neck scratch": ("scratch*~neck", "rub*~neck", "neck scratch"),
    "mouth clasp": ("cover*~mouth", "clasp*~mouth", "hand over the mouth", "hand over mouth"),
    "head nod": ("nod*",),
}
#: gestures proact's own suite expects beyond the nine (label -> phrases)
PROACT_GESTURES: dict[str, tuple[str, ...]] = {
    "hand wave": ("wave*", "waving"),
    "stop palm": (
        "stop gesture",
        "stop sign",
        "halt gesture",
        "palm out*",
        "palm forward",
        "raise*~hand*~stop*",
    ),
    "arms raise": ("raise*~both arms", "arms up", "arms raised", "arms in the air", "throw*~arms up"),
    "palms down": (
        "palms down",
        "palm down",
        "palms downward",
        "press*~down",
        "lower*~hands",
        "calming*~gesture",
    ),
    "stretch": ("stretch*",),
}
GESTURE_VOCABULARY: dict[str, tuple[str, ...]] = {**OFFICIAL_GESTURES, **PROACT_GESTURES}

NEGATION_CUES = (
    "not",
    "no",
    "never",
    "nor",
    "don't",
    "dont",
    "do not",
    "without",
    "avoid",
    "avoiding",
    "instead of",
    "rather than",
    "refrain from",
    "n't",
    "skip",
    "stop",
)
_NEG_RE = re.compile(
    r"(?:\b(?:" + "|".join(re.escape(c) for c in NEGATION_CUES if c != "n't") + r")\b|n't\b)"
)
_CLAUSE_END = re.compile(r"[.,;:!?]|\b(?:but|then)\b")
_NEG_WINDOW_WORDS = 4
_PAREN = re.compile(r"[（(][^）)]*[）)]")  # a parenthesised note (either script)


@functools.cache
def phrase_re(phrase: str) -> re.Pattern[str]:
    """A vocabulary phrase as a whole-word regex (``*`` stem, ``~`` up to three words between)."""

    def word(w: str) -> str:
        stem = w.endswith("*")
        return re.escape(w.rstrip("*")) + (r"\w*" if stem else r"(?!\w)")

    parts = [" ".join(word(w) for w in p.split()) for p in phrase.lower().split("~")]
    return re.compile(r"(?<!\w)" + r"(?:\W+\S+){0,3}?\W+".join(parts))


def normalise_label(label: str) -> str:
    """``"HANDS CROSS（轻度）"`` -> ``"hands cross"``: notes dropped, lower case, single spaces."""
    return " ".join(_PAREN.sub(" ", label).lower().split())


def label_phrases(label: str) -> tuple[str, ...]:
    """The label's own words and, for a vocabulary label, its phrases."""
    return (label, *GESTURE_VOCABULARY.get(label, ()))


def _negated(low: str, start: int) -> bool:
    """Whether a negation cue stands among the few words before ``start`` in the same clause."""
    before = low[:start]
    ends = list(_CLAUSE_END.finditer(before))
    clause = before[ends[-1].end() :] if ends else before
    window = " ".join(clause.split()[-_NEG_WINDOW_WORDS:])
    return bool(_NEG_RE.search(window))


@dataclass(frozen=True)
class GestureReading:
    """The labels a text names (not negated), those it negates, and the one intended gesture."""

    named: tuple[str, ...]
    negated: tuple[str, ...]

    @property
    def intended(self) -> str | None:
        return self.named[0] if len(self.named) == 1 and not self.negated else None

    @property
    def why(self) -> str:
        if self.negated:
            return f"negates {', '.join(self.negated)}"
        if not self.named:
            return "names no gesture of the vocabulary"
        if len(self.named) > 1:
            return f"names {len(self.named)} different gestures ({', '.join(self.named)})"
        return f"intends {self.named[0]}"


def read_gesture(text: str, extra_labels: tuple[str, ...] = ()) -> GestureReading:
    """Every vocabulary label (and each of ``extra_labels``) that ``text`` names or negates."""
    low = text.lower()
    named: list[str] = []
    negated: list[str] = []
    for lab in (*GESTURE_VOCABULARY, *(x for x in extra_labels if x not in GESTURE_VOCABULARY)):
        for phrase in label_phrases(lab):
            for m in phrase_re(phrase).finditer(low):
                target = negated if _negated(low, m.start()) else named
                if lab not in target:
                    target.append(lab)
    return GestureReading(tuple(named), tuple(negated))


def gesture_labels(intent: str) -> list[str]:
    """The vocabulary labels a free-text gesture intent names (several when it combines)."""
    return list(read_gesture(intent).named)
