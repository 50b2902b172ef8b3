"""Conditional flow matching (CondOT path), its loss, and an Euler sampler with prefix clamp.

Conventions: flow time t in [0, 1], x_0 ~ N(0, I) noise at t = 0, x_1 = data at t = 1,
path x_t = t x_1 + (1 - t) x_0, target velocity x_1 - x_0 (paper Eq. 3).

Overlap-and-cache prefix clamp. Two modes, both overwrite the first l frames before every
model call and set them to the cached frames exactly at the end:

* ``clamp="clean"`` (default): the prefix is overwritten with the *clean* cached frames at
  every step and flagged to the network as clean (its per-frame flow time is 1, see
  ``prefix_len`` in :class:`proact.motion.dit.DiT`). Training matches it exactly:
  :func:`cfm_loss` replaces a random prefix of x_t with the clean x_1 frames, flags it, and
  masks the loss to the non-prefix frames (there is nothing to learn on known frames). The
  network therefore sees the true previous motion at every noise level, which is what makes
  chunk boundaries continuous.
* ``clamp="path"``: EDGE-style inpainting (REFERENCE section 4): before the call at time t,
  x[:, :l] = (1 - t) x0[:, :l] + t * prefix, i.e. the prefix is put on its own straight path
  with the chunk's initial noise. Training needs no change for this mode (the prefix then
  looks like any other frames); ``cfm_loss(..., clamp="path")`` is plain CFM.

``v_fn(x, t, prefix_len=None)`` is any velocity callable: x (B, T, D), t (B,) -> (B, T, D).
Objects with ``bind_grid(ts, prefix_len)`` and ``step(x, k)`` (what ``DiT.velocity_fn``
returns) are driven through that interface instead, so that per-step work that depends only
on the grid is precomputed.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch
from torch import Tensor

from proact.core.constants import DEFAULT_FLOW_STEPS
from proact.errors import ConfigError
from proact.motion.anytime import FixedJump, StepDeadline

VelocityFn = Callable[..., Tensor]
CLAMP_MODES = ("clean", "path")
TIME_SAMPLINGS = ("uniform", "logit_normal")
SMOOTH_SPACES = ("x1", "v")


def sample_flow_time(
    batch: int,
    device: torch.device,
    sampling: str = "uniform",
    loc: float = 0.0,
    scale: float = 1.0,
    generator: torch.Generator | None = None,
    uniform_mix: float = 0.0,
) -> Tensor:
    """Training flow times (B,): ``uniform`` U[0, 1], or ``logit_normal`` sigmoid(loc + scale * N(0, 1))
    (SD3's rectified-flow sampling; loc > 0 moves the mass toward the data end t = 1, loc < 0
    toward the noise end). ``uniform_mix`` in [0, 1]: that fraction of the samples (on
    average) is drawn from U[0, 1] instead, so every flow time keeps some training."""
    if not 0.0 <= uniform_mix <= 1.0:
        raise ConfigError(f"time uniform_mix must be in [0, 1], got {uniform_mix}")
    if sampling == "uniform":
        return torch.rand(batch, device=device, generator=generator)
    if sampling == "logit_normal":
        if scale <= 0:
            raise ConfigError(f"logit_normal time sampling needs scale > 0, got {scale}")
        z = torch.randn(batch, device=device, generator=generator)
        t = torch.sigmoid(loc + scale * z)
        if uniform_mix > 0:
            u = torch.rand(batch, device=device, generator=generator)
            pick = torch.rand(batch, device=device, generator=generator) < uniform_mix
            t = torch.where(pick, u, t)
        return t
    raise ConfigError(f"time sampling must be one of {TIME_SAMPLINGS}, got {sampling!r}")


def cond_ot_path(x0: Tensor, x1: Tensor, t: Tensor) -> tuple[Tensor, Tensor]:
    """x_t and the target velocity u_t for t (B,) or broadcastable (B, T, 1)."""
    if t.dim() == 1:
        t = t[:, None, None]
    return t * x1 + (1.0 - t) * x0, x1 - x0


def _check_clamp(clamp: str) -> None:
    if clamp not in CLAMP_MODES:
        raise ConfigError(f"prefix clamp must be one of {CLAMP_MODES}, got {clamp!r}")


def prefix_mask(prefix_len: Tensor | int | None, batch: int, frames: int, device: torch.device) -> Tensor:
    """Boolean (B, T) mask, True on clamped prefix frames."""
    if prefix_len is None:
        return torch.zeros(batch, frames, dtype=torch.bool, device=device)
    pl = torch.as_tensor(prefix_len, device=device).reshape(-1)
    if pl.numel() == 1:
        pl = pl.expand(batch)
    if pl.numel() != batch:
        raise ConfigError(f"prefix_len has {pl.numel()} entries for a batch of {batch}")
    if (pl < 0).any() or (pl >= frames).any():
        raise ConfigError(
            f"prefix_len must be in [0, {frames - 1}] for {frames}-frame windows, got {pl.tolist()}"
        )
    return torch.arange(frames, device=device)[None, :] < pl[:, None]


def clamp_training_prefix(
    x_noisy: Tensor,
    x1: Tensor,
    weight: Tensor,
    prefix_len: Tensor | int | None,
    clamp: str,
    cond_kwargs: dict[str, Any],
) -> tuple[Tensor, Tensor, dict[str, Any], Tensor | None]:
    """A training input with its prefix clamped as sampling will see it.

    x_noisy, x1 (B, T, D); weight (B, T) per-frame loss weight. With ``clamp="clean"`` and a
    ``prefix_len``, frames below it become x1's clean frames, get weight 0 (they are given, not
    predicted) and the model is told ``prefix_len`` (B,). Returns (x, weight, the model's
    keyword arguments, the (B, T) prefix mask or None). Shared by the flow and DDPM losses.
    """
    kwargs = dict(cond_kwargs)
    if clamp != "clean" or prefix_len is None:
        return x_noisy, weight, kwargs, None
    B, T = weight.shape
    pmask = prefix_mask(prefix_len, B, T, x1.device)
    x = torch.where(pmask[..., None], x1, x_noisy)
    weight = weight * (~pmask).to(weight.dtype)
    kwargs["prefix_len"] = torch.as_tensor(prefix_len, device=x1.device).reshape(-1).expand(B)
    return x, weight, kwargs, pmask


def boundary_weight_factor(
    prefix_len: Tensor | int | None, weight: Tensor, extra: float, frames: int
) -> Tensor:
    """Per-frame loss weights (B, T) with the first ``frames`` generated frames after a clamped
    prefix scaled by ``1 + extra``: w'_{b,f} = w_{b,f} (1 + extra [l_b <= f < l_b + frames]),
    l_b > 0. Those frames decide the streaming seam (the first new frame continues the cached
    ones); a sample without a prefix has no seam and keeps its weights."""
    if prefix_len is None or extra == 0 or frames <= 0:
        return weight
    B, T = weight.shape
    pl = torch.as_tensor(prefix_len, device=weight.device).reshape(-1).expand(B)[:, None]
    f = torch.arange(T, device=weight.device)[None, :]
    near = (f >= pl) & (f < pl + frames) & (pl > 0)
    return weight * (1.0 + extra * near.to(weight.dtype))


def weighted_frame_mean(err: Tensor, weight: Tensor) -> Tensor:
    """Mean of a per-frame error (B, T) under weights (B, T); 0 when every weight is 0."""
    return (err * weight).sum() / weight.sum().clamp_min(1.0)


def _smooth_term(
    verr: Tensor, t: Tensor, pmask: Tensor | None, weight: Tensor, valid: Tensor, smooth_space: str
) -> Tensor:
    """The frame-difference term of :func:`cfm_loss`: ``mean ||diff_T(e)||^2`` over the frame
    pairs both valid with at least one supervised, ``e = (1 - t)(v - u)`` (``"x1"``) or ``v - u``."""
    # x1_hat - x1 = (1 - t)(v - u); prefix frames are exact (clamped), so their error is 0
    e = verr * (1.0 - t.float())[:, None, None] if smooth_space == "x1" else verr
    if pmask is not None:
        e = e.masked_fill(pmask[..., None], 0.0)
    sup = weight.float()
    pair_w = (
        valid[:, 1:].float() * valid[:, :-1].float() * torch.maximum(sup[:, 1:], sup[:, :-1]).gt(0).float()
    )
    derr = e.diff(dim=1).pow(2).mean(dim=-1)  # (B, T - 1)
    return (derr * pair_w).sum() / pair_w.sum().clamp_min(1.0)


def _check_loss_options(clamp: str, smooth_space: str, smooth_weight: float) -> None:
    _check_clamp(clamp)
    if smooth_space not in SMOOTH_SPACES:
        raise ConfigError(f"smooth_space must be one of {SMOOTH_SPACES}, got {smooth_space!r}")
    if smooth_weight < 0:
        raise ConfigError(f"smooth_weight must be >= 0, got {smooth_weight}")


def cfm_loss(
    model_fn: VelocityFn,
    x1: Tensor,
    *cond: Any,
    prefix_len: Tensor | int | None = None,
    clamp: str = "clean",
    t: Tensor | None = None,
    x0: Tensor | None = None,
    frame_weight: Tensor | None = None,
    generator: torch.Generator | None = None,
    smooth_weight: float = 0.0,
    smooth_space: str = "x1",
    time_sampling: str = "uniform",
    time_loc: float = 0.0,
    time_scale: float = 1.0,
    time_uniform_mix: float = 0.0,
    boundary_weight: float = 0.0,
    boundary_frames: int = 0,
    target_shift: Callable[..., Tensor] | None = None,
    return_terms: bool = False,
    **cond_kwargs: Any,
) -> Tensor | tuple[Tensor, dict[str, Tensor]]:
    """Flow-matching loss ||v(x_t, t) - (x1 - x0)||^2 averaged over the supervised frames.

    ``model_fn(x_t, t, *cond, prefix_len=..., **cond_kwargs)`` returns (B, T, D); a
    :class:`~proact.motion.dit.DiT` or ControlNet works directly, e.g.
    ``cfm_loss(model, x1, audio, prefix_len=pl)``. x1 (B, T, D); prefix_len int or (B,)
    (random per sample in training); t (B,) defaults to U[0, 1]; x0 defaults to N(0, I);
    frame_weight (B, T) optionally masks padded frames.

    ``time_sampling`` / ``time_loc`` / ``time_scale`` / ``time_uniform_mix`` pick the
    distribution of t when it is not given (:func:`sample_flow_time`).

    ``smooth_weight`` > 0 adds an MDM-style velocity (frame-difference) term on the one-shot
    clean estimate x1_hat = x_t + (1 - t) v:
    ``smooth_weight * mean ||diff_T(x1_hat) - diff_T(x1)||^2`` over neighbouring frame pairs
    (``smooth_space="x1"``). Since x1_hat - x1 = (1 - t)(v - u), this is the frame
    difference of the velocity error weighted by (1 - t)^2; ``smooth_space="v"`` drops that
    weight (the difference of v - u itself). Prefix frames count as exact (in sampling they
    are overwritten with the cached clean frames), so the pair across the prefix boundary
    supervises the continuity of the first generated frame; a pair is used when both frames
    are valid (``frame_weight``) and at least one is supervised. ``return_terms`` returns
    (loss, {"flow", "smooth"[, "shift": the shift's mean square]}).

    ``boundary_weight`` > 0 scales the flow term's weight of the first ``boundary_frames``
    frames after a clamped prefix by ``1 + boundary_weight`` (:func:`boundary_weight_factor`).

    ``target_shift(x_t, t, model kwargs, v.detach())`` (B, T, D) is added to the target
    (model guidance, :mod:`proact.motion.model_guidance`).
    """
    _check_loss_options(clamp, smooth_space, smooth_weight)
    B, T, _ = x1.shape
    if t is None:
        t = sample_flow_time(B, x1.device, time_sampling, time_loc, time_scale, generator, time_uniform_mix)
    if x0 is None:
        x0 = torch.randn(x1.shape, device=x1.device, dtype=x1.dtype, generator=generator)
    xt, target = cond_ot_path(x0, x1, t.to(x1.dtype))
    weight = valid = torch.ones_like(x1[..., 0]) if frame_weight is None else frame_weight.to(x1)
    xt, weight, kwargs, pmask = clamp_training_prefix(xt, x1, weight, prefix_len, clamp, cond_kwargs)
    v = model_fn(xt, t, *cond, **kwargs)
    if v.shape != x1.shape:
        raise ConfigError(f"cfm_loss: model returned {tuple(v.shape)} for motion {tuple(x1.shape)}")
    shift = None if target_shift is None else target_shift(xt, t, kwargs, v.detach()).float()
    verr = v.float() - target.float() - (0.0 if shift is None else shift)
    err = verr.pow(2).mean(dim=-1)  # (B, T)
    pl = None if pmask is None else prefix_len  # a seam only where a prefix was clamped
    flow = weighted_frame_mean(err, boundary_weight_factor(pl, weight, boundary_weight, boundary_frames))
    if smooth_weight == 0 and not return_terms:
        return flow
    smooth = flow.new_zeros(()) if T < 2 else _smooth_term(verr, t, pmask, weight, valid, smooth_space)
    loss = flow + smooth_weight * smooth if smooth_weight else flow
    if return_terms:
        terms = {"flow": flow.detach(), "smooth": smooth.detach()}
        if shift is not None:
            terms["shift"] = shift.pow(2).mean().detach()
        return loss, terms
    return loss


def check_prefix(prefix: Tensor | None, x: Tensor, who: str) -> tuple[Tensor | None, int]:
    """Validate a cached prefix (B, l, D) against a window x (B, T, D); returns it in x's
    dtype and its length l (0 without a prefix). Shared by the flow and DDIM samplers."""
    if prefix is None:
        return None, 0
    B, T, D = x.shape
    if prefix.dim() != 3 or prefix.shape[0] != B or prefix.shape[2] != D or prefix.shape[1] >= T:
        raise ConfigError(f"{who}: prefix {tuple(prefix.shape)} does not fit a window {tuple(x.shape)}")
    return prefix.to(x.dtype), int(prefix.shape[1])


@torch.no_grad()
def euler_sample(
    v_fn: VelocityFn,
    x0: Tensor,
    steps: int = DEFAULT_FLOW_STEPS,
    prefix: Tensor | None = None,
    clamp: str = "clean",
    return_trajectory: bool = False,
    deadline: StepDeadline | FixedJump | None = None,
) -> Tensor | tuple[Tensor, list[Tensor]]:
    """Integrate dx/dt = v(x, t) from t = 0 (x0 noise, (B, T, D)) to t = 1 with ``steps`` Euler steps.

    ``prefix`` (B, l, D) is the cached last frames of the previous chunk; it is clamped
    before every model call and written exactly into the result at the end. With a
    ``deadline`` (:class:`~proact.motion.anytime.StepDeadline`), the step it names last
    jumps from ``t_k`` to 1 (``x += (1 - t_k) v``) when the remaining steps would not fit.
    """
    _check_clamp(clamp)
    if steps < 1:
        raise ConfigError(f"euler_sample: steps must be >= 1, got {steps}")
    B, T, D = x0.shape
    checked, l = check_prefix(prefix, x0, "euler_sample")
    pre: Tensor = checked if checked is not None else x0[:, :0]
    x = x0.clone()
    dt = 1.0 / steps
    traj = [x.clone()] if return_trajectory else []
    # the time grid lives on the device once; each step indexes it (no host->device copies)
    grid = torch.arange(steps, device=x0.device, dtype=torch.float32).mul_(dt)
    # the same float32 arithmetic on the host: step masks (control_until, guidance_until) are
    # read from it, never from the device grid, so the loop stays capturable as a CUDA graph
    times = torch.arange(steps, dtype=torch.float32).mul_(dt).tolist()
    clean_l = l if clamp == "clean" else None
    # prepared velocities (DiT/ControlNet ``velocity_fn``) take the time modulation of every
    # step from a table computed once; plain callables get (x, t, prefix_len)
    fn: Any = v_fn  # a plain callable, or a prepared velocity with the grid interface
    gridded = hasattr(fn, "bind_grid")
    if gridded:
        fn.bind_grid(grid, clean_l, key=("euler", steps), prefix=pre if clean_l else None, times=times)
    for k in range(steps):
        if l:
            if clamp == "clean":
                x[:, :l] = pre
            else:
                tk = k * dt
                x[:, :l] = (1.0 - tk) * x0[:, :l] + tk * pre
        last = deadline is not None and deadline.last_step(k, steps)
        v = fn.step(x, k) if gridded else fn(x, grid[k].expand(B), prefix_len=clean_l)
        x.add_(v.to(x.dtype), alpha=1.0 - times[k] if last else dt)
        if return_trajectory:
            traj.append(x.clone())
        if last:
            break
    if l:
        x[:, :l] = pre
    return (x, traj) if return_trajectory else x
