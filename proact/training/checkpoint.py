"""Loading exported models (``model.pt``) into networks for inference.

The file format itself -- writing, reading, the sha256 check, compatibility checks -- is
:mod:`proact.core.export` (the bottom layer, used by motion, data, eval and inference); its
names are re-exported here so ``from proact.training.checkpoint import save_export`` keeps
working. What needs the network classes stays here: :func:`build_net` rebuilds the network
from ``config["net"]`` with Hydra's ``instantiate``, accepting only targets in the
``proact.`` namespace, so loading a file never imports or calls arbitrary code (the point of
``weights_only=True`` would be lost otherwise).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from proact.core.export import (
    EXPORT_FORMAT,
    HASH_KEY,
    check_compatible,
    describe_format,
    load_state_dict_checked,
    make_export,
    read_export,
    save_export,
    stats_to_tensors,
    summary_json,
    to_plain,
    verify_hash,
    weights_sha256,
)
from proact.errors import CheckpointError
from proact.training.nets import pin_architecture

__all__ = [
    "EXPORT_FORMAT",
    "HASH_KEY",
    "ExportedModel",
    "build_net",
    "check_compatible",
    "describe_format",
    "load_model",
    "load_state_dict_checked",
    "make_export",
    "read_export",
    "save_export",
    "stats_to_tensors",
    "summary_json",
    "to_plain",
    "verify_hash",
    "weights_sha256",
]

_ALLOWED_TARGET_PREFIX = "proact."


@dataclass
class ExportedModel:
    """A loaded ``model.pt``: the network with its weights and the data conventions."""

    net: Any  # torch.nn.Module, in eval mode
    config: dict
    motion_format: dict
    stats: dict  # name -> torch.Tensor
    meta: dict = field(default_factory=dict)
    path: str | None = None

    @property
    def stage(self) -> str | None:
        return self.config.get("stage")

    @property
    def preset(self) -> str | None:
        return self.config.get("preset")


def build_net(config: Mapping[str, Any]):
    """Rebuild the (untrained) network described by ``config["net"]``."""
    from hydra.utils import instantiate

    net_cfg = pin_architecture(to_plain(config["net"]), to_plain(config.get("dit") or {}))
    _check_targets(net_cfg)
    return instantiate(net_cfg, _convert_="all")


def _check_targets(node: Any) -> None:
    if isinstance(node, Mapping):
        target = node.get("_target_")
        if target is not None and not str(target).startswith(_ALLOWED_TARGET_PREFIX):
            raise CheckpointError(
                f"refusing to instantiate '{target}' from a checkpoint: only "
                f"'{_ALLOWED_TARGET_PREFIX}*' targets are allowed"
            )
        for v in node.values():
            _check_targets(v)
    elif isinstance(node, list):
        for v in node:
            _check_targets(v)


def load_model(
    path: str | Path,
    *,
    expect_preset: str | None = None,
    expect_motion_format: Any = None,
    expect_stage: str | tuple[str, ...] | None = None,
    map_location: str = "cpu",
) -> ExportedModel:
    """Load a ``model.pt`` (or a proact ``last.ckpt``, or a run folder) ready for inference.

    Example::

        m = load_model("outputs/train/backbone/<time>/model.pt", expect_preset="small")
        v = m.net(x, t, audio)

    Raises:
        CheckpointError: unreadable file, wrong stage/preset/motion format, or weights that
            do not fit the rebuilt network.
    """
    export = read_export(path)
    check_compatible(
        export,
        expect_preset=expect_preset,
        expect_motion_format=expect_motion_format,
        expect_stage=expect_stage,
        source=path,
    )
    net = build_net(export["config"])
    load_state_dict_checked(net, export["state_dict"], source=path)
    net.to(map_location).eval()
    return ExportedModel(
        net=net,
        config=export["config"],
        motion_format=export.get("motion_format", {}),
        stats=export.get("stats", {}),
        meta=export.get("meta", {}),
        path=str(path),
    )
