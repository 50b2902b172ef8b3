"""Convert one of the authors' checkpoints into proact's ``model.pt`` (with its hash).

``python data_prep/import_official_model.py ckpt=model_800.pt config=controlnet.yaml out=model.pt``

The network is :mod:`proact.motion.official` built from the release's YAML (``model:`` and,
for the ControlNet, ``controlnet:``); its weights come from the checkpoint through
:mod:`proact.data.official.model_ckpt`. The export records ``architecture: official``, the
released 31-value motion layout (``kind: params``: proact has no skeleton for it yet) and the
release's feature layout, so a runtime computing proact's features refuses it
(:func:`proact.core.export.check_features`).
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from proact.core.export import make_export, save_export
from proact.data.official.model_ckpt import check_against, read_release_checkpoint
from proact.data.official.motion_layout import FORMAT_NAME, OFFICIAL_31, UNIT
from proact.errors import CheckpointError, ConfigError
from proact.motion.official import OfficialConfig, build_official_net

ARCHITECTURE = "official"
RELEASE = "ProActRobot/ProAct-Official@6b3affccfdb3809da1ae06b6c68b1a44d6cb9118"


def release_config(path: str | Path, kind: str) -> OfficialConfig:
    """The architecture in the release's YAML; ``kind`` audio | controlnet."""
    from omegaconf import OmegaConf

    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{p}: config file not found")
    try:
        raw = OmegaConf.to_container(OmegaConf.load(p), resolve=False)
    except Exception as exc:  # noqa: BLE001 - yaml/omegaconf raise many types for a bad file
        raise ConfigError(f"{p}: not a readable YAML config: {exc}") from None
    if not isinstance(raw, Mapping) or not isinstance(raw.get("model"), Mapping):
        raise ConfigError(f"{p}: the release's config has a 'model:' section; this one has none")
    cn = raw.get("controlnet") if kind == "controlnet" else None
    if kind == "controlnet" and not isinstance(cn, Mapping):
        raise ConfigError(
            f"{p}: the checkpoint is a ControlNet but the config has no 'controlnet:' section "
            "(use the release's configs/inference/controlnet.yaml)"
        )
    return OfficialConfig.from_release(raw["model"], cn, source=str(p))


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _kind_of(ckpt: Path, kind: str) -> str:
    if kind in ("audio", "controlnet"):
        return kind
    if kind != "auto":
        raise ConfigError(f"kind must be auto, audio or controlnet, got {kind!r}")
    from proact.core.export import _torch_load
    from proact.data.official.model_ckpt import network_state

    net, _, _ = network_state(_torch_load(ckpt), str(ckpt))
    return "controlnet" if any(k.startswith(("base_dit.", "control_net.")) for k in net) else "audio"


def release_stats(path: str | Path | None, cfg: OfficialConfig) -> dict[str, Any]:
    """Normalisation stats for the export from a ``stats.npz`` with motion_mean/std (D,) and
    audio_mean/std (A,) per speaker (applied to both, as the server does) or (2A,); {} for None.

    The release keeps them as joblib pickles (output_scaler.sav, input_scaler.sav), which proact
    never unpickles; their ``mean_`` / ``scale_`` arrays saved with numpy are what this reads.
    """
    if path is None:
        return {}
    import numpy as np

    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{p}: stats file not found")
    with np.load(p) as z:
        got = {k: np.asarray(z[k], dtype=np.float32).reshape(-1) for k in z.files}
    want = {
        "motion_mean": cfg.motion_dim,
        "motion_std": cfg.motion_dim,
        "audio_mean": cfg.stream_dim,
        "audio_std": cfg.stream_dim,
    }
    out = {}
    for key, n in want.items():
        if key not in got:
            raise CheckpointError(f"{p}: stats lack {key} (have {sorted(got)})")
        v = got[key]
        if key.startswith("audio") and v.size == n:
            v = np.concatenate([v, v])  # one speaker's scaler for agent and user
        if v.size != (2 * n if key.startswith("audio") else n):
            raise CheckpointError(
                f"{p}: {key} has {v.size} values; the config needs {2 * n if key.startswith('audio') else n}"
            )
        if not np.isfinite(v).all() or (key.endswith("_std") and (v <= 0).any()):
            raise CheckpointError(f"{p}: {key} holds NaN/Inf or a non-positive std")
        out[key] = v
    return out


