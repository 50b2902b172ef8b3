"""Model guidance: train the guided velocity field itself, so sampling needs one pass.

Classifier-free guidance samples ``v_w = v(x, t | 0) + w (v(x, t | c) - v(x, t | 0))``, two
network evaluations per step. Model guidance (Tang et al. 2025, "Diffusion Models without
Classifier-free Guidance") moves the extrapolation into the training target instead. For a
conditional sample at flow time ``t < until`` the flow-matching target becomes::

    u_w = u + lam * sg[v(x_t, t | c) - v(x_t, t | 0)],     lam = 1 - 1 / w

with ``u = x1 - x0`` the usual target and ``sg`` stop-gradient (the null velocity is one
extra forward pass without gradient). At the fixed point ``v(. | c) = E[u | c] + lam (v(. | c)
- v(. | 0))`` with ``v(. | 0) = E[u]``, so ``v(. | c) = v(. | 0) + w (E[u | c] - v(. | 0))``:
the branch's plain conditional output is the guided field at scale ``w``. Samples whose
caption was dropped keep the plain target (they train the null condition the shift reads).

Behind a ControlNet's zero-initialised links both velocities are equal at the first step, so
the shift starts at 0 and grows only as far as the branch has learnt to follow its caption.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch
from torch import Tensor

from proact.errors import ConfigError

TargetShift = Callable[[Tensor, Tensor, dict[str, Any], Tensor], Tensor]
"""``shift(x_t, t, model kwargs, v.detach()) -> (B, T, D)``, added to the flow target."""


def check_model_guidance(weight: float, until: float) -> tuple[float, float]:
    """Validated ``(w, until)``: ``w >= 1`` (1 = off), ``until`` in (0, 1]."""
    if not float(weight) >= 1.0:
        raise ConfigError(f"model_guidance must be >= 1 (1 = off), got {weight}")
    if not 0.0 < float(until) <= 1.0:
        raise ConfigError(f"model_guidance_until must be in (0, 1], got {until}")
    return float(weight), float(until)


def model_guidance_shift(
    model_fn: Callable[..., Tensor],
    cond: tuple[Any, ...],
    null_kwargs: dict[str, Any],
    conditional: Tensor,
    weight: float,
    until: float,
) -> TargetShift:
    """The ``target_shift`` of :func:`proact.motion.flow.cfm_loss` for model guidance at ``weight``.

    ``null_kwargs`` replace the conditioning keywords of the model call (e.g. the empty
    caption's ``text`` / ``text_mask``); ``conditional`` (B,) bool marks the samples that kept
    their condition. Only those, at flow times below ``until``, get the shift.
    """
    w, until = check_model_guidance(weight, until)
    lam = 1.0 - 1.0 / w

    def shift(xt: Tensor, t: Tensor, kwargs: dict[str, Any], v: Tensor) -> Tensor:
        with torch.no_grad():
            v0 = model_fn(xt, t, *cond, **{**kwargs, **null_kwargs})
        gate = (conditional.to(t.device) & (t < until)).to(v.dtype)
        return lam * gate[:, None, None] * (v - v0.to(v.dtype))

    return shift
