"""proact.runtime.budget: the measured budget grows when chunks come near it and shrinks back,
one frame per chunk, when they are fast again (issue 26),
and the runtime's schedule follows it (the real runtime, a real tiny generator slowed from
one chunk on, as a loaded CPU slows it)."""

from __future__ import annotations

import time

import numpy as np
import pytest
from test_runtime_loop import _runtime, g1_ckpt  # noqa: F401  (the module's fixture)

from proact.errors import ConfigError
from proact.runtime.budget import AdaptiveBudget


def test_the_budget_rises_to_margin_times_the_slowest_recent_chunk_and_never_falls() -> None:
    b = AdaptiveBudget(0.15, cap_s=1.0, margin=1.5, window=3)
    assert b.observe(0, 0.05) == 0.0 and b.observe(1, 0.10) == 0.0  # 1.5 x 0.10 = 0.15: still enough
    assert b.observe(2, 0.22) == pytest.approx(0.18)  # -> 0.33
    assert b.budget_s == pytest.approx(0.33) and b.offset_s == pytest.approx(0.18) and b.hold_frames == 5
    for k in range(3, 5):  # fast again, but the slow chunk is still in the window: the budget stays
        assert b.observe(k, 0.01) == 0.0
    assert b.budget_s == pytest.approx(0.33)
    # issue 26: the slow chunk has left the window: the delay shrinks one frame per chunk
    # (it used to stay raised for the rest of the session)
    for k in range(5, 8):
        assert b.observe(k, 0.01) == pytest.approx(-1 / 30)
    assert b.budget_s == pytest.approx(0.33 - 0.1) and b.decays == 3
    assert b.observe(8, 5.0) == pytest.approx(1.0 - 0.23) and b.budget_s == 1.0  # capped at one chunk
    assert [r.chunk for r in b.raises] == [2, 8]
    s = b.summary()
    assert s["budget_initial_s"] == 0.15 and s["budget_final_s"] == 1.0 and s["budget_raises"] == 2
    assert s["budget_released_s"] == pytest.approx(0.1)


def test_the_budget_decays_boundedly_back_to_the_measured_one() -> None:
    b = AdaptiveBudget(0.15, cap_s=0.5, margin=1.2, window=4)
    b.observe(0, 0.40)  # a burst of load: 1.2 x 0.40 = 0.48
    assert b.budget_s == pytest.approx(0.48)
    steps = [b.observe(k, 0.05) for k in range(1, 40)]
    # nothing while the slow chunk is in the window, then at most one frame a chunk, never
    # below the measured budget (1.2 x 0.05 = 0.06 would be lower)
    assert steps[:3] == [0.0, 0.0, 0.0]
    assert all(-1 / 30 - 1e-12 <= d <= 0 for d in steps)
    assert b.budget_s == pytest.approx(0.15) and b.offset_s == pytest.approx(0.0)
    assert b.decays == int(np.ceil((0.48 - 0.15) * 30 - 1e-9))
    # a window that needs more than the measured budget stops the decay there
    c = AdaptiveBudget(0.15, cap_s=0.5, margin=1.2, window=2)
    c.observe(0, 0.40)
    for k in range(1, 30):
        c.observe(k, 0.25)  # needs 0.30
    assert c.budget_s == pytest.approx(0.30)
    off = AdaptiveBudget(0.15, cap_s=0.5, margin=1.2, window=2, decay_s=0.0)
    off.observe(0, 0.40)
    assert all(off.observe(k, 0.01) == 0.0 for k in range(1, 10)) and off.budget_s == pytest.approx(0.48)


def test_a_fixed_budget_never_moves_and_bad_settings_are_refused() -> None:
    b = AdaptiveBudget(0.2, cap_s=1.0, margin=1.2, enabled=False)
    assert b.observe(0, 0.9) == 0.0 and b.budget_s == 0.2 and b.raises == []
    with pytest.raises(ConfigError):
        AdaptiveBudget(0.2, cap_s=1.0, margin=1.2, window=0)


