"""A generator that falls behind real time and is interrupted often (issue 26): chunks made
stale by a barge-in are refused before they are generated, so each interrupt is followed by a
listening chunk instead of a backlog generated only to be refused. Real tiny DiT, real
features, the wall clock."""

from __future__ import annotations

import time

import pytest

from proact.runtime.loop import DualSystemRuntime, RuntimeConfig
from proact.runtime.session import synthesize_session

pytestmark = pytest.mark.usefixtures("one_torch_thread")


class Slow:
    """A real generator whose session chunks each take ``extra_s`` longer (after the warm-up's reset)."""

    def __init__(self, gen, extra_s: float) -> None:
        self.gen, self.extra_s, self.calls, self.armed = gen, extra_s, 0, False

    def __getattr__(self, name):
        return getattr(self.gen, name)

    def reset(self) -> None:
        self.armed, self.calls = True, 0
        self.gen.reset()

    def step(self, a, u):
        if self.armed:
            self.calls += 1
            time.sleep(self.extra_s)
        return self.gen.step(a, u)


class Interrupter:
    """A motion sink that requests an interrupt every ``every_s`` of session time."""

    def __init__(self, every_s: float) -> None:
        self.every_s, self.next_t, self.rt = every_s, every_s, None

    def push(self, t: float, frame) -> None:
        if t >= self.next_t:
            self.rt.barge.interrupt(t, "manual")
            self.next_t += self.every_s

    def close(self) -> None:
        pass


def test_stale_chunks_behind_a_backlog_are_not_generated(tmp_path, g1_mjcf) -> None:
    from proact.inference import load_generator
    from tests.runtime.test_runtime_loop import export_tiny_g1_generator

    ckpt = export_tiny_g1_generator(tmp_path / "m.pt")
    # 0.5 s chunks that take 0.75 s: the generator falls behind by 0.25 s a chunk
    gen = Slow(load_generator(ckpt, steps=4, window=45, overlap=30), 0.75)
    sink = Interrupter(2.0)
    rt = DualSystemRuntime(
        gen,
        synthesize_session(10.0, seed=2),
        motion_sinks=[sink],
        cfg=RuntimeConfig(clock="wall", chunk_frames=15, barge_in=True, vad="energy", budget_s=0.5),
    )
    sink.rt = rt
    rep = rt.run()
    manual = [e for e in rt.barge.events if e.kind == "manual"]
    assert len(manual) >= 3
    # every chunk queued is either generated or refused unseen; refused ones cost no generation
    assert gen.calls + rep.barge_in["stale_chunks_dropped"] >= rt.n_chunks - 1
    assert gen.calls < rt.n_chunks
    # after each interrupt a chunk made after it is generated (it would never come behind a
    # backlog in which every chunk is stale by the time it is generated)
    listened = [e for e in manual[:-1] if e.listening_chunk is not None]
    assert len(listened) >= len(manual) - 2, [(e.stopped_t, e.listening_chunk) for e in manual]
