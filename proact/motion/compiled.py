"""``torch.compile`` of the per-step networks of a streaming generator, held against eager.

On the CPU a streaming chunk of the small preset is 50 solver steps of a 1.8 M-parameter DiT
at batch 1: its time is mostly per-operator overhead, which inductor's fused kernels can
remove. Whether they do depends on the machine: alone, on the 2-core test machine, a 0.5 s
chunk took 92 ms compiled against 168 ms eager, but in the live loop there it was slower
(``experiments/live/README.md``). Measure with ``python -m proact.eval speed
suite=generator compile=true`` and ``experiments/live/latency.py compile=true``. What is compiled is what
the prepared samplers call once per step: the backbone's ``forward_prepared`` (the first chunk,
no cached prefix), its ``forward_new`` (the new frames over the cached prefix's keys and
values) and the ControlNet's ``forward_fused``. Shapes are static (``dynamic=False``): one
chunk size per stream, so each variant compiles once, on its first chunk.

A compiled kernel may order a reduction differently from eager, so :class:`CompiledCheck`
holds the first chunk of each variant against the eager computation on the same inputs; a
difference above the dtype's tolerance raises :class:`~proact.errors.GraphMismatchError`
naming the variant, as the CUDA-graph runner does.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from typing import Any

import torch
from torch import Tensor

from proact.errors import GraphMismatchError

#: (owner attribute path, method) pairs the prepared samplers call once per solver step
STEP_NETWORKS: tuple[tuple[str, str], ...] = (
    ("base", "forward_new"),
    ("base", "forward_prepared"),
    ("", "forward_new"),
    ("", "forward_prepared"),
    ("", "forward_fused"),
)


def _owners(model: torch.nn.Module) -> dict[str, Any]:
    base = getattr(model, "base", None)
    return {"": model, "base": base} if base is not None else {"": model}


def compile_step_networks(model: torch.nn.Module, mode: str | None = None) -> list[str]:
    """Replace the per-step methods of ``model`` (and of its ``base``, for a ControlNet) by
    compiled ones, in place, on the instance -> the names compiled (``"base.forward_new"``).

    Undone by :func:`uncompiled` for the eager reference."""
    done = []
    for where, name in STEP_NETWORKS:
        owner = _owners(model).get(where)
        if owner is None or not hasattr(type(owner), name) or name in vars(owner):
            continue
        setattr(owner, name, torch.compile(getattr(owner, name), mode=mode, dynamic=False))
        done.append(f"{where}.{name}" if where else name)
    return done


class uncompiled:  # noqa: N801 - a context manager used as ``with uncompiled(model):``
    """Within the block the model runs its eager methods (the compiled ones are set aside)."""

    def __init__(self, model: torch.nn.Module) -> None:
        self.model = model
        self.saved: list[tuple[Any, str, Any]] = []

    def __enter__(self) -> torch.nn.Module:
        for owner in _owners(self.model).values():
            for _, name in STEP_NETWORKS:
                if name in vars(owner):
                    self.saved.append((owner, name, vars(owner)[name]))
                    delattr(owner, name)
        return self.model

    def __exit__(self, *exc: object) -> None:
        for owner, name, fn in self.saved:
            setattr(owner, name, fn)
        self.saved.clear()


class CompiledCheck:
    """Runs a chunk through the compiled model; the first chunk of every variant is also run
    eagerly and compared (largest |compiled - eager| / max(1, max |eager|) <= ``tol``)."""

    def __init__(self, model: torch.nn.Module, tol: float) -> None:
        self.model, self.tol = model, float(tol)
        self.max_err: dict[Hashable, float] = {}

    def run(self, variant: Hashable, body: Callable[..., Tensor], *args: Any) -> Tensor:
        out = body(*args)
        if variant not in self.max_err:
            with uncompiled(self.model):
                ref = body(*args)
            err = float((out.float() - ref.float()).abs().max()) / max(1.0, float(ref.float().abs().max()))
            self.max_err[variant] = err
            if not err <= self.tol:  # also catches NaN
                raise GraphMismatchError(
                    f"compiled chunk variant {variant!r} differs from eager by {err:.3g} "
                    f"(relative, tolerance {self.tol:.3g}); run with compile=false"
                )
        return out
