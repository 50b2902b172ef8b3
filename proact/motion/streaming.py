"""Chunk-by-chunk streaming generation with overlap-and-cache, intention injection and a deadline.

Each chunk samples a window of ``window`` frames whose first ``overlap`` frames are the
cached last frames of the stream (clamped at every solver step, see :mod:`proact.motion.flow`)
and emits the ``window - overlap`` new frames. The 1 s setting is 30 new frames after 30
cached ones. The audio of the window is the matching 60 frames of both streams (agent ||
user, normalised with the corpus statistics).

First chunk: there is no history, so the cached part of the audio is zero (the corpus mean in
normalised units) and nothing is clamped (``initial="free"``), or the stream starts from the
mean pose clamped as the prefix (``initial="rest"``, what a robot standing still expects).

Intentions: :meth:`StreamingGenerator.set_intention` switches the ControlNet branch on (text)
or off (``None``) from the next chunk. The text is encoded once per distinct string; the
branch's text context once per string and window length. Continuity across a switch comes
from the clamped overlap; ``control_ramp_chunks`` additionally ramps the branch's residual
scale over that many chunks. With no intention (and the ramp at 0) the branch is skipped:
the output is exactly the audio-only base.

Deadline: every chunk has a budget (default: its own duration, ``new / FPS``);
:meth:`step` always returns the generated chunk and the monitor
(:class:`proact.core.deadline.DeadlineMonitor`, the runtime's count too) *counts* the chunks
whose generation took longer. Keeping a live schedule (holding a frame when a chunk misses its
playback time) is the runtime's playback schedule (:mod:`proact.runtime.schedule`).

CUDA graphs (``graphs``, default ``"auto"``: on with a CUDA device and the flow sampler): a
chunk is thousands of small kernels, launch-bound on a GPU, so each chunk variant (audio-only,
ControlNet, guided; the first chunk without a prefix separately) is captured once as a CUDA
graph and replayed with its inputs copied into static buffers
(:class:`~proact.motion.graph_runner.StaticChunkRunner`). The first replay of each variant is
checked against eager within the network dtype's tolerance. ``graphs=True`` on the CPU runs the
same static-buffer path eagerly (equal to ``graphs=False`` bit for bit); on the CPU ``auto`` is
the plain path.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor

from proact.core.constants import (
    DEFAULT_CHUNK_FRAMES,
    DEFAULT_FLOW_STEPS,
    DEFAULT_OVERLAP,
    DEFAULT_WINDOW,
    FEATURES_PER_STREAM,
    FPS,
)
from proact.core.deadline import DeadlineMonitor
from proact.errors import ConfigError, DataError
from proact.motion.anytime import FixedJump, StepDeadline
from proact.motion.audio_guidance import AudioGuidedVelocity, check_audio_guidance
from proact.motion.chunker import ChunkBuffer
from proact.motion.compiled import CompiledCheck, compile_step_networks
from proact.motion.controlnet import NULL_CAPTION
from proact.motion.graph_runner import StaticChunkRunner, graph_tolerance, weights_fingerprint
from proact.motion.seam_blend import blend_seam, check_seam_blend

_DTYPE_NAMES = {
    "fp32": torch.float32,
    "float32": torch.float32,
    "bf16": torch.bfloat16,
    "bfloat16": torch.bfloat16,
    "fp16": torch.float16,
    "float16": torch.float16,
}


def cpu_has_fast_bf16() -> bool:
    """True when this CPU has native bf16 matmuls (AMX or AVX512-BF16); elsewhere bf16 is
    emulated and slower than fp32."""
    for probe in ("_is_amx_tile_supported", "_is_avx512_bf16_supported"):
        fn = getattr(torch.cpu, probe, None)
        try:
            if fn is not None and fn():
                return True
        except Exception:  # noqa: BLE001 - a missing/changed private probe means "unknown"
            pass
    return False


def resolve_dtype(dtype: Any, device: str | torch.device = "cpu") -> torch.dtype:
    """The network dtype for ``dtype`` = a torch dtype, ``fp32``/``bf16``/``fp16`` or ``auto``.

    ``auto``: bf16 on CUDA and on CPUs with native bf16 matmuls, fp32 otherwise. The solver
    state stays fp32 in every case (see :meth:`StreamingGenerator._generate`).
    """
    if isinstance(dtype, torch.dtype):
        return dtype
    if dtype is None:
        return torch.float32
    name = str(dtype).lower().removeprefix("torch.")
    if name == "auto":
        if torch.device(device).type == "cuda":
            return torch.bfloat16
        return torch.bfloat16 if cpu_has_fast_bf16() else torch.float32
    if name not in _DTYPE_NAMES:
        raise ConfigError(f"dtype must be one of {sorted(_DTYPE_NAMES)} or 'auto', got {dtype!r}")
    return _DTYPE_NAMES[name]


# ----- normalisation statistics -------------------------------------------------------------------
@dataclass
class StreamStats:
    """motion_mean/std (D,), audio_mean/std (362,) = agent || user, float32 numpy."""

    motion_mean: np.ndarray
    motion_std: np.ndarray
    audio_mean: np.ndarray
    audio_std: np.ndarray

    @classmethod
    def identity(cls, motion_dim: int, audio_dim: int = 2 * FEATURES_PER_STREAM) -> StreamStats:
        return cls(
            np.zeros(motion_dim, np.float32),
            np.ones(motion_dim, np.float32),
            np.zeros(audio_dim, np.float32),
            np.ones(audio_dim, np.float32),
        )

    @classmethod
    def from_any(cls, stats: Any) -> StreamStats:
        """A StreamStats, a dict (clips.load_stats / model.pt 'stats'), or a stats.npz / corpus folder."""
        if isinstance(stats, StreamStats):
            return stats
        src = None
        if isinstance(stats, (str, Path)):
            src = Path(stats)
            path = src / "stats.npz" if src.is_dir() else src
            if not path.is_file():
                raise DataError(path, "stats file not found")
            with np.load(path) as z:
                stats = {k: z[k] for k in z.files}
        if not isinstance(stats, Mapping):
            raise ConfigError(
                f"stats must be a StreamStats, a dict or a stats.npz path, got {type(stats).__name__}"
            )
        keys = ("motion_mean", "motion_std", "audio_mean", "audio_std")
        missing = [k for k in keys if k not in stats]
        if missing:
            raise DataError(src, f"normalisation stats lack {missing}")
        arrs = {}
        for k in keys:
            v = stats[k]
            v = v.detach().cpu().numpy() if isinstance(v, Tensor) else np.asarray(v)
            v = v.astype(np.float32).reshape(-1)
            if not np.isfinite(v).all() or (k.endswith("_std") and (v <= 0).any()):
                raise DataError(src, f"normalisation stats {k} have NaN/Inf or non-positive std")
            arrs[k] = v
        return cls(**arrs)


# ----- generator -----------------------------------------------------------------------------------
class StreamingGenerator:
    """Streams motion chunk by chunk from two audio feature streams.

    Args:
        model: a :class:`~proact.motion.dit.DiT` or :class:`~proact.motion.controlnet.ControlNetDiT`
            (anything with ``velocity_fn(audio, ...)`` and ``cfg``).
        motion_format: the :class:`~proact.motion.representation.MotionFormat` of the output
            (kept for decoding; may be None).
        stats: normalisation statistics (see :meth:`StreamStats.from_any`); None = identity.
        window, overlap: window n and cached overlap l; each chunk emits n - l frames.
        steps: solver steps (Euler for ``sampler="flow"``, DDIM for ``sampler="ddim"``).
        text_encoder: a :mod:`proact.motion.text` encoder, needed for string intentions.
        control_until: with an intention, solver steps at flow time >= this run the base alone
            (see :meth:`ControlNetDiT.velocity_fn`); 1.0 keeps the branch on throughout.
        guidance, guidance_until: classifier-free guidance weight on the intention (1 = none)
            and the flow time from which steps run unguided (see :meth:`ControlNetDiT.velocity_fn`;
            needs a ControlNet trained with caption dropout).
        audio_guidance, audio_guidance_until: classifier-free guidance on the audio for chunks
            without an intention, and the flow time from which steps run unguided (see
            :mod:`proact.motion.audio_guidance`; needs a backbone trained with audio dropout).
            :func:`proact.inference.load_generator` takes them from the checkpoint.
        dtype: the network's dtype (``fp32``, ``bf16``, ``fp16``, a torch dtype, or ``auto``,
            see :func:`resolve_dtype`); the model is cast to it in place.
        budget_s: per-chunk budget the monitor counts against (default the chunk's duration).
        graphs: ``"auto"``, True or False: run each chunk through the static-buffer runner, by
            CUDA-graph replay on a CUDA device (see module docstring; flow sampler only).
        compile: ``torch.compile`` the per-step networks (:mod:`proact.motion.compiled`); the
            first chunk of each variant compiles it (tens of seconds on a CPU) and is held
            against eager. Not with ``graphs``.
        seam_blend: frames over which a chunk's offset from the cached motion's continuation
            decays (:mod:`proact.motion.seam_blend`; 0 = off); the cache keeps the blended
            frames, as emitted.
    """

    #: the feature record the model was trained on, and where it was loaded from
    #: (:func:`proact.inference.load_generator` sets both; the runtime checks the first)
    features: dict | None = None
    checkpoint: str | None = None

    def __init__(
        self,
        model: Any,
        motion_format: Any = None,
        stats: Any = None,
        window: int = DEFAULT_WINDOW,
        overlap: int = DEFAULT_OVERLAP,
        steps: int = DEFAULT_FLOW_STEPS,
        *,
        clamp: str = "clean",
        sampler: str = "flow",
        diffusion: Mapping[str, Any] | None = None,
        text_encoder: Any = None,
        seed: int = 0,
        device: str | torch.device = "cpu",
        dtype: torch.dtype | str = torch.float32,
        budget_s: float | None = None,
        initial: str = "free",
        control_ramp_chunks: int = 0,
        control_until: float = 1.0,
        guidance: float = 1.0,
        guidance_until: float = 1.0,
        audio_guidance: float = 1.0,
        audio_guidance_until: float = 1.0,
        graphs: bool | str = "auto",
        compile: bool = False,
        seam_blend: int = 0,
    ) -> None:
        if not 0 <= overlap < window:
            raise ConfigError(
                f"StreamingGenerator: need 0 <= overlap < window, got overlap={overlap}, window={window}"
            )
        if sampler not in ("flow", "ddim"):
            raise ConfigError(f"StreamingGenerator: sampler must be 'flow' or 'ddim', got {sampler!r}")
        if initial not in ("free", "rest"):
            raise ConfigError(f"StreamingGenerator: initial must be 'free' or 'rest', got {initial!r}")
        self.device, self.dtype = torch.device(device), resolve_dtype(dtype, device)
        # the network runs in self.dtype (cast in place: a generator owns its model); the
        # solver state, the cache and the output stay fp32
        self.model = model.to(device=self.device, dtype=self.dtype).eval()
        # a network whose own config names its sizes otherwise (the authors' released model,
        # proact.motion.official) gives the stream's view: max_len, motion_dim, audio_dim (both streams)
        self.cfg = getattr(model, "stream_cfg", model.cfg)
        if window > self.cfg.max_len:
            raise ConfigError(
                f"StreamingGenerator: window {window} exceeds the model's max_len {self.cfg.max_len}"
            )
        self.motion_format = motion_format
        self.stats = (
            StreamStats.from_any(stats)
            if stats is not None
            else StreamStats.identity(self.cfg.motion_dim, self.cfg.audio_dim)
        )
        if (
            self.stats.motion_mean.shape[0] != self.cfg.motion_dim
            or self.stats.audio_mean.shape[0] != self.cfg.audio_dim
        ):
            raise ConfigError(
                f"StreamingGenerator: stats have motion {self.stats.motion_mean.shape[0]} / audio "
                f"{self.stats.audio_mean.shape[0]} dims, the model expects {self.cfg.motion_dim} / {self.cfg.audio_dim}"
            )
        self.window, self.overlap, self.new = int(window), int(overlap), int(window - overlap)
        self.steps, self.clamp, self.sampler = int(steps), clamp, sampler
        self.diffusion = dict(diffusion or {})
        self.text_encoder = text_encoder
        self.seed = int(seed)
        self.initial = initial
        self.control_ramp_chunks = int(control_ramp_chunks)
        self.seam_blend = check_seam_blend(seam_blend)
        self._set_control(control_until, (guidance, guidance_until), (audio_guidance, audio_guidance_until))
        self.monitor = DeadlineMonitor(float(budget_s) if budget_s is not None else self.new / FPS)
        self._set_acceleration(graphs, compile)
        self._t = {
            k: torch.as_tensor(getattr(self.stats, k), device=self.device)
            for k in ("motion_mean", "motion_std", "audio_mean", "audio_std")
        }
        self._text_ctx_cache: dict[str, Tensor] = {}
        self._deadline: float | FixedJump | None = None
        self.last_steps = self.steps  # solver steps the last chunk ran (fewer: it was hurried)
        self.reset()

    def _set_control(
        self, control_until: float, text: tuple[float, float], audio: tuple[float, float]
    ) -> None:
        """The ControlNet's flow-time cut-off and the classifier-free guidance (weight, until)
        on the intention and on the audio (checked)."""
        guidance, guidance_until = text
        self.audio_guidance, self.audio_guidance_until = check_audio_guidance(*audio)
        if not 0.0 < float(control_until) <= 1.0:
            raise ConfigError(f"StreamingGenerator: control_until must be in (0, 1], got {control_until}")
        self.control_until = float(control_until)
        if not 0.0 < float(guidance_until) <= 1.0:
            raise ConfigError(f"StreamingGenerator: guidance_until must be in (0, 1], got {guidance_until}")
        if float(guidance) <= 0.0:
            raise ConfigError(f"StreamingGenerator: guidance must be > 0, got {guidance}")
        self.guidance, self.guidance_until = float(guidance), float(guidance_until)

    def _set_acceleration(self, graphs: bool | str, compile: bool) -> None:
        """The static-buffer runner (CUDA graphs) or ``torch.compile``, never both."""
        # compile replaces the CUDA graphs that "auto" would pick on a GPU
        self.graphs = False if compile and graphs == "auto" else self._resolve_graphs(graphs)
        self._runner: StaticChunkRunner | None = None
        self._compiled: CompiledCheck | None = None
        if compile:
            if self.graphs:
                raise ConfigError(
                    "StreamingGenerator: compile=True and graphs are exclusive (pass graphs=False)"
                )
            compile_step_networks(self.model, mode="reduce-overhead" if self.device.type == "cuda" else None)
            self._compiled = CompiledCheck(self.model, graph_tolerance(self.dtype))
        if self.graphs:
            self._runner = StaticChunkRunner(
                self._chunk_body,
                self.device,
                capture=self.device.type == "cuda",
                fingerprint=lambda: weights_fingerprint(self.model),
                pin=getattr(self.model, "cached_tensors", list),
                tol=graph_tolerance(self.dtype),
            )

    def _resolve_graphs(self, graphs: bool | str) -> bool:
        if graphs == "auto":
            return self.device.type == "cuda" and self.sampler == "flow"
        if not isinstance(graphs, bool):
            raise ConfigError(f"StreamingGenerator: graphs must be 'auto', True or False, got {graphs!r}")
        if graphs and self.sampler != "flow":
            raise ConfigError(
                "StreamingGenerator: graphs=True needs sampler='flow' (DDIM chunks run eagerly)"
            )
        return graphs

    # ----- state ----------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the stream (cache, audio history, pending audio, intention, deadline stats)."""
        self._gen = torch.Generator(device=self.device).manual_seed(self.seed)
        self._audio_hist: Tensor | None = None  # (overlap, 362) normalised
        self._cache: Tensor | None = None  # (overlap, D) normalised, the last emitted frames
        self._pending = ChunkBuffer(self.new)
        self._intent: str | None = None
        self._ctx: Tensor | None = None  # text context of the active (or fading) intention
        self._scale = 0.0
        self.chunk_index = 0
        self.monitor = DeadlineMonitor(self.monitor.budget_s)

    @property
    def intention(self) -> str | None:
        return self._intent

    @property
    def has_controlnet(self) -> bool:
        return hasattr(self.model, "encode_text")

    def set_deadline(self, deadline: float | FixedJump | None) -> None:
        """The ``time.perf_counter()`` by which the next chunk must be done (``None``: none;
        a :class:`~proact.motion.anytime.FixedJump`: every chunk jumps at its step, to
        measure what a hurried chunk costs).

        Only the Euler solver's host loop keeps one (:mod:`proact.motion.anytime`: the last
        step jumps to ``t = 1`` when another step would not fit); DDIM, a CUDA graph or a
        compiled chunk run all their steps."""
        self._deadline = deadline

    def _host_deadline(self) -> StepDeadline | FixedJump | None:
        """The next chunk's deadline; a time is used up by that chunk (a stale one must never
        hurry a later chunk, e.g. an offline ``generate`` after a live run)."""
        deadline, self._deadline = (
            self._deadline,
            (self._deadline if isinstance(self._deadline, FixedJump) else None),
        )
        if deadline is None or self.sampler != "flow":
            return None
        if isinstance(deadline, FixedJump):
            return FixedJump(deadline.at)
        return StepDeadline(deadline)

    def set_intention(self, text: str | None) -> None:
        """Switch the ControlNet branch on with ``text`` (from the next chunk) or off with None."""
        if text is not None and not isinstance(text, str):
            raise ConfigError(f"set_intention takes a string or None, got {type(text).__name__}")
        if text == "":
            text = None
        if text is not None:
            if not self.has_controlnet:
                raise ConfigError(
                    "set_intention: the model has no ControlNet branch (it is an audio-only DiT)"
                )
            self._ctx = self._text_context(text)
        self._intent = text
        if self.control_ramp_chunks <= 0:
            self._scale = 1.0 if text is not None else 0.0
            if text is None:
                self._ctx = None

    @torch.inference_mode()
    def _text_context(self, text: str) -> Tensor:
        if text not in self._text_ctx_cache:
            if self.text_encoder is None:
                raise ConfigError("set_intention: no text_encoder was given to the StreamingGenerator")
            feats, mask = self.text_encoder.encode([text])
            ctx = self.model.encode_text(feats.to(self.device, self.dtype), mask.to(self.device), self.window)
            self._text_ctx_cache[text] = ctx
        return self._text_ctx_cache[text]

    def _advance_ramp(self) -> None:
        if self.control_ramp_chunks <= 0:
            return
        target = 1.0 if self._intent is not None else 0.0
        delta = 1.0 / self.control_ramp_chunks
        self._scale = (
            min(target, self._scale + delta) if target > self._scale else max(target, self._scale - delta)
        )
        if self._scale == 0.0 and self._intent is None:
            self._ctx = None

    # ----- input ----------------------------------------------------------------------------
    def _as_features(self, x: Any, name: str) -> np.ndarray:
        a = x.detach().cpu().numpy() if isinstance(x, Tensor) else np.asarray(x)
        if a.ndim != 2 or a.shape[1] != FEATURES_PER_STREAM:
            raise DataError(None, f"{name} must be (frames, {FEATURES_PER_STREAM}), got {a.shape}")
        if not np.isfinite(a).all():
            raise DataError(None, f"{name} contains NaN/Inf")
        return a.astype(np.float32, copy=False)

    def push(self, audio_agent: Any, audio_user: Any) -> list[np.ndarray]:
        """Feed any number of frames of both streams; returns the chunks that became ready."""
        a = self._as_features(audio_agent, "audio_agent")
        u = self._as_features(audio_user, "audio_user")
        if a.shape[0] != u.shape[0]:
            raise DataError(None, f"audio_agent has {a.shape[0]} frames, audio_user {u.shape[0]}")
        return [self.step(ca, cu) for ca, cu in self._pending.push(a, u)]

    # ----- one chunk --------------------------------------------------------------------------
    def step(self, audio_agent: Any, audio_user: Any) -> np.ndarray:
        """Audio of the next ``new`` frames (new, 181) x 2 -> motion (new, D), denormalised."""
        a = self._as_features(audio_agent, "audio_agent")
        u = self._as_features(audio_user, "audio_user")
        if a.shape[0] != self.new or u.shape[0] != self.new:
            raise DataError(
                None, f"step needs {self.new} frames of each stream, got {a.shape[0]} and {u.shape[0]}"
            )
        audio = torch.as_tensor(np.concatenate([a, u], -1), device=self.device)
        audio = (audio - self._t["audio_mean"]) / self._t["audio_std"]
        hist = (
            self._audio_hist
            if self._audio_hist is not None
            else torch.zeros(self.overlap, audio.shape[1], device=self.device)
        )
        win_audio = torch.cat([hist, audio])[None].to(self.dtype)  # (1, window, 362)
        self._audio_hist = torch.cat([hist, audio])[-self.overlap :] if self.overlap else None
        self._advance_ramp()
        prefix = self._cache
        if prefix is None and self.initial == "rest" and self.overlap:
            prefix = torch.zeros(self.overlap, self.cfg.motion_dim, device=self.device)
        x0 = torch.randn(1, self.window, self.cfg.motion_dim, generator=self._gen, device=self.device)
        ctx, scale = (self._ctx, self._scale) if self._ctx is not None and self._scale > 0 else (None, 0.0)
        # the empty caption's context, fetched here: encoding it inside a graph capture would fail
        null_ctx = self._text_context(NULL_CAPTION) if ctx is not None and self.guidance != 1.0 else None
        job = (x0, win_audio, prefix, ctx, scale, null_ctx)

        t0 = time.perf_counter()
        new_norm = self._generate(*job)
        if prefix is not None and self.overlap:
            new_norm = blend_seam(prefix, new_norm, self.seam_blend)
        self.monitor.record(time.perf_counter() - t0)
        self._cache = (
            torch.cat([self._cache if self._cache is not None else new_norm[:0], new_norm])[-self.overlap :]
            if self.overlap
            else None
        )
        self.chunk_index += 1
        return (new_norm * self._t["motion_std"] + self._t["motion_mean"]).float().cpu().numpy()

    @torch.inference_mode()
    def _generate(
        self,
        x0: Tensor,
        audio: Tensor,
        prefix: Tensor | None,
        ctx: Tensor | None,
        scale: float,
        null_ctx: Tensor | None = None,
    ) -> Tensor:
        """One window -> its new frames (new, D), normalised, float32."""
        if prefix is not None and not self.overlap:
            prefix = None
        variant = "audio" if ctx is None else ("guided" if null_ctx is not None else "control")
        if self._compiled is not None:
            return self._compiled.run(
                (variant, prefix is None),
                self._chunk_body,
                x0,
                audio,
                prefix,
                ctx,
                float(scale) if ctx is not None else None,
                null_ctx,
            )
        if self._runner is None:
            dl = self._host_deadline()
            out = self._chunk_body(
                x0, audio, prefix, ctx, float(scale) if ctx is not None else None, null_ctx, dl
            )
            self.last_steps = self.steps if dl is None else dl.steps_taken(self.steps)
            return out
        return self._runner.run(
            variant,
            dict(
                x0=x0,
                audio=audio,
                prefix=prefix,
                ctx=ctx,
                scale=float(scale) if ctx is not None else None,
                null_ctx=null_ctx,
            ),
        )

    def _chunk_body(
        self,
        x0: Tensor,
        audio: Tensor,
        prefix: Tensor | None,
        ctx: Tensor | None,
        scale: float | Tensor | None,
        null_ctx: Tensor | None,
        deadline: StepDeadline | FixedJump | None = None,
    ) -> Tensor:
        """The chunk itself: x0 (1, window, D) fp32 noise, audio (1, window, 362), prefix (l, D)
        or None, ctx (1, window, W) or None, scale (float or 0-d tensor), null_ctx (1, window, W)
        when guided -> new frames (new, D) fp32. Reads nothing else that changes between chunks
        (the graph runner replays it over static buffers)."""
        if ctx is not None:
            assert scale is not None
            v = self.model.velocity_fn(
                audio,
                text_ctx=ctx,
                control_scale=scale,
                control_until=self.control_until,
                guidance=self.guidance,
                null_ctx=null_ctx,
                guidance_until=self.guidance_until,
            )
        else:
            base = self.model.base if hasattr(self.model, "base") else self.model
            v = (
                base.velocity_fn(audio)
                if self.audio_guidance == 1.0
                else AudioGuidedVelocity(
                    base.velocity_fn, audio, self.audio_guidance, self.audio_guidance_until
                )
            )
        # fp32 state and prefix around a possibly bf16 network: the prepared velocities cast
        # their input, and the sampler accumulates dt * v in fp32
        pre = None if prefix is None else prefix[None].float()
        if self.sampler == "flow":
            from proact.motion.flow import euler_sample

            out = euler_sample(v, x0, steps=self.steps, prefix=pre, clamp=self.clamp, deadline=deadline)
            assert isinstance(out, Tensor)
        else:
            from proact.motion.diffusion import ddim_sample

            out = ddim_sample(v, x0, steps=self.steps, prefix=pre, clamp=self.clamp, **self.diffusion)
        return out[0, self.overlap :].float()

    # ----- whole recordings -------------------------------------------------------------------
    def generate(
        self,
        audio_agent: Any,
        audio_user: Any,
        intentions: Mapping[int, str | None] | None = None,
        progress: bool = False,
    ) -> np.ndarray:
        """Run a whole recorded pair of feature streams (T, 181) x 2 -> motion (T', D).

        T' = (T // new) * new (a trailing partial chunk is not generated). ``intentions``
        maps a chunk index to the intention set before that chunk (None switches it off).
        """
        a = self._as_features(audio_agent, "audio_agent")
        u = self._as_features(audio_user, "audio_user")
        if a.shape[0] != u.shape[0]:
            raise DataError(None, f"audio_agent has {a.shape[0]} frames, audio_user {u.shape[0]}")
        self.reset()
        n = a.shape[0] // self.new
        it = range(n)
        if progress:
            from tqdm import tqdm

            it = tqdm(it, desc="streaming", unit="chunk")
        out = []
        for i in it:
            if intentions and i in intentions:
                self.set_intention(intentions[i])
            out.append(self.step(a[i * self.new : (i + 1) * self.new], u[i * self.new : (i + 1) * self.new]))
        return np.concatenate(out) if out else np.zeros((0, self.cfg.motion_dim), np.float32)


# ----- seam metric ------------------------------------------------------------------------------
def seam_metric(
    motion: Any, chunk: int = DEFAULT_CHUNK_FRAMES, first_boundary: int | None = None, halo: int = 0
) -> dict[str, Any]:
    """Velocity jumps at chunk boundaries vs within chunks.

    ``motion`` (T, J, 3) joint positions or (T, C) any per-frame channels. The jump at frame
    t is max over joints of ||v_t - v_{t-1}|| with v_t = x_{t+1} - x_t, i.e. how abruptly the
    velocity changes there; a seam (a position step or a velocity kink) makes it spike. The two
    jumps touching each boundary transition (last frame of one chunk -> first of the next) are
    boundary jumps, all others within-chunk. Boundaries are at multiples of ``chunk``
    (starting at ``first_boundary``, default ``chunk``). ``halo`` counts the next ``halo``
    frames of each chunk as its boundary too: with a seam blend of ``k`` frames
    (:mod:`proact.motion.seam_blend`) ``halo = k`` scores the largest jump of the whole blend, so
    moving a jump a few frames into the chunk does not pass for removing it.

    Returns boundary_max / boundary_median, within_p99, their ratios and ``ok`` =
    boundary_max <= within_p99 (the issue's criterion).
    """
    x = motion.detach().cpu().numpy() if isinstance(motion, Tensor) else np.asarray(motion, dtype=np.float64)
    if x.ndim == 2:
        x = x[:, :, None]
    if x.ndim != 3:
        raise DataError(None, f"seam_metric: motion must be (T, J, 3) or (T, C), got {x.shape}")
    T = x.shape[0]
    start = chunk if first_boundary is None else int(first_boundary)
    bounds = list(range(start, T - 1, chunk))
    if T < 4 or not bounds:
        raise DataError(None, f"seam_metric: {T} frames hold no interior chunk boundary (chunk={chunk})")
    v = np.diff(x, axis=0)  # v[t] = x[t+1] - x[t]
    jump = np.linalg.norm(np.diff(v, axis=0), axis=-1).max(axis=-1)  # jump[k] at frame k+1
    is_b = np.zeros(jump.shape[0], dtype=bool)
    frames = [[f for f in range(b - 1, b + 1 + int(halo)) if 1 <= f <= jump.shape[0]] for b in bounds]
    for fs in frames:  # transition (b-1 -> b) is v[b-1]; it enters jump at frames b-1 and b
        is_b[[f - 1 for f in fs]] = True
    within = jump[~is_b]
    bj = np.array([max(jump[f - 1] for f in fs) for fs in frames])
    p99 = float(np.percentile(within, 99)) if within.size else float("nan")
    eps = 1e-12
    return dict(
        boundaries=len(bounds),
        boundary_max=float(bj.max()),
        boundary_median=float(np.median(bj)),
        within_p99=p99,
        within_median=float(np.median(within)) if within.size else float("nan"),
        ratio_max=float(bj.max() / max(p99, eps)),
        ratio_median=float(np.median(bj) / max(p99, eps)),
        frac_above_p99=float((bj > p99).mean()),
        ok=bool(bj.max() <= p99),
    )
