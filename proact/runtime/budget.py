"""The generation budget as a playout delay that grows when chunks come near it.

A budget measured in warm-up times the generator alone; in the live loop it shares the CPU
with the feature extractors, the 30 fps publisher, the simulator and whatever else the
machine runs, and a chunk can take much longer than any warm-up probe (a 433 ms chunk
against 196-256 ms probes in a 10-minute run on the 2-core test machine).
:class:`AdaptiveBudget` keeps the budget at ``margin`` (the runtime's 1.2) x the slowest of
the last ``window`` chunks: when a chunk's time says the budget is too small, the playout delay grows
by the difference, at once, the way a jitter buffer grows. Playback then holds its current
frame for that long (counted in ``hold_frames``), and every later chunk has that much more
time. It never shrinks (that would skip frames) and never exceeds ``cap_s`` (one chunk: the
paper's real-time criterion). A chunk that has already missed its frames is still late; the
raise only protects the chunks after it.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

from proact.core.constants import FPS
from proact.errors import ConfigError

#: a smaller shortfall is left alone (rounding, not a slower machine)
MIN_RAISE_S = 1e-3


@dataclass
class BudgetRaise:
    chunk: int  # the chunk whose generation time raised the budget
    gen_s: float
    budget_before_s: float
    budget_after_s: float


@dataclass
class AdaptiveBudget:
    budget_s: float  # the current budget; starts at the measured one
    cap_s: float
    margin: float  # the budget is margin x the slowest recent chunk
    window: int = 20
    enabled: bool = True
    offset_s: float = 0.0  # delay added to the schedule so far
    raises: list[BudgetRaise] = field(default_factory=list)
    _recent: deque = field(default_factory=deque, repr=False)

    def __post_init__(self) -> None:
        if self.window < 1 or self.margin < 1 or self.cap_s <= 0:
            raise ConfigError("runtime budget adaptation: window >= 1, margin >= 1 and a cap > 0 are needed")
        self.initial_s = self.budget_s
        self._recent = deque(maxlen=self.window)

    def observe(self, chunk: int, gen_s: float) -> float:
        """Record chunk ``chunk``'s generation time -> the delay added to the schedule now (s)."""
        self._recent.append(float(gen_s))
        if not self.enabled:
            return 0.0
        need = min(self.cap_s, self.margin * max(self._recent))
        if need <= self.budget_s + MIN_RAISE_S:
            return 0.0
        added = need - self.budget_s
        self.raises.append(BudgetRaise(chunk, float(gen_s), self.budget_s, need))
        self.budget_s, self.offset_s = need, self.offset_s + added
        return added

    @property
    def hold_frames(self) -> int:
        """Frames of playback held in place while the delay grew (30 fps)."""
        return int(round(self.offset_s * FPS))

    def summary(self) -> dict:
        return {"budget_initial_s": self.initial_s, "budget_final_s": self.budget_s, "budget_raises": len(self.raises),
                "budget_hold_frames": self.hold_frames, "adaptive": self.enabled,
                "raises": [vars(r) for r in self.raises]}
