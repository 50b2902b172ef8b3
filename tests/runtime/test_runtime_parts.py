"""The runtime's parts, each alone and without asyncio (issue 25): the chunk buffer, the
feature chunker on real extractors, the playback schedule and the plan router."""

from __future__ import annotations

import numpy as np
import pytest

from proact.audio.streaming import StreamingFeatureExtractor
from proact.cognitive.plan import BehaviorPlan
from proact.core.constants import FEATURES_PER_STREAM, FPS
from proact.errors import ConfigError
from proact.motion.chunker import ChunkBuffer
from proact.robot.locomotion import LocomotionCommand
from proact.runtime.budget import AdaptiveBudget
from proact.runtime.chunker import FeatureChunker
from proact.runtime.router import PlanRouter
from proact.runtime.schedule import PlaybackSchedule, budget_from_probes
from proact.runtime.session import synthesize_session
from proact.runtime.sinks import LoggingVerbalSink

F = FEATURES_PER_STREAM


def _frames(t: int, start: int = 0) -> np.ndarray:
    return np.tile(np.arange(start, start + t, dtype=np.float32)[:, None], (1, F))


# ------------------------------------------------------------------ chunk buffer
def test_chunk_buffer_cuts_whole_chunks_in_order_and_keeps_the_rest() -> None:
    buf = ChunkBuffer(4, limit=3)
    assert buf.push(_frames(3), _frames(3)) == [] and buf.pending == 3
    out = buf.push(_frames(7, 3), _frames(7, 3))  # 10 frames so far: two chunks, 2 pending
    assert len(out) == 2 and buf.pending == 2
    np.testing.assert_array_equal(np.concatenate([a for a, _ in out])[:, 0], np.arange(8))
    out = buf.push(_frames(10, 10), _frames(10, 10))  # the limit: one more chunk only
    assert len(out) == 1 and buf.emitted == 3 and out[0][0][0, 0] == 8
    # a stream that runs ahead waits for the other
    two = ChunkBuffer(4)
    assert two.push(_frames(8), _frames(2)) == [] and two.pending == 2
    assert len(two.push(_frames(0), _frames(6, 2))) == 2
    with pytest.raises(ConfigError, match="frames per chunk"):
        ChunkBuffer(0)


# ------------------------------------------------------------------ feature chunker
def test_feature_chunker_equals_one_extractor_over_the_whole_recording() -> None:
    """Blocks of 0.1 s through the chunker give exactly the frames of the same extractor fed
    the session's samples at once, cut into chunks; no sample is lost at block seams."""
    sess = synthesize_session(2.5, seed=3)
    ch = FeatureChunker(sess.audio, sess.sr, chunk_frames=30, feed_frames=3, n_chunks=2, tempogram="causal")
    assert (
        ch.n_feeds == 20 and ch.arrival_s(19) == pytest.approx(2.0) and ch.arrival_s(25) == pytest.approx(2.0)
    )
    got = [c for i in range(ch.n_feeds) for c in ch.feed(i)] + ch.flush()
    assert len(got) == 2 and all(a.shape == (30, F) and u.shape == (30, F) for a, u in got)
    assert sum(len(ch.samples(i)[0]) for i in range(ch.n_feeds)) == 2 * sess.sr
    ref = StreamingFeatureExtractor(sess.sr, tempogram="causal")
    whole = np.concatenate([ref.push(sess.audio[1, : 2 * sess.sr]), ref.flush()])
    np.testing.assert_allclose(np.concatenate([u for _, u in got]), whole[:60], rtol=1e-5, atol=1e-5)
    assert ch.latency_frames == ref.latency_frames and ch.busy_s > 0


def test_feature_chunker_mutes_before_extraction() -> None:
    sess = synthesize_session(1.2, seed=0)
    ch = FeatureChunker(sess.audio, sess.sr, chunk_frames=30, feed_frames=3, n_chunks=1, tempogram="causal")
    silent = FeatureChunker(np.zeros_like(sess.audio), sess.sr, 30, 3, 1, "causal")
    mute_calls = []

    def mute(a: np.ndarray, u: np.ndarray) -> np.ndarray:
        mute_calls.append(len(a))
        return np.zeros_like(a)

    got = [c for i in range(ch.n_feeds) for c in ch.feed(i, mute)] + ch.flush()
    ref = [c for i in range(silent.n_feeds) for c in silent.feed(i)] + silent.flush()
    np.testing.assert_array_equal(got[0][0], ref[0][0])  # the agent stream was muted
    assert not np.array_equal(got[0][1], ref[0][1])  # the user's was not
    assert len(mute_calls) == ch.n_feeds


