"""Inference objects from exported checkpoints: one place that turns ``model.pt`` files into
a ready :class:`~proact.motion.streaming.StreamingGenerator` (used by the runtime, the
motion evaluation and the benchmarks).

- a backbone (stage ``backbone``): audio-only flow matching;
- a ControlNet (stage ``controlnet``) or a joint-training model (stage ``joint``): the same
  audio path plus intention text, with the text encoder named in the checkpoint;
- a diffusion baseline (stage ``diffusion``): DDIM sampling on the same backbone.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from proact.errors import CheckpointError


def motion_format_from_dict(d: dict) -> Any:
    """The MotionFormat object of a checkpoint's / corpus' ``motion_format`` dict (None for
    parameter formats that have no skeleton in the library)."""
    kind = d.get("kind")
    if kind == "params":  # e.g. Photoreal's native 104-d body-model parameters: no skeleton here
        return None
    if kind == "g1_joint_angles":
        from proact.robot.g1 import G1MotionFormat

        return G1MotionFormat.from_dict(d)
    from proact.motion.representation import MotionFormat

    return MotionFormat.from_dict(d)


def load_generator(ckpt: str | Path, *, steps: int | None = None, seed: int = 0, device: str = "cpu",
                   dtype: Any = None, budget_s: float | None = None, window: int = 60, overlap: int = 30,
                   realtime: bool = False, text_encoder: Any = None, expect_motion_format: dict | None = None,
                   **kwargs: Any):
    """A StreamingGenerator for any generator checkpoint (backbone, controlnet, joint, diffusion).

    ``steps`` defaults to 50 Euler steps (flow) or 200 DDIM steps (diffusion).
    """
    import torch

    from proact.motion.streaming import StreamingGenerator
    from proact.training.checkpoint import load_model

    m = load_model(ckpt, expect_stage=("backbone", "controlnet", "joint", "diffusion"),
                   expect_motion_format=expect_motion_format, map_location=device)
    stage = m.config.get("stage")
    sampler = "ddim" if stage == "diffusion" else "flow"
    if text_encoder is None and stage in ("controlnet", "joint"):
        from proact.motion.text import build_text_encoder

        te = dict(m.config.get("text_encoder") or {"name": "minilm"})
        te.pop("_target_", None)
        text_encoder = build_text_encoder(**te)
    diffusion = None
    if sampler == "ddim":
        d = m.config.get("diffusion") or {}
        diffusion = {"num_timesteps": int(d.get("num_timesteps", 1000)), "schedule": d.get("schedule", "cosine"),
                     "prediction": d.get("prediction", "epsilon"),  # a v-prediction model sampled as eps is noise
                     # DDIM's x0 estimate explodes at high noise levels without the usual
                     # clipping; +-5 std in normalised units keeps every real pose
                     "clip_x0": float(d.get("clip_x0", 5.0))}
    try:
        fmt = motion_format_from_dict(m.motion_format) if m.motion_format else None
    except Exception as exc:
        raise CheckpointError(f"{ckpt}: unreadable motion format ({exc})") from None
    gen = StreamingGenerator(
        m.net, fmt, m.stats or None, window=window, overlap=overlap,
        steps=steps or (200 if sampler == "ddim" else 50), sampler=sampler, diffusion=diffusion,
        text_encoder=text_encoder, seed=seed, device=device, dtype=dtype or torch.float32,
        budget_s=budget_s, realtime=realtime, **kwargs,
    )
    gen.stage = stage  # type: ignore[attr-defined]
    gen.checkpoint = str(ckpt)  # type: ignore[attr-defined]
    return gen
