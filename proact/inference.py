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

from proact.core.constants import DEFAULT_DDIM_STEPS, DEFAULT_FLOW_STEPS, DEFAULT_OVERLAP, DEFAULT_WINDOW
from proact.errors import CheckpointError, ProactError
from proact.motion.formats import get_motion_format
from proact.training.checkpoint import load_model


def _official_stream_net(m: Any, ckpt: str | Path) -> Any:
    """An imported release model (``architecture: official``) in proact's velocity convention:
    the same weights in :class:`~proact.motion.official.OfficialFlowNet` (the audio model) or
    :class:`~proact.motion.official.OfficialFlowControlNet` (the text ControlNet), every frame
    under the dialogue state the import recorded (``config.official.stream_state``). A network
    already in that convention (``model=official`` trained by proact) is returned as it is.

    Raises:
        CheckpointError: an import without a recorded stream state.
    """
    from proact.motion.official import OfficialControlNet, OfficialGestureNet, build_official_net

    if not isinstance(m.net, OfficialGestureNet | OfficialControlNet):
        return m.net
    state = (m.config.get("official") or {}).get("stream_state")
    if state is None:
        raise CheckpointError(
            f"{ckpt}: imported without a stream_state (config.official.stream_state); "
            "re-import it with python data_prep/import_official_model.py"
        )
    net = build_official_net(
        dict((m.config.get("net") or {}).get("config") or {}), flow=True, state=int(state)
    )
    net.load_state_dict(m.net.state_dict(), strict=True)
    return net.to(next(m.net.parameters()).device).eval()


def _official_text_encoder(m: Any, ckpt: str | Path, given: Any = None) -> Any:
    """The text encoder of an imported release ControlNet: ``given``, else the one the import
    recorded (``config.text_encoder``; the release's is CLIP ViT-B/32, 77 tokens x 512,
    :mod:`proact.motion.official.text`), checked against the caption size the text branch reads.

    Raises:
        CheckpointError: no record, an encoder that cannot be built (CLIP offline: no local
            copy), or one whose feature size is not the checkpoint's ``text_dim``. The checkpoint
            carries no projection between caption embeddings of other sizes, so proact's offline
            MiniLM (384-d) cannot stand in for the release's CLIP (512-d).
    """
    from proact.errors import ConfigError

    want = int(m.net.cfg.text_dim)
    rec = dict(m.config.get("text_encoder") or {})
    if given is None and not rec:
        raise CheckpointError(
            f"{ckpt}: imported without a text encoder record (config.text_encoder); re-import "
            "it with python data_prep/import_official_model.py"
        )
    name = f"{rec.get('name')} ({rec.get('path') or 'bundled'})" if given is None else type(given).__name__
    hint = (
        f"{ckpt}: the released ControlNet reads {want}-d caption tokens and carries no projection from "
        "another embedding size (proact's offline MiniLM gives 384-d ones)"
    )
    if given is None and rec.get("dim") is not None and int(rec["dim"]) != want:
        raise CheckpointError(f"{hint}; its recorded text encoder {name} gives {rec['dim']}-d tokens")
    if given is None:
        from proact.motion.official.text import build_release_text_encoder

        try:
            given = build_release_text_encoder(rec)
        except ConfigError as exc:
            raise CheckpointError(
                f"{hint}; its text encoder {name} cannot be loaded here ({exc}); re-import "
                "with text_encoder.path=<a local copy of the model>"
            ) from None
    if int(given.dim) != want:
        raise CheckpointError(f"{hint}; the text encoder {name} gives {given.dim}-d tokens")
    return given


def _diffusion_options(d: dict[str, Any]) -> dict[str, Any]:
    """The DDIM sampler's options from a diffusion checkpoint's ``config.diffusion``."""
    return {
        "num_timesteps": int(d.get("num_timesteps", 1000)),
        "schedule": d.get("schedule", "cosine"),
        "prediction": d.get("prediction", "epsilon"),  # a v-prediction model sampled as eps is noise
        # DDIM's x0 estimate explodes at high noise levels without the usual
        # clipping; +-5 std in normalised units keeps every real pose
        "clip_x0": float(d.get("clip_x0", 5.0)),
    }


