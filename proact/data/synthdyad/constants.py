"""Sizes shared by every part of synthdyad: sample rate, clip length, session length, version.

Audio is synthesised at ``SR = 24000`` Hz: 24 kHz has an integer hop (800) for 30 fps, so
every clip is exactly 150 frames of audio, and it keeps the speech band (formants up to
~4 kHz, fricative noise up to ~8 kHz) while costing half of 48 kHz to synthesise.
"""

from __future__ import annotations

from proact.core.constants import CLIP_LEN, FPS

SR = 24000
"""Sample rate of synthdyad audio (Hz)."""
CLIP_S = CLIP_LEN / FPS
SESSION_CLIPS = 6  # clips per conversation session (6 x 5 s = 30 s)

GENERATOR_VERSION = 6  # 6: the test split is 20 % of the sessions (was 10 %)
"""Bumped whenever the generator's output changes, so cached corpora are regenerated."""
