"""CognitiveSystem: the slow System-2 loop (Context Encoder || Behavior Planner per cycle).

API for drivers (the ProActBench replay, the runtime)
-----------------------------------------------------
    system = CognitiveSystem(SystemConfig(condition="full", scenario_prompt=...), backend)
    rec = await system.cycle(now, transcript, frames)       # -> CycleRecord
    async for rec in system.run_timeline(turns, frames, duration, clock="virtual"): ...

* ``transcript`` / ``frames``: everything observed so far (turns/frames with ``t <= now``
  are used; later ones are ignored, so a driver may pass the whole timeline). The system
  selects its windows itself from the cycle start times it has seen:
  - encoder: turns in the last 5 inter-cycle intervals ``[t_{k-5}, now]``, 3 frames sampled
    evenly from those since the previous cycle, P_{k-1}, B_{k-1};
  - planner: turns since the previous cycle, the latest frame, B_{k-1}, P_{k-1}, the action
    history (bounded tail);
  - ``no_encoder`` / ``direct_llm``: the whole transcript and caption history instead of memory.
* Encoder and planner run concurrently (``asyncio.gather``); the record's ``latency_s`` is the
  slower of the two (``direct_llm``: its one call). ``t_end = t_start + duration`` where
  duration is ``cfg.cycle_s`` if set, otherwise the measured/recorded latency (floored at
  ``cfg.min_cycle_s``; zero-latency conditions without ``cycle_s`` use ``default_cycle_s``).
  The plan takes effect at ``t_end`` and the next cycle starts there.
* Conditions come from the registry :mod:`proact.cognitive.conditions`: ``full``,
  ``no_motivation`` (planner maps memory+observations to channels directly; no scores, no
  threshold), ``direct_llm`` (one call, same schema, whole history), ``no_encoder``
  (planner only, whole history), ``behavioral_only`` (no model; never triggers),
  ``heuristic`` (the rule-based baseline in ``baselines/heuristic.py``).
* A call that fails after its retries (``LLMCallError``) or exceeds ``cfg.call_timeout_s``
  makes a *system-failure cycle*: ``failure`` says which component and why, the plan is
  no-action, the memory keeps B_{k-1} if the encoder failed. A cassette miss in strict
  mode (``CassetteMiss``) is a configuration error and propagates.
* ``CycleRecord.to_dict()`` is JSON-ready and holds everything needed to rescore without
  a model: inputs summary, raw and enforced plans, the rules applied, memory, tokens,
  latency, failure. ``rec.triggered`` = enforced plan has an action and clears the threshold.
"""

from __future__ import annotations

import asyncio
import copy
import logging
import time
from collections.abc import AsyncIterator, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

from proact.errors import CassetteMiss, ConfigError, LLMError

from .baselines.heuristic import HeuristicCognition
from .conditions import Condition, get_condition
from .encoder import ContextEncoder, sample_uniform
from .llm.base import LLMBackend, LLMCallError, LLMResponse
from .memory import MemoryBank
from .observations import Frame, TranscriptTurn
from .plan import BehaviorPlan
from .planner import BehaviorPlanner
from .policy import ActionHistory, PolicyConfig, PolicyContext, enforce, is_triggered

log = logging.getLogger(__name__)


@dataclass
class SystemConfig:
    condition: str = "full"
    scenario_prompt: str = ""
    encoder_intervals: int = 5
    encoder_frames: int = 3
    cycle_s: float | None = None  # fixed cycle duration on the virtual clock (None: latency)
    default_cycle_s: float = 4.0  # zero-latency conditions (heuristic, behavioral_only)
    min_cycle_s: float = 0.05
    call_timeout_s: float = 120.0  # hard guard over one component call, retries included
    temperature: float = 0.0
    max_tokens: int = 600
    seed: int | None = None
    history_limit: int = 8
    concurrent: bool = True  # False only as the benchmark's sequential baseline
    policy: PolicyConfig = field(default_factory=PolicyConfig)

    def __post_init__(self) -> None:
        get_condition(self.condition)  # ConfigError for an unknown one
        if self.encoder_intervals < 1 or self.encoder_frames < 1:
            raise ConfigError("encoder_intervals and encoder_frames must be >= 1")
        if self.cycle_s is not None and self.cycle_s <= 0:
            raise ConfigError(f"cycle_s must be > 0, got {self.cycle_s}")


