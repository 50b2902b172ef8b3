"""Checks on synthdyad corpora and on motion generated for them.

:func:`beat_alignment_report` scores a corpus's beat timing with the project metric;
:class:`GestureClassifier` (k-NN on angle statistics) tells which gesture a clip shows.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from proact.core.constants import FPS
from proact.data.clips import ClipDataset
from proact.data.synthdyad.rig import BodyRig, motion_format, vectors_to_angles
from proact.eval.metrics import beat_align, motion_beats
from proact.motion.skeleton import upper_body_indices


def beat_alignment_report(root: Any, split: str = "test", shift_s: float = 0.5) -> dict[str, float]:
    """BeatAlign of a synthdyad split's motion against its recorded agent stresses, and of
    the same motion shifted by ``shift_s`` (the chance-level reference), per 5 s clip, mean.

    Uses the project metric (the ``proact`` variant of proact.eval.metrics: motion beats =
    minima of upper-body speed, sigma 0.1 s); "motion" averages over motion beats, "audio" over
    stresses. Every clip with at least 2 stresses counts: one without motion beats scores 0
    (``clips_without_motion_beats``), it is not dropped.
    """

    ds = ClipDataset(root, split)
    fmt = motion_format()
    ub = upper_body_indices(fmt.skeleton)
    scores: dict[str, list[float]] = {"motion": [], "audio": [], "motion_shifted": [], "audio_shifted": []}
    no_beats = 0
    for i in range(len(ds)):
        stresses = np.asarray(ds[i]["meta"].get("stresses_agent", []))
        if stresses.size < 2:
            continue
        beats = motion_beats(fmt.positions(ds[i]["motion"].astype(np.float64)), fps=FPS, joints=ub)
        no_beats += int(beats.size == 0)
        for side in ("motion", "audio"):
            for key, b in ((side, beats), (f"{side}_shifted", beats + shift_s)):
                s = beat_align(b, stresses, side=side)
                scores[key].append(s if np.isfinite(s) else 0.0)
    out = {k: round(float(np.mean(v)), 4) if v else float("nan") for k, v in scores.items()}
    out["n_clips"] = len(scores["motion"])
    out["clips_without_motion_beats"] = no_beats
    return out


class GestureClassifier:
    """Which synthdyad gesture does a motion clip show? A k-nearest-neighbour reference.

    For checks of the kind "the generator was asked for a wave: did it wave?" on
    synthdyad-trained models. Features of a whole clip (no span needed): per body-axis
    angle, the 5th/95th percentile of its offset from the neutral pose (where the limbs go)
    and its total variation (how much they move back and forth), standardised with the
    training set's spread. Fit it on the text corpus's train split.
    """

    def __init__(self, fmt: Any | None = None, k: int = 3) -> None:
        self.fmt = fmt or motion_format()
        self.rig = BodyRig(self.fmt.skeleton)
        self.k = int(k)
        self._x: np.ndarray | None = None
        self._y: list[str] = []

    def features(self, x: np.ndarray) -> np.ndarray:
        """(T, D) motion vectors -> (F,) features."""
        ang = vectors_to_angles(self.rig, x, self.fmt) - self.rig.neutral_offsets[None]
        lo, hi = np.percentile(ang, [5, 95], axis=0)
        tv = np.abs(np.diff(ang, axis=0)).sum(0)
        return np.concatenate([lo.ravel(), hi.ravel(), tv.ravel()])

    def fit(self, motions: Any, labels: list[str]) -> GestureClassifier:
        feats = np.stack([self.features(np.asarray(m)) for m in motions])
        self._mean, self._scale = feats.mean(0), feats.std(0) + 1e-3
        self._x = (feats - self._mean) / self._scale
        self._y = list(labels)
        return self

    @classmethod
    def from_corpus(cls, root: Any, split: str = "train", k: int = 3) -> GestureClassifier:
        ds = ClipDataset(root, split)
        return cls(k=k).fit(ds.motion, [c["label"] for c in ds.clips])

    def predict(self, x: np.ndarray) -> str:
        """The most common label among the k nearest training clips (ties: the nearest)."""
        if self._x is None:
            raise RuntimeError("GestureClassifier.predict before fit")
        f = (self.features(np.asarray(x)) - self._mean) / self._scale
        d = np.linalg.norm(self._x - f[None], axis=1)
        near = np.argsort(d)[: self.k]
        votes: dict[str, int] = {}
        for i in near:
            votes[self._y[i]] = votes.get(self._y[i], 0) + 1
        best = max(votes.values())
        return next(self._y[i] for i in near if votes[self._y[i]] == best)
