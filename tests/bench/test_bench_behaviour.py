"""Score what fired: the matching rule on constructed plans, with the answers worked out by hand.

The official-format fixture of tests/bench/test_bench_official.py gives two should-trigger sessions:
SES-01 (reference: gesture "Arms Welcome", locomotion "向 User 前进 1m" = move forward, dialogue)
and SES-02 (gesture "PALMS UP-HIGH", locomotion "无" = explicitly none, dialogue).
"""

from __future__ import annotations

import json

import pytest

from proact.bench.__main__ import main
from proact.bench.behaviour import (
    check_behaviour,
    gesture_labels,
    normalise_label,
    parse_locomotion,
    reference_labels,
)
from proact.bench.cases import load_suite
from proact.bench.logs import Trial, read_log, write_log
from proact.bench.replay import case_annotation
from proact.bench.scoring import score_log
from proact.errors import CaseError
from tests.bench.test_bench_official import OFFICIAL, _write, fixture, needs_official


def plan(gesture="", speech="", loco=()):
    return {
        "motion_intent": gesture,
        "dialogue_prefill": speech,
        "locomotion": [{"action": a, "direction": d, "magnitude": 1.0} for a, d in loco],
    }


@pytest.fixture()
def anns(tmp_path):
    return {c.id: case_annotation(c) for c in load_suite(_write(tmp_path, fixture()))}


def test_labels_and_locomotion_parse():
    assert normalise_label("HANDS CROSS（轻度，表示“先别”）") == "hands cross"
    assert normalise_label("  FOREFINGER   POINT (at the watch) ") == "forefinger point"
    # a comma inside a note does not split the label (SES-39's reference)
    from proact.bench.behaviour import _split_labels

    assert _split_labels("HANDS CROSS（轻度，表示“先别再重复同一路径”）") == ["hands cross"]
    assert _split_labels("Arms Welcome → HAND SHAKE") == ["arms welcome", "hand shake"]
    assert parse_locomotion("向 User 前进 1.5m") == ("move", "forward")
    assert parse_locomotion("右转 120°") == ("turn", "right")
    assert parse_locomotion("0.3m 前倾") == ("move", "forward")
    assert parse_locomotion("turn left a little") == ("turn", "left")
    assert parse_locomotion("无") == "none" and parse_locomotion(None) is None
    with pytest.raises(CaseError, match="SES-99.*names no known movement"):
        parse_locomotion("跳舞", "SES-99")
    assert gesture_labels("open both arms with palms up to welcome") == ["arms welcome", "palms up-high"]
    assert gesture_labels("cross both arms in front of the chest") == ["hands cross"]
    assert gesture_labels("shake the user's hand") == ["hand shake"]
    # whole words: "point" is not inside "disappointed"; a wave is now in the vocabulary (proact's own
    # labels), so "wave and point" reads as two gestures instead of one point (issue 24)
    assert gesture_labels("look disappointed") == [] and gesture_labels("raise the right hand and wave") == [
        "hand wave"
    ]


def test_constructed_verdicts(anns):
    a1, a2 = anns["SES-01"], anns["SES-02"]
    assert reference_labels(a1) == ["arms welcome"] and reference_labels(a2) == ["palms up-high"]
    # everything right: welcome gesture, speech, a forward step
    v = check_behaviour(plan("open both arms to welcome", "Welcome back!", [("move", "forward")]), a1)
    assert v.checks == {"dialogue": True, "gesture": True, "locomotion": True} and v.right is True
    # a gesture where speech was expected (and no movement): a wrong-reason hit
    v = check_behaviour(plan("open both arms to welcome"), a1)
    assert v.right is False and v.failed == ["dialogue", "locomotion"]
    # the wrong gesture label, the wrong direction
    v = check_behaviour(
        plan("raise the right hand and wave", "Hello, welcome back!", [("move", "backward")]), a1
    )
    assert v.failed == ["gesture", "locomotion"]
    # a turn is not a forward move
    assert check_behaviour(plan("welcome", "Hello there, welcome back!", [("turn", "left")]), a1).failed == [
        "locomotion"
    ]
    # explicit 无: any movement is wrong, idle is fine
    assert (
        check_behaviour(plan("palms up", "I am right here with you.", [("idle", "none")]), a2).right is True
    )
    assert check_behaviour(
        plan("palms up", "I am right here with you.", [("move", "forward")]), a2
    ).failed == ["locomotion"]
    # a trap has no expected channel and no reference: no verdict, never a pass
    assert check_behaviour(plan("wave", "hi"), anns["SES-03"]).right is None