def _export_config(
    cfg: Any,
    ckpt: Path,
    conv: Any,
    features: Mapping[str, Any] | None,
    stream_state: int,
    text_encoder: Mapping[str, Any] | None,
) -> dict[str, Any]:
    """The ``config`` an imported model records: the network, the release's provenance, the
    feature record and (a ControlNet) the caption encoder it reads."""
    export_cfg: dict[str, Any] = {
        "stage": "controlnet" if cfg.controlnet else "backbone",
        "preset": ARCHITECTURE,
        "architecture": ARCHITECTURE,
        "net": {"_target_": "proact.motion.official.build_official_net", "config": cfg.to_dict()},
        "official": {
            "release": RELEASE,
            "source": ckpt.name,
            "source_sha256": _sha256(ckpt),
            "epoch": conv.epoch,
            "dropped_keys": conv.dropped,
            "stream_state": stream_state,
        },
        "features": dict(features or {}),
    }
    if cfg.controlnet:
        export_cfg["text_encoder"] = dict(text_encoder or {})
    return export_cfg


def _motion_format(cfg: Any) -> dict[str, Any]:
    """The release's 31-value motion format record."""
    return {
        "kind": "params",
        "name": FORMAT_NAME,
        "dim": cfg.motion_dim,
        "layout": "waist 3 + 2 x (arm 7 + hand 7), standardised (the release's output_scaler)",
        **({"values": list(OFFICIAL_31), "unit": UNIT} if cfg.motion_dim == len(OFFICIAL_31) else {}),
    }


def import_release(
    ckpt: str | Path,
    config: str | Path,
    out: str | Path,
    kind: str = "auto",
    features: Mapping[str, Any] | None = None,
    stats: str | Path | None = None,
    stream_state: int | None = None,
    text_encoder: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Write ``out`` (a proact ``model.pt``) from the release's ``ckpt`` and ``config``;
    ``features`` is the feature record and ``stream_state`` the dialogue state proact streams
    the audio model under (both by default from configs/data_prep/import_official_model.yaml);
    ``stats`` an optional stats.npz (:func:`release_stats`); ``text_encoder`` the caption
    encoder a ControlNet's export records (:mod:`proact.motion.official.text`; by default the
    release's CLIP, from the same YAML).

    Returns a summary (architecture, parameter count, dropped keys, hash).

    Raises:
        CheckpointError: an unreadable or truncated file, another architecture, keys or
            shapes that do not fit the config (every key named, both shapes given).
        ConfigError: a config that is not the release's.
    """
    ckpt = Path(ckpt)
    if features is None or stream_state is None or text_encoder is None:  # their one home: the YAML
        from proact.cli import load_defaults

        defaults = load_defaults("data_prep/import_official_model")
        features = defaults["features"] if features is None else features
        stream_state = int(defaults["stream_state"]) if stream_state is None else int(stream_state)
        text_encoder = defaults["text_encoder"] if text_encoder is None else text_encoder
    if stream_state not in (0, 1, 2):
        raise ConfigError(f"stream_state={stream_state}: the release's states are stand 0, sit 1, walk 2")
    kind = _kind_of(ckpt, kind)
    cfg = release_config(config, kind)
    net = build_official_net(cfg.to_dict())
    conv = read_release_checkpoint(ckpt, controlnet=cfg.controlnet)
    check_against(net, conv, str(ckpt))
    net.load_state_dict(conv.state, strict=True)
    export_cfg = _export_config(cfg, ckpt, conv, features, stream_state, text_encoder)
    motion_format = _motion_format(cfg)
    export = make_export(
        net.state_dict(),
        export_cfg,
        motion_format,
        stats=release_stats(stats, cfg),
        meta={"source": "import_official_model", "epoch": conv.epoch},
    )
    path = save_export(out, export)
    from proact.core.export import read_export

    written = read_export(path)
    if (
        written["config"]["architecture"] != ARCHITECTURE
    ):  # pragma: no cover - save_export's reload guards this
        raise CheckpointError(f"{path}: export lost its architecture record")
    n = sum(v.numel() for v in net.parameters())
    return {
        "out": str(path),
        "kind": kind,
        "params": n,
        "epoch": conv.epoch,
        "dropped": len(conv.dropped),
        "sha256": written["sha256"],
        "source_sha256": export_cfg["official"]["source_sha256"],
    }
