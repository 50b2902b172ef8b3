"""Voice-activity detection on a live audio stream (the user's, for barge-in).

Two detectors with one streaming interface (:class:`StreamingVAD`): ``push(samples)``
takes any number of samples and returns the :class:`VADEvent` s (speech ``start`` /
``end``) that became certain, each stamped with the stream time of the 30 ms frame where it
happened (not when it was detected: the difference is the detector's own delay).

- ``webrtc``: the WebRTC VAD (``webrtcvad-wheels`` on PyPI, the ``live`` extra; its GMM
  model is compiled into the wheel, nothing is downloaded). Audio is resampled to 16 kHz.
- ``energy``: frame RMS above a fixed level (default -40 dBFS); no extra needed. It cannot
  tell speech from other loud sound, which is why ``auto`` prefers WebRTC.

A frame decision is smoothed as every VAD front-end does: ``start`` after ``onset_frames``
speech frames in a row, ``end`` after ``hang_frames`` non-speech frames in a row, so a
plosive gap does not end an utterance and one click does not start one.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

import numpy as np

from proact._lazy import require
from proact.errors import ConfigError, MissingExtraError

log = logging.getLogger(__name__)

FRAME_S = 0.03  # 30 ms: a frame length WebRTC accepts and short enough for a 200 ms barge-in
VAD_KINDS = ("auto", "webrtc", "energy")


@dataclass
class VADEvent:
    kind: str  # "start" | "end"
    t: float  # stream time (s) of the first frame of the run that decided it
    frame: int  # index of that 30 ms frame


class StreamingVAD:
    """Frame-level decisions -> smoothed start/end events. Subclasses decide one frame.

    Args:
        sr: sample rate of the pushed audio.
        onset_frames: speech frames in a row that start an utterance.
        hang_frames: non-speech frames in a row that end it.
    """

    kind = "base"

    def __init__(self, sr: int, onset_frames: int = 2, hang_frames: int = 10) -> None:
        if not (isinstance(sr, (int, np.integer)) and sr > 0):
            raise ConfigError(f"VAD sample rate must be a positive integer, got {sr!r}")
        if onset_frames < 1 or hang_frames < 1:
            raise ConfigError("VAD onset_frames and hang_frames must be >= 1")
        self.sr, self.onset_frames, self.hang_frames = int(sr), int(onset_frames), int(hang_frames)
        self.frame_len = int(round(FRAME_S * self.sr))
        self.reset()

    def reset(self) -> None:
        self._buf = np.zeros(0, np.float32)
        self._n = 0  # frames decided
        self.active = False
        self._run = 0  # frames in a row disagreeing with ``active``
        self._run_start = 0
        self.last_speech_t: float | None = None  # stream time the newest speech frame ended

    def _is_speech(self, frame: np.ndarray) -> bool:
        raise NotImplementedError

    def push(self, samples: np.ndarray) -> list[VADEvent]:
        """(n,) float samples in [-1, 1] -> the events decided by them."""
        x = np.asarray(samples, np.float32).reshape(-1)
        self._buf = np.concatenate([self._buf, x]) if len(self._buf) else x.copy()
        events = []
        n_full = len(self._buf) // self.frame_len
        for j in range(n_full):
            frame = self._buf[j * self.frame_len : (j + 1) * self.frame_len]
            speech = self._is_speech(frame)
            if speech:
                self.last_speech_t = (self._n + 1) * FRAME_S
            if speech != self.active:
                if self._run == 0:
                    self._run_start = self._n
                self._run += 1
                need = self.onset_frames if speech else self.hang_frames
                if self._run >= need:
                    self.active = speech
                    self._run = 0
                    events.append(
                        VADEvent("start" if speech else "end", self._run_start * FRAME_S, self._run_start)
                    )
            else:
                self._run = 0
            self._n += 1
        self._buf = self._buf[n_full * self.frame_len :]
        return events


class EnergyVAD(StreamingVAD):
    """Frame RMS above ``threshold_dbfs`` is speech (the no-extra fallback)."""

    kind = "energy"

    def __init__(self, sr: int, threshold_dbfs: float = -40.0, **kw: Any) -> None:
        self.threshold = float(10 ** (threshold_dbfs / 20))
        super().__init__(sr, **kw)

    def _is_speech(self, frame: np.ndarray) -> bool:
        return float(np.sqrt(np.mean(np.square(frame, dtype=np.float64)))) > self.threshold


class WebRTCVAD(StreamingVAD):
    """The WebRTC VAD (``webrtcvad-wheels``) at 16 kHz; ``aggressiveness`` 0 (least) .. 3."""

    kind = "webrtc"
    RATE = 16000

    def __init__(self, sr: int, aggressiveness: int = 2, **kw: Any) -> None:
        webrtcvad = require("webrtcvad", "the WebRTC voice-activity detector")
        if aggressiveness not in (0, 1, 2, 3):
            raise ConfigError(f"WebRTC VAD aggressiveness must be 0..3, got {aggressiveness!r}")
        self._vad = webrtcvad.Vad(int(aggressiveness))
        super().__init__(sr, **kw)
        self._n16 = int(round(FRAME_S * self.RATE))

    def _is_speech(self, frame: np.ndarray) -> bool:
        if self.sr != self.RATE:
            # one 30 ms frame to 480 samples: linear interpolation is enough for a speech/non-speech call
            frame = np.interp(np.linspace(0, len(frame) - 1, self._n16), np.arange(len(frame)), frame)
        pcm = (np.clip(frame, -1.0, 1.0) * 32767).astype("<i2").tobytes()
        return bool(self._vad.is_speech(pcm, self.RATE))


def make_vad(kind: str, sr: int, **kw: Any) -> StreamingVAD:
    """``webrtc``, ``energy`` or ``auto`` (WebRTC when ``webrtcvad-wheels`` is installed,
    else the energy detector, logged)."""
    if kind not in VAD_KINDS:
        raise ConfigError(f"vad={kind!r}; expected one of {VAD_KINDS}")
    if kind == "energy":
        return EnergyVAD(sr, **kw)
    try:
        return WebRTCVAD(sr, **kw)
    except MissingExtraError:
        if kind == "webrtc":
            raise
        log.info(
            "webrtcvad-wheels is not installed (pip install 'proact[live]'): barge-in uses the energy VAD"
        )
        return EnergyVAD(sr, **{k: v for k, v in kw.items() if k != "aggressiveness"})
