"""DDPM training / DDIM sampling baseline on the same DiT backbone (speed and quality comparison).

Discrete steps s = 0..T-1 (T = 1000 by default), x_s = sqrt(abar_s) x + sqrt(1 - abar_s) eps,
cosine (Nichol & Dhariwal) or linear (Ho et al.) beta schedules, epsilon- or v-prediction,
deterministic DDIM sampling (eta = 0) on a sub-grid of ``steps`` steps (200 in the paper's
comparison).

The network is the flow model's :class:`~proact.motion.dit.DiT` unchanged: its time input is
``tau = 1 - s / T`` so that, as in the flow model, 1 means clean. That keeps the clean-prefix
flag (frames ``< prefix_len`` at time 1) meaning the same thing, and the prefix clamp is the
flow sampler's: ``clamp="clean"`` writes the cached frames before every call (training
replaces the prefix with clean data and masks it out of the loss), ``clamp="path"`` puts them
at the current noise level with the chunk's initial noise (EDGE inpainting).

``model_fn(x, tau, prefix_len=None)`` returns the prediction (B, T, D); ``DiT.velocity_fn``
closures work as they are.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import torch
from torch import Tensor

from proact.core.constants import DEFAULT_DDIM_STEPS
from proact.errors import ConfigError
from proact.motion.flow import (
    _check_clamp,
    check_prefix,
    clamp_training_prefix,
    weighted_frame_mean,
)

PREDICTIONS = ("epsilon", "v")
SCHEDULES = ("cosine", "linear")


def alphas_cumprod(num_timesteps: int = 1000, schedule: str = "cosine") -> Tensor:
    """abar_s for s = 0..T-1, float64 (T,)."""
    if num_timesteps < 2:
        raise ConfigError(f"diffusion: num_timesteps must be >= 2, got {num_timesteps}")
    T = num_timesteps
    if schedule == "cosine":
        s = 0.008
        steps = torch.arange(T + 1, dtype=torch.float64) / T
        f = torch.cos((steps + s) / (1 + s) * math.pi / 2) ** 2
        betas = (1 - f[1:] / f[:-1]).clamp(max=0.999)
    elif schedule == "linear":
        scale = 1000.0 / T
        betas = torch.linspace(scale * 1e-4, scale * 0.02, T, dtype=torch.float64)
    else:
        raise ConfigError(f"diffusion: schedule must be one of {SCHEDULES}, got {schedule!r}")
    return torch.cumprod(1 - betas, dim=0)


def model_time(s: Tensor, num_timesteps: int) -> Tensor:
    """Discrete step s -> the DiT's time input (1 = clean)."""
    return 1.0 - s.float() / num_timesteps


def _check_prediction(prediction: str) -> None:
    if prediction not in PREDICTIONS:
        raise ConfigError(f"diffusion: prediction must be one of {PREDICTIONS}, got {prediction!r}")


def ddpm_loss(
    model_fn: Callable[..., Tensor],
    x1: Tensor,
    *cond: Any,
    prefix_len: Tensor | int | None = None,
    num_timesteps: int = 1000,
    schedule: str = "cosine",
    prediction: str = "epsilon",
    clamp: str = "clean",
    generator: torch.Generator | None = None,
    s: Tensor | None = None,
    noise: Tensor | None = None,
    **cond_kwargs: Any,
) -> Tensor:
    """Simple DDPM loss ||f(x_s, tau) - target||^2 over the supervised frames.

    x1 (B, T, D) clean motion; s (B,) integer steps (default uniform); target eps or
    v = sqrt(abar) eps - sqrt(1 - abar) x1.
    """
    _check_prediction(prediction)
    _check_clamp(clamp)
    B, T, _ = x1.shape
    abar = alphas_cumprod(num_timesteps, schedule).to(x1.device)
    if s is None:
        s = torch.randint(0, num_timesteps, (B,), device=x1.device, generator=generator)
    if noise is None:
        noise = torch.randn(x1.shape, device=x1.device, dtype=x1.dtype, generator=generator)
    a = abar[s].to(x1.dtype)[:, None, None]
    xs = a.sqrt() * x1 + (1 - a).sqrt() * noise
    target = noise if prediction == "epsilon" else a.sqrt() * noise - (1 - a).sqrt() * x1
    weight = torch.ones(B, T, device=x1.device, dtype=x1.dtype)
    xs, weight, kwargs, _ = clamp_training_prefix(xs, x1, weight, prefix_len, clamp, cond_kwargs)
    out = model_fn(xs, model_time(s, num_timesteps), *cond, **kwargs)
    if out.shape != x1.shape:
        raise ConfigError(f"ddpm_loss: model returned {tuple(out.shape)} for motion {tuple(x1.shape)}")
    err = (out.float() - target.float()).pow(2).mean(-1)
    return weighted_frame_mean(err, weight)


