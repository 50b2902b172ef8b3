"""Score what fired: does a triggering plan's *content* match the case's reference behaviour?

Recall counts a positive trial as a hit when any action fires in its window; it says nothing
about whether the robot did the right thing. :func:`check_behaviour` judges one fired plan
against one case's reference, channel by channel, and :mod:`proact.bench.scoring` reports the
*right-behaviour rate* (hits whose content is right / positive trials, so never above recall)
and the *wrong-reason hits* (hits whose content is wrong) beside recall.

The reference (:func:`reference_of`): a case's structured ``decision.expected`` (case schema
1.2, see :class:`proact.bench.cases.ExpectedBehaviour`), and for an official session the
authors' own labels: gesture labels from ``reference_actions.gesture`` (split on ``→``,
``->``, ``+``, ``,``; parenthesised notes dropped) plus the anchor turn's ``gesture_labels``;
locomotion parsed from ``reference_actions.locomotion`` by :func:`parse_locomotion`; the
reference turn = the anchor turn's speech (what the authors' agent said; withheld from the
replay).

The rules (one per channel; a check that does not apply is absent, never a pass):

* **gesture** applies when the case expects the ``gesture`` channel or its reference says
  ``"none"``. The plan's text is read by :func:`proact.bench.gestures.read_gesture`:
  - reference labels known: right when the text negates nothing, names at least one label,
    every label it names is a reference label, and it names exactly one label, or exactly
    the labels of a reference *sequence* (SES-01: "Arms Welcome → HAND SHAKE"). So a text
    listing every label, negating them ("do not point"), or naming none scores 0;
  - no reference label (a suite case without ``expected.gesture``): right when the text has
    one intended gesture (exactly one label named, nothing negated);
  - reference ``"none"``: right when the plan makes no gesture.
* **dialogue** applies when the case expects the ``dialogue`` channel. Right when the plan
  says something and the dialogue judge accepts it against the reference content: the
  reference turn (``expected.dialogue`` or the official anchor turn), else the case's
  ``decision.behavior`` text. The default judge is :class:`proact.bench.dialogue.SimilarityJudge`
  (``minilm-similarity``: cosine of MiniLM sentence embeddings; right when the similarity
  to the reference reaches ``min_similarity`` *and* exceeds the similarity to every generic
  filler of ``configs/bench/behaviour.yaml``); :class:`proact.bench.dialogue.LLMJudge`
  (``llm-judge``, a 1-5 rubric through a backend) is the optional alternative. The verdict
  names the judge that gave it.
* **locomotion** applies when the case expects ``locomotion`` or its reference names a
  movement or explicitly none. A (kind, direction) reference: right when the plan moves and
  *every* moving command has that kind and direction (a plan trying all directions is
  wrong). ``"none"``: right when no command moves (idle is no movement). Expected but with
  no structured reference (a suite case without ``expected.locomotion``): right when the plan
  moves and all moving commands agree on one (kind, direction). A reference that parses to
  nothing is a :class:`proact.errors.CaseError` (never silently unchecked).

Channels the case neither expects nor sets to "none" are not judged (an extra gesture on a
dialogue-only case is not counted against it; a case says "none" to forbid one).
A plan is *right* when every applicable check passes; a case with no applicable check (a
trap, a missed trial) yields ``None``, never a pass.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

from proact.bench.gestures import (
    _PAREN,
    GESTURE_VOCABULARY,
    gesture_labels,
    label_phrases,
    normalise_label,
    phrase_re,
    read_gesture,
)
from proact.bench.log_schema import CaseAnnotation
from proact.errors import CaseError

__all__ = [
    "GESTURE_VOCABULARY",
    "BehaviourCheck",
    "Reference",
    "check_behaviour",
    "gesture_labels",
    "gesture_matches",
    "normalise_label",
    "parse_locomotion",
    "reference_labels",
    "reference_of",
]

Locomotion = tuple[Literal["move", "turn"], Literal["forward", "backward", "left", "right"]]
#: an explicit "no movement" / "no gesture" reference
NO_MOVEMENT: Literal["none"] = "none"
_NONE_WORDS = ("无", "none", "no", "no movement", "stay", "原地")
# checked in order: a turn is named before any forward cue it may also contain ("右转 120°")
_LOCO_RULES: tuple[tuple[re.Pattern[str], Locomotion], ...] = (
    (re.compile(r"左转|向左转|turn(s|ing)? (to the )?left", re.I), ("turn", "left")),
    (re.compile(r"右转|向右转|turn(s|ing)? (to the )?right", re.I), ("turn", "right")),
    (re.compile(r"后退|退后|step(s)? back|move(s)? back|backward", re.I), ("move", "backward")),
    (re.compile(r"左移|向左走|step(s)? left|move(s)? left", re.I), ("move", "left")),
    (re.compile(r"右移|向右走|step(s)? right|move(s)? right", re.I), ("move", "right")),
    (
        re.compile(r"前进|接近|靠近|走向|走近|前倾|forward|approach|toward|closer|lean", re.I),
        ("move", "forward"),
    ),
)
_LABEL_SPLIT = re.compile(r"→|->|\+|,|，|/")
_SEQUENCE = re.compile(r"→|->|\+")


class DialogueJudge(Protocol):
    """What :func:`check_behaviour` needs of a dialogue judge (:mod:`proact.bench.dialogue`)."""

    kind: str

    def judge(self, said: str, reference: str) -> tuple[bool, dict[str, Any]]: ...


def _split_labels(text: str | None) -> list[str]:
    # notes go first: "HANDS CROSS（轻度，表示…）" holds a comma inside its note
    out: list[str] = []
    for lab in _LABEL_SPLIT.split(_PAREN.sub(" ", text or "")):
        n = normalise_label(lab)
        if n and n not in out:
            out.append(n)
    return out


def reference_labels(ann: CaseAnnotation) -> list[str]:
    """The normalised gesture labels an official session accepts (empty: not an official case)."""
    off = ann.official
    if off is None:
        return []
    out = _split_labels(off.reference_actions.gesture)
    for lab in off.reference_gesture_labels:
        n = normalise_label(lab)
        if n and n not in out:
            out.append(n)
    return out


def gesture_matches(intent: str, labels: list[str]) -> bool:
    """Whether ``intent`` names one of ``labels`` (normalised labels), negated or not."""
    low = intent.lower()
    return any(phrase_re(p).search(low) for lab in labels for p in label_phrases(lab))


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
    raise CaseError(
        where or None,
        f"reference locomotion {text!r} names no known movement "
        "(forward/backward/left/right move or a left/right turn, or 无/none)",
    )


@dataclass(frozen=True)
class Reference:
    """One case's reference behaviour, as the checks read it (see the module docstring)."""

    gestures: tuple[str, ...] | Literal["none"] | None = None  # accepted labels
    sequence: tuple[str, ...] = ()  # an official reference naming several gestures in order
    locomotion: Locomotion | Literal["none"] | None = None
    dialogue: str | None = None
    dialogue_source: str = ""  # "reference turn" or "expected behaviour text"