# ------------------------------------------------------------------ playback schedule
def _schedule(budget_s: float, measured: bool, adapt: bool = False, n: int = 30) -> PlaybackSchedule:
    return PlaybackSchedule(n, AdaptiveBudget(budget_s, cap_s=n / FPS, margin=1.2, enabled=adapt), measured)


def test_schedule_deadlines_late_chunks_and_missed_frames() -> None:
    s = _schedule(0.3, measured=False)
    r0 = s.chunk_done(0, ready=1.2, start=1.2, end=1.4, gen_s=0.2, intention=None)
    assert s.play0 == pytest.approx(1.5) and r0.deadline == pytest.approx(1.5) and not r0.late
    r1 = s.chunk_done(1, ready=2.2, start=2.2, end=2.65, gen_s=0.45, intention="wave")
    assert r1.deadline == pytest.approx(2.5) and r1.late and r1.intention == "wave"
    assert s.missed_frames(r1) == 5 and s.missed_frames(r0) == 0  # ceil(0.15 s * 30)
    assert s.late_chunks == 1 and s.frame_time(45) == pytest.approx(3.0)
    # a hand-given budget is the schedule as given: a slow first chunk is late
    hand = _schedule(0.1, measured=False)
    assert hand.chunk_done(0, 1.0, 1.0, 1.5, 0.5, None).late
    # a measured one waits for the first chunk (nothing plays before it)
    meas = _schedule(0.1, measured=True)
    r = meas.chunk_done(0, 1.0, 1.0, 1.5, 0.5, None)
    assert meas.play0 == pytest.approx(1.5) and not r.late


def test_schedule_holds_the_last_frame_for_every_dropped_frame() -> None:
    s = _schedule(0.3, measured=False, n=4)
    s.chunk_done(0, 0.0, 0.0, 0.1, 0.1, None)
    s.add(0, np.arange(4.0)[:, None])
    plays = [s.frame(f, in_time=f >= 1) for f in range(4)]  # chunk 0 misses its first frame
    assert plays[0] == (None, False)  # nothing to hold before the very first frame
    assert [p[0][0] for p in plays[1:]] == [1.0, 2.0, 3.0] and all(p[1] for p in plays[1:])
    s.chunk_done(1, 0.1, 0.1, 0.2, 0.1, None)  # chunk 1 never queued: its 4 frames hold frame 3
    plays = [s.frame(f) for f in range(4, 8)]
    assert all(p[0][0] == 3.0 and not p[1] for p in plays)
    s.add(2, np.arange(8.0, 12.0)[:, None])
    s.add(3, np.arange(12.0, 16.0)[:, None])
    assert s.discard_queued() == 2 and s.queued == 0  # a barge-in: stale chunks go
    recs = s.finish()
    assert [r.dropped_frames for r in recs] == [1, 4] and s.dropped == 5 and s.published == 7


def test_schedule_follows_a_raised_budget() -> None:
    s = _schedule(0.2, measured=True, adapt=True)
    s.chunk_done(0, 1.0, 1.0, 1.1, 0.1, None)
    r1 = s.chunk_done(1, 2.0, 2.0, 2.5, 0.5, None)  # read before its own raise: late
    assert r1.late and s.budget.offset_s == pytest.approx(0.6 - 0.2)
    r2 = s.chunk_done(2, 3.0, 3.0, 3.5, 0.5, None)  # the raise gave it the time
    assert r2.deadline == pytest.approx(1.2 + 2 + 0.4) and not r2.late
    assert s.frame_time(0) == pytest.approx(1.2 + 0.4)


def test_budget_from_probes_leaves_one_stalled_probe_out() -> None:
    assert budget_from_probes([0.1, 0.1, 0.1, 0.9], chunk_s=1.0, margin=1.5, floor_s=0.0) == pytest.approx(
        0.15
    )
    assert budget_from_probes([0.1, 0.3], chunk_s=1.0, margin=1.5, floor_s=0.0) == pytest.approx(0.45)
    assert budget_from_probes([0.01] * 8, chunk_s=1.0, margin=1.5, floor_s=0.15) == 0.15
    assert budget_from_probes([2.0] * 8, chunk_s=1.0, margin=1.5, floor_s=0.15) == 1.0


