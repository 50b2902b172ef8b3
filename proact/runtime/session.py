"""Recorded sessions: the runtime's offline input (no microphone, camera or ASR needed).

A session folder::

    session.json   {"version": 1, "duration": s, "sr": Hz, "scenario": str,
                    "audio": "audio.wav",
                    "transcript": [{"t": s, "speaker": "user"|"agent", "text": str}, ...],
                    "frames": [{"t": s, "caption": str | null, "jpeg": "frames/0001.jpg" | null}, ...]}
    audio.wav      2 channels: 0 = the agent's own voice, 1 = the user (partner)

Transcript turns carry the time their text became available (the end of the utterance,
as an ASR would emit it). :func:`synthesize_session` builds one from the synthdyad
speech generator, with transcript lines and 1 fps scene captions scripted over the turns,
so the whole runtime can be exercised for any length on any machine.
"""

from __future__ import annotations

import json
import logging
import math
import wave
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from proact.audio.wav import load_wav
from proact.data import synthdyad as syn
from proact.errors import ConfigError, DataError

log = logging.getLogger(__name__)

VERSION = 1


@dataclass
class SessionTurn:
    t: float
    speaker: str
    text: str


@dataclass
class SessionFrame:
    t: float
    caption: str | None = None
    jpeg: bytes | None = None


@dataclass
class RecordedSession:
    """audio (2, N) float32 at ``sr``: channel 0 agent, channel 1 user."""

    audio: np.ndarray
    sr: int
    transcript: list[SessionTurn] = field(default_factory=list)
    frames: list[SessionFrame] = field(default_factory=list)
    scenario: str = ""
    path: Path | None = None
    # ground truth of a barge-in session: session times the user starts talking over the agent
    barge_in_onsets: list[float] = field(default_factory=list)

    @property
    def duration(self) -> float:
        return self.audio.shape[1] / self.sr

    def save(self, folder: str | Path) -> Path:
        d = Path(folder)
        (d / "frames").mkdir(parents=True, exist_ok=True)
        pcm = (np.clip(self.audio.T, -1.0, 1.0) * 32767).astype("<i2")
        with wave.open(str(d / "audio.wav"), "wb") as w:
            w.setnchannels(2)
            w.setsampwidth(2)
            w.setframerate(self.sr)
            w.writeframes(pcm.tobytes())
        frames = []
        for i, f in enumerate(self.frames):
            rel = None
            if f.jpeg is not None:
                rel = f"frames/{i:05d}.jpg"
                (d / rel).write_bytes(f.jpeg)
            frames.append({"t": f.t, "caption": f.caption, "jpeg": rel})
        doc = {
            "version": VERSION,
            "duration": self.duration,
            "sr": self.sr,
            "scenario": self.scenario,
            "audio": "audio.wav",
            "transcript": [vars(t) for t in self.transcript],
            "frames": frames,
        }
        if self.barge_in_onsets:
            doc["barge_in_onsets"] = list(self.barge_in_onsets)
        (d / "session.json").write_text(json.dumps(doc, indent=1))
        self.path = d
        return d

    @classmethod
    def load(cls, folder: str | Path) -> RecordedSession:
        d = Path(folder)
        meta_path = d / "session.json"
        if not meta_path.exists():
            raise DataError(meta_path, "session.json missing: not a recorded session folder")
        try:
            doc = json.loads(meta_path.read_text())
        except json.JSONDecodeError as exc:
            raise DataError(meta_path, f"not JSON ({exc})") from None
        if doc.get("version") != VERSION:
            raise DataError(
                meta_path, f"session version {doc.get('version')!r} unsupported (expected {VERSION})"
            )
        audio, sr = load_wav(d / doc.get("audio", "audio.wav"), expect_channels=2)
        try:
            turns = [
                SessionTurn(float(t["t"]), str(t["speaker"]), str(t["text"]))
                for t in doc.get("transcript", [])
            ]
            frames = []
            for f in doc.get("frames", []):
                jpeg = (d / f["jpeg"]).read_bytes() if f.get("jpeg") else None
                frames.append(SessionFrame(float(f["t"]), f.get("caption"), jpeg))
        except (KeyError, TypeError, ValueError, OSError) as exc:
            raise DataError(
                meta_path, f"malformed transcript/frames entry ({type(exc).__name__}: {exc})"
            ) from None
        try:
            onsets = sorted(float(t) for t in doc.get("barge_in_onsets", []))
        except (TypeError, ValueError) as exc:
            raise DataError(meta_path, f"barge_in_onsets must be a list of seconds ({exc})") from None
        return cls(
            audio=audio.astype(np.float32),
            sr=int(sr),
            transcript=sorted(turns, key=lambda t: t.t),
            frames=sorted(frames, key=lambda f: f.t),
            scenario=str(doc.get("scenario", "")),
            path=d,
            barge_in_onsets=onsets,
        )

    # the cognitive system's observation types, built lazily (pydantic lives in an extra)
    def cognitive_inputs(self) -> tuple[list, list]:
        from proact.cognitive.observations import Frame, TranscriptTurn

        turns = [TranscriptTurn(t=t.t, speaker=t.speaker, text=t.text) for t in self.transcript]
        frames = [Frame(t=f.t, caption=f.caption, jpeg=f.jpeg) for f in self.frames]
        return turns, frames


