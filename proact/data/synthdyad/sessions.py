"""The audio-motion corpus ``synthdyad``: sessions, their ground truth per clip, the build.

30 s sessions cut into 5 s clips, whole sessions per split (~80/10/10). Per-clip ``meta``
(seconds from the clip start): ``turns`` [[speaker, start, end]], ``stresses_agent``/
``stresses_user`` (stressed-vowel onsets), ``syllables_agent``/``syllables_user``,
``backchannels`` [[speaker, t]], ``beats`` [[t, hands, amplitude]] (stroke ends = the
agent's stresses), ``nods``, ``session``, ``offset_s``. Waveforms are not stored (features
are); :func:`clip_audio` rebuilds any clip's audio from the seed.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np

from proact.audio.layout import feature_config
from proact.audio.offline import extract_features
from proact.audio.wav import write_wav
from proact.core.constants import DEFAULT_TEMPOGRAM
from proact.data.bvh.convert import vectors_to_bvh
from proact.data.bvh.write import write_bvh
from proact.data.clips import Clip, write_clips
from proact.data.synthdyad.constants import CLIP_LEN, CLIP_S, GENERATOR_VERSION, SESSION_CLIPS, SR
from proact.data.synthdyad.motion import agent_motion
from proact.data.synthdyad.rig import BodyRig, angles_to_vectors, motion_format
from proact.data.synthdyad.speech import Timeline, make_timeline, synth_audio

SPLIT_FRACTIONS = {"val": 0.1, "test": 0.2}


def split_of_session(k: int, n_sessions: int) -> str:
    """Whole sessions go to one split (no conversation straddles train and test): the
    last ~20% of sessions are test, the ~10% before them val. 20 % (it was 10 %): 200 clips
    give 38 test clips instead of 14, so Table 2's paired per-clip bootstrap can separate
    rows (issue 23); the demo's 400 give 76."""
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


def make_session(
    seed: int, index: int, n_clips: int = SESSION_CLIPS, rig: BodyRig | None = None, fmt: Any | None = None
) -> Session:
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

    turns = [
        [who, round(max(s, lo) - lo, 4), round(min(e, hi) - lo, 4)]
        for who, s, e in tl.turns
        if e > lo and s < hi
    ]
    return {
        "session": sess.index,
        "offset_s": round(lo, 4),
        "turns": turns,
        "stresses_agent": rel(tl.stresses("agent")),
        "stresses_user": rel(tl.stresses("user")),
        "syllables_agent": rel([s.onset for s in tl.syllables("agent", include_backchannels=False)]),
        "syllables_user": rel([s.onset for s in tl.syllables("user", include_backchannels=False)]),
        "backchannels": [
            [who, round(b.onset - lo, 4)]
            for b, who in zip(tl.backchannels, tl.backchannel_speaker, strict=True)
            if _in(b.onset, lo, hi)
        ],
        "beats": [
            [round(b.time - lo, 4), b.hands, round(b.amplitude, 3)]
            for b in sess.truth["beats"]
            if _in(b.time, lo, hi)
        ],
        "nods": rel(sess.truth["nods"]),
        "gesture": None,
    }


def session_clips(sess: Session, split: str, features: Any) -> list[Any]:
    """Cut a session into 5 s clips with features from the whole session (so the first
    frames of a clip see the audio context before it, as in a continuous recording)."""

    fa = features(sess.audio[0], SR)
    fu = features(sess.audio[1], SR)
    n = sess.vectors.shape[0] // CLIP_LEN
    out = []
    for k in range(n):
        sl = slice(k * CLIP_LEN, (k + 1) * CLIP_LEN)
        out.append(
            Clip(f"s{sess.index:04d}_c{k}", split, sess.vectors[sl], fa[sl], fu[sl], meta=clip_truth(sess, k))
        )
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
    tempogram: str = DEFAULT_TEMPOGRAM,
) -> dict[str, Any]:
    """Generate the audio-motion corpus into ``root`` (clip layout of proact.data.clips).

    ``tempogram`` picks the feature mode; the manifest's ``config.features`` records it.

    Also writes ``<root>/export/<clip>.bvh`` and ``<clip>.wav`` (2 channels: agent, user,
    16-bit PCM at 24 kHz) for the first ``n_export`` test clips. Returns the manifest.
    """
    from pathlib import Path

    from tqdm.auto import tqdm

    root = Path(root)
    fmt = motion_format()
    rig = BodyRig(fmt.skeleton)
    n_sessions = -(-int(n_clips) // SESSION_CLIPS)
    clips: list[Any] = []
    exports: list[tuple[Any, Session, int]] = []
    for k in tqdm(range(n_sessions), desc="synthdyad sessions", disable=not progress):
        split = split_of_session(k, n_sessions)
        sess = make_session(seed, k, rig=rig, fmt=fmt)
        for i, c in enumerate(session_clips(sess, split, partial(extract_features, tempogram=tempogram))):
            if len(clips) < n_clips:
                clips.append(c)
                if split == "test" and len(exports) < n_export:
                    exports.append((c, sess, i))
    config = {
        "corpus": "synthdyad",
        "seed": int(seed),
        "n_clips": int(n_clips),
        "sr": SR,
        "session_clips": SESSION_CLIPS,
        "generator_version": GENERATOR_VERSION,
        "features": feature_config(tempogram),
    }
    manifest = write_clips(
        root,
        clips,
        corpus="synthdyad",
        motion_format=fmt.to_dict(),
        config=config,
        extra={"audio_sr": SR, "export": [c.clip_id for c, _, _ in exports]},
    )
    exp = root / "export"
    exp.mkdir(exist_ok=True)
    for c, sess, i in exports:
        write_bvh(exp / f"{c.clip_id}.bvh", vectors_to_bvh(c.motion, fmt))
        n0, n1 = int(i * CLIP_S * SR), int((i + 1) * CLIP_S * SR)
        write_wav(exp / f"{c.clip_id}.wav", sess.audio[:, n0:n1], SR)
    return manifest
