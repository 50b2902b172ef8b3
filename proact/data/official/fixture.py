"""A corpus in exactly the authors' layouts, made from synthdyad retargeted to the G1.

It exists so the path a user takes with the real download (``prepare_official`` -> train ->
evaluate -> deployment check) can be run end to end here, where the release is not
available. Nothing in it is specific to proact's loaders: the files are what the authors'
own ``prepare audio`` / ``prepare seg`` read (:mod:`proact.data.official.layout`)::

    <root>/audio_motion/motion/pxb_fixed_scene<NN>_body_pose.bvh   official hierarchy, 30 fps
    <root>/audio_motion/audio/scene<NN>_audio_left.wav              agent, mono 16 kHz PCM16
    <root>/audio_motion/audio/scene<NN>_audio_right.wav             partner, mono 16 kHz PCM16
    <root>/audio_motion/state/pxb_fixed_scene<NN>_body_pose.txt     'stand' per motion frame
    <root>/seg/bvh/<LABEL>-<k>.bvh                                  official hierarchy, 30 fps
    <root>/seg/text.json                                            the authors' caption records

Motion: synthdyad sessions (audio-motion) and semantic-gesture clips (SeG) on the human
skeleton, retargeted to G1-23 joint angles with :class:`proact.robot.retarget.Retargeter`
(mink IK, pelvis pinned, so the root channels are zero as in the authors' files), written
with the authors' hierarchy text verbatim by :func:`write_official_bvh`. Audio: synthdyad's
24 kHz speech resampled to the release's 16 kHz. Captions: the SeG records carry the
synthdyad captions of the gesture (the first train paraphrase of each kind, or the held-out
one for the take that the default split makes the test take), label upper-cased as in SeG.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from proact.audio.wav import write_wav
from proact.data.official.g1_bvh import read_hierarchy_text, write_official_bvh

#: audio sample rate of the authors' release (their config selects 16 kHz)
RELEASE_SR = 16000
#: synthdyad gestures used as SeG labels by default (two-armed and one-armed, distinct shapes)
DEFAULT_LABELS = ("wave", "clap", "point_forward", "shrug")


@dataclass
class FixtureCorpus:
    """Where a fixture corpus went and what it holds (for tests and reports)."""

    audio_motion: Path
    seg: Path
    recordings: list[str]
    seg_files: list[str]
    angles: dict[str, np.ndarray] = field(default_factory=dict)  # file stem -> (T, 23) rad written
    retarget: dict[str, Any] = field(default_factory=dict)  # aggregate retargeting figures


def _retarget(rt: Any, x: np.ndarray, fmt: Any) -> tuple[np.ndarray, dict[str, float]]:
    """(T, D) synthdyad vectors -> (T, 23) G1 angles and the clip's retargeting figures."""
    res = rt.retarget_vectors(x, fmt)
    return res.angles, {
        "limit_violations": float(res.limit_violations),
        "velocity_violations": float(res.velocity_violations),
        "collision_frames": float(res.collision_frames),
        "ik_error_mean_m": float(np.mean(res.ik_error)),
    }


