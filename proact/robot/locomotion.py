"""Gait-aligned locomotion: the one locomotion command schema, and its adapter to
(vx, vy, wz, duration).

:class:`LocomotionCommand` is the only definition of a locomotion command in the library.
The Behavior Planner emits it (its JSON schema is part of the plan schema sent to LLMs),
the policy enforces ranges on it, the runtime routes it, and the adapter below executes it:
``{"action": "move" | "turn" | "idle", "direction": ..., "magnitude": ..., "tracking_target":
..., "reasoning": ...}`` with ``magnitude`` in metres (move), degrees (turn) or seconds
(idle; 0 means one gait cycle). ``direction``: forward/backward/left/right for a move
(left/right step sideways), left/right for a turn, "none" for idle.

The G1's built-in controller takes ``SetVelocity(vx, vy, omega, duration)`` (m/s, rad/s,
vy left +, yaw counter-clockwise +). Every command lasts a whole number of gait cycles
(T = 1 s): ``n = ceil(|magnitude| / (nominal * T))``, ``duration = n T``,
``speed = magnitude / duration`` -- so 0.5 m forward at a 0.3 m/s nominal speed becomes
0.25 m/s for 2 s, and every start and stop falls on a cycle boundary.

Scheduling (:class:`LocomotionAdapter`): one command executes at a time and starts on the
next cycle boundary at or after its submission. While one executes:

* a ``turn`` is always rejected with :class:`LocomotionBusy` -- a second turn issued
  before the first completes is how planners over-rotate;
* with ``policy="queue"`` (default) a ``move``/``idle`` waits in a FIFO of
  ``max_queue`` entries and starts on the boundary where the current one ends; a full
  queue rejects with :class:`LocomotionBusy`;
* with ``policy="reject"`` every command is rejected until the current one ends.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import asdict, dataclass
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from proact.errors import RobotError

ACTIONS = ("move", "turn", "idle")
MOVE_DIRECTIONS = ("forward", "backward", "left", "right")
TURN_DIRECTIONS = ("left", "right")


class LocomotionError(RobotError, ValueError):
    """A locomotion command is malformed or outside the configured ranges."""


class LocomotionBusy(RobotError):
    """A command arrived while another executes and the policy refuses it."""


@dataclass(frozen=True)
class LocomotionConfig:
    """Gait period, nominal speeds and hard caps (caps default to unitree_rl_gym's
    deploy limits [0.8 m/s, 0.5 m/s, 1.57 rad/s])."""

    gait_period: float = 1.0
    nominal_speed: float = 0.3  # m/s
    nominal_lateral_speed: float = 0.2  # m/s
    nominal_turn_rate: float = 0.5  # rad/s
    max_vx: float = 0.8
    max_vy: float = 0.5
    max_wz: float = 1.57
    max_distance: float = 3.0  # m per command
    max_angle_deg: float = 180.0
    max_idle: float = 30.0  # s
    policy: str = "queue"
    max_queue: int = 2

    def __post_init__(self) -> None:
        for name in ("gait_period", "nominal_speed", "nominal_lateral_speed", "nominal_turn_rate",
                     "max_vx", "max_vy", "max_wz", "max_distance", "max_angle_deg", "max_idle"):  # fmt: skip
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise LocomotionError(f"locomotion config: {name} must be a positive number, got {v!r}")
        if self.nominal_speed > self.max_vx or self.nominal_lateral_speed > self.max_vy:
            raise LocomotionError("locomotion config: nominal speed above its cap")
        if self.nominal_turn_rate > self.max_wz:
            raise LocomotionError("locomotion config: nominal turn rate above max_wz")
        if self.policy not in ("queue", "reject"):
            raise LocomotionError(
                f"locomotion config: policy must be 'queue' or 'reject', got {self.policy!r}"
            )
        if self.max_queue < 0:
            raise LocomotionError("locomotion config: max_queue must be >= 0")


class LocomotionCommand(BaseModel):
    """A gait-level command (the schema in the module docstring).

    Structure (field names, the action and direction vocabularies, a finite magnitude
    >= 0) is checked on construction; ranges, which depend on the robot's
    :class:`LocomotionConfig`, are checked by :func:`to_velocity`.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)
    action: Literal["move", "turn", "idle"]
    direction: Literal["forward", "backward", "left", "right", "none"]
    magnitude: float = Field(
        ge=0.0, description="metres for move, degrees for turn, seconds for idle (0: one gait cycle)"
    )
    tracking_target: str = ""
    reasoning: str = ""

    @classmethod
    def move(cls, metres: float, direction: str = "forward") -> LocomotionCommand:
        return cls.from_dict({"action": "move", "direction": direction, "magnitude": metres})

    @classmethod
    def turn(cls, degrees: float, direction: str = "left") -> LocomotionCommand:
        return cls.from_dict({"action": "turn", "direction": direction, "magnitude": degrees})

    @classmethod
    def idle(cls, seconds: float = 0.0) -> LocomotionCommand:
        return cls.from_dict({"action": "idle", "direction": "none", "magnitude": seconds})

    @classmethod
    def from_dict(cls, d: Any) -> LocomotionCommand:
        """Validate a plan's command dict (as in a ``BehaviorPlan.model_dump()``).

        Raises :class:`LocomotionError` naming the offending field; other spellings
        (``kind``/``amount``) are refused, not guessed.
        """
        if isinstance(d, cls):
            return d
        if not isinstance(d, dict):
            raise LocomotionError(f"locomotion command must be a dict, got {type(d).__name__}")
        try:
            return cls.model_validate(d)
        except ValidationError as exc:
            why = "; ".join(
                f"{'.'.join(str(p) for p in e['loc']) or 'command'}: {e['msg']}" for e in exc.errors()
            )
            raise LocomotionError(f"locomotion command {d!r} is invalid ({why})") from None


