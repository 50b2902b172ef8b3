"""``features=official`` in proact's runtime: the release's features behind the runtime's
extractor interface (``push(samples) -> final frames``, ``flush()``, ``latency_frames``,
``features``), so the feature chunker and the warm-up need not know which layout runs.

The release's server computes its features on whole windows (:mod:`proact.audio.official`:
each window resampled on its own to 15360 Hz, appended to a 3 s buffer, the buffer
recomputed). Here a window is one runtime chunk of audio (``window_frames`` frames,
``round(window_frames * sr / 30)`` samples at the session's rate ``sr``): samples are held
until a whole window has arrived, then it goes through
:meth:`~proact.audio.official.OfficialStreamingFeatures.push_window`, whose new frames are
final for the runtime. Two differences from the server, both on purpose:

* the recomputed ``overlap`` frames it returns are dropped: the runtime's frames, once out,
  are final (the generator's cached prefix keeps the features it was generated with);
* the end of the stream releases what is left: a last partial window, then the frame that
  ``drop_last`` held back (:meth:`~proact.audio.official.OfficialStreamingFeatures.finish`).

A frame therefore waits for the rest of its window and for the next window (``drop_last``):
``latency_frames = window_frames + 1`` at most.
"""

from __future__ import annotations

import numpy as np

from proact.audio.official import DIM, FEATURES, OfficialStreamingFeatures
from proact.core.constants import FPS
from proact.errors import AudioError


class OfficialRuntimeFeatures:
    """One speaker's stream of the release's features, pushed in arbitrary blocks."""

    def __init__(self, sr: int, window_frames: int) -> None:
        if not (isinstance(sr, (int, np.integer)) and sr > 0):
            raise AudioError(None, f"sample rate must be a positive integer, got {sr!r}")
        if int(window_frames) < 1:
            raise AudioError(None, f"official features: window_frames must be >= 1, got {window_frames}")
        self.sr = int(sr)
        self.window_frames = int(window_frames)
        self.window = int(round(self.window_frames * self.sr / FPS))
        self.inner = OfficialStreamingFeatures()
        self.reset()

    @property
    def latency_frames(self) -> int:
        """Frames between the newest pushed audio and the newest returned frame, at most."""
        return self.window_frames + 1

    @property
    def features(self) -> dict[str, object]:
        return dict(FEATURES)

    def reset(self) -> None:
        self.inner.reset()
        self.inner.drop_last = True
        self._held = np.zeros(0, np.float32)

    def push(self, chunk: np.ndarray) -> np.ndarray:
        """Any number of samples at ``sr`` -> the (k, 181) frames of the windows now whole."""
        y = np.concatenate([self._held, np.asarray(chunk, np.float32).reshape(-1)])
        out = []
        while y.size >= self.window:
            new, _ = self.inner.push_window(y[: self.window], self.sr)
            if new is not None:
                out.append(new)
            y = y[self.window :]
        self._held = y
        return np.concatenate(out) if out else np.zeros((0, DIM), np.float32)

    def flush(self) -> np.ndarray:
        """The end of the stream: a last partial window, then the held-back frame."""
        out = []
        if self._held.size:
            self.inner.drop_last = False
            new, _ = self.inner.push_window(self._held, self.sr)
            self._held = np.zeros(0, np.float32)
            if new is not None:
                out.append(new)
        last = self.inner.finish()
        if last is not None:
            out.append(last)
        return np.concatenate(out).astype(np.float32) if out else np.zeros((0, DIM), np.float32)