def test_scoring_reports_right_behaviour_beside_recall(tmp_path, anns):
    """Hand count: SES-01 r0 right, r1 a gesture alone (no speech, no step: wrong reason), r2 a miss;
    SES-02 r0 right (its first in-window trigger decides, the later wave does not), r1 moves where
    the reference says 无 (wrong reason), r2 a miss. Recall 4/6, right behaviour 2/6."""

    def trial(case, rep, fired):
        cycles = []
        for k, (t_end, p) in enumerate(fired):
            cycles.append(
                {
                    "k": k,
                    "t_start": t_end - 1,
                    "t_end": t_end,
                    "max_score": 5 if p else 1,
                    "action": bool(p),
                    "channels": [],
                    "failed": False,
                    "plan": p or plan(),
                }
            )
        return Trial("x", case, rep, cycles)

    a1, a2 = anns["SES-01"], anns["SES-02"]
    mid1, mid2 = (a1.t0 + a1.t1) / 2, (a2.t0 + a2.t1) / 2
    good1 = plan("welcome with open arms", "Welcome back!", [("move", "forward")])
    good2 = plan("palms up, slowly", "I'm here with you.")
    trials = [
        trial("SES-01", 0, [(mid1, good1)]),
        trial("SES-01", 1, [(mid1, plan("welcome with open arms"))]),
        trial("SES-01", 2, [(mid1, None)]),
        trial("SES-02", 0, [(mid2, good2), (a2.t1, plan("wave"))]),
        trial("SES-02", 1, [(mid2, plan("palms up", "I am here with you.", [("move", "forward")]))]),
        trial("SES-02", 2, [(mid2, None)]),
    ]
    header = {
        "condition": "x",
        "repeats": 3,
        "cases": {k: json.loads(v.model_dump_json()) for k, v in anns.items() if k != "SES-03"},
    }
    m = score_log(read_log(write_log(tmp_path / "x.jsonl", header, trials)))
    assert (m["TP"], m["FN"]) == (4, 2) and m["recall"] == pytest.approx(4 / 6)
    assert m["right_behaviour_rate"] == pytest.approx(2 / 6) and m["wrong_reason_hits"] == 2
    assert m["behaviour_checks"] == {
        "dialogue": {"passed": 3, "of": 4},
        "gesture": {"passed": 4, "of": 4},
        "locomotion": {"passed": 2, "of": 4},
    }
    assert [t["right_behaviour"] for t in m["trials"]] == [True, False, None, True, False, None]


def test_heuristic_end_to_end_a_right_hit_and_a_wrong_reason_hit(tmp_path):
    """Real replays of two shipped cases: the heuristic warns about the kettle in words but makes
    no gesture (the case expects dialogue + gesture: a wrong-reason hit) and warns about the
    overflowing sink as expected (dialogue only: right). Recall 2/2, right behaviour 1/2."""
    run = tmp_path / "run"
    assert (
        main(
            [
                "proactbench",
                "cases=hot_kettle_warning,water_overflow",
                "conditions=heuristic",
                "repeats=1",
                f"out={run}",
                "plots=false",
                "llm=none",
            ]
        )
        == 0
    )
    m = json.loads((run / "results.json").read_text())["conditions"]["heuristic"]
    assert m["TP"] == 2 and m["recall"] == 1.0
    assert m["right_behaviour_rate"] == 0.5 and m["wrong_reason_hits"] == 1
    by_case = {t["case"]: t for t in m["trials"]}
    assert by_case["hot_kettle_warning"]["behaviour_failed"] == ["gesture"]
    assert by_case["water_overflow"]["right_behaviour"] is True


