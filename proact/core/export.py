"""The exported model file (`model.pt`): its format, writing, reading and hash check.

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
       "meta": {"global_step": int, "epoch": int, "proact_version": str},
       # config["features"]: the audio feature configuration the model was trained on
       # ({"tempogram": "causal"|"centered", "lookahead_frames": int, ...}; "layout":
       # "official" for the authors' 181-d features, absent = proact's); see check_features
       # config["architecture"]: "official" for the authors' released network (issue 28),
       # absent = proact's DiT family
       "sha256": str}                                 # content hash, see weights_sha256

``sha256`` (:func:`weights_sha256`) covers the weights, the stats, the config and the motion
format, and :func:`read_export` recomputes it: ``torch.load`` has no checksum of its own, so
one flipped byte in a weight would otherwise load silently as a different network. A
``model.pt`` written before hashes existed has no ``sha256``; it still loads, with a logged
warning (users hold such files and have no way to re-hash them but to re-export). Lightning
``.ckpt`` files are training state rewritten every epoch and are not hashed.

This module reads and writes the file only; rebuilding the network from ``config["net"]``
(Hydra, only ``proact.*`` targets) is :func:`proact.training.checkpoint.load_model`, one
layer up, because it needs the network classes.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from proact.core.constants import VERSION
from proact.errors import CheckpointError

EXPORT_FORMAT = "proact-model/1"
HASH_KEY = "sha256"

log = logging.getLogger(__name__)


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
        "meta": {"proact_version": VERSION, **to_plain(dict(meta or {}))},
    }


def _hash_tensors(h: Any, prefix: str, tensors: Mapping[str, Any]) -> None:
    import torch

    for name in sorted(tensors):
        t = tensors[name]
        if not isinstance(t, torch.Tensor):
            raise CheckpointError(f"{prefix}{name!r} is a {type(t).__name__}, not a tensor")
        t = t.detach().cpu().contiguous()
        # name, dtype and shape go in too: the same bytes reinterpreted are another network
        h.update(f"{prefix}{name}|{t.dtype}|{tuple(t.shape)}\n".encode())
        h.update(t.reshape(-1).view(torch.uint8).numpy().tobytes() if t.numel() else b"")


def weights_sha256(export: Mapping[str, Any]) -> str:
    """Hex sha256 of an export's ``state_dict`` and ``stats`` tensors (name, dtype, shape,
    bytes, in name order) and of its ``config`` and ``motion_format`` as canonical JSON.

    ``meta`` is left out on purpose: it records where and when, not what the model computes.
    """
    h = hashlib.sha256()
    _hash_tensors(h, "state_dict.", export.get("state_dict", {}))
    _hash_tensors(h, "stats.", export.get("stats", {}))
    for key in ("config", "motion_format"):
        h.update(
            f"{key}=".encode() + json.dumps(to_plain(export.get(key, {})), sort_keys=True).encode() + b"\n"
        )
    return h.hexdigest()


def verify_hash(export: Mapping[str, Any], source: str | Path | None = None) -> bool:
    """Raise :class:`CheckpointError` if ``export``'s stored ``sha256`` does not match its
    content; return False (after a logged warning) for a file without one, True when it matches."""
    where = f"{source}: " if source else ""
    stored = export.get(HASH_KEY)
    if stored is None:
        log.warning(
            "%scheckpoint has no %s (written before proact stored weight hashes): loaded unverified; "
            "re-export it to add one",
            where,
            HASH_KEY,
        )
        return False
    actual = weights_sha256(export)
    if stored != actual:
        raise CheckpointError(
            f"{where}checkpoint is corrupt or was modified: its weights hash to "
            f"{actual[:16]}..., the file records {str(stored)[:16]}..."
        )
    return True


def save_export(path: str | Path, export: Mapping[str, Any]) -> Path:
    """Write ``export`` (with its ``sha256``, see :func:`weights_sha256`) with ``torch.save``
    and check it reloads with ``weights_only=True`` and the same hash."""
    import torch

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    export = {**dict(export), HASH_KEY: weights_sha256(export)}
    torch.save(export, tmp)
    try:
        verify_hash(_torch_load(tmp, shown_as=path), source=path)
    except CheckpointError as exc:
        tmp.unlink(missing_ok=True)
        raise CheckpointError(f"{path}: the export does not reload: {exc}") from exc
    tmp.replace(path)  # atomic: a crash never leaves a half-written model.pt
    return path


def read_export(path: str | Path) -> dict:
    """Read a ``model.pt`` (or a Lightning ``.ckpt`` written by proact) as an export dict.

    Raises:
        CheckpointError: the file is missing, empty, corrupt (including a weights hash that
            does not match), not weights-only loadable, or not a proact model.
    """
    path = Path(path)
    if path.is_dir():  # a run folder: prefer its model.pt, else its last.ckpt
        for cand in (path / "model.pt", path / "checkpoints" / "last.ckpt"):
            if cand.exists():
                path = cand
                break
    if not path.exists():
        raise CheckpointError(f"{path}: checkpoint file does not exist")
    raw = _torch_load(path)
    if not isinstance(raw, dict):
        raise CheckpointError(f"{path}: expected a dict, found {type(raw).__name__}")
    if raw.get("format") == EXPORT_FORMAT:
        verify_hash(raw, source=path)
        return raw
    if "proact_export" in raw and "state_dict" in raw:  # Lightning checkpoint of a proact module
        export = dict(raw["proact_export"])
        prefix = "net."
        export["state_dict"] = {
            k[len(prefix) :]: v for k, v in raw["state_dict"].items() if k.startswith(prefix)
        }
        export.setdefault("meta", {})
        export["meta"] = {**export["meta"], "global_step": raw.get("global_step"), "epoch": raw.get("epoch")}
        export["format"] = EXPORT_FORMAT
        return export
    raise CheckpointError(
        f"{path}: not a proact model (no 'format': '{EXPORT_FORMAT}' entry and no 'proact_export' "
        "metadata); was it written by `python -m proact.train`?"
    )


_UNSAFE_GLOBAL = re.compile(r"Unsupported global: GLOBAL ([\w.]+)")


def _torch_load(path: Path, shown_as: Path | None = None) -> Any:
    """``torch.load(weights_only=True)`` with every failure as a :class:`CheckpointError`.

    Torch's own message for a pickled object advises re-running with weights-only loading
    switched off, which executes whatever the file contains; it is never passed on.
    """
    import pickle

    import torch

    name = shown_as or path
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise CheckpointError(f"{name}: cannot read: {exc.strerror or exc}") from None
    if size == 0:
        raise CheckpointError(f"{name}: empty file (0 bytes): not a checkpoint; was the save interrupted?")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        m = _UNSAFE_GLOBAL.search(str(exc))
        what = (
            f"the Python object {m.group(1)}" if m else "a Python object that is not a tensor or plain value"
        )
        raise CheckpointError(
            f"{name}: not a weights-only checkpoint: it stores {what}, which torch.load(weights_only=True) "
            "refuses; proact loads only tensors, numbers, strings, lists and dicts and never unpickles code. "
            "Re-export the model with proact (save_export) from a trusted copy"
        ) from None
    except Exception as exc:  # noqa: BLE001 - torch raises RuntimeError/EOFError/... for corrupt files
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        if "weights_only" in first:  # never relay advice to turn the safe loader off
            first = type(exc).__name__
        raise CheckpointError(f"{name}: corrupt or truncated checkpoint ({size} bytes): {first}") from None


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
        want = (
            expect_motion_format.to_dict()
            if hasattr(expect_motion_format, "to_dict")
            else expect_motion_format
        )
        want = to_plain(want)
        have = export.get("motion_format", {})
        if _format_key(have) != _format_key(want):
            raise CheckpointError(
                f"{where}checkpoint motion format {describe_format(have)} does not match the "
                f"requested motion format {describe_format(want)}; a model only generates the "
                "skeleton it was trained on"
            )


FEATURE_KEY = "features"
PROACT_LAYOUT = "proact"  # the feature layout a record without "layout" means


def describe_features(features: Mapping[str, Any] | None) -> str:
    """One-line description of a feature record for error messages."""
    if not features:
        return "unrecorded features"
    bits = [f"tempogram={features.get('tempogram')!r}"]
    if features.get("layout", PROACT_LAYOUT) != PROACT_LAYOUT:
        bits.insert(0, f"the {features['layout']!r} feature layout")
    if features.get("lookahead_frames") is not None:
        bits.append(f"look-ahead {features['lookahead_frames']} frames")
    return ", ".join(bits)


def check_features(
    recorded: Mapping[str, Any] | None,
    runtime: Mapping[str, Any],
    source: str | Path | None = None,
) -> bool:
    """Raise :class:`CheckpointError` when a checkpoint's feature record differs from the
    features the runtime computes; the message names both.

    ``recorded`` is ``export["config"]["features"]``. A checkpoint written before the record
    existed has none: it loads with a logged warning (False), like a pre-hash file, since its
    owner cannot add one but by re-training. True when both records agree.
    """
    where = f"{source}: " if source else ""
    if not recorded:
        log.warning(
            "%scheckpoint records no feature configuration (written before proact recorded it): "
            "assumed to match the runtime's %s",
            where,
            describe_features(runtime),
        )
        return False
    keys = [k for k in ("tempogram", "lookahead_frames", "fps", "dim") if k in recorded and k in runtime]
    if "tempogram" not in keys:
        raise CheckpointError(f"{where}feature record {dict(recorded)} has no 'tempogram' entry")
    diff = [k for k in keys if recorded[k] != runtime[k]]
    if recorded.get("layout", PROACT_LAYOUT) != runtime.get("layout", PROACT_LAYOUT):
        diff.insert(0, "layout")
    if diff:
        raise CheckpointError(
            f"{where}checkpoint was trained on {describe_features(recorded)} but the runtime computes "
            f"{describe_features(runtime)} (differs in {', '.join(diff)}); run the runtime with "
            f"tempogram={recorded['tempogram']} or use a checkpoint trained on the runtime's features"
        )
    return True


def _arch_summary(config: Mapping[str, Any]) -> str:
    if config.get("architecture") == "official":
        oc = (config.get("net") or {}).get("config") or {}
        keys = ("width", "depth", "heads", "motion_dim")
        return "official: " + ", ".join(f"{k}={oc[k]}" for k in keys if k in oc)
    dit = config.get("dit") or {}
    keys = ("width", "depth", "heads", "motion_dim")
    return ", ".join(f"{k}={dit[k]}" for k in keys if k in dit) or "unknown architecture"


def list_keys(keys: list[str], limit: int = 12) -> str:
    """Up to ``limit`` of ``keys``, comma-separated, with how many more there are."""
    more = f" ... and {len(keys) - limit} more" if len(keys) > limit else ""
    return ", ".join(keys[:limit]) + more


def check_state_dict(
    own: Mapping[str, Any],
    given: Mapping[str, Any],
    source: str | Path | None = None,
    *,
    what: str = "weights do not fit the network",
    name_of: Mapping[str, str] | None = None,
    shape_hint: str = "",
) -> None:
    """Raise :class:`CheckpointError` unless ``given`` has exactly the keys of ``own`` (a
    network's ``state_dict``), each with its shape; the one key/shape check of every loader.

    ``name_of`` maps a key of ``given`` to the name its file used (a renamed import: the
    authors' checkpoints, :mod:`proact.data.official.model_ckpt`), so that unexpected keys and
    shape mismatches name what the user's file holds: ``file_key (file shape) vs model key
    (model shape)``. The message lists up to 12 keys of each kind (6 shape mismatches), with
    how many there are; ``what`` opens it, ``shape_hint`` follows the mismatch count.
    """
    where = f"{source}: " if source else ""
    name_of = name_of or {}
    missing = [k for k in own if k not in given]
    unexpected = [name_of.get(k, k) for k in given if k not in own]
    shapes = []
    for k, v in given.items():
        if k in own and tuple(v.shape) != tuple(own[k].shape):
            theirs = name_of.get(k, k)
            ours = f"model {k}" if theirs != k else "model"
            shapes.append(f"{theirs} {tuple(v.shape)} vs {ours} {tuple(own[k].shape)}")
    parts = []
    if shapes:
        parts.append(f"{len(shapes)} shape mismatches{shape_hint}: {list_keys(shapes, 6)}")
    if missing:
        parts.append(f"{len(missing)} missing keys: {list_keys(missing)}")
    if unexpected:
        parts.append(f"{len(unexpected)} unexpected keys: {list_keys(unexpected)}")
    if parts:
        raise CheckpointError(f"{where}{what}: " + "; ".join(parts))


def load_state_dict_checked(net, state_dict: Mapping[str, Any], source: str | Path | None = None) -> None:
    """``net.load_state_dict`` after :func:`check_state_dict` (missing/unexpected keys and
    shape mismatches reported, every key named)."""
    check_state_dict(net.state_dict(), state_dict, source)
    net.load_state_dict(state_dict, strict=True)


def summary_json(export: Mapping[str, Any]) -> str:
    """The export without its tensors, as JSON (for logs and reports)."""
    slim = {k: v for k, v in export.items() if k not in ("state_dict", "stats")}
    slim["stats"] = {k: list(v.shape) for k, v in export.get("stats", {}).items()}
    slim["num_tensors"] = len(export.get("state_dict", {}))
    return json.dumps(to_plain(slim), indent=2)
