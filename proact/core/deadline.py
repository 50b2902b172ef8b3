"""Deadline accounting: the one count of chunks done after their deadline, kept by the
streaming generator (:class:`proact.motion.streaming.StreamingGenerator`'s ``monitor``) and by
the runtime's playback schedule (:class:`proact.runtime.schedule.PlaybackSchedule`).

Chunk ``k`` takes ``e_k`` seconds of generation. It is *late* when it is done after its
deadline: ``done_k > d_k`` in absolute time where the caller keeps a schedule (the runtime:
``d_k`` is the playback time of the chunk's first frame), else ``e_k > b`` against the budget
``b`` (the generator alone, where every chunk's deadline is ``b`` after its start). The summary
is ``late / chunks`` and the median and maximum of ``e_k``.

It lives in :mod:`proact.core` because :mod:`proact.motion` may not import :mod:`proact.runtime`
(the import contracts in ``pyproject.toml``) and both count with it.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass, field
from typing import Any


@dataclass
class DeadlineMonitor:
    """Counts chunks done after their deadline (the rule in the module docstring).

    Args:
        budget_s: ``b``, the per-chunk budget a chunk without an absolute deadline is held to.
    """

    budget_s: float
    elapsed: list[float] = field(default_factory=list)
    late: int = 0

    def record(self, seconds: float, done: float | None = None, deadline: float | None = None) -> bool:
        """A chunk that took ``seconds``; late when ``done > deadline`` (both given, absolute
        times), else when ``seconds > budget_s``. Returns whether it was late."""
        self.elapsed.append(seconds)
        miss = done > deadline if done is not None and deadline is not None else seconds > self.budget_s
        self.late += int(miss)
        return miss

    @property
    def chunks(self) -> int:
        return len(self.elapsed)

    def summary(self) -> dict[str, Any]:
        e = self.elapsed
        return dict(
            budget_s=self.budget_s,
            chunks=self.chunks,
            late=self.late,
            late_fraction=self.late / self.chunks if self.chunks else 0.0,
            median_s=statistics.median(e) if e else None,
            max_s=max(e) if e else None,
        )
