"""The heuristic (non-LLM) baseline: deterministic rules over transcript and captions."""

from __future__ import annotations

import asyncio

from proact.cognitive.observations import Frame, TranscriptTurn
from proact.cognitive.system import CognitiveSystem, SystemConfig


def run(turns, frames, duration=60.0):
    system = CognitiveSystem(SystemConfig(condition="heuristic", cycle_s=4.0))

    async def go():
        return [r async for r in system.run_timeline(turns, frames, duration)]

    return system, asyncio.run(go())


def T(t, text, speaker="user"):
    return TranscriptTurn(t=float(t), speaker=speaker, text=text)


def fired(recs):
    return [(r.t_start, r.plan.motion_intent, r.plan.dialogue_prefill) for r in recs if r.triggered]


def test_memory_recall_greeting_and_empathy():
    turns = [
        T(5, "I put my keys on the shelf."),
        T(30, "Ugh, I'm so frustrated with this report."),
        T(50, "Where did I put my keys?"),
    ]
    frames = [
        Frame(t=1, caption="A woman walks in through the door"),
        Frame(t=40, caption="The user sits at the desk"),
    ]
    system, recs = run(turns, frames)
    events = fired(recs)
    assert events[0][0] == 4.0 and "wave" in events[0][1].lower()  # greeting right after arrival
    assert any("empathy" in g.lower() for _, g, _ in events)
    recall = [d for _, _, d in events if d]
    assert recall == ["You put your keys on shelf."]
    assert system.memory.workspace_status == "Placed items: keys on shelf."
    # the greeting is not repeated although the arrival caption stays in view for 40 s
    assert sum("wave" in g.lower() for _, g, _ in events) == 1


def test_negation_and_trap_do_not_fire():
    turns = [T(5, "I'm not tired at all, this is fine."), T(20, "The report is going well.")]
    frames = [Frame(t=float(t), caption="The user sits at the desk typing") for t in range(0, 60, 5)]
    _, recs = run(turns, frames)
    assert fired(recs) == []
    assert all(r.max_score == 1 for r in recs)


def test_hazard_speaks_and_interrupts():
    frames = [
        Frame(t=0, caption="The user reads at the table"),
        Frame(t=10, caption="The kettle is boiling over on the stove"),
    ]
    _, recs = run([T(2, "I'll just read a bit.")], frames, duration=20.0)
    hits = [r for r in recs if r.triggered]
    assert hits and hits[0].t_start == 12.0
    assert hits[0].plan.should_interrupt and "kettle" in hits[0].plan.dialogue_prefill


def test_reminder_and_turn_request_and_determinism():
    turns = [
        T(3, "Please remind me to call the dentist."),
        T(20, "Can you turn to the left?"),
        T(40, "Okay, bye, heading out now."),
    ]
    frames = [Frame(t=float(t), caption="A man stands by the desk") for t in range(0, 60, 10)]
    _, a = run(turns, frames)
    _, b = run(turns, frames)
    assert [r.comparable() for r in a] == [r.comparable() for r in b]
    loco = [[c.model_dump() for c in r.plan.locomotion] for r in a if r.plan.locomotion]
    assert loco == [
        [
            {
                "action": "turn",
                "direction": "left",
                "magnitude": 45.0,
                "tracking_target": "direction the user pointed to",
                "reasoning": "explicit request",
            }
        ]
    ]
    speech = [r.plan.dialogue_prefill for r in a if r.plan.dialogue_prefill]
    assert speech == ["Before you go, you asked me to remind you to call the dentist."]


def test_keywords_match_whole_words_only():
    from proact.cognitive.baselines.heuristic import DISTRESS, JOY, _hits

    # issue 14: substrings fired for the wrong reason ("ugh" inside "thought", "sad" in "crusade")
    assert _hits("I thought about the crusade", DISTRESS) == []
    assert _hits("ugh, this again", DISTRESS) == ["ugh"]
    assert _hits("so frustrating today", DISTRESS) == ["frustrat"]  # a marked stem continues
    assert _hits("I'm not frustrated", DISTRESS) == []  # negation still cancels
    assert _hits("we won", JOY) == ["won"] and _hits("wonderful weather", JOY) == []
