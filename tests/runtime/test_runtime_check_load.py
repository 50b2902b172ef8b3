"""The deployment check under machine load (issue 26): its report states the load, and on the
fast clock its real-time verdict is judged on the chunks' CPU time, so a generator thread
that waits for a core (another process's load, here a sleep) does not flip the verdict while
one that really computes longer still fails. Real tiny DiT, real features, MuJoCo G1."""

from __future__ import annotations

import time

import pytest

from proact.runtime.check import reports_of, run_check
from proact.runtime.load import replay
from proact.runtime.loop import RuntimeConfig
from proact.runtime.session import synthesize_session

pytestmark = pytest.mark.usefixtures("one_torch_thread")

WAIVE = (
    "locomotion_pos_error",
    "locomotion_yaw_error",
    "move_error",
    "turn_error",
    "gestures",
    "dialogue",
    "locomotion",
    "plans_rejected_or_dropped",
)


@pytest.fixture(scope="module")
def g1_ckpt(tmp_path_factory, g1_mjcf) -> str:
    from tests.runtime.test_runtime_loop import export_tiny_g1_generator

    return export_tiny_g1_generator(tmp_path_factory.mktemp("gen") / "model.pt")


class Stalled:
    """A generator whose session chunks from ``k0`` on (after the warm-up's reset) take
    ``extra_s`` longer, waiting (``busy=False``: a sleep, as a thread waiting for a core looks)
    or computing (``busy=True``: the thread's own CPU time)."""

    def __init__(self, gen, extra_s: float, busy: bool, k0: int = 2) -> None:
        self.gen, self.extra_s, self.busy, self.k0, self.k, self.resets = gen, extra_s, busy, k0, -1, 0

    def __getattr__(self, name):
        return getattr(self.gen, name)

    def reset(self) -> None:
        self.k, self.resets = -1, self.resets + 1
        self.gen.reset()

    def step(self, a, u):
        self.k += 1
        if self.resets and self.k >= self.k0 and self.extra_s:
            if self.busy:
                end = time.thread_time() + self.extra_s
                while time.thread_time() < end:
                    pass
            else:
                time.sleep(self.extra_s)
        return self.gen.step(a, u)


def _check(ckpt: str, out, extra_s: float, busy: bool) -> dict:
    """The fast-clock check of a 6 s session with a fixed 0.4 s budget (one reset in warm-up)."""
    from proact.inference import load_generator

    gen = Stalled(load_generator(ckpt, steps=4), extra_s, busy)
    return run_check(
        gen,
        synthesize_session(6.0, seed=0),
        out,
        sim_cfg={"meshes": False},
        render=False,
        waive=WAIVE,
        runtime_cfg=RuntimeConfig(clock="fast", budget_s=0.4),
    )


def test_the_check_states_the_load_and_replays_its_own_figures(g1_ckpt, tmp_path) -> None:
    res = _check(g1_ckpt, tmp_path / "plain", 0.0, False)
    load = res["load"]
    assert load["cpus"] >= 1 and len(load["loadavg_before"]) == 3 and len(load["loadavg_after"]) == 3
    assert 0 < load["cpu_share"] <= 1.05
    rt = res["runtime"]
    # the wall-time replay is the runtime's own schedule, figure for figure
    assert load["wall_replay"]["late_chunks"] == rt["late_chunks"]
    assert load["wall_replay"]["dropped_frames"] == rt["dropped_frames"]
    text = (tmp_path / "plain" / "REPORT.md").read_text()
    assert "## Machine load" in text and "load average" in text and f"on {load['cpus']} CPUs" in text
    _, judged = reports_of(res)
    assert judged.late_chunks == load["cpu_replay"]["late_chunks"]


def test_waiting_for_a_core_does_not_flip_the_verdict_but_computing_longer_does(g1_ckpt, tmp_path) -> None:
    waited = _check(g1_ckpt, tmp_path / "waited", 1.2, busy=False)
    rows = waited["load"]["rows"]
    assert waited["load"]["wall_replay"]["late_chunks"] > 0  # at wall time the stalled chunks missed
    assert rows["late_chunks"]["wall_time_value"] > 0 and not rows["late_chunks"]["passed_at_wall_time"]
    assert rows["late_chunks"]["cpu_time_value"] == 0 and rows["late_chunks"]["passed"]
    assert waited["load"]["cpu_share"] < 0.8
    assert "does NOT hold under this load" in (tmp_path / "waited" / "REPORT.md").read_text()
    late_row = next(r for r in waited["checks"] if r["id"] == "late_chunks")
    assert late_row["passed"] and late_row["value"] == 0

    computed = _check(g1_ckpt, tmp_path / "computed", 1.2, busy=True)
    row = next(r for r in computed["checks"] if r["id"] == "late_chunks")
    assert not row["passed"] and row["value"] > 0 and not computed["passed"]
    assert (
        computed["load"]["rows"]["late_chunks"]["passed_at_wall_time"] is False
    )  # the same verdict both ways
    assert "holds under this load" in (tmp_path / "computed" / "REPORT.md").read_text()


def test_replay_applies_the_runtime_rules() -> None:
    class Rt:
        chunk_s = 1.0
        cfg = RuntimeConfig(clock="fast", budget_s=0.25)

    log = [{"audio_ready": 1.0 + k} for k in range(5)]
    assert replay(log, [0.125] * 5, 0.25, Rt()) == {"late_chunks": 0, "dropped_frames": 0, "budget_s": 0.25}
    # chunk 2 takes 0.5 s: it ends 0.25 s after its deadline (7.5 -> 8 frames missed); chunk 3
    # starts at 3.5, not its 3.0, and still makes its 4.25 deadline
    got = replay(log, [0.125, 0.125, 0.5, 0.125, 0.125], 0.25, Rt())
    assert got["late_chunks"] == 1 and got["dropped_frames"] == 8
