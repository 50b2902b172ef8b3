"""Motion metrics: Frechet distance (FGD), BeatAlign, Div_k (two variants), R-precision (T2M).

Every metric here is a pure NumPy function of arrays, so it can be tested on constructed
inputs and reused by the eval CLI, the training callbacks and the corpus tests.

Definitions (REFERENCE section 3 gives the published variants):

- ``frechet_distance``: d^2 = |mu1 - mu2|^2 + tr S1 + tr S2 - 2 tr sqrt(S1^1/2 S2 S1^1/2).
  The trace of the matrix square root is taken from the eigenvalues of the symmetric PSD
  product S1^1/2 S2 S1^1/2, clipped at 0, which stays finite and real for rank-deficient
  covariances (where ``scipy.linalg.sqrtm(S1 @ S2)`` can return complex garbage). Reference
  constants: Yoon et al. 2020's FGD encodes 34-frame windows into a 32-d latent, one feature
  per window (``ai4r/Gesture-Generation-from-Trimodal-Context`` ``embedding_net.py``);
  EMAGE's (``emage_evaltools/mertic.py`` ``FGD``) a 240-d latent per latent frame of 32-frame
  chunks and ``sqrtm((S1 + 1e-6 I)(S2 + 1e-6 I))``. With N samples of a d-dimensional
  feature the estimate is biased upwards by about d^2 / (2N) even between two draws of one
  distribution (d = 32: 32 at N = 16, 2.9 at N = 200); :func:`fgd_trust` says when N < 10 d.
- ``beat_align``: BA = 1/|A| sum_{a in A} exp(-min_{b in B} (a - b)^2 / (2 sigma^2)).
  The project's own protocol (``proact`` variant, see :mod:`proact.eval.motion.beats` for
  the published ``fact``, ``bailando`` and ``emage_bc`` beside it): averaged over *motion*
  beats A against audio onsets B, sigma = 0.1 s (FACT's 3 frames are at 60 fps, i.e. 0.05 s;
  0.1 s is proact's choice), motion beats = local minima of the mean normalised upper-body
  joint speed with a window of +-5 frames at 30 fps (FACT: order 10 at 60 fps).
  ``side="audio"`` averages over audio beats instead (Bailando's side).
- ``div_k_temporal``: audio2photoreal's Div_k, the variance over time of each motion
  dimension averaged over dimensions and sequences (the paper cites this one).
- ``div_kinetic``: kinetic-feature diversity, mean pairwise Euclidean distance of one
  z-normalised kinetic vector per sequence. ``variant="bailando"`` is Bailando's
  (``utils/features/kinetic.py`` + ``utils/metrics_new.py``): all 3J features (per joint the
  mean horizontal and vertical kinetic energy and the mean acceleration magnitude, each
  averaged over a +-2 frame sliding window, frame time 1 / fps), normalised with the GT mean
  and std + 1e-10. ``variant="proact"`` uses ``np.gradient`` velocities and leaves out the
  features whose GT std is (almost) 0 -- the published one keeps them, so jitter on a joint
  GT never moves counts ~1e10 times. Neither is "higher is better": closer to GT's is.
- ``r_precision_t2m``: the T2M / MotionLCM protocol (``mld/models/metrics/tm2t.py``): in
  shuffled full batches of 32 (the partial last batch dropped), each *text* ranks the batch's
  motions by Euclidean distance; top-k = the fraction of texts whose own motion ranks < k;
  MM-Dist (matching score) = mean distance of the true pairs of those batches.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from proact._lazy import require
from proact.core.constants import FPS
from proact.errors import ConfigError, MotionError

# ----------------------------------------------------------------------------- Frechet


def gaussian_stats(features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and covariance of ``features (N, F)`` (``np.cov(rowvar=False)``, N-1 norm)."""
    x = np.asarray(features, dtype=np.float64)
    if x.ndim != 2 or x.shape[0] < 2:
        raise MotionError(None, f"need features of shape (N>=2, F), got {x.shape}")
    if not np.isfinite(x).all():
        raise MotionError(None, "features contain NaN or Inf")
    return x.mean(axis=0), np.cov(x, rowvar=False).reshape(x.shape[1], x.shape[1])


