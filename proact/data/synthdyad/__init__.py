"""synthdyad: the built-in synthetic dyadic corpus (audio-motion and text-motion).

Everything is procedural and deterministic from a seed, so the ground truth is known by
construction: when each party speaks, which syllables are stressed, where the agent's beat
strokes land, which semantic gesture a text clip shows and over which frames.

One job per module:

- :mod:`~proact.data.synthdyad.constants`: sample rate, clip and session length, generator version;
- :mod:`~proact.data.synthdyad.speech`: the conversation timeline and its two-channel audio;
- :mod:`~proact.data.synthdyad.rig`: body-axis joint angles <-> local rotations, angle tracks;
- :mod:`~proact.data.synthdyad.motion`: the agent's beat, listening and idle motion;
- :mod:`~proact.data.synthdyad.sessions`: the audio-motion corpus ``synthdyad`` (:func:`build_synthdyad`);
- :mod:`~proact.data.synthdyad.gestures`: the 16 semantic gestures, their captions
  (``captions.json``) and rendering;
- :mod:`~proact.data.synthdyad.text`: the text-motion corpus ``synthdyad_text``
  (:func:`build_synthdyad_text`).

Both corpora use the layout of :mod:`proact.data.clips`; ``python data_prep/prepare_synthetic.py
out=data`` makes both. Checks on them (beat alignment, a gesture classifier) live in
:mod:`proact.eval.synthdyad`, since ``data`` does not depend on ``eval``.
"""

from proact.data.synthdyad.constants import CLIP_LEN, CLIP_S, GENERATOR_VERSION, SESSION_CLIPS, SR
from proact.data.synthdyad.gestures import (
    CAPTION_KINDS,
    GESTURES,
    HELD_OUT_PARAPHRASE,
    GestureSpec,
    gesture_captions,
    make_gesture_clip,
)
from proact.data.synthdyad.rig import BodyRig, angles_to_vectors, motion_format, vectors_to_angles
from proact.data.synthdyad.sessions import Session, build_synthdyad, clip_audio, make_session
from proact.data.synthdyad.speech import Timeline, make_timeline, synth_audio
from proact.data.synthdyad.text import build_synthdyad_text

__all__ = [
    "CAPTION_KINDS",
    "CLIP_LEN",
    "CLIP_S",
    "GENERATOR_VERSION",
    "GESTURES",
    "HELD_OUT_PARAPHRASE",
    "SESSION_CLIPS",
    "SR",
    "BodyRig",
    "GestureSpec",
    "Session",
    "Timeline",
    "angles_to_vectors",
    "build_synthdyad",
    "build_synthdyad_text",
    "clip_audio",
    "gesture_captions",
    "make_gesture_clip",
    "make_session",
    "make_timeline",
    "motion_format",
    "synth_audio",
    "vectors_to_angles",
]
