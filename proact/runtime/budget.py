"""The generation budget as a playout delay that grows when chunks come near it, and
shrinks back, one frame at a time, when they are fast again.

A budget measured in warm-up times the generator alone; in the live loop it shares the CPU
with the feature extractors, the 30 fps publisher, the simulator and whatever else the
machine runs, and a chunk can take much longer than any warm-up probe (a 433 ms chunk
against 196-256 ms probes in a 10-minute run on the 2-core test machine).
:class:`AdaptiveBudget` keeps the budget at ``margin`` (the runtime's 1.2) x the slowest of
the last ``window`` chunks, ``need_k = min(cap_s, margin * max(gen_s[k - window + 1 .. k]))``:

* **raise**: when ``need_k > b + MIN_RAISE_S`` the playout delay grows by ``need_k - b`` at
  once, the way a jitter buffer grows. Playback holds its current frame for that long
  (counted in ``hold_frames``), and every later chunk has that much more time. Never above
  ``cap_s`` (one chunk: the paper's real-time criterion). A chunk that has already missed
  its frames is still late; the raise only protects the chunks after it.
* **decay**: once the window is full of chunks that need less (``need_k < b - MIN_RAISE_S``),
  the delay shrinks by ``min(decay_s, b - max(need_k, floor_s))`` per chunk -- at most
  ``decay_s`` (one frame, 1/30 s) a chunk, never below what the window needs and never
  below ``floor_s``. The runtime's floor is ``budget_floor_s`` when the budget was measured
  (warm-up probes on a loaded machine can put the start at the cap, and a floor at the start
  would keep that latency for the whole session) and the given budget when the user fixed
  one. Playback then releases one frame a frame-time early
  (its time has already come); no frame is skipped. So a burst of load (200 clients
  connecting for 10 s) costs latency for ``window`` chunks plus ``raise / decay_s`` chunks,
  not for the rest of the session.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Any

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
    offset_s: float = 0.0  # delay added to the schedule so far (raises minus decays)
    decay_s: float = 1.0 / FPS  # the most the delay shrinks per chunk (0: never shrinks)
    floor_s: float | None = None  # the decay stops here (None: the starting budget)
    raises: list[BudgetRaise] = field(default_factory=list)
    decays: int = 0  # chunks after which the delay shrank
    released_s: float = 0.0  # delay given back by the decays
    _recent: deque = field(default_factory=deque, repr=False)

    def __post_init__(self) -> None:
        if self.window < 1 or self.margin < 1 or self.cap_s <= 0 or self.decay_s < 0:
            raise ConfigError(
                "runtime budget adaptation: window >= 1, margin >= 1, a cap > 0 and decay_s >= 0 are needed"
            )
        self.initial_s = self.budget_s
        if self.floor_s is None:
            self.floor_s = self.budget_s
        elif not 0 <= self.floor_s <= self.budget_s:
            raise ConfigError(
                f"runtime budget floor {self.floor_s} s must lie in [0, the starting budget "
                f"{self.budget_s} s]"
            )
        self._recent = deque(maxlen=self.window)

    def observe(self, chunk: int, gen_s: float) -> float:
        """Record chunk ``chunk``'s generation time -> the delay added to the schedule now (s)."""
        self._recent.append(float(gen_s))
        if not self.enabled:
            return 0.0
        need = min(self.cap_s, self.margin * max(self._recent))
        if need <= self.budget_s + MIN_RAISE_S:
            return self._decay(need)
        added = need - self.budget_s
        self.raises.append(BudgetRaise(chunk, float(gen_s), self.budget_s, need))
        self.budget_s, self.offset_s = need, self.offset_s + added
        return added

    def _decay(self, need: float) -> float:
        """Shrink the delay by at most ``decay_s`` when a full window needs less -> the change (<= 0)."""
        if self.decay_s <= 0 or len(self._recent) < self.window or need >= self.budget_s - MIN_RAISE_S:
            return 0.0
        step = min(self.decay_s, self.budget_s - max(need, float(self.floor_s or 0.0)))
        if step <= 0:
            return 0.0
        self.budget_s, self.offset_s = self.budget_s - step, self.offset_s - step
        self.decays += 1
        self.released_s += step
        return -step

    @property
    def hold_frames(self) -> int:
        """Frames of playback held in place while the delay grew (30 fps), over every raise."""
        return int(round(sum(r.budget_after_s - r.budget_before_s for r in self.raises) * FPS))

    def summary(self) -> dict:
        return {
            "budget_initial_s": self.initial_s,
            "budget_final_s": self.budget_s,
            "budget_raises": len(self.raises),
            "budget_hold_frames": self.hold_frames,
            "adaptive": self.enabled,
            "budget_decays": self.decays,
            "budget_released_s": self.released_s,
            "raises": [vars(r) for r in self.raises],
        }


def runtime_budget(budget_s: float, chunk_s: float, cfg: Any, enabled: bool) -> AdaptiveBudget:
    """The runtime's budget from its settings (``RuntimeConfig``): the live loop and the
    deployment check's replays build it here, so both follow the same rule."""
    measured = cfg.budget_s is None
    floor = min(float(cfg.budget_floor_s), budget_s) if measured else budget_s
    return AdaptiveBudget(
        budget_s,
        cap_s=chunk_s,
        margin=cfg.budget_adapt_margin,
        window=cfg.budget_window,
        enabled=enabled,
        floor_s=floor,
    )
