"""Network factories named by ``_target_`` in ``configs/model/*.yaml``.

They take plain values only (preset name, dims, overrides), so the same dict that built a
network in training is stored in ``model.pt`` and rebuilds it at load time
(:func:`proact.training.checkpoint.build_net`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from proact.core.constants import AUDIO_DIM
from proact.core.export import check_compatible, load_state_dict_checked, read_export
from proact.errors import CheckpointError, ConfigError


def build_dit(
    preset: str, motion_dim: int, audio_dim: int = AUDIO_DIM, overrides: Mapping[str, Any] | None = None
):
    """A :class:`proact.motion.dit.DiT` from a named preset (``small``, ``paper``, ``tiny``).

    ``overrides`` changes single architecture fields (e.g. ``{"depth": 1}`` for tests).
    """
    from proact.motion.dit import DiT, preset_config

    if motion_dim is None or str(motion_dim) == "???":
        raise ConfigError(
            "build_dit: motion_dim is not set (the configs read it from the corpus manifest: ${data_info:motion_dim})"
        )
    return DiT(preset_config(preset, int(motion_dim), int(audio_dim), **dict(overrides or {})))


def dit_config_dict(net) -> dict:
    """The DiTConfig fields of a DiT (or of the base of a ControlNet) as a plain dict."""
    from proact.motion.dit import DiT

    base = net if isinstance(net, DiT) else getattr(net, "base", None)
    if base is None or not hasattr(base, "cfg"):
        return {}
    return base.cfg.to_dict()


def pin_architecture(node: Any, dit: Mapping[str, Any] | None) -> Any:
    """``node`` (a net config, plain dicts) with every ``build_dit`` argument set pinned to the
    exact architecture ``dit`` (DiTConfig fields, as exported): presets may change between
    versions, a checkpoint must still rebuild the network it was trained with."""
    if not dit:
        return node
    if isinstance(node, Mapping):
        out = {k: pin_architecture(v, dit) for k, v in node.items()}
        if "preset" in out and "motion_dim" in out:
            fixed = {k: v for k, v in dit.items() if k not in ("motion_dim", "audio_dim")}
            out["overrides"] = {**fixed, **dict(out.get("overrides") or {})}
        return out
    if isinstance(node, list):
        return [pin_architecture(v, dit) for v in node]
    return node


def build_controlnet(
    base: Mapping[str, Any],
    text_dim: int,
    backbone_ckpt: str | None = None,
    expect_preset: str | None = None,
    expect_motion_format: Mapping[str, Any] | None = None,
    options: Mapping[str, Any] | None = None,
):
    """A :class:`proact.motion.controlnet.ControlNetDiT` around a DiT backbone.

    Args:
        base: the backbone's ``build_dit`` arguments (``preset``, ``motion_dim``, ...).
        text_dim: feature size E of the text encoder.
        backbone_ckpt: ``model.pt``/``last.ckpt``/run folder of a trained backbone whose
            weights are loaded into the base (training); ``None`` when the weights come with
            the whole ControlNet state dict (loading an exported ControlNet).
        expect_preset, expect_motion_format: checked against the backbone checkpoint.
        options: extra keyword arguments for ``ControlNetDiT``.
    """
    from proact.motion.controlnet import ControlNetDiT

    base_net = build_dit(**dict(base))
    if backbone_ckpt:
        export = read_export(backbone_ckpt)
        check_compatible(
            export,
            expect_stage=("backbone", "joint"),
            expect_preset=expect_preset,
            expect_motion_format=expect_motion_format,
            source=backbone_ckpt,
        )
        state = export["state_dict"]
        if export["config"].get("stage") == "joint":  # a joint model's DiT lives under base.
            state = {k[len("base.") :]: v for k, v in state.items() if k.startswith("base.")}
        load_state_dict_checked(base_net, state, source=backbone_ckpt)
    return ControlNetDiT(base_net, int(text_dim), **dict(options or {}))


def backbone_net_config(backbone_ckpt: str, motion_dim: int | None = None) -> dict:
    """The ``build_dit`` arguments stored in a backbone checkpoint.

    The ControlNet's base must have exactly the backbone's architecture, so it is taken from
    the checkpoint instead of being configured a second time.
    """
    export = read_export(backbone_ckpt)
    cfg = export["config"]
    net = cfg.get("net", {})
    if cfg.get("stage") == "joint":
        net = net.get("base", {})
    elif cfg.get("stage") != "backbone":
        raise CheckpointError(
            f"{backbone_ckpt}: backbone_ckpt must come from stage 'backbone' (or 'joint'), "
            f"this one is from stage '{cfg.get('stage')}'"
        )
    args = pin_architecture({k: v for k, v in net.items() if not k.startswith("_")}, cfg.get("dit"))
    if motion_dim is not None and int(args.get("motion_dim", -1)) != int(motion_dim):
        raise CheckpointError(
            f"{backbone_ckpt}: backbone motion_dim {args.get('motion_dim')} does not match the "
            f"data's motion_dim {motion_dim}"
        )
    return args
