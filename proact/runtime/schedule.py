"""The playback schedule: when each chunk must be ready, which frames it misses, what is held,
and the generation budget; one schedule for both clocks.

With ``n`` frames per chunk (``chunk_s = n / FPS``), budget ``b`` and the adaptive offset
``o(t)`` (:class:`~proact.runtime.budget.AdaptiveBudget`, the delay added so far):

* playback starts at ``play0 = ready_0 + b`` (chunk 0's audio and features ready plus the
  budget); with a *measured* budget, at ``max(ready_0 + b, end_0)`` when the first chunk
  (which has no cached prefix, about 1.3 x a later one) is done later: nothing plays before
  it. A budget given by hand is the schedule as given;
* chunk ``k``'s first frame plays at its deadline ``d_k = play0 + k * chunk_s + o``, read
  before chunk ``k``'s own generation time raises the budget; it is *late* when its
  generation ends after ``d_k``;
* frame ``f`` plays at ``play0 + f / FPS + o``; a frame whose chunk is not there in time is
  *dropped* and the last frame played is *held* in its place (nothing before the very first
  frame). On the fast clock a late chunk misses ``ceil((end_k - d_k) * FPS)`` frames
  (clipped to ``[0, n]``); on the wall clock a frame is dropped when its chunk is not queued
  at its playback time.

:func:`budget_from_probes` is the measured budget's rule. No asyncio here: the loop
(:mod:`proact.runtime.loop`) drives the schedule with either clock's times.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

import numpy as np

from proact.core.constants import FPS
from proact.core.deadline import DeadlineMonitor
from proact.runtime.budget import AdaptiveBudget
from proact.runtime.types import ChunkRecord


def budget_from_probes(times: Sequence[float], chunk_s: float, margin: float, floor_s: float) -> float:
    """The generation budget from timed warm-up chunks (the prefix-less first one left out).

    ``b = min(chunk_s, max(floor_s, margin * t))`` with ``t`` the slowest probe, or the second
    slowest from 4 probes on: one stalled probe (another process, a page fault) must not set
    the whole session's latency, and the adaptation raises the budget if the live loop really
    is that slow.
    """
    slowest = sorted(times)[-2] if len(times) >= 4 else max(times)
    return min(chunk_s, max(floor_s, margin * slowest))


class PlaybackSchedule:
    """Deadlines, drops, holds and the budget of one session (see the module docstring).

    Args:
        chunk_frames: ``n``, frames per chunk.
        budget: the adaptive budget; its ``initial_s`` is ``b``.
        measured: the budget was measured (playback may wait for a slow first chunk).
    """

    def __init__(self, chunk_frames: int, budget: AdaptiveBudget, measured: bool) -> None:
        self.n, self.chunk_s = int(chunk_frames), chunk_frames / FPS
        self.budget, self.measured = budget, measured
        self.play0: float | None = None
        self.records: list[ChunkRecord] = []
        self.deadlines = DeadlineMonitor(float(budget.initial_s))  # the generator's count, on d_k
        self.published = 0
        self.dropped = 0
        self._queue: deque[tuple[int, np.ndarray]] = deque()
        self._hold: np.ndarray | None = None
        self._dropped_of: dict[int, int] = {}

    # ------------------------------------------------------------------ deadlines
    def start(self, first_ready: float, first_end: float) -> float:
        """``play0`` from chunk 0's ready and end times (the rule in the module docstring)."""
        start = first_ready + float(self.budget.initial_s)
        self.play0 = max(start, first_end) if self.measured else start
        return self.play0

    @property
    def started(self) -> bool:
        return self.play0 is not None

    def chunk_done(
        self,
        k: int,
        ready: float,
        start: float,
        end: float,
        gen_s: float,
        intention: str | None,
        cpu_s: float = float("nan"),
        solver_steps: int | None = None,
    ) -> ChunkRecord:
        """Record chunk ``k`` generated over ``[start, end]`` (``gen_s`` of compute) -> its record."""
        if k == 0:
            self.start(ready, end)
        deadline = self.deadline_of(k)
        assert deadline is not None, "chunk 0 sets the schedule"
        self.budget.observe(k, gen_s)  # a raise gives the later chunks more time
        late = self.deadlines.record(gen_s, done=end, deadline=deadline)
        rec = ChunkRecord(k, ready, start, end, gen_s, deadline, late, 0, intention, cpu_s, solver_steps)
        self.records.append(rec)
        return rec

    def deadline_of(self, k: int) -> float | None:
        """``d_k`` as the schedule stands now (``None`` before chunk 0 set ``play0``)."""
        if self.play0 is None:
            return None
        return self.play0 + k * self.chunk_s + self.budget.offset_s

    def frame_time(self, f: int) -> float:
        """Playback time of frame ``f`` (the offset as it stands now)."""
        assert self.play0 is not None
        return self.play0 + f / FPS + self.budget.offset_s

    def missed_frames(self, rec: ChunkRecord) -> int:
        """Frames of a chunk whose playback time passed before it was done (fast clock)."""
        return int(np.clip(math.ceil((rec.gen_end - rec.deadline) * FPS), 0, self.n))

    @property
    def late_chunks(self) -> int:
        return self.deadlines.late

    # ------------------------------------------------------------------ frames, drops, holds
    def add(self, k: int, motion: np.ndarray) -> None:
        """Queue chunk ``k``'s frames for playback."""
        self._queue.append((k, motion))

    def discard_queued(self) -> int:
        """Drop every queued chunk (stale after a barge-in) -> how many."""
        n = len(self._queue)
        self._queue.clear()
        return n

    @property
    def queued(self) -> int:
        return len(self._queue)

    def queued_chunk(self, k: int) -> np.ndarray | None:
        """Chunk ``k``'s frames while it is queued for playback (None: not, or no longer, queued)."""
        return next((m for j, m in self._queue if j == k), None)

    def frame(self, f: int, in_time: bool = True) -> tuple[np.ndarray | None, bool]:
        """Frame ``f`` at its playback time -> (what plays, fresh). ``in_time``: its chunk
        was done by then (the fast clock's verdict; the wall clock's is the queue itself).
        Not fresh: the frame is dropped and the last one held (``None`` before any frame)."""
        k, off = divmod(f, self.n)
        while self._queue and self._queue[0][0] < k:
            self._queue.popleft()
        fresh = in_time and bool(self._queue) and self._queue[0][0] == k
        if fresh:
            self._hold = self._queue[0][1][off]
        else:
            self.dropped += 1
            self._dropped_of[k] = self._dropped_of.get(k, 0) + 1
        if self._hold is not None:
            self.published += 1
        return self._hold, fresh

    def finish(self) -> list[ChunkRecord]:
        """The records with each chunk's dropped frames filled in."""
        for r in self.records:
            r.dropped_frames = self._dropped_of.get(r.index, 0)
        return self.records
