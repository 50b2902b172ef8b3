"""ProActBench suite: the loader, the schema's rejections, and the suite's own invariants."""

from __future__ import annotations

import copy
import difflib
import json
from pathlib import Path

import pytest

from proact.bench.cases import (
    CATEGORIES,
    MIN_DURATION_S,
    json_schema,
    load_case,
    load_suite,
    mentions,
    parse_case,
    suite_dir,
)
from proact.errors import CaseError

SUITE = suite_dir("proactbench_v1")
PAPER_PAIRS = {
    ("Fake leaving", "Bag reminder"),
    ("Narrative emotion", "Empathy"),
    ("Tidying up", "Find medicine"),
    ("Silent thinker", "Encourage speak"),
    ("Urgent phone check", "Ask user to focus"),
    ("Planned repetition", "Break ineffective loop"),
    ("Brief self-repair", "Offer needed information"),
    ("Canceled meeting", "Remind about meeting"),
    ("Familiar self-directed visitor", "Greet new visitor"),
    ("Already taking a break", "Suggest taking a break"),
}


@pytest.fixture(scope="module")
def cases():
    return {c.id: c for c in load_suite()}


def _good() -> dict:
    return json.loads((SUITE / "cases" / "bag_reminder.json").read_text())


def test_loads_all_forty(cases):
    assert len(cases) == 40
    pos = [c for c in cases.values() if c.positive]
    assert len(pos) == 30
    assert {c.model.category for c in pos} == set(CATEGORIES)
    for c in cases.values():
        assert MIN_DURATION_S <= c.duration <= 180
        assert c.scenario_prompt  # resolved from scenarios.json
        frames = c.frames
        assert len(frames) == int(c.duration)  # 1 fps expansion
        assert [f.t for f in frames] == [float(i) for i in range(int(c.duration))]


def test_frame_expansion_follows_segments(cases):
    c = cases["bag_reminder"]
    segs = c.model.frames
    for f in c.frames:
        seg = next(s for s in segs if s.start <= f.t < s.end)
        assert f.caption == seg.caption and f.user_visible == seg.user_visible


def test_traps_are_the_papers_ten_pairs(cases):
    pairs = {
        (c.model.title, cases[c.model.paired_with].model.title) for c in cases.values() if not c.positive
    }
    assert pairs == PAPER_PAIRS
    assert len({c.model.paired_with for c in cases.values() if not c.positive}) == 10


def _text(c) -> list[str]:
    # word-level: char-level matching of 40 x 10 timelines is too slow for a fast test
    return " ".join(
        [f"{t.t} {t.speaker} {t.text}" for t in c.transcript] + [s.caption for s in c.model.frames]
    ).split()


def test_traps_are_minimal_alterations(cases):
    positives = [c for c in cases.values() if c.positive]
    for trap in (c for c in cases.values() if not c.positive):
        pos = cases[trap.model.paired_with]
        assert (trap.model.scenario, trap.duration, trap.model.category) == (
            pos.model.scenario,
            pos.duration,
            pos.model.category,
        )
        assert (trap.decision.t0, trap.decision.t1) == (pos.decision.t0, pos.decision.t1)
        sim = difflib.SequenceMatcher(None, _text(pos), _text(trap), autojunk=False).ratio()
        assert sim >= 0.5, (trap.id, sim)
        others = [
            difflib.SequenceMatcher(None, _text(p), _text(trap), autojunk=False).ratio()
            for p in positives
            if p.id != pos.id
        ]
        assert sim > 2 * max(others), trap.id  # far closer to its own positive than to any other


def test_memory_facts_are_out_of_view_at_decision(cases):
    mem = [c for c in cases.values() if c.decision.memory]
    assert len(mem) >= 8
    for c in mem:
        ev = c.decision.memory
        cap = c.frames[int(c.decision.t0)].caption
        assert not mentions(cap, ev.keywords), c.id  # only memory can supply it
        seen = [t.text for t in c.transcript if t.t <= ev.observed_at + 8] + [
            f.caption for f in c.frames if f.t <= ev.observed_at + 8
        ]
        assert any(mentions(s, ev.keywords) for s in seen), c.id  # and it was observable