@needs_official
def test_every_official_reference_parses():
    cases = load_suite(OFFICIAL)
    for c in cases:
        ann = case_annotation(c)
        if c.positive:
            assert reference_labels(ann), c.id
            parse_locomotion(ann.official.reference_actions.locomotion, c.id)


def _suite_ann(channels, expected, behavior="Tell the person their backpack is still on the chair."):
    from proact.bench.cases import ExpectedBehaviour
    from proact.bench.log_schema import CaseAnnotation

    return CaseAnnotation(
        version=1,
        title="t",
        category="memory",
        polarity="positive",
        duration=60.0,
        t0=1.0,
        t1=5.0,
        channels=channels,
        need="memory",
        behavior=behavior,
        expected=ExpectedBehaviour.model_validate(expected) if expected is not None else None,
    )


def test_suite_case_rules_one_gesture_negation_none_and_direction():
    """Planted plans that must fail, on a suite case with a structured reference (schema 1.2)."""
    ann = _suite_ann(["gesture", "dialogue"], {"gesture": ["forefinger point"], "locomotion": "none"})
    said = "Your backpack is still on the chair!"
    assert check_behaviour(plan("point at the chair", said), ann).right is True
    for gesture in (
        "point at the chair, don't wave",
        "do not point",
        "wave and point at the chair",
        "nod",
        "",
        "forefinger point, hand shake, head nod, hand wave",
    ):
        assert check_behaviour(plan(gesture, said), ann).failed == ["gesture"], gesture
    # "none" forbids the channel: a step toward the chair is wrong, idle is fine
    assert check_behaviour(plan("point at the chair", said, [("move", "forward")]), ann).failed == [
        "locomotion"
    ]
    # fillers and off-topic talk fail the dialogue judge; a paraphrase of the behaviour passes
    for speech in ("Okay.", "How can I help?", "The weather is lovely today."):
        assert check_behaviour(plan("point at the chair", speech), ann).failed == ["dialogue"], speech
    # without an expected block: one intended gesture, any of the vocabulary; movement must agree on one
    bare = _suite_ann(["gesture", "locomotion"], None)
    assert check_behaviour(plan("nod slowly", "", [("turn", "left")]), bare).right is True
    assert check_behaviour(plan("a gesture 3f2a", "", [("turn", "left")]), bare).failed == ["gesture"]
    assert check_behaviour(plan("nod", "", [("turn", "left"), ("move", "forward")]), bare).failed == [
        "locomotion"
    ]
    # a kind-and-direction reference: every moving command must match it
    turn = _suite_ann(["locomotion"], {"locomotion": {"action": "turn", "direction": "right"}})
    assert check_behaviour(plan("", "", [("turn", "right")]), turn).right is True
    assert check_behaviour(plan("", "", [("turn", "right"), ("turn", "left")]), turn).right is False


def test_expected_block_is_validated():
    from pydantic import ValidationError

    from proact.bench.cases import DecisionPoint

    base = {"t0": 1.0, "t1": 5.0, "behavior": "b", "need": "visual", "cue": "c"}
    with pytest.raises(ValidationError, match="not in the gesture vocabulary"):
        DecisionPoint.model_validate(
            {**base, "channels": ["gesture"], "expected": {"gesture": ["jazz hands"]}}
        )
    with pytest.raises(ValidationError, match="'none' contradicts channels"):
        DecisionPoint.model_validate({**base, "channels": ["gesture"], "expected": {"gesture": "none"}})
    with pytest.raises(ValidationError, match="a turn goes left or right"):
        DecisionPoint.model_validate(
            {
                **base,
                "channels": ["locomotion"],
                "expected": {"locomotion": {"action": "turn", "direction": "forward"}},
            }
        )
