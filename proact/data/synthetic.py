"""synthdyad: the built-in synthetic dyadic corpus (audio-motion and text-motion).

Everything is procedural and deterministic from a seed, so the ground truth is known by
construction: when each party speaks, which syllables are stressed, where the agent's beat
strokes land, which semantic gesture a text clip shows and over which frames.

Audio is synthesised at ``SR = 24000`` Hz: 24 kHz has an integer hop (800) for 30 fps, so
every clip is exactly 150 frames of audio, and it keeps the speech band (formants up to
~4 kHz, fricative noise up to ~8 kHz) while costing half of 48 kHz to synthesise.

Conversation model (per session of ``session_s`` seconds, later cut into 5 s clips):
- turns alternate between agent and user with 0.25-1.0 s gaps; a turn holds 1-3 phrases
  separated by short pauses; a phrase holds 3-9 syllables (~5 per second);
- every 2-4 syllables one is stressed: longer vowel, higher pitch peak, ~+6 dB;
- the listener sometimes backchannels ("mm-hm"-like short voiced syllables) in pauses;
- a syllable = optional consonant (fricative or plosive noise burst) + a voiced vowel: a
  harmonic stack on a pitch contour (phrase declination + stress accent) shaped by a
  formant envelope of one of five vowels.

Agent motion (see :func:`agent_motion`): beat gestures whose strokes end (joint-speed
minimum after a fast downward stroke) exactly on the agent's stressed-syllable onsets, with
amplitude scaling with the syllable's loudness; a raised "gesture space" posture while
speaking; listening behaviour (sway, small nods timed on its own backchannels and after
user phrases) otherwise; breathing and weight shift always. Angles are smooth (C1) and
soft-limited into per-joint ranges (:data:`JOINT_LIMITS_DEG`).

Corpora (:func:`build_synthdyad`, :func:`build_synthdyad_text`, both in the layout of
:mod:`proact.data.clips`; ``python data_prep/prepare_synthetic.py out=data`` makes both):

- ``synthdyad``: 30 s sessions cut into 5 s clips, whole sessions per split (~80/10/10).
  Per-clip ``meta`` (seconds from the clip start): ``turns`` [[speaker, start, end]],
  ``stresses_agent``/``stresses_user`` (stressed-vowel onsets), ``syllables_agent``/
  ``syllables_user``, ``backchannels`` [[speaker, t]], ``beats`` [[t, hands, amplitude]]
  (stroke ends = the agent's stresses), ``nods``, ``session``, ``offset_s``. Waveforms are
  not stored (features are); :func:`clip_audio` rebuilds any clip's audio from the seed.
- ``synthdyad_text``: one semantic gesture per clip (:data:`GESTURES`, 16 kinds), label in
  ``label``, ``meta.gesture`` = {label, span [f0, f1) frames, side, speed, amplitude, reps};
  captions (three kinds: intent, pose, motion): train clips carry the five train paraphrases
  of each kind, val/test clips the held-out one of each kind;
  the manifest's ``gesture_captions`` table has all of them. Audio features are N(0, 1).

:class:`GestureClassifier` (k-NN on angle statistics) tells which gesture a clip shows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from proact import FPS

SR = 24000
"""Sample rate of synthdyad audio (Hz)."""
CLIP_LEN = 150
CLIP_S = CLIP_LEN / FPS

# --------------------------------------------------------------------------------------
# conversation timeline
# --------------------------------------------------------------------------------------
# (F1, F2, F3) in Hz of five vowels (rough adult averages); a formant envelope per vowel
VOWELS = {
    "a": (730, 1090, 2440),
    "e": (530, 1840, 2480),
    "i": (300, 2200, 2950),
    "o": (570, 840, 2410),
    "u": (320, 950, 2250),
}
_VOWEL_KEYS = tuple(VOWELS)


@dataclass
class Syllable:
    """One syllable. Times in seconds from the session start.

    ``onset`` is the vowel onset (the acoustic beat a listener hears); the consonant, if
    any, occupies ``[start, onset)``.
    """

    start: float
    onset: float
    vowel_dur: float
    stressed: bool
    amp: float
    f0: float
    vowel: str
    consonant: str  # "", "fric", "plos"
    backchannel: bool = False

    @property
    def end(self) -> float:
        return self.onset + self.vowel_dur


@dataclass
class Phrase:
    speaker: str  # "agent" | "user"
    syllables: list[Syllable]

    @property
    def start(self) -> float:
        return self.syllables[0].start

    @property
    def end(self) -> float:
        return self.syllables[-1].end


@dataclass
class Timeline:
    """Ground truth of one session."""

    duration: float
    phrases: list[Phrase] = field(default_factory=list)
    backchannels: list[Syllable] = field(default_factory=list)
    backchannel_speaker: list[str] = field(default_factory=list)
    turns: list[tuple[str, float, float]] = field(default_factory=list)
    f0_base: dict[str, float] = field(default_factory=dict)

    def syllables(self, speaker: str, include_backchannels: bool = True) -> list[Syllable]:
        out = [s for p in self.phrases if p.speaker == speaker for s in p.syllables]
        if include_backchannels:
            out += [b for b, who in zip(self.backchannels, self.backchannel_speaker, strict=True) if who == speaker]
        return sorted(out, key=lambda s: s.start)

    def stresses(self, speaker: str) -> np.ndarray:
        """Onset times (s) of the stressed syllables of ``speaker``'s phrases."""
        return np.array([s.onset for p in self.phrases if p.speaker == speaker for s in p.syllables if s.stressed])


def make_timeline(rng: np.random.Generator, duration: float) -> Timeline:
    """Random turn-taking conversation of ``duration`` seconds."""
    tl = Timeline(duration=duration)
    # two distinct voices: one lower, one higher, assigned at random
    lo, hi = rng.uniform(95, 140), rng.uniform(170, 240)
    if rng.random() < 0.5:
        lo, hi = hi, lo
    tl.f0_base = {"agent": float(lo), "user": float(hi)}
    speaker = "agent" if rng.random() < 0.5 else "user"
    t = float(rng.uniform(0.1, 0.6))
    while t < duration - 0.5:
        n_phr = int(rng.integers(1, 4))
        turn_start = t
        for k in range(n_phr):
            phrase, t = _make_phrase(rng, speaker, t, tl.f0_base[speaker])
            if phrase.end > duration - 0.05:
                break
            tl.phrases.append(phrase)
            if k < n_phr - 1:
                pause = float(rng.uniform(0.15, 0.45))
                listener = "user" if speaker == "agent" else "agent"
                if rng.random() < 0.45 and pause > 0.25:
                    tl.backchannels.append(_make_backchannel(rng, t + 0.04, tl.f0_base[listener]))
                    tl.backchannel_speaker.append(listener)
                t += pause
        last = [p for p in tl.phrases if p.speaker == speaker and p.start >= turn_start - 1e-9]
        if last:
            tl.turns.append((speaker, last[0].start, last[-1].end))
            t = last[-1].end
        t += float(rng.uniform(0.25, 1.0))
        if rng.random() < 0.85:
            speaker = "user" if speaker == "agent" else "agent"
    return tl


def _make_phrase(rng: np.random.Generator, speaker: str, t: float, f0_base: float) -> tuple[Phrase, float]:
    n = int(rng.integers(3, 10))
    # a stress every 2-4 syllables, the first one early in the phrase
    stressed = np.zeros(n, bool)
    i = int(rng.integers(0, 2))
    while i < n:
        stressed[i] = True
        i += int(rng.integers(2, 5))
    sylls: list[Syllable] = []
    for k in range(n):
        cons = rng.choice(["", "fric", "plos"], p=[0.25, 0.4, 0.35])
        cdur = {"": 0.0, "fric": rng.uniform(0.04, 0.08), "plos": rng.uniform(0.025, 0.045)}[str(cons)]
        vdur = rng.uniform(0.09, 0.15) * (1.4 if stressed[k] else 1.0)
        decl = 1.0 - 0.12 * k / max(n - 1, 1)  # pitch declination across the phrase
        f0 = f0_base * decl * (rng.uniform(1.18, 1.32) if stressed[k] else rng.uniform(0.95, 1.05))
        amp = (0.30 if stressed[k] else 0.15) * rng.uniform(0.8, 1.2)
        start = t
        onset = t + float(cdur)
        sylls.append(Syllable(start, onset, float(vdur), bool(stressed[k]), float(amp), float(f0),
                              str(rng.choice(_VOWEL_KEYS)), str(cons)))
        t = onset + float(vdur) + float(rng.uniform(0.0, 0.04))
    return Phrase(speaker, sylls), t


def _make_backchannel(rng: np.random.Generator, t: float, f0_base: float) -> Syllable:
    return Syllable(t, t, float(rng.uniform(0.14, 0.24)), False, float(rng.uniform(0.06, 0.10)),
                    float(f0_base * rng.uniform(0.9, 1.0)), "u", "", backchannel=True)


# --------------------------------------------------------------------------------------
# audio synthesis
# --------------------------------------------------------------------------------------
def _formant_sos(formants: tuple[int, int, int], sr: int) -> np.ndarray:
    """Cascade of three two-pole resonators (Klatt-style) as an sos array (3, 6)."""
    rows = []
    for f, bw in zip(formants, (90.0, 120.0, 170.0), strict=True):
        r = math.exp(-math.pi * bw / sr)
        c = 2.0 * r * math.cos(2.0 * math.pi * f / sr)
        gain = 1.0 - c + r * r  # unit gain at DC so the cascade keeps the source level
        rows.append([gain, 0.0, 0.0, 1.0, -c, r * r])
    return np.asarray(rows)


