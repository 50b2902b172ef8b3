"""Chunks that stall on the wall clock (issue 26): with ``hurry`` the solver takes its last
step early and every chunk is on time, counted as hurried; without it the same stalls are
late. Real tiny DiT, real features, the wall clock; the stall is a sleep in each solver step
of chosen chunks."""

from __future__ import annotations

import time

import pytest

from proact.runtime.loop import DualSystemRuntime, RuntimeConfig
from proact.runtime.session import synthesize_session

pytestmark = pytest.mark.usefixtures("one_torch_thread")

STALLED = (3, 6)  # session chunks whose solver steps each sleep


class StalledSteps:
    """The generator's prepared velocity, sleeping ``delay_s`` per solver step while armed."""

    def __init__(self, inner, gen, delay_s: float) -> None:
        self.inner, self.gen, self.delay_s = inner, gen, delay_s

    def bind_grid(self, *a, **k):
        return self.inner.bind_grid(*a, **k)

    def step(self, x, k):
        if self.gen.armed and self.gen.chunk_index in STALLED:
            time.sleep(self.delay_s)
        return self.inner.step(x, k)


def stalled_generator(tmp_path, delay_s: float):
    from proact.inference import load_generator
    from tests.runtime.test_runtime_loop import export_tiny_g1_generator

    gen = load_generator(export_tiny_g1_generator(tmp_path / "m.pt"), steps=20, window=45, overlap=30)
    net = gen.model.base if hasattr(gen.model, "base") else gen.model
    prepared = net.velocity_fn
    net.velocity_fn = lambda audio, **kw: StalledSteps(prepared(audio, **kw), gen, delay_s)
    gen.armed = False
    reset = gen.reset

    def arm_on_reset() -> None:  # the warm-up's last reset starts the session: stalls from then
        reset()
        gen.armed = True

    gen.reset = arm_on_reset
    return gen


@pytest.mark.parametrize("hurry", [True, False])
def test_stalled_chunks_are_hurried_not_late(tmp_path, hurry: bool) -> None:
    # 20 steps x 30 ms = 0.6 s against a 0.3 s budget: a stalled chunk is late unless hurried
    gen = stalled_generator(tmp_path, 0.03)
    rt = DualSystemRuntime(
        gen,
        synthesize_session(5.0, seed=3),
        cfg=RuntimeConfig(clock="wall", chunk_frames=15, budget_s=0.3, hurry=hurry),
    )
    rep = rt.run()
    steps = {c["index"]: c["solver_steps"] for c in rep.chunk_log}
    if hurry:
        assert rep.late_chunks == 0, rep.chunk_log
        assert rep.hurried_chunks == len(STALLED)
        assert all(steps[k] < 20 for k in STALLED)
        assert all(n == 20 for k, n in steps.items() if k not in STALLED)  # on time: not hurried
    else:
        assert rep.late_chunks >= len(STALLED)
        assert rep.hurried_chunks == 0 and set(steps.values()) == {20}


def test_the_fast_clock_never_hurries(tmp_path) -> None:
    gen = stalled_generator(tmp_path, 0.03)
    rep = DualSystemRuntime(
        gen, synthesize_session(5.0, seed=3), cfg=RuntimeConfig(clock="fast", chunk_frames=15, budget_s=0.3)
    ).run()
    assert rep.hurried_chunks == 0 and rep.late_chunks >= len(STALLED)
