"""proact.demo's runner: side-lane steps run beside the main sequence, and a joining step
waits for them (real subprocesses that meet through files, no timing)."""

from __future__ import annotations

import sys
from pathlib import Path

from proact.demo import Step, _execute

# waits (up to 60 s) for a file, then writes another one: exit 3 if the wait timed out
WAIT_THEN_WRITE = (
    "import pathlib, sys, time\n"
    "w, o = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])\n"
    "t = time.time()\n"
    "while not w.exists():\n"
    "    if time.time() - t > 60: sys.exit(3)\n"
    "    time.sleep(0.02)\n"
    "o.write_text('done')\n"
)


def _step(name: str, wait: Path, write: Path, **kw) -> Step:
    return Step(name, [sys.executable, "-c", WAIT_THEN_WRITE, str(wait), str(write)], **kw)


def _fail(name: str, **kw) -> Step:
    return Step(name, [sys.executable, "-c", "raise SystemExit(5)"], **kw)


def test_a_side_step_runs_beside_the_main_one_and_the_join_waits_for_it(tmp_path):
    go, side_done, main_done, joined = (tmp_path / n for n in ("go", "side", "main", "joined"))
    go.write_text("")
    steps = [
        # the side step can only finish once the main step has run: it must run beside it
        _step("side", main_done, side_done, beside=True),
        _step("main", go, main_done),
        # the joining step needs the side step's file: it must start after the side lane
        _step("join", side_done, joined, joins=True),
    ]
    rows = _execute(steps, tmp_path)
    assert [r["step"] for r in rows] == ["side", "main", "join"]
    assert all(r["rc"] == 0 for r in rows) and joined.read_text() == "done"
    assert [r["beside"] for r in rows] == [True, False, False]
    assert (tmp_path / "side.log").exists()


def test_a_failed_side_step_stops_the_run_at_the_join(tmp_path):
    go = tmp_path / "go"
    go.write_text("")
    steps = [
        _fail("side", beside=True),
        _step("main", go, tmp_path / "main"),
        _step("join", go, tmp_path / "joined", joins=True),
    ]
    rows = _execute(steps, tmp_path)
    assert [(r["step"], r["rc"]) for r in rows] == [("side", 5), ("main", 0)]
    assert not (tmp_path / "joined").exists()


def test_a_failed_main_step_still_waits_for_the_side_lane(tmp_path):
    go = tmp_path / "go"
    go.write_text("")
    steps = [
        _step("side", go, tmp_path / "side", beside=True),
        _fail("main"),
        _step("after", go, tmp_path / "x"),
    ]
    rows = _execute(steps, tmp_path)
    assert [(r["step"], r["rc"]) for r in rows] == [("side", 0), ("main", 5)]
    assert (tmp_path / "side").read_text() == "done" and not (tmp_path / "x").exists()
