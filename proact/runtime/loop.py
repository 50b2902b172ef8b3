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
import time
from collections import deque
from dataclasses import asdict
from typing import Any

import numpy as np

from proact.audio.layout import feature_config
from proact.audio.streaming import StreamingFeatureExtractor
from proact.core.constants import FPS
from proact.core.export import check_features
from proact.errors import ConfigError
from proact.runtime.budget import AdaptiveBudget
from proact.runtime.interrupt import BargeIn
from proact.runtime.latency import LatencyStamps
from proact.runtime.types import ChunkGenerator, ChunkRecord, RuntimeConfig, RuntimeReport

log = logging.getLogger(__name__)

#: the caption a ControlNet generator is warmed up with (any caption runs the same kernels)
WARMUP_INTENTION = "wave hello"


class LatestSlot:
    """Holds only the newest value; a reader takes it at most once."""

    def __init__(self) -> None:
        self._value: Any = None
        self._fresh = False
        self.writes = 0

    def put(self, value: Any) -> Any:
        """Store ``value``; returns the fresh value it displaced unread (``None`` if none)."""
        displaced = self._value if self._fresh else None
        self._value, self._fresh = value, True
        self.writes += 1
        return displaced

    @property
    def fresh(self) -> Any:
        """The unread value (``None`` when it was taken)."""
        return self._value if self._fresh else None

    def take(self) -> Any:
        if not self._fresh:
            return None
        self._fresh = False
        return self._value


