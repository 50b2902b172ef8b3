"""Strict loading (issue 24): every problem at once, each naming session and field; size caps;
Markdown tables that survive titles with ``|`` and line breaks."""

from __future__ import annotations

import copy
import json
import re
import shutil

import pytest

from proact.bench.__main__ import main
from proact.bench.cases import MAX_CASE_CHARS, MAX_TURN_CHARS, SUITES_DIR, load_suite
from proact.bench.official_check import MAX_EVENT_CHARS
from proact.bench.report import cell, row
from proact.errors import CaseError
from tests.bench.test_bench_official import _write, fixture


def test_official_file_problems_all_at_once(tmp_path):
    data = fixture()
    s1, s2, s3 = data["sessions"]
    s1["trigger_annotation"]["should_trigger"] = "yes"  # a string is not a boolean
    s2["events"][1]["speaker"] = "robot"  # unknown speaker, not relabelled
    s2["events"][0]["proactive_marker"] = 1  # 1 is not true
    s3["events"][0]["text"] = "x" * (MAX_EVENT_CHARS + 1)  # over the per-event cap
    data["sessions"].append(copy.deepcopy(s3))  # a duplicate id
    with pytest.raises(CaseError) as err:
        load_suite(_write(tmp_path, data))
    msg = str(err.value)
    for want in (
        "session SES-01: field trigger_annotation.should_trigger: 'yes' is not a JSON boolean",
        "session SES-02: field events[1].speaker: 'robot' is not agent or user",
        "session SES-02: field events[0].proactive_marker: 1 is not a JSON boolean",
        f"session SES-03: field events[0].text: {MAX_EVENT_CHARS + 1} characters, over the cap",
        "session SES-03: field session_id: duplicate id at sessions[2, 3]",
    ):
        assert want in msg, (want, msg)


def test_empty_official_suite_and_duplicate_import_write_nothing(tmp_path, capsys):
    data = fixture()
    data["sessions"] = []
    with pytest.raises(CaseError, match="an empty suite"):
        load_suite(_write(tmp_path, data))
    data = fixture()
    data["sessions"].append(copy.deepcopy(data["sessions"][0]))
    out = tmp_path / "suite"
    assert main(["import-official", f"src={_write(tmp_path, data)}", f"out={out}"]) == 2
    assert "session SES-01: field session_id: duplicate id" in capsys.readouterr().err
    assert not out.exists()


def _suite_copy(tmp_path):
    dst = tmp_path / "mine"
    shutil.copytree(SUITES_DIR / "proactbench_v1", dst)
    return dst


def _edit(path, change):
    c = json.loads(path.read_text())
    change(c)
    path.write_text(json.dumps(c))


def test_suite_folder_caps_and_every_problem_of_a_case(tmp_path):
    root = _suite_copy(tmp_path)
    cases = root / "cases"

    def many(c):
        c["transcript"][0]["text"] = "y" * (MAX_TURN_CHARS + 1)
        c["frames"][0]["user_visible"] = "yes"

    _edit(cases / "bag_reminder.json", many)
    _edit(
        cases / "water_overflow.json",
        lambda c: (
            c["frames"].__setitem__(0, {**c["frames"][0], "caption": "z" * MAX_TURN_CHARS})
            or c["transcript"].extend(
                {"t": c["transcript"][-1]["t"], "speaker": "user", "text": "w" * MAX_TURN_CHARS}
                for _ in range(MAX_CASE_CHARS // MAX_TURN_CHARS)
            )
        ),
    )
    _edit(cases / "tidying_up.json", lambda c: c["transcript"][0].update(speaker="robot2"))
    with pytest.raises(CaseError) as err:
        load_suite(root)
    msg = str(err.value)
    assert "case bag_reminder: field transcript[0].text: String should have at most 2000 characters" in msg
    assert "case bag_reminder: field frames[0].user_visible: Input should be a valid boolean" in msg
    assert "case water_overflow: field transcript: the case holds" in msg and "over the cap of 20000" in msg
    assert "case tidying_up: field transcript[0].speaker" in msg
    # and an empty suite folder is refused, not an empty table
    for f in cases.glob("*.json"):
        f.unlink()
    with pytest.raises(CaseError, match="no case files"):
        load_suite(root)


def test_markdown_cells_escape_pipes_and_line_breaks(tmp_path):
    assert cell("a | b\nc") == "a \\| b<br>c" and row("x|y", 1) == "| x\\|y | 1 |"
    data = fixture()
    data["sessions"][2]["title_source"] = "SES-03 | FA-trap\nsecond line"
    run = tmp_path / "run"
    assert (
        main(
            [
                "proactbench",
                f"suite={_write(tmp_path, data)}",
                "conditions=heuristic",
                "repeats=1",
                f"out={run}",
                "plots=false",
            ]
        )
        == 0
    )
    report = (run / "REPORT.md").read_text()
    lines = [ln for ln in report.splitlines() if ln.startswith("| SES-03")]
    # one row, three cells: the title's pipes escaped, its line break a <br>
    assert len(lines) == 1 and len(re.split(r"(?<!\\)\|", lines[0])) == 5, lines
    assert lines[0].startswith("| SES-03 \\| FA-trap<br>second line / SES-02 \\| 共情 \\| CD |"), lines