@dataclass
class CycleRecord:
    """One cycle ``k``: what it saw, its raw and enforced plans (typed, until a log writes
    them: :meth:`to_dict`), memory, tokens, latency and failure. ``max_score`` is the
    plan's motivation score (``None``: no scores or no model output); the field names are
    the ones the ProActBench log uses (:class:`proact.bench.log_schema.LoggedCycle`)."""

    k: int
    condition: str
    t_start: float
    t_end: float
    inputs: dict[str, Any]
    raw_plan: BehaviorPlan | None
    plan: BehaviorPlan
    rules: list[dict[str, str]]
    memory: dict[str, str]
    tokens: dict[str, dict[str, int]]
    latency_s: dict[str, float]
    attempts: dict[str, int]
    triggered: bool
    max_score: int | None
    failure: str | None = None
    failure_kind: str | None = None
    wall_s: float = 0.0  # real time this cycle took in this process (harness overhead included)

    @property
    def prompt_tokens(self) -> int:
        return sum(v.get("prompt", 0) for v in self.tokens.values())

    @property
    def prompt_chars(self) -> int:
        return sum(self.inputs.get("prompt_chars", {}).values())

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the plans as their ``model_dump``."""
        d: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            d[f.name] = v.model_dump() if isinstance(v, BehaviorPlan) else copy.deepcopy(v)
        return d

    def comparable(self) -> dict[str, Any]:
        """The record without this process's wall time (identical between record and replay)."""
        d = self.to_dict()
        d.pop("wall_s")
        return d


def _failure(exc: BaseException, component: str) -> tuple[str, str]:
    if isinstance(exc, LLMCallError):
        return f"{component}: {exc}", exc.kind
    if isinstance(exc, asyncio.TimeoutError | TimeoutError):
        return f"{component}: no result within the call guard", "guard_timeout"
    return f"{component}: {type(exc).__name__}: {exc}", type(exc).__name__


@dataclass
class _Windows:
    """What one cycle sees (:meth:`CognitiveSystem._windows`)."""

    seen_turns: list[TranscriptTurn]
    since_last: list[TranscriptTurn]
    enc_turns: list[TranscriptTurn]
    enc_frames: list[Frame]
    latest: Frame | None


@dataclass
class _Calls:
    """What a cycle's model calls gave: per call tokens, latency and attempts, the failures,
    the raw plan (``None``: none) and the memory written (the previous one until an encoder answers)."""

    memory: MemoryBank
    raw: BehaviorPlan | None = None
    tokens: dict[str, dict[str, int]] = field(default_factory=dict)
    latency: dict[str, float] = field(default_factory=dict)
    attempts: dict[str, int] = field(default_factory=dict)
    failures: list[tuple[str, str]] = field(default_factory=list)


