"""A solver deadline: an Euler integration that finishes on time by taking its last step early.

Flow matching's velocity at flow time ``t`` carries the model's one-shot estimate of the
clean motion, ``x1_hat = x_t + (1 - t) v(x_t, t)`` (the Euler step of size ``1 - t``). A
chunk whose ``N`` steps would run past its playback deadline can stop integrating at
step ``k`` and take that jump instead: the motion is the model's estimate from ``t_k``
rather than from ``t_N``, and it arrives in time, where a late chunk would drop frames
and hold the robot still.

:class:`StepDeadline` takes the jump as late as it can: with ``s`` the longest of the
last :data:`RECENT` step durations and ``g`` the guard, step ``k`` is the jump when
``now + 2 s > deadline - g`` -- after a regular step ``k`` there would be no time left for
the jump. So a chunk runs every step that fits and loses only the ones that do not, and a
chunk on time runs all ``N``. Step 0 never jumps (``x1_hat`` from pure noise is the data
mean); its duration, which includes building the chunk's prefix cache and time table, is
used only until a regular step has been timed. The decision reads a host clock, so it only
applies where the loop runs step by step on the host (not inside a captured CUDA graph or
a compiled chunk).
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field

#: step durations the estimate looks back over (a stall of one step counts for a few)
RECENT = 3


@dataclass
class StepDeadline:
    """When an ``N``-step integration must take its last step (see the module docstring).

    Args:
        deadline: ``time.perf_counter()`` value by which the integration must be done.
        guard_s: time kept for what follows the solver (denormalising, queueing, the
            hand-off from the generator thread to the event loop).
    """

    deadline: float
    guard_s: float = 0.01
    jumped_at: int | None = None  # the step that jumped to t = 1 (None: every step was taken)
    _prev: float | None = None  # when the previous step started
    _first_s: float | None = None  # step 0's duration
    _recent: deque[float] = field(default_factory=lambda: deque(maxlen=RECENT))

    def last_step(self, k: int, steps: int) -> bool:
        """Whether step ``k`` (0-based, of ``steps``) must be the jump to ``t = 1``; a yes is
        recorded in ``jumped_at``. Called once per step, in order."""
        now = time.perf_counter()
        if self._prev is not None:
            if k == 1:
                self._first_s = now - self._prev
            else:
                self._recent.append(now - self._prev)
        self._prev = now
        if k == 0 or k >= steps - 1:
            return False
        s = max(self._recent) if self._recent else self._first_s
        assert s is not None
        if now + 2.0 * s > self.deadline - self.guard_s:
            self.jumped_at = k
            return True
        return False

    def steps_taken(self, steps: int) -> int:
        """Solver steps the integration ran (the jump counts as one)."""
        return steps if self.jumped_at is None else self.jumped_at + 1


@dataclass
class FixedJump:
    """Always jump at step ``at`` (the cost of a hurried chunk, measured offline:
    ``experiments/live/hurry_cost.py``); same interface as :class:`StepDeadline`."""

    at: int
    jumped_at: int | None = None

    def last_step(self, k: int, steps: int) -> bool:
        if 0 < k == self.at < steps - 1:
            self.jumped_at = k
            return True
        return False

    def steps_taken(self, steps: int) -> int:
        return steps if self.jumped_at is None else self.jumped_at + 1
