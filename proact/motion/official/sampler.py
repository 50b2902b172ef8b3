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


def official_sample(
    velocity: Velocity,
    noise: Tensor,
    steps: int = 50,
    n_timestep: int = 1000,
    guidance: float = 1.0,
    stitch: bool = True,
    smooth: bool = True,
) -> Tensor:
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


def release_stream_window(
    velocity: Velocity, noise: Tensor, prior: Tensor | None, steps: int = 50, n_timestep: int = 1000
) -> tuple[Tensor, Tensor]:
    """One window of the release's server path (``fm_sample_loop_streaming``): returns the
    smoothed window (1, T, D) and its trajectory (steps + 1, T, D).

    ``prior`` (>= 2, l, D): the previous window's trajectory over the l cached frames. They
    start at prior[0], get zero velocity, and after step i are reset to prior[min(i + 1,
    len(prior) - 1)]: the prefix follows its own earlier path to the clean frames, the
    rest of the window is integrated beside it. No guidance (the server's ``is_cfg`` is off).
    """
    x = noise.clone()
    prefix = prior if prior is not None and prior.shape[1] else None  # None: no cached frames
    l = 0 if prefix is None else prefix.shape[1]
    if prefix is not None:
        x[0, :l] = prefix[0]
    traj, dt = [x.clone()], 1.0 / steps
    for i in range(steps):
        v = velocity(x, step_index(i * dt, 1, n_timestep, noise.device), True)
        if l:
            v = v.clone()
            v[:, :l] = 0.0
        x = x + dt * v
        if prefix is not None:
            x[0, :l] = prefix[min(i + 1, prefix.shape[0] - 1)]
        traj.append(x.clone())
    return gaussian_smooth(x), torch.stack(traj).squeeze(1)


class ReleaseServerStream:
    """The release's server loop around :func:`release_stream_window`
    (``server_generate_diffusion_with_recurrent_text_instruction`` without text, and
    ``render_sample_streaming_g1``): each call takes the new audio frames (1, n, 2A) of one
    window, prepends the last ``window - n`` cached audio frames (zeros before there are any;
    the first cached frame repeated when too few), samples the whole window with the cached
    trajectory as the prior, and returns the n new frames; the caches grow by the new frames.
    The server's ``smooth_transition_tensor`` output blending is not reproduced.
    """

    def __init__(
        self,
        velocity_for: Callable[[Tensor], Velocity],
        window: int,
        motion_dim: int,
        steps: int = 50,
        seed: int = 0,
    ) -> None:
        self.velocity_for, self.window, self.motion_dim, self.steps = velocity_for, window, motion_dim, steps
        self.gen = torch.Generator().manual_seed(seed)
        self.audio: Tensor | None = None
        self.traj: Tensor | None = None

    @staticmethod
    def _last(x: Tensor, n: int, dim: int) -> Tensor:
        if x.shape[dim] >= n:
            return x.narrow(dim, x.shape[dim] - n, n)
        first = x.narrow(dim, 0, 1)
        return torch.cat(
            [first.expand(*[n - x.shape[dim] if d == dim else -1 for d in range(x.dim())]), x], dim
        )

    def step(self, audio_new: Tensor) -> Tensor:
        n = audio_new.shape[1]
        l = self.window - n
        if l < 0:
            raise ValueError(f"a window of {n} new frames exceeds the model's {self.window}")
        if self.audio is None or self.traj is None:  # the first window (both caches start together)
            audio = torch.cat([audio_new.new_zeros(1, l, audio_new.shape[2]), audio_new], 1)
            prior = None
        else:
            audio = torch.cat([self._last(self.audio, l, 1), audio_new], 1)
            prior = self._last(self.traj, l, 1) if l else None
        noise = torch.randn(1, self.window, self.motion_dim, generator=self.gen)
        out, traj = release_stream_window(self.velocity_for(audio), noise, prior, self.steps)
        self.audio = audio_new if self.audio is None else torch.cat([self.audio, audio_new], 1)
        new_traj = traj[:, l:]
        self.traj = new_traj if self.traj is None else torch.cat([self.traj, new_traj], 1)
        return out[0, l:]