def _psd_sqrt(s: np.ndarray) -> np.ndarray:
    w, v = np.linalg.eigh((s + s.T) / 2.0)
    return (v * np.sqrt(np.clip(w, 0.0, None))) @ v.T


def frechet_distance(mu1: np.ndarray, s1: np.ndarray, mu2: np.ndarray, s2: np.ndarray) -> float:
    """Squared Frechet distance between N(mu1, s1) and N(mu2, s2); shapes (F,), (F, F)."""
    mu1, mu2 = np.asarray(mu1, np.float64), np.asarray(mu2, np.float64)
    s1, s2 = np.asarray(s1, np.float64), np.asarray(s2, np.float64)
    if mu1.shape != mu2.shape or s1.shape != s2.shape or s1.shape != (mu1.size, mu1.size):
        raise MotionError(None, f"shape mismatch: mu {mu1.shape}/{mu2.shape}, cov {s1.shape}/{s2.shape}")
    r = _psd_sqrt(s1)
    m = r @ s2 @ r
    tr_covmean = float(np.sqrt(np.clip(np.linalg.eigvalsh((m + m.T) / 2.0), 0.0, None)).sum())
    diff = mu1 - mu2
    d2 = float(diff @ diff + np.trace(s1) + np.trace(s2) - 2.0 * tr_covmean)
    # rounding can leave -1e-12 for identical sets; a distance is never negative
    return max(d2, 0.0)


def frechet_distance_features(a: np.ndarray, b: np.ndarray) -> float:
    """Frechet distance between two feature sets ``(N, F)`` and ``(M, F)``."""
    return frechet_distance(*gaussian_stats(a), *gaussian_stats(b))


# ----------------------------------------------------------------------------- beats


def joint_speed(positions: np.ndarray, fps: float = FPS) -> np.ndarray:
    """Per-joint speed ``(T, J)`` from positions ``(T, J, 3)`` (central differences)."""
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 3 or p.shape[-1] != 3:
        raise MotionError(None, f"positions must be (T, J, 3), got {p.shape}")
    if not np.isfinite(p).all():
        raise MotionError(None, "positions contain NaN or Inf")
    return np.linalg.norm(np.gradient(p, axis=0), axis=-1) * fps


def motion_energy(positions: np.ndarray, fps: float = FPS) -> tuple[float, float]:
    """(mean joint speed, mean joint acceleration magnitude) of positions ``(N, T, J, 3)``:
    ``|p[t+1] - p[t]| fps`` and ``|p[t+1] - 2 p[t] + p[t-1]| fps^2``, averaged over clips, frames
    and joints. A generator can be read as following its condition by over-acting it; the two
    against the ground truth's say how much it moves and how much it jitters."""
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 4 or p.shape[-1] != 3 or p.shape[1] < 3:
        raise MotionError(None, f"positions must be (N, T >= 3, J, 3), got {p.shape}")
    if not np.isfinite(p).all():
        raise MotionError(None, "positions contain NaN or Inf")
    d1 = np.diff(p, axis=1)
    return float(np.linalg.norm(d1, axis=-1).mean() * fps), float(
        np.linalg.norm(np.diff(d1, axis=1), axis=-1).mean() * fps**2
    )


def upper_speed_envelope(
    positions: np.ndarray, fps: float = FPS, joints: Sequence[int] | None = None
) -> np.ndarray:
    """(T,) mean of the per-joint speeds, each normalised by its own mean (as motion_beats)."""
    speed = joint_speed(positions, fps)
    if joints is not None:
        speed = speed[:, list(joints)]
    return (speed / (speed.mean(axis=0, keepdims=True) + 1e-8)).mean(axis=1)


def speed_correlation(
    positions: np.ndarray, reference: np.ndarray, fps: float = FPS, joints: Sequence[int] | None = None
) -> float:
    """Pearson correlation of two clips' speed envelopes ``(T, J, 3)`` each (the shorter
    length is used).

    On a corpus where the audio determines when the body moves (synthdyad's beats land on
    the stresses), a generator that follows its audio reproduces the GT envelope of the same
    audio (correlation > 0) and not that of another clip's (~ 0): a dense, threshold-free
    companion to BeatAlign, whose minima picking is sensitive to small fluctuations.
    """
    a = upper_speed_envelope(positions, fps, joints)
    b = upper_speed_envelope(reference, fps, joints)
    n = min(len(a), len(b))
    a, b = a[:n] - a[:n].mean(), b[:n] - b[:n].mean()
    den = math.sqrt(float((a * a).sum() * (b * b).sum()))
    return float((a * b).sum() / den) if den > 0 else float("nan")