# A small scripted conversation placed over the synthetic turns: a visitor at a lab desk.
# The user's lines are written so that the heuristic cognitive system (and any planner)
# has a reason to use every channel within the first minute: a greeting (gesture), a
# request to come closer and later to step back (move), to turn and turn back (turn), and
# a question about a placed object that the memory can answer (dialogue). Requests that
# move the robot are at least two user lines apart, so one finishes before the next comes.
_USER_LINES = [
    "Hello! Is this the robotics lab?",
    "Could you come closer? I can hardly hear you.",
    "I put my bag on the chair.",
    "What does this robot do?",
    "Can you turn left to see the poster?",
    "Where did I leave my bag?",
    "That sounds interesting.",
    "Could you step back a little?",
    "How long have you been working on this?",
    "I have a meeting at three.",
    "Please turn right again.",
    "Thanks, that helps.",
]
_AGENT_LINES = [
    "Yes, welcome to the lab.",
    "The posters are down the hall on the left.",
    "I talk with visitors and guide tours.",
    "I can tell you more about the project.",
    "I notice when someone arrives.",
    "Let me help you look for it.",
    "We started two years ago.",
    "I will remind you before three.",
    "Of course, here is a shorter version.",
    "Great, feel free to ask more.",
    "There is a kitchen next to the entrance.",
    "You are welcome.",
]
_SCENES = [
    "The user sits at the desk facing the robot.",
    "The user looks at a poster on the wall.",
    "The user checks a phone.",
    "The user stands next to the desk and looks around.",
    "The user gestures toward the hallway.",
    "The user picks up a cup from the desk.",
]
DEFAULT_SCENARIO = (
    "You are a humanoid robot receptionist in a robotics lab. Greet visitors, answer questions "
    "about the lab and help with small requests."
)


