"""The dual-system runtime: a 30 fps behavioral loop and a cognitive loop that never block
each other.

Behavioral loop (per 1 s chunk of ``chunk_frames`` frames):

1. both audio streams advance by one chunk of samples through the incremental feature
   extractors (the features of a frame become final ``latency_frames`` later);
2. once a whole chunk of feature frames is final, the latest cognitive plan is applied
   (gesture intent -> the ControlNet, dialogue prefill -> the verbal sink, locomotion ->
   the robot adapter) and the generator produces the chunk's motion, off the event loop;
3. a playback clock publishes one frame every 1/30 s to the motion sinks, starting a fixed
   ``budget_s`` after the first chunk's audio and features are available (with a measured
   budget: or when the first chunk is ready, if that is later). A chunk whose
   generation ends after its playback time is *late*; its frames are *dropped* (the last
   frame is held, never a stall).

Cognitive loop: ``CognitiveSystem.cycle`` runs on everything observed so far; each result
goes into a latest-value slot that the behavioral loop reads at chunk boundaries and never
waits on. A slow, failing or unreachable model only makes plans arrive late or not at all.

Two clocks:

- ``wall``: the real runtime. Audio is released at its real time, the cognitive loop
  calls its backend live, everything runs concurrently on asyncio; CPU-heavy work
  (features, generator, simulation) runs in worker threads.
- ``fast``: the deployment check on recorded input, as fast as the machine allows. The
  cognitive cycles run first on the session's virtual clock (as the bench replays them);
  the behavioral loop then runs chunk by chunk, timing every generator call, and the
  real-time schedule (audio arrival, generation start/end, playback deadline) is replayed
  from those measured times. Late chunks and dropped frames are what the same computation
  would produce live on this machine.

Both clocks report the real-time factor as session time over the compute time of the
30 fps path (feature extraction, generator, motion sinks including the simulated robot),
summed, so concurrency never flatters it.
"""

from __future__ import annotations

import asyncio
import gc
import logging
import sys
import time
from dataclasses import asdict
from typing import Any

import numpy as np

from proact.core.constants import FEATURES_PER_STREAM, FPS
from proact.errors import ConfigError
from proact.runtime.budget import AdaptiveBudget, runtime_budget
from proact.runtime.chunker import Chunk, FeatureChunker
from proact.runtime.factories import feature_extractor, feature_record, resolve_features
from proact.runtime.interrupt import BargeIn
from proact.runtime.latency import LatencyStamps
from proact.runtime.router import LatestSlot, PlanRouter
from proact.runtime.schedule import PlaybackSchedule, budget_from_probes
from proact.runtime.types import (
    ChunkGenerator,
    ChunkRecord,
    CycleResult,
    Generated,
    PlanRobot,
    RuntimeConfig,
    RuntimeReport,
    VerbalSink,
)

__all__ = ["WARMUP_INTENTION", "DualSystemRuntime", "LatestSlot", "RuntimeConfig"]

log = logging.getLogger(__name__)

#: the caption a ControlNet generator is warmed up with (any caption runs the same kernels)
WARMUP_INTENTION = "wave hello"


