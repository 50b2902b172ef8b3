"""Classifier-free guidance on the audio for the audio-driven backbone.

For a flow time ``t`` below ``until``::

    v_w(x, t) = v(x, t | 0) + w (v(x, t | a) - v(x, t | 0))

and ``v_w = v(x, t | a)`` from ``until`` on. ``v(x | 0)`` is the velocity with the chunk's
(normalised) audio zeroed: the null condition the backbone learns from its per-sample audio
dropout (``model.audio_dropout``), so a backbone trained without dropout has no null
condition to extrapolate from. ``w > 1`` pushes the motion further along the direction the
audio moves it; early steps (near the noise end, t -> 0) fix the large-scale timing of the
strokes, so guiding them alone buys most of the effect (recipe README of issue 29).

The conditional and the null velocity run as one batch of 2 through the prepared network,
which on a CPU costs ~1.4x one velocity, not 2x (every step streams the same weights).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import torch
from torch import Tensor

from proact.errors import ConfigError
from proact.motion.seam_blend import check_seam_blend

SAMPLING_KEYS = ("audio_guidance", "audio_guidance_until", "seam_blend")
"""The sampling defaults a backbone checkpoint may carry (``config.sampling`` of model.pt): the
audio guidance here and the seam blend of :mod:`proact.motion.seam_blend`."""


def check_audio_guidance(weight: float, until: float) -> tuple[float, float]:
    """Validated ``(w, until)``: ``w > 0`` (1 = no guidance), ``until`` in (0, 1]."""
    if not float(weight) > 0.0:
        raise ConfigError(f"audio_guidance must be > 0 (1 = none), got {weight}")
    if not 0.0 < float(until) <= 1.0:
        raise ConfigError(f"audio_guidance_until must be in (0, 1], got {until}")
    return float(weight), float(until)


def sampling_defaults(d: Mapping[str, Any] | None) -> dict[str, float]:
    """A checked ``sampling`` mapping (unknown keys are an error naming the known ones)."""
    d = dict(d or {})
    unknown = sorted(set(d) - set(SAMPLING_KEYS))
    if unknown:
        raise ConfigError(f"sampling: unknown keys {unknown}; known: {list(SAMPLING_KEYS)}")
    if not d:
        return {}
    w, until = check_audio_guidance(d.get("audio_guidance", 1.0), d.get("audio_guidance_until", 1.0))
    return {
        "audio_guidance": w,
        "audio_guidance_until": until,
        "seam_blend": check_seam_blend(d.get("seam_blend", 0)),
    }


class AudioGuidedVelocity:
    """``v_w`` above over any prepared velocity ``make(audio)`` (call and grid interfaces).

    ``make`` is a network's ``velocity_fn``; it is called twice per chunk, on the audio and on
    the stacked ``[audio, 0]`` pair, so steps after ``until`` run the conditional alone.
    """

    def __init__(self, make: Callable[[Tensor], Any], audio: Tensor, weight: float, until: float) -> None:
        self.w, self.until = check_audio_guidance(weight, until)
        self.B = int(audio.shape[0])
        self.cond = make(audio)
        self.pair = make(torch.cat([audio, torch.zeros_like(audio)]))
        self.times: list[float] = []

    def _mix(self, v2: Tensor) -> Tensor:
        c, u = v2[: self.B], v2[self.B :]
        return u + self.w * (c - u)

    def __call__(self, x: Tensor, t: Tensor, prefix_len: int | Tensor | None = None) -> Tensor:
        t = t.reshape(-1).expand(x.shape[0])
        pl = prefix_len
        if isinstance(prefix_len, Tensor) and prefix_len.dim() > 0:
            pl = torch.cat([prefix_len, prefix_len])
        guide = t < self.until
        if not bool(guide.any()):
            return self.cond(x, t, prefix_len)
        guided = self._mix(self.pair(torch.cat([x, x]), torch.cat([t, t]), pl))
        if bool(guide.all()):
            return guided
        keep = guide.to(guided.dtype).view(-1, *([1] * (x.dim() - 1)))
        return keep * guided + (1 - keep) * self.cond(x, t, prefix_len)

    def bind_grid(
        self,
        ts: Tensor,
        prefix_len: int | None,
        key: Any = None,
        prefix: Tensor | None = None,
        times: Sequence[float] | None = None,
    ) -> None:
        """Both velocities' grids; the flow times on the host decide which steps are guided."""
        self.times = [float(v) for v in (times if times is not None else ts.reshape(-1).tolist())]
        self.cond.bind_grid(ts, prefix_len, key=key, prefix=prefix, times=times)
        pair_prefix = None if prefix is None else torch.cat([prefix, prefix])
        self.pair.bind_grid(ts, prefix_len, key=key, prefix=pair_prefix, times=times)

    def step(self, x: Tensor, k: int) -> Tensor:
        if self.times[k] >= self.until:
            return self.cond.step(x, k)
        return self._mix(self.pair.step(torch.cat([x, x]), k))
