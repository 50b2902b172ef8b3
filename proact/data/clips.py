"""On-disk clip cache shared by every corpus (synthetic, Photoreal, SeG, G1-retargeted).

Layout under ``root``::

    manifest.json          format/version, corpus, fps, clip_len, feature_dim, motion_dim,
                           motion_format dict, config, splits, shard list, per-clip meta
    stats.npz              motion_mean/std (D,), audio_mean/std (362,) = agent||user,
                           computed over the train split only
    shards/<split>-XXXX.npz  motion (N,150,D) float32, audio_agent (N,150,181) float32,
                           audio_user (N,150,181) float32, clip_id (N,) str

Captions, labels and ground truth live in the manifest, not in the shards, so a tool can
inspect a corpus without loading any arrays.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from proact.core.constants import CLIP_LEN, FPS
from proact.core.constants import FEATURES_PER_STREAM as FEATURE_DIM
from proact.errors import DataError, MotionError

log = logging.getLogger(__name__)

FORMAT = "proact-clips"
VERSION = 1
SPLITS = ("train", "val", "test")
# stds are floored exactly as proact.motion.representation.NormStats does (max(std, 1e-3)),
# so a NormStats built from stats.npz normalises identically to the data modules: a
# (near) constant dimension is not blown up by a tiny std at test time
STD_FLOOR = 1e-3


@dataclass
class Clip:
    """One clip in memory.

    motion (T, D) float32, audio_agent (T, 181), audio_user (T, 181); T == clip_len.
    ``captions`` are all captions that may be drawn for this clip (the first is the
    default); ``meta`` is free-form JSON-serialisable ground truth.
    """

    clip_id: str
    split: str
    motion: np.ndarray
    audio_agent: np.ndarray
    audio_user: np.ndarray
    label: str = ""
    captions: list[str] = field(default_factory=list)
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def caption(self) -> str:
        return self.captions[0] if self.captions else ""


def _check_finite(arr: np.ndarray, what: str, path: str | Path | None, clip_id: str) -> None:
    if not np.all(np.isfinite(arr)):
        bad = int(np.size(arr) - np.count_nonzero(np.isfinite(arr)))
        err = MotionError if what == "motion" else DataError
        raise err(path, f"clip {clip_id!r}: {what} has {bad} NaN/Inf value(s)")


def _validate_clip(clip: Clip, clip_len: int, motion_dim: int, feature_dim: int) -> None:
    if clip.split not in SPLITS:
        raise DataError(
            None, f"clip {clip.clip_id!r}: unknown split {clip.split!r} (expected one of {SPLITS})"
        )
    shapes = {
        "motion": (clip.motion, (clip_len, motion_dim)),
        "audio_agent": (clip.audio_agent, (clip_len, feature_dim)),
        "audio_user": (clip.audio_user, (clip_len, feature_dim)),
    }
    for name, (arr, want) in shapes.items():
        if tuple(arr.shape) != want:
            err = MotionError if name == "motion" else DataError
            raise err(None, f"clip {clip.clip_id!r}: {name} has shape {tuple(arr.shape)}, expected {want}")
        _check_finite(arr, name, None, clip.clip_id)


def compute_stats(motion: np.ndarray, audio: np.ndarray) -> dict[str, np.ndarray]:
    """Per-dimension mean/std over all frames.

    motion (N, T, D), audio (N, T, 362) -> motion_mean/std (D,), audio_mean/std (362,).
    """

    def ms(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        flat = x.reshape(-1, x.shape[-1]).astype(np.float64)
        mean = flat.mean(0)
        std = flat.std(0)
        std = np.maximum(std, STD_FLOOR)
        return mean.astype(np.float32), std.astype(np.float32)

    mm, mstd = ms(motion)
    am, astd = ms(audio)
    return {"motion_mean": mm, "motion_std": mstd, "audio_mean": am, "audio_std": astd}


def write_clips(
    root: str | Path,
    clips: Iterable[Clip],
    *,
    corpus: str,
    motion_format: dict[str, Any],
    config: dict[str, Any] | None = None,
    extra: dict[str, Any] | None = None,
    shard_size: int = 256,
    clip_len: int = CLIP_LEN,
    feature_dim: int = FEATURE_DIM,
) -> dict[str, Any]:
    """Write clips to ``root`` in the shared layout and return the manifest.

    ``motion_format`` is ``MotionFormat.to_dict()``; its ``dim`` (or the clips' D) fixes
    the motion width. ``config`` records how the corpus was made (used for idempotence);
    ``extra`` is merged into the manifest top level (e.g. caption tables).
    Stats are computed over the train split (all clips if there is no train split).
    """
    root = Path(root)
    clips = list(clips)
    if not clips:
        raise DataError(root, "no clips to write")
    motion_dim = int(clips[0].motion.shape[-1])
    fmt_dim = motion_format.get("dim")
    if fmt_dim is not None and int(fmt_dim) != motion_dim:
        raise MotionError(root, f"motion_format dim {fmt_dim} != clip motion width {motion_dim}")
    ids = [c.clip_id for c in clips]
    if len(set(ids)) != len(ids):
        raise DataError(root, "duplicate clip ids")
    for c in clips:
        _validate_clip(c, clip_len, motion_dim, feature_dim)

    (root / "shards").mkdir(parents=True, exist_ok=True)
    for old in (root / "shards").glob("*.npz"):
        old.unlink()  # a rewrite must not leave shards of a previous, larger corpus behind

    shards, clip_meta, splits = _write_shards(root, clips, shard_size)

    train = [c for c in clips if c.split == "train"] or clips
    stats = compute_stats(
        np.stack([c.motion for c in train]),
        np.concatenate(
            [np.stack([c.audio_agent for c in train]), np.stack([c.audio_user for c in train])], -1
        ),
    )
    np.savez(root / "stats.npz", **stats)  # type: ignore[arg-type]

    manifest: dict[str, Any] = {
        "format": FORMAT,
        "version": VERSION,
        "corpus": corpus,
        "fps": FPS,
        "clip_len": clip_len,
        "feature_dim": feature_dim,
        "motion_dim": motion_dim,
        "motion_format": motion_format,
        "config": config or {},
        "splits": splits,
        "shards": shards,
        "stats": "stats.npz",
        "clips": clip_meta,
    }
    if extra:
        manifest.update(extra)
    # written last and atomically: a manifest on disk means the corpus is complete
    tmp = root / "manifest.json.tmp"
    tmp.write_text(json.dumps(manifest, indent=1))
    tmp.replace(root / "manifest.json")
    log.info(
        "wrote %d clips (%s) to %s",
        len(clips),
        ", ".join(f"{s}={splits[s]['n_clips']}" for s in SPLITS),
        root,
    )
    return manifest


def _write_shards(
    root: Path, clips: list[Clip], shard_size: int
) -> tuple[list[dict[str, Any]], list[dict[str, Any]], dict[str, dict[str, Any]]]:
    """Each split's clips in ``shards/<split>-NNNN.npz`` of at most ``shard_size`` clips ->
    (the shard list, one entry per clip, the per-split counts and shard files)."""
    shards: list[dict[str, Any]] = []
    clip_meta: list[dict[str, Any]] = []
    splits: dict[str, dict[str, Any]] = {}
    for split in SPLITS:
        members = [c for c in clips if c.split == split]
        splits[split] = {"n_clips": len(members), "shards": []}
        for k in range(0, len(members), shard_size):
            part = members[k : k + shard_size]
            rel = f"shards/{split}-{k // shard_size:04d}.npz"
            np.savez(
                root / rel,
                motion=np.stack([c.motion for c in part]).astype(np.float32),
                audio_agent=np.stack([c.audio_agent for c in part]).astype(np.float32),
                audio_user=np.stack([c.audio_user for c in part]).astype(np.float32),
                clip_id=np.array([c.clip_id for c in part]),
            )
            shards.append({"file": rel, "split": split, "n_clips": len(part)})
            splits[split]["shards"].append(rel)
            for i, c in enumerate(part):
                clip_meta.append(
                    {
                        "id": c.clip_id,
                        "split": split,
                        "shard": rel,
                        "index": i,
                        "label": c.label,
                        "caption": c.caption,
                        "captions": list(c.captions),
                        "meta": c.meta,
                    }
                )
    return shards, clip_meta, splits


def read_manifest(root: str | Path) -> dict[str, Any]:
    """Load and sanity-check ``<root>/manifest.json``; raises DataError naming the file."""
    path = Path(root) / "manifest.json"
    if not path.is_file():
        raise DataError(path, "manifest not found (run the corpus's data_prep script first)")
    try:
        manifest = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise DataError(path, f"manifest is not valid JSON: {exc}") from exc
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise DataError(
            path,
            f"not a {FORMAT} manifest (format={manifest.get('format') if isinstance(manifest, dict) else None!r})",
        )
    if int(manifest.get("version", -1)) != VERSION:
        raise DataError(
            path, f"unsupported manifest version {manifest.get('version')!r} (expected {VERSION})"
        )
    for key in ("fps", "clip_len", "feature_dim", "motion_dim", "motion_format", "splits", "shards", "clips"):
        if key not in manifest:
            raise DataError(path, f"manifest lacks the key {key!r}")
    if int(manifest["fps"]) != FPS:
        raise DataError(path, f"manifest fps {manifest['fps']} != library fps {FPS}")
    fmt_dim = manifest["motion_format"].get("dim") if isinstance(manifest["motion_format"], dict) else None
    if fmt_dim is not None and int(fmt_dim) != int(manifest["motion_dim"]):
        raise DataError(
            path, f"manifest mismatch: motion_format dim {fmt_dim} != motion_dim {manifest['motion_dim']}"
        )
    return manifest


def load_stats(root: str | Path) -> dict[str, np.ndarray]:
    """``<root>/stats.npz`` as dict motion_mean/std (D,), audio_mean/std (362,)."""
    path = Path(root) / "stats.npz"
    if not path.is_file():
        raise DataError(path, "stats file not found")
    try:
        with np.load(path) as z:
            stats = {
                k: np.asarray(z[k], dtype=np.float32)
                for k in ("motion_mean", "motion_std", "audio_mean", "audio_std")
            }
    except KeyError as exc:
        raise DataError(path, f"stats file lacks {exc}") from exc
    except (OSError, ValueError) as exc:
        raise DataError(path, f"unreadable stats file: {exc}") from exc
    for k, v in stats.items():
        if not np.all(np.isfinite(v)):
            raise DataError(path, f"{k} has NaN/Inf")
        if k.endswith("_std") and np.any(v <= 0):
            raise DataError(path, f"{k} has non-positive entries")
    return stats


def _load_shard(
    path: Path, n_expected: int, clip_len: int, motion_dim: int, feature_dim: int
) -> dict[str, np.ndarray]:
    if not path.is_file():
        raise DataError(path, "shard file listed in the manifest is missing")
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: np.asarray(z[k]) for k in ("motion", "audio_agent", "audio_user", "clip_id")}
    except KeyError as exc:
        raise DataError(path, f"shard lacks the array {exc}") from exc
    except (OSError, ValueError, EOFError) as exc:
        raise DataError(path, f"unreadable shard: {exc}") from exc
    want = {
        "motion": (n_expected, clip_len, motion_dim),
        "audio_agent": (n_expected, clip_len, feature_dim),
        "audio_user": (n_expected, clip_len, feature_dim),
        "clip_id": (n_expected,),
    }
    for k, shape in want.items():
        if tuple(arrays[k].shape) != shape:
            err = MotionError if k == "motion" else DataError
            raise err(
                path, f"manifest mismatch: {k} has shape {tuple(arrays[k].shape)}, manifest implies {shape}"
            )
    return arrays


class ClipDataset:
    """Map-style dataset over one split of a clip cache.

    Items are dicts: ``motion`` (T, D) float32 (raw, not normalised), ``audio_agent`` (T, 181),
    ``audio_user`` (T, 181), ``caption`` (str, "" if none), ``captions`` (list[str]),
    ``label`` (str), ``clip_id`` (str), ``meta`` (dict, ground truth). Arrays are loaded
    eagerly and validated once: NaN/Inf motion raises MotionError naming the shard and clip.
    """

    def __init__(self, root: str | Path, split: str = "train") -> None:
        self.root = Path(root)
        self.manifest = read_manifest(self.root)
        if split not in self.manifest["splits"]:
            raise DataError(
                self.root / "manifest.json",
                f"unknown split {split!r}; have {sorted(self.manifest['splits'])}",
            )
        self.split = split
        m = self.manifest
        clip_len, motion_dim, feature_dim = int(m["clip_len"]), int(m["motion_dim"]), int(m["feature_dim"])
        self.clips = [c for c in m["clips"] if c["split"] == split]
        by_shard: dict[str, list[dict[str, Any]]] = {}
        for c in self.clips:
            by_shard.setdefault(c["shard"], []).append(c)
        n_listed = {s["file"]: int(s["n_clips"]) for s in m["shards"]}
        parts: dict[str, list[np.ndarray]] = {"motion": [], "audio_agent": [], "audio_user": []}
        order: list[dict[str, Any]] = []
        for rel in m["splits"][split]["shards"]:
            path = self.root / rel
            members = sorted(by_shard.get(rel, []), key=lambda c: c["index"])
            if rel not in n_listed or n_listed[rel] != len(members):
                raise DataError(
                    path,
                    f"manifest mismatch: shard lists {n_listed.get(rel)} clips, clip table has {len(members)}",
                )
            arrays = _load_shard(path, len(members), clip_len, motion_dim, feature_dim)
            for c in members:
                if str(arrays["clip_id"][c["index"]]) != c["id"]:
                    raise DataError(
                        path,
                        f"manifest mismatch: index {c['index']} holds {arrays['clip_id'][c['index']]!r}, manifest says {c['id']!r}",
                    )
                _check_finite(arrays["motion"][c["index"]], "motion", path, c["id"])
                _check_finite(arrays["audio_agent"][c["index"]], "audio_agent", path, c["id"])
                _check_finite(arrays["audio_user"][c["index"]], "audio_user", path, c["id"])
            for k in parts:
                parts[k].append(arrays[k].astype(np.float32, copy=False))
            order.extend(members)
        if len(order) != len(self.clips):
            raise DataError(
                self.root / "manifest.json",
                f"manifest mismatch: split {split!r} has {len(self.clips)} clips but its shards hold {len(order)}",
            )
        self.clips = order
        empty = {
            "motion": (0, clip_len, motion_dim),
            "audio_agent": (0, clip_len, feature_dim),
            "audio_user": (0, clip_len, feature_dim),
        }
        self.motion = (
            np.concatenate(parts["motion"]) if parts["motion"] else np.zeros(empty["motion"], np.float32)
        )
        self.audio_agent = (
            np.concatenate(parts["audio_agent"])
            if parts["audio_agent"]
            else np.zeros(empty["audio_agent"], np.float32)
        )
        self.audio_user = (
            np.concatenate(parts["audio_user"])
            if parts["audio_user"]
            else np.zeros(empty["audio_user"], np.float32)
        )

    @property
    def motion_format(self) -> dict[str, Any]:
        return self.manifest["motion_format"]

    @property
    def stats(self) -> dict[str, np.ndarray]:
        return load_stats(self.root)

    def __len__(self) -> int:
        return len(self.clips)

    def __getitem__(self, i: int) -> dict[str, Any]:
        c = self.clips[i]
        return {
            "motion": self.motion[i],
            "audio_agent": self.audio_agent[i],
            "audio_user": self.audio_user[i],
            "caption": c.get("caption", ""),
            "captions": list(c.get("captions", [])),
            "label": c.get("label", ""),
            "clip_id": c["id"],
            "meta": c.get("meta", {}),
        }


def load_clips(root: str | Path, split: str) -> list[Clip]:
    """All clips of a split as :class:`Clip` objects (for rewriting or inspection)."""
    ds = ClipDataset(root, split)
    return [
        Clip(
            clip_id=c["id"],
            split=split,
            motion=ds.motion[i],
            audio_agent=ds.audio_agent[i],
            audio_user=ds.audio_user[i],
            label=c.get("label", ""),
            captions=list(c.get("captions", [])),
            meta=c.get("meta", {}),
        )
        for i, c in enumerate(ds.clips)
    ]