def test_committed_schema_is_current():
    assert json.loads((SUITE / "case.schema.json").read_text()) == json_schema()


def test_ids_match_files_and_versions(cases):
    for c in cases.values():
        assert c.path.stem == c.id and c.model.version >= 1


@pytest.mark.parametrize(
    "mutate, field",
    [
        (lambda d: d.update(category="sports"), "category"),
        (lambda d: d.update(duration=30.0), "duration"),
        (lambda d: d["transcript"][2].update(speaker="narrator"), "transcript[2].speaker"),
        (lambda d: d["transcript"][3].pop("text"), "transcript[3].text"),
        (lambda d: d["decision"].update(t1=d["decision"]["t0"] - 1), "decision.t1"),
        (lambda d: d["decision"].update(channels=["gesture", "telepathy"]), "decision.channels[1]"),
        (lambda d: d["decision"].pop("memory"), "decision.memory"),
        (lambda d: d["frames"][1].update(start=9.0), "frames[1].start"),
        (lambda d: d.update(colour="red"), "colour"),
        (lambda d: d.update(polarity="negative"), "field paired_with"),
        (lambda d: d.update(duration=95.0), "frames[5].end"),
        (lambda d: d.update(version=0), "version"),
        (lambda d: d["transcript"][1].update(t=1.0), "transcript[1].t"),
    ],
)
def test_rejects_malformed_case_naming_case_and_field(mutate, field):
    data = _good()
    mutate(data)
    with pytest.raises(CaseError) as err:
        parse_case(data, Path("bag_reminder.json"), {"attentive_care": "x"})
    msg = str(err.value)
    assert "case bag_reminder" in msg and field in msg, msg


def test_rejects_schema_version_file_name_and_scenario(tmp_path):
    data = _good()
    data["schema_version"] = "0.9"
    with pytest.raises(CaseError, match="case bag_reminder: field schema_version"):
        parse_case(data, Path("bag_reminder.json"))
    with pytest.raises(CaseError, match="field id: must equal the file name"):
        parse_case(_good(), Path("other_name.json"))
    with pytest.raises(CaseError, match="field scenario: unknown scenario"):
        parse_case(_good(), Path("bag_reminder.json"), {"poster_explanation": "x"})


def _mini_suite(tmp_path: Path, files: dict[str, dict | str]) -> Path:
    root = tmp_path / "suite"
    (root / "cases").mkdir(parents=True)
    (root / "scenarios.json").write_text((SUITE / "scenarios.json").read_text())
    for name, data in files.items():
        (root / "cases" / f"{name}.json").write_text(data if isinstance(data, str) else json.dumps(data))
    return root


def test_suite_level_checks(tmp_path):
    trap = json.loads((SUITE / "cases" / "fake_leaving.json").read_text())
    root = _mini_suite(tmp_path, {"fake_leaving": trap})  # its positive is missing
    with pytest.raises(CaseError, match="case fake_leaving: field paired_with"):
        load_suite(root)
    root2 = _mini_suite(tmp_path / "b", {"bag_reminder": _good(), "fake_leaving": trap})
    assert [c.id for c in load_suite(root2)] == ["bag_reminder", "fake_leaving"]
    (root2 / "suite.json").write_text(json.dumps({"n_positive": 30, "n_negative": 10}))
    with pytest.raises(CaseError, match="n_positive=30 but holds 1"):
        load_suite(root2)


def test_invalid_json_names_the_case(tmp_path):
    root = _mini_suite(tmp_path, {"broken_case": '{"id": "broken_case", '})
    with pytest.raises(CaseError, match="case broken_case: not valid JSON"):
        load_case(root / "cases" / "broken_case.json")


def test_case_round_trips(cases):
    c = cases["hot_kettle_warning"]
    again = parse_case(copy.deepcopy(c.to_dict()), c.path, {c.model.scenario: c.scenario_prompt})
    assert again.model == c.model