class _SlowFrom:
    """A real generator whose chunks from ``k0`` on take ``extra_s`` longer."""

    def __init__(self, gen, k0: int, extra_s: float) -> None:
        self.gen, self.k0, self.extra_s, self.k = gen, k0, extra_s, -1

    def __getattr__(self, name):
        return getattr(self.gen, name)

    def reset(self) -> None:
        self.k = -1
        self.gen.reset()

    def step(self, a: np.ndarray, u: np.ndarray) -> np.ndarray:
        self.k += 1
        if self.k >= self.k0:
            time.sleep(self.extra_s)
        return self.gen.step(a, u)


@pytest.mark.parametrize("adapt", [True, False])
def test_the_schedule_follows_a_raised_budget(g1_ckpt, adapt: bool) -> None:  # noqa: F811
    from proact.runtime.sinks import RecorderSink

    rec = RecorderSink()
    rt = _runtime(g1_ckpt, 10.0, "fast", sinks=[rec], budget_adapt=adapt, budget_probe=2)
    rt.warmup()  # the budget is measured on the fast generator; then it slows down
    # slower than the measured budget by a margin whatever the load made it (a fixed 0.3 s
    # was not late when loaded probes had measured a budget above it)
    extra = max(0.3, float(rt.budget_s) + 0.15)
    if rt.cfg.budget_adapt_margin * extra > rt.chunk_s:
        pytest.skip(
            f"the machine's load measured a {rt.budget_s:.2f} s budget: no room to slow a chunk past it"
        )
    rt.gen = _SlowFrom(rt.gen, k0=3, extra_s=extra)
    rep = rt.run()
    late = [c["index"] for c in rep.chunk_log if c["late"]]
    if adapt:
        # the first slow chunk misses (it was measured too late to help it); none after it does
        assert late == [3] and rep.budget["budget_raises"] >= 1
        assert (
            rep.budget["budget_final_s"] >= rt.cfg.budget_adapt_margin * extra - 1e-9
            and rep.budget["budget_hold_frames"] > 0
        )
        # the delay is paid as holds in the published stream, as long as the delay added
        # (a raise after the last chunk has no later frame to delay)
        last = rep.chunk_log[-1]["index"]
        added = sum(
            r["budget_after_s"] - r["budget_before_s"] for r in rep.budget["raises"] if r["chunk"] < last
        )
        extra = np.diff(rec.times) - 1 / 30
        assert added > 0 and extra[extra > 1e-6].sum() == pytest.approx(added, abs=1e-6)
    else:
        assert len(late) >= 5 and rep.budget["budget_raises"] == 0


def test_a_budget_measured_under_load_decays_to_the_floor_and_a_fixed_one_to_itself() -> None:
    """Warm-up probes on a loaded machine put the measured budget at the cap; once chunks are
    fast the delay falls to ``budget_floor_s`` (not to the loaded start). A budget the user
    fixed is never undercut. Both the live loop and the check's replays build it this way."""
    from proact.runtime.budget import runtime_budget
    from proact.runtime.types import RuntimeConfig

    measured = runtime_budget(0.5, 0.5, RuntimeConfig(budget_floor_s=0.15), enabled=True)
    for k in range(60):
        measured.observe(k, 0.05)  # needs 1.2 x 0.05 = 0.06 < the floor
    assert measured.budget_s == pytest.approx(0.15) and measured.offset_s == pytest.approx(-0.35)
    fixed = runtime_budget(0.5, 0.5, RuntimeConfig(budget_s=0.5, budget_floor_s=0.15), enabled=True)
    for k in range(60):
        fixed.observe(k, 0.05)
    assert fixed.budget_s == pytest.approx(0.5)
    with pytest.raises(ConfigError, match="floor"):
        AdaptiveBudget(0.2, cap_s=1.0, margin=1.2, floor_s=0.3)
