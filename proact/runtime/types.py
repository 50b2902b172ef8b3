"""The runtime's settings (:class:`RuntimeConfig`), what it needs from a generator
(:class:`ChunkGenerator`) and what it reports (:class:`ChunkRecord`, :class:`RuntimeReport`);
:mod:`proact.runtime.loop` runs them."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, Protocol

import numpy as np

from proact.cognitive.plan import BehaviorPlan, LocomotionCommand
from proact.core.constants import DEFAULT_CHUNK_FRAMES, DEFAULT_TEMPOGRAM, FPS
from proact.errors import ConfigError


class ChunkGenerator(Protocol):
    """Everything the runtime uses of the Behavioral System's generator
    (:class:`~proact.motion.streaming.StreamingGenerator` has all of it)."""

    #: new frames per chunk (the window minus the overlap); must equal ``chunk_frames``
    new: int
    #: the feature record the generator was trained on (``None``: not recorded, not checked)
    features: dict | None
    #: where it was loaded from, named in a feature-mismatch error (``None``: built in memory)
    checkpoint: str | None

    @property
    def intention(self) -> str | None:
        """The intention the next chunk is generated under (``None``: audio only)."""
        ...

    @property
    def has_controlnet(self) -> bool:
        """Whether it takes intentions at all (an audio-only backbone does not)."""
        ...

    def step(self, audio_agent: np.ndarray, audio_user: np.ndarray) -> np.ndarray: ...

    def set_intention(self, text: str | None) -> None: ...

    def reset(self) -> None:
        """Forget the stream (after warm-up, before the session's first chunk)."""
        ...


class CycleResult(Protocol):
    """What the runtime reads of one cognitive cycle (:class:`proact.cognitive.system.CycleRecord`)."""

    k: int
    t_start: float
    t_end: float
    triggered: bool
    max_score: int | None
    failure: str | None
    plan: BehaviorPlan


class VerbalSink(Protocol):
    """Receives dialogue prefills (:class:`proact.runtime.sinks.LoggingVerbalSink`)."""

    async def say(self, t: float, text: str, interrupt: bool) -> Any: ...


class PlanRobot(Protocol):
    """Executes locomotion commands at session time ``t`` (:class:`proact.runtime.check.SimSink`)."""

    def submit_locomotion(self, cmd: LocomotionCommand, t: float) -> None: ...


@dataclass
class RuntimeConfig:
    clock: str = "fast"  # "wall" | "fast"
    chunk_frames: int = (
        DEFAULT_CHUNK_FRAMES  # new frames per chunk (the generator's window - overlap): 30 = 1 s, 15 = 0.5 s
    )
    # a chunk must be ready this long after its audio and features are (it is also the motion
    # latency it adds). None = measured: budget_margin x the slowest of budget_probe warm-up
    # generator calls, at most one chunk (the paper's real-time criterion T_gen < T_motion)
    budget_s: float | None = None
    # 1.5 x: a shared 2-core CPU ran a 10-minute session at 1.25 x into 456 late chunks of 600
    budget_margin: float = 1.5
    budget_probe: int = 8
    # a measured budget never goes below this: a small model's few-ms warm-up calls say nothing
    # about the scheduling and GC pauses of a live process (a 50 ms budget made chunks late
    # whenever another job ran); realistic presets measure above it, so their latency is unchanged
    budget_floor_s: float = 0.15
    # a measured budget grows to budget_adapt_margin x the slowest of the last budget_window chunks
    # when the live loop runs slower than the warm-up (proact.runtime.budget); a given one is fixed
    budget_adapt: bool = True
    budget_window: int = 20
    # the raise covers the slowest recent chunk with this much slack (its time is now known,
    # unlike the warm-up's estimate, which budget_margin pads)
    budget_adapt_margin: float = 1.2
    feed_frames: int = 3  # audio is pushed to the feature extractors every 3 frames (0.1 s)
    intention_chunks: int = 2  # chunks a gesture intent stays applied
    min_cycle_s: float = 1.0  # the cognitive loop waits at least this long between cycle starts (wall)
    max_seconds: float | None = None
    tempogram: str = DEFAULT_TEMPOGRAM  # must match the generator's checkpoint (checked at start)
    # the feature layout: auto (the checkpoint's record) | proact | official; a checkpoint
    # recording another is refused at start (proact.runtime.factories.resolve_features)
    features: str = "auto"
    channels: tuple[str, ...] = ("gesture", "dialogue", "locomotion")  # plan channels routed
    # barge-in (proact.runtime.interrupt): a VAD on the user stream stops the agent's speech,
    # drops stale motion and switches the generator to listening; wall clock only
    barge_in: bool = False
    vad: str = "auto"  # auto (WebRTC when installed, else energy) | webrtc | energy
    # intra-op threads of the generator: features, simulator and cognitive loop run beside it,
    # and an oversubscribed torch pool is many times slower than one thread on a busy CPU
    torch_threads: int | None = 1
    # wall clock: a chunk that would finish past its playback deadline takes its last solver
    # step early (proact.motion.anytime; generators with ``set_deadline``), counted in
    # ``hurried_chunks``: on time with a coarser solve rather than late with frames dropped.
    # The fast clock never hurries: its figures are what the full solve costs
    hurry: bool = True

    def __post_init__(self) -> None:
        if self.clock not in ("wall", "fast"):
            raise ConfigError(f"runtime.clock must be 'wall' or 'fast', got {self.clock!r}")
        unknown = set(self.channels) - {"gesture", "dialogue", "locomotion"}
        if unknown:
            raise ConfigError(f"runtime.channels: unknown {sorted(unknown)} (gesture, dialogue, locomotion)")
        if (
            self.chunk_frames <= 0
            or self.feed_frames <= 0
            or (self.budget_s is not None and self.budget_s <= 0)
        ):
            raise ConfigError("runtime.chunk_frames, feed_frames and budget_s must be > 0")
        if self.barge_in and self.clock != "wall":
            raise ConfigError("runtime.barge_in reacts to audio as it arrives: it needs clock=wall")
        if self.budget_margin < 1 or self.budget_probe < 1 or self.budget_floor_s < 0:
            raise ConfigError("runtime.budget_margin must be >= 1, budget_probe >= 1 and budget_floor_s >= 0")

    @property
    def chunk_s(self) -> float:
        return self.chunk_frames / FPS


@dataclass
class ChunkRecord:
    index: int
    audio_ready: float  # session time the chunk's audio + features were complete
    gen_start: float
    gen_end: float
    gen_s: float  # measured compute (features excluded)
    deadline: float  # playback time of its first frame
    late: bool
    dropped_frames: int
    intention: str | None
    # CPU time of the generating thread (time.thread_time): below gen_s when the thread
    # waited for a core or the GIL rather than computed
    cpu_s: float = float("nan")
    # solver steps it ran: fewer than the generator's steps when it was hurried to meet its
    # deadline (proact.motion.anytime); None when the generator does not say
    solver_steps: int | None = None


@dataclass
class Generated:
    """One chunk from the generator, as the runtime timed it."""

    motion: np.ndarray
    gen_s: float  # wall time of the call
    cpu_s: float  # CPU time of the calling thread
    intention: str | None  # the intention it ran under
    solver_steps: int | None  # steps its solver ran (None: the generator does not say)


@dataclass
class RuntimeReport:
    clock: str
    session_s: float
    wall_s: float
    real_time_factor: float
    busy_s: float
    chunks: int
    late_chunks: int
    dropped_frames: int
    frames_published: int
    feature_latency_frames: int
    motion_latency_s: float  # playback time of chunk 0's first frame (the schedule's offset)
    # measured end-to-end audio -> motion latency over every played frame (proact.runtime.latency)
    latency_median_s: float
    latency_p95_s: float
    latency_frames: int
    budget_s: float  # the generation budget the schedule started with (measured when cfg.budget_s is None)
    chunk_frames: int
    gen_ms_median: float
    gen_ms_p95: float
    cognitive_cycles: int
    cognitive_failures: int
    plans_applied: dict[str, int] = field(default_factory=dict)
    locomotion_rejected: int = 0
    # what happened to the triggered plans: taken at a chunk boundary, replaced in the slot by
    # a newer one before any boundary took them (dropped), or finished after the last boundary
    plans_triggered: int = 0
    plans_taken: int = 0
    plans_dropped: int = 0
    plans_after_end: int = 0
    gestures_executed: int = 0  # injected intents the generator then generated a chunk under
    dialogue_delivered: int = 0  # prefills the verbal sink recorded
    # chunks whose solver took its last step early to meet the deadline (cfg.hurry, wall clock)
    hurried_chunks: int = 0
    features: dict = field(default_factory=dict)  # the feature record the runtime computed
    barge_in: dict | None = None  # proact.runtime.interrupt.BargeIn.summary() when enabled
    budget: dict = field(default_factory=dict)  # proact.runtime.budget.AdaptiveBudget.summary()
    chunk_log: list[dict] = field(default_factory=list)
    cycle_log: list[dict] = field(default_factory=list)
    verbal: list[dict] = field(default_factory=list)

    def summary(self) -> dict:
        d = asdict(self)
        for k in ("chunk_log", "cycle_log", "verbal"):
            d.pop(k)
        return d
