"""Barge-in: the user starts speaking while the agent speaks, and the agent yields.

:class:`BargeIn` watches both audio streams block by block, as they arrive:

- the agent is speaking when a VAD on its stream says so (in a deployment that stream is
  its own TTS output; in a recorded session its recorded voice) or its verbal sink is
  playing an utterance;
- a VAD on the user's stream gives speech onsets. An onset while the agent speaks is a
  *barge-in*: the interruption sequence number goes up by one, the verbal sink stops and
  flushes its queue (``stop(t)``), the rest of the agent's interrupted utterance is muted
  (the agent stream the generator hears goes silent until the agent's VAD reports the
  utterance over), and the generator's intention is cleared, so the next chunk is generated
  as listening. Motion chunks carry the sequence number current when their audio was
  complete; the runtime drops queued chunks with an older number (stale: made while the
  agent still spoke) and refuses ones that finish generating after the barge-in.

Every event is logged and kept (:attr:`events`), with the onset the VAD placed, the time it
was detected and the time the agent's speech stopped, all on the runtime's clock.

The authors' release (``interruption_core.py``) has the same three parts -- a monotonic
interruption sequence, queue clearing, rejection of motion older than the interruption --
driven by their client; here they run inside the runtime on the live streams.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from proact.runtime.vad import StreamingVAD, make_vad

log = logging.getLogger(__name__)

RECENT_S = 0.15  # the agent spoke within this long before the onset: the onset talks over it
RELEASE_S = 0.6  # agent silence that ends the muting of an interrupted utterance (longer than its pauses)


@dataclass
class BargeInEvent:
    sequence: int
    onset_t: float  # session time of the user's speech onset, as the VAD placed it
    detected_t: float  # runtime-clock time the block that decided it was processed
    stopped_t: float  # runtime-clock time the agent's speech output was stopped
    verbal_flushed: int  # queued agent utterances the verbal sink dropped
    agent_muted_until: float | None = None  # session time the interrupted utterance ended
    stale_chunks_dropped: int = 0
    listening_chunk: int | None = None  # first chunk generated after it
    listening_t: float | None = None  # runtime-clock time that chunk was generated
    kind: str = "user_interrupt"  # user_interrupt (VAD) | manual | agent_self (requested from outside)


class BargeIn:
    """Barge-in detection and the agent-side reaction, one block at a time.

    Args:
        sr: sample rate of both streams.
        vad: ``auto`` | ``webrtc`` | ``energy`` (:func:`proact.runtime.vad.make_vad`).
        verbal_sink: anything with ``stop(t) -> int`` (utterances flushed); optional.
        generator: anything with ``set_intention(None)``; optional.
        clock: the runtime's clock, read when the agent's speech has been stopped (without
            it the block's arrival time ``now`` of :meth:`step` stands for it).
        agent_turn_ends: session times the agent's utterances end (a recorded session's
            transcript): the interrupted utterance is muted up to its end. Without them,
            up to the agent VAD's next end of speech.
        pause_s: a user onset this soon after the agent's speech paused still counts as
            talking over the agent. Off by default: a user answering 0.3 s after the agent
            stopped is taking the turn, not barging in; the verbal sink's playing state
            (``speaking(t)``) covers an utterance's pauses where the sink models them.
    """

    def __init__(
        self,
        sr: int,
        vad: str = "auto",
        verbal_sink: Any = None,
        generator: Any = None,
        clock: Callable[[], float] | None = None,
        agent_turn_ends: list[float] | None = None,
        pause_s: float = 0.0,
    ) -> None:
        self.pause_s = float(pause_s)
        self.user_vad: StreamingVAD = make_vad(vad, sr)
        # the agent's own stream is clean speech (TTS, or its recorded voice): the energy
        # detector is exact there, where WebRTC calls the stream's noise floor speech
        self.agent_vad: StreamingVAD = make_vad("energy", sr)
        self.turn_ends = sorted(float(t) for t in (agent_turn_ends or []))
        self._mute_until: float | None = None
        self._agent_end_t: float | None = None  # where the agent's last speech run ended
        self.sr = int(sr)
        self.verbal, self.gen, self.clock = verbal_sink, generator, clock
        self.on_event: Callable[[BargeInEvent], None] | None = None  # e.g. the service's broadcast
        self.sequence = 0
        self.events: list[BargeInEvent] = []
        self.user_onsets = 0  # user onsets seen (barge-ins or not)
        self._muted = False
        self._pos = 0  # samples pushed

    def agent_speaking(self, t: float) -> bool:
        """The agent's stream carries speech, or its verbal sink is playing an utterance at ``t``."""
        if self._muted:
            return False
        playing = self.verbal is not None and hasattr(self.verbal, "speaking") and self.verbal.speaking(t)
        # the agent VAD stays "active" through its hangover after the agent's last word; an
        # onset then is the user taking the turn, so the agent's voice must be recent
        last = self.agent_vad.last_speech_t
        voiced = self.agent_vad.active and last is not None and t - last <= RECENT_S
        if voiced and any(t - RECENT_S < e <= t for e in self.turn_ends):
            voiced = False  # the recorded utterance has just ended: the user takes the turn
        paused = self._agent_end_t is not None and t - self._agent_end_t < self.pause_s
        return bool(voiced or playing or paused)

    def step(self, agent: np.ndarray, user: np.ndarray, now: float) -> np.ndarray:
        """Process one block of both streams (arrived at ``now``); returns the agent block the
        generator should hear (zeros from a barge-in until the interrupted utterance ends)."""
        agent = np.asarray(agent, np.float32)
        n = len(agent)
        t0 = self._pos / self.sr
        self._pos += n
        for ev in self.agent_vad.push(agent):
            if ev.kind == "end":
                self._agent_end_t = ev.t
                if self._muted and self._mute_until is None:
                    self._unmute(ev.t)
        tail_from = 0  # samples before this index still belong to the interrupted utterance
        if self._muted and self._mute_until is not None and t0 + n / self.sr > self._mute_until:
            tail_from = int(np.clip(round((self._mute_until - t0) * self.sr), 0, n))
            self._unmute(self._mute_until)
        last = self.agent_vad.last_speech_t
        if self._muted and last is not None and t0 + n / self.sr - last >= RELEASE_S:
            # the agent's stream has been silent for RELEASE_S: whatever was interrupted (a
            # backchannel, an utterance with no transcript) is over; its next one plays
            self._unmute(last)
        cut = None
        for ev in self.user_vad.push(user):
            if ev.kind != "start":
                continue
            self.user_onsets += 1
            if self.agent_speaking(ev.t):
                cut = self._barge_in(ev.t, now)
        out = agent.copy()
        out[:tail_from] = 0.0
        if self._muted:
            # mute from the onset's block position on (earlier samples of this block were heard
            # before the user spoke; the cut is at the block, not the onset, when it lies earlier)
            start = 0 if cut is None else int(np.clip(round((cut - t0) * self.sr), 0, n))
            out[start:] = 0.0
        return out

    def _unmute(self, t: float) -> None:
        """The interrupted utterance is over at ``t``: the agent's next one plays."""
        self._muted, self._mute_until = False, None
        if self.events:
            self.events[-1].agent_muted_until = t

    def interrupt(self, t: float, kind: str = "manual", sequence: int | None = None) -> BargeInEvent:
        """An interrupt requested from outside (the service's ``/interrupt``) at ``t``: the same
        reaction as a detected barge-in; ``sequence`` (when given) becomes the new number."""
        if sequence is not None:
            self.sequence = int(sequence) - 1
        self._barge_in(t, t, kind)
        return self.events[-1]

    def _barge_in(self, onset_t: float, now: float, kind: str = "user_interrupt") -> float:
        self.sequence += 1
        self._mute_until = next((t for t in self.turn_ends if t > onset_t), None)
        flushed = (
            int(self.verbal.stop(now)) if self.verbal is not None and hasattr(self.verbal, "stop") else 0
        )
        if self.gen is not None:
            self.gen.set_intention(None)
        self._muted = True
        ev = BargeInEvent(
            self.sequence, onset_t, now, self.clock() if self.clock else now, flushed, kind=kind
        )
        self.events.append(ev)
        if self.on_event is not None:
            self.on_event(ev)
        log.info(
            "%s #%d: onset at %.2fs, agent speech stopped at %.2fs (%d utterances cut or flushed)",
            "barge-in" if kind == "user_interrupt" else f"interrupt ({kind})",
            self.sequence,
            onset_t,
            ev.stopped_t,
            flushed,
        )
        return onset_t

    def listening(self, chunk: int, t: float) -> None:
        """Chunk ``chunk`` (generated at ``t``) is the first since the newest barge-in."""
        if self.events and self.events[-1].listening_chunk is None:
            self.events[-1].listening_chunk, self.events[-1].listening_t = int(chunk), float(t)

    def summary(self) -> dict[str, Any]:
        """Counts and the onset -> stopped delays (median, p95, s) over every barge-in."""
        stop = np.array([e.stopped_t - e.onset_t for e in self.events])
        return {
            "barge_ins": len(self.events),
            "user_onsets": self.user_onsets,
            "vad": self.user_vad.kind,
            "stale_chunks_dropped": int(sum(e.stale_chunks_dropped for e in self.events)),
            "verbal_flushed": int(sum(e.verbal_flushed for e in self.events)),
            "onset_to_stop_median_s": float(np.median(stop)) if len(stop) else float("nan"),
            "onset_to_stop_p95_s": float(np.percentile(stop, 95)) if len(stop) else float("nan"),
            "events": [asdict(e) for e in self.events],
        }