def _with_sampling_defaults(stored: Any, ckpt: str | Path, kwargs: dict[str, Any]) -> dict[str, Any]:
    """``kwargs`` with the checkpoint's ``config.sampling`` filling every sampling key that is
    missing or None (an explicit value wins)."""
    from proact.motion.audio_guidance import SAMPLING_KEYS, sampling_defaults  # pulls torch

    try:
        defaults = sampling_defaults(stored)
    except ProactError as exc:
        raise CheckpointError(f"{ckpt}: {exc}") from None
    out = {k: v for k, v in kwargs.items() if not (k in SAMPLING_KEYS and v is None)}
    for k in SAMPLING_KEYS:
        if k not in out and k in defaults:
            out[k] = defaults[k]
    return out


def load_generator(
    ckpt: str | Path,
    *,
    steps: int | None = None,
    seed: int = 0,
    device: str = "cpu",
    dtype: Any = None,
    budget_s: float | None = None,
    window: int = DEFAULT_WINDOW,
    overlap: int = DEFAULT_OVERLAP,
    text_encoder: Any = None,
    expect_motion_format: dict | None = None,
    **kwargs: Any,
):
    """A StreamingGenerator for any generator checkpoint (backbone, controlnet, joint, diffusion).

    ``steps`` defaults to 50 Euler steps (flow) or 200 DDIM steps (diffusion); the audio
    guidance to the checkpoint's ``config.sampling`` (:func:`_with_sampling_defaults`).
    """
    # these pull torch: kept local so that importing proact.inference stays cheap
    import torch

    from proact.motion.streaming import StreamingGenerator

    m = load_model(
        ckpt,
        expect_stage=("backbone", "controlnet", "joint", "diffusion"),
        expect_motion_format=expect_motion_format,
        map_location=device,
    )
    stage = m.config.get("stage")
    if m.config.get("architecture") == "official":
        m.net = _official_stream_net(m, ckpt)
        if stage == "controlnet":
            text_encoder = _official_text_encoder(m, ckpt, text_encoder)
    sampler = "ddim" if stage == "diffusion" else "flow"
    kwargs = _with_sampling_defaults(m.config.get("sampling"), ckpt, kwargs)
    if text_encoder is None and stage in ("controlnet", "joint"):
        from proact.motion.text import build_text_encoder  # pulls torch

        te = dict(m.config.get("text_encoder") or {"name": "minilm"})
        te.pop("_target_", None)
        text_encoder = build_text_encoder(**te)
    diffusion = _diffusion_options(m.config.get("diffusion") or {}) if sampler == "ddim" else None
    try:
        fmt = get_motion_format(m.motion_format, ckpt) if m.motion_format else None
    except Exception as exc:
        raise CheckpointError(f"{ckpt}: unreadable motion format ({exc})") from None
    gen = StreamingGenerator(
        m.net,
        fmt,
        m.stats or None,
        window=window,
        overlap=overlap,
        steps=steps or (DEFAULT_DDIM_STEPS if sampler == "ddim" else DEFAULT_FLOW_STEPS),
        sampler=sampler,
        diffusion=diffusion,
        text_encoder=text_encoder,
        seed=seed,
        device=device,
        dtype=dtype or torch.float32,
        budget_s=budget_s,
        **kwargs,
    )
    gen.stage = stage  # type: ignore[attr-defined]
    gen.checkpoint = str(ckpt)
    # what the runtime compares with its own extractors (proact.core.export.check_features)
    gen.features = m.config.get("features")
    # the stored format itself: a parameter format (the release's 31 values) loads as None above
    gen.motion_format_record = dict(m.motion_format or {})  # type: ignore[attr-defined]
    return gen
