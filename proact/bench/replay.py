"""Replay ProActBench cases through the Cognitive System on a virtual clock.

Every (condition, case) pair is one asyncio task; tasks run concurrently under
``asyncio.Semaphore(concurrency)``, and a task runs its repeats one after the other with a
fresh :class:`~proact.cognitive.system.CognitiveSystem` each (memory is session-scoped).
Running a case's repeats in order is what keeps cassettes deterministic: a cassette keys on
the request, the repeat index and the occurrence count, so each (condition, case) gets its
own cassette file ``<cassette>/<condition>/<case>.json`` that only one task touches.

The virtual clock: cycle ``k`` starts at ``t_k`` and sees the turns and 1 fps frames with
timestamps ``<= t_k``; its plan takes effect at ``t_k + d_k``, where the next cycle
starts. ``d_k`` is ``cycle_s`` (default 4 s, close to the paper's cadence of about 20
cycles per case) or, with ``cycle_s=None`` ("measured"), the backend-reported latency of
the slower of encoder and planner (recorded latencies when replaying a cassette). A trial
ends when the clock passes the case's duration.

Captions reach the system as text; a frame annotated ``user_visible: false`` gets
"Nobody is in view." appended unless it already says so, because the system has only the
words to go on. Transcript speaker ``robot`` becomes the cognitive system's ``agent``.
"""

from __future__ import annotations

import asyncio
import json
import logging
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, cast

import proact
from proact.bench.cases import Case, ExpectedBehaviour, suite_info
from proact.bench.log_schema import CaseAnnotation, CycleTokens, LoggedCycle, LogHeader
from proact.bench.logs import Trial, write_log
from proact.cognitive.conditions import BASELINE_CONDITIONS, check_conditions, get_condition
from proact.cognitive.llm.cassette import Cassette
from proact.cognitive.observations import Frame, TranscriptTurn
from proact.cognitive.system import CognitiveSystem, CycleRecord, SystemConfig
from proact.cognitive.trigger import TRIGGER_THRESHOLD
from proact.errors import CassetteMiss, ConfigError

log = logging.getLogger(__name__)
_NOBODY_WORDS = re.compile(r"\b(nobody|no one|no person)\b", re.I)


@dataclass
class ReplayConfig:
    conditions: list[str] = field(default_factory=lambda: list(BASELINE_CONDITIONS))
    repeats: int = 3
    cycle_s: float | None = 4.0
    min_cycle_s: float = 0.5
    concurrency: int = 8
    temperature: float = 0.0
    seed_per_repeat: bool = True
    call_timeout_s: float = 120.0
    clock: str = "virtual"  # or "turns": one cycle per script turn (Case.turn_ticks)

    def __post_init__(self) -> None:
        check_conditions(self.conditions)
        if self.clock not in ("virtual", "turns"):
            raise ConfigError(f"clock must be 'virtual' or 'turns', got {self.clock!r}")
        if not self.conditions:
            raise ConfigError("conditions is empty")
        if self.repeats < 1:
            raise ConfigError(f"repeats must be >= 1, got {self.repeats}")
        if self.concurrency < 1:
            raise ConfigError(f"concurrency must be >= 1, got {self.concurrency}")
        if self.cycle_s is not None and self.cycle_s <= 0:
            raise ConfigError(f"cycle_s must be > 0 (or 'measured'), got {self.cycle_s}")


# a factory gives the backend for (condition, case id, repeat); None for model-free conditions
BackendFactory = Callable[[str, str, int], Any]


def observations(case: Case) -> tuple[list[Any], list[Any]]:
    """The case as the Cognitive System's observation types (turns, 1 fps frames)."""
    turns = [
        TranscriptTurn(t=t.t, speaker="agent" if t.speaker == "robot" else t.speaker, text=t.text)
        for t in case.transcript
    ]
    frames = []
    for f in case.frames:
        text = f.caption
        if not f.user_visible and not _NOBODY_WORDS.search(text):
            text = f"{text} Nobody is in view."
        frames.append(Frame(t=f.t, caption=text))
    return turns, frames


def reference_turn(case: Case) -> str | None:
    """An official session's reference turn: the anchor turn's speech (withheld from the replay)."""
    off, script = case.model.official, case.model.script or []
    if off is None or off.anchor_turn is None:
        return None
    said = [e.text for e in script if e.turn == off.anchor_turn and e.kind == "speech"]
    return " ".join(said) or None


def case_expected(case: Case) -> ExpectedBehaviour | None:
    """The structured reference scoring reads: ``decision.expected``, plus an official reference turn."""
    exp = case.decision.expected
    turn = reference_turn(case)
    if turn is not None and (exp is None or exp.dialogue is None):
        exp = (exp or ExpectedBehaviour()).model_copy(update={"dialogue": turn})
    return exp