def ddim_timesteps(steps: int, num_timesteps: int) -> list[int]:
    """Descending sub-grid of ``steps`` distinct steps from T-1 to 0."""
    if not 1 <= steps <= num_timesteps:
        raise ConfigError(f"ddim: steps must be in [1, {num_timesteps}], got {steps}")
    grid = torch.linspace(num_timesteps - 1, 0, steps).round().long().tolist()
    return [int(g) for g in grid]


@torch.no_grad()
def ddim_sample(
    model_fn: Callable[..., Tensor],
    xT: Tensor,
    steps: int = DEFAULT_DDIM_STEPS,
    prefix: Tensor | None = None,
    num_timesteps: int = 1000,
    schedule: str = "cosine",
    prediction: str = "epsilon",
    clamp: str = "clean",
    clip_x0: float | None = None,
) -> Tensor:
    """Deterministic DDIM from noise xT (B, T, D) with an optional cached prefix (B, l, D)."""
    _check_prediction(prediction)
    _check_clamp(clamp)
    B, T, D = xT.shape
    checked, l = check_prefix(prefix, xT, "ddim_sample")
    pre: Tensor = checked if checked is not None else xT[:, :0]
    abar = alphas_cumprod(num_timesteps, schedule).tolist()  # python floats: no per-step syncs
    grid = ddim_timesteps(steps, num_timesteps)
    # built on the device by arithmetic (no host->device copy: the loop can be graph-captured)
    taus = 1.0 - torch.linspace(num_timesteps - 1, 0, steps, device=xT.device).round() / num_timesteps
    x = xT.clone()
    clean_l = l if (l and clamp == "clean") else None
    fn: Any = model_fn  # a plain callable, or a prepared velocity with the grid interface
    gridded = hasattr(fn, "bind_grid")  # prepared DiT velocities: cached time tables
    if gridded:
        fn.bind_grid(taus, clean_l, key=("ddim", steps, num_timesteps), prefix=pre if clean_l else None)
    for k, s in enumerate(grid):
        a = abar[s]
        a_prev = abar[grid[k + 1]] if k + 1 < len(grid) else 1.0
        if l:
            x[:, :l] = pre if clamp == "clean" else math.sqrt(a) * pre + math.sqrt(1 - a) * xT[:, :l]
        out = (fn.step(x, k) if gridded else fn(x, taus[k].expand(B), prefix_len=clean_l)).to(x.dtype)
        if prediction == "epsilon":
            eps = out
            x0 = (x - math.sqrt(1 - a) * eps) / math.sqrt(a)
        else:
            x0 = math.sqrt(a) * x - math.sqrt(1 - a) * out
            eps = math.sqrt(1 - a) * x + math.sqrt(a) * out
        if clip_x0 is not None:
            x0 = x0.clamp(-clip_x0, clip_x0)
        x = math.sqrt(a_prev) * x0 + math.sqrt(1 - a_prev) * eps
    if l:
        x[:, :l] = pre
    return x
