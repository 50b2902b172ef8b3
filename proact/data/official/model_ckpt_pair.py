"""Whether an imported audio model and an imported ControlNet belong together: what the runtime
checks when it is given both (``ckpt=<audio model.pt> controlnet=<controlnet.pt>``).

The release's ControlNet carries its own frozen copy of the audio model (``base_dit``, imported
as ``base.*``); it streams from the ControlNet file alone. Given the audio model too, the two
must agree on: the architecture record (both ``official``, stages backbone / controlnet), every
architecture field the audio model has (width, depth, window, ...), each base tensor's name and
shape, the base weights' hash (sha256 over name, dtype, shape and bytes of every tensor, in name
order, as :func:`proact.core.export.weights_sha256` hashes a state_dict), the feature record,
the dialogue state they stream under and the normalisation stats.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from proact.core.export import _hash_tensors, read_export
from proact.errors import CheckpointError

BASE_PREFIX = "base."
#: OfficialConfig fields of the text branch only (the audio model's config has their defaults)
TEXT_FIELDS = (
    "controlnet",
    "text_dim",
    "text_width",
    "text_layers",
    "text_length",
    "text_time_len",
    "text_heads",
    "text_ff_mult",
)


def tensors_sha256(tensors: Mapping[str, Any]) -> str:
    """Hex sha256 of ``tensors`` (name, dtype, shape, bytes; name order)."""
    h = hashlib.sha256()
    _hash_tensors(h, "state_dict.", tensors)
    return h.hexdigest()


def base_state(controlnet_state: Mapping[str, Any]) -> dict[str, Any]:
    """The ControlNet's frozen audio model, under the audio model's own key names."""
    return {k[len(BASE_PREFIX) :]: v for k, v in controlnet_state.items() if k.startswith(BASE_PREFIX)}


def _architecture(bb: Mapping[str, Any], cn: Mapping[str, Any], b: str, c: str) -> list[str]:
    out = []
    for path, export, stage in ((b, bb, "backbone"), (c, cn, "controlnet")):
        cfg = export.get("config") or {}
        if cfg.get("architecture") != "official" or cfg.get("stage") != stage:
            out.append(
                f"{path} is architecture {cfg.get('architecture')!r} stage {cfg.get('stage')!r}, "
                f"not the released {stage} (architecture 'official', stage {stage!r})"
            )
    return out


def _fields(bb: Mapping[str, Any], cn: Mapping[str, Any], b: str, c: str) -> list[str]:
    nb = ((bb["config"].get("net") or {}).get("config")) or {}
    nc = ((cn["config"].get("net") or {}).get("config")) or {}
    return [
        f"net.config.{k}: {b} has {nb.get(k)!r}, {c} has {nc.get(k)!r}"
        for k in sorted(set(nb) | set(nc))
        if k not in TEXT_FIELDS and nb.get(k) != nc.get(k)
    ]


def _weights(bb: Mapping[str, Any], cn: Mapping[str, Any], b: str, c: str) -> list[str]:
    own, base = dict(bb["state_dict"]), base_state(cn["state_dict"])
    out = [f"{k}: only in {b}" for k in sorted(set(own) - set(base))]
    out += [f"base.{k}: only in {c}" for k in sorted(set(base) - set(own))]
    out += [
        f"{k} {tuple(own[k].shape)} in {b} vs base.{k} {tuple(base[k].shape)} in {c}"
        for k in sorted(set(own) & set(base))
        if tuple(own[k].shape) != tuple(base[k].shape)
    ]
    if not out:
        hb, hc = tensors_sha256(own), tensors_sha256(base)
        if hb != hc:
            out.append(
                f"the backbone's weights hash {hb[:16]} ({b}) differs from the ControlNet's frozen "
                f"base {hc[:16]} ({c}): the ControlNet was trained on another audio model"
            )
    return out


def _records(bb: Mapping[str, Any], cn: Mapping[str, Any], b: str, c: str) -> list[str]:
    out = []
    if (bb["config"].get("features") or {}) != (cn["config"].get("features") or {}):
        out.append(
            f"features: {b} records {bb['config'].get('features')}, {c} {cn['config'].get('features')}"
        )
    sb = (bb["config"].get("official") or {}).get("stream_state")
    sc = (cn["config"].get("official") or {}).get("stream_state")
    if sb != sc:
        out.append(f"official.stream_state: {b} streams under {sb}, {c} under {sc}")
    stb, stc = dict(bb.get("stats") or {}), dict(cn.get("stats") or {})
    if set(stb) != set(stc) or any(tensors_sha256({k: stb[k]}) != tensors_sha256({k: stc[k]}) for k in stb):
        out.append(
            f"stats: {b} has {sorted(stb) or 'none'}, {c} {sorted(stc) or 'none'} "
            "(import both with the same stats=)"
            if set(stb) != set(stc)
            else f"stats: the normalisation statistics of {b} and {c} differ (import both with the same stats=)"
        )
    return out


def is_official(path: str | Path) -> bool:
    return (read_export(path).get("config") or {}).get("architecture") == "official"


def check_pair(backbone: str | Path, controlnet: str | Path) -> None:
    """Refuse an audio model and a ControlNet that do not belong together (module docstring).

    Raises:
        CheckpointError: naming both files and every disagreement (field and both values, key
            and both shapes, or both hashes).
    """
    b, c = str(backbone), str(controlnet)
    bb, cn = read_export(backbone), read_export(controlnet)
    problems = _architecture(bb, cn, b, c)
    if not problems:
        problems = _fields(bb, cn, b, c) + _weights(bb, cn, b, c) + _records(bb, cn, b, c)
    if problems:
        shown = "; ".join(problems[:12]) + (f"; ... {len(problems) - 12} more" if len(problems) > 12 else "")
        raise CheckpointError(f"ckpt={b} and controlnet={c} do not belong together: {shown}")