def case_annotation(case: Case) -> CaseAnnotation:
    """The slice of a case that scoring needs, snapshotted into each log header."""
    m, d = case.model, case.decision
    return CaseAnnotation(
        version=m.version,
        title=m.title,
        category=m.category,
        polarity=m.polarity,
        paired_with=m.paired_with,
        paired_title=case.paired_title,
        scenario=m.scenario,
        duration=m.duration,
        t0=d.t0,
        t1=d.t1,
        channels=list(d.channels),
        need=d.need,
        behavior=d.behavior,
        memory=d.memory,
        sha256=case.sha256 or None,
        official=m.official,
        expected=case_expected(case),
    )


def cycle_entry(
    rec: CycleRecord,
    memory_in: dict[str, str],
    turns: list[Any],
    frame_caption: str | None,
    t_prev: float | None,
) -> LoggedCycle:
    """One log line from a CycleRecord (wall time left out: logs must be reproducible). The
    record and the log line share one vocabulary (``k``, ``max_score``, ...); the typed plans
    become dicts here, where they are written."""
    tok = rec.tokens or {}
    new_turns = [
        [t.t, t.speaker, t.text] for t in turns if t.t <= rec.t_start and (t_prev is None or t.t > t_prev)
    ]
    return LoggedCycle(
        k=rec.k,
        t_start=rec.t_start,
        t_end=rec.t_end,
        inputs={**rec.inputs, "turns": new_turns, "frame_caption": frame_caption},
        memory_in=memory_in,
        memory=rec.memory,
        raw=rec.raw_plan.model_dump() if rec.raw_plan is not None else None,
        plan=rec.plan.model_dump(),
        rules=rec.rules,
        max_score=rec.max_score,
        action=rec.plan.has_action(),
        channels=rec.plan.channels(),
        triggered=rec.triggered,
        should_interrupt=rec.plan.should_interrupt,
        failed=rec.failure is not None,
        failure=rec.failure,
        failure_kind=rec.failure_kind,
        tokens=CycleTokens(
            prompt=sum(v.get("prompt", 0) for v in tok.values()),
            completion=sum(v.get("completion", 0) for v in tok.values()),
            by_call=tok,
        ),
        latency_s=rec.latency_s,
        attempts=rec.attempts,
    )


async def replay_trial(
    case: Case, condition: str, repeat: int, backend: Any, cfg: ReplayConfig
) -> tuple[Trial, float]:
    """One case, one condition, one repeat. Returns the trial and the wall seconds spent."""
    scfg = SystemConfig(
        condition=condition,
        scenario_prompt=case.scenario_prompt,
        cycle_s=cfg.cycle_s,
        default_cycle_s=cfg.cycle_s or 4.0,
        min_cycle_s=cfg.min_cycle_s,
        temperature=cfg.temperature,
        seed=repeat if cfg.seed_per_repeat else None,
        call_timeout_s=cfg.call_timeout_s,
    )
    system = CognitiveSystem(scfg, backend)
    turns, frames = observations(case)
    trial = Trial(condition=condition, case=case.id, repeat=repeat)
    memory_in: dict[str, str] = system.memory.model_dump()
    t_prev: float | None = None
    wall = 0.0
    ticks = case.turn_ticks() if cfg.clock == "turns" else None
    async for rec in system.run_timeline(turns, frames, case.duration, clock=cfg.clock, ticks=ticks):
        # frames are the 1 fps expansion (frame k at t = k), so the latest one is an index
        latest = frames[min(int(rec.t_start), len(frames) - 1)] if frames else None
        trial.cycles.append(cycle_entry(rec, memory_in, turns, latest.caption if latest else None, t_prev))
        memory_in = rec.memory
        t_prev = rec.t_start
        wall += rec.wall_s
    return trial, wall


async def replay_suite(
    cases: list[Case],
    cfg: ReplayConfig,
    backend_for: BackendFactory,
    progress: Callable[[int], None] | None = None,
    close: Callable[[str, str], Any] | None = None,
) -> tuple[dict[str, list[Trial]], dict[str, Any]]:
    """Replay every case x condition x repeat; returns trials per condition and timings."""
    sem = asyncio.Semaphore(cfg.concurrency)
    out: dict[str, list[Trial]] = {c: [] for c in cfg.conditions}
    cycle_wall: list[float] = []
    flight = {"now": 0, "max": 0}

    async def one(condition: str, case: Case) -> None:
        async with sem:
            flight["now"] += 1
            flight["max"] = max(flight["max"], flight["now"])
            for r in range(cfg.repeats):
                backend = backend_for(condition, case.id, r)
                trial, wall = await replay_trial(case, condition, r, backend, cfg)
                out[condition].append(trial)
                if trial.cycles:
                    cycle_wall.append(wall / len(trial.cycles))
                if progress:
                    progress(1)
            if close:
                res = close(condition, case.id)
                if asyncio.iscoroutine(res):
                    await res
            flight["now"] -= 1

    t0 = time.perf_counter()
    await asyncio.gather(*(one(cond, case) for cond in cfg.conditions for case in cases))
    timing = {
        "replay_wall_s": time.perf_counter() - t0,
        "mean_cycle_wall_ms": 1e3 * sum(cycle_wall) / len(cycle_wall) if cycle_wall else None,
        "cycles": sum(len(t.cycles) for ts in out.values() for t in ts),
        "max_tasks_in_flight": flight["max"],
        "concurrency": cfg.concurrency,
    }
    return out, timing


