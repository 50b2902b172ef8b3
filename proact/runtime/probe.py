"""Measuring the motion service at the user's boundary: a real HTTP client POSTs audio with
a planted onset, a real WebSocket client receives the frames, both on loopback.

Definitions (the figures ``tests/runtime/test_serve_boundary.py`` and
``experiments/live/boundary_latency.py`` report):

- **planted onset**: a speech burst (user speech of a synthesised session, trimmed to start
  at its first millisecond above -50 dBFS, the threshold of
  :func:`~proact.runtime.session.synthesize_barge_in_session`) is the whole ``POST /audio``
  body, so the onset is the body's first sample. The service answers ``at``: the session
  time the first sample was written at. The onset's session time is ``at``.
- **conditioned frame**: a frame message carries ``audio_t`` (the audio time its motion
  belongs to: audio frame ``g`` -> ``g / 30`` s) and ``held``. The first frame
  *conditioned on the onset* is the first frame received with ``held`` false and
  ``audio_t + 1/30 > at`` -- the frame whose audio interval ``[audio_t, audio_t + 1/30)``
  covers the onset, or the first fresh one after it when that one was dropped.
- **POST -> first conditioned frame**: its receive time minus the time the POST was sent,
  both ``time.perf_counter`` of the client process.
- **POST barge-in -> speech stopped**: with the agent speaking (its voice POSTed on the
  agent channel), a user burst is POSTed; the latency is the receive time of the
  ``interrupt`` message (sent when the runtime has stopped the agent's speech) minus the
  POST's send time. The service's own ``stopped_t - at`` is kept beside it.
"""

from __future__ import annotations

import asyncio
import base64
import json
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from proact.core.constants import FPS
from proact.errors import ConfigError

#: a planted onset is the first millisecond of the burst above this level
ONSET_DBFS = -50.0


class SlowWarmup:
    """A generator whose warm-up takes ``delay_s`` longer (its first ``reset``, which ends the
    warm-up, sleeps): a stand-in for a compile or a slow disk, so that a clock started before
    the warm-up would show in the stamps."""

    def __init__(self, gen: Any, delay_s: float) -> None:
        self._gen, self._delay = gen, float(delay_s)

    def reset(self) -> None:
        if self._delay:
            time.sleep(self._delay)
            self._delay = 0.0
        self._gen.reset()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._gen, name)


