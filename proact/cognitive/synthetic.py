"""Synthetic long sessions for the bounded-context test and benchmark (no meaning intended)."""

from __future__ import annotations

from .observations import Frame, TranscriptTurn

_WORDS = (
    "the",
    "project",
    "deadline",
    "coffee",
    "robot",
    "meeting",
    "window",
    "report",
    "table",
    "idea",
    "lunch",
    "paper",
    "screen",
    "plant",
    "music",
    "weather",
    "printer",
    "budget",
    "train",
    "notes",
)


def long_session(
    minutes: float, turn_every_s: float = 6.0, words_per_turn: int = 12, frame_every_s: float = 1.0
):
    """Alternating user/agent turns of a fixed length and 1 fps captions, ``minutes`` long.

    Returns ``(turns, frames)``. Fixed lengths make the prompt size a function of the
    windowing alone, which is what the bounded-context measurement is about.
    """
    duration = minutes * 60.0
    turns, frames = [], []
    n = int(duration / turn_every_s)
    for i in range(n):
        words = [_WORDS[(i * 7 + j * 3) % len(_WORDS)] for j in range(words_per_turn)]
        turns.append(
            TranscriptTurn(
                t=i * turn_every_s, speaker="user" if i % 2 == 0 else "agent", text=" ".join(words) + "."
            )
        )
    for i in range(int(duration / frame_every_s)):
        frames.append(
            Frame(
                t=i * frame_every_s, caption=f"a person sits at the desk near the {_WORDS[i % len(_WORDS)]}"
            )
        )
    return turns, frames