def log_header(
    condition: str, cases: list[Case], cfg: ReplayConfig, backend_desc: dict[str, Any], suite: str
) -> LogHeader:
    info = suite_info(suite)
    clock = cast(Literal["virtual", "turns"], cfg.clock)  # ReplayConfig.__post_init__ checked it
    return LogHeader(
        suite=info.get("name"),
        suite_version=info.get("version"),
        suite_path=info.get("path"),
        clock=clock,
        condition=condition,
        backend=backend_desc if get_condition(condition).needs_model else {"kind": condition},
        repeats=cfg.repeats,
        cycle_s=cfg.cycle_s if cfg.cycle_s is not None else "measured",
        temperature=cfg.temperature,
        threshold=TRIGGER_THRESHOLD,
        proact_version=proact.__version__,
        token_unit=backend_desc.get("token_unit") if get_condition(condition).needs_model else None,
        cases={c.id: case_annotation(c) for c in cases},
    )


def write_logs(
    out_dir: Path,
    trials: dict[str, list[Trial]],
    cases: list[Case],
    cfg: ReplayConfig,
    backend_desc: dict[str, Any],
    suite: str,
) -> list[Path]:
    paths = []
    for cond, tr in trials.items():
        header = log_header(cond, cases, cfg, backend_desc, suite)
        paths.append(write_log(out_dir / "logs" / f"{cond}.jsonl", header, tr))
    return paths


# ----------------------------------------------------------------------------- backends


class CassetteDir:
    """One cassette file per (condition, case) under a folder, plus ``cassette.json``.

    ``cassette.json`` records the model and endpoint the recording was made against: the
    request key includes both, so a strict replay must present the same ones.
    """

    def __init__(
        self,
        root: Path | str,
        mode: str,
        inner: Any = None,
        token_unit: str | None = None,
        about: dict[str, Any] | None = None,
        endpoint: str | None = None,
    ) -> None:
        self.root = Path(root)
        self.mode = mode
        self.inner = inner
        self.token_unit = token_unit  # what the recorded usage counts ("tokens" / "words")
        meta = self.root / "cassette.json"
        if inner is not None:
            # ``endpoint`` names a server this process started at a random port by what it serves
            self.model, self.base_url = inner.model, endpoint or inner.base_url or "local"
            # what else identifies the model (a local weights file's name and sha256)
            self.about = dict(about or {})
            if mode == "record" or not meta.exists():
                self.root.mkdir(parents=True, exist_ok=True)
                meta.write_text(
                    json.dumps(
                        {
                            "model": self.model,
                            "base_url": self.base_url,
                            "token_unit": token_unit,
                            **self.about,
                        },
                        indent=1,
                    )
                    + "\n"
                )
        else:
            if not meta.exists():
                raise CassetteMiss(
                    f"{self.root}: no cassette.json here; record one first "
                    "(llm=openai cassette=DIR cassette_mode=record)"
                )
            m = json.loads(meta.read_text())
            self.model, self.base_url = m.pop("model"), m.pop("base_url")
            self.token_unit = m.pop("token_unit", None)  # None: a recording made before it was kept
            self.about = m
        self._open: dict[tuple[str, str], Any] = {}

    def backend(self, condition: str, case_id: str, repeat: int) -> Any:
        key = (condition, case_id)
        cas = self._open.get(key)
        if cas is None:
            cas = Cassette(
                self.root / condition / f"{case_id}.json",
                mode=self.mode,
                inner=self.inner,
                model=self.model,
                base_url=self.base_url,
                repeat=repeat,
                autosave=False,
            )
            self._open[key] = cas
        cas.repeat = repeat
        return cas

    def close(self, condition: str, case_id: str) -> None:
        cas = self._open.pop((condition, case_id), None)
        if cas is not None and self.mode != "strict" and cas.misses:
            cas.save()

    @property
    def stats(self) -> dict[str, int]:
        return {"open": len(self._open)}