# ------------------------------------------------------------------ plan router
class _Gen:
    has_controlnet = True

    def __init__(self) -> None:
        self.intention: str | None = None
        self.set: list[str | None] = []

    def set_intention(self, text: str | None) -> None:
        self.intention = text
        self.set.append(text)


class _Robot:
    def __init__(self, refuse: bool = False) -> None:
        self.cmds: list = []
        self.refuse = refuse

    def submit_locomotion(self, cmd, t: float) -> None:
        if self.refuse:
            raise RuntimeError("busy")
        self.cmds.append((t, cmd))


class _Rec:
    def __init__(self, k: int, plan: dict, triggered: bool = True) -> None:
        self.k, self.plan, self.triggered = k, BehaviorPlan.model_validate(plan), triggered
        self.t_start = self.t_end = float(k)
        self.max_score, self.failure = 5, None


def test_router_routes_each_channel_and_ages_the_intent() -> None:
    gen, robot, verbal = _Gen(), _Robot(), LoggingVerbalSink()
    r = PlanRouter(gen, ("gesture", "dialogue", "locomotion"), intention_chunks=2, verbal=verbal, robot=robot)
    turn = LocomotionCommand.turn(30.0)
    r.offer(
        _Rec(
            0,
            {
                "motion_intent": " wave ",
                "dialogue_prefill": "Hi.",
                "should_interrupt": True,
                "locomotion": [turn.model_dump(), LocomotionCommand.idle(1.0).model_dump()],
            },
        )
    )
    r.apply(1.0)  # outside an event loop: the prefill is said at once
    assert gen.intention == "wave" and verbal.events[0].prefill == "Hi." and verbal.events[0].interrupt
    assert robot.cmds == [(1.0, turn)]  # the idle command is not sent
    r.generated_under(gen.intention)
    r.generated_under(gen.intention)  # executed once, however many chunks run under it
    r.apply(2.0)
    assert gen.intention == "wave"
    r.apply(3.0)  # two chunks later the intent ends
    assert gen.intention is None and gen.set == ["wave", None]
    assert r.summary() == {
        "plans_applied": {"gesture": 1, "dialogue": 1, "locomotion": 1, "gesture_skipped": 0},
        "locomotion_rejected": 0,
        "plans_taken": 1,
        "plans_dropped": 0,
        "gestures_executed": 1,
    }


def test_router_counts_dropped_skipped_and_rejected_plans() -> None:
    gen, robot = _Gen(), _Robot(refuse=True)
    r = PlanRouter(gen, ("dialogue", "locomotion"), intention_chunks=2, verbal=None, robot=robot)
    plan = {"motion_intent": "wave", "locomotion": [LocomotionCommand.move(0.5).model_dump()]}
    r.offer(_Rec(0, plan))
    r.offer(_Rec(1, {}, triggered=False))  # replaces an unread triggered plan: dropped
    r.offer(_Rec(2, plan))  # replaces an untriggered one: nothing dropped
    r.apply(1.0)
    r.apply(2.0)  # nothing fresh: nothing taken
    s = r.summary()
    assert r.dropped == [0] and s["plans_taken"] == 1 and s["plans_dropped"] == 1
    assert s["plans_applied"]["gesture_skipped"] == 1 and gen.set == []  # gesture channel off
    assert s["locomotion_rejected"] == 1 and s["plans_applied"]["locomotion"] == 0


# ------------------------------------------------------------------ the generator protocol
def test_streaming_generator_has_everything_the_chunk_generator_protocol_names() -> None:
    """The loop reads the generator only through ChunkGenerator: every member it declares must
    exist on the real StreamingGenerator (the loop no longer probes with getattr/hasattr)."""
    pytest.importorskip("torch")
    from proact.motion.dit import DiT, DiTConfig
    from proact.motion.streaming import StreamingGenerator
    from proact.runtime.types import ChunkGenerator

    cfg = DiTConfig(motion_dim=6, width=32, depth=1, heads=4, mlp_ratio=2.0, max_len=64)
    gen = StreamingGenerator(DiT(cfg), window=40, overlap=10, steps=2)
    members = {n for n in ChunkGenerator.__dict__ if not n.startswith("_")} | set(
        ChunkGenerator.__annotations__
    )
    assert members == {
        "new",
        "features",
        "checkpoint",
        "intention",
        "has_controlnet",
        "step",
        "set_intention",
        "reset",
    }
    for name in members:
        assert hasattr(gen, name), name
    assert gen.new == 30 and gen.features is None and gen.checkpoint is None and gen.has_controlnet is False