_SOS_CACHE: dict[tuple[int, tuple[int, int], int], np.ndarray] = {}


def _butter_sos(order: int, band: tuple[int, int], sr: int) -> np.ndarray:
    key = (order, band, sr)
    if key not in _SOS_CACHE:
        from scipy.signal import butter

        _SOS_CACHE[key] = butter(order, list(band), "bandpass", fs=sr, output="sos")
    return _SOS_CACHE[key]


def _raised_env(n: int, attack: int, release: int) -> np.ndarray:
    env = np.ones(n)
    a, r = min(attack, n // 2), min(release, n // 2)
    if a > 0:
        env[:a] = 0.5 - 0.5 * np.cos(np.pi * np.arange(a) / a)
    if r > 0:
        env[n - r :] = 0.5 + 0.5 * np.cos(np.pi * np.arange(1, r + 1) / r)
    return env


def synth_stream(rng: np.random.Generator, syllables: list[Syllable], duration: float, sr: int = SR) -> np.ndarray:
    """Speech-like waveform ``(N,)`` float32, N = round(duration * sr), of one speaker."""
    from scipy.signal import lfilter, sosfilt

    n_total = int(round(duration * sr))
    out = np.zeros(n_total, np.float64)
    sos_fric = _butter_sos(4, (3000, 8000), sr)
    sos_plos = _butter_sos(2, (500, 5000), sr)
    for s in syllables:
        if s.consonant:
            i0, i1 = int(s.start * sr), min(int(s.onset * sr), n_total)
            if i1 > i0:
                n = i1 - i0
                env = _raised_env(n, int(0.005 * sr), int(0.01 * sr))
                if s.consonant == "plos":  # a sharp burst decaying into the vowel
                    env *= np.exp(-np.arange(n) / (0.012 * sr))
                pad = int(0.004 * sr)  # filter warm-up, dropped
                src = sosfilt(sos_fric if s.consonant == "fric" else sos_plos, rng.standard_normal(n + pad))[pad:]
                out[i0:i1] += src * env * s.amp * (0.35 if s.consonant == "fric" else 0.6)
        i0 = int(s.onset * sr)
        n = min(int(s.vowel_dur * sr), n_total - i0)
        if n <= 8:
            continue
        u = np.linspace(0.0, 1.0, n)
        # pitch contour: rise-fall inside the syllable, a sharper peak when stressed
        accent = 0.08 if s.stressed else 0.03
        f0 = s.f0 * (1.0 + accent * np.sin(np.pi * u) - 0.04 * u) * (1.0 + 0.004 * rng.standard_normal())
        # glottal source: one pulse per pitch period, softened by a one-pole low-pass
        # (spectral tilt), then the vowel's formant resonators
        cycles = np.cumsum(f0) / sr + rng.uniform(0, 1)
        src = np.diff(np.floor(cycles), prepend=np.floor(cycles[0])).astype(np.float64)
        src = lfilter([1.0], [1.0, -0.9], src - src.mean())
        formants = VOWELS[s.vowel] if not s.backchannel else (280, 900, 2300)
        wave = sosfilt(_formant_sos(formants, sr), src)
        wave /= np.sqrt(np.mean(wave**2)) + 1e-9
        env = _raised_env(n, int(0.012 * sr), int(0.035 * sr))
        out[i0 : i0 + n] += wave * env * s.amp * 0.7
    out += 3e-4 * rng.standard_normal(n_total)  # microphone noise floor: true digital silence is unlike speech recordings
    return np.clip(out, -1.0, 1.0).astype(np.float32)


def synth_audio(rng: np.random.Generator, tl: Timeline, sr: int = SR) -> np.ndarray:
    """Two-channel session audio ``(2, N)``: channel 0 = agent, channel 1 = user."""
    return np.stack([synth_stream(rng, tl.syllables(who), tl.duration, sr) for who in ("agent", "user")])



# --------------------------------------------------------------------------------------
# motion: body-axis joint angles -> local rotations on synthetic_skeleton()
# --------------------------------------------------------------------------------------
# Every joint is driven by three angles (a, b, c) about *body* axes of the neutral pose:
#   a: about the body's right axis  (arm/elbow: forward flexion; spine/neck/head: + leans back)
#   b: about the forward axis, mirrored per side (arm: abduction; collar: elevation;
#      head/spine: + tilts towards the body's right for a centre joint)
#   c: about the up axis, mirrored per side (arm: external rotation; head: + turns left)
# composed as G = R_r(a) R_f(b) R_u(c): twist first, then abduction, then flexion, which is
# how shoulder poses are usually described and keeps each angle meaningful on its own.
# "Mirrored per side" means a right-side joint uses -b and -c, so one gesture definition
# drives either arm.
LEFT = np.array([1.0, 0.0, 0.0])
UP = np.array([0.0, 1.0, 0.0])
FORWARD = np.array([0.0, 0.0, 1.0])
RIGHT = -LEFT

# (a, b, c) ranges in degrees of the offsets from the neutral pose; the generator soft-limits
# every angle into these, tests check them on the decoded motion
JOINT_LIMITS_DEG: dict[str, tuple[tuple[float, float], tuple[float, float], tuple[float, float]]] = {
    "Hips": ((-10, 10), (-8, 8), (-20, 20)),
    "Spine": ((-25, 12), (-10, 10), (-20, 20)),
    "Chest": ((-20, 12), (-10, 10), (-20, 20)),
    "UpperChest": ((-15, 10), (-10, 10), (-15, 15)),
    "Neck": ((-30, 25), (-20, 20), (-35, 35)),
    "Head": ((-35, 30), (-25, 25), (-45, 45)),
    "Collar": ((-10, 10), (-10, 25), (-15, 15)),
    "Shoulder": ((-45, 170), (-25, 170), (-100, 100)),
    "Elbow": ((0, 150), (-5, 5), (-90, 90)),
    "Wrist": ((-70, 70), (-30, 30), (-20, 20)),
    "Hand": ((-10, 70), (-10, 10), (-10, 10)),
    "Hip": ((-15, 15), (-10, 10), (-10, 10)),
    "Knee": ((-15, 15), (-5, 5), (-5, 5)),
    "Ankle": ((-15, 15), (-10, 10), (-10, 10)),
    "Toe": ((-10, 10), (-5, 5), (-5, 5)),
}

# the neutral (relaxed standing) pose as offsets from the skeleton's T-pose: arms down with
# 8 degrees of abduction, elbows slightly bent, fingers a little curled
NEUTRAL_ARM_DOWN_DEG = 82.0
NEUTRAL_DEG: dict[str, tuple[float, float, float]] = {
    "Shoulder": (4.0, 0.0, 0.0),
    "Elbow": (12.0, 0.0, 0.0),
    "Hand": (12.0, 0.0, 0.0),
}


def _joint_kind(name: str) -> tuple[str, float]:
    """('Shoulder', +1) for 'LeftShoulder'; centre joints get side +1."""
    for side, sign in (("Left", 1.0), ("Right", -1.0)):
        if name.startswith(side):
            return name[len(side):], sign
    return name, 1.0


def _axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotation about a fixed unit ``axis`` by ``angle (...)`` radians -> (..., 3, 3).

    Rodrigues with the axis's K and K^2 precomputed: this runs for every joint of every
    frame of the corpus, where a general exp-map conversion costs several times more."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    angle = np.asarray(angle, dtype=np.float64)[..., None, None]
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def compose_body_rotation(abc: np.ndarray, side: float | np.ndarray) -> np.ndarray:
    """(..., 3) angles (a, b, c) in radians -> (..., 3, 3) body-frame rotation G.

    ``side`` (+1 left/centre, -1 right) broadcasts against the leading dims."""
    side = np.asarray(side, dtype=np.float64)
    a, b, c = abc[..., 0], abc[..., 1] * side, abc[..., 2] * side
    return _axis_angle(RIGHT, a) @ _axis_angle(FORWARD, b) @ _axis_angle(UP, c)


def decompose_body_rotation(g: np.ndarray, side: float) -> np.ndarray:
    """Inverse of :func:`compose_body_rotation`: (..., 3, 3) -> (..., 3) angles (a, b, c).

    In the basis (x=right, y=forward, z=up) G = Rx(a) Ry(b) Rz(c); the standard XYZ
    intrinsic decomposition applies (b within +-90 degrees).
    """
    basis = np.stack([RIGHT, FORWARD, UP], -1)  # columns
    m = np.swapaxes(basis, -1, -2) @ g @ basis
    # (x=right, y=forward, z=up) is left-handed (right x forward = -up), so flip z:
    # conjugating with diag(1,1,-1) turns it into a right-handed frame in which the
    # rotations about x and y change sign and the one about z keeps it.
    flip = np.diag([1.0, 1.0, -1.0])
    m = flip @ m @ flip
    b = np.arcsin(np.clip(m[..., 0, 2], -1.0, 1.0))
    a = np.arctan2(-m[..., 1, 2], m[..., 2, 2])
    c = np.arctan2(-m[..., 0, 1], m[..., 0, 0])
    return np.stack([-a, -b * side, c * side], -1)


class BodyRig:
    """Maps body-axis angle tracks to local rotations of a skeleton, and back.

    local R_j = C_j^T G_j C_j N_j, with N_j the neutral local rotation and C_j the neutral
    world orientation of j's parent: G_j then acts about body axes at the joint as if the
    parent were in its neutral pose, so the angles keep their meaning down the chain.
    """

    def __init__(self, skeleton: Any) -> None:
        self.skeleton = skeleton
        j = skeleton.num_joints
        self.kinds = [_joint_kind(n) for n in skeleton.names]
        neutral = np.broadcast_to(np.eye(3), (j, 3, 3)).copy()
        for i, (kind, side) in enumerate(self.kinds):
            if kind == "Shoulder":  # T-pose arm along +-X -> hanging down
                neutral[i] = _axis_angle(FORWARD, np.asarray(-side * np.deg2rad(NEUTRAL_ARM_DOWN_DEG)))
        world = np.empty_like(neutral)
        for i in range(j):
            p = skeleton.parents[i]
            world[i] = neutral[i] if p < 0 else world[p] @ neutral[i]
        self.parent_world = np.stack([np.eye(3) if skeleton.parents[i] < 0 else world[skeleton.parents[i]] for i in range(j)])
        self.neutral_local = neutral
        self.neutral_offsets = np.zeros((j, 3))
        for i, (kind, _) in enumerate(self.kinds):
            if kind in NEUTRAL_DEG:
                self.neutral_offsets[i] = np.deg2rad(NEUTRAL_DEG[kind])

    def limits(self) -> np.ndarray:
        """(J, 3, 2) radians: [lo, hi] of the absolute angles (neutral + offset) per joint."""
        out = np.zeros((self.skeleton.num_joints, 3, 2))
        for i, (kind, _) in enumerate(self.kinds):
            out[i] = np.deg2rad(np.asarray(JOINT_LIMITS_DEG.get(kind, ((-10, 10),) * 3), dtype=float))
        return out

    def to_local(self, angles: np.ndarray) -> np.ndarray:
        """angles (T, J, 3) absolute body-axis angles (radians) -> local rotmats (T, J, 3, 3)."""
        sides = np.array([side for _, side in self.kinds])
        g = compose_body_rotation(angles, sides)
        c = self.parent_world
        # C^T G C N per joint, all frames at once
        return np.swapaxes(c, -1, -2)[None] @ g @ (c @ self.neutral_local)[None]

    def from_local(self, rotmats: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`to_local`: (T, J, 3, 3) -> (T, J, 3) angles (radians)."""
        out = np.empty(rotmats.shape[:-2] + (3,))
        for i, (_, side) in enumerate(self.kinds):
            c = self.parent_world[i]
            g = c @ rotmats[..., i, :, :] @ self.neutral_local[i].T @ c.T
            out[..., i, :] = decompose_body_rotation(g, side)
        return out


def soft_limit(x: np.ndarray, lo: Any, hi: Any) -> np.ndarray:
    """Identity inside [lo+m, hi-m], exponential approach to the bound outside (C1).

    ``lo``/``hi`` broadcast against ``x`` (per-joint, per-angle limits)."""
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    m = np.minimum(0.1 * (hi - lo), np.deg2rad(8.0))
    top, bot = hi - m, lo + m
    y = np.where(x > top, hi - m * np.exp(-np.maximum(x - top, 0.0) / m), x)
    return np.where(x < bot, lo + m * np.exp(np.minimum(x - bot, 0.0) / m), y)


def _smoothstep(x: np.ndarray) -> np.ndarray:
    """Minimum-jerk ramp 0 -> 1 on [0, 1] (zero velocity and acceleration at both ends)."""
    x = np.clip(x, 0.0, 1.0)
    return x**3 * (10 - 15 * x + 6 * x**2)


class _Tracks:
    """Accumulates angle offsets (degrees) per joint over T frames."""

    def __init__(self, skeleton: Any, n: int) -> None:
        self.names = list(skeleton.names)
        self.index = {n: i for i, n in enumerate(self.names)}
        self.deg = np.zeros((n, len(self.names), 3))
        self.root = np.zeros((n, 3))

    def add(self, joint: str, comp: int, values: np.ndarray, frames: slice | None = None) -> None:
        sl = frames if frames is not None else slice(None)
        self.deg[sl, self.index[joint], comp] += values


def _beat_phase(u: np.ndarray) -> np.ndarray:
    """Time warp of one beat cycle, phi(u) with phi'(u) ~ u (1 - u) (1 + 3u).

    The loop speeds up, peaks at u ~ 0.62 (the stroke) and stops dead at u = 1 (the
    stress). Speed grows and decays linearly at the cycle ends, so the speed minimum
    between two cycles sits exactly on the stress even with sway added on top.
    """
    u = np.clip(u, 0.0, 1.0)
    return 1.2 * u**2 + 1.6 * u**3 - 1.8 * u**4


RAMP_UP_S, RAMP_DOWN_S = 0.8, 1.4


@dataclass
class Beat:
    time: float  # stroke end = stressed-syllable onset (s)
    hands: str  # "left" | "right" | "both"
    amplitude: float


def agent_motion(
    rng: np.random.Generator, tl: Timeline, rig: BodyRig, n_frames: int
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Agent motion of a whole session.

    Returns angles (T, J, 3) radians (absolute body-axis angles), root_pos (T, 3) metres and
    ground truth {"beats": [Beat...], "nods": [t...]}.
    """
    sk = rig.skeleton
    tr = _Tracks(sk, n_frames)
    t = np.arange(n_frames) / FPS
    _idle(rng, tr, t, tl)

    beats: list[Beat] = []
    agent_turns = [(s, e) for who, s, e in tl.turns if who == "agent"]
    for t0, t1 in agent_turns:
        stresses = [s for p in tl.phrases if p.speaker == "agent" and t0 - 1e-9 <= p.start <= t1
                    for s in p.syllables if s.stressed]
        if not stresses:
            continue
        times = [s.onset for s in stresses]
        # gesture-space posture: ramps up into the first stroke, down after the last. The
        # ramps are slow on purpose: their ends are speed minima too, and a slow approach
        # keeps them too shallow to count as motion beats away from any stress.
        up = _smoothstep((t - (times[0] - RAMP_UP_S)) / RAMP_UP_S)
        down = 1.0 - _smoothstep((t - (times[-1] + 0.2)) / RAMP_DOWN_S)
        g = np.minimum(up, down)
        posture_amp = rng.uniform(0.8, 1.15)
        for side in ("Left", "Right"):
            tr.add(f"{side}Shoulder", 0, 18 * posture_amp * g)
            tr.add(f"{side}Shoulder", 1, 8 * posture_amp * g)
            tr.add(f"{side}Shoulder", 2, -12 * g)
            tr.add(f"{side}Elbow", 0, 62 * posture_amp * g)
            tr.add(f"{side}Elbow", 2, 35 * g)  # forearms rotated palms-inward/up
        tr.add("Spine", 0, -2.5 * g)
        for k, s in enumerate(stresses):
            start = times[k - 1] if k > 0 else times[0] - 0.55
            if times[k] - start > 1.4:  # a long pause: hold, then a fresh preparation
                start = times[k] - 1.0
            hands = str(rng.choice(["right", "left", "both"], p=[0.45, 0.25, 0.3]))
            # louder stress -> bigger stroke; a short cycle gets a shorter excursion so the
            # hand speed stays human (peak ~2-3 m/s)
            amp = float(np.clip(s.amp / 0.3, 0.5, 1.4) * rng.uniform(0.85, 1.15))
            amp *= float(np.clip((times[k] - start) / 0.6, 0.4, 1.0))
            beats.append(Beat(times[k], hands, amp))
            _beat_cycle(tr, t, start, times[k], hands, amp, rng)

    nods = _listening(rng, tr, t, tl)
    return _finish(tr, rig), tr.root + sk.offsets[0], {"beats": beats, "nods": nods}


def _beat_cycle(tr: _Tracks, t: np.ndarray, t0: float, t1: float, hands: str, amp: float,
                rng: np.random.Generator) -> None:
    sel = (t > t0) & (t <= t1)
    if not sel.any():
        return
    phi = _beat_phase((t[sel] - t0) / (t1 - t0))
    # a circle in (lift, lateral) angle space: the hand rises and swings out slowly, then
    # strokes down and in fast, stopping on the stress. Constant curve speed keeps the
    # joint-speed profile single-humped, so the cycle has its only speed minima at the stresses.
    lift = 0.5 * (1.0 - np.cos(2 * np.pi * phi))
    lateral = 0.5 * np.sin(2 * np.pi * phi)
    sides = {"left": ["Left"], "right": ["Right"], "both": ["Left", "Right"]}[hands]
    lat_sign = float(rng.choice([-1.0, 1.0]))
    for side in ("Left", "Right"):
        # the idle hand moves along a little (sympathetic beat), so both arms stop together
        a = amp * (1.0 if side in sides else 0.25)
        # each moving joint gets a lift and a lateral angle of similar reach: the elbow
        # point moves by shoulder flexion + abduction, the hand by elbow lift + humeral twist
        tr.deg[sel, tr.index[f"{side}Shoulder"], 0] += 8 * a * lift
        tr.deg[sel, tr.index[f"{side}Shoulder"], 1] += 11 * a * lateral
        tr.deg[sel, tr.index[f"{side}Elbow"], 0] += 20 * a * lift
        tr.deg[sel, tr.index[f"{side}Shoulder"], 2] += 28 * a * lateral
        tr.deg[sel, tr.index[f"{side}Wrist"], 0] += -8 * a * lift
        tr.deg[sel, tr.index[f"{side}Wrist"], 1] += 9 * a * lateral
    # head and torso beat with the hands: a small lift before, landing on the stress
    tr.deg[sel, tr.index["Head"], 0] += 3.5 * amp * lift
    tr.deg[sel, tr.index["Head"], 1] += 3.5 * amp * lateral * lat_sign
    tr.deg[sel, tr.index["Neck"], 0] += 1.5 * amp * lift
    tr.deg[sel, tr.index["Neck"], 1] += 1.5 * amp * lateral * lat_sign
    tr.deg[sel, tr.index["Chest"], 0] += 1.2 * amp * lift
    tr.deg[sel, tr.index["Chest"], 1] += 1.2 * amp * lateral * lat_sign


def _idle(rng: np.random.Generator, tr: _Tracks, t: np.ndarray, tl: Timeline | None) -> None:
    """Breathing, postural sway and weight shift, always present (smooth sinusoids)."""
    def sine(freq: tuple[float, float], amp: float) -> np.ndarray:
        return amp * np.sin(2 * np.pi * rng.uniform(*freq) * t + rng.uniform(0, 2 * np.pi))

    breath = np.sin(2 * np.pi * rng.uniform(0.2, 0.3) * t + rng.uniform(0, 2 * np.pi))
    tr.add("UpperChest", 0, 1.0 * breath)
    tr.add("LeftCollar", 1, 0.8 * breath)
    tr.add("RightCollar", 1, 0.8 * breath)
    # listening sways more than speaking: the sway envelope follows the user's turns
    env = np.ones_like(t)
    if tl is not None:
        for who, s, e in tl.turns:
            if who == "user":
                env += 0.6 * (_smoothstep((t - s + 0.5) / 0.8) - _smoothstep((t - e) / 0.8))
    arm_env = np.ones_like(t)
    if tl is not None:
        for who, s, e in tl.turns:
            if who == "agent":
                arm_env -= _smoothstep((t - s + 1.0) / 0.8) - _smoothstep((t - e - 0.5) / 0.8)
                env -= 0.5 * (_smoothstep((t - s + 1.0) / 0.8) - _smoothstep((t - e - 0.5) / 0.8))
        arm_env = np.clip(arm_env, 0.0, 1.0)
        env = np.clip(env, 0.3, None)
    tr.add("Spine", 1, env * sine((0.12, 0.25), 1.5))
    tr.add("Spine", 2, env * sine((0.08, 0.2), 2.0))
    tr.add("Chest", 1, env * sine((0.15, 0.3), 0.8))
    tr.add("Head", 1, env * sine((0.1, 0.2), 2.0))
    tr.add("Head", 2, env * sine((0.05, 0.15), 4.0))
    tr.add("Neck", 0, sine((0.07, 0.15), 1.5))
    shift = sine((0.04, 0.09), 1.0)
    tr.root[:, 0] += 0.012 * shift  # weight shift from foot to foot (m)
    tr.add("Hips", 1, 1.2 * shift)
    for side, sign in (("Left", 1.0), ("Right", -1.0)):
        tr.add(f"{side}Hip", 1, -1.2 * shift * sign)
        tr.add(f"{side}Ankle", 1, 1.2 * shift * sign)
        # arm drift only while not gesturing (the beat posture replaces it)
        tr.add(f"{side}Shoulder", 0, arm_env * sine((0.1, 0.2), 1.5))
        tr.add(f"{side}Elbow", 0, arm_env * sine((0.1, 0.2), 2.0))


def _nod(tr: _Tracks, t: np.ndarray, bottom: float, depth: float, dur: float) -> None:
    """A head nod: down, reaching its lowest point at ``bottom``, and back up."""
    u = (t - (bottom - dur / 2)) / dur
    sel = (u > 0) & (u < 1)
    prof = np.sin(np.pi * u[sel]) ** 2  # 0 -> 1 at u = 0.5 -> 0, zero velocity at both ends
    tr.deg[sel, tr.index["Head"], 0] -= depth * prof
    tr.deg[sel, tr.index["Neck"], 0] -= 0.4 * depth * prof


def _listening(rng: np.random.Generator, tr: _Tracks, t: np.ndarray, tl: Timeline) -> list[float]:
    """Nods on the agent's own backchannels and after some user phrases."""
    nods: list[float] = []
    for b, who in zip(tl.backchannels, tl.backchannel_speaker, strict=True):
        if who == "agent":
            nods.append(b.onset)
    user_phrases = [p for p in tl.phrases if p.speaker == "user"]
    for p in user_phrases:
        if rng.random() < 0.5:
            cand = p.end + rng.uniform(0.15, 0.35)
            if all(abs(cand - n) > 0.8 for n in nods):
                nods.append(float(cand))
    nods.sort()
    for n in nods:
        _nod(tr, t, n, rng.uniform(6.0, 11.0), rng.uniform(0.45, 0.65))
    return nods


def _finish(tr: _Tracks, rig: BodyRig) -> np.ndarray:
    """Offsets (degrees) + neutral pose, soft-limited per joint -> absolute angles (radians)."""
    ang = np.deg2rad(tr.deg) + rig.neutral_offsets[None]
    lim = rig.limits()
    return soft_limit(ang, lim[None, :, :, 0], lim[None, :, :, 1])


# --------------------------------------------------------------------------------------
# corpus assembly
# --------------------------------------------------------------------------------------
SESSION_CLIPS = 6  # clips per conversation session (6 x 5 s = 30 s)
SPLIT_FRACTIONS = {"val": 0.1, "test": 0.1}


def motion_format() -> Any:
    """The MotionFormat of synthdyad (synthetic_skeleton, D = 24*3 + 6 = 78)."""
    from proact.motion.representation import MotionFormat
    from proact.motion.skeleton import synthetic_skeleton

    return MotionFormat(synthetic_skeleton(), "synthdyad")


def angles_to_vectors(rig: BodyRig, angles: np.ndarray, root_pos: np.ndarray, fmt: Any) -> np.ndarray:
    """(T, J, 3) body-axis angles + (T, 3) root -> (T, D) motion vectors (float32)."""
    from proact.motion.representation import rotmat_to_expmap

    # every synthdyad rotation stays well below pi from the T-pose, so the exp-maps are
    # continuous in time without unwrapping
    expmap = rotmat_to_expmap(rig.to_local(angles))
    return np.asarray(fmt.encode(expmap, root_pos), dtype=np.float32)


def vectors_to_angles(rig: BodyRig, x: np.ndarray, fmt: Any) -> np.ndarray:
    """(T, D) motion vectors -> (T, J, 3) body-axis angles (radians), e.g. for limit checks."""
    rot, _ = fmt.decode_rotmats(np.asarray(x, dtype=np.float64))
    return rig.from_local(rot)


def split_of_session(k: int, n_sessions: int) -> str:
    """Whole sessions go to one split (no conversation straddles train and test): the
    last ~10% of sessions are test, the ~10% before them val."""
    n_test = max(1, int(round(SPLIT_FRACTIONS["test"] * n_sessions))) if n_sessions >= 3 else 0
    n_val = max(1, int(round(SPLIT_FRACTIONS["val"] * n_sessions))) if n_sessions >= 3 else 0
    if k >= n_sessions - n_test:
        return "test"
    if k >= n_sessions - n_test - n_val:
        return "val"
    return "train"


@dataclass
class Session:
    """One synthesised conversation before it is cut into clips."""

    index: int
    timeline: Timeline
    audio: np.ndarray  # (2, N) agent, user at SR
    vectors: np.ndarray  # (T, D)
    truth: dict[str, Any]


def make_session(seed: int, index: int, n_clips: int = SESSION_CLIPS, rig: BodyRig | None = None,
                 fmt: Any | None = None) -> Session:
    """Session ``index`` of the corpus with ``seed``: independent of how many sessions
    are made, so a larger corpus starts with the same sessions as a smaller one."""
    fmt = fmt or motion_format()
    rig = rig or BodyRig(fmt.skeleton)
    rng = np.random.default_rng([int(seed), 0x5D1AD, int(index)])
    duration = n_clips * CLIP_S
    tl = make_timeline(rng, duration)
    audio = synth_audio(rng, tl)
    n_frames = n_clips * CLIP_LEN
    angles, root, truth = agent_motion(rng, tl, rig, n_frames)
    return Session(index, tl, audio, angles_to_vectors(rig, angles, root, fmt), truth)


def _in(t: float, lo: float, hi: float) -> bool:
    return lo <= t < hi


def clip_truth(sess: Session, k: int) -> dict[str, Any]:
    """Ground truth of clip ``k`` of a session, times in seconds from the clip start."""
    lo, hi = k * CLIP_S, (k + 1) * CLIP_S
    tl = sess.timeline

    def rel(ts: Any) -> list[float]:
        return [round(float(t) - lo, 4) for t in ts if _in(float(t), lo, hi)]

    turns = [[who, round(max(s, lo) - lo, 4), round(min(e, hi) - lo, 4)] for who, s, e in tl.turns if e > lo and s < hi]
    return {
        "session": sess.index,
        "offset_s": round(lo, 4),
        "turns": turns,
        "stresses_agent": rel(tl.stresses("agent")),
        "stresses_user": rel(tl.stresses("user")),
        "syllables_agent": rel([s.onset for s in tl.syllables("agent", include_backchannels=False)]),
        "syllables_user": rel([s.onset for s in tl.syllables("user", include_backchannels=False)]),
        "backchannels": [[who, round(b.onset - lo, 4)] for b, who in zip(tl.backchannels, tl.backchannel_speaker, strict=True)
                         if _in(b.onset, lo, hi)],
        "beats": [[round(b.time - lo, 4), b.hands, round(b.amplitude, 3)] for b in sess.truth["beats"] if _in(b.time, lo, hi)],
        "nods": rel(sess.truth["nods"]),
        "gesture": None,
    }


def session_clips(sess: Session, split: str, features: Any) -> list[Any]:
    """Cut a session into 5 s clips with features from the whole session (so the first
    frames of a clip see the audio context before it, as in a continuous recording)."""
    from proact.data.clips import Clip

    fa = features(sess.audio[0], SR)
    fu = features(sess.audio[1], SR)
    n = sess.vectors.shape[0] // CLIP_LEN
    out = []
    for k in range(n):
        sl = slice(k * CLIP_LEN, (k + 1) * CLIP_LEN)
        out.append(Clip(f"s{sess.index:04d}_c{k}", split, sess.vectors[sl], fa[sl], fu[sl], meta=clip_truth(sess, k)))
    return out


def clip_audio(seed: int, clip_id: str) -> np.ndarray:
    """Regenerate the two-channel waveform (2, 5 s * SR) of an audio-motion clip.

    The corpus stores features only; the waveform is deterministic from (seed, session), so
    any clip's audio can be rebuilt for listening or for an MP4 render (``s0003_c2`` is
    clip 2 of session 3)."""
    try:
        sess, clip = clip_id.split("_c")
        index, k = int(sess.lstrip("s")), int(clip)
    except ValueError:
        raise ValueError(f"not a synthdyad audio clip id: {clip_id!r} (expected like 's0003_c2')") from None
    if not 0 <= k < SESSION_CLIPS:
        raise ValueError(f"{clip_id!r}: clip index must be < {SESSION_CLIPS}")
    rng = np.random.default_rng([int(seed), 0x5D1AD, index])
    tl = make_timeline(rng, SESSION_CLIPS * CLIP_S)  # same draws, same order as make_session
    audio = synth_audio(rng, tl)
    n = int(round(CLIP_S * SR))
    return audio[:, k * n : (k + 1) * n]


def build_synthdyad(
    root: Any,
    seed: int = 0,
    n_clips: int = 200,
    n_export: int = 3,
    progress: bool = True,
) -> dict[str, Any]:
    """Generate the audio-motion corpus into ``root`` (clip layout of proact.data.clips).

    Also writes ``<root>/export/<clip>.bvh`` and ``<clip>.wav`` (2 channels: agent, user,
    16-bit PCM at 24 kHz) for the first ``n_export`` test clips. Returns the manifest.
    """
    from pathlib import Path

    from tqdm.auto import tqdm

    from proact.audio.features import extract_features, write_wav
    from proact.data.bvh import vectors_to_bvh, write_bvh
    from proact.data.clips import write_clips

    root = Path(root)
    fmt = motion_format()
    rig = BodyRig(fmt.skeleton)
    n_sessions = -(-int(n_clips) // SESSION_CLIPS)
    clips: list[Any] = []
    exports: list[tuple[Any, Session, int]] = []
    for k in tqdm(range(n_sessions), desc="synthdyad sessions", disable=not progress):
        split = split_of_session(k, n_sessions)
        sess = make_session(seed, k, rig=rig, fmt=fmt)
        for i, c in enumerate(session_clips(sess, split, extract_features)):
            if len(clips) < n_clips:
                clips.append(c)
                if split == "test" and len(exports) < n_export:
                    exports.append((c, sess, i))
    config = {"corpus": "synthdyad", "seed": int(seed), "n_clips": int(n_clips), "sr": SR,
              "session_clips": SESSION_CLIPS, "generator_version": GENERATOR_VERSION}
    manifest = write_clips(root, clips, corpus="synthdyad", motion_format=fmt.to_dict(), config=config,
                           extra={"audio_sr": SR, "export": [c.clip_id for c, _, _ in exports]})
    exp = root / "export"
    exp.mkdir(exist_ok=True)
    for c, sess, i in exports:
        write_bvh(exp / f"{c.clip_id}.bvh", vectors_to_bvh(c.motion, fmt))
        n0, n1 = int(i * CLIP_S * SR), int((i + 1) * CLIP_S * SR)
        write_wav(exp / f"{c.clip_id}.wav", sess.audio[:, n0:n1], SR)
    return manifest


GENERATOR_VERSION = 5
"""Bumped whenever the generator's output changes, so cached corpora are regenerated."""


# --------------------------------------------------------------------------------------
# semantic gestures (text-motion corpus)
# --------------------------------------------------------------------------------------
# joint references in gesture definitions: "A.<Joint>" = the active arm's side,
# "O.<Joint>" = the other side, "B.<Joint>" = both sides, plain names = centre joints.
Pose = dict[str, tuple[float, float, float]]


@dataclass(frozen=True)
class Osc:
    """Repeated movement on one angle: ``shape`` "sin" (+-amp) or "pulse" (0 -> amp -> 0)."""

    joint: str
    comp: int
    amp: float  # degrees
    window: tuple[float, float]  # fraction of the gesture's duration
    shape: str = "pulse"
    cycles: int | None = None  # None: the gesture's drawn repetition count


@dataclass(frozen=True)
class GestureSpec:
    name: str
    duration: float  # seconds at speed 1
    keys: tuple[tuple[float, Pose], ...]  # (phase in [0, 1], pose offsets in degrees)
    osc: tuple[Osc, ...] = ()
    sided: bool = False  # performed by one arm whose side is drawn per instance
    side: str | None = None  # fixed active side ("left"/"right") for one-armed, directional gestures
    reps: tuple[int, int] = (1, 1)  # inclusive range of repetitions for Osc(cycles=None)
    captions: dict[str, tuple[str, ...]] = field(default_factory=dict)


def _hold(t0: float, t1: float, pose: Pose) -> tuple[tuple[float, Pose], ...]:
    return ((t0, pose), (t1, pose))


_WAVE: Pose = {"A.Collar": (0, 8, 0), "A.Shoulder": (10, 65, 85), "A.Elbow": (100, 0, 0)}
# pointing straightens the elbow and finger segment (the neutral pose bends both by 12)
_POINT_SIDE: Pose = {"A.Shoulder": (30, 80, 0), "A.Elbow": (-10, 0, 0), "A.Hand": (-10, 0, 0),
                     "Head": (0, 0, 25), "Chest": (0, 0, 6)}
_WELCOME: Pose = {"B.Shoulder": (30, 35, 45), "B.Elbow": (75, 0, 60), "B.Wrist": (-15, 0, 0),
                  "Spine": (4, 0, 0), "Head": (6, 0, 0)}
_SHRUG: Pose = {"B.Collar": (0, 20, 0), "B.Shoulder": (5, 20, 50), "B.Elbow": (85, 0, 70),
                "B.Wrist": (-20, 0, 0), "Head": (0, 12, 0), "Neck": (0, 5, 0)}
_THUMB: Pose = {"A.Shoulder": (40, 15, -10), "A.Elbow": (95, 0, -40), "A.Hand": (65, 0, 0)}
_BECKON: Pose = {"A.Shoulder": (40, 10, 0), "A.Elbow": (80, 0, 70), "A.Wrist": (10, 0, 0)}
_STOP: Pose = {"A.Shoulder": (70, 10, 0), "A.Elbow": (25, 0, 0), "A.Wrist": (-60, 0, 0),
               "A.Hand": (-8, 0, 0), "Spine": (-3, 0, 0)}
_CHEST: Pose = {"A.Shoulder": (22, -10, -60), "A.Elbow": (100, 0, 0), "A.Wrist": (10, 0, 0),
                "Head": (-8, 0, 0), "UpperChest": (-3, 0, 0)}
_RAISE: Pose = {"B.Shoulder": (150, 25, 0), "B.Elbow": (25, 0, 0), "B.Collar": (0, 10, 0), "Head": (10, 0, 0)}
_CLAP: Pose = {"B.Shoulder": (40, 25, -25), "B.Elbow": (75, 0, 20)}
_BOW: Pose = {"Spine": (-18, 0, 0), "Chest": (-12, 0, 0), "UpperChest": (-8, 0, 0), "Neck": (-12, 0, 0),
              "Head": (-10, 0, 0), "B.Shoulder": (8, 0, 0)}
_CHIN: Pose = {"A.Shoulder": (35, -5, -35), "A.Elbow": (135, 0, 0), "A.Wrist": (-10, 0, 0), "A.Hand": (40, 0, 0),
               "Head": (-6, -8, 0), "O.Shoulder": (10, -10, -40), "O.Elbow": (80, 0, 0)}
_POINT_FWD: Pose = {"A.Shoulder": (82, 5, 0), "A.Elbow": (-10, 0, 0), "A.Hand": (-10, 0, 0), "Head": (-4, 0, 0)}

# Captions: per kind several paraphrases; the third (index HELD_OUT_PARAPHRASE) of each kind
# is held out of training (val/test clips use it) so text generalisation can be measured on
# unseen wording. The first three are written here, more train ones in _MORE_TRAIN_CAPTIONS.
# {side} -> "left"/"right", {hand} -> "left hand"/"right hand".
CAPTION_KINDS = ("intent", "pose", "motion")
HELD_OUT_PARAPHRASE = 2

GESTURES: dict[str, GestureSpec] = {g.name: g for g in [
    GestureSpec("wave", 2.6, _hold(0.22, 0.8, _WAVE),
                (Osc("A.Elbow", 0, 18, (0.25, 0.78), "sin"),), sided=True, reps=(2, 4), captions={
        "intent": ("Greet someone warmly by waving hello.", "Say hi to a person with a friendly wave.",
                   "Welcome the visitor with a cheerful hello wave."),
        "pose": ("The {side} arm is raised to the side with the forearm upright and the palm facing out.",
                 "One hand, the {side} one, is held up beside the head with the elbow bent.",
                 "The {side} hand is lifted high, elbow out, palm turned forward."),
        "motion": ("The {hand} swings side to side several times, then drops back down.",
                   "The raised {side} forearm rocks back and forth a few times before lowering.",
                   "Waving the {hand} repeatedly from side to side, then resting the arm.")}),
    GestureSpec("nod", 1.6, (), (Osc("Head", 0, -14, (0.1, 0.9)), Osc("Neck", 0, -5, (0.1, 0.9))),
                reps=(2, 3), captions={
        "intent": ("Agree with what was just said.", "Show that you understand and approve.",
                   "Signal yes without saying a word."),
        "pose": ("The head tips forward with the chin dropping toward the chest.",
                 "The body stays still while the head bows slightly forward.",
                 "Arms relaxed at the sides, the chin lowered a little."),
        "motion": ("The head moves down and up a few times in a quick nod.",
                   "Nodding repeatedly, the head bobs gently downward and back.",
                   "A short series of downward head dips, returning upright each time.")}),
    GestureSpec("head_shake", 1.8, (), (Osc("Head", 2, 22, (0.1, 0.9), "sin"), Osc("Neck", 2, 8, (0.1, 0.9), "sin")),
                reps=(2, 4), captions={
        "intent": ("Disagree or say no.", "Refuse the suggestion politely.",
                   "Make clear that the answer is negative."),
        "pose": ("The head turns to one side while the shoulders stay square.",
                 "The face points alternately left and right with the body still.",
                 "Arms hang at the sides while the head is rotated sideways."),
        "motion": ("The head turns left and right several times.",
                   "Shaking the head from side to side, then facing forward again.",
                   "A repeated sideways swivel of the head that settles back to the centre.")}),
    GestureSpec("point_left", 2.4, _hold(0.3, 0.75, _POINT_SIDE), side="left", captions={
        "intent": ("Direct attention to something on the left.", "Show the person where to go: over to the left.",
                   "Indicate the object located to your left side."),
        "pose": ("The left arm is stretched straight out to the side at shoulder height.",
                 "Left arm extended horizontally with the head turned the same way.",
                 "An outstretched left arm aims sideways while the gaze follows it."),
        "motion": ("The left arm lifts out sideways, holds the point, and comes back down.",
                   "Raising the left arm to point leftward, pausing, then lowering it.",
                   "A sweep of the left arm out to the side that stops, points, and returns.")}),
    GestureSpec("point_right", 2.4, _hold(0.3, 0.75, _POINT_SIDE), side="right", captions={
        "intent": ("Direct attention to something on the right.", "Show the person where to go: over to the right.",
                   "Indicate the object located to your right side."),
        "pose": ("The right arm is stretched straight out to the side at shoulder height.",
                 "Right arm extended horizontally with the head turned the same way.",
                 "An outstretched right arm aims sideways while the gaze follows it."),
        "motion": ("The right arm lifts out sideways, holds the point, and comes back down.",
                   "Raising the right arm to point rightward, pausing, then lowering it.",
                   "A sweep of the right arm out to the side that stops, points, and returns.")}),
    GestureSpec("palms_up_welcome", 2.6, _hold(0.3, 0.75, _WELCOME), captions={
        "intent": ("Invite the person in with an open, welcoming gesture.",
                   "Show openness and make the guest feel welcome.",
                   "Offer a friendly invitation to come closer or join."),
        "pose": ("Both forearms are held forward with the palms facing up and the arms slightly spread.",
                 "Arms open in front of the body, elbows bent, hands turned upward.",
                 "Both hands presented palm up at waist height, arms apart."),
        "motion": ("Both arms open outward and upward, hold, and then relax down.",
                   "The hands spread apart, palms rising, before settling back.",
                   "Opening both arms in a broad offering motion and lowering them again.")}),
    GestureSpec("shrug", 2.0, _hold(0.35, 0.6, _SHRUG), captions={
        "intent": ("Express uncertainty: you do not know.", "Show that it does not matter or that you have no idea.",
                   "Convey doubt about the answer."),
        "pose": ("Shoulders are pulled up, forearms out to the sides, palms up, head tilted.",
                 "Raised shoulders with the elbows bent and hands turned open.",
                 "Both palms face up beside the hips while the shoulders lift toward the ears."),
        "motion": ("The shoulders rise quickly with the palms turning up, then drop.",
                   "A brief lift of both shoulders and open hands before relaxing.",
                   "Shoulders go up and come down again while the hands flip open.")}),
    GestureSpec("thumbs_up", 2.2, _hold(0.3, 0.75, _THUMB), (Osc("A.Shoulder", 0, 10, (0.38, 0.62)),),
                sided=True, captions={
        "intent": ("Approve: signal that everything is good.", "Give positive feedback to say well done.",
                   "Show that you like the idea."),
        "pose": ("The {hand} is raised in front of the chest, closed in a fist with the elbow bent.",
                 "A fist held up at chest height by the {side} arm.",
                 "The {side} forearm is upright in front of the body, hand clenched."),
        "motion": ("The {side} arm lifts the fist forward, gives a small push, and lowers.",
                   "Raising the {hand} into a thumbs-up with a short forward jab, then dropping it.",
                   "The clenched {hand} comes up, pumps once, and returns to the side.")}),
    GestureSpec("beckon", 2.6, _hold(0.25, 0.8, _BECKON),
                (Osc("A.Hand", 0, 45, (0.28, 0.78)), Osc("A.Wrist", 0, 20, (0.28, 0.78))), sided=True, reps=(2, 4),
                captions={
        "intent": ("Ask the person to come over here.", "Call someone closer without speaking.",
                   "Invite the listener to approach."),
        "pose": ("The {side} arm reaches forward with the palm up and the elbow bent.",
                 "The {hand} is held out in front, palm turned toward the sky.",
                 "The {side} forearm points ahead, hand open and facing upward."),
        "motion": ("The fingers of the {hand} curl in toward the body several times.",
                   "The {hand} repeatedly flicks inward in a come-here motion.",
                   "Curling the {side} hand back and forth toward oneself a few times.")}),
    GestureSpec("stop_palm", 2.2, _hold(0.25, 0.75, _STOP), (Osc("A.Shoulder", 0, 6, (0.25, 0.45)),),
                sided=True, captions={
        "intent": ("Tell the person to stop or wait.", "Ask someone to hold on for a moment.",
                   "Halt the other person firmly but politely."),
        "pose": ("The {side} arm is extended forward with the palm facing outward.",
                 "The {hand} is held up in front like a barrier, fingers pointing up.",
                 "An outstretched {side} arm shows a flat, vertical palm."),
        "motion": ("The {side} arm pushes forward, holds the palm out, and withdraws.",
                   "Thrusting the {hand} forward into a stop sign and keeping it there briefly.",
                   "The {side} palm moves out toward the listener, pauses, then comes back.")}),
    GestureSpec("hand_on_chest", 2.6, _hold(0.35, 0.75, _CHEST), sided=True, captions={
        "intent": ("Express sincerity or gratitude.", "Show that you mean it from the heart.",
                   "Refer to yourself humbly."),
        "pose": ("The {hand} rests flat on the chest with the head slightly bowed.",
                 "The {side} forearm is folded across the body, palm on the heart.",
                 "One hand, the {side}, is pressed against the upper chest."),
        "motion": ("The {hand} moves up to the chest, stays there, and lowers.",
                   "Bringing the {side} palm onto the heart and holding it a moment.",
                   "The {side} arm folds in until the hand touches the chest, then returns.")}),
    GestureSpec("raise_both_hands", 2.4, _hold(0.35, 0.7, _RAISE), captions={
        "intent": ("Celebrate a success with excitement.", "Cheer because something great happened.",
                   "Show triumph and joy."),
        "pose": ("Both arms are lifted high above the head, elbows nearly straight.",
                 "The two hands are up over the head, head tipped back slightly.",
                 "Arms raised overhead in a wide V."),
        "motion": ("Both arms swing up above the head, hold, and come back down.",
                   "Lifting the two hands high in the air and lowering them again.",
                   "An upward sweep of both arms to full height before dropping.")}),
    GestureSpec("clap", 2.4, _hold(0.25, 0.8, _CLAP), (Osc("B.Shoulder", 1, -22, (0.28, 0.8)),), reps=(3, 5),
                captions={
        "intent": ("Applaud to show appreciation.", "Congratulate someone with applause.",
                   "Cheer the performance enthusiastically."),
        "pose": ("Both hands are held together in front of the chest with the elbows bent.",
                 "Forearms forward and palms meeting at the centre of the body.",
                 "Two hands in front of the torso, close together."),
        "motion": ("The hands come together and apart several times.",
                   "Clapping repeatedly in front of the chest, then lowering the arms.",
                   "A quick series of hand meetings at the midline before resting.")}),
    GestureSpec("bow", 2.6, _hold(0.4, 0.6, _BOW), captions={
        "intent": ("Greet respectfully with a bow.", "Show polite respect or thanks.",
                   "Acknowledge the person formally."),
        "pose": ("The upper body is bent forward from the waist with the head lowered.",
                 "Torso tilted forward, arms hanging, eyes down.",
                 "Leaning forward at the hips with the neck bowed."),
        "motion": ("The torso bends forward, pauses, and straightens up again.",
                   "Bowing slowly from the waist and returning upright.",
                   "A forward dip of the whole upper body followed by rising back.")}),
    GestureSpec("hand_to_chin", 2.8, _hold(0.35, 0.8, _CHIN), sided=True, captions={
        "intent": ("Show that you are thinking it over.", "Look thoughtful while considering the question.",
                   "Express that you are pondering."),
        "pose": ("The {hand} is raised to the chin, the other arm across the body, head tilted.",
                 "The {side} fingers touch the chin while the opposite arm supports the elbow.",
                 "A pensive stance with the {side} hand at the jaw."),
        "motion": ("The {hand} rises to the chin and stays there as the head tilts, then lowers.",
                   "Bringing the {side} hand up to the face and holding a thinking pose.",
                   "The {side} arm folds up toward the chin, rests, and drops.")}),
    GestureSpec("point_forward", 2.2, _hold(0.3, 0.75, _POINT_FWD), sided=True, captions={
        "intent": ("Point out the person or thing right in front.", "Indicate the listener directly: you.",
                   "Draw attention to something straight ahead."),
        "pose": ("The {side} arm is extended straight forward at shoulder height.",
                 "The {hand} points ahead with the elbow straight.",
                 "An outstretched {side} arm aims directly forward."),
        "motion": ("The {side} arm rises forward to point and then returns.",
                   "Lifting the {hand} ahead into a point, holding, and lowering it.",
                   "A forward reach of the {side} arm that stops, points, and comes back.")}),
]}


# More train paraphrases per gesture and kind (appended after the first three, so index
# HELD_OUT_PARAPHRASE still names the held-out one). Two train wordings per kind left the
# text side under-determined: a linear probe on pooled MiniLM features, fitted on them, put
# only half of the held-out captions on the right gesture. Written independently of the
# held-out wordings; tests/test_synthetic_text.py checks that no train caption shares a
# four-word run with a held-out one of the same gesture.
_MORE_TRAIN_CAPTIONS: dict[str, dict[str, tuple[str, ...]]] = {
    "wave": {
        "intent": ("Wave to someone to say hello.", "Catch a friend's eye from across the room with a greeting.",
                   "Say goodbye with a wave of the hand."),
        "pose": ("The {side} upper arm is out to the side and the {side} forearm points up.",
                 "A raised {hand} beside the shoulder, open palm toward the listener.",
                 "The {side} elbow is bent at a right angle with the hand above it."),
        "motion": ("The {hand} goes up and sways left and right in a greeting wave.",
                   "Lifting the {side} arm and flapping the open hand a few times before lowering it.",
                   "The {side} forearm pivots at the elbow back and forth, then the arm comes down.")},
    "nod": {
        "intent": ("Say yes.", "Confirm that you are following along.", "Acknowledge the point with agreement."),
        "pose": ("The head is inclined downward, the rest of the body upright.",
                 "A slight forward tilt of the head only.",
                 "The neck bends so the face looks a bit toward the floor."),
        "motion": ("Nodding the head up and down.", "The chin dips and rises two or three times.",
                   "The head bobs forward and back in agreement.")},
    "head_shake": {
        "intent": ("Say no.", "Express disagreement with the idea.", "Reject the offer."),
        "pose": ("The head is turned away to the side, torso facing forward.",
                 "The face looks over one shoulder while the body stays still.",
                 "Only the head is twisted to the side."),
        "motion": ("Shaking the head no.", "The head rotates from left to right and back several times.",
                   "The face turns side to side repeatedly, then stops facing ahead.")},
    "point_left": {
        "intent": ("Point to the left.", "Tell them the exit is on the left.", "Show the way: to the left."),
        "pose": ("The left arm points out to the side, level with the shoulder.",
                 "Left arm straight and raised horizontally, pointing left.",
                 "The head looks left along the extended left arm."),
        "motion": ("Pointing to the left with the left arm, then dropping it.",
                   "The left hand rises to point leftward and then lowers.",
                   "Extending the left arm sideways to point and bringing it back down.")},
    "point_right": {
        "intent": ("Point to the right.", "Tell them the exit is on the right.", "Show the way: to the right."),
        "pose": ("The right arm points out to the side, level with the shoulder.",
                 "Right arm straight and raised horizontally, pointing right.",
                 "The head looks right along the extended right arm."),
        "motion": ("Pointing to the right with the right arm, then dropping it.",
                   "The right hand rises to point rightward and then lowers.",
                   "Extending the right arm sideways to point and bringing it back down.")},
    "palms_up_welcome": {
        "intent": ("Welcome someone with open arms.", "Make the person feel at home.",
                   "Gesture that everyone is welcome here."),
        "pose": ("Open arms in front, both palms facing the ceiling.",
                 "The forearms are spread forward and outward with upturned hands.",
                 "Both elbows bent and the open hands held out to the sides, palms up."),
        "motion": ("The arms spread open in welcome and then come down.",
                   "Both hands move outward with the palms up, pause, and drop.",
                   "Spreading the arms wide with open palms before relaxing them.")},
    "shrug": {
        "intent": ("Say I don't know.", "Show that you are not sure.", "Admit that you have no clue."),
        "pose": ("Shoulders raised, elbows bent, hands open at the sides.",
                 "A shrugging posture with the head tilted and palms up.",
                 "The shoulders are hunched up and the forearms are turned out."),
        "motion": ("Shrugging the shoulders with open hands.",
                   "Both shoulders lift briefly and fall, palms turning upward.",
                   "A quick shrug: shoulders up, hands out, then back down.")},
    "thumbs_up": {
        "intent": ("Give a thumbs up.", "Tell them it looks great.", "Signal approval and encouragement."),
        "pose": ("The {hand} makes a fist with the thumb pointing up at chest level.",
                 "A thumbs-up held up before the torso by the {side} arm.",
                 "The {side} elbow is bent and the closed hand is raised before the chest."),
        "motion": ("The {side} arm raises a thumbs-up, pushes it forward slightly, and drops.",
                   "Lifting the {side} fist with the thumb up and lowering it again.",
                   "A thumbs-up with the {hand} that is shown briefly and then taken down.")},
    "beckon": {
        "intent": ("Wave the person over.", "Tell someone to come closer.", "Summon the other person to you."),
        "pose": ("The {side} elbow is bent with the open hand extended forward, palm up.",
                 "The {hand} is stretched out toward the listener with the palm facing up.",
                 "An upturned {hand} reaches out in front of the body."),
        "motion": ("The {hand} waves toward the body in a come-here gesture.",
                   "Beckoning with the {hand}: the fingers fold inward repeatedly.",
                   "The {side} wrist bends inward again and again to call someone over.")},
    "stop_palm": {
        "intent": ("Say stop.", "Ask them to pause and wait.", "Signal the person to stay where they are."),
        "pose": ("The {hand} is raised forward, palm toward the listener like a stop sign.",
                 "The {side} arm reaches out in front with the hand upright and open.",
                 "A raised {side} palm faces forward at arm's length."),
        "motion": ("The {hand} pushes out in a stop gesture and is pulled back.",
                   "Extending the {side} arm forward to show the palm, holding, then lowering it.",
                   "The {side} hand goes up and forward to signal stop before returning.")},
    "hand_on_chest": {
        "intent": ("Say thank you sincerely.", "Show that you are touched.",
                   "Show that you are speaking about yourself."),
        "pose": ("The {side} palm lies over the heart.",
                 "The {hand} is placed on the chest, elbow bent across the body.",
                 "With the head slightly lowered, the {hand} covers the heart."),
        "motion": ("Placing the {hand} on the chest and then taking it away.",
                   "The {hand} comes to rest over the heart for a moment before dropping.",
                   "Laying the {side} palm on the chest, holding it, and lowering the arm.")},
    "raise_both_hands": {
        "intent": ("Celebrate a win.", "Express excitement about great news.", "React with delight to a victory."),
        "pose": ("Both hands held up high above the head.", "The two arms stretch straight up toward the sky.",
                 "Hands up in the air, arms extended upward."),
        "motion": ("Throwing both arms up in celebration and bringing them down.",
                   "The hands shoot up over the head, stay, and lower.",
                   "Raising both arms high and then letting them fall back.")},
    "clap": {
        "intent": ("Clap your hands.", "Give a round of applause.", "Show appreciation for the talk by clapping."),
        "pose": ("The palms touch in front of the body.", "Both hands meet at chest height, elbows bent.",
                 "Hands joined together before the chest."),
        "motion": ("Clapping the hands several times.", "The palms strike together repeatedly in front of the chest.",
                   "Both hands clap three or four times, then drop.")},
    "bow": {
        "intent": ("Bow to the audience.", "Thank the audience with a respectful bow.", "Show deference to the guest."),
        "pose": ("The trunk is tipped forward, head down.", "The body is folded forward at the waist in a bow.",
                 "Upper body inclined forward, gaze to the floor."),
        "motion": ("Bending the torso forward in a bow and then standing up straight.",
                   "The upper body lowers forward, holds, and comes back up.",
                   "The chest tips toward the ground and then lifts again.")},
    "hand_to_chin": {
        "intent": ("Think about the question.", "Consider the options carefully.",
                   "Show that you need a moment to think."),
        "pose": ("The {hand} touches the chin, the other arm folded under it.",
                 "A thinking pose: chin resting on the {hand}.",
                 "The {side} elbow is bent upward so the fingers reach the chin."),
        "motion": ("Raising the {hand} to the chin and holding it there while thinking.",
                   "The {hand} moves to the chin, stays a while, and goes back down.",
                   "Lifting the {side} hand to touch the chin, then lowering it.")},
    "point_forward": {
        "intent": ("Point at the person in front of you.", "Point at the screen ahead.",
                   "Single out the listener: it is your turn."),
        "pose": ("The {hand} points straight ahead at shoulder level.",
                 "The {side} arm is raised in front of the body, pointing forward.",
                 "The {side} index finger points to the front with the arm extended."),
        "motion": ("The {side} arm lifts to point ahead, then drops.",
                   "Pointing forward with the {hand} and lowering it again.",
                   "Raising the {side} arm straight out in front to point, then bringing it back.")},
}
GESTURES = {name: replace(spec, captions={k: (*spec.captions[k], *_MORE_TRAIN_CAPTIONS[name][k]) for k in CAPTION_KINDS})
            for name, spec in GESTURES.items()}

def gesture_captions(name: str, side: str | None, heldout: bool) -> list[str]:
    """Captions of one gesture instance: the train paraphrases of every kind, or the
    held-out one of every kind. ``side`` fills {side}/{hand} for one-armed gestures."""
    spec = GESTURES[name]
    side = side or spec.side or "right"
    out = []
    for kind in CAPTION_KINDS:
        texts = spec.captions[kind]
        chosen = [texts[HELD_OUT_PARAPHRASE]] if heldout else [t for i, t in enumerate(texts) if i != HELD_OUT_PARAPHRASE]
        out += [t.format(side=side, hand=f"{side} hand") for t in chosen]
    return out


def _resolve(ref: str, side: str) -> list[tuple[str, bool]]:
    """Joint reference -> [(joint name, mirrored)] for an active side."""
    act, oth = ("Left", "Right") if side == "left" else ("Right", "Left")
    if ref.startswith("A."):
        return [(act + ref[2:], False)]
    if ref.startswith("O."):
        return [(oth + ref[2:], False)]
    if ref.startswith("B."):
        return [("Left" + ref[2:], False), ("Right" + ref[2:], False)]
    # a centre joint: a right-handed instance is the mirror image, so roll and yaw flip
    return [(ref, side == "right")]


def render_gesture(tr: _Tracks, spec: GestureSpec, f0: int, n: int, side: str, amp: float, reps: int) -> None:
    """Add one gesture instance over frames [f0, f0 + n) to the tracks (degrees)."""
    p = (np.arange(n) + 0.5) / n
    sl = slice(f0, f0 + n)
    keys: list[tuple[float, Pose]] = [(0.0, {}), *spec.keys, (1.0, {})]
    refs = sorted({r for _, pose in keys for r in pose})
    for ref in refs:
        vals = np.array([pose.get(ref, (0.0, 0.0, 0.0)) for _, pose in keys], dtype=float)
        times = np.array([k for k, _ in keys])
        curve = np.zeros((n, 3))
        for i in range(len(keys) - 1):
            seg = (p >= times[i]) & (p < times[i + 1])
            w = _smoothstep((p[seg] - times[i]) / max(times[i + 1] - times[i], 1e-6))[:, None]
            curve[seg] = vals[i] + w * (vals[i + 1] - vals[i])
        for joint, mirrored in _resolve(ref, side):
            c = curve * amp
            if mirrored:
                c = c * np.array([1.0, -1.0, -1.0])
            tr.deg[sl, tr.index[joint]] += c
    for o in spec.osc:
        v = (p - o.window[0]) / (o.window[1] - o.window[0])
        inside = (v > 0) & (v < 1)
        cycles = o.cycles or reps
        wave = np.zeros(n)
        if o.shape == "sin":
            wave[inside] = np.sin(2 * np.pi * cycles * v[inside]) * np.sin(np.pi * v[inside]) ** 2
        else:
            wave[inside] = 0.5 * (1.0 - np.cos(2 * np.pi * cycles * v[inside]))
        for joint, mirrored in _resolve(o.joint, side):
            sign = -1.0 if mirrored and o.comp in (1, 2) else 1.0
            tr.deg[sl, tr.index[joint], o.comp] += sign * amp * o.amp * wave


def make_gesture_clip(seed: int, index: int, name: str, rig: BodyRig, fmt: Any) -> tuple[np.ndarray, dict[str, Any]]:
    """One 150-frame text-motion clip: idle motion with one instance of gesture ``name``.

    Random variation: speed (0.75-1.3x), amplitude (0.8-1.15x), side for one-armed
    gestures, repetition count, onset. Returns (vectors (150, D), ground truth).
    """
    spec = GESTURES[name]
    rng = np.random.default_rng([int(seed), 0x7E47, int(index)])
    tr = _Tracks(rig.skeleton, CLIP_LEN)
    _idle(rng, tr, np.arange(CLIP_LEN) / FPS, None)
    speed = float(rng.uniform(0.75, 1.3))
    amp = float(rng.uniform(0.8, 1.15))
    side = spec.side or (str(rng.choice(["left", "right"])) if spec.sided else "right")
    reps = int(rng.integers(spec.reps[0], spec.reps[1] + 1))
    n = int(min(round(spec.duration / speed * FPS), CLIP_LEN - 16))
    f0 = int(rng.integers(6, CLIP_LEN - n - 6 + 1))
    render_gesture(tr, spec, f0, n, side, amp, reps)
    angles = _finish(tr, rig)
    truth = {"label": name, "span": [f0, f0 + n], "side": side if (spec.sided or spec.side) else None,
             "speed": round(speed, 3), "amplitude": round(amp, 3), "reps": reps}
    return angles_to_vectors(rig, angles, tr.root + rig.skeleton.offsets[0], fmt), truth


def text_split(index: int) -> str:
    """Clip ``index`` shows gesture index % G, instance r = index // G; instances 8 and 9
    of every 10 go to val and test, so every gesture appears in every split."""
    r = (index // len(GESTURES)) % 10
    return "val" if r == 8 else "test" if r == 9 else "train"


def build_synthdyad_text(
    root: Any,
    seed: int = 0,
    n_clips: int = 640,
    n_export: int = 2,
    progress: bool = True,
) -> dict[str, Any]:
    """Generate the text-motion corpus into ``root``.

    Each clip shows one semantic gesture (round-robin over :data:`GESTURES`). Captions:
    train clips list the train paraphrases of the three kinds, val/test clips the held-out
    paraphrase of each kind. Audio features are N(0, 1) noise, as the paper trains the
    ControlNet with a noise-filled audio channel (the data module redraws it per sample).
    """
    from pathlib import Path

    from tqdm.auto import tqdm

    from proact.data.bvh import vectors_to_bvh, write_bvh
    from proact.data.clips import Clip, write_clips

    root = Path(root)
    fmt = motion_format()
    rig = BodyRig(fmt.skeleton)
    names = list(GESTURES)
    clips = []
    for i in tqdm(range(int(n_clips)), desc="synthdyad_text clips", disable=not progress):
        name = names[i % len(names)]
        vec, truth = make_gesture_clip(seed, i, name, rig, fmt)
        split = text_split(i)
        caps = gesture_captions(name, truth["side"], heldout=split != "train")
        noise = np.random.default_rng([int(seed), 0xA0D10, i]).standard_normal((2, CLIP_LEN, 181)).astype(np.float32)
        clips.append(Clip(f"g{i:05d}_{name}", split, vec, noise[0], noise[1], label=name, captions=caps,
                          meta={"gesture": truth}))
    table = {g: {k: {"train": [t for j, t in enumerate(s.captions[k]) if j != HELD_OUT_PARAPHRASE],
                     "heldout": [s.captions[k][HELD_OUT_PARAPHRASE]]} for k in CAPTION_KINDS}
             for g, s in GESTURES.items()}
    config = {"corpus": "synthdyad_text", "seed": int(seed), "n_clips": int(n_clips),
              "generator_version": GENERATOR_VERSION}
    exports = [c for c in clips if c.split == "test"][:n_export]
    manifest = write_clips(root, clips, corpus="synthdyad_text", motion_format=fmt.to_dict(), config=config,
                           extra={"gestures": names, "gesture_captions": table, "audio": "gaussian_noise",
                                  "export": [c.clip_id for c in exports]})
    (root / "export").mkdir(exist_ok=True)
    for c in exports:
        write_bvh(root / "export" / f"{c.clip_id}.bvh", vectors_to_bvh(c.motion, fmt))
    return manifest


def beat_alignment_report(root: Any, split: str = "test", shift_s: float = 0.5) -> dict[str, float]:
    """BeatAlign of a synthdyad split's motion against its recorded agent stresses, and of
    the same motion shifted by ``shift_s`` (the chance-level reference), per 5 s clip, mean.

    Uses the project metric (proact.eval.metrics: motion beats = minima of upper-body speed,
    sigma 0.1 s); "motion" averages over motion beats (AIST++ protocol), "audio" over stresses.
    """
    from proact.data.clips import ClipDataset
    from proact.eval.metrics import beat_align, motion_beats
    from proact.motion.skeleton import upper_body_indices

    ds = ClipDataset(root, split)
    fmt = motion_format()
    ub = upper_body_indices(fmt.skeleton)
    scores: dict[str, list[float]] = {"motion": [], "audio": [], "motion_shifted": [], "audio_shifted": []}
    for i in range(len(ds)):
        stresses = np.asarray(ds[i]["meta"].get("stresses_agent", []))
        if stresses.size < 2:
            continue
        beats = motion_beats(fmt.positions(ds[i]["motion"].astype(np.float64)), fps=FPS, joints=ub)
        if beats.size == 0:
            continue
        for side in ("motion", "audio"):
            scores[side].append(beat_align(beats, stresses, side=side))
            scores[f"{side}_shifted"].append(beat_align(beats + shift_s, stresses, side=side))
    out = {k: round(float(np.nanmean(v)), 4) if v else float("nan") for k, v in scores.items()}
    out["n_clips"] = len(scores["motion"])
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
        from proact.data.clips import ClipDataset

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
