"""The planner's rules enforced in code, so a model that ignores its prompt cannot break them.

``enforce(raw_plan, ctx, cfg) -> Enforced(plan, rules)``. Rules, in order of application:

1. ``threshold``: with motivation scores, nothing is done unless the max score >= ``threshold``
   (default :data:`~proact.cognitive.trigger.TRIGGER_THRESHOLD`); ``triggered`` is recomputed
   from the scores.
2. ``dialogue_level``: speech (dialogue_prefill, should_interrupt) only when max == 5;
   ``interrupt_level``: ``should_interrupt`` only at max score
   :data:`~proact.cognitive.trigger.INTERRUPT_LEVEL` (5, the official rule), whatever
   ``dialogue_level`` is set to, and never without scores; ``should_interrupt`` without
   anything to say is cleared.
3. ``locomotion_valid``: a move must go forward/backward, a turn left/right; zero magnitude
   commands are dropped; magnitudes are clipped into ``move_range_m`` / ``turn_range_deg``.
4. ``once_ever``: a gesture or phrase already in the action history (normalised text: lower
   case, punctuation and extra spaces removed) is dropped; so is a turn repeating a previous
   turn (same direction and target), a second turn in one plan, and any turn right after
   the previous cycle's turn (the robot is still turning).
5. ``greet_visible``: a greeting gesture or phrase is dropped when the current frame's
   caption shows nobody; with no caption (image only) visibility is unknown and the rule
   is logged as not applicable.

Before these, placeholder values ("idle attentive", "none", "n/a", ...) are emptied
(``empty_value``) so they do not count as an action.

Every change is recorded as a :class:`RuleApplication`; the caller logs raw and enforced
plans side by side. The action history keeps what the robot actually did (enforced plans).
"""

from __future__ import annotations

import re
import string
from dataclasses import dataclass, field
from typing import Any

from proact.errors import ConfigError

from .plan import BehaviorPlan, LocomotionCommand
from .trigger import INTERRUPT_LEVEL, TRIGGER_THRESHOLD, triggers


@dataclass
class PolicyConfig:
    threshold: int = TRIGGER_THRESHOLD
    dialogue_level: int = 5
    move_range_m: tuple[float, float] = (0.1, 1.5)
    turn_range_deg: tuple[float, float] = (10.0, 180.0)
    once_ever: bool = True
    greet_requires_visible: bool = True

    def __post_init__(self) -> None:
        if not 1 <= self.threshold <= self.dialogue_level <= 5:
            raise ConfigError(
                f"policy needs 1 <= threshold ({self.threshold}) <= dialogue_level ({self.dialogue_level}) <= 5"
            )
        for name in ("move_range_m", "turn_range_deg"):
            lo, hi = getattr(self, name)
            if not 0 < lo <= hi:
                raise ConfigError(f"policy.{name} must satisfy 0 < min <= max, got ({lo}, {hi})")


@dataclass
class RuleApplication:
    rule: str
    channel: str
    detail: str

    def to_dict(self) -> dict[str, str]:
        return {"rule": self.rule, "channel": self.channel, "detail": self.detail}


_PUNCT = str.maketrans({c: " " for c in string.punctuation})


def normalise(text: str) -> str:
    """Lower case, punctuation to spaces, whitespace collapsed: the once-ever match key."""
    return " ".join(text.lower().translate(_PUNCT).split())


@dataclass
class ActionHistory:
    """What the robot has executed: gestures, phrases, turns and moves, with times."""

    gestures: list[tuple[float, str]] = field(default_factory=list)
    phrases: list[tuple[float, str]] = field(default_factory=list)
    turns: list[tuple[float, str, str, float]] = field(default_factory=list)  # t, direction, target, degrees
    moves: list[tuple[float, str, str, float]] = field(default_factory=list)
    last_cycle_turned: bool = False

    def add(self, t: float, plan: BehaviorPlan) -> None:
        if plan.motion_intent.strip():
            self.gestures.append((t, plan.motion_intent))
        if plan.dialogue_prefill.strip():
            self.phrases.append((t, plan.dialogue_prefill))
        turned = False
        for c in plan.locomotion:
            if c.action == "turn":
                self.turns.append((t, c.direction, c.tracking_target, c.magnitude))
                turned = True
            elif c.action == "move":
                self.moves.append((t, c.direction, c.tracking_target, c.magnitude))
        self.last_cycle_turned = turned

    def to_prompt(self, limit: int | None) -> dict[str, list[str]]:
        """The history as the planner sees it; ``limit`` keeps the newest entries (bounded prompt)."""

        def tail(xs: list[Any]) -> list[Any]:
            return xs if limit is None else xs[-limit:]

        return {
            "applied_gestures": [f"t={t:.0f}s {g}" for t, g in tail(self.gestures)],
            "spoken_or_prefilled": [f"t={t:.0f}s {p}" for t, p in tail(self.phrases)],
            "locomotion": [f"t={t:.0f}s turn {d} {m:.0f} deg to {tg}" for t, d, tg, m in tail(self.turns)]
            + [f"t={t:.0f}s move {d} {m:.2f} m to {tg}" for t, d, tg, m in tail(self.moves)],
        }


