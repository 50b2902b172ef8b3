"""Table 2's trivial baselines and the paired significance of every row against the model.

- Nearest-neighbour audio retrieval: for each test clip, the motion of the train clip whose
  mean-pooled agent audio features (z-normalised with the corpus stats) are closest in
  Euclidean distance. A generator that does not beat it has not learnt more than "similar
  audio, similar motion".
- Random train clip: a fixed random train clip per test clip (``default_rng(0)``): real
  motion with no relation to the audio.
- Paired differences: per clip, the row's score minus the backbone's (each averaged over
  seeds first), mean with a percentile bootstrap interval; "separated" only where the
  interval excludes 0 (:func:`proact.eval.metrics.paired_bootstrap`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from proact.data.clips import ClipDataset
from proact.errors import DataError
from proact.eval.metrics import paired_bootstrap
from proact.eval.motion.corpus import Corpus


def load_train(corpus: Corpus) -> ClipDataset | None:
    """The corpus' train split, or None when it has none."""
    try:
        ds = ClipDataset(corpus.root, "train")
    except DataError:
        return None
    return ds if len(ds) else None


def _pooled_audio(audio_agent: np.ndarray, stats: dict) -> np.ndarray:
    """(N, 181): the time mean of each clip's agent features, z-normalised."""
    mean, std = stats["audio_mean"][:181], stats["audio_std"][:181]
    return ((np.asarray(audio_agent, np.float64) - mean) / std).mean(axis=1)


def nn_audio_retrieval(corpus: Corpus, train: ClipDataset, t_gen: int) -> tuple[np.ndarray, list[int]]:
    """Motion ``(N, t_gen, D)`` of the nearest train clip by pooled agent audio, and its indices."""
    q = _pooled_audio(corpus.audio_agent, corpus.stats)
    k = _pooled_audio(train.audio_agent, corpus.stats)
    idx = [int(i) for i in np.linalg.norm(q[:, None] - k[None], axis=-1).argmin(axis=1)]
    return _train_motion(train, idx, t_gen), idx


def random_train(
    corpus: Corpus, train: ClipDataset, t_gen: int, seed: int = 0
) -> tuple[np.ndarray, list[int]]:
    """Motion of a random train clip per test clip (fixed seed), and its indices."""
    idx = [int(i) for i in np.random.default_rng(seed).integers(0, len(train), corpus.n)]
    return _train_motion(train, idx, t_gen), idx


def _train_motion(train: ClipDataset, idx: list[int], t_gen: int) -> np.ndarray:
    m = np.asarray(train.motion[idx], np.float32)
    if m.shape[1] < t_gen:
        raise DataError(
            train.root if hasattr(train, "root") else None,
            f"train clips have {m.shape[1]} frames, the test rows {t_gen}",
        )
    return m[:, :t_gen]


def per_clip_mean(rows: list[dict[str, Any]], metric: str) -> np.ndarray | None:
    """A system's per-clip scores of ``metric`` averaged over its seeds, or None."""
    vals = [r["per_clip"][metric] for r in rows if metric in (r.get("per_clip") or {})]
    return np.mean(np.asarray(vals, np.float64), axis=0) if vals else None


def significance(
    per_seed: dict[str, list[dict[str, Any]]],
    metrics: tuple[str, ...],
    ref: str = "backbone",
    resamples: int = 2000,
    level: float = 0.95,
    min_clips: int = 10,
) -> dict[str, dict[str, Any]]:
    """``{system: {metric: paired_bootstrap(system - ref)}}`` over the test clips; with fewer
    than ``min_clips`` clips the interval is still given but nothing is marked separated (a
    percentile bootstrap of a handful of values is far too narrow)."""
    if ref not in per_seed:
        return {}
    out: dict[str, dict[str, Any]] = {}
    for name, rows in per_seed.items():
        if name == ref:
            continue
        res: dict[str, dict[str, Any]] = {}
        for m in metrics:
            a, b = per_clip_mean(rows, m), per_clip_mean(per_seed[ref], m)
            if a is not None and b is not None and a.shape == b.shape:
                r: dict[str, Any] = paired_bootstrap(a, b, seed=0, n_resamples=resamples, level=level)
                if r["n"] < min_clips:
                    r = {
                        **r,
                        "separated": False,
                        "note": f"{r['n']} clips < {min_clips}: not marked separated",
                    }
                res[m] = r
        if res:
            out[name] = res
    return out
