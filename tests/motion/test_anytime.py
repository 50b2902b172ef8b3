"""The solver deadline (issue 26): an Euler integration that would run past its deadline takes
its last step early, and the jump is the exact Euler step to t = 1."""

from __future__ import annotations

import time

import torch

from proact.motion.anytime import StepDeadline
from proact.motion.flow import euler_sample


def slow_constant(c: torch.Tensor, delay_s: float, first_s: float | None = None):
    """v(x, t) = c, each call taking ``delay_s`` (the first ``first_s``): any step sizes
    summing to 1 integrate it exactly."""
    calls = []

    def v(x, t, prefix_len=None):
        time.sleep(first_s if first_s is not None and not calls else delay_s)
        calls.append(float(t[0]))
        return c.expand_as(x)

    return v, calls


def test_a_late_integration_jumps_and_meets_its_deadline() -> None:
    x0, c = torch.zeros(1, 4, 3), torch.full((1, 1, 3), 2.0)
    v, calls = slow_constant(c, 0.01)
    t0 = time.perf_counter()
    dl = StepDeadline(t0 + 0.1, guard_s=0.01)
    x = euler_sample(v, x0, steps=50, deadline=dl)
    took = time.perf_counter() - t0
    # as many 10 ms steps as fit before 0.09 s, the jump last: ~8 of 50
    assert dl.jumped_at is not None and 4 <= dl.jumped_at < 50
    assert len(calls) == dl.steps_taken(50) < 50
    assert took < 0.1 + 0.01  # 50 steps would take 0.5 s
    assert torch.allclose(x, x0 + c)  # the jump completes the integral exactly


def test_no_deadline_or_a_far_one_runs_every_step() -> None:
    x0, c = torch.zeros(1, 4, 3), torch.ones(1, 1, 3)
    v, calls = slow_constant(c, 0.0)
    euler_sample(v, x0, steps=20)
    assert len(calls) == 20
    calls.clear()
    dl = StepDeadline(time.perf_counter() + 60.0)
    euler_sample(v, x0, steps=20, deadline=dl)
    assert len(calls) == 20 and dl.jumped_at is None and dl.steps_taken(20) == 20


def test_a_slow_first_step_does_not_set_the_estimate() -> None:
    """Step 0 builds the chunk's caches: 20 ms, then 1 ms steps, 50 steps in ~70 ms against a
    120 ms deadline: every step runs (an estimate from step 0 would have jumped at step 1)."""
    x0, c = torch.zeros(1, 4, 3), torch.ones(1, 1, 3)
    v, calls = slow_constant(c, 0.001, first_s=0.02)
    dl = StepDeadline(time.perf_counter() + 0.12)
    euler_sample(v, x0, steps=50, deadline=dl)
    assert dl.jumped_at is None and len(calls) == 50


def test_step_zero_never_jumps() -> None:
    dl = StepDeadline(time.perf_counter() - 1.0)  # already past
    assert not dl.last_step(0, 10)
    assert dl.last_step(1, 10) and dl.jumped_at == 1


def test_a_deadline_is_used_up_by_the_next_chunk(tmp_path) -> None:
    """A past deadline hurries the chunk it was set for, never a later one."""
    import numpy as np

    from proact.inference import load_generator
    from tests.runtime.test_runtime_loop import export_tiny_g1_generator

    gen = load_generator(export_tiny_g1_generator(tmp_path / "m.pt"), steps=10, window=45, overlap=30)
    z = np.zeros((gen.new, 181), np.float32)
    gen.set_deadline(time.perf_counter() - 1.0)
    gen.step(z, z)
    assert gen.last_steps == 2  # steps 0 and 1 (the jump)
    gen.step(z, z)
    assert gen.last_steps == 10