def motion_beats(
    positions: np.ndarray,
    fps: float = FPS,
    joints: Sequence[int] | None = None,
    order: int = 5,
    min_rel_speed: float = 0.1,
) -> np.ndarray:
    """Motion beat times in seconds: local minima of the mean normalised joint speed.

    Args:
        positions: ``(T, J, 3)`` world joint positions.
        joints: joint indices to use (the upper body in every table); all when ``None``.
        order: a minimum must be the smallest value within +-``order`` frames.
        min_rel_speed: minima of a nearly still body are noise, not beats: a minimum counts
            only if the speed somewhere within its window exceeds this fraction of the
            clip's mean speed (the stroke before the stop).
    """
    # each joint normalised by its mean speed so large and small joints count alike (EMAGE)
    s = upper_speed_envelope(positions, fps, joints)
    t = len(s)
    beats: list[int] = []
    for i in range(1, t - 1):
        lo, hi = max(0, i - order), min(t, i + order + 1)
        win = s[lo:hi]
        if s[i] <= win.min() and s[i] < s[i - 1] and win.max() - s[i] > min_rel_speed:
            if not beats or i - beats[-1] > order:
                beats.append(i)
    return np.asarray(beats, dtype=np.float64) / fps


def audio_beats(wave: np.ndarray, sr: int) -> np.ndarray:
    """Audio beat times in seconds: librosa onsets of the speaking stream."""

    librosa = require("librosa", "BeatAlign audio onsets")
    y = np.asarray(wave, dtype=np.float32)
    if y.ndim != 1:
        raise MotionError(None, f"audio_beats takes one stream (N,), got {y.shape}")
    return np.asarray(librosa.onset.onset_detect(y=y, sr=sr, units="time"), dtype=np.float64)


def beat_align(
    motion_beat_times: np.ndarray,
    audio_beat_times: np.ndarray,
    sigma: float = 0.1,
    side: str = "motion",
) -> float:
    """BeatAlign score in [0, 1]; see the module docstring for the default protocol.

    Returns NaN when the averaged side has no beats (reported, never silently 0).
    """
    m = np.asarray(motion_beat_times, dtype=np.float64).ravel()
    a = np.asarray(audio_beat_times, dtype=np.float64).ravel()
    if side not in ("motion", "audio"):
        raise ValueError(f"side must be 'motion' or 'audio', got {side!r}")
    src, ref = (m, a) if side == "motion" else (a, m)
    if src.size == 0:
        return float("nan")
    if ref.size == 0:
        return 0.0
    d = np.abs(src[:, None] - ref[None, :]).min(axis=1)
    return float(np.exp(-(d**2) / (2.0 * sigma**2)).mean())


# ----------------------------------------------------------------------------- diversity


def div_k_temporal(motion: np.ndarray) -> float:
    """audio2photoreal's Div_k: temporal variance of every dimension, averaged.

    Args:
        motion: ``(N, T, D)`` sequences (or one ``(T, D)``).
    """
    x = np.asarray(motion, dtype=np.float64)
    if x.ndim == 2:
        x = x[None]
    if x.ndim != 3:
        raise MotionError(None, f"motion must be (N, T, D), got {x.shape}")
    return float(np.var(x, axis=1).mean())


def kinetic_features(positions: np.ndarray, fps: float = FPS, up_axis: int = 1) -> np.ndarray:
    """Kinetic vector ``(3J,)`` of one sequence ``(T, J, 3)``: per joint the mean horizontal
    kinetic energy, mean vertical kinetic energy and mean acceleration magnitude."""
    p = np.asarray(positions, dtype=np.float64)
    v = np.gradient(p, axis=0) * fps
    acc = np.gradient(v, axis=0) * fps
    horiz = [i for i in range(3) if i != up_axis]
    ke_h = 0.5 * (v[..., horiz] ** 2).sum(-1).mean(0)
    ke_v = 0.5 * (v[..., up_axis] ** 2).mean(0)
    ae = np.linalg.norm(acc, axis=-1).mean(0)
    return np.concatenate([ke_h, ke_v, ae])


