"""``proact.core.deadline.DeadlineMonitor``: the one deadline count (issue 25), kept by the
streaming generator against its budget and by the runtime's playback schedule against d_k."""

from __future__ import annotations

import pytest

from proact.core.constants import FPS
from proact.core.deadline import DeadlineMonitor
from proact.runtime.budget import AdaptiveBudget
from proact.runtime.schedule import PlaybackSchedule


def test_budget_rule_counts_chunks_slower_than_the_budget() -> None:
    m = DeadlineMonitor(0.5)
    assert [m.record(s) for s in (0.2, 0.5, 0.7, 0.9)] == [False, False, True, True]  # 0.5 is in time
    assert m.summary() == {
        "budget_s": 0.5,
        "chunks": 4,
        "late": 2,
        "late_fraction": 0.5,
        "median_s": pytest.approx(0.6),
        "max_s": 0.9,
    }
    assert (
        DeadlineMonitor(1.0).summary()["late_fraction"] == 0.0
        and DeadlineMonitor(1.0).summary()["max_s"] is None
    )


def test_absolute_rule_reads_done_against_the_deadline_not_the_budget() -> None:
    m = DeadlineMonitor(0.5)
    # fast compute that finishes after its playback time is late; slow compute in time is not
    assert m.record(0.1, done=3.0, deadline=2.9) is True
    assert m.record(0.9, done=2.0, deadline=2.9) is False
    assert m.late == 1 and m.elapsed == [0.1, 0.9]


def test_the_playback_schedule_counts_with_it() -> None:
    n = 30
    s = PlaybackSchedule(n, AdaptiveBudget(0.3, cap_s=n / FPS, margin=1.2, enabled=False), measured=False)
    assert isinstance(s.deadlines, DeadlineMonitor) and s.deadlines.budget_s == pytest.approx(0.3)
    s.chunk_done(0, ready=1.2, start=1.2, end=1.4, gen_s=0.2, intention=None)
    r1 = s.chunk_done(1, ready=2.2, start=2.2, end=2.65, gen_s=0.45, intention=None)  # d_1 = 2.5
    assert r1.late and s.late_chunks == s.deadlines.late == sum(r.late for r in s.records) == 1
    assert s.deadlines.elapsed == [0.2, 0.45]
