"""Static-buffer chunk runner: one chunk's whole computation replayed as a CUDA graph.

A streaming chunk at batch 1 is thousands of small kernels (about 7.6k for the paper preset's
50 steps), so on a GPU its time is the host's launch overhead, not arithmetic. A CUDA graph
records those launches once and replays them in one call; a graph reads its inputs from fixed
addresses, so every input lives in a *static buffer* that each chunk ``copy_``s (tensors) or
``fill_``s (floats) before the replay.

:class:`StaticChunkRunner` runs a chunk function ``body(**buffers) -> Tensor`` that way. One
graph per *variant*: the caller's key (e.g. audio-only / ControlNet / guided) plus the shapes
and dtypes of the inputs (the first chunk, which has no prefix, is its own variant). With
``capture=False`` (the CPU) it runs the very same static-buffer path eagerly, so a test can
hold it bit for bit against the plain call.

What a graph reads by address but does not own: the model's weights and its inference caches
(time tables, the ControlNet's stacked weights). The runner keeps the cached tensors alive
(``pin``) and drops every graph when a weight changes (``fingerprint``), so a rebuilt cache or
a state-dict load never leaves a graph reading freed or stale memory.

When a variant's graph is built, its first replay is held against the eager result on the same
buffers (``rtol``/``atol``, scaled by the output's magnitude); a mismatch raises
:class:`~proact.errors.GraphMismatchError` naming the variant.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Mapping
from dataclasses import dataclass, field
from typing import Any, cast

import torch
from torch import Tensor

from proact.errors import ConfigError, GraphMismatchError

Inputs = Mapping[str, "Tensor | float | None"]


def graph_tolerance(dtype: torch.dtype) -> float:
    """Max |graph - eager| / max(1, max |eager|) accepted at build time for a network in ``dtype``.

    Replay runs the kernels eager ran; the margin covers kernels whose reduction order may
    differ under capture (bf16/fp16 round at about 4e-3 per operation, 50 steps deep)."""
    return 1e-4 if dtype == torch.float32 else 3e-2


@dataclass
class _Variant:
    buffers: dict[str, Tensor | None]
    graph: Any = None  # torch.cuda.CUDAGraph once captured
    out: Tensor | None = None  # the graph's output buffer
    pinned: list[Tensor] = field(default_factory=list)
    max_err: float | None = None  # graph vs eager at build time


def _signature(inputs: Inputs) -> tuple:
    sig: list[tuple[Any, ...]] = []
    for name in sorted(inputs):
        v = inputs[name]
        if v is None:
            sig.append((name, None))
        elif isinstance(v, Tensor):
            sig.append((name, tuple(v.shape), v.dtype, v.device))
        else:
            sig.append((name, "float"))
    return tuple(sig)


class StaticChunkRunner:
    """Runs ``body`` over static input buffers; on CUDA (``capture=True``) by graph replay.

    Args:
        body: the chunk, ``body(**buffers) -> Tensor``; it must read its inputs only from the
            buffers it is given (floats arrive as 0-d float32 tensors).
        device: where the buffers live.
        capture: record a CUDA graph per variant (needs a CUDA device); False runs the same
            static-buffer path eagerly.
        fingerprint: a cheap host-side key of the weights (version counters, addresses); a
            change drops every graph so the next chunk rebuilds it.
        pin: the tensors a graph reads by address from caches it does not own (called right
            after a capture; they are kept until the graph is dropped).
        tol: see :func:`graph_tolerance`.
        warmup: eager runs on a side stream before a capture (fills the caches, picks the
            cuBLAS algorithms).
    """

    def __init__(
        self,
        body: Callable[..., Tensor],
        device: str | torch.device,
        *,
        capture: bool,
        fingerprint: Callable[[], Hashable] = lambda: None,
        pin: Callable[[], list[Tensor]] = list,
        tol: float = 1e-4,
        warmup: int = 2,
    ) -> None:
        self.body, self.device, self.capture = body, torch.device(device), bool(capture)
        if self.capture and self.device.type != "cuda":
            raise ConfigError(f"StaticChunkRunner: graph capture needs a CUDA device, got {self.device}")
        self.fingerprint, self.pin, self.tol, self.warmup = fingerprint, pin, float(tol), int(warmup)
        self.variants: dict[Hashable, _Variant] = {}
        self._weights_key: Hashable = None
        self.builds = 0  # graphs captured (tests and benchmarks read it)

    def run(self, key: Hashable, inputs: Inputs) -> Tensor:
        """Copy ``inputs`` into the variant's buffers and run it; returns a fresh output tensor."""
        wk = self.fingerprint()
        if wk != self._weights_key:
            self.variants.clear()  # graphs of other weights (or of caches since rebuilt)
            self._weights_key = wk
        vkey = (key, _signature(inputs))
        var = self.variants.get(vkey)
        if var is None:
            var = self.variants[vkey] = _Variant(self._new_buffers(inputs))
        else:
            self._fill(var.buffers, inputs)
        if not self.capture:
            return self.body(**var.buffers)
        if var.graph is None:
            self._build(var, key)
        assert var.graph is not None and var.out is not None
        var.graph.replay()
        return var.out.clone()

    # ----- buffers -----------------------------------------------------------------------------
    def _new_buffers(self, inputs: Inputs) -> dict[str, Tensor | None]:
        bufs: dict[str, Tensor | None] = {}
        for name, v in inputs.items():
            if v is None:
                bufs[name] = None
            elif isinstance(v, Tensor):
                bufs[name] = v.detach().to(self.device).clone()
            else:
                bufs[name] = torch.full((), float(v), dtype=torch.float32, device=self.device)
        return bufs

    @staticmethod
    def _fill(bufs: dict[str, Tensor | None], inputs: Inputs) -> None:
        for name, v in inputs.items():
            b = bufs[name]
            if b is None:
                continue
            if isinstance(v, Tensor):
                b.copy_(v)
            else:  # a kernel, not a host->device copy: legal beside a capture, no sync
                # a float: the variant's signature puts None exactly where its buffer is None
                b.fill_(float(cast(float, v)))

    # ----- capture -----------------------------------------------------------------------------
    def _build(self, var: _Variant, key: Hashable) -> None:
        s = torch.cuda.Stream(self.device)
        s.wait_stream(torch.cuda.current_stream(self.device))
        ref: Tensor | None = None
        with torch.cuda.stream(s):
            for _ in range(max(1, self.warmup)):
                ref = self.body(**var.buffers)
        torch.cuda.current_stream(self.device).wait_stream(s)
        assert ref is not None
        ref = ref.clone()
        graph = torch.cuda.CUDAGraph()
        # thread_local: a realtime generator captures in its worker while the caller's thread
        # keeps launching its own (hold-frame) kernels
        with torch.cuda.graph(graph, capture_error_mode="thread_local"):
            out = self.body(**var.buffers)
        graph.replay()
        torch.cuda.synchronize(self.device)
        err = float((out.float() - ref.float()).abs().max()) if out.numel() else 0.0
        scale = max(1.0, float(ref.float().abs().max()) if ref.numel() else 0.0)
        if not err <= self.tol * scale:  # also catches NaN
            raise GraphMismatchError(
                f"CUDA graph of variant {key!r} differs from eager by {err:.3g} (tolerance {self.tol * scale:.3g})"
            )
        var.graph, var.out, var.max_err = graph, out, err
        var.pinned = list(self.pin())
        self.builds += 1


def weights_fingerprint(model: torch.nn.Module) -> tuple:
    """Host-side key of ``model``'s parameters and buffers: version counters (in-place updates,
    optimiser steps, ``load_state_dict``), addresses (``.to()``, replaced tensors) and dtypes."""
    ts = [*model.parameters(), *model.buffers()]
    # an inference tensor has no version counter and cannot be changed in place outside
    # inference mode: its address and dtype identify it
    return tuple((0 if t.is_inference() else t._version, t.data_ptr(), t.dtype) for t in ts)