class CognitiveSystem:
    def __init__(self, cfg: SystemConfig | None = None, backend: LLMBackend | None = None) -> None:
        self.cfg = cfg or SystemConfig()
        cond: Condition = get_condition(self.cfg.condition)
        self.condition = cond
        if cond.needs_model and backend is None:
            raise ConfigError(
                f"condition {cond.name!r} needs an LLM backend (configure llm.base_url/llm.model, or use heuristic)"
            )
        self.backend = backend
        self.encoder: ContextEncoder | None = None
        self.planner: BehaviorPlanner | None = None
        if backend is not None and cond.needs_model:
            kw: dict[str, Any] = dict(
                temperature=self.cfg.temperature, max_tokens=self.cfg.max_tokens, seed=self.cfg.seed
            )
            if cond.encoder:
                self.encoder = ContextEncoder(backend, self.cfg.scenario_prompt, **kw)
            if cond.planner is not None:
                self.planner = BehaviorPlanner(
                    backend,
                    self.cfg.scenario_prompt,
                    variant=cond.planner,
                    history_limit=self.cfg.history_limit,
                    **kw,
                )
        self.heuristic = HeuristicCognition() if cond.heuristic else None
        self.reset()

    def reset(self) -> None:
        """Forget the session (memory is session-scoped)."""
        self.memory = MemoryBank()
        self.prev_plan: BehaviorPlan | None = None
        self.history = ActionHistory()
        self.starts: list[float] = []
        self.caption_history: list[Frame] = []
        self.index = 0
        if self.heuristic is not None:
            self.heuristic.reset()

    # -- windows --------------------------------------------------------------------------
    def _windows(self, now: float, transcript: Sequence[TranscriptTurn], frames: Sequence[Frame]):
        seen_turns = [t for t in transcript if t.t <= now]
        seen_frames = [f for f in frames if f.t <= now]
        prev = self.starts[-1] if self.starts else None
        k5 = (
            self.starts[-self.cfg.encoder_intervals]
            if len(self.starts) >= self.cfg.encoder_intervals
            else None
        )
        since_last = [t for t in seen_turns if prev is None or t.t > prev]
        enc_turns = [t for t in seen_turns if k5 is None or t.t > k5]
        new_frames = [f for f in seen_frames if prev is None or f.t > prev]
        latest = seen_frames[-1] if seen_frames else None
        enc_frames = (
            sample_uniform(new_frames, self.cfg.encoder_frames)
            if new_frames
            else ([latest] if latest else [])
        )
        return seen_turns, since_last, enc_turns, enc_frames, latest

    # -- one cycle ------------------------------------------------------------------------
    async def cycle(
        self,
        now: float,
        transcript: Sequence[TranscriptTurn],
        frames: Sequence[Frame],
        until: float | None = None,
    ) -> CycleRecord:
        """One cycle at session time ``now``; ``until`` (clock="turns") fixes when its plan takes effect."""
        wall0 = time.perf_counter()
        cfg, cond = self.cfg, self.condition
        if self.starts and now < self.starts[-1]:
            raise ConfigError(
                f"cycle at t={now:g}s starts before the previous one (t={self.starts[-1]:g}s); "
                "session time must not go back (call reset() for a new session)"
            )
        win = _Windows(*self._windows(now, transcript, frames))
        if win.latest is not None and (
            not self.caption_history or self.caption_history[-1].t != win.latest.t
        ):
            self.caption_history.append(win.latest)
        inputs: dict[str, Any] = {
            "planner_turns": len(win.since_last),
            "encoder_turns": len(win.enc_turns),
            "all_turns": len(win.seen_turns),
            "encoder_frames": [f.t for f in win.enc_frames],
            "planner_frame": win.latest.t if win.latest else None,
            "prompt_chars": {},
        }
        calls = _Calls(memory=self.memory)
        if cond.heuristic:
            assert self.heuristic is not None
            calls.memory = self.heuristic.encode(win.since_last, win.enc_frames, self.history)
            calls.raw = self.heuristic.plan(win.since_last, win.latest, now, self.history)
        elif cond.needs_model:
            await self._call_models(calls, win, inputs, now)
        # behavioral_only: no model, no plan
        plan, rules = self._policy(calls, win)
        measured, t_end = self._timing(calls.latency, now, until)
        triggered = is_triggered(plan, cfg.policy)
        self.history.add(t_end, plan)
        self.prev_plan = plan
        self.memory = calls.memory
        self.starts.append(now)
        rec = CycleRecord(
            k=self.index,
            condition=cfg.condition,
            t_start=now,
            t_end=t_end,
            inputs=inputs,
            raw_plan=calls.raw,
            plan=plan,
            rules=rules,
            memory=calls.memory.model_dump(),
            tokens=calls.tokens,
            latency_s={**calls.latency, "cycle": measured},
            attempts=calls.attempts,
            triggered=triggered,
            max_score=plan.motivation_score if calls.raw is not None else None,
            failure="; ".join(f for f, _ in calls.failures) or None,
            failure_kind=",".join(k for _, k in calls.failures) or None,
        )
        self.index += 1
        rec.wall_s = time.perf_counter() - wall0
        return rec

    def _requests(self, win: _Windows, inputs: dict[str, Any], now: float) -> dict[str, Any]:
        """The cycle's model calls by name (not yet awaited). The planner is started first: its
        plan is what the cycle waits for, and the client's CPU work to send the encoder request
        then overlaps the planner's wait."""
        cond, backend = self.condition, self.backend
        assert self.planner is not None
        if backend is None:
            raise ConfigError(f"condition {self.cfg.condition!r} needs an LLM backend")
        whole = cond.whole_history
        preq = self.planner.build_request(
            win.seen_turns if whole else win.since_last,
            win.latest,
            None if whole else self.memory,
            self.prev_plan,
            self.history,
            now,
            caption_history=self.caption_history if whole else None,
        )
        pname = "direct" if cond.planner in ("direct", "direct_unstructured") else "planner"
        inputs["prompt_chars"][pname] = preq.text_chars()
        jobs = {pname: backend.complete(preq)}
        if self.encoder is not None:
            req = self.encoder.build_request(self.memory, win.enc_turns, win.enc_frames, self.prev_plan, now)
            inputs["prompt_chars"]["encoder"] = req.text_chars()
            jobs["encoder"] = backend.complete(req)
        return jobs

    async def _call_models(self, calls: _Calls, win: _Windows, inputs: dict[str, Any], now: float) -> None:
        """Run the encoder and planner calls (concurrently unless ``cfg.concurrent`` is off), each
        under ``cfg.call_timeout_s``, and record what came back into ``calls``."""
        cfg = self.cfg
        jobs = self._requests(win, inputs, now)
        guarded = [asyncio.wait_for(j, cfg.call_timeout_s) for j in jobs.values()]
        if cfg.concurrent:
            results = await asyncio.gather(*guarded, return_exceptions=True)
        else:
            results = []
            for g in guarded:
                try:
                    results.append(await g)
                except Exception as exc:  # same handling as gather(return_exceptions=True)
                    results.append(exc)
        for name, res in zip(list(jobs), results, strict=True):
            self._record_call(calls, name, res)

    def _record_call(self, calls: _Calls, name: str, res: Any) -> None:
        """One call's result: a response (tokens, latency, attempts, its value), an LLM failure
        (a failure cycle, never fatal) or anything else (a bug or a strict cassette miss: raised)."""
        if isinstance(res, CassetteMiss):
            raise res
        if isinstance(res, LLMResponse):
            calls.tokens[name] = {"prompt": res.prompt_tokens, "completion": res.completion_tokens}
            calls.latency[name] = res.latency_s
            calls.attempts[name] = res.attempts
            if name == "encoder":
                calls.memory = res.value
            else:
                calls.raw = res.value
        elif isinstance(res, LLMError | asyncio.TimeoutError | TimeoutError):
            calls.failures.append(_failure(res, name))
            calls.latency[name] = getattr(res, "latency_s", self.cfg.call_timeout_s)
            calls.attempts[name] = getattr(res, "attempts", 0)
            calls.tokens[name] = {"prompt": 0, "completion": 0}
            log.warning("cycle %d: %s", self.index, calls.failures[-1][0])
        elif isinstance(res, BaseException):
            raise res  # a bug, not an LLM failure: do not hide it

    def _policy(self, calls: _Calls, win: _Windows) -> tuple[BehaviorPlan, list[dict[str, str]]]:
        """The enforced plan and the rules applied; no model output gives a no-action plan
        whose reasoning says why."""
        cfg, cond = self.cfg, self.condition
        if calls.raw is None:
            why = (
                "; ".join(f for f, _ in calls.failures)
                if calls.failures
                else "behavioral-only: the cognitive system never acts"
            )
            return BehaviorPlan.no_action(reasoning=why, with_scores=cond.scores), []
        if not cond.enforce_policy:  # the unstructured baseline: the parsed reply is the plan
            return calls.raw, []
        ctx = PolicyContext(
            history=self.history,
            said_by_agent=[t.text for t in win.seen_turns if t.speaker == "agent"],
            frame_caption=win.latest.caption if win.latest else None,
        )
        enforced = enforce(calls.raw, ctx, cfg.policy)
        rules = [r.to_dict() for r in enforced.rules]
        if rules:
            log.info(
                "cycle %d: policy applied %s",
                self.index,
                "; ".join(f"{r['rule']}/{r['channel']}: {r['detail']}" for r in rules),
            )
        return enforced.plan, rules

    def _timing(self, latency: dict[str, float], now: float, until: float | None) -> tuple[float, float]:
        """(measured latency, t_end). Measured: the slower call when they run concurrently, their
        sum otherwise. Duration: ``until - now`` (clock="turns"), else ``cycle_s``, else
        ``default_cycle_s`` for a zero-latency condition, else ``max(measured, min_cycle_s)``."""
        cfg = self.cfg
        if not latency:
            measured = 0.0
        else:
            measured = max(latency.values()) if cfg.concurrent else sum(latency.values())
        if until is not None:
            duration = until - now  # the script's next turn, whatever the latency
        elif cfg.cycle_s is not None:
            duration = cfg.cycle_s
        elif not self.condition.needs_model:  # zero-latency conditions keep a nominal cadence
            duration = cfg.default_cycle_s
        else:
            duration = max(measured, cfg.min_cycle_s)
        return measured, now + duration

    # -- a whole timeline -----------------------------------------------------------------
    async def run_timeline(
        self,
        turns: Sequence[TranscriptTurn],
        frames: Sequence[Frame],
        duration: float,
        clock: str = "virtual",
        start: float = 0.0,
        ticks: Sequence[tuple[float, float]] | None = None,
    ) -> AsyncIterator[CycleRecord]:
        """Cycle from ``start`` until ``duration`` seconds of session time have passed.

        ``clock="virtual"``: session time advances by each cycle's duration (deterministic
        in replay). ``clock="wall"``: session time is real elapsed time; observations become
        visible as their timestamps pass, the next cycle starts when the previous finishes.
        ``clock="turns"``: one cycle per script turn, ``ticks`` = (start, until) pairs: the
        cycle starts when a turn has been observed and its plan takes effect when the next
        one begins, whatever the latency (deterministic too).
        """
        if clock not in ("virtual", "wall", "turns"):
            raise ConfigError(f"clock must be 'virtual', 'wall' or 'turns', got {clock!r}")
        turns = sorted(turns, key=lambda t: t.t)
        frames = sorted(frames, key=lambda f: f.t)
        if clock == "turns":
            if ticks is None:
                raise ConfigError("clock='turns' needs ticks: (start, until) per script turn")
            for t_start, t_until in ticks:
                if t_until <= t_start:
                    raise ConfigError(f"turn tick ({t_start:g}, {t_until:g}) does not move forward")
                yield await self.cycle(t_start, turns, frames, until=t_until)
            return
        now = start
        t0 = time.monotonic() - start
        while now < duration:
            rec = await self.cycle(now, turns, frames)
            yield rec
            if clock == "virtual":
                now = rec.t_end
            else:
                # zero-latency conditions keep their nominal cadence instead of spinning
                ahead = rec.t_end - (time.monotonic() - t0)
                if ahead > 0:
                    await asyncio.sleep(ahead)
                now = time.monotonic() - t0