def speech_burst(seconds: float, sr: int, seed: int = 0, channel: int = 1) -> np.ndarray:
    """``seconds`` of one speaker's synthesised speech at ``sr``, starting at its onset (the
    first ms above :data:`ONSET_DBFS`); channel 1 is the user's voice, 0 the agent's."""
    from proact.runtime.session import synthesize_session

    x = synthesize_session(max(20.0, 4 * seconds), seed=seed, sr=sr).audio[channel]
    ms = sr // 1000
    rms = np.sqrt(np.mean(x[: len(x) // ms * ms].reshape(-1, ms) ** 2, axis=1))
    # a stretch that is speech throughout its first 100 ms, so the onset is a real one
    loud = rms > 10 ** (ONSET_DBFS / 20)
    for i in np.flatnonzero(loud[1:] & ~loud[:-1]) + 1:
        if loud[i : i + 100].all() and (i + int(seconds * 1000)) * ms <= len(x):
            return x[i * ms : (i + int(seconds * 1000)) * ms].astype(np.float32)
    raise ConfigError(f"no {seconds:g} s speech stretch in the synthetic session (seed {seed})")


def pcm16_b64(x: np.ndarray) -> str:
    return base64.b64encode((np.clip(x, -1, 1 - 2**-15) * 32768).astype("<i2").tobytes()).decode("ascii")


def post_audio(
    base: str, channel: str, x: np.ndarray, sr: int, client: Any = None
) -> tuple[float, dict, int]:
    """POST ``x`` to ``base``/audio -> (perf_counter when sent, answer, status)."""
    import httpx

    body = {"channel": channel, "sr": sr, "pcm16": pcm16_b64(x)}
    http = client or httpx
    t = time.perf_counter()
    r = http.post(f"{base}/audio", json=body, timeout=10.0)
    return t, r.json(), r.status_code


@dataclass
class Recording:
    """What a WebSocket reader received: (perf_counter, message) in order."""

    frames: list[tuple[float, dict]] = field(default_factory=list)
    interrupts: list[tuple[float, dict]] = field(default_factory=list)
    hello: dict | None = None
    ended: bool = False

    def first_conditioned(self, onset_t: float, after: float = 0.0) -> tuple[float, dict] | None:
        """The first fresh frame received after ``after`` whose audio interval ends past ``onset_t``."""
        for rt, m in self.frames:
            if (
                rt >= after
                and not m.get("held")
                and m.get("audio_t") is not None
                and m["audio_t"] + 1.0 / FPS > onset_t
            ):
                return rt, m
        return None

    def first_interrupt(self, after: float, source: str | None = None) -> tuple[float, dict] | None:
        for rt, m in self.interrupts:
            if rt >= after and (source is None or m.get("source") == source):
                return rt, m
        return None

    def playing_at(self, t: float) -> dict | None:
        """The last frame received at or before perf time ``t``."""
        last = None
        for rt, m in self.frames:
            if rt > t:
                break
            last = m
        return last


async def record(
    url: str, stop: asyncio.Event | threading.Event, rec: Recording, open_timeout: float = 60.0
) -> None:
    """Read ``url`` (``/motion``) into ``rec`` until ``stop`` is set or the stream ends."""
    import websockets

    async with websockets.connect(url, open_timeout=open_timeout, max_queue=None) as ws:
        while not stop.is_set():
            try:
                raw = await asyncio.wait_for(ws.recv(), timeout=0.5)
            except TimeoutError:
                continue
            except websockets.ConnectionClosed:
                break
            now = time.perf_counter()
            m = json.loads(raw)
            kind = m.get("type")
            if kind == "frame":
                m.pop("values", None)  # the stamps are what is measured; a long run keeps no joints
                rec.frames.append((now, m))
            elif kind == "interrupt":
                rec.interrupts.append((now, m))
            elif kind == "hello":
                rec.hello = m
            elif kind == "end":
                rec.ended = True
                break


class ServiceThread:
    """The motion service on 127.0.0.1 in a thread of this process (uvicorn, a real socket):
    ``base`` is its URL once :meth:`start` returns."""

    def __init__(self, app: Any, limits: Any, port: int = 0) -> None:
        from proact.runtime.serve import make_server

        self.app = app
        self.server = make_server(app, "127.0.0.1", port, limits)
        self.thread = threading.Thread(target=self.server.run, name="motion-service", daemon=True)
        self.base = ""

    def start(self, timeout_s: float = 60.0) -> ServiceThread:
        self.thread.start()
        deadline = time.monotonic() + timeout_s
        while not self.server.started:
            if time.monotonic() > deadline or not self.thread.is_alive():
                raise ConfigError("the motion service did not start")
            time.sleep(0.02)
        sock = self.server.servers[0].sockets[0]
        self.base = f"http://127.0.0.1:{sock.getsockname()[1]}"
        return self

    def stop(self, timeout_s: float = 30.0) -> None:
        self.server.should_exit = True
        self.thread.join(timeout_s)


def wait_running(base: str, timeout_s: float = 120.0) -> list[dict]:
    """Poll ``/health`` until it says ``running`` -> every answer seen (the warm-up's too)."""
    import httpx

    seen = []
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            h = httpx.get(f"{base}/health", timeout=5.0).json()
        except httpx.HTTPError:
            time.sleep(0.2)
            continue
        h = h.get("proact", h)
        seen.append(h)
        if h["status"] != "warming_up":
            return seen
        time.sleep(0.1)
    raise ConfigError(f"{base}: still warming up after {timeout_s:g} s")
