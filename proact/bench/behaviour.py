"""Score what fired: does a triggering plan's *content* match the case's reference behaviour?

Recall counts a positive trial as a hit when any action fires in its window; it says nothing
about whether the robot did the right thing. :func:`check_behaviour` judges one fired plan
against one case annotation, channel by channel, and :mod:`proact.bench.scoring` reports the
*right-behaviour rate* (hits whose content is right / positive trials, so never above recall)
and the *wrong-reason hits* (hits whose content is wrong) beside recall.

The matching rule (fixed tables, written from what each label means; not fitted to any case's
text, and with no threshold to tune):

* **dialogue**: expected when the case lists the ``dialogue`` channel (an official session:
  its reference ``dialogue_intent`` is present). Right when ``dialogue_prefill`` is not blank.
  An intent is a paraphrase target, not a sentence, so only presence is checked.
* **gesture**: expected when the case lists the ``gesture`` channel. Right when
  ``motion_intent`` is not blank and, for an official session, names one of the reference
  gesture labels (``reference_actions.gesture`` split on ``→``, ``->``, ``+`` and ``,``, with
  parenthesised notes dropped, plus the anchor turn's ``gesture_labels``). The free-text
  intent is mapped onto the authors' label vocabulary by :data:`GESTURE_VOCABULARY`: each
  label's own words and the phrases that describe that gesture (whole words; ``*`` marks a
  stem, ``~`` joins two words up to three words apart: ``cross*~arms`` matches "cross both
  arms"). A label outside the vocabulary matches its own words only. proact's own cases carry
  channels but no label, so there presence is checked.
* **locomotion**: an official reference is parsed into (kind, direction) by
  :func:`parse_locomotion`: forward moves (前进, 接近, 靠近, 走向, 前倾 lean forward: the
  gait-level command set has no lean, a short forward step is its nearest command), backward
  (后退), turns (左转/右转, with "turn left/right" in English). Right when some moving command has
  that action and direction. An explicit "无"/"none" is a reference of *no* movement: any
  moving command is wrong. Absent (null) is unspecified and not checked. A reference that
  parses to nothing is a :class:`proact.errors.CaseError` (never silently unchecked).
  proact's own cases: presence when ``locomotion`` is expected.

A plan is *right* when every applicable check passes; a check that does not apply (a trap, a
missed trial) yields ``None``, never a pass.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass
from typing import Any, Literal

from proact.bench.log_schema import CaseAnnotation
from proact.errors import CaseError

#: official label (normalised: lower case, single spaces) -> phrases that describe it
GESTURE_VOCABULARY: dict[str, tuple[str, ...]] = {
    "arms welcome": ("welcom*", "open arms", "arms open", "open*~arms", "spread*~arms", "arms wide"),
    "hand shake": ("handshake*", "shake*~hand*", "hand shake"),
    "forefinger point": ("point*", "forefinger", "index finger"),
    "palms up-high": ("palms up", "palm up", "palms upward", "palms facing up", "raise*~palms", "lift*~palms"),
    "fingers beckon": ("beckon*", "curl*~fingers", "come-here gesture", "come here gesture"),
    "hands cross": ("cross*~hands", "cross*~arms", "cross*~wrists", "hands crossed", "arms crossed"),
    "neck scratch": ("scratch*~neck", "rub*~neck", "neck scratch"),
    "mouth clasp": ("cover*~mouth", "clasp*~mouth", "hand over the mouth", "hand over mouth"),
    "head nod": ("nod*",),
}

Locomotion = tuple[Literal["move", "turn"], Literal["forward", "backward", "left", "right"]]
#: an explicit "no movement" reference
NO_MOVEMENT: Literal["none"] = "none"
_NONE_WORDS = ("无", "none", "no", "no movement", "stay", "原地")
# checked in order: a turn is named before any forward cue it may also contain ("右转 120°")
_LOCO_RULES: tuple[tuple[re.Pattern[str], Locomotion], ...] = (
    (re.compile(r"左转|向左转|turn(s|ing)? (to the )?left", re.I), ("turn", "left")),
    (re.compile(r"右转|向右转|turn(s|ing)? (to the )?right", re.I), ("turn", "right")),
    (re.compile(r"后退|退后|step(s)? back|move(s)? back|backward", re.I), ("move", "backward")),
    (re.compile(r"左移|向左走|step(s)? left|move(s)? left", re.I), ("move", "left")),
    (re.compile(r"右移|向右走|step(s)? right|move(s)? right", re.I), ("move", "right")),
    (re.compile(r"前进|接近|靠近|走向|走近|前倾|forward|approach|toward|closer|lean", re.I), ("move", "forward")),
)
_PAREN = re.compile(r"[（(][^）)]*[）)]")
_LABEL_SPLIT = re.compile(r"→|->|\+|,|，|/")


@functools.cache
def _phrase_re(phrase: str) -> re.Pattern[str]:
    def word(w: str) -> str:
        stem = w.endswith("*")
        return re.escape(w.rstrip("*")) + (r"\w*" if stem else r"(?!\w)")

    # "a~b": b within three words after a ("cross both arms", "shake the user's hand")
    parts = [" ".join(word(w) for w in p.split()) for p in phrase.lower().split("~")]
    return re.compile(r"(?<!\w)" + r"(?:\W+\S+){0,3}?\W+".join(parts))


def normalise_label(label: str) -> str:
    """``"HANDS CROSS（轻度）"`` -> ``"hands cross"``: notes dropped, lower case, single spaces."""
    return " ".join(_PAREN.sub(" ", label).lower().split())


def reference_labels(ann: CaseAnnotation) -> list[str]:
    """The normalised gesture labels an official session accepts (empty: not an official case)."""
    off = ann.official
    if off is None:
        return []
    raw = [*_LABEL_SPLIT.split(off.reference_actions.gesture or ""), *off.reference_gesture_labels]
    out: list[str] = []
    for lab in raw:
        n = normalise_label(lab)
        if n and n not in out:
            out.append(n)
    return out


def gesture_labels(intent: str) -> list[str]:
    """The vocabulary labels a free-text gesture intent describes (several when it combines)."""
    low = intent.lower()
    return [lab for lab, phrases in GESTURE_VOCABULARY.items()
            if any(_phrase_re(p).search(low) for p in (lab, *phrases))]


def gesture_matches(intent: str, labels: list[str]) -> bool:
    """Whether ``intent`` names one of ``labels`` (normalised official labels)."""
    low = intent.lower()
    for lab in labels:
        phrases = (lab, *GESTURE_VOCABULARY.get(lab, ()))
        if any(_phrase_re(p).search(low) for p in phrases):
            return True
    return False


def parse_locomotion(text: str | None, where: str = "") -> Locomotion | Literal["none"] | None:
    """An official locomotion reference as (kind, direction), ``"none"`` or ``None`` (unspecified).

    Raises :class:`CaseError` naming ``where`` when the text names no known movement.
    """
    if text is None or not text.strip():
        return None
    t = text.strip()
    if t.lower() in _NONE_WORDS:
        return NO_MOVEMENT
    for pat, loco in _LOCO_RULES:
        if pat.search(t):
            return loco
    raise CaseError(where or None, f"reference locomotion {text!r} names no known movement "
                    "(forward/backward/left/right move or a left/right turn, or 无/none)")


@dataclass(frozen=True)
class BehaviourCheck:
    """The verdict on one fired plan: ``checks`` maps each applicable channel to pass/fail."""

    checks: dict[str, bool]

    @property
    def right(self) -> bool | None:
        return all(self.checks.values()) if self.checks else None

    @property
    def failed(self) -> list[str]:
        return sorted(k for k, ok in self.checks.items() if not ok)


def check_behaviour(plan: dict[str, Any], ann: CaseAnnotation, case_id: str = "") -> BehaviourCheck:
    """Judge a fired plan (a ``BehaviorPlan.model_dump()``) against a positive case's reference.

    Applicable checks: each expected channel, plus locomotion whenever an official reference
    names a movement or explicitly none. A case with no applicable check yields no verdict.
    """
    intent = str(plan.get("motion_intent") or "").strip()
    speech = str(plan.get("dialogue_prefill") or "").strip()
    moving = [(c.get("action"), c.get("direction")) for c in plan.get("locomotion") or []
              if c.get("action") != "idle"]
    checks: dict[str, bool] = {}
    if "dialogue" in ann.channels:
        checks["dialogue"] = bool(speech)
    if "gesture" in ann.channels:
        labels = reference_labels(ann)
        checks["gesture"] = bool(intent) and (not labels or gesture_matches(intent, labels))
    ref = parse_locomotion(ann.official.reference_actions.locomotion, case_id) if ann.official else None
    if ref == NO_MOVEMENT:
        checks["locomotion"] = not moving
    elif ref is not None:
        checks["locomotion"] = ref in moving
    elif "locomotion" in ann.channels:
        checks["locomotion"] = bool(moving)
    return BehaviourCheck(checks)
