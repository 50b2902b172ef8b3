"""The release's flow-matching sampler (``fm_sample_loop`` in src/motion/ddpm/flow_matching_new.py
of ProActRobot/ProAct-Official, commit 6b3affcc), for :mod:`proact.motion.official.model`.

Euler from noise (t = 0) to data (t = 1) in n steps: t_i = i / n, the network sees the
integer step round(t_i (n_timestep - 1)) (clamped to the grid), x <- x + v / n. With
guidance w != 1 the velocity is v_0 + w (v_1 - v_0), v_0 with the audio replaced by the
learned nulls. With a batch of consecutive windows the first half of window b + 1 is
overwritten by the second half of window b after every step but the last (their "edge
stitching"). The result is smoothed along time by a Gaussian of sigma 1 over 9 taps,
normalised, with replicated edges.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
import torch.nn.functional as F
from torch import Tensor

Velocity = Callable[[Tensor, Tensor, bool], Tensor]  # (x, steps, keep_audio) -> v


def step_index(t: float, batch: int, n_timestep: int, device: torch.device) -> Tensor:
    """(batch,) integer steps of flow time t, float32 as the release computes them."""
    tt = torch.full((batch,), float(t), device=device)
    return torch.round(tt * (n_timestep - 1)).long().clamp(0, n_timestep - 1)


def gaussian_smooth(x: Tensor, taps: int = 9, sigma: float = 1.0) -> Tensor:
    """x (B, T, D) convolved along T with exp(-k^2 / 2 sigma^2) / sum, k = -(taps-1)/2 ... ."""
    k = torch.arange(taps, device=x.device, dtype=x.dtype) - (taps - 1) / 2
    w = torch.exp(-0.5 * (k / sigma) ** 2)
    w = (w / (w.sum() + 1e-12)).view(1, 1, taps)
    B, T, D = x.shape
    flat = F.pad(x.transpose(1, 2).reshape(B * D, 1, T), (taps // 2, taps // 2), mode="replicate")
    return F.conv1d(flat, w).reshape(B, D, T).transpose(1, 2)


def official_sample(velocity: Velocity, noise: Tensor, steps: int = 50, n_timestep: int = 1000,
                    guidance: float = 1.0, stitch: bool = True, smooth: bool = True) -> Tensor:
    """Sample from ``noise`` (B, T, D); see the module docstring for the maths."""
    x, B = noise, noise.shape[0]
    half, dt = noise.shape[1] // 2, 1.0 / steps
    for i in range(steps):
        s = step_index(i * dt, B, n_timestep, noise.device)
        v = velocity(x, s, True)
        if guidance != 1.0:
            v0 = velocity(x, s, False)
            v = v0 + (v - v0) * guidance
        x = x + dt * v
        if stitch and B > 1 and i < steps - 1:
            x = x.clone()
            x[1:, :half] = x[:-1, half:]
    return gaussian_smooth(x) if smooth else x