def synthesize_session(seconds: float, seed: int = 0, sr: int | None = None) -> RecordedSession:
    """A deterministic two-party session of ``seconds`` with scripted transcript and captions.

    The speech is synthesised at the generator's own rate (``synthdyad.SR``, whose band-pass
    filters need it) and resampled to ``sr`` when another is asked for (scipy's polyphase
    ``resample_poly``), so 16 kHz sessions hold the same conversation."""

    if not (isinstance(seconds, (int, float)) and math.isfinite(seconds) and seconds > 0):
        raise ConfigError(f"a synthetic session needs a finite positive length in seconds, got {seconds!r}")
    if sr is not None and (isinstance(sr, bool) or not isinstance(sr, int) or not 8000 <= sr <= 192000):
        raise ConfigError(f"a synthetic session's sr must be an integer in [8000, 192000] Hz, got {sr!r}")
    rng = np.random.default_rng(seed)
    tl = syn.make_timeline(rng, float(seconds))
    audio = syn.synth_audio(rng, tl, syn.SR).astype(np.float32)
    sr = sr or syn.SR
    if sr != syn.SR:
        from fractions import Fraction

        from scipy.signal import resample_poly

        f = Fraction(sr, syn.SR)
        audio = resample_poly(audio, f.numerator, f.denominator, axis=1).astype(np.float32)
    turns = []
    k = {"user": 0, "agent": 0}
    for speaker, _start, end in tl.turns:
        lines = _USER_LINES if speaker == "user" else _AGENT_LINES
        turns.append(
            SessionTurn(t=round(float(end), 3), speaker=speaker, text=lines[k[speaker] % len(lines)])
        )
        k[speaker] += 1
    frames, scene = [], 0
    for t in range(int(seconds)):
        if t % 7 == 6:  # the scene changes now and then, as it would in front of a camera
            scene = int(rng.integers(len(_SCENES)))
        frames.append(SessionFrame(t=float(t), caption=_SCENES[scene]))
    return RecordedSession(audio=audio, sr=sr, transcript=turns, frames=frames, scenario=DEFAULT_SCENARIO)


def synthesize_barge_in_session(
    seconds: float, seed: int = 0, sr: int | None = None, after_s: float = 0.8, min_turn_s: float = 2.0
) -> RecordedSession:
    """A synthetic session in which the user talks over the agent in every agent turn of at
    least ``min_turn_s``: ``after_s`` into the turn, a stretch of the user's own speech (from
    a later user turn) is placed on the user channel, which is silent elsewhere in those turns
    (no backchannel to confuse the count). ``barge_in_onsets`` holds each planted onset: the
    first 1 ms the pasted speech is above -50 dBFS, a level no VAD here calls speech.
    """
    sess = synthesize_session(seconds, seed=seed, sr=sr)
    rng = np.random.default_rng(seed)
    tl = syn.make_timeline(rng, float(seconds))  # the same draws as synthesize_session's
    sr = sess.sr
    user_turns = [(a, b) for who, a, b in tl.turns if who == "user" and b - a >= 1.0]
    if not user_turns:
        raise ConfigError(f"a {seconds:g} s session has no user turn of 1 s to paste over the agent")
    onsets, u = [], sess.audio[1]
    ms = sr // 1000
    for j, (who, a, b) in enumerate(tl.turns):
        if who != "agent" or b - a < min_turn_s:
            continue
        ua, ub = user_turns[j % len(user_turns)]
        seg = u[int(ua * sr) : int(min(ub, ua + 1.5) * sr)].copy()
        lo, hi = int(a * sr), int(b * sr)
        at = int((a + after_s) * sr)
        seg = seg[: max(0, hi - at)]
        u[lo:hi] = 0.0
        u[at : at + len(seg)] = seg
        rms = np.sqrt(np.mean(seg[: len(seg) // ms * ms].reshape(-1, ms) ** 2, axis=1))
        loud = np.flatnonzero(rms > 10 ** (-50 / 20))
        if len(loud):
            onsets.append(round(at / sr + loud[0] / 1000, 4))
    sess.audio[1] = u
    sess.barge_in_onsets = onsets
    return sess


def live_session(spec: str, sr: int = 16000) -> RecordedSession:
    """``live:<seconds>``: silent streams of that length, filled as audio arrives (the motion
    service writes ``POST /audio`` blocks into them at the runtime's current position)."""
    try:
        seconds = float(str(spec).split(":", 1)[1])
    except (IndexError, ValueError):
        raise ConfigError(f"session={spec}: live:<seconds> needs a number of seconds") from None
    if not (math.isfinite(seconds) and 0 < seconds <= 6 * 3600):
        raise ConfigError(f"session={spec}: live:<seconds> needs 0 < seconds <= 21600")
    return RecordedSession(
        audio=np.zeros((2, int(round(seconds * sr))), np.float32), sr=sr, scenario=DEFAULT_SCENARIO
    )