@dataclass
class PolicyContext:
    """What the rules need besides the plan."""

    history: ActionHistory
    said_by_agent: list[str] = field(default_factory=list)  # agent lines in the transcript
    frame_caption: str | None = None


@dataclass
class Enforced:
    plan: BehaviorPlan
    rules: list[RuleApplication]


_EMPTY_GESTURES = {
    "",
    "none",
    "null",
    "n a",
    "na",
    "idle",
    "idle attentive",
    "stay idle",
    "no gesture",
    "no special gesture",
    "attentive",
}
_EMPTY_SPEECH = {"", "none", "null", "n a", "na", "nothing", "no dialogue", "no speech"}

_GREETING = re.compile(
    r"\b(wav(e|es|ing)|greet(s|ing)?|hello|hi|hey|welcom(e|ing)|good (morning|afternoon|evening))\b", re.I
)
_NOBODY = re.compile(
    r"\b(no one|nobody|no person|no people|no user|no visitor|empty (room|desk|doorway|hall|hallway|office|scene|chair)"
    r"|(user|person|visitor|guest) (is )?(not visible|absent|gone|out of (frame|view))|has left|left the (room|frame|view))\b",
    re.I,
)
_SOMEBODY = re.compile(
    r"\b(user|person|man|woman|visitor|guest|someone|somebody|people|child|kid|he|she|they|colleague|student|"
    r"customer|boy|girl|friend|face|hand|hands)\b",
    re.I,
)


def is_placeholder(channel: str, text: str) -> bool:
    """Whether a gesture or dialogue string means "nothing" ("", "idle attentive", "none", ...)."""
    return normalise(text) in (_EMPTY_GESTURES if channel == "gesture" else _EMPTY_SPEECH)


def user_visible(caption: str | None) -> bool | None:
    """Whether a caption shows a person (None: no caption, so unknown)."""
    if caption is None or not caption.strip():
        return None
    if _NOBODY.search(caption):
        return False
    return bool(_SOMEBODY.search(caption))


def is_greeting(text: str) -> bool:
    return bool(_GREETING.search(text))


def enforce(raw: BehaviorPlan, ctx: PolicyContext, cfg: PolicyConfig | None = None) -> Enforced:
    """The plan after the rules, in order (module docstring), and every rule that changed it;
    ``raw`` is left as it is."""
    cfg = cfg or PolicyConfig()
    plan = raw.model_copy(deep=True)
    rules: list[RuleApplication] = []
    _placeholders(plan, rules)
    _levels(plan, rules, cfg)
    _valid_locomotion(plan, rules, cfg)
    if cfg.once_ever:
        _once_ever(plan, rules, ctx)
    _greet_visible(plan, rules, ctx, cfg)
    return Enforced(plan=plan, rules=rules)


def _clear_all(plan: BehaviorPlan, rules: list[RuleApplication], rule: str, detail: str) -> None:
    if plan.motion_intent:
        rules.append(RuleApplication(rule, "gesture", detail))
    if plan.dialogue_prefill or plan.should_interrupt:
        rules.append(RuleApplication(rule, "dialogue", detail))
    if plan.locomotion:
        rules.append(RuleApplication(rule, "locomotion", detail))
    plan.motion_intent, plan.dialogue_prefill, plan.should_interrupt, plan.locomotion = "", "", False, []


def _placeholders(plan: BehaviorPlan, rules: list[RuleApplication]) -> None:
    """Rule 0: placeholder values mean "nothing" (the prompt's "idle attentive" included), so
    they must not count as an action."""
    if normalise(plan.motion_intent) in _EMPTY_GESTURES:
        if plan.motion_intent.strip():
            rules.append(RuleApplication("empty_value", "gesture", f"{plan.motion_intent!r} is no gesture"))
        plan.motion_intent = ""
    if normalise(plan.dialogue_prefill) in _EMPTY_SPEECH:
        if plan.dialogue_prefill.strip():
            rules.append(
                RuleApplication("empty_value", "dialogue", f"{plan.dialogue_prefill!r} is nothing to say")
            )
        plan.dialogue_prefill = ""


def _levels(plan: BehaviorPlan, rules: list[RuleApplication], cfg: PolicyConfig) -> None:
    """Rules 1-2: the threshold and the dialogue level (where motivation is assessed), and the
    interruption level."""
    if plan.scores is not None:
        top = plan.scores.max
        triggered = plan.scores.at_least(cfg.threshold)
        if list(plan.triggered) != triggered:
            rules.append(
                RuleApplication(
                    "threshold", "triggered", f"model said {list(plan.triggered)}, scores give {triggered}"
                )
            )
            plan.triggered = triggered  # type: ignore[assignment]
        if top < cfg.threshold:
            _clear_all(plan, rules, "threshold", f"max score {top} < {cfg.threshold}")
        elif top < cfg.dialogue_level and (plan.dialogue_prefill or plan.should_interrupt):
            rules.append(
                RuleApplication("dialogue_level", "dialogue", f"max score {top} < {cfg.dialogue_level}")
            )
            plan.dialogue_prefill, plan.should_interrupt = "", False
    # the official interruption rule holds even where the dialogue level is configured lower,
    # and without scores (nothing assessed as urgent) nobody is interrupted
    top_score = plan.scores.max if plan.scores is not None else None
    if plan.should_interrupt and (top_score is None or top_score < INTERRUPT_LEVEL):
        rules.append(
            RuleApplication(
                "interrupt_level",
                "dialogue",
                f"interrupting needs max score {INTERRUPT_LEVEL}, got {top_score}",
            )
        )
        plan.should_interrupt = False
    if plan.should_interrupt and not plan.dialogue_prefill.strip():
        rules.append(RuleApplication("dialogue_level", "dialogue", "interrupt with nothing to say"))
        plan.should_interrupt = False


