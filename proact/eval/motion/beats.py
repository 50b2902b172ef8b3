"""Named BeatAlign variants, each as its published code computes it (constants at the source rate).

Every variant scores one clip from its joint positions ``(T, J, 3)`` and the agent stream's
onset-strength envelope ``(T,)`` (dimension 52 of the 181-d features: librosa
``onset_strength`` at 15360 Hz / hop 512 = 30 frames/s). All of them have the form

    BA = 1/|A| sum_{a in A} exp(-min_{b in B} (a - b)^2 / (2 sigma^2))

and differ in which beats A and B are, which side is averaged and sigma:

- ``fact`` (FACT/AIST++, ``google-research/mint`` / ``google/aistplusplus_api``
  ``tools/calculate_beat_scores.py``): motion beats = strict local minima
  (``argrelextrema(np.less, order=10)`` at 60 fps, i.e. +-1/6 s) of the summed joint speed
  of *all* joints (backward differences, first frame 0); audio beats = librosa
  ``beat_track(onset_envelope, tightness=100)``; sigma = 3 frames at 60 fps = 0.05 s;
  averaged over motion beats; a clip without motion beats scores 0.
- ``bailando`` (``lisiyao21/Bailando`` ``utils/beat_align_score.py``): motion beats = local
  minima (order 1) of the mean joint speed of all joints, Gaussian-smoothed with sigma 5
  frames at 60 fps (1/12 s); audio beats as FACT's (the AIST++ ``beat_track`` feature);
  sigma 3 frames at 60 fps = 0.05 s; averaged over *audio* beats. Bailando's code fails on a
  clip without motion beats; here that clip scores 0.
- ``emage_bc`` (EMAGE/BEAT BC, ``PantoMatrix/PantoMatrix`` ``emage_evaltools/mertic.py``
  ``BC``): per upper-body joint, its speed (central differences) divided by that joint's mean
  speed over the *training* split, minima with ``argrelextrema(np.less, order=7)`` at 30 fps
  kept where that normalised speed exceeds 0.1; audio beats = librosa ``onset_detect``;
  sigma = 0.3 s; per joint averaged over audio onsets, a joint without beats counts 0, the
  clip's score is the mean over the upper-body joints. Differences here: onsets are picked on
  the stored 15360 Hz / hop 512 envelope (EMAGE: 16 kHz waveform, hop 512), and the 2 s
  EMAGE trims at both ends of a BEAT clip are not trimmed (5 s clips).
- ``proact`` (this project's own, kept for continuity, not a published definition): motion
  beats = minima (+-5 frames) of the mean of the upper-body joint speeds *each normalised by
  its own clip mean*, kept where the stroke around them exceeds 0.1 of the mean; audio beats
  = librosa ``onset_detect``; sigma from the config (0.1 s); averaged over motion beats
  (``side=motion``) or audio onsets (``side=audio``). The per-joint normalisation lets a
  near-still joint weigh like a moving wrist (0.1 mm of jitter on a still spine changes the
  score), which is why the published variants are reported beside it. A clip without motion
  beats scores 0 (it used to be dropped from the mean).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from proact._lazy import require
from proact.errors import AudioError, ConfigError, DataError, MotionError
from proact.eval.metrics import beat_align, motion_beats

VARIANTS = ("proact", "fact", "bailando", "emage_bc")
VARIANT_DEFS = {
    "fact": "FACT/AIST++ (mint tools/calculate_beat_scores.py): minima (+-1/6 s) of the summed joint speed of all "
    "joints vs librosa beat_track beats, sigma 3 frames at 60 fps = 0.05 s, averaged over motion beats",
    "bailando": "Bailando (utils/beat_align_score.py): minima of the Gaussian-smoothed (1/12 s) mean joint speed vs "
    "librosa beat_track beats, sigma 0.05 s, averaged over audio beats",
    "emage_bc": "EMAGE/BEAT BC (emage_evaltools/mertic.py): per upper-body joint, minima (order 7 at 30 fps) of the "
    "speed over its train-split mean kept above 0.1, vs librosa onsets, sigma 0.3 s, averaged over "
    "onsets, joints without beats 0",
    "proact": "proact's own (not published): minima (+-5 frames) of the mean upper-body speed, each joint over its "
    "own clip mean, vs librosa onsets, sigma from the config, averaged over the configured side",
}
FEATURE_SR, FEATURE_HOP = 15360, 512  # the features' internal rate: 15360 / 512 = 30 frames/s
# published constants, in frames of the reference's own rate
FACT_FPS, FACT_ORDER, FACT_SIGMA = 60.0, 10, 3.0
BAILANDO_FPS, BAILANDO_SMOOTH, BAILANDO_SIGMA = 60.0, 5.0, 3.0
EMAGE_FPS, EMAGE_ORDER, EMAGE_THRESHOLD, EMAGE_SIGMA_S = 30.0, 7, 0.1, 0.3
BEAT_TRACK_TIGHTNESS = 100  # AIST++'s music features (mint tools/extract_aist_features.py)


@dataclass(frozen=True)
class BeatClip:
    """What every variant needs of one clip: joint positions and the onset envelope at ``fps``."""

    clip: str
    positions: np.ndarray  # (T, J, 3)
    onset_env: np.ndarray  # (T_audio,), T_audio >= T
    fps: float = 30.0


def min_frames(fps: float) -> int:
    """The longest beat window of any variant, ``2 * order + 1`` frames at ``fps``."""
    orders = (FACT_ORDER * fps / FACT_FPS, EMAGE_ORDER * fps / EMAGE_FPS, 5)
    return 2 * int(round(max(orders))) + 1


def check_clip(bc: BeatClip, max_extra_audio: int) -> None:
    """Typed errors naming the clip: NaN/Inf motion, too short, empty or mismatched audio.

    ``max_extra_audio``: how many frames the audio may outlast the motion (streamed motion
    stops at the last whole chunk); the motion may never outlast its audio.
    """
    where = f"clip {bc.clip}"
    p, env = np.asarray(bc.positions), np.asarray(bc.onset_env)
    if p.ndim != 3 or p.shape[-1] != 3:
        raise MotionError(where, f"joint positions must be (T, J, 3), got {p.shape}")
    bad = ~np.isfinite(p).all(axis=(1, 2))
    if bad.any():
        raise MotionError(where, f"motion contains NaN or Inf (first at frame {int(np.argmax(bad))})")
    if len(p) < min_frames(bc.fps):
        raise MotionError(
            where, f"{len(p)} frames, shorter than the beat window ({min_frames(bc.fps)} frames)"
        )
    if env.size == 0:
        raise AudioError(where, "zero-length audio (no onset-strength frames)")
    if not np.isfinite(env).all():
        raise AudioError(where, "onset envelope contains NaN or Inf")
    extra = env.size - len(p)
    if extra < 0 or extra > max_extra_audio:
        raise DataError(
            where,
            f"motion has {len(p)} frames but its audio {env.size} (allowed: the audio "
            f"0..{max_extra_audio} frames longer)",
        )


# ----------------------------------------------------------------------------- audio beats


def _env32(onset_env: np.ndarray) -> np.ndarray:
    # float32: librosa's numba peak picker segfaults on float64 envelopes (librosa 0.11)
    return np.ascontiguousarray(np.clip(np.asarray(onset_env, np.float64), 0.0, None), dtype=np.float32)


def tracked_beats(onset_env: np.ndarray) -> np.ndarray:
    """Audio beat frames of FACT/AIST++ and Bailando: ``librosa.beat.beat_track`` on the
    onset envelope, tightness 100 (AIST++ also passes ``start_bpm`` from ``beat.tempo`` of
    the file, which is what ``beat_track`` estimates itself when none is given)."""
    librosa = require("librosa", "BeatAlign audio beats")
    env = _env32(onset_env)
    if not np.any(env > 0):
        return np.zeros(0, dtype=np.int64)
    _, beats = librosa.beat.beat_track(
        onset_envelope=env, sr=FEATURE_SR, hop_length=FEATURE_HOP, tightness=BEAT_TRACK_TIGHTNESS
    )
    return np.asarray(beats, dtype=np.int64)


def onset_beats(onset_env: np.ndarray) -> np.ndarray:
    """Audio onset times (s) of EMAGE BC and ``proact``: ``librosa.onset.onset_detect``."""
    librosa = require("librosa", "BeatAlign audio onsets")
    env = _env32(onset_env)
    if not np.any(env > 0):
        return np.zeros(0)
    return np.asarray(
        librosa.onset.onset_detect(onset_envelope=env, sr=FEATURE_SR, hop_length=FEATURE_HOP, units="time"),
        dtype=np.float64,
    )


# ----------------------------------------------------------------------------- motion beats


def _argrelmin(x: np.ndarray, order: int) -> np.ndarray:
    from scipy.signal import argrelextrema

    return np.asarray(
        argrelextrema(np.asarray(x, np.float64), np.less, order=max(1, int(order)))[0], np.int64
    )


def fact_motion_beats(positions: np.ndarray, fps: float) -> np.ndarray:
    """FACT motion beat frames: strict minima of E[t] = sum_j |p_j[t] - p_j[t-1]| (E[0] = 0)
    within +-round(10 fps / 60) frames."""
    p = np.asarray(positions, np.float64)
    env = np.zeros(len(p))
    env[1:] = np.linalg.norm(np.diff(p, axis=0), axis=-1).sum(axis=1)
    return _argrelmin(env, round(FACT_ORDER * fps / FACT_FPS))


def bailando_motion_beats(positions: np.ndarray, fps: float) -> np.ndarray:
    """Bailando motion beat indices: minima (order 1) of v[i] = mean_j |p_j[i+1] - p_j[i]|,
    ``scipy.ndimage.gaussian_filter`` sigma 5 frames at 60 fps -> 5 fps / 60 at ``fps``."""
    from scipy.ndimage import gaussian_filter

    p = np.asarray(positions, np.float64)
    v = np.linalg.norm(np.diff(p, axis=0), axis=-1).mean(axis=1)
    return _argrelmin(gaussian_filter(v, BAILANDO_SMOOTH * fps / BAILANDO_FPS), 1)


def central_speed(positions: np.ndarray, fps: float) -> np.ndarray:
    """(T, J) joint speeds as EMAGE computes them: central differences inside, one-sided at
    both ends (``np.gradient``'s first-order edges), times ``fps``."""
    return np.linalg.norm(np.gradient(np.asarray(positions, np.float64), axis=0), axis=-1) * fps


def emage_joint_beats(
    positions: np.ndarray, fps: float, mean_speed: np.ndarray, joints: Sequence[int]
) -> list[np.ndarray]:
    """EMAGE BC beat frames per joint of ``joints``: minima (order round(7 fps / 30)) of the
    speed over the training mean speed of that joint, kept where that ratio exceeds 0.1. A
    joint whose training mean is 0 never moved: no beats (EMAGE would divide by 0)."""
    ms = np.asarray(mean_speed, np.float64)
    speed = central_speed(positions, fps)
    ratio = np.divide(speed, ms[None], out=np.zeros_like(speed), where=ms[None] > 0)
    order = round(EMAGE_ORDER * fps / EMAGE_FPS)
    out = []
    for j in joints:
        b = _argrelmin(ratio[:, j], order)
        out.append(b[ratio[b, j] > EMAGE_THRESHOLD])
    return out


def training_mean_speed(train_positions: Sequence[np.ndarray], fps: float) -> np.ndarray:
    """(J,) mean joint speed over every frame of the training clips (EMAGE's
    ``mean_vel_smplxflame_30.npy``, computed on this corpus)."""
    speeds = [central_speed(p, fps) for p in train_positions]
    if not speeds:
        raise DataError(None, "emage_bc needs training clips for its mean joint speed")
    return np.concatenate(speeds).mean(axis=0)


# ----------------------------------------------------------------------------- scores


def gaussian_hits(src: np.ndarray, ref: np.ndarray, sigma: float) -> float:
    """mean_{a in src} exp(-min_{b in ref}(a - b)^2 / (2 sigma^2)); 0 when either side is
    empty (nothing aligned: a clip is scored, never dropped)."""
    s, r = np.asarray(src, np.float64).ravel(), np.asarray(ref, np.float64).ravel()
    if s.size == 0 or r.size == 0:
        return 0.0
    d = np.abs(s[:, None] - r[None, :]).min(axis=1)
    return float(np.exp(-(d**2) / (2.0 * sigma**2)).mean())


@dataclass
class ClipBeats:
    """One clip's score under one variant, and whether either side had no beats."""

    score: float
    n_motion_beats: int
    n_audio_beats: int


def score_fact(bc: BeatClip, audio_frames: np.ndarray) -> ClipBeats:
    mb = fact_motion_beats(bc.positions, bc.fps)
    ab = audio_frames[audio_frames < len(bc.positions)]
    return ClipBeats(gaussian_hits(mb, ab, FACT_SIGMA * bc.fps / FACT_FPS), mb.size, ab.size)


def score_bailando(bc: BeatClip, audio_frames: np.ndarray) -> ClipBeats:
    mb = bailando_motion_beats(bc.positions, bc.fps)
    # Bailando cuts the music beats to the length of its velocity array (T - 1)
    ab = audio_frames[audio_frames < len(bc.positions) - 1]
    return ClipBeats(gaussian_hits(ab, mb, BAILANDO_SIGMA * bc.fps / BAILANDO_FPS), mb.size, ab.size)


def score_emage_bc(
    bc: BeatClip, onsets: np.ndarray, mean_speed: np.ndarray, joints: Sequence[int]
) -> ClipBeats:
    on = onsets[onsets < len(bc.positions) / bc.fps]
    per_joint = emage_joint_beats(bc.positions, bc.fps, mean_speed, joints)
    scores = [gaussian_hits(on, b / bc.fps, EMAGE_SIGMA_S) for b in per_joint]
    return ClipBeats(float(np.mean(scores)) if scores else 0.0, int(sum(b.size for b in per_joint)), on.size)


def score_proact(
    bc: BeatClip, onsets: np.ndarray, joints: Sequence[int] | None, sigma: float, side: str
) -> ClipBeats:
    mb = motion_beats(bc.positions, fps=bc.fps, joints=joints)
    on = onsets[onsets < len(bc.positions) / bc.fps]
    s = beat_align(mb, on, sigma=sigma, side=side)
    return ClipBeats(0.0 if not np.isfinite(s) else s, mb.size, on.size)


@dataclass
class BeatScorer:
    """Scores clips under every named variant; audio beats cached per clip id.

    ``mean_speed``: EMAGE BC's per-joint training mean speed (``training_mean_speed``);
    ``upper``: the upper-body joint indices (EMAGE BC and ``proact``).
    """

    upper: Sequence[int] | None
    mean_speed: np.ndarray | None
    sigma: float = 0.1
    side: str = "motion"

    def __post_init__(self) -> None:
        self._tracked: dict[str, np.ndarray] = {}
        self._onsets: dict[str, np.ndarray] = {}

    def audio(self, clip: str, onset_env: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if clip not in self._tracked:
            self._tracked[clip] = tracked_beats(onset_env)
            self._onsets[clip] = onset_beats(onset_env)
        return self._tracked[clip], self._onsets[clip]

    def score(self, bc: BeatClip, variant: str) -> ClipBeats:
        tracked, onsets = self.audio(bc.clip, bc.onset_env)
        if variant == "fact":
            return score_fact(bc, tracked)
        if variant == "bailando":
            return score_bailando(bc, tracked)
        if variant == "emage_bc":
            if self.mean_speed is None:
                raise DataError(None, "emage_bc needs the training split's mean joint speed")
            joints = list(self.upper) if self.upper is not None else list(range(bc.positions.shape[1]))
            return score_emage_bc(bc, onsets, self.mean_speed, joints)
        if variant == "proact":
            return score_proact(bc, onsets, self.upper, self.sigma, self.side)
        raise ConfigError(f"unknown BeatAlign variant {variant!r}; one of {VARIANTS}")


def beat_align_variant(
    positions: np.ndarray,
    onset_env: np.ndarray,
    variant: str,
    fps: float = 30.0,
    joints: Sequence[int] | None = None,
    mean_speed: np.ndarray | None = None,
    sigma: float = 0.1,
    side: str = "motion",
    clip: str = "?",
) -> ClipBeats:
    """One clip's BeatAlign under ``variant`` (the Python side of ``beat_variants=``).

    ``positions (T, J, 3)``, ``onset_env (T_audio >= T,)``; ``joints`` = the upper body
    (``emage_bc``, ``proact``); ``mean_speed (J,)`` = the training split's mean joint speed
    (``emage_bc``, see :func:`training_mean_speed`); ``sigma``/``side`` only for ``proact``.
    Bad input raises the typed errors of :func:`check_clip`, naming ``clip``.
    """
    bc = BeatClip(clip, np.asarray(positions, np.float64), np.asarray(onset_env, np.float64), float(fps))
    check_clip(bc, max(0, bc.onset_env.size - len(bc.positions)))
    return BeatScorer(joints, mean_speed, sigma=sigma, side=side).score(bc, variant)
