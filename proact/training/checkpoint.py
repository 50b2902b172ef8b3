"""Exported model files (`model.pt`) and their safe loading.

A training run leaves two kinds of file:

* Lightning's ``checkpoints/last.ckpt`` -- the full training state (optimiser, loops), used
  to resume. The module also stores the export metadata in it under ``"proact_export"``,
  so a ``.ckpt`` can be loaded for inference the same way.
* ``model.pt`` -- what inference needs and nothing else, loadable with
  ``torch.load(path, weights_only=True)`` (only tensors, numbers, strings, lists, dicts)::

      {"format": "proact-model/1",
       "state_dict": {name: Tensor},                  # the network (net.* without prefix)
       "config": {"stage": str, "preset": str | None, "net": {"_target_": ..., ...},
                  "dit": {DiTConfig fields}, ...},   # plain dict, rebuilds the network
       "motion_format": {...},                        # MotionFormat.to_dict() of the data
       "stats": {name: Tensor},                       # normalisation stats of the data
       "meta": {"global_step": int, "epoch": int, "proact_version": str}}

The network is rebuilt from ``config["net"]`` with Hydra's ``instantiate``; only targets in
the ``proact.`` namespace are accepted, so loading a file never imports or calls arbitrary
code (the point of ``weights_only=True`` would be lost otherwise).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from proact.errors import CheckpointError

EXPORT_FORMAT = "proact-model/1"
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


def to_plain(obj: Any) -> Any:
    """Turn OmegaConf containers, dataclasses, numpy values and tuples into plain Python.

    The result only holds dict/list/str/int/float/bool/None (and tensors, left as they
    are), which is what ``torch.load(weights_only=True)`` accepts.
    """
    import torch

    try:  # OmegaConf is optional for callers that only load
        from omegaconf import DictConfig, ListConfig, OmegaConf

        if isinstance(obj, (DictConfig, ListConfig)):
            return to_plain(OmegaConf.to_container(obj, resolve=True))
    except ImportError:  # pragma: no cover - hydra ships omegaconf
        pass
    if isinstance(obj, torch.Tensor):
        return obj.detach().cpu()
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return to_plain(dataclasses.asdict(obj))
    if isinstance(obj, Mapping):
        return {str(k): to_plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_plain(v) for v in obj]
    if hasattr(obj, "tolist") and hasattr(obj, "dtype"):  # numpy array or scalar
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    if obj is None or isinstance(obj, (str, int, float, bool)):
        return obj
    raise CheckpointError(f"cannot store a {type(obj).__name__} in a weights-only checkpoint: {obj!r}")


def stats_to_tensors(stats: Mapping[str, Any]) -> dict:
    """Normalisation stats (numpy arrays, lists or tensors) as float32 CPU tensors."""
    import numpy as np
    import torch

    out = {}
    for name, value in stats.items():
        if isinstance(value, torch.Tensor):
            out[str(name)] = value.detach().cpu().float()
        else:
            out[str(name)] = torch.as_tensor(np.asarray(value, dtype=np.float32))
    return out


def make_export(
    state_dict: Mapping[str, Any],
    config: Mapping[str, Any],
    motion_format: Mapping[str, Any],
    stats: Mapping[str, Any],
    meta: Mapping[str, Any] | None = None,
) -> dict:
    """Assemble the ``model.pt`` dict (see the module docstring)."""
    import proact

    config = to_plain(config)
    if "stage" not in config:
        raise CheckpointError("export config needs a 'stage' entry")
    if "net" not in config or "_target_" not in config["net"]:
        raise CheckpointError("export config needs 'net' with a '_target_' to rebuild the network")
    return {
        "format": EXPORT_FORMAT,
        "state_dict": {k: v.detach().cpu() for k, v in state_dict.items()},
        "config": config,
        "motion_format": to_plain(motion_format),
        "stats": stats_to_tensors(stats),
        "meta": {"proact_version": proact.__version__, **to_plain(dict(meta or {}))},
    }


def save_export(path: str | Path, export: Mapping[str, Any]) -> Path:
    """Write ``export`` with ``torch.save`` and check it reloads with ``weights_only=True``."""
    import torch

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(dict(export), tmp)
    try:
        torch.load(tmp, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - re-raised with the reason
        tmp.unlink(missing_ok=True)
        raise CheckpointError(f"{path}: export is not weights-only loadable: {exc}") from exc
    tmp.replace(path)  # atomic: a crash never leaves a half-written model.pt
    return path


def read_export(path: str | Path) -> dict:
    """Read a ``model.pt`` (or a Lightning ``.ckpt`` written by proact) as an export dict.

    Raises:
        CheckpointError: the file is missing, not weights-only loadable, or not a proact
            model.
    """
    import torch

    path = Path(path)
    if path.is_dir():  # a run folder: prefer its model.pt, else its last.ckpt
        for cand in (path / "model.pt", path / "checkpoints" / "last.ckpt"):
            if cand.exists():
                path = cand
                break
    if not path.exists():
        raise CheckpointError(f"{path}: checkpoint file does not exist")
    try:
        raw = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001
        raise CheckpointError(f"{path}: cannot be loaded with torch.load(weights_only=True): {exc}") from exc
    if not isinstance(raw, dict):
        raise CheckpointError(f"{path}: expected a dict, found {type(raw).__name__}")
    if raw.get("format") == EXPORT_FORMAT:
        return raw
    if "proact_export" in raw and "state_dict" in raw:  # Lightning checkpoint of a proact module
        export = dict(raw["proact_export"])
        prefix = "net."
        export["state_dict"] = {
            k[len(prefix):]: v for k, v in raw["state_dict"].items() if k.startswith(prefix)
        }
        export.setdefault("meta", {})
        export["meta"] = {**export["meta"], "global_step": raw.get("global_step"), "epoch": raw.get("epoch")}
        export["format"] = EXPORT_FORMAT
        return export
    raise CheckpointError(
        f"{path}: not a proact model (no 'format': '{EXPORT_FORMAT}' entry and no 'proact_export' "
        "metadata); was it written by `python -m proact.train`?"
    )


def describe_format(fmt: Mapping[str, Any]) -> str:
    """One-line description of a motion-format dict for error messages."""
    name = fmt.get("name", "?")
    dim = fmt.get("dim")
    skel = fmt.get("skeleton", {}) if isinstance(fmt.get("skeleton"), Mapping) else {}
    names = skel.get("names") or fmt.get("joint_names") or []
    bits = [f"'{name}'"]
    if dim is not None:
        bits.append(f"D={dim}")
    if names:
        bits.append(f"{len(names)} joints")
    return " ".join(bits)


def _format_key(fmt: Mapping[str, Any]) -> tuple:
    skel = fmt.get("skeleton", {}) if isinstance(fmt.get("skeleton"), Mapping) else {}
    names = tuple(skel.get("names") or fmt.get("joint_names") or ())
    parents = tuple(skel.get("parents") or fmt.get("parents") or ())
    return (fmt.get("kind"), fmt.get("name"), fmt.get("dim"), names, parents)


def check_compatible(
    export: Mapping[str, Any],
    *,
    expect_preset: str | None = None,
    expect_motion_format: Any = None,
    expect_stage: str | tuple[str, ...] | None = None,
    source: str | Path | None = None,
) -> None:
    """Raise :class:`CheckpointError` when ``export`` does not fit what the caller needs.

    ``expect_motion_format`` is a dict or anything with ``to_dict()`` (a MotionFormat).
    Formats are compared on name, dimension, joint names and parents.
    """
    where = f"{source}: " if source else ""
    config = export.get("config", {})
    if expect_stage is not None:
        stages = (expect_stage,) if isinstance(expect_stage, str) else tuple(expect_stage)
        if config.get("stage") not in stages:
            raise CheckpointError(
                f"{where}checkpoint was trained by stage '{config.get('stage')}', "
                f"expected stage {' or '.join(repr(s) for s in stages)}"
            )
    if expect_preset is not None and config.get("preset") != expect_preset:
        raise CheckpointError(
            f"{where}checkpoint holds preset '{config.get('preset')}' "
            f"({_arch_summary(config)}) but preset '{expect_preset}' was requested; "
            f"pick the matching model config (e.g. model=backbone_{config.get('preset')}) "
            "or the matching checkpoint"
        )
    if expect_motion_format is not None:
        want = expect_motion_format.to_dict() if hasattr(expect_motion_format, "to_dict") else expect_motion_format
        want = to_plain(want)
        have = export.get("motion_format", {})
        if _format_key(have) != _format_key(want):
            raise CheckpointError(
                f"{where}checkpoint motion format {describe_format(have)} does not match the "
                f"requested motion format {describe_format(want)}; a model only generates the "
                "skeleton it was trained on"
            )


def _arch_summary(config: Mapping[str, Any]) -> str:
    dit = config.get("dit") or {}
    keys = ("width", "depth", "heads", "motion_dim")
    return ", ".join(f"{k}={dit[k]}" for k in keys if k in dit) or "unknown architecture"


def build_net(config: Mapping[str, Any]):
    """Rebuild the (untrained) network described by ``config["net"]``."""
    from hydra.utils import instantiate

    from proact.training.nets import pin_architecture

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


def load_state_dict_checked(net, state_dict: Mapping[str, Any], source: str | Path | None = None) -> None:
    """``net.load_state_dict`` that reports missing/unexpected keys and shape mismatches."""
    where = f"{source}: " if source else ""
    own = net.state_dict()
    missing = [k for k in own if k not in state_dict]
    unexpected = [k for k in state_dict if k not in own]
    shapes = [
        f"{k} {tuple(state_dict[k].shape)} vs model {tuple(own[k].shape)}"
        for k in own
        if k in state_dict and tuple(state_dict[k].shape) != tuple(own[k].shape)
    ]
    if missing or unexpected or shapes:
        parts = []
        if shapes:
            parts.append(f"{len(shapes)} shape mismatches (first: {shapes[0]})")
        if missing:
            parts.append(f"{len(missing)} missing keys (first: {missing[0]})")
        if unexpected:
            parts.append(f"{len(unexpected)} unexpected keys (first: {unexpected[0]})")
        raise CheckpointError(f"{where}weights do not fit the network: " + "; ".join(parts))
    net.load_state_dict(state_dict, strict=True)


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


def summary_json(export: Mapping[str, Any]) -> str:
    """The export without its tensors, as JSON (for logs and reports)."""
    slim = {k: v for k, v in export.items() if k not in ("state_dict", "stats")}
    slim["stats"] = {k: list(v.shape) for k, v in export.get("stats", {}).items()}
    slim["num_tensors"] = len(export.get("state_dict", {}))
    return json.dumps(to_plain(slim), indent=2)
