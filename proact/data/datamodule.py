"""LightningDataModules over the clip cache: audio-motion and text-motion windows.

Each training sample is a random ``window``-frame crop of a 150-frame clip, normalised with
the corpus's train statistics, plus a random prefix length l in [0, prefix_max]: the
generator clamps the first l frames to ground truth during training, as the streaming
sampler clamps its overlap at inference (EDGE-style inpainting).

All randomness (window start, prefix length, caption choice, noise audio) is drawn by
:class:`WindowSampler` in the main process from one seeded generator, so a seed fixes the
batches whatever ``num_workers`` is. Validation/test windows are a fixed grid over each clip
with prefix lengths from a fixed per-split seed, so every evaluation sees the same samples.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np

from proact._lazy import require
from proact.core.constants import DEFAULT_OVERLAP, DEFAULT_WINDOW
from proact.core.export import read_export
from proact.data.clips import STD_FLOOR, ClipDataset, load_stats, read_manifest
from proact.errors import ConfigError, DataError

torch = require("torch", "data modules")
require("lightning", "data modules")
import lightning as L  # noqa: E402  (after require: a missing extra names itself)
from torch.utils.data import DataLoader, Dataset, Sampler  # noqa: E402


class WindowSampler(Sampler):
    """Yields ``(clip_index, start, prefix_len, caption_index, noise_seed)`` tuples.

    Train mode: ``windows_per_clip`` random windows per clip per epoch, shuffled; each
    ``__iter__`` call (one epoch) continues the same generator, so epochs differ but the
    whole run is fixed by ``seed``. Eval mode: starts on a regular grid covering the clip,
    prefix lengths and caption indices from ``seed`` alone, identical on every pass.

    ``spans`` (train mode): per clip an annotated ``[f0, f1)`` frame span or None. A clip
    with a span is cropped around it -- the whole span inside the window when it fits,
    otherwise the window inside the span -- so a caption is never paired with a window that
    misses the gesture it names (synthdyad_text pads each gesture with idle motion).
    """

    def __init__(
        self,
        n_clips: int,
        clip_len: int,
        window: int,
        prefix_max: int,
        n_captions: list[int],
        seed: int,
        train: bool,
        windows_per_clip: int = 1,
        spans: list[tuple[int, int] | None] | None = None,
        prefix_min: int = 0,
    ) -> None:
        if window > clip_len:
            raise ConfigError(f"window {window} is longer than the clips ({clip_len} frames)")
        if not 0 <= prefix_max < window:
            raise ConfigError(f"prefix_max must be in [0, window), got {prefix_max} for window {window}")
        if not 0 <= prefix_min <= prefix_max:
            raise ConfigError(f"prefix_min must be in [0, prefix_max = {prefix_max}], got {prefix_min}")
        self.n, self.clip_len, self.window, self.prefix_max = n_clips, clip_len, window, prefix_max
        self.prefix_min = int(prefix_min)
        self.n_captions = n_captions
        self.train, self.windows_per_clip = train, max(1, int(windows_per_clip))
        self.seed = int(seed)
        self._rng = np.random.default_rng(self.seed)
        if spans is not None and len(spans) != n_clips:
            raise ConfigError(f"WindowSampler: {len(spans)} spans for {n_clips} clips")
        self.start_range = [self._start_range(sp) for sp in (spans or [None] * n_clips)]
        if not train:
            span = clip_len - window
            n_win = max(1, -(-span // (window // 2)) + 1) if span > 0 else 1
            self.starts = np.unique(np.linspace(0, span, n_win).round().astype(int))

    def _start_range(self, span: tuple[int, int] | None) -> tuple[int, int]:
        """Inclusive range of window starts for a clip with this span (the whole clip: None)."""
        last = self.clip_len - self.window
        if span is None:
            return 0, last
        f0, f1 = max(0, int(span[0])), min(self.clip_len, int(span[1]))
        if f1 - f0 <= self.window:
            lo, hi = f1 - self.window, f0
        else:
            lo, hi = f0, f1 - self.window
        lo, hi = min(max(lo, 0), last), min(max(hi, 0), last)
        return min(lo, hi), max(lo, hi)

    def _items(
        self, rng: np.random.Generator, idx: np.ndarray, starts: np.ndarray
    ) -> list[tuple[int, int, int, int, int]]:
        pref = rng.integers(self.prefix_min, self.prefix_max + 1, len(idx))
        caps = [int(rng.integers(0, max(1, self.n_captions[i]))) for i in idx]
        noise = rng.integers(0, 2**31 - 1, len(idx))
        return [
            (int(i), int(s), int(p), c, int(z))
            for i, s, p, c, z in zip(idx, starts, pref, caps, noise, strict=True)
        ]

    def __iter__(self):  # type: ignore[override]
        if self.train:
            rng = self._rng
            idx = np.repeat(np.arange(self.n), self.windows_per_clip)
            rng.shuffle(idx)
            lo = np.array([self.start_range[i][0] for i in idx], dtype=np.int64)
            hi = np.array([self.start_range[i][1] for i in idx], dtype=np.int64)
            starts = lo + (rng.random(len(idx)) * (hi - lo + 1)).astype(np.int64)
        else:
            rng = np.random.default_rng(self.seed)
            idx = np.repeat(np.arange(self.n), len(self.starts))
            starts = np.tile(self.starts, self.n)
        return iter(self._items(rng, idx, starts))

    def __len__(self) -> int:
        return self.n * (self.windows_per_clip if self.train else len(self.starts))


class WindowDataset(Dataset):
    """Normalised windows of a :class:`ClipDataset`, indexed by :class:`WindowSampler` tuples.

    Items: ``motion (W, D)`` float32 normalised, ``audio (W, 362)`` (agent||user, normalised),
    ``prefix_len`` int, ``start`` int, ``clip_id`` str, ``label`` str, ``caption`` str.
    With ``noise_audio`` the audio is replaced by fresh N(0, 1) noise per sample (already
    in normalised units): the paper's ControlNet stage trains on text-motion data whose
    audio channel is Gaussian noise.
    """

    def __init__(
        self, clips: ClipDataset, stats: dict[str, np.ndarray], window: int, noise_audio: bool = False
    ) -> None:
        self.clips = clips
        self.window = window
        self.noise_audio = noise_audio
        mm, ms = stats["motion_mean"], stats["motion_std"]
        am, ast = stats["audio_mean"], stats["audio_std"]
        if mm.shape[-1] != clips.motion.shape[-1]:
            raise DataError(
                clips.root / "stats.npz",
                f"motion stats have {mm.shape[-1]} dims, clips have {clips.motion.shape[-1]}",
            )
        if am.shape[-1] != 2 * clips.audio_agent.shape[-1]:
            raise DataError(
                clips.root / "stats.npz",
                f"audio stats have {am.shape[-1]} dims, expected {2 * clips.audio_agent.shape[-1]}",
            )
        # normalise once up front: cheaper than per item and keeps items plain slices
        self.motion = ((clips.motion - mm) / ms).astype(np.float32)
        audio = np.concatenate([clips.audio_agent, clips.audio_user], -1)
        self.audio = ((audio - am) / ast).astype(np.float32)
        self.captions = [list(c.get("captions", [])) for c in clips.clips]

    def __len__(self) -> int:
        return len(self.clips)

    def __getitem__(self, key: tuple[int, int, int, int, int]) -> dict[str, Any]:
        i, s, p, ci, z = key
        sl = slice(s, s + self.window)
        audio = self.audio[i, sl]
        if self.noise_audio:
            audio = np.random.default_rng(z).standard_normal(audio.shape).astype(np.float32)
        caps = self.captions[i]
        meta = self.clips.clips[i]
        return {
            "motion": self.motion[i, sl],
            "audio": audio,
            "prefix_len": p,
            "start": s,
            "clip_id": meta["id"],
            "label": meta.get("label", ""),
            "caption": caps[ci % len(caps)] if caps else "",
        }


log = logging.getLogger(__name__)


def _union_stats(roots: list[Path]) -> dict[str, np.ndarray]:
    """Motion stats over the union of several corpora's train splits (frame-weighted);
    audio stats from the first corpus (the one with speech)."""

    parts = []
    for r in roots:
        m = read_manifest(r)
        n = int(m["splits"]["train"]["n_clips"]) * int(m["clip_len"])
        parts.append((n, load_stats(r)))
    total = sum(n for n, _ in parts)
    if total == 0:
        raise DataError(roots[0], "no train frames to compute normalisation stats from")
    mean = np.sum([n * st["motion_mean"].astype(np.float64) for n, st in parts], axis=0) / total
    var = (
        sum(
            n * (st["motion_std"].astype(np.float64) ** 2 + (st["motion_mean"] - mean) ** 2)
            for n, st in parts
        )
        / total
    )
    first = parts[0][1]
    return {
        "motion_mean": mean.astype(np.float32),
        "motion_std": np.maximum(np.sqrt(var), STD_FLOOR).astype(np.float32),
        "audio_mean": first["audio_mean"],
        "audio_std": first["audio_std"],
    }


def stats_of(source: Any) -> dict[str, np.ndarray]:
    """Normalisation stats from a corpus folder / ``stats.npz``, a model checkpoint
    (``model.pt``, ``last.ckpt`` or a training run folder), or a list of corpus folders
    (their union: what a backbone and a ControlNet trained on two corpora must share)."""
    if not isinstance(source, (str, Path)):  # a list of corpora; "?path" = use it if it exists
        roots = []
        for r in source:
            r = str(r)
            if r.startswith("?"):
                if not (Path(r[1:]) / "manifest.json").exists():
                    log.warning("normalisation stats: optional corpus %s is missing, not included", r[1:])
                    continue
                r = r[1:]
            roots.append(Path(r))
        if not roots:
            raise DataError(None, "stats_from lists no existing corpus")
        return load_stats(roots[0]) if len(roots) == 1 else _union_stats(roots)
    p = Path(source)
    if (p / "stats.npz").exists() or p.name == "stats.npz":
        return load_stats(p if p.is_dir() else p.parent)
    stats = read_export(p).get("stats") or {}
    out = {
        k: (v.detach().cpu().numpy() if hasattr(v, "detach") else np.asarray(v)).astype(np.float32)
        for k, v in stats.items()
    }
    missing = [k for k in ("motion_mean", "motion_std", "audio_mean", "audio_std") if k not in out]
    if missing:
        raise DataError(p, f"checkpoint has no normalisation stats {missing}")
    return out


# the largest per-channel std a corpus' train motion may have in units of borrowed stats: under
# stats computed over it (alone or in a union) each channel's std is <= sqrt(total / own frames)
MAX_BORROWED_Z_STD = 10.0


def check_borrowed_stats(ds: WindowDataset, root: Path, source: Any) -> None:
    """DataError when ``source``'s statistics were not computed over this corpus.

    A channel that never moves in the stats' corpus sits at the std floor there; a corpus
    whose motion does move it then normalises to |z| ~ 1e3 and a model trained on it (a
    ControlNet on that backbone) learns nothing, silently. Checked on the train split: the
    per-channel std of the normalised motion must be <= :data:`MAX_BORROWED_Z_STD`.
    """
    z = ds.motion.reshape(-1, ds.motion.shape[-1])
    std = z.std(axis=0)
    bad = np.flatnonzero(std > MAX_BORROWED_Z_STD)
    if bad.size:
        raise DataError(
            root,
            f"normalised with the stats of {source}, the train motion's channels {bad[:8].tolist()}"
            f"{' ...' if bad.size > 8 else ''} have std up to {float(std[bad].max()):.0f} "
            f"(> {MAX_BORROWED_Z_STD:g}): those stats were not computed over this corpus. Train the "
            "model they come from with data.stats_from listing this corpus too "
            "(configs/data/synthdyad.yaml)",
        )


class _WindowDataModule(L.LightningDataModule):
    noise_audio_default = False

    def __init__(
        self,
        root: str | Path,
        batch_size: int,
        window: int = DEFAULT_WINDOW,
        prefix_max: int = DEFAULT_OVERLAP,
        num_workers: int = 0,
        seed: int = 0,
        windows_per_clip: int = 2,
        noise_audio: bool | None = None,
        drop_last: bool = True,
        stats_from: Any = None,
        crop: str = "random",
        prefix_min: int = 0,
    ) -> None:
        super().__init__()
        if crop not in ("random", "span"):
            raise ConfigError(f"data: crop must be 'random' or 'span', got {crop!r}")
        self.crop = crop
        self.root = Path(root)
        # normalise with another corpus' or model's statistics: a ControlNet trained on a
        # frozen backbone must see motion in the units the backbone was trained in
        self.stats_from = (
            None
            if stats_from in (None, "")
            else (
                [str(r) for r in stats_from] if not isinstance(stats_from, (str, Path)) else str(stats_from)
            )
        )
        self.batch_size = int(batch_size)
        self.window = int(window)
        self.prefix_max = int(prefix_max)
        self.prefix_min = int(prefix_min)
        self.num_workers = int(num_workers)
        self.seed = int(seed)
        self.windows_per_clip = int(windows_per_clip)
        self.noise_audio = self.noise_audio_default if noise_audio is None else bool(noise_audio)
        self.drop_last = drop_last
        self.datasets: dict[str, WindowDataset] = {}
        self.samplers: dict[str, WindowSampler] = {}
        self.stats: dict[str, np.ndarray] | None = None

    # ---- helpers other components use -------------------------------------------------
    def export_stats(self) -> dict[str, np.ndarray]:
        """The statistics this data is normalised with (what a trained model must store)."""
        self.setup()
        assert self.stats is not None
        return self.stats

    @property
    def motion_format(self) -> dict[str, Any]:
        self.setup()
        return next(iter(self.datasets.values())).clips.motion_format

    @property
    def motion_dim(self) -> int:
        self.setup()
        return int(next(iter(self.datasets.values())).motion.shape[-1])

    def setup(self, stage: str | None = None) -> None:
        if self.datasets:
            return
        self.stats = load_stats(self.root) if self.stats_from is None else stats_of(self.stats_from)
        for k, split in enumerate(("train", "val", "test")):
            clips = ClipDataset(self.root, split)
            if len(clips) == 0:
                continue
            ds = WindowDataset(clips, self.stats, self.window, self.noise_audio)
            if split == "train" and self.stats_from is not None:
                check_borrowed_stats(ds, self.root, self.stats_from)
            self.datasets[split] = ds
            spans = [_gesture_span(c) for c in clips.clips] if self.crop == "span" else None
            self.samplers[split] = WindowSampler(
                len(clips),
                clips.motion.shape[1],
                self.window,
                self.prefix_max,
                [len(c) for c in ds.captions],
                self.seed + 1000 * k,
                train=split == "train",
                windows_per_clip=self.windows_per_clip,
                spans=spans,
                prefix_min=self.prefix_min,
            )
        if "train" not in self.datasets:
            raise DataError(self.root, "the corpus has no train clips")

    def _loader(self, split: str) -> DataLoader:
        self.setup()
        if split not in self.datasets:
            raise DataError(self.root, f"the corpus has no {split} clips")
        train = split == "train"
        return DataLoader(
            self.datasets[split],
            batch_size=self.batch_size,
            sampler=self.samplers[split],
            num_workers=self.num_workers,
            drop_last=self.drop_last and train and len(self.samplers[split]) >= self.batch_size,
            collate_fn=collate,
            persistent_workers=self.num_workers > 0,
        )

    def train_dataloader(self) -> DataLoader:
        return self._loader("train")

    def val_dataloader(self) -> DataLoader:
        return self._loader("val")

    def test_dataloader(self) -> DataLoader:
        return self._loader("test")


def _gesture_span(clip: dict[str, Any]) -> tuple[int, int] | None:
    """The annotated gesture span ``meta.gesture.span`` of a clip, or None."""
    g = (clip.get("meta") or {}).get("gesture")
    span = g.get("span") if isinstance(g, dict) else None
    return (int(span[0]), int(span[1])) if span is not None and len(span) == 2 else None


def collate(items: list[dict[str, Any]]) -> dict[str, Any]:
    """Stack windows: motion (B, W, D), audio (B, W, 362), prefix_len/start (B,) int64,
    clip_id/label/caption list[str]."""
    return {
        "motion": torch.from_numpy(np.stack([it["motion"] for it in items])),
        "audio": torch.from_numpy(np.stack([it["audio"] for it in items])),
        "prefix_len": torch.tensor([it["prefix_len"] for it in items], dtype=torch.long),
        "start": torch.tensor([it["start"] for it in items], dtype=torch.long),
        "clip_id": [it["clip_id"] for it in items],
        "label": [it["label"] for it in items],
        "caption": [it["caption"] for it in items],
    }


class AudioMotionDataModule(_WindowDataModule):
    """Audio-driven windows (backbone stage). Batches: motion (B, W, D), audio (B, W, 362),
    prefix_len (B,), start (B,), clip_id, label, caption."""


class TextMotionDataModule(_WindowDataModule):
    """Text-motion windows (ControlNet stage): same batch layout; ``caption`` (list[str])
    is drawn per sample from the clip's captions (train paraphrases for train clips, held-out
    paraphrases for val/test); audio is fresh Gaussian noise unless ``noise_audio=False``."""

    noise_audio_default = True
