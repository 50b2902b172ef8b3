"""The plan router: the cognitive loop's newest plan, routed to the channels at chunk boundaries.

The cognitive loop offers each cycle's record to a :class:`LatestSlot`; the behavioral loop
takes it at a chunk boundary and never waits on it. A triggered plan replaced in the slot
before any boundary took it is *dropped* (counted). A taken plan routes:

* its gesture intent to the generator (``set_intention``); the intent lasts
  ``intention_chunks`` chunks whether or not other plans arrive meanwhile, and counts as
  *executed* once a chunk is generated under it. Without a ControlNet (or with the channel
  off) gesture intents are counted as skipped;
* its dialogue prefill to the verbal sink (``await sink.say(t, text, interrupt)``), as a task
  of the running event loop, or run at once outside one (the fast clock);
* its moving locomotion commands to the robot (``submit_locomotion(cmd, t)``); a command the
  robot refuses (busy, out of range) is counted, never fatal.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Coroutine
from typing import Any, Generic, TypeVar

from proact.cognitive.plan import LocomotionCommand
from proact.runtime.types import ChunkGenerator, CycleResult, PlanRobot, VerbalSink

log = logging.getLogger(__name__)
T = TypeVar("T")


class LatestSlot(Generic[T]):
    """Holds only the newest value; a reader takes it at most once."""

    def __init__(self) -> None:
        self._value: T | None = None
        self._fresh = False
        self.writes = 0

    def put(self, value: T) -> T | None:
        """Store ``value``; returns the fresh value it displaced unread (``None`` if none)."""
        displaced = self._value if self._fresh else None
        self._value, self._fresh = value, True
        self.writes += 1
        return displaced

    @property
    def fresh(self) -> T | None:
        """The unread value (``None`` when it was taken)."""
        return self._value if self._fresh else None

    def take(self) -> T | None:
        if not self._fresh:
            return None
        self._fresh = False
        return self._value


class PlanRouter:
    """Routes taken plans to the generator, the verbal sink and the robot (module docstring)."""

    def __init__(
        self,
        generator: ChunkGenerator,
        channels: tuple[str, ...],
        intention_chunks: int,
        verbal: VerbalSink | None = None,
        robot: PlanRobot | None = None,
    ) -> None:
        self.gen, self.channels, self.intention_chunks = generator, channels, int(intention_chunks)
        self.verbal, self.robot = verbal, robot
        self.slot: LatestSlot[CycleResult] = LatestSlot()
        self.applied = {"gesture": 0, "dialogue": 0, "locomotion": 0}
        self.skipped_gestures = 0
        self.locomotion_rejected = 0
        self.taken = 0
        self.dropped: list[int] = []  # cycle indices of triggered plans replaced unread
        self.gestures_executed = 0
        self.verbal_tasks: list[asyncio.Task] = []
        self._intent_left = 0
        self._pending_intent: str | None = None  # applied, not yet generated under

    def offer(self, rec: CycleResult) -> None:
        """Hand a cycle's record to the behavioral loop (the slot keeps only the newest)."""
        displaced = self.slot.put(rec)
        if displaced is not None and displaced.triggered:
            self.dropped.append(displaced.k)
            log.warning(
                "plan of cycle %d dropped: replaced by cycle %d before a chunk boundary took it",
                displaced.k,
                rec.k,
            )

    def apply(self, t: float) -> None:
        """At a chunk boundary at session time ``t``: route the newest plan, if any, and age
        the running intent by one chunk."""
        rec = self.slot.take()
        new_intent = False
        if rec is not None and rec.triggered:
            self.taken += 1
            new_intent = self._gesture(rec.plan.motion_intent.strip())
            self._dialogue(t, rec.plan.dialogue_prefill.strip(), rec.plan.should_interrupt)
            self._locomotion(t, rec.plan.moving_commands)
        if not new_intent and self._intent_left > 0:
            self._intent_left -= 1
            if self._intent_left == 0:
                self.gen.set_intention(None)

    def generated_under(self, intention: str | None) -> None:
        """A chunk is being generated under ``intention``: an applied intent is now executed."""
        if self._pending_intent is not None and intention == self._pending_intent:
            self.gestures_executed += 1
            self._pending_intent = None

    def _gesture(self, intent: str) -> bool:
        if intent and "gesture" not in self.channels:
            self.skipped_gestures += 1
            return False
        if not intent:
            return False
        self.gen.set_intention(intent)
        self._intent_left = self.intention_chunks
        self.applied["gesture"] += 1
        self._pending_intent = intent
        return True

    def _dialogue(self, t: float, prefill: str, interrupt: bool) -> None:
        if not prefill or "dialogue" not in self.channels or self.verbal is None:
            return
        self.applied["dialogue"] += 1
        self._run(self.verbal.say(t, prefill, interrupt))

    def _run(self, coro: Coroutine[Any, Any, Any]) -> None:
        try:
            self.verbal_tasks.append(asyncio.get_running_loop().create_task(coro))
        except RuntimeError:  # no running loop (fast clock outside asyncio)
            asyncio.run(coro)

    def _locomotion(self, t: float, commands: list[LocomotionCommand]) -> None:
        if "locomotion" not in self.channels or self.robot is None:
            return
        for cmd in commands:
            try:
                self.robot.submit_locomotion(cmd, t)
                self.applied["locomotion"] += 1
            except Exception as exc:  # busy or out of range: counted, never fatal
                self.locomotion_rejected += 1
                log.info("t=%.1fs locomotion %s rejected: %s", t, cmd, exc)

    def summary(self) -> dict[str, Any]:
        return {
            "plans_applied": dict(self.applied, gesture_skipped=self.skipped_gestures),
            "locomotion_rejected": self.locomotion_rejected,
            "plans_taken": self.taken,
            "plans_dropped": len(self.dropped),
            "gestures_executed": self.gestures_executed,
        }