def reference_of(ann: CaseAnnotation, case_id: str = "") -> Reference:
    """The reference of a case annotation: its ``expected`` block, the official labels, or the text."""
    exp = ann.expected
    gestures: tuple[str, ...] | Literal["none"] | None = None
    loco: Locomotion | Literal["none"] | None = None
    sequence: tuple[str, ...] = ()
    dialogue: str | None
    if ann.official is not None:
        gestures = tuple(reference_labels(ann)) or None
        raw = ann.official.reference_actions.gesture or ""
        if _SEQUENCE.search(raw):
            sequence = tuple(_split_labels(raw))
        loco = parse_locomotion(ann.official.reference_actions.locomotion, case_id)
    if exp is not None and exp.gesture is not None:
        gestures = (
            exp.gesture if exp.gesture == NO_MOVEMENT else tuple(normalise_label(g) for g in exp.gesture)
        )
    if exp is not None and exp.locomotion is not None:
        loco = (
            exp.locomotion
            if exp.locomotion == NO_MOVEMENT
            else (exp.locomotion.action, exp.locomotion.direction)
        )
    if exp is not None and exp.dialogue:
        dialogue, source = exp.dialogue, "reference turn"
    else:
        dialogue, source = (ann.behavior or None), "expected behaviour text"
    return Reference(gestures, sequence, loco, dialogue, source)


