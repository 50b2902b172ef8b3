"""Data helpers owned by training: corpus lookup/preparation and the joint-stage data module."""

from __future__ import annotations

import json
import logging
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import lightning as L

from proact.core.constants import FEATURES_PER_STREAM
from proact.data import synthdyad as synthetic
from proact.errors import ConfigError, DataError

log = logging.getLogger(__name__)


class JointDataModule(L.LightningDataModule):
    """Audio-motion and text-motion data in every training step (stage ``joint``).

    Training batches are ``{"audio": batch_a, "text": batch_t}``; the shorter loader cycles
    (Lightning's ``CombinedLoader(mode="max_size_cycle")``), so an epoch is the longer
    corpus. Validation returns the two val loaders separately (dataloader 0 = audio, 1 = text).
    """

    def __init__(self, audio: L.LightningDataModule, text: L.LightningDataModule) -> None:
        super().__init__()
        self.audio, self.text = audio, text

    def export_stats(self):
        """Both corpora are normalised with the audio corpus' stats (configs/data/joint.yaml)."""
        return self.audio.export_stats()

    def prepare_data(self) -> None:
        self.audio.prepare_data()
        self.text.prepare_data()

    def setup(self, stage: str) -> None:
        self.audio.setup(stage)
        self.text.setup(stage)

    def train_dataloader(self):
        from lightning.pytorch.utilities import CombinedLoader

        return CombinedLoader(
            {"audio": self.audio.train_dataloader(), "text": self.text.train_dataloader()},
            mode="max_size_cycle",
        )

    def val_dataloader(self):
        return [self.audio.val_dataloader(), self.text.val_dataloader()]


def iter_roots(data_cfg: Any) -> Iterator[str]:
    """Every ``root`` entry in a (nested) data config: the corpora a run reads."""
    if isinstance(data_cfg, Mapping):
        for k, v in data_cfg.items():
            if k == "root" and isinstance(v, str):
                yield v
            else:
                yield from iter_roots(v)


def read_manifest(root: str | Path) -> dict:
    path = Path(root) / "manifest.json"
    if not path.exists():
        raise DataError(path, "corpus manifest is missing (prepare the corpus first)")
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise DataError(path, f"manifest is not valid JSON: {exc}") from exc


def read_stats(root: str | Path) -> dict:
    """``stats.npz`` of a corpus as {name: float32 array}."""
    import numpy as np

    path = Path(root) / "stats.npz"
    if not path.exists():
        raise DataError(path, "normalisation stats are missing (prepare the corpus first)")
    with np.load(path) as z:
        return {k: np.asarray(z[k], dtype=np.float32) for k in z.files}


def corpus_dims(root: str | Path) -> dict:
    """root, corpus name, motion_dim, audio_dim, motion_format dict, manifest and train labels
    of a prepared corpus, from its manifest alone (what the ``data_info`` config resolver reads)."""
    man = read_manifest(root)
    fmt = man.get("motion_format")
    if not isinstance(fmt, Mapping):
        raise DataError(Path(root) / "manifest.json", "manifest has no 'motion_format' dict")
    dim = man.get("motion_dim") or fmt.get("dim")
    if dim is None:
        raise DataError(
            Path(root) / "manifest.json", "manifest gives neither 'motion_dim' nor motion_format.dim"
        )
    motion_dim = int(dim)
    feature_dim = int(man.get("feature_dim", FEATURES_PER_STREAM))
    return {
        "root": str(root),
        "corpus": man.get("corpus"),
        "motion_dim": motion_dim,
        "audio_dim": 2 * feature_dim,
        "motion_format": dict(fmt),
        "manifest": man,
        "labels": sorted(
            {str(c.get("label") or "") for c in man.get("clips", []) if c.get("split") == "train"} - {""}
        ),
        # the audio features the corpus was built with (None: not recorded, or noise audio)
        "features": (man.get("config") or {}).get("features"),
    }


def corpus_info(root: str | Path) -> dict:
    """:func:`corpus_dims` plus the corpus' normalisation ``stats``."""
    info = corpus_dims(root)
    info["stats"] = read_stats(root)
    return info


def ensure_corpora(data_cfg: Any, prepare_missing: bool, seed: int, tempogram: str | None = None) -> dict:
    """The :func:`corpus_info` of the first corpus a data config reads, after preparing the
    missing ones (``prepare_missing``) and checking that all share one motion format.

    ``data_cfg`` is the plain (resolved) data config; its ``root`` entries are the corpora.
    ``tempogram`` (the run's feature mode): missing corpora are built with it, and a corpus
    whose manifest records another mode is a :class:`DataError` naming both.
    """
    roots = list(dict.fromkeys(iter_roots(data_cfg)))
    if not roots:
        raise ConfigError("data config names no corpus 'root'")
    for root in roots:
        if not (Path(root) / "manifest.json").exists():
            if not prepare_missing:
                raise ConfigError(f"{root}: corpus is missing and prepare_missing_data=false")
            prepare_corpus(root, seed=seed, tempogram=tempogram)
    infos = [corpus_info(r) for r in roots]
    if tempogram is not None:
        for i in infos:
            have = i["features"]
            if have and have.get("tempogram") != tempogram:
                raise DataError(
                    Path(i["root"]) / "manifest.json",
                    f"corpus features use tempogram={have.get('tempogram')!r} but the run asks for "
                    f"tempogram={tempogram!r}; rebuild it (data_prep/prepare_synthetic.py "
                    f"tempogram={tempogram} force=1) or set tempogram={have.get('tempogram')}",
                )
    info = infos[0]
    for other in infos[1:]:
        if other["motion_format"] != info["motion_format"]:
            raise ConfigError(f"corpora {info['root']} and {other['root']} use different motion formats")
    return info


def prepare_corpus(root: str | Path, seed: int = 0, tempogram: str | None = None) -> None:
    """Build a missing synthetic corpus at ``root`` (folder ``synthdyad`` or ``synthdyad_text``).

    Calls the generator of `python data_prep/prepare_synthetic.py` (proact.data.synthdyad)
    with its default sizes; other corpora need their own data_prep script.
    """
    root = Path(root)
    builders = {"synthdyad": "build_synthdyad", "synthdyad_text": "build_synthdyad_text"}
    if root.name not in builders:
        raise DataError(
            root,
            "corpus is missing; only synthdyad and synthdyad_text are prepared "
            "automatically, run the matching data_prep/ script for this one",
        )
    build = getattr(synthetic, builders[root.name], None)
    if build is None:
        raise ConfigError(f"proact.data.synthdyad has no {builders[root.name]}() to prepare {root}")
    log.info("corpus %s is missing: generating it (seed %d; once, takes a little while) ...", root, seed)
    kw = {"tempogram": tempogram} if tempogram is not None and root.name == "synthdyad" else {}
    build(root, seed=seed, progress=True, **kw)