class DualSystemRuntime:
    """Joins a generator, an optional cognitive system, sinks and an optional robot.

    The parts, each with one job: a :class:`~proact.runtime.chunker.FeatureChunker` (audio
    blocks -> chunks of final features), a :class:`~proact.runtime.schedule.PlaybackSchedule`
    (deadlines, drops, holds, the budget) and a :class:`~proact.runtime.router.PlanRouter`
    (the newest plan -> the channels); the two clocks drive them.

    Args:
        generator: a :class:`ChunkGenerator` (``StreamingGenerator``).
        session: a :class:`~proact.runtime.session.RecordedSession`.
        cognitive: a ``CognitiveSystem`` or ``None`` (behavioral only).
        motion_sinks: receive every published frame.
        verbal_sink: receives dialogue prefills (``await sink.say(t, text, interrupt)``).
        robot: optional object with ``submit_locomotion(cmd, t)`` executing a ``LocomotionCommand``
            at session time ``t`` (the simulated G1's :class:`~proact.runtime.check.SimSink`).
    """

    def __init__(
        self,
        generator: ChunkGenerator,
        session: Any,
        cognitive: Any = None,
        motion_sinks: list | None = None,
        verbal_sink: VerbalSink | None = None,
        robot: PlanRobot | None = None,
        cfg: RuntimeConfig | None = None,
    ) -> None:
        self.gen, self.session, self.cognitive = generator, session, cognitive
        self.sinks = list(motion_sinks or [])
        self.cfg = cfg or RuntimeConfig()
        # a generator trained on other features would run, and produce motion for audio it
        # never saw: refuse it before the clock starts (features=auto: the checkpoint's layout)
        self.layout = resolve_features(
            self.cfg.features, generator.features, self.cfg.tempogram, generator.checkpoint
        )
        self.features = feature_record(self.layout, self.cfg.tempogram)
        self.chunk_s = self.cfg.chunk_frames / FPS
        if generator.new != self.cfg.chunk_frames:
            raise ConfigError(
                f"runtime.chunk_frames={self.cfg.chunk_frames} but the generator emits "
                f"{generator.new} frames per chunk (window - overlap); build it with "
                "window = overlap + chunk_frames"
            )
        self.budget_s = self.cfg.budget_s
        self.schedule = self._new_schedule(float(self.budget_s or self.chunk_s), adapt=False)
        self.stamps = LatencyStamps(self.cfg.feed_frames)
        self.barge = None
        if self.cfg.barge_in:
            ends = [t.t for t in getattr(session, "transcript", []) if t.speaker == "agent"]
            self.barge = BargeIn(session.sr, self.cfg.vad, verbal_sink, generator, agent_turn_ends=ends)
        dur = (
            session.duration if self.cfg.max_seconds is None else min(session.duration, self.cfg.max_seconds)
        )
        self.n_chunks = int(dur // self.chunk_s)
        if self.n_chunks < 1:
            # nothing would be generated, simulated or timed: every figure would be vacuous
            where = getattr(session, "path", None) or "the session"
            raise ConfigError(
                f"{where}: {dur:g} s of audio is shorter than one chunk "
                f"({self.cfg.chunk_frames} frames = {self.chunk_s:g} s); nothing to run"
            )
        self._cycles: list[CycleResult] = []
        self._busy_s = 0.0  # compute time of the generator and the sinks (features: the chunker's)
        channels = tuple(self.cfg.channels)
        if "gesture" in channels and not generator.has_controlnet:
            # an audio-only backbone cannot take intentions: plans still route dialogue and
            # locomotion, gesture intents are counted as skipped
            channels = tuple(c for c in channels if c != "gesture")
            log.info("the generator has no ControlNet: gesture intentions are not applied")
        self.channels = channels
        self.router = PlanRouter(generator, channels, self.cfg.intention_chunks, verbal_sink, robot)
        self.chunker = self._new_chunker()
        self._stop = False  # request_stop(): end the wall-clock run early, with its report
        # the session clock (wall): perf_counter at session time 0, set when warm-up has ended;
        # everything stamped live (audio blocks, frames, interrupts, a service's requests)
        # reads :meth:`session_time`, so no stamp can include the warm-up
        self.clock_origin: float | None = None
        self.on_clock_start: list = []  # callables run (on the event loop) when the clock starts
        self.shown_frame: int | None = None  # audio-frame index of the motion frame last published
        self._fed_s = 0.0  # session time of the audio fed so far (the report's session_s)

    @property
    def verbal(self) -> VerbalSink | None:
        return self.router.verbal

    @verbal.setter
    def verbal(self, sink: VerbalSink | None) -> None:
        self.router.verbal = sink

    @property
    def robot(self) -> PlanRobot | None:
        return self.router.robot

    @robot.setter
    def robot(self, robot: PlanRobot | None) -> None:
        self.router.robot = robot

    @property
    def adapt(self) -> AdaptiveBudget:
        """The schedule's adaptive budget."""
        return self.schedule.budget

    def session_time(self) -> float | None:
        """Seconds on the session clock, ``None`` before it starts (during warm-up).

        Session time 0 is the instant the warm-up ended: audio sample ``n`` of the session is
        due at ``n / sr`` on this clock, and frame stamps, barge-in stamps and a service's
        ``/health`` and ``/audio`` all read it."""
        return None if self.clock_origin is None else time.perf_counter() - self.clock_origin

    def request_stop(self) -> None:
        """End a wall-clock run at the next audio block (a service shutting down): the loops
        finish what they hold and the report covers the time run."""
        self._stop = True

    # ------------------------------------------------------------------ the parts
    def _new_chunker(self) -> FeatureChunker:
        return FeatureChunker(
            self.session.audio,
            self.session.sr,
            self.cfg.chunk_frames,
            self.cfg.feed_frames,
            self.n_chunks,
            self.cfg.tempogram,
            self.layout,
        )

    def _new_schedule(self, budget_s: float, adapt: bool) -> PlaybackSchedule:
        budget = runtime_budget(budget_s, self.chunk_s, self.cfg, enabled=adapt)
        return PlaybackSchedule(self.cfg.chunk_frames, budget, measured=self.cfg.budget_s is None)

    def _publish(self, t: float, frame: np.ndarray) -> None:
        t0 = time.perf_counter()
        for s in self.sinks:
            s.push(t, frame)
        self._busy_s += time.perf_counter() - t0

    def _generate(self, chunk: Chunk, deadline: float | None = None) -> Generated:
        """One chunk through the generator, done by ``deadline`` (``time.perf_counter()``) if
        the generator keeps one (``set_deadline``; ``None``: all its solver steps)."""
        intention = self.gen.intention
        self.router.generated_under(intention)
        set_deadline = getattr(self.gen, "set_deadline", None)
        if set_deadline is not None:
            set_deadline(deadline)
        t0, c0 = time.perf_counter(), time.thread_time()
        motion = np.asarray(self.gen.step(*chunk))
        gen_s, cpu_s = time.perf_counter() - t0, time.thread_time() - c0
        self._busy_s += gen_s
        steps = getattr(self.gen, "last_steps", None)
        return Generated(motion, gen_s, cpu_s, intention, int(steps) if steps is not None else None)

    # ------------------------------------------------------------------ warm-up
    def warmup(self) -> None:
        """Pay one-time costs (numba JIT of the feature code, first torch calls) before the
        clock starts, so late chunks and the real-time factor measure the steady state."""
        ext = feature_extractor(self.session.sr, self.layout, self.cfg.tempogram, self.cfg.chunk_frames)
        ext.push(np.zeros(self.session.sr, np.float32))
        ext.flush()
        z = np.zeros((self.cfg.chunk_frames, FEATURES_PER_STREAM), np.float32)
        # every chunk variant once before the clock: the first chunk (no cached prefix) and
        # a later one, with an intention too when there is a ControlNet (a compiled
        # generator compiles each variant on its first call, tens of seconds on a CPU)
        for intention in [None, WARMUP_INTENTION] if self.gen.has_controlnet else [None]:
            self.gen.set_intention(intention)
            self.gen.step(z, z)
            self.gen.step(z, z)
        self.gen.set_intention(None)
        self.gen.reset()
        if self.budget_s is None:
            self.budget_s = self.measure_budget(z)
        self.schedule = self._new_schedule(
            float(self.budget_s), adapt=self.cfg.budget_adapt and self.cfg.budget_s is None
        )
        # a full pass of the garbage collector walks every object the process holds (torch,
        # MuJoCo, numba: millions), a pause that lands on whichever chunk is running; what
        # exists now lives for the whole session, so it leaves the collector's view until the
        # run ends (run() unfreezes)
        gc.collect()
        gc.freeze()

    def measure_budget(self, z: np.ndarray) -> float:
        """The generation budget from ``budget_probe`` timed generator calls on ``z`` (chunk
        of zero features) after a first, untimed-for-the-budget one
        (:func:`~proact.runtime.schedule.budget_from_probes`: ``budget_margin`` x the slowest,
        the second slowest from 4 probes on, at least ``budget_floor_s``, at most one chunk).

        The first chunk of a stream has no cached prefix, so it runs the whole window (about
        1.3 x a later chunk): it is left out of the budget, and playback starts when it is
        ready if that is after its budgeted time (:meth:`PlaybackSchedule.start`; nothing plays
        before it, so nothing is late).
        """
        times = []
        for _ in range(self.cfg.budget_probe + 1):
            t0 = time.perf_counter()
            self.gen.step(z, z)
            times.append(time.perf_counter() - t0)
        self.gen.reset()
        first, times = times[0], times[1:]
        budget = budget_from_probes(times, self.chunk_s, self.cfg.budget_margin, self.cfg.budget_floor_s)
        log.info(
            "generation budget %.3f s (%.2f x the slowest kept of %d warm-up chunks: %s ms; the first, "
            "without a prefix: %.0f ms)",
            budget,
            self.cfg.budget_margin,
            len(times),
            ", ".join(f"{t * 1e3:.0f}" for t in times),
            first * 1e3,
        )
        return budget

    # ------------------------------------------------------------------ fast clock
    async def _precompute_cycles(self) -> None:
        if self.cognitive is None:
            return
        turns, frames = self.session.cognitive_inputs()
        dur = self.n_chunks * self.chunk_s
        async for rec in self.cognitive.run_timeline(turns, frames, dur, clock="virtual"):
            self._cycles.append(rec)

    def _run_fast(self) -> RuntimeReport:
        """The fast clock: cognitive cycles first on the session's virtual clock, then chunk by
        chunk, each generator call timed and the real-time schedule replayed from those times."""
        self.warmup()
        wall0 = time.perf_counter()
        asyncio.run(self._precompute_cycles())
        self.chunker = ch = self._new_chunker()
        offered = 0
        prev_end = 0.0
        for i in range(ch.n_feeds + 1):
            if i < ch.n_feeds:
                self.stamps.audio(i, ch.arrival_s(i))
                chunks = ch.feed(i)
                self._fed_s = ch.arrival_s(i)
            else:  # end of the session: the extractors release their look-ahead frames
                chunks = ch.flush()
            # session time at which these features are final: the audio fed so far
            ready = ch.arrival_s(min(i, ch.n_feeds - 1))
            for chunk in chunks:
                while offered < len(self._cycles) and self._cycles[offered].t_end <= ready:
                    self.router.offer(self._cycles[offered])
                    offered += 1
                self.router.apply(ready)
                prev_end = self._fast_chunk(chunk, ready, prev_end)
        return self._report(time.perf_counter() - wall0)

    def _fast_chunk(self, chunk: Chunk, ready: float, prev_end: float) -> float:
        """Generate one chunk and replay its schedule -> when its generation ended (session s)."""
        k, n = len(self.schedule.records), self.cfg.chunk_frames
        g = self._generate(chunk)
        motion, gen_s = g.motion, g.gen_s
        start = max(ready, prev_end)  # one generator: chunks run back to back
        rec = self.schedule.chunk_done(
            k, ready, start, start + gen_s, gen_s, g.intention, g.cpu_s, g.solver_steps
        )
        missed = self.schedule.missed_frames(rec)
        self.schedule.add(k, motion)
        for f in range(n):
            t = rec.deadline + f / FPS
            frame, fresh = self.schedule.frame(k * n + f, in_time=f >= missed)
            if fresh:
                self.stamps.played(k * n + f, t)
                self.shown_frame = k * n + f
            if frame is not None:  # before the very first frame there is nothing to hold
                self._publish(t, frame)
        return rec.gen_end

    # ------------------------------------------------------------------ entry points
    def _set_threads(self) -> None:
        if self.cfg.torch_threads and "torch" in sys.modules:
            sys.modules["torch"].set_num_threads(int(self.cfg.torch_threads))

    def run(self) -> RuntimeReport:
        """Run to the end of the session and return the report (closes the sinks)."""
        self._set_threads()
        try:
            if self.cfg.clock == "fast":
                return self._run_fast()
            return asyncio.run(WallClock(self).run())
        finally:
            gc.unfreeze()
            for s in self.sinks:
                s.close()

    async def run_async(self) -> RuntimeReport:
        """The wall-clock runtime inside an existing event loop."""
        if self.cfg.clock != "wall":
            raise ConfigError("run_async runs the wall clock; use run() for clock=fast")
        self._set_threads()
        try:
            return await WallClock(self).run()
        finally:
            gc.unfreeze()
            for s in self.sinks:
                s.close()

    def _hurried(self, chunks: list[ChunkRecord]) -> int:
        """Chunks whose solver ran fewer than the generator's steps (its deadline's jump)."""
        full = getattr(self.gen, "steps", None)
        return sum(
            1 for c in chunks if full is not None and c.solver_steps is not None and c.solver_steps < full
        )

    def _report(self, wall: float) -> RuntimeReport:
        chunks = self.schedule.finish()
        gen = np.array([c.gen_s for c in chunks]) if chunks else np.zeros(1)
        # the session time actually run: all of it, or up to a stop request (a service's SIGTERM)
        session_s = min(self.n_chunks * self.chunk_s, self._fed_s)
        verbal = [asdict(e) for e in getattr(self.verbal, "events", [])]
        lat_s = self.stamps.summary()
        busy = self._busy_s + self.chunker.busy_s
        triggered = sum(1 for c in self._cycles if c.triggered)
        routed = self.router.summary()
        return RuntimeReport(
            clock=self.cfg.clock,
            session_s=session_s,
            wall_s=wall,
            # session time over the compute time of the 30 fps path (features, generator,
            # robot sinks): how many times faster than real time that path runs on this machine
            real_time_factor=session_s / busy if busy > 0 else float("inf"),
            busy_s=busy,
            chunks=len(chunks),
            late_chunks=self.schedule.late_chunks,
            hurried_chunks=self._hurried(chunks),
            dropped_frames=int(self.schedule.dropped),
            frames_published=int(self.schedule.published),
            feature_latency_frames=self.chunker.latency_frames,
            # chunk 0's first frame belongs to audio time 0 and plays at its deadline
            motion_latency_s=chunks[0].deadline if chunks else float("nan"),
            latency_median_s=lat_s["median_s"],
            latency_p95_s=lat_s["p95_s"],
            latency_frames=int(lat_s["frames"]),
            budget_s=float(self.budget_s if self.budget_s is not None else float("nan")),
            chunk_frames=int(self.cfg.chunk_frames),
            features=dict(self.features),
            barge_in=self.barge.summary() if self.barge is not None else None,
            budget=self.adapt.summary(),
            gen_ms_median=float(np.median(gen) * 1e3),
            gen_ms_p95=float(np.percentile(gen, 95) * 1e3),
            cognitive_cycles=len(self._cycles),
            cognitive_failures=sum(1 for c in self._cycles if c.failure),
            plans_triggered=triggered,
            # the fast clock never offers cycles ending after the last boundary; the wall clock
            # leaves the newest one unread in the slot
            plans_after_end=triggered - routed["plans_taken"] - routed["plans_dropped"],
            dialogue_delivered=len(verbal),
            chunk_log=[asdict(c) for c in chunks],
            cycle_log=[
                {
                    "k": c.k,
                    "t_start": c.t_start,
                    "t_end": c.t_end,
                    "triggered": c.triggered,
                    "max_score": c.max_score,
                    "failure": c.failure,
                    "intent": c.plan.motion_intent,
                }
                for c in self._cycles
            ],
            verbal=verbal,
            **routed,
        )


class WallClock:
    """The wall-clock run of a :class:`DualSystemRuntime`: four tasks on one event loop.

    * :meth:`feeder` releases audio blocks at their real time and queues whole chunks
      (never waits on the generator, so a barge-in is seen within one block);
    * :meth:`behavioral` takes each chunk, applies the newest plan and generates it in a
      worker thread, then hands it to the schedule's queue (or refuses it as stale);
    * :meth:`playback` publishes one frame every 1/30 s from the schedule;
    * :meth:`cognitive` runs cycles on what has been observed so far.

    The state they share is the runtime's parts (chunker, schedule, router) and two events.
    """

    def __init__(self, rt: DualSystemRuntime) -> None:
        self.rt = rt
        self.ready_q: asyncio.Queue[tuple[int, float, int, Chunk] | None] = asyncio.Queue()
        self.done = asyncio.Event()  # every chunk generated
        self.first_ready = asyncio.Event()  # chunk 0 generated: the schedule has its start
        self.t_origin = 0.0

    def now(self) -> float:
        return time.perf_counter() - self.t_origin

    async def sleep_until(self, t: float) -> None:
        d = t - self.now()
        if d > 0:
            await asyncio.sleep(d)

    async def run(self) -> RuntimeReport:
        rt = self.rt
        loop = asyncio.get_running_loop()
        await loop.run_in_executor(None, rt.warmup)
        self.t_origin = rt.clock_origin = time.perf_counter()
        for cb in rt.on_clock_start:
            cb()
        if rt.barge is not None:
            rt.barge.clock = self.now
        rt.chunker = rt._new_chunker()
        wall0 = time.perf_counter()
        cog = asyncio.create_task(self.cognitive())
        await asyncio.gather(self.feeder(), self.behavioral(), self.playback())
        cog.cancel()
        try:
            await cog
        except asyncio.CancelledError:
            pass
        if rt.router.verbal_tasks:
            await asyncio.gather(*rt.router.verbal_tasks, return_exceptions=True)
        return rt._report(time.perf_counter() - wall0)

    def _mute(self, agent: np.ndarray, user: np.ndarray) -> np.ndarray:
        assert self.rt.barge is not None
        return self.rt.barge.step(agent, user, self.now())

    async def feeder(self) -> None:
        """Audio blocks in as they arrive; whole chunks out to the behavioral task."""
        rt, loop, barge = self.rt, asyncio.get_running_loop(), self.rt.barge
        ch = rt.chunker
        seen_seq, k = 0, 0
        for i in range(ch.n_feeds + 1):
            if rt._stop:
                break
            if i < ch.n_feeds:
                await self.sleep_until((i + 1) * ch.feed_s)  # this feed step's audio has arrived
                rt.stamps.audio(i, self.now())
                chunks = await loop.run_in_executor(
                    None, ch.feed, i, self._mute if barge is not None else None
                )
                rt._fed_s = ch.arrival_s(i)
                if barge is not None and barge.sequence != seen_seq:
                    # a barge-in (or an interrupt request) since the last block: every
                    # queued chunk was made while the agent still spoke, drop them
                    # (playback holds the last frame until the first listening chunk)
                    seen_seq = barge.sequence
                    barge.events[-1].stale_chunks_dropped += rt.schedule.discard_queued()
            else:
                chunks = ch.flush()
            for chunk in chunks:
                await self.ready_q.put((k, self.now(), barge.sequence if barge is not None else 0, chunk))
                k += 1
        await self.ready_q.put(None)

    async def behavioral(self) -> None:
        """Each chunk: the newest plan, then the generator off the event loop, then the schedule."""
        rt, loop, barge = self.rt, asyncio.get_running_loop(), self.rt.barge
        while (item := await self.ready_q.get()) is not None:
            k, ready, seq, chunk = item
            if k > 0 and barge is not None and seq < barge.sequence:
                # its audio was complete before the newest barge-in: stale, refused before it is
                # generated (generating it only to refuse it delays the listening chunks by as
                # much, and behind a backlog every chunk would be made stale in turn)
                barge.events[-1].stale_chunks_dropped += 1
                continue
            rt.router.apply(self.now())
            start = self.now()
            d_k = rt.schedule.deadline_of(k) if rt.cfg.hurry else None
            g = await loop.run_in_executor(
                None, rt._generate, chunk, None if d_k is None else self.t_origin + d_k
            )
            end = self.now()
            rt.schedule.chunk_done(k, ready, start, end, g.gen_s, g.intention, g.cpu_s, g.solver_steps)
            if k == 0:
                self.first_ready.set()
            if barge is not None and seq < barge.sequence:
                # its audio was complete before the newest barge-in: stale, never played
                barge.events[-1].stale_chunks_dropped += 1
                log.info(
                    "chunk %d (sequence %d) refused: generated before barge-in #%d", k, seq, barge.sequence
                )
                continue
            if barge is not None and barge.events and seq == barge.sequence:
                barge.listening(k, end)
            rt.schedule.add(k, g.motion)
        self.done.set()

    async def playback(self) -> None:
        """One frame every 1/30 s from the first chunk's playback time on."""
        rt = self.rt
        started = asyncio.create_task(self.first_ready.wait())
        ended = asyncio.create_task(self.done.wait())
        await asyncio.wait({started, ended}, return_when=asyncio.FIRST_COMPLETED)
        ended.cancel()
        if not self.first_ready.is_set():  # stopped before the first chunk: nothing to play
            started.cancel()
            return
        for f in range(rt.n_chunks * rt.cfg.chunk_frames):
            await self.sleep_until(rt.schedule.frame_time(f))
            if rt._stop and not rt.schedule.queued and self.done.is_set():
                break
            frame, fresh = rt.schedule.frame(f)
            if frame is not None:
                t_pub = self.now()
                if fresh:
                    rt.shown_frame = f
                rt._publish(t_pub, frame)
                if fresh:
                    rt.stamps.played(f, t_pub)

    async def cognitive(self) -> None:
        """Cycles on everything observed so far, at least ``min_cycle_s`` apart, until the end."""
        rt = self.rt
        if rt.cognitive is None:
            return
        turns, frames = rt.session.cognitive_inputs()
        while not self.done.is_set():
            t0 = self.now()
            try:
                rec = await rt.cognitive.cycle(
                    t0, [t for t in turns if t.t <= t0], [f for f in frames if f.t <= t0]
                )
            except Exception as exc:  # a broken cycle must not end the runtime
                log.warning("cognitive cycle failed outside the system's own handling: %s", exc)
                rec = None
            if rec is not None:
                rt._cycles.append(rec)
                rt.router.offer(rec)
            if self.done.is_set():
                break
            # wait for whichever comes first: the minimum cycle spacing or the end
            try:
                await asyncio.wait_for(
                    self.done.wait(), timeout=max(0.0, t0 + rt.cfg.min_cycle_s - self.now())
                )
            except TimeoutError:
                pass