class DualSystemRuntime:
    """Joins a generator, an optional cognitive system, sinks and an optional robot.

    Args:
        generator: a :class:`ChunkGenerator` (``StreamingGenerator``).
        session: a :class:`~proact.runtime.session.RecordedSession`.
        cognitive: a ``CognitiveSystem`` or ``None`` (behavioral only).
        motion_sinks: receive every published frame.
        verbal_sink: receives dialogue prefills (``await sink.say(t, text, interrupt)``).
        robot: optional object with ``submit_locomotion(cmd_dict, t)`` executing the command
            at session time ``t`` (the simulated G1's :class:`~proact.runtime.check.SimSink`).
    """

    def __init__(self, generator: ChunkGenerator, session: Any, cognitive: Any = None,
                 motion_sinks: list | None = None, verbal_sink: Any = None, robot: Any = None,
                 cfg: RuntimeConfig | None = None) -> None:
        self.gen, self.session, self.cognitive = generator, session, cognitive
        self.sinks = list(motion_sinks or [])
        self.verbal, self.robot = verbal_sink, robot
        self.cfg = cfg or RuntimeConfig()
        self.features = feature_config(self.cfg.tempogram)
        # a generator trained on other features would run, and produce motion for audio it
        # never saw: refuse it before the clock starts
        check_features(getattr(generator, "features", None), self.features, getattr(generator, "checkpoint", None))
        self.slot = LatestSlot()
        self.chunk_s = self.cfg.chunk_frames / FPS
        new = getattr(generator, "new", None)
        if isinstance(new, int) and new != self.cfg.chunk_frames:
            raise ConfigError(f"runtime.chunk_frames={self.cfg.chunk_frames} but the generator emits {new} frames "
                              "per chunk (window - overlap); build it with window = overlap + chunk_frames")
        self.budget_s = self.cfg.budget_s
        # fixed until warmup() knows the budget (and, when it measured it, lets it adapt)
        self.adapt = AdaptiveBudget(float(self.budget_s or self.chunk_s), cap_s=self.chunk_s,
                                    margin=self.cfg.budget_adapt_margin, enabled=False)
        self.stamps = LatencyStamps(self.cfg.feed_frames)
        self.barge = None
        if self.cfg.barge_in:
            ends = [t.t for t in getattr(session, "transcript", []) if t.speaker == "agent"]
            self.barge = BargeIn(session.sr, self.cfg.vad, verbal_sink, generator, agent_turn_ends=ends)
        dur = session.duration if self.cfg.max_seconds is None else min(session.duration, self.cfg.max_seconds)
        self.n_chunks = int(dur // self.chunk_s)
        if self.n_chunks < 1:
            # nothing would be generated, simulated or timed: every figure would be vacuous
            where = getattr(session, "path", None) or "the session"
            raise ConfigError(f"{where}: {dur:g} s of audio is shorter than one chunk "
                              f"({self.cfg.chunk_frames} frames = {self.chunk_s:g} s); nothing to run")
        self.feed_s = self.cfg.feed_frames / FPS
        self.n_feeds = int(np.ceil(self.n_chunks * self.chunk_s / self.feed_s - 1e-9))
        self._cycles: list[Any] = []
        self._plans = {"gesture": 0, "dialogue": 0, "locomotion": 0}
        self._loco_rejected = 0
        self._intent_left = 0
        self._dropped: list[int] = []  # cycle indices of triggered plans replaced unread
        self._taken = 0
        self._pending_intent: str | None = None  # injected, not yet generated under
        self._gestures_executed = 0
        self._verbal_tasks: list[asyncio.Task] = []
        self._busy_s = 0.0  # compute time of the 30 fps path: features, generator, sinks
        self.channels = tuple(self.cfg.channels)
        if "gesture" in self.channels and not getattr(generator, "has_controlnet", True):
            # an audio-only backbone cannot take intentions: plans still route dialogue and
            # locomotion, gesture intents are counted as skipped
            self.channels = tuple(c for c in self.channels if c != "gesture")
            log.info("the generator has no ControlNet: gesture intentions are not applied")
        self._skipped_gestures = 0
        self._stop = False  # request_stop(): end the wall-clock run early, with its report

    def request_stop(self) -> None:
        """End a wall-clock run at the next audio block (a service shutting down): the loops
        finish what they hold and the report covers the time run."""
        self._stop = True

    # ------------------------------------------------------------------ shared pieces
    def _extractors(self) -> tuple[Any, Any]:
        return (StreamingFeatureExtractor(self.session.sr, tempogram=self.cfg.tempogram),
                StreamingFeatureExtractor(self.session.sr, tempogram=self.cfg.tempogram))

    def _offer(self, rec: Any) -> None:
        """Hand a cycle's record to the behavioral loop; a triggered plan it replaces unread
        is counted as dropped (the slot keeps only the newest)."""
        displaced = self.slot.put(rec)
        if displaced is not None and displaced.triggered:
            self._dropped.append(displaced.index)
            log.warning("plan of cycle %d dropped: replaced by cycle %d before a chunk boundary took it",
                        displaced.index, rec.index)

    def _apply_plan(self, t: float) -> None:
        """Take the newest plan (if any) and route its channels; called at chunk boundaries."""
        rec = self.slot.take()
        new_intent = False
        if rec is not None and rec.triggered:
            self._taken += 1
            plan = rec.plan
            intent = (plan.get("motion_intent") or "").strip()
            if intent and "gesture" not in self.channels:
                self._skipped_gestures += 1
                intent = ""
            if intent:
                self.gen.set_intention(intent)
                self._intent_left = self.cfg.intention_chunks
                self._plans["gesture"] += 1
                self._pending_intent, new_intent = intent, True
            prefill = (plan.get("dialogue_prefill") or "").strip() if "dialogue" in self.channels else ""
            if prefill and self.verbal is not None:
                self._plans["dialogue"] += 1
                coro = self.verbal.say(t, prefill, bool(plan.get("should_interrupt")))
                try:
                    self._verbal_tasks.append(asyncio.get_running_loop().create_task(coro))
                except RuntimeError:  # no running loop (fast clock outside asyncio)
                    asyncio.run(coro)
            for cmd in (plan.get("locomotion") or []) if "locomotion" in self.channels else []:
                if cmd.get("action") in (None, "", "idle") or self.robot is None or not self.cfg.apply_locomotion:
                    continue
                try:
                    self.robot.submit_locomotion(cmd, t)
                    self._plans["locomotion"] += 1
                except Exception as exc:  # busy or out of range: counted, never fatal
                    self._loco_rejected += 1
                    log.info("t=%.1fs locomotion %s rejected: %s", t, cmd, exc)
        # an intent lasts intention_chunks chunks, whether or not other plans arrive meanwhile
        if not new_intent and self._intent_left > 0:
            self._intent_left -= 1
            if self._intent_left == 0:
                self.gen.set_intention(None)

    def _generated_under(self, intention: str | None) -> None:
        """Count an injected intent as executed once a chunk is generated under it."""
        if self._pending_intent is not None and intention == self._pending_intent:
            self._gestures_executed += 1
            self._pending_intent = None

    def _feed_audio(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Samples of feed step ``i`` (boundaries rounded once, so no sample is lost)."""
        sr, end = self.session.sr, int(round(self.n_chunks * self.chunk_s * self.session.sr))
        a = min(end, int(round(i * self.feed_s * sr)))
        b = min(end, int(round((i + 1) * self.feed_s * sr)))
        return self.session.audio[0, a:b], self.session.audio[1, a:b]

    def _publish(self, t: float, frame: np.ndarray) -> None:
        t0 = time.perf_counter()
        for s in self.sinks:
            s.push(t, frame)
        self._busy_s += time.perf_counter() - t0

    # ------------------------------------------------------------------ fast clock
    async def _precompute_cycles(self) -> None:
        if self.cognitive is None:
            return
        turns, frames = self.session.cognitive_inputs()
        dur = self.n_chunks * self.chunk_s
        async for rec in self.cognitive.run_timeline(turns, frames, dur, clock="virtual"):
            self._cycles.append(rec)

    def warmup(self) -> None:
        """Pay one-time costs (numba JIT of the feature code, first torch calls) before the
        clock starts, so late chunks and the real-time factor measure the steady state."""
        ext, _ = self._extractors()
        ext.push(np.zeros(self.session.sr, np.float32))
        ext.flush()
        z = np.zeros((self.cfg.chunk_frames, 181), np.float32)
        if hasattr(self.gen, "reset"):
            # every chunk variant once before the clock: the first chunk (no cached prefix) and
            # a later one, with an intention too when there is a ControlNet (a compiled
            # generator compiles each variant on its first call, tens of seconds on a CPU)
            for intention in ([None, WARMUP_INTENTION] if getattr(self.gen, "has_controlnet", False) else [None]):
                self.gen.set_intention(intention)
                self.gen.step(z, z)
                self.gen.step(z, z)
            self.gen.set_intention(None)
            self.gen.reset()
        if self.budget_s is None:
            self.budget_s = self.measure_budget(z)
        self.adapt = AdaptiveBudget(float(self.budget_s), cap_s=self.chunk_s, margin=self.cfg.budget_adapt_margin,
                                    window=self.cfg.budget_window,
                                    enabled=self.cfg.budget_adapt and self.cfg.budget_s is None)
        # a full pass of the garbage collector walks every object the process holds (torch,
        # MuJoCo, numba: millions), a pause that lands on whichever chunk is running; what
        # exists now lives for the whole session, so it leaves the collector's view until the
        # run ends (run() unfreezes)
        gc.collect()
        gc.freeze()

    def _playback_start(self, first_ready: float, first_end: float) -> float:
        """When frame 0 plays: ``budget_s`` after the first chunk's audio was ready, or when
        the first chunk is done if that is later and the budget was measured (the measurement
        leaves the first chunk out, see :meth:`measure_budget`). A budget given by hand is the
        schedule as given: a first chunk slower than it is late."""
        start = first_ready + float(self.budget_s or 0.0)
        return max(start, first_end) if self.cfg.budget_s is None else start

    def measure_budget(self, z: np.ndarray) -> float:
        """The generation budget from ``budget_probe`` timed generator calls on ``z`` (chunk
        of zero features) after a first, untimed-for-the-budget one: ``budget_margin`` x the
        slowest (the second slowest from 4 probes on), at least ``budget_floor_s``, never more
        than one chunk.

        The first chunk of a stream has no cached prefix, so it runs the whole window (about
        1.3 x a later chunk): it is left out of the budget, and playback starts when it is
        ready if that is after its budgeted time (:meth:`_playback_start`; nothing plays
        before it, so nothing is late).
        """
        times = []
        for _ in range(self.cfg.budget_probe + 1):
            t0 = time.perf_counter()
            self.gen.step(z, z)
            times.append(time.perf_counter() - t0)
        if hasattr(self.gen, "reset"):
            self.gen.reset()
        first, times = times[0], times[1:]
        # one stalled probe (another process, a page fault) must not set the whole session's
        # latency: from 4 probes on the slowest is left out, and the adaptation raises the
        # budget if the live loop really is that slow
        slowest = sorted(times)[-2] if len(times) >= 4 else max(times)
        budget = min(self.chunk_s, max(self.cfg.budget_floor_s, self.cfg.budget_margin * slowest))
        log.info("generation budget %.3f s (%.2f x the slowest kept of %d warm-up chunks: %s ms; the first, "
                 "without a prefix: %.0f ms)", budget, self.cfg.budget_margin, len(times),
                 ", ".join(f"{t * 1e3:.0f}" for t in times), first * 1e3)
        return budget

    def _run_fast(self) -> RuntimeReport:
        self.warmup()
        wall0 = time.perf_counter()
        asyncio.run(self._precompute_cycles())
        ext_a, ext_u = self._extractors()
        lat = ext_a.latency_frames
        n = self.cfg.chunk_frames
        pend_a = np.zeros((0, 181), np.float32)
        pend_u = np.zeros((0, 181), np.float32)
        chunks: list[ChunkRecord] = []
        cycle_i = 0
        prev_end = play0 = 0.0
        hold: np.ndarray | None = None
        published = dropped_total = 0
        session_s = self.n_chunks * self.chunk_s
        for fed in range(1, self.n_feeds + 2):
            if fed <= self.n_feeds:
                ya, yu = self._feed_audio(fed - 1)
                self.stamps.audio(fed - 1, min(fed * self.feed_s, session_s))
                t_feat = time.perf_counter()
                fa, fu = ext_a.push(ya), ext_u.push(yu)
                self._busy_s += time.perf_counter() - t_feat
            else:  # end of the session: the extractors release their look-ahead frames
                fa, fu = ext_a.flush(), ext_u.flush()
            pend_a, pend_u = np.concatenate([pend_a, fa]), np.concatenate([pend_u, fu])
            # session time at which these features are final: the audio fed so far
            audio_ready = min(fed * self.feed_s, session_s)
            while len(pend_a) >= n and len(pend_u) >= n and len(chunks) < self.n_chunks:
                k = len(chunks)
                ca, cu = pend_a[:n], pend_u[:n]
                pend_a, pend_u = pend_a[n:], pend_u[n:]
                while cycle_i < len(self._cycles) and self._cycles[cycle_i].t_end <= audio_ready:
                    self._offer(self._cycles[cycle_i])
                    cycle_i += 1
                self._apply_plan(audio_ready)
                intention = getattr(self.gen, "intention", None)
                self._generated_under(intention)
                t0 = time.perf_counter()
                motion = np.asarray(self.gen.step(ca, cu))
                gen_s = time.perf_counter() - t0
                self._busy_s += gen_s
                start = max(audio_ready, prev_end)  # one generator: chunks run back to back
                end = prev_end = start + gen_s
                if k == 0:
                    play0 = self._playback_start(audio_ready, end)
                deadline = play0 + k * self.chunk_s + self.adapt.offset_s
                self.adapt.observe(k, gen_s)  # a raise gives the later chunks more time
                drop = int(np.clip(np.ceil((end - deadline) * FPS), 0, n))
                for f in range(n):
                    if f >= drop:
                        hold = motion[f]
                        self.stamps.played(k * n + f, deadline + f / FPS)
                    if hold is not None:  # before the very first frame there is nothing to hold
                        self._publish(deadline + f / FPS, hold)
                        published += 1
                dropped_total += drop
                chunks.append(ChunkRecord(k, audio_ready, start, end, gen_s, deadline, end > deadline, drop, intention))
        wall = time.perf_counter() - wall0
        return self._report(chunks, published, dropped_total, wall, lat)

    # ------------------------------------------------------------------ wall clock
    async def _run_wall(self) -> RuntimeReport:
        loop = asyncio.get_running_loop()
        await loop.run_in_executor(None, self.warmup)
        t_origin = time.perf_counter()

        def now() -> float:
            return time.perf_counter() - t_origin

        if self.barge is not None:
            self.barge.clock = now

        async def sleep_until(t: float) -> None:
            d = t - now()
            if d > 0:
                await asyncio.sleep(d)

        ext_a, ext_u = self._extractors()
        lat = ext_a.latency_frames
        n = self.cfg.chunk_frames
        queue: deque[tuple[int, np.ndarray]] = deque()
        chunks: list[ChunkRecord] = []
        done = asyncio.Event()
        first_ready = asyncio.Event()
        play0_box: list[float] = []

        barge = self.barge
        # (k, sequence, motion): chunk k made under interruption sequence ``sequence``
        ready_q: asyncio.Queue = asyncio.Queue()

        def features(i: int) -> tuple[np.ndarray, np.ndarray]:
            ya, yu = self._feed_audio(i)
            t0 = time.perf_counter()
            if barge is not None:
                ya = barge.step(ya, yu, now())
            out = ext_a.push(ya), ext_u.push(yu)
            self._busy_s += time.perf_counter() - t0
            return out

        async def feeder() -> None:
            """Audio blocks in as they arrive (never waits on the generator, so a barge-in is
            seen within one block even while a chunk is being generated)."""
            pend_a = np.zeros((0, 181), np.float32)
            pend_u = np.zeros((0, 181), np.float32)
            k = 0
            seen_seq = 0
            for i in range(self.n_feeds + 1):
                if self._stop:
                    break
                if i < self.n_feeds:
                    await sleep_until((i + 1) * self.feed_s)  # this feed step's audio has arrived
                    self.stamps.audio(i, now())
                    fa, fu = await loop.run_in_executor(None, features, i)
                    if barge is not None and barge.sequence != seen_seq:
                        # a barge-in (or an interrupt request) since the last block: every
                        # queued chunk was made while the agent still spoke, drop them
                        # (playback holds the last frame until the first listening chunk)
                        seen_seq = barge.sequence
                        barge.events[-1].stale_chunks_dropped += len(queue)
                        queue.clear()
                else:
                    fa, fu = ext_a.flush(), ext_u.flush()
                pend_a, pend_u = np.concatenate([pend_a, fa]), np.concatenate([pend_u, fu])
                while len(pend_a) >= n and len(pend_u) >= n and k < self.n_chunks:
                    seq = barge.sequence if barge is not None else 0
                    await ready_q.put((k, now(), seq, pend_a[:n], pend_u[:n]))
                    pend_a, pend_u = pend_a[n:], pend_u[n:]
                    k += 1
            await ready_q.put(None)

        async def behavioral() -> None:
            while True:
                item = await ready_q.get()
                if item is None:
                    break
                k, ready, seq, ca, cu = item
                self._apply_plan(now())
                intention = getattr(self.gen, "intention", None)
                self._generated_under(intention)
                t0 = time.perf_counter()
                start = now()
                motion = await loop.run_in_executor(None, self.gen.step, ca, cu)
                gen_s = time.perf_counter() - t0
                self._busy_s += gen_s
                end = now()
                if k == 0:
                    play0_box.append(self._playback_start(ready, end))
                    first_ready.set()
                deadline = play0_box[0] + k * self.chunk_s + self.adapt.offset_s
                self.adapt.observe(k, gen_s)  # a raise delays playback from now on
                chunks.append(ChunkRecord(k, ready, start, end, gen_s, deadline, end > deadline, 0, intention))
                if barge is not None and seq < barge.sequence:
                    # its audio was complete before the newest barge-in: stale, never played
                    barge.events[-1].stale_chunks_dropped += 1
                    log.info("chunk %d (sequence %d) refused: generated before barge-in #%d", k, seq, barge.sequence)
                    continue
                if barge is not None and barge.events and seq == barge.sequence:
                    barge.listening(k, end)
                queue.append((k, np.asarray(motion)))
            done.set()

        stats = {"published": 0, "dropped": 0}
        chunks_dropped: dict[int, int] = {}

        async def playback() -> None:
            started = asyncio.create_task(first_ready.wait())
            ended = asyncio.create_task(done.wait())
            await asyncio.wait({started, ended}, return_when=asyncio.FIRST_COMPLETED)
            ended.cancel()
            if not first_ready.is_set():  # stopped before the first chunk: nothing to play
                started.cancel()
                return
            hold = None
            for f in range(self.n_chunks * n):
                await sleep_until(play0_box[0] + f / FPS + self.adapt.offset_s)
                if self._stop and not queue and done.is_set():
                    break
                k, off = divmod(f, n)
                while queue and queue[0][0] < k:
                    queue.popleft()
                fresh = bool(queue) and queue[0][0] == k
                if fresh:
                    hold = queue[0][1][off]
                else:  # the chunk is not ready at its playback time: hold the last frame
                    stats["dropped"] += 1
                    chunks_dropped[k] = chunks_dropped.get(k, 0) + 1
                if hold is not None:
                    t_pub = now()
                    self._publish(t_pub, hold)
                    stats["published"] += 1
                    if fresh:
                        self.stamps.played(f, t_pub)

        async def cognitive() -> None:
            if self.cognitive is None:
                return
            turns, frames = self.session.cognitive_inputs()
            while not done.is_set():
                t0 = now()
                seen_t = [t for t in turns if t.t <= t0]
                seen_f = [f for f in frames if f.t <= t0]
                try:
                    rec = await self.cognitive.cycle(t0, seen_t, seen_f)
                except Exception as exc:  # a broken cycle must not end the runtime
                    log.warning("cognitive cycle failed outside the system's own handling: %s", exc)
                    rec = None
                if rec is not None:
                    self._cycles.append(rec)
                    self._offer(rec)
                if done.is_set():
                    break
                # wait for whichever comes first: the minimum cycle spacing or the end
                wait = max(0.0, t0 + self.cfg.min_cycle_s - now())
                try:
                    await asyncio.wait_for(done.wait(), timeout=wait)
                except TimeoutError:
                    pass

        wall0 = time.perf_counter()
        cog = asyncio.create_task(cognitive())
        await asyncio.gather(feeder(), behavioral(), playback())
        cog.cancel()
        try:
            await cog
        except asyncio.CancelledError:
            pass
        if self._verbal_tasks:
            await asyncio.gather(*self._verbal_tasks, return_exceptions=True)
        for k, d in chunks_dropped.items():
            if k < len(chunks):
                chunks[k].dropped_frames = d
        wall = time.perf_counter() - wall0
        return self._report(chunks, stats["published"], stats["dropped"], wall, lat)

    # ------------------------------------------------------------------ entry points
    def _set_threads(self) -> None:
        import sys

        if self.cfg.torch_threads and "torch" in sys.modules:
            sys.modules["torch"].set_num_threads(int(self.cfg.torch_threads))

    def run(self) -> RuntimeReport:
        """Run to the end of the session and return the report (closes the sinks)."""
        self._set_threads()
        try:
            if self.cfg.clock == "fast":
                return self._run_fast()
            return asyncio.run(self._run_wall())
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
            return await self._run_wall()
        finally:
            gc.unfreeze()
            for s in self.sinks:
                s.close()

    def _report(self, chunks: list[ChunkRecord], published: int, dropped: int, wall: float, lat: int) -> RuntimeReport:
        gen = np.array([c.gen_s for c in chunks]) if chunks else np.zeros(1)
        session_s = self.n_chunks * self.chunk_s
        verbal = [asdict(e) for e in getattr(self.verbal, "events", [])]
        lat_s = self.stamps.summary()
        return RuntimeReport(
            clock=self.cfg.clock, session_s=session_s, wall_s=wall,
            # session time over the compute time of the 30 fps path (features, generator,
            # robot sinks): how many times faster than real time that path runs on this machine
            real_time_factor=session_s / self._busy_s if self._busy_s > 0 else float("inf"),
            busy_s=self._busy_s,
            chunks=len(chunks), late_chunks=sum(c.late for c in chunks), dropped_frames=int(dropped),
            frames_published=int(published), feature_latency_frames=int(lat),
            # chunk 0's first frame belongs to audio time 0 and plays at its deadline
            motion_latency_s=chunks[0].deadline if chunks else float("nan"),
            latency_median_s=lat_s["median_s"], latency_p95_s=lat_s["p95_s"], latency_frames=int(lat_s["frames"]),
            budget_s=float(self.budget_s if self.budget_s is not None else float("nan")),
            chunk_frames=int(self.cfg.chunk_frames), features=dict(self.features),
            barge_in=self.barge.summary() if self.barge is not None else None,
            budget=self.adapt.summary(),
            gen_ms_median=float(np.median(gen) * 1e3), gen_ms_p95=float(np.percentile(gen, 95) * 1e3),
            cognitive_cycles=len(self._cycles), cognitive_failures=sum(1 for c in self._cycles if c.failure),
            plans_applied=dict(self._plans, gesture_skipped=self._skipped_gestures),
            locomotion_rejected=self._loco_rejected,
            plans_triggered=sum(1 for c in self._cycles if c.triggered),
            plans_taken=self._taken, plans_dropped=len(self._dropped),
            # the fast clock never offers cycles ending after the last boundary; the wall clock
            # leaves the newest one unread in the slot
            plans_after_end=sum(1 for c in self._cycles if c.triggered) - self._taken - len(self._dropped),
            gestures_executed=self._gestures_executed, dialogue_delivered=len(verbal),
            chunk_log=[asdict(c) for c in chunks],
            cycle_log=[{"index": c.index, "t_start": c.t_start, "t_end": c.t_end, "triggered": c.triggered,
                        "motivation": c.motivation, "failure": c.failure,
                        "intent": (c.plan or {}).get("motion_intent")} for c in self._cycles],
            verbal=verbal,
        )
