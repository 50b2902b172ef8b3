"""What a training run stores about itself in ``model.pt``, and writing that file."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, cast

from proact.training.checkpoint import load_model, save_export
from proact.training.nets import dit_config_dict

# The weights are in model.pt itself: a loaded export must not look for the backbone file
# again, nor re-check what was checked when it was trained.
TRAINING_ONLY_NET_KEYS = ("backbone_ckpt", "expect_preset", "expect_motion_format")


def export_net_config(net_cfg: Mapping[str, Any]) -> dict:
    """The net config as stored in model.pt: the training-only keys set to ``None``."""
    net_cfg = dict(net_cfg)
    for k in TRAINING_ONLY_NET_KEYS:
        if k in net_cfg:
            net_cfg[k] = None
    return net_cfg


def preset_of(net_cfg: Mapping[str, Any]) -> str | None:
    """The DiT preset of a net config (its own, or its ControlNet/joint ``base``'s)."""
    if "preset" in net_cfg:
        return net_cfg["preset"]
    base = net_cfg.get("base") or {}
    return base.get("preset")


def export_config(cfg: Any, module: Any, corpus: str | None) -> dict:
    """The plain ``config`` entry of model.pt for a resolved run config and its built module."""
    from omegaconf import OmegaConf

    # model.net and data are mapping nodes of the run config: to_container gives dicts
    net_cfg = cast(dict[str, Any], OmegaConf.to_container(cfg.model.net))
    text_encoder = cfg.model.get("text_encoder")
    out = {
        "stage": str(cfg.stage),
        "preset": preset_of(net_cfg),
        "net": export_net_config(net_cfg),
        "dit": dit_config_dict(module.net),
        "module": str(cfg.model._target_),
        "data": {
            k: v
            for k, v in cast(dict[str, Any], OmegaConf.to_container(cfg.data)).items()
            if not isinstance(v, dict) and k != "root"
        },
        "text_encoder": OmegaConf.to_container(text_encoder) if text_encoder is not None else None,
        "corpus": corpus,
    }
    if getattr(module, "sampling", None):
        out["sampling"] = dict(module.sampling)
    out.update(module.export_extra())
    return out


def write_model(path: Path, module: Any, motion_format: Mapping[str, Any]) -> Path:
    """Save ``module``'s export to ``path`` and load it back with the checks a user's load
    makes (preset, motion format, hash), so a run never ends on a model.pt that won't load."""
    model_pt = save_export(path, module.export_dict())
    load_model(
        model_pt, expect_preset=module.export_config["preset"], expect_motion_format=dict(motion_format)
    )
    return model_pt