def _valid_locomotion(plan: BehaviorPlan, rules: list[RuleApplication], cfg: PolicyConfig) -> None:
    """Rule 3: locomotion validity and ranges (a bad direction or a zero magnitude is dropped,
    a magnitude out of range clipped)."""
    kept: list[LocomotionCommand] = []
    for c in plan.locomotion:
        if c.action == "idle":
            kept.append(c)
            continue
        ok_dirs = ("forward", "backward") if c.action == "move" else ("left", "right")
        if c.direction not in ok_dirs:
            rules.append(
                RuleApplication("locomotion_valid", "locomotion", f"{c.action} cannot go {c.direction}")
            )
            continue
        if c.magnitude <= 0:
            rules.append(
                RuleApplication("locomotion_valid", "locomotion", f"{c.action} of magnitude 0 dropped")
            )
            continue
        lo, hi = cfg.move_range_m if c.action == "move" else cfg.turn_range_deg
        clipped = min(max(c.magnitude, lo), hi)
        if clipped != c.magnitude:
            rules.append(
                RuleApplication(
                    "locomotion_valid",
                    "locomotion",
                    f"{c.action} magnitude {c.magnitude:g} clipped to {clipped:g}",
                )
            )
            c = c.model_copy(update={"magnitude": clipped})
        kept.append(c)
    plan.locomotion = kept


def _once_ever(plan: BehaviorPlan, rules: list[RuleApplication], ctx: PolicyContext) -> None:
    """Rule 4: once-ever (on valid commands only): no gesture, phrase or turn twice, no turn
    while the last cycle's is running, one turn per plan."""
    done_gestures = {normalise(g) for _, g in ctx.history.gestures}
    if plan.motion_intent and normalise(plan.motion_intent) in done_gestures:
        rules.append(RuleApplication("once_ever", "gesture", f"already performed: {plan.motion_intent!r}"))
        plan.motion_intent = ""
    said = {normalise(p) for _, p in ctx.history.phrases} | {normalise(s) for s in ctx.said_by_agent}
    if plan.dialogue_prefill and normalise(plan.dialogue_prefill) in said:
        rules.append(RuleApplication("once_ever", "dialogue", f"already said: {plan.dialogue_prefill!r}"))
        plan.dialogue_prefill, plan.should_interrupt = "", False
    done_turns = {(d, normalise(tg)) for _, d, tg, _ in ctx.history.turns}
    kept: list[LocomotionCommand] = []
    for c in plan.locomotion:
        if c.action == "turn":
            if (c.direction, normalise(c.tracking_target)) in done_turns:
                rules.append(
                    RuleApplication(
                        "once_ever", "locomotion", f"turn {c.direction} to {c.tracking_target!r} already done"
                    )
                )
                continue
            if ctx.history.last_cycle_turned:
                rules.append(
                    RuleApplication(
                        "once_ever", "locomotion", "a turn was issued last cycle; robot still turning"
                    )
                )
                continue
            if any(k.action == "turn" for k in kept):
                rules.append(RuleApplication("once_ever", "locomotion", "second turn in one plan"))
                continue
        kept.append(c)
    plan.locomotion = kept


def _greet_visible(
    plan: BehaviorPlan, rules: list[RuleApplication], ctx: PolicyContext, cfg: PolicyConfig
) -> None:
    """Rule 5: greet only a visible person."""
    if cfg.greet_requires_visible and (is_greeting(plan.motion_intent) or is_greeting(plan.dialogue_prefill)):
        visible = user_visible(ctx.frame_caption)
        if visible is None:
            rules.append(
                RuleApplication("greet_visible", "-", "no caption; visibility unknown, greeting kept")
            )
        elif not visible:
            if is_greeting(plan.motion_intent):
                rules.append(RuleApplication("greet_visible", "gesture", "greeting while nobody is visible"))
                plan.motion_intent = ""
            if is_greeting(plan.dialogue_prefill):
                rules.append(RuleApplication("greet_visible", "dialogue", "greeting while nobody is visible"))
                plan.dialogue_prefill, plan.should_interrupt = "", False


def is_triggered(plan: BehaviorPlan, cfg: PolicyConfig | None = None) -> bool:
    """A cycle triggers when the (enforced) plan clears the threshold with a non-empty action."""
    cfg = cfg or PolicyConfig()
    return triggers(plan.has_action(), plan.motivation_score, cfg.threshold)