@dataclass(frozen=True)
class BehaviourCheck:
    """The verdict on one fired plan: ``checks`` maps each applicable channel to pass/fail;
    ``notes`` says why (the gesture read, the dialogue judge and its figures)."""

    checks: dict[str, bool]
    notes: dict[str, Any] = field(default_factory=dict)

    @property
    def right(self) -> bool | None:
        return all(self.checks.values()) if self.checks else None

    @property
    def failed(self) -> list[str]:
        return sorted(k for k, ok in self.checks.items() if not ok)


def check_gesture(intent: str, ref: Reference) -> tuple[bool, str]:
    """The gesture rule of the module docstring: (right, why)."""
    if ref.gestures == NO_MOVEMENT:
        return (
            not intent.strip(),
            "reference: no gesture" if not intent.strip() else "gestures where none is expected",
        )
    accepted = ref.gestures or ()
    reading = read_gesture(intent, tuple(accepted))
    if not accepted:
        return reading.intended is not None, reading.why
    named = set(reading.named)
    if reading.negated or not named:
        return False, reading.why
    if not named <= set(accepted):
        return False, f"{reading.why}; reference: {', '.join(accepted)}"
    ok = len(named) == 1 or (len(ref.sequence) > 1 and named == set(ref.sequence))
    return ok, reading.why


def check_locomotion(moving: list[tuple[str, str]], ref: Reference) -> tuple[bool, str]:
    """The locomotion rule of the module docstring: (right, why)."""
    got = sorted(set(moving))
    if ref.locomotion == NO_MOVEMENT:
        return not moving, "no movement" if not moving else f"moves {got} where the reference says none"
    if not moving:
        return False, "no movement"
    if ref.locomotion is None:
        return len(got) == 1, f"moves {got}"
    return all(m == tuple(ref.locomotion) for m in moving), f"moves {got}; reference {ref.locomotion}"


def check_behaviour(
    plan: dict[str, Any], ann: CaseAnnotation, case_id: str = "", judge: DialogueJudge | None = None
) -> BehaviourCheck:
    """Judge a fired plan (a ``BehaviorPlan.model_dump()``) against a positive case's reference.

    ``judge`` judges dialogue (default: the configured MiniLM similarity judge, loaded on
    first use). A case with no applicable check yields no verdict.
    """
    intent = str(plan.get("motion_intent") or "").strip()
    speech = str(plan.get("dialogue_prefill") or "").strip()
    moving = [
        (str(c.get("action")), str(c.get("direction")))
        for c in plan.get("locomotion") or []
        if c.get("action") != "idle"
    ]
    ref = reference_of(ann, case_id)
    checks: dict[str, bool] = {}
    notes: dict[str, Any] = {}
    if "gesture" in ann.channels or ref.gestures == NO_MOVEMENT:
        checks["gesture"], notes["gesture"] = check_gesture(intent, ref)
    if "dialogue" in ann.channels:
        if not speech or not ref.dialogue:
            checks["dialogue"] = False
            notes["dialogue"] = {"why": "says nothing" if not speech else "no reference content"}
        else:
            if judge is None:
                from proact.bench.dialogue import default_judge

                judge = default_judge()
            ok, detail = judge.judge(speech, ref.dialogue)
            checks["dialogue"] = ok
            notes["dialogue"] = {"judge": judge.kind, "against": ref.dialogue_source, **detail}
    if ref.locomotion is not None or "locomotion" in ann.channels:
        checks["locomotion"], notes["locomotion"] = check_locomotion(moving, ref)
    return BehaviourCheck(checks, notes)
