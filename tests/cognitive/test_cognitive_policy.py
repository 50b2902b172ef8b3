"""The planner rules enforced in code (policy.py)."""

from __future__ import annotations

import pytest

from proact.cognitive.plan import DIMENSIONS, BehaviorPlan, LocomotionCommand, MotivationScores
from proact.cognitive.policy import (
    ActionHistory,
    PolicyConfig,
    PolicyContext,
    enforce,
    is_triggered,
    normalise,
    user_visible,
)
from proact.errors import ConfigError


def scores(**kw) -> MotivationScores:
    return MotivationScores(**({d: 1 for d in DIMENSIONS} | kw))


def plan(top: dict, **kw) -> BehaviorPlan:
    return BehaviorPlan(scores=scores(**top), **kw)


def ctx(
    caption: str | None = "the user stands at the desk", history: ActionHistory | None = None, said=()
) -> PolicyContext:
    return PolicyContext(history=history or ActionHistory(), said_by_agent=list(said), frame_caption=caption)


def turn(direction="left", mag=30.0, target="poster") -> LocomotionCommand:
    return LocomotionCommand(action="turn", direction=direction, magnitude=mag, tracking_target=target)


def rules_of(e) -> list[str]:
    return [r.rule for r in e.rules]


def test_below_threshold_clears_every_channel():
    raw = plan(
        {"user_intent": 3},
        motion_intent="Nod head",
        dialogue_prefill="Hi",
        locomotion=[turn()],
        triggered=["user_intent"],
    )
    e = enforce(raw, ctx())
    assert not e.plan.has_action() and e.plan.triggered == []
    assert "threshold" in rules_of(e)
    assert not is_triggered(e.plan)
    assert raw.motion_intent == "Nod head"  # the raw plan is untouched (both are logged)


def test_dialogue_only_at_five():
    raw = plan(
        {"emotional_need": 4},
        motion_intent="Tilt head to show concern",
        dialogue_prefill="Are you ok?",
        should_interrupt=True,
    )
    e = enforce(raw, ctx())
    assert e.plan.motion_intent and not e.plan.dialogue_prefill and not e.plan.should_interrupt
    assert e.plan.triggered == ["emotional_need"]
    assert is_triggered(e.plan)
    e5 = enforce(plan({"emotional_need": 5}, dialogue_prefill="Are you ok?", should_interrupt=True), ctx())
    assert e5.plan.dialogue_prefill == "Are you ok?" and e5.plan.should_interrupt


def test_interrupt_without_words_is_cleared():
    e = enforce(plan({"user_intent": 5}, should_interrupt=True), ctx())
    assert not e.plan.should_interrupt and "dialogue_level" in rules_of(e)


def test_once_ever_gestures_phrases_turns_with_normalised_text():
    h = ActionHistory()
    h.add(
        3.0,
        plan(
            {"social_protocol": 5},
            motion_intent="Raise right hand and wave.",
            dialogue_prefill="Welcome to the lab!",
            locomotion=[turn("left", 45, "Poster")],
        ),
    )
    h.last_cycle_turned = False
    raw = plan(
        {"social_protocol": 5},
        motion_intent="raise right hand, and WAVE",
        dialogue_prefill="welcome to the lab",
        locomotion=[turn("left", 30, "poster"), turn("right", 30, "door")],
    )
    e = enforce(raw, ctx(history=h))
    assert e.plan.motion_intent == "" and e.plan.dialogue_prefill == ""
    assert [c.direction for c in e.plan.locomotion] == ["right"]
    assert rules_of(e).count("once_ever") == 3
    # an agent line already spoken in the transcript also blocks the phrase
    e2 = enforce(
        plan({"user_intent": 5}, dialogue_prefill="The kettle is hot."), ctx(said=["the kettle is HOT"])
    )
    assert e2.plan.dialogue_prefill == ""


def test_no_turn_right_after_a_turn():
    h = ActionHistory()
    h.add(1.0, plan({"user_intent": 5}, locomotion=[turn("left", 30, "poster")]))
    e = enforce(plan({"user_intent": 5}, locomotion=[turn("right", 30, "door")]), ctx(history=h))
    assert e.plan.locomotion == []
    h.add(5.0, BehaviorPlan.no_action())  # one cycle without a turn
    e = enforce(plan({"user_intent": 5}, locomotion=[turn("right", 30, "door")]), ctx(history=h))
    assert len(e.plan.locomotion) == 1


def test_magnitudes_clipped_and_invalid_commands_dropped():
    loco = [
        LocomotionCommand(action="move", direction="forward", magnitude=3.0, tracking_target="user"),
        LocomotionCommand(action="move", direction="left", magnitude=0.4, tracking_target="user"),
        LocomotionCommand(action="turn", direction="forward", magnitude=30, tracking_target="x"),
        LocomotionCommand(action="move", direction="backward", magnitude=0.0, tracking_target="x"),
    ]
    e = enforce(plan({"user_intent": 4}, locomotion=loco + [turn("right", 500, "door")]), ctx())
    mags = [(c.action, c.magnitude) for c in e.plan.locomotion]
    assert mags == [("move", 1.5), ("turn", 180.0)]
    e = enforce(
        plan({"user_intent": 4}, locomotion=[turn("left", 2, "door")]),
        ctx(),
        PolicyConfig(turn_range_deg=(10, 90)),
    )
    assert e.plan.locomotion[0].magnitude == 10


def test_greeting_only_when_user_visible():
    raw = plan(
        {"social_protocol": 5},
        motion_intent="Raise right hand and wave hello",
        dialogue_prefill="Good morning!",
    )
    gone = enforce(raw, ctx(caption="An empty doorway, no one in view"))
    assert not gone.plan.has_action() and rules_of(gone).count("greet_visible") == 2
    here = enforce(raw, ctx(caption="A man in a grey coat walks in"))
    assert here.plan.motion_intent and here.plan.dialogue_prefill
    unknown = enforce(raw, ctx(caption=None))
    assert unknown.plan.motion_intent and "greet_visible" in rules_of(unknown)
    # a non-greeting gesture is not affected by visibility
    nod = enforce(plan({"emotional_need": 4}, motion_intent="Nod head slowly"), ctx(caption="empty room"))
    assert nod.plan.motion_intent


def test_visibility_and_normalise():
    assert user_visible("A woman sits at the desk") is True
    assert user_visible("The kettle on the counter") is False
    assert user_visible("The user has left the room") is False
    assert user_visible(None) is None
    assert normalise("  Wave, HELLO!! ") == "wave hello"


def test_no_scores_plans_skip_threshold_but_keep_other_rules():
    raw = BehaviorPlan(motion_intent="Wave hello", locomotion=[turn("left", 400, "door")])
    e = enforce(raw, ctx(caption="nobody here"))
    assert e.plan.motion_intent == "" and e.plan.locomotion[0].magnitude == 180
    assert is_triggered(e.plan)


def test_bad_policy_config():
    with pytest.raises(ConfigError):
        PolicyConfig(threshold=5, dialogue_level=4)
    with pytest.raises(ConfigError):
        PolicyConfig(move_range_m=(0, 1))


def test_placeholder_values_are_not_actions():
    e = enforce(plan({"user_intent": 4}, motion_intent="Idle attentive.", dialogue_prefill="N/A"), ctx())
    assert not e.plan.has_action() and not is_triggered(e.plan)
    assert [r.rule for r in e.rules][:2] == ["empty_value", "empty_value"]
