"""A two-party conversation: its timeline (turns, phrases, stressed syllables) and its audio.

Conversation model (per session of ``session_s`` seconds, later cut into 5 s clips):
- turns alternate between agent and user with 0.25-1.0 s gaps; a turn holds 1-3 phrases
  separated by short pauses; a phrase holds 3-9 syllables (~5 per second);
- every 2-4 syllables one is stressed: longer vowel, higher pitch peak, ~+6 dB;
- the listener sometimes backchannels ("mm-hm"-like short voiced syllables) in pauses;
- a syllable = optional consonant (fricative or plosive noise burst) + a voiced vowel: a
  harmonic stack on a pitch contour (phrase declination + stress accent) shaped by a
  formant envelope of one of five vowels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from proact.data.synthdyad.constants import SR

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
            out += [
                b
                for b, who in zip(self.backchannels, self.backchannel_speaker, strict=True)
                if who == speaker
            ]
        return sorted(out, key=lambda s: s.start)

    def stresses(self, speaker: str) -> np.ndarray:
        """Onset times (s) of the stressed syllables of ``speaker``'s phrases."""
        return np.array(
            [s.onset for p in self.phrases if p.speaker == speaker for s in p.syllables if s.stressed]
        )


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
        sylls.append(
            Syllable(
                start,
                onset,
                float(vdur),
                bool(stressed[k]),
                float(amp),
                float(f0),
                str(rng.choice(_VOWEL_KEYS)),
                str(cons),
            )
        )
        t = onset + float(vdur) + float(rng.uniform(0.0, 0.04))
    return Phrase(speaker, sylls), t


def _make_backchannel(rng: np.random.Generator, t: float, f0_base: float) -> Syllable:
    return Syllable(
        t,
        t,
        float(rng.uniform(0.14, 0.24)),
        False,
        float(rng.uniform(0.06, 0.10)),
        float(f0_base * rng.uniform(0.9, 1.0)),
        "u",
        "",
        backchannel=True,
    )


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


def synth_stream(
    rng: np.random.Generator, syllables: list[Syllable], duration: float, sr: int = SR
) -> np.ndarray:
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
                src = sosfilt(sos_fric if s.consonant == "fric" else sos_plos, rng.standard_normal(n + pad))[
                    pad:
                ]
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
    out += 3e-4 * rng.standard_normal(
        n_total
    )  # microphone noise floor: true digital silence is unlike speech recordings
    return np.clip(out, -1.0, 1.0).astype(np.float32)


def synth_audio(rng: np.random.Generator, tl: Timeline, sr: int = SR) -> np.ndarray:
    """Two-channel session audio ``(2, N)``: channel 0 = agent, channel 1 = user."""
    return np.stack([synth_stream(rng, tl.syllables(who), tl.duration, sr) for who in ("agent", "user")])