def kinetic_features_bailando(
    positions: np.ndarray, fps: float = FPS, up_axis: int = 1, window: int = 2
) -> np.ndarray:
    """Bailando's kinetic vector ``(3J,)`` of one sequence ``(T, J, 3)``, grouped as
    [horizontal energies (J), vertical energies (J), accelerations (J)].

    With d_k = p_k - p_{k-1} (k = 1..T-1), a_k = (d_{k+1} - d_k) / dt^2 (k = 1..T-2), for
    every frame i = 1..T-1: v_i = mean of d_k / dt over k in [i-w, i+w] n [1, T-1] and
    acc_i = |mean of a_k over k in [i-w, i+w] n [1, T-2]|; features = mean over i of
    |v_i horizontal|^2, (v_i vertical)^2 and acc_i (w = 2, dt = 1 / fps).
    """
    p = np.asarray(positions, dtype=np.float64)
    t = len(p)
    if p.ndim != 3 or t < 3:
        raise MotionError(None, f"kinetic features need (T>=3, J, 3) positions, got {p.shape}")
    dt = 1.0 / fps
    d = np.zeros_like(p)
    d[1:] = np.diff(p, axis=0)
    a = np.zeros_like(p)
    a[1:-1] = (d[2:] - d[1:-1]) / dt**2

    def window_mean(x: np.ndarray, lo_k: int, hi_k: int) -> np.ndarray:
        c = np.concatenate([np.zeros_like(x[:1]), np.cumsum(x, axis=0)])  # c[k] = sum x[:k]
        i = np.arange(1, t)
        lo, hi = np.maximum(i - window, lo_k), np.minimum(i + window, hi_k)
        n = (hi - lo + 1).astype(np.float64)
        return (c[hi + 1] - c[lo]) / n[:, None, None]

    v = window_mean(d, 1, t - 1) / dt
    acc = np.linalg.norm(window_mean(a, 1, t - 2), axis=-1)
    horiz = [k for k in range(3) if k != up_axis]
    ke_h = (v[..., horiz] ** 2).sum(-1).mean(0)
    ke_v = (v[..., up_axis] ** 2).mean(0)
    return np.concatenate([ke_h, ke_v, acc.mean(0)])


def div_kinetic(
    positions: Sequence[np.ndarray],
    reference: Sequence[np.ndarray] | None = None,
    fps: float = FPS,
    min_rel_std: float = 1e-3,
    variant: str = "proact",
) -> float:
    """Kinetic-feature diversity: mean pairwise distance of z-normalised kinetic vectors.

    ``reference`` (usually GT) supplies the normalisation statistics; defaults to the set.
    ``variant="bailando"``: Bailando's features (:func:`kinetic_features_bailando`), all of
    them, z = (f - mean_GT) / (std_GT + 1e-10). ``variant="proact"``: features the reference
    (almost) never varies -- e.g. the vertical kinetic energy of the hips and legs of a
    standing speaker, std ~1e-8 -- are left out: dividing by that std would turn any
    generated jitter into distances of 1e9. A feature is kept when its reference std reaches
    ``min_rel_std`` times the largest std of its kind (horizontal energy, vertical energy,
    acceleration).
    """
    if variant not in ("proact", "bailando"):
        raise ConfigError(f"unknown Div_kin variant {variant!r}; one of ('proact', 'bailando')")
    feat_fn = kinetic_features_bailando if variant == "bailando" else kinetic_features
    feats = np.stack([feat_fn(p, fps) for p in positions])
    ref = feats if reference is None else np.stack([feat_fn(p, fps) for p in reference])
    if len(feats) < 2:
        return float("nan")
    if variant == "bailando":
        z = (feats - ref.mean(0)) / (ref.std(0) + 1e-10)
    else:
        sd = ref.std(0)
        kind_max = sd.reshape(3, -1).max(axis=1, keepdims=True)
        keep = (sd.reshape(3, -1) >= min_rel_std * kind_max).reshape(-1) & (sd > 0)
        if not keep.any():
            return 0.0
        z = (feats[:, keep] - ref.mean(0)[keep]) / sd[keep]
    n = len(z)
    d = np.linalg.norm(z[:, None] - z[None, :], axis=-1)
    return float(d[np.triu_indices(n, 1)].mean())


