"""The authors' two raw layouts -> proact clips in the G1 format (``G1MotionFormat``, D = 29).

Audio-motion (``MOTION_RAW_DATA_ROOT`` of the authors' ``prepare audio``)::

    <src>/motion/<name>.bvh                 official G1 hierarchy (g1_bvh), any frame rate (-> 30 fps)
    <src>/audio/<index>_audio_left.wav      mono, the agent (the recorded mover); <index> = name.split('_')[2]
    <src>/audio/<index>_audio_right.wav     mono, the partner; same rate and length as left
    <src>/state/<name>.txt                  one word per motion frame: stand | sit | walk

A name containing ``resample`` uses ``<index>_audio_left_resample_0_9.wav`` (and right), as the
authors' code does. Their config selects 16 kHz audio; any rate is accepted and resampled by
:func:`proact.audio.offline.extract_features`. Audio and motion must last the same time
within one motion frame and the state file must have one line per motion frame.

SeG text-motion (``MOTION_SEG_RAW_ROOT`` of ``prepare seg``)::

    <src>/bvh/<LABEL>-<k>.bvh               official G1 hierarchy
    <src>/text.json                         list of records (proact.data.official.text)

Every file must be claimed: a missing, extra or malformed file raises a typed error naming it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from proact.errors import AudioError, DataError

STATE_WORDS = {"stand": 0, "sit": 1, "walk": 2}


@dataclass
class AudioMotionItem:
    """One recording of the audio-motion layout: its files."""

    name: str
    motion: Path
    audio_left: Path
    audio_right: Path
    state: Path


def audio_index(name: str) -> str:
    """The authors' audio key of a motion name: its third ``_``-separated field."""
    parts = name.split("_")
    if len(parts) < 3 or not parts[2]:
        raise DataError(
            None,
            f"motion name {name!r} has no third '_'-separated field (the audio index, "
            "e.g. pxb_fixed_scene01_body_pose -> scene01)",
        )
    return parts[2]


def scan_audio_layout(src: str | Path) -> list[AudioMotionItem]:
    """Pair every ``motion/*.bvh`` with its audio and state files; refuse missing and extra files."""
    src = Path(src)
    for sub in ("motion", "audio", "state"):
        if not (src / sub).is_dir():
            raise DataError(src / sub, "missing folder of the audio-motion layout (motion/, audio/, state/)")
    bvhs = sorted((src / "motion").iterdir())
    other = [p for p in bvhs if p.suffix.lower() != ".bvh"]
    if other:
        raise DataError(other[0], f"not a .bvh file in motion/ ({len(other)} such file(s))")
    if not bvhs:
        raise DataError(src / "motion", "no .bvh files")
    items, claimed = [], set()
    for p in bvhs:
        name = p.stem
        idx = audio_index(name)
        suffix = "_resample_0_9" if "resample" in name else ""
        left = src / "audio" / f"{idx}_audio_left{suffix}.wav"
        right = src / "audio" / f"{idx}_audio_right{suffix}.wav"
        state = src / "state" / f"{name}.txt"
        for f in (left, right, state):
            if not f.is_file():
                raise DataError(f, f"missing: the {f.parent.name} file of motion/{p.name}")
        claimed |= {left, right, state}
        items.append(AudioMotionItem(name, p, left, right, state))
    for sub in ("audio", "state"):
        extra = [f for f in sorted((src / sub).iterdir()) if f not in claimed]
        if extra:
            raise DataError(
                extra[0],
                f"extra file in {sub}/: no motion/*.bvh claims it "
                f"({len(extra)} unclaimed: {[f.name for f in extra[:5]]})",
            )
    return items


def read_state(path: Path, n_frames: int) -> np.ndarray:
    """``state/<name>.txt`` -> (T,) ints (stand 0, sit 1, walk 2); one line per motion frame."""
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except UnicodeDecodeError:
        raise DataError(path, "not UTF-8 text") from None
    words = [w.strip() for w in lines]
    while words and not words[-1]:
        words.pop()  # a trailing newline is not a frame
    for i, w in enumerate(words):
        if w not in STATE_WORDS:
            raise DataError(path, f"line {i + 1}: {w!r} is not a state ({' | '.join(STATE_WORDS)})")
    if len(words) != n_frames:
        raise DataError(path, f"{len(words)} state lines for {n_frames} motion frames")
    return np.array([STATE_WORDS[w] for w in words], dtype=np.int64)


def load_mono(path: Path) -> tuple[np.ndarray, int]:
    """A mono WAV -> (samples (N,), rate); stereo is refused (left and right are separate files)."""
    from proact.audio.wav import load_wav

    wave, sr = load_wav(path)
    if wave.shape[0] != 1:
        raise AudioError(path, f"{wave.shape[0]} channels; the layout has one mono file per speaker")
    if wave.shape[1] == 0:
        raise AudioError(path, "no samples")
    return wave[0], sr


__all__ = ["STATE_WORDS", "AudioMotionItem", "audio_index", "load_mono", "read_state", "scan_audio_layout"]
