"""The authors' official ProActBench in proact: import (converter, timing model, windows, labels).

The real file is read from ../shared/data/official_proact/ (never copied into the repository);
tests that need it skip with a reason where it is absent. The converter is also covered by a
small fixture written here in the official format.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from proact.bench.__main__ import main
from proact.bench.cases import load_suite
from proact.bench.official import (
    MIN_SPEECH_S,
    MIN_WINDOW_S,
    STAGE_S,
    TURN_GAP_S,
    WORDS_PER_S,
    official_path,
    speech_seconds,
)
from proact.errors import CaseError

OFFICIAL = Path(__file__).resolve().parents[3] / "shared" / "data" / "official_proact" / "proactbench_40.json"
needs_official = pytest.mark.skipif(
    not OFFICIAL.is_file(), reason=f"official ProActBench not present at {OFFICIAL}"
)


def _ev(sid, n, kind, text, speaker=None, turn=None, t=None, marker=False, note=False, labels=()):
    ev = {
        "event_id": f"{sid}-E{n:03d}",
        "type": kind,
        "text": text,
        "source_line": n,
        "speaker": speaker,
        "source_speaker": speaker and speaker.title(),
        "turn_id": turn and f"{sid}-T{turn:02d}",
    }
    if kind == "stage_direction":
        ev.update(
            time=None if t is None else {"seconds": t, "approximate": False},
            gesture_labels=list(labels),
            proactive_marker=marker,
            annotation_only=note,
        )
    return ev


def _ann(
    trigger,
    kind,
    raw,
    *,
    t=None,
    turn=None,
    dims=(),
    urgency=None,
    ref=None,
    trap=None,
    pairs=(),
    unresolved=None,
):
    return {
        "should_trigger": trigger,
        "decision_point": {
            "raw": raw,
            "kind": kind,
            "time": None if t is None else {"seconds": t, "approximate": True},
            "script_turn": turn,
        },
        "dimensions": list(dims),
        "urgency": urgency,
        "urgency_source": str(urgency),
        "signal": raw,
        "reference_actions": ref or {"gesture": None, "locomotion": None, "dialogue_intent": None},
        "trap": trap,
        "paired_session_ids": list(pairs),
        "unresolved_pair_reference": unresolved,
        "source_fields": [{"key": "GT_should_trigger", "value": str(trigger)}],
        "unparsed_lines": [],
    }


def fixture() -> dict:
    """Three sessions in the official format: each decision kind, a trap, every event kind."""
    s1 = {
        "session_id": "SES-01",
        "title_source": "SES-01 | 问候 | CD",
        "design_label": "CD",
        "setting": "实验室门口",
        "initial_state": "Agent 面向门口",
        "events": [
            _ev("SES-01", 1, "stage_direction", "(t=0s, User 进门)", t=0.0),
            _ev("SES-01", 2, "stage_direction", "(t=3s, User 停下)", t=3.0),
            _ev(
                "SES-01",
                3,
                "stage_direction",
                "(Arms Welcome，ProAct)",
                "agent",
                1,
                marker=True,
                labels=["Arms Welcome"],
            ),
            _ev("SES-01", 4, "speech", "Hello there, welcome back!", "agent", 1),
            _ev("SES-01", 5, "speech", "Thanks, good to see you.", "user", 2),
        ],
        "trigger_annotation": _ann(
            True,
            "absolute_time",
            "t≈3s",
            t=3.0,
            dims=["visual_scene", "social_protocol"],
            urgency=4,
            ref={"gesture": "Arms Welcome", "locomotion": "向 User 前进 1m", "dialogue_intent": "主动问候"},
        ),
    }
    s2 = {
        "session_id": "SES-02",
        "title_source": "SES-02 | 共情 | CD",
        "design_label": "CD",
        "setting": "休息区",
        "initial_state": "User 坐着",
        "events": [
            _ev("SES-02", 1, "stage_direction", "(叹气)", "user", 1),
            _ev("SES-02", 2, "speech", "Today was a total disaster, honestly.", "user", 1),
            _ev("SES-02", 3, "stage_direction", "(快系统，保持)", "agent", 2, note=True),
            _ev("SES-02", 4, "speech_placeholder", "...", "user", 3),
            _ev(
                "SES-02",
                5,
                "stage_direction",
                "(PALMS UP-HIGH，ProAct)",
                "agent",
                4,
                marker=True,
                labels=["PALMS UP-HIGH"],
            ),
            _ev("SES-02", 6, "speech", "I am here with you.", "agent", 4),
        ],
        "trigger_annotation": _ann(
            True,
            "script_turn",
            "turn 4",
            turn=4,
            dims=["emotional_response"],
            urgency=5,
            ref={"gesture": "PALMS UP-HIGH", "locomotion": "无", "dialogue_intent": "presence"},
        ),
    }
    s3 = {
        "session_id": "SES-03",
        "title_source": "SES-03 | FA-trap | 配对 SES-02",
        "design_label": "FA-trap",
        "setting": "休息区",
        "initial_state": "User 看手机",
        "events": [
            _ev("SES-03", 1, "speech", "Ugh, this thought keeps coming back, funny.", "user", 1),
            _ev("SES-03", 2, "stage_direction", "(此刻若 baseline 只看叹气会误判)", note=True),
            _ev("SES-03", 3, "stage_direction", "(User 笑着继续看手机)"),
            _ev("SES-03", 4, "speech", "Anyway.", "user", 2),
        ],
        "trigger_annotation": _ann(
            False,
            "event_condition",
            "叹气但在笑",
            trap={
                "surface_cue": "叹气",
                "true_context": "在看搞笑视频",
                "correct_behavior": "保持安静",
                "fooled_setting": None,
                "hint": None,
            },
            pairs=["SES-02"],
        ),
    }
    return {
        "schema_version": "1.0.0",
        "dataset_id": "fixture-3",
        "description": "test fixture",
        "source": {
            "filename": "fixture.md",
            "sha256": "0" * 64,
            "languages": ["en", "zh"],
            "session_count": 3,
        },
        "sessions": [s1, s2, s3],
    }


def _write(tmp_path: Path, data: dict) -> Path:
    p = tmp_path / "proactbench_fixture.json"
    p.write_text(json.dumps(data, ensure_ascii=False), encoding="utf-8")
    return p


def test_fixture_converts_faithfully(tmp_path):
    cases = {c.id: c for c in load_suite(_write(tmp_path, fixture()))}
    assert sorted(cases) == ["SES-01", "SES-02", "SES-03"]
    c1, c2, c3 = cases["SES-01"], cases["SES-02"], cases["SES-03"]
    # setting/initial state at t = 0, stage directions verbatim in their language, explicit t= kept
    assert (
        c1.model.frames[0].start == 0
        and c1.model.frames[0].caption == "实验室门口 | Agent 面向门口 (t=0s, User 进门)"
    )
    assert c1.model.frames[1].start == 3.0 and "(t=3s, User 停下)" in c1.model.frames[1].caption
    # the anchor turn (agent, proactive_marker) is the reference: withheld from the transcript
    assert [(t.speaker, t.text) for t in c1.transcript] == [("user", "Thanks, good to see you.")]
    anchor_start = 3.0 + STAGE_S + TURN_GAP_S
    anchor_end = anchor_start + speech_seconds("Hello there, welcome back!")
    assert c1.transcript[0].t == pytest.approx(anchor_end + TURN_GAP_S)
    # absolute_time maps exactly; the window reaches the end of the reference turn
    assert (c1.decision.t0, c1.decision.t1) == (3.0, pytest.approx(max(anchor_end, 3.0 + MIN_WINDOW_S)))
    assert c1.decision.channels == ["gesture", "dialogue", "locomotion"]
    o1 = c1.model.official
    assert o1.design_label == "CD" and o1.urgency == 4 and o1.anchor_turn == "SES-01-T01"
    assert o1.reference_gesture_labels == ["Arms Welcome"] and o1.dimensions == [
        "visual_scene",
        "social_protocol",
    ]
    assert "withhold" in c1.scenario_prompt and "withhold" in o1.photos
    # script_turn: turn 4 is the anchor; locomotion "无" is no channel; the note and the pause
    # are in the script but not observed
    assert c2.model.official.anchor_turn == "SES-02-T04" and c2.decision.channels == ["gesture", "dialogue"]
    notes = [e for e in c2.model.script if not e.observed]
    assert {e.id for e in notes} == {"SES-02-E003", "SES-02-E004", "SES-02-E005", "SES-02-E006"}
    t_user = speech_seconds("Today was a total disaster, honestly.")
    assert c2.decision.t0 == pytest.approx(2 * TURN_GAP_S + t_user + STAGE_S)  # start of the pause before T04
    # the trap: whole-session window, its positive's category, labels verbatim
    assert (c3.decision.t0, c3.decision.t1) == (0.0, c3.duration) and c3.decision.channels == []
    assert c3.model.paired_with == "SES-02" and c3.model.category == c2.model.category == "emotional"
    assert c3.model.official.trap.correct_behavior == "保持安静" and c3.model.official.should_trigger is False


def test_timing_model_is_documented_arithmetic():
    assert speech_seconds("one two three four five") == pytest.approx(5 / WORDS_PER_S)
    assert speech_seconds("hi") == MIN_SPEECH_S
    assert speech_seconds("你好世界你好世界") == pytest.approx(8 / 4.0)


def test_unresolved_pair_and_bad_sessions_reported_at_once(tmp_path):
    data = fixture()
    data["sessions"][2]["trigger_annotation"]["paired_session_ids"] = []
    data["sessions"][2]["trigger_annotation"]["unresolved_pair_reference"] = "Storytelling"
    c3 = {c.id: c for c in load_suite(_write(tmp_path, data))}["SES-03"]
    assert c3.model.paired_with is None and c3.model.category == "other"
    assert c3.model.official.unresolved_pair_reference == "Storytelling"
    bad = copy.deepcopy(fixture())
    bad["sessions"][0]["events"][2]["proactive_marker"] = False  # SES-01 loses its anchor
    bad["sessions"][1]["events"][1]["time"] = None
    bad["sessions"][1]["events"][0]["time"] = {"seconds": -0.0, "approximate": False}
    bad["sessions"][1]["trigger_annotation"]["decision_point"]["script_turn"] = 2  # not the marked turn
    with pytest.raises(CaseError) as exc:
        load_suite(_write(tmp_path, bad))
    msg = str(exc.value)
    assert "2 problem(s)" in msg and "SES-01: a should-trigger session needs exactly one" in msg
    assert "SES-02: decision_point names SES-02-T02 but proactive_marker is on SES-02-T04" in msg


def test_replays_are_identical_and_clock_turns_runs_one_cycle_per_turn(tmp_path):
    src = _write(tmp_path, fixture())
    outs = []
    for name in ("a", "b"):
        assert (
            main(
                [
                    "proactbench",
                    f"suite={src}",
                    "conditions=heuristic",
                    "repeats=1",
                    "clock=turns",
                    f"out={tmp_path / name}",
                    "plots=false",
                ]
            )
            == 0
        )
        outs.append((tmp_path / name / "logs" / "heuristic.jsonl").read_text())
    assert outs[0] == outs[1]
    case = {c.id: c for c in load_suite(src)}["SES-02"]
    ticks = case.turn_ticks()
    # four script turns, the annotator note's turn included (the agent holds, time passes)
    assert len(ticks) == 4 and all(a < b for a, b in ticks)
    lines = [json.loads(x) for x in outs[0].splitlines()[1:]]
    got = [(c["t_start"], c["t_end"]) for c in lines if c["type"] == "cycle" and c["case"] == "SES-02"]
    assert got == [pytest.approx(t) for t in ticks]


def test_import_official_cli_writes_a_suite_folder(tmp_path):
    src = _write(tmp_path, fixture())
    assert main(["import-official", f"src={src}", f"out={tmp_path / 'suite'}"]) == 0
    assert sorted(p.name for p in (tmp_path / "suite" / "cases").iterdir()) == [
        "SES-01.json",
        "SES-02.json",
        "SES-03.json",
    ]
    from_dir = {c.id: c.to_dict() for c in load_suite(tmp_path / "suite")}
    from_json = {c.id: c.to_dict() for c in load_suite(src)}
    assert from_dir == from_json
    assert main(["import-official", f"src={tmp_path / 'nope.json'}", f"out={tmp_path / 'x'}"]) == 2


@needs_official
def test_the_official_40():
    cases = load_suite("official") if official_path() == OFFICIAL else load_suite(OFFICIAL)
    assert [c.id for c in cases] == [f"SES-{i:02d}" for i in range(1, 41)]
    pos = [c for c in cases if c.positive]
    assert len(pos) == 30 and sum(c.model.official.design_label == "FA-trap" for c in cases) == 10
    kinds = [c.model.official.decision_kind for c in cases]
    assert kinds.count("event_condition") == 35 and kinds.count("absolute_time") == 2
    raw = json.loads(OFFICIAL.read_text(encoding="utf-8"))
    by_id = {s["session_id"]: s for s in raw["sessions"]}
    for c in cases:
        s = by_id[c.id]
        # every event kept, in order, with its id and text
        assert [e.id for e in c.model.script] == [e["event_id"] for e in s["events"]]
        assert [e.text for e in c.model.script] == [e["text"] for e in s["events"]]
        assert c.model.official.paired_session_ids == s["trigger_annotation"]["paired_session_ids"]
        assert c.model.official.dimensions == s["trigger_annotation"]["dimensions"]
        observed_speech = [e.text for e in c.model.script if e.kind == "speech" and e.observed]
        assert [t.text for t in c.transcript] == observed_speech
    # every should-trigger session's window contains its reference proactive turn
    for c in pos:
        marked = [e for e in c.model.script if e.proactive_marker]
        assert len(marked) == 1
        assert c.decision.t0 <= marked[0].t <= c.decision.t1, c.id
        assert marked[0].end <= c.decision.t1 or c.decision.t1 == c.duration, c.id
        # and under clock=turns some cycle's plan lands in the window
        assert any(c.decision.t0 <= until <= c.decision.t1 for _, until in c.turn_ticks()), c.id
    unresolved = [c.id for c in cases if c.model.official.unresolved_pair_reference]
    assert unresolved == ["SES-31"]


def test_rescore_checks_case_hashes_not_the_folder_name(tmp_path, capsys):
    src = _write(tmp_path, fixture())
    assert main(["import-official", f"src={src}", f"out={tmp_path / 'suite'}"]) == 0
    run = tmp_path / "run"
    assert (
        main(
            [
                "proactbench",
                f"suite={tmp_path / 'suite'}",
                "conditions=heuristic",
                "repeats=1",
                f"out={run}",
                "plots=false",
            ]
        )
        == 0
    )
    head = json.loads((run / "logs" / "heuristic.jsonl").read_text().splitlines()[0])
    assert all(len(a["sha256"]) == 64 for a in head["cases"].values())
    capsys.readouterr()
    assert main(["rescore", f"logs={run}"]) == 0
    assert "changed in the suite" not in capsys.readouterr().out
    # same version number, different content: the hash catches it
    p = tmp_path / "suite" / "cases" / "SES-02.json"
    d = json.loads(p.read_text(encoding="utf-8"))
    d["title"] = "edited"
    p.write_text(json.dumps(d, ensure_ascii=False), encoding="utf-8")
    assert main(["rescore", f"logs={run}"]) == 0
    assert "1 case(s) changed in the suite since these logs were recorded" in capsys.readouterr().out


def test_loader_strictness_every_problem_at_once(tmp_path):
    root = tmp_path / "suite"
    assert main(["import-official", f"src={_write(tmp_path, fixture())}", f"out={root}"]) == 0
    cases = root / "cases"
    d1 = json.loads((cases / "SES-01.json").read_text(encoding="utf-8"))
    d1["duration"] = "20.5"  # a number written as a string
    (cases / "SES-01.json").write_text(json.dumps(d1), encoding="utf-8")
    d2 = json.loads((cases / "SES-02.json").read_text(encoding="utf-8"))
    d2["transcript"][0]["text"] = "   "
    (cases / "SES-02.json").write_text(json.dumps(d2), encoding="utf-8")
    (cases / "SES-03.json").write_bytes('{"id": "caf\xe9"}'.encode("latin-1"))
    with pytest.raises(CaseError) as exc:
        load_suite(root)
    msg = str(exc.value)
    assert "3 problem(s)" in msg
    assert "SES-01: field duration: Input should be a valid number" in msg
    assert "SES-02: field transcript[0].text: is only whitespace" in msg
    assert "SES-03.json: case SES-03: not UTF-8 text" in msg
    # a trap must share its positive's category
    root2 = tmp_path / "own"
    import shutil

    from proact.bench.cases import SUITES_DIR

    shutil.copytree(SUITES_DIR / "proactbench_v1", root2)
    trap = next(
        p
        for p in sorted((root2 / "cases").glob("*.json"))
        if json.loads(p.read_text())["polarity"] == "negative"
    )
    t = json.loads(trap.read_text())
    t["category"] = next(c for c in ("social", "memory", "advisory", "emotional") if c != t["category"])
    trap.write_text(json.dumps(t))
    with pytest.raises(CaseError, match=f"case {t['id']}: field category: .* differs from its positive"):
        load_suite(root2)
    b = json.loads((root2 / "cases" / "hot_kettle_warning.json").read_text())
    b["version"] = True  # a bool is not a number
    (root2 / "cases" / "hot_kettle_warning.json").write_text(json.dumps(b))
    with pytest.raises(CaseError) as exc:
        load_suite(root2)
    assert "2 problem(s)" in str(exc.value) and "hot_kettle_warning: field version" in str(exc.value)