@dataclass(frozen=True)
class VelocityCommand:
    """What is streamed to the controller: ``SetVelocity(vx, vy, wz, duration)``."""

    vx: float
    vy: float
    wz: float
    duration: float
    action: str
    cycles: int

    def to_dict(self) -> dict:
        return asdict(self)


def _validate(cmd: LocomotionCommand, cfg: LocomotionConfig) -> float:
    """The command's magnitude after the range checks of ``cfg``."""
    amount = cmd.magnitude
    if cmd.action == "move":
        if amount <= 0:
            raise LocomotionError(f"move: magnitude must be > 0 m, got {amount!r}")
        if cmd.direction == "none":
            raise LocomotionError(f"move: direction {cmd.direction!r} not in {MOVE_DIRECTIONS}")
        if amount > cfg.max_distance:
            raise LocomotionError(f"move: {amount} m exceeds max_distance {cfg.max_distance} m")
    elif cmd.action == "turn":
        if amount <= 0:
            raise LocomotionError(f"turn: magnitude must be > 0 deg, got {amount!r}")
        if cmd.direction not in TURN_DIRECTIONS:
            raise LocomotionError(f"turn: direction {cmd.direction!r} not in {TURN_DIRECTIONS}")
        if amount > cfg.max_angle_deg:
            raise LocomotionError(f"turn: {amount} deg exceeds max_angle_deg {cfg.max_angle_deg}")
    elif amount > cfg.max_idle:
        raise LocomotionError(f"idle: {amount} s exceeds max_idle {cfg.max_idle} s")
    return amount


