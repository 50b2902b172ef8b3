"""Memory bank, observations and plan models: validation and the one-sentence bound."""

from __future__ import annotations

import json

import pytest
from pydantic import ValidationError

from proact.cognitive.memory import MAX_FIELD_CHARS, MEMORY_FIELDS, MemoryBank, memory_schema, split_sentences
from proact.cognitive.observations import Frame, TranscriptTurn
from proact.cognitive.plan import DIMENSIONS, BehaviorPlan, MotivationScores, parse_plan, plan_schema


def test_three_levels_six_fields():
    m = MemoryBank()
    levels = m.levels()
    assert list(levels) == ["user_analysis", "situation_tracking", "robot_action_history"]
    assert sum(len(v) for v in levels.values()) == 6 == len(MEMORY_FIELDS)
    assert m.is_empty()


def test_multi_sentence_field_is_merged_into_one():
    m = MemoryBank(user_profile="User wears a red coat. Dr. Lee holds a mug! She looks tired.")
    assert len(split_sentences(m.user_profile)) == 1
    assert "red coat" in m.user_profile and "mug" in m.user_profile and "tired" in m.user_profile
    # assignment is validated too (the encoder's updates go through the same bound)
    m.event_timeline = "User entered. User sat down."
    assert len(split_sentences(m.event_timeline)) == 1


def test_abbreviations_do_not_split():
    assert split_sentences("Meeting with Mr. Smith at 3 p.m. today.") == [
        "Meeting with Mr. Smith at 3 p.m. today."
    ]


def test_long_field_is_cut_to_bound():
    m = MemoryBank(workspace_status="cup " * 500)
    assert len(m.workspace_status) <= MAX_FIELD_CHARS


def test_memory_rejects_non_string_and_unknown_fields():
    with pytest.raises(ValidationError):
        MemoryBank(user_profile=3)
    with pytest.raises(ValidationError):
        MemoryBank(mood="happy")


def test_frame_needs_content_and_real_jpeg():
    Frame(t=1.0, caption="a person at the door")
    with pytest.raises(ValidationError):
        Frame(t=1.0)
    with pytest.raises(ValidationError):
        Frame(t=1.0, jpeg=b"PNG....")
    with pytest.raises(ValidationError):
        TranscriptTurn(t=-1.0, speaker="user", text="hi")


def test_scores_bounds_and_triggers():
    s = MotivationScores(**{d: 1 for d in DIMENSIONS} | {"user_intent": 4, "emotional_need": 5})
    assert s.max == 5 and s.at_least(4) == ["user_intent", "emotional_need"]
    with pytest.raises(ValidationError):
        MotivationScores(**{d: 1 for d in DIMENSIONS} | {"user_intent": 6})
    with pytest.raises(ValidationError):
        MotivationScores(**{d: 0 for d in DIMENSIONS})


def test_plan_schema_is_strict_and_roundtrips():
    schema = plan_schema()
    assert schema["additionalProperties"] is False
    assert set(schema["required"]) == {
        "scores",
        "triggered",
        "motion_intent",
        "should_interrupt",
        "dialogue_prefill",
        "locomotion",
        "reasoning",
    }
    loco = schema["$defs"]["LocomotionCommand"]
    assert loco["properties"]["action"]["enum"] == ["move", "turn", "idle"]
    no_scores = plan_schema(with_scores=False)
    assert "scores" not in no_scores["properties"]
    assert set(memory_schema()["required"]) == set(MEMORY_FIELDS)

    data = {
        "scores": {d: 2 for d in DIMENSIONS},
        "triggered": [],
        "motion_intent": "Nod head slowly",
        "should_interrupt": False,
        "dialogue_prefill": "",
        "locomotion": [
            {
                "action": "turn",
                "direction": "left",
                "magnitude": 30,
                "tracking_target": "door",
                "reasoning": "r",
            }
        ],
        "reasoning": "x",
    }
    plan = parse_plan(json.loads(json.dumps(data)))
    assert plan.motivation_score == 2 and plan.channels() == ["gesture", "locomotion"]
    with pytest.raises(ValidationError):
        parse_plan({k: v for k, v in data.items() if k != "scores"})
    assert (
        parse_plan(
            {k: v for k, v in data.items() if k not in ("scores", "triggered")}, with_scores=False
        ).scores
        is None
    )


def test_no_action_plan():
    plan = BehaviorPlan.no_action("failed")
    assert not plan.has_action() and plan.motivation_score == 1