# ----------------------------------------------------------------------------- text retrieval

T2M_BATCH = 32


def r_precision_t2m(
    motion_emb: np.ndarray, text_emb: np.ndarray, seed: int = 0, top: int = 3, batch: int = T2M_BATCH
) -> dict[str, float]:
    """T2M / MotionLCM R-precision and MM-Dist (see the module docstring).

    Pairs are shuffled with ``seed``; only the ``N // batch`` full batches count. In each,
    text i ranks the batch's motions by distance (``argsort``, ties by index); R@k = fraction
    of texts whose own motion is among the first k. Raises :class:`ConfigError` when
    N < ``batch`` (no full batch: not the T2M protocol).
    """
    m, t = np.asarray(motion_emb, np.float64), np.asarray(text_emb, np.float64)
    if m.shape != t.shape or m.ndim != 2:
        raise MotionError(
            None, f"motion and text embeddings must be (N, E) alike, got {m.shape} and {t.shape}"
        )
    n = len(m)
    if n < batch:
        raise ConfigError(
            f"R-precision (t2m): {n} pairs, fewer than one full batch of {batch}: not the T2M protocol"
        )
    order = np.random.default_rng(seed).permutation(n)
    hits = np.zeros(top)
    match = 0.0
    for b in range(n // batch):
        idx = order[b * batch : (b + 1) * batch]
        d = np.linalg.norm(t[idx, None] - m[None, idx], axis=-1)  # (texts, motions)
        rank = np.argsort(d, axis=1, kind="stable")
        first = (rank == np.arange(batch)[:, None]).argmax(axis=1)  # position of the own motion
        hits += [(first < k).sum() for k in range(1, top + 1)]
        match += float(np.trace(d))
    count = (n // batch) * batch
    out = {f"top{k}": float(hits[k - 1] / count) for k in range(1, top + 1)}
    out.update(mm_dist=match / count, batch=batch, pairs_used=count, pairs_dropped=n - count)
    return out


# ----------------------------------------------------------------------------- trust, significance


def fgd_trust(n_gen: int, n_ref: int, dim: int) -> dict[str, object]:
    """How far an FGD of ``n_gen`` vs ``n_ref`` features of dimension ``dim`` can be trusted:
    a warning when min(N) < 10 d (the small-sample bias, about d^2 / (2N), then dominates)."""
    n = min(int(n_gen), int(n_ref))
    warn = n < 10 * int(dim)
    return {
        "n_gen": int(n_gen),
        "n_ref": int(n_ref),
        "latent_dim": int(dim),
        "warning": (
            f"only {n} windows for a {dim}-d latent (< 10 x {dim}): the small-sample bias of the Frechet "
            "distance dominates; compare with the GT-vs-GT floor at the same N"
        )
        if warn
        else None,
    }


def paired_bootstrap(
    a: ArrayLike, b: ArrayLike, seed: int = 0, n_resamples: int = 2000, level: float = 0.95
) -> dict[str, float | bool]:
    """Mean per-clip difference ``a - b`` with a percentile bootstrap interval
    (``scipy.stats.bootstrap``); "separated" only where the interval excludes 0."""
    from scipy.stats import bootstrap

    x, y = np.asarray(a, np.float64), np.asarray(b, np.float64)
    if x.shape != y.shape or x.ndim != 1:
        raise MotionError(
            None, f"paired differences need equal 1-d per-clip scores, got {x.shape} and {y.shape}"
        )
    d = x - y
    if d.size < 2 or not np.isfinite(d).all():
        return {
            "diff": float(d.mean()) if d.size else float("nan"),
            "lo": float("nan"),
            "hi": float("nan"),
            "separated": False,
            "n": int(d.size),
        }
    if np.ptp(d) == 0:  # a constant difference: the interval is that value
        lo = hi = float(d[0])
    else:
        r = bootstrap(
            (d,),
            np.mean,
            n_resamples=n_resamples,
            confidence_level=level,
            method="percentile",
            rng=np.random.default_rng(seed),
        )
        lo, hi = float(r.confidence_interval.low), float(r.confidence_interval.high)
    return {
        "diff": float(d.mean()),
        "lo": lo,
        "hi": hi,
        "separated": bool(lo > 0 or hi < 0),
        "n": int(d.size),
    }