def _resample_16k(audio: np.ndarray, sr: int) -> np.ndarray:
    """(C, N) float audio at ``sr`` -> (C, N * 16000 / sr) at 16 kHz (polyphase, anti-aliased)."""
    from math import gcd

    from scipy.signal import resample_poly

    g = gcd(RELEASE_SR, sr)
    return resample_poly(audio, RELEASE_SR // g, sr // g, axis=-1).astype(np.float32)


def _write_recording(
    am: Path, name: str, sess: Any, sr: int, rt: Any, fmt: Any, text: str, out: FixtureCorpus
) -> dict[str, float]:
    """One recording of the ``audio_motion/`` layout (BVH, two 16 kHz WAVs, state) -> its
    retarget figures; ``out`` lists it."""
    angles, fig = _retarget(rt, sess.vectors, fmt)
    write_official_bvh(am / "motion" / f"{name}.bvh", text, angles)
    audio = _resample_16k(sess.audio, sr)
    # the WAV must last as long as the motion to within a frame (the loader checks it)
    n = int(round(len(angles) / 30.0 * RELEASE_SR))
    audio = audio[:, :n] if audio.shape[1] >= n else np.pad(audio, ((0, 0), (0, n - audio.shape[1])))
    idx = name.split("_")[2]
    write_wav(am / "audio" / f"{idx}_audio_left.wav", audio[:1], RELEASE_SR)
    write_wav(am / "audio" / f"{idx}_audio_right.wav", audio[1:], RELEASE_SR)
    (am / "state").mkdir(parents=True, exist_ok=True)
    (am / "state" / f"{name}.txt").write_text("stand\n" * len(angles))
    out.recordings.append(name)
    out.angles[name] = angles
    return fig


def write_fixture_corpus(
    root: str | Path,
    hierarchy: str | Path,
    retargeter: Any,
    *,
    seed: int = 0,
    recordings: int = 3,
    seconds: float = 30.0,
    labels: tuple[str, ...] = DEFAULT_LABELS,
    takes: int = 3,
) -> FixtureCorpus:
    """Write both layouts under ``root`` (``audio_motion/`` and ``seg/``); see the module doc.

    ``hierarchy``: the authors' ``hierarchy_g1.bvh`` (its HIERARCHY text is copied verbatim).
    ``retargeter(skeleton)`` -> an object with ``retarget_vectors(x, fmt)`` returning a result
    with ``angles`` (T, 23) and the violation counts of :class:`proact.robot.retarget.RetargetResult`.
    ``seconds`` is rounded down to whole synthdyad clips (5 s). ``takes`` per label >= 3 gives
    every label a train, a val and a test take under prepare_official's default split.
    """
    from proact.data.seg import assign_split
    from proact.data.synthdyad.constants import CLIP_S, SR
    from proact.data.synthdyad.gestures import CAPTION_KINDS, GESTURES, HELD_OUT_PARAPHRASE, make_gesture_clip
    from proact.data.synthdyad.rig import BodyRig, motion_format
    from proact.data.synthdyad.sessions import make_session
    from proact.errors import ConfigError

    unknown = [g for g in labels if g not in GESTURES]
    if unknown:
        raise ConfigError(f"fixture labels {unknown} are not synthdyad gestures: {sorted(GESTURES)}")
    n_clips = int(seconds // CLIP_S)
    if n_clips < 1 or recordings < 1 or takes < 1:
        raise ConfigError(
            f"fixture needs >= 1 recording of >= {CLIP_S} s and >= 1 take, got "
            f"{recordings} x {seconds} s, {takes} takes"
        )
    root = Path(root)
    text = read_hierarchy_text(hierarchy)
    fmt = motion_format()
    rig = BodyRig(fmt.skeleton)
    rt = retargeter(fmt.skeleton)
    am, seg = root / "audio_motion", root / "seg"
    out = FixtureCorpus(audio_motion=am, seg=seg, recordings=[], seg_files=[])
    figures: list[dict[str, float]] = []
    for k in range(recordings):
        name = f"pxb_fixed_scene{k + 1:02d}_body_pose"
        sess = make_session(seed, k, n_clips=n_clips, rig=rig, fmt=fmt)
        figures.append(_write_recording(am, name, sess, SR, rt, fmt, text, out))
    records = []
    for g, label in enumerate(labels):
        for t in range(takes):
            stem = f"{label.upper()}-{t + 1}"
            vec, truth = make_gesture_clip(seed, g * takes + t, label, rig, fmt)
            angles, fig = _retarget(rt, vec, fmt)
            figures.append(fig)
            write_official_bvh(seg / "bvh" / f"{stem}.bvh", text, angles)
            # the take prepare_official's default split holds out gets the held-out wording
            heldout = assign_split(t, takes) != "train"
            side = truth["side"] or "right"
            caps = {}
            for kind in CAPTION_KINDS:
                texts = GESTURES[label].captions[kind]
                caps[kind] = (texts[HELD_OUT_PARAPHRASE] if heldout else texts[0]).format(
                    side=side, hand=f"{side} hand"
                )
            records.append(
                {
                    "file_name": f"{stem}.bvh",
                    "label": label.upper(),
                    "annotation_intent": caps["intent"],
                    "annotation_structure_pose": caps["pose"],
                    "annotation_structure_motion": caps["motion"],
                }
            )
            out.seg_files.append(stem)
            out.angles[stem] = angles
    (seg / "text.json").write_text(json.dumps(records, indent=1, ensure_ascii=False))
    out.retarget = {k: float(sum(f[k] for f in figures)) for k in figures[0] if k != "ik_error_mean_m"}
    out.retarget["ik_error_mean_m"] = float(np.mean([f["ik_error_mean_m"] for f in figures]))
    return out


__all__ = ["DEFAULT_LABELS", "RELEASE_SR", "FixtureCorpus", "write_fixture_corpus"]