def to_velocity(cmd: LocomotionCommand, cfg: LocomotionConfig | None = None) -> VelocityCommand:
    """Map one command to a gait-aligned velocity-duration tuple."""
    cfg = cfg or LocomotionConfig()
    amount = _validate(cmd, cfg)
    T = cfg.gait_period
    if cmd.action == "idle":
        n = max(1, math.ceil(amount / T - 1e-9))
        return VelocityCommand(0.0, 0.0, 0.0, n * T, "idle", n)
    if cmd.action == "turn":
        rad = math.radians(amount)
        n = max(1, math.ceil(rad / (cfg.nominal_turn_rate * T) - 1e-9))
        wz = rad / (n * T) * (1.0 if cmd.direction == "left" else -1.0)
        return VelocityCommand(0.0, 0.0, min(max(wz, -cfg.max_wz), cfg.max_wz), n * T, "turn", n)
    lateral = cmd.direction in ("left", "right")
    nominal = cfg.nominal_lateral_speed if lateral else cfg.nominal_speed
    n = max(1, math.ceil(amount / (nominal * T) - 1e-9))
    speed = amount / (n * T) * (1.0 if cmd.direction in ("forward", "left") else -1.0)
    if lateral:
        return VelocityCommand(0.0, min(max(speed, -cfg.max_vy), cfg.max_vy), 0.0, n * T, "move", n)
    return VelocityCommand(min(max(speed, -cfg.max_vx), cfg.max_vx), 0.0, 0.0, n * T, "move", n)


@dataclass
class _Scheduled:
    """A command as the adapter ran it: its velocity tuple over ``[start, end)``."""

    cmd: LocomotionCommand
    vel: VelocityCommand
    start: float
    end: float


class LocomotionAdapter:
    """One-at-a-time, cycle-aligned command scheduler (policy in the module docstring).

    Time is the caller's clock in seconds (the simulator's time or the runtime's).
    """

    def __init__(self, cfg: LocomotionConfig | None = None) -> None:
        self.cfg = cfg or LocomotionConfig()
        self._current: _Scheduled | None = None
        self._queue: deque[tuple[LocomotionCommand, VelocityCommand]] = deque()
        self.history: list[_Scheduled] = []
        self.rejected: list[tuple[float, LocomotionCommand, str]] = []

    def _boundary(self, t: float) -> float:
        T = self.cfg.gait_period
        return math.ceil(t / T - 1e-9) * T

    def _advance(self, now: float) -> None:
        while self._current is not None and now >= self._current.end - 1e-9:
            end = self._current.end
            self._current = None
            if self._queue:
                c, v = self._queue.popleft()
                self._current = _Scheduled(c, v, end, end + v.duration)
                self.history.append(self._current)

    def busy(self, now: float) -> bool:
        self._advance(now)
        return self._current is not None

    def submit(self, cmd: LocomotionCommand | dict, now: float) -> VelocityCommand:
        """Schedule a command; returns its velocity tuple or raises LocomotionBusy/Error."""
        cmd = LocomotionCommand.from_dict(cmd)
        vel = to_velocity(cmd, self.cfg)
        self._advance(now)
        if self._current is not None:
            turning = self._current.vel.action == "turn" or any(q.action == "turn" for _, q in self._queue)
            reason = ""
            if cmd.action == "turn":
                reason = "a command is executing; a new turn waits until it ends"
                if turning:
                    reason = "a turn is executing"
            elif self.cfg.policy == "reject":
                reason = f"a {self._current.vel.action} is executing (policy=reject)"
            elif len(self._queue) >= self.cfg.max_queue:
                reason = f"queue full ({self.cfg.max_queue})"
            if reason:
                self.rejected.append((now, cmd, reason))
                raise LocomotionBusy(f"{cmd.action} rejected at t={now:.2f}s: {reason}")
            self._queue.append((cmd, vel))
            return vel
        start = self._boundary(now)
        self._current = _Scheduled(cmd, vel, start, start + vel.duration)
        self.history.append(self._current)
        return vel

    def velocity_at(self, t: float) -> tuple[float, float, float]:
        """(vx, vy, wz) to apply at time t (zero before a command's aligned start)."""
        self._advance(t)
        c = self._current
        if c is None or t < c.start - 1e-9:
            return (0.0, 0.0, 0.0)
        return (c.vel.vx, c.vel.vy, c.vel.wz)
