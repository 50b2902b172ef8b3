"""Where the runtime's outputs go: motion frames, verbal prefills, nothing else.

Motion sinks receive one denormalised motion vector per 30 fps frame:

- :class:`RecorderSink` keeps every frame (the deployment check reads it back),
- :class:`BVHFileSink` writes a BVH file any tool can open,
- :class:`BVHSocketSink` streams BVH frames over a local TCP socket for virtual
  characters (the paper's virtual-agent setting): a client receives the BVH header once,
  then one text line of channel values per frame. :func:`receive_bvh` is the matching
  receiver a Blender operator (or anything else) can call.

Verbal sinks receive the Cognitive System's dialogue prefills: :class:`LoggingVerbalSink`
records them; :class:`OpenAIVerbalSink` turns each into a spoken-style reply through any
OpenAI-compatible chat endpoint (the stand-in for the omni-modal model's prompt injection).
"""

from __future__ import annotations

import json
import logging
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from proact.cognitive.llm.base import LLMRequest
from proact.cognitive.llm.openai_backend import OpenAIBackend
from proact.data.bvh.convert import vectors_to_bvh
from proact.data.bvh.parse import parse_hierarchy
from proact.data.bvh.write import format_bvh, write_bvh
from proact.errors import ConfigError

log = logging.getLogger(__name__)


class MotionSink(Protocol):
    def push(self, t: float, frame: np.ndarray) -> None: ...

    def close(self) -> None: ...


class RecorderSink:
    """Keeps ``(t, frame)`` pairs; ``frames()`` -> (T, D)."""

    def __init__(self) -> None:
        self.times: list[float] = []
        self._frames: list[np.ndarray] = []

    def push(self, t: float, frame: np.ndarray) -> None:
        self.times.append(t)
        self._frames.append(np.asarray(frame, dtype=np.float32).copy())

    def frames(self) -> np.ndarray:
        return np.stack(self._frames) if self._frames else np.zeros((0, 0), np.float32)

    def close(self) -> None:
        pass


def _human_format(fmt: Any) -> Any:
    if getattr(fmt, "kind", "") != "human_expmap":
        raise ConfigError(
            f"BVH output needs a human skeleton motion format, got {getattr(fmt, 'kind', fmt)!r} "
            "(the G1 format drives the robot, not a BVH character)"
        )
    return fmt


def bvh_header(fmt: Any, fps: int = 30) -> str:
    """The HIERARCHY + MOTION preamble for a stream of unknown length (``Frames: 0``)."""

    zero = np.zeros((1, _human_format(fmt).dim), np.float32)
    text = format_bvh(vectors_to_bvh(zero, fmt, fps=fps))
    head = text[: text.index("MOTION")]
    return head + f"MOTION\nFrames: 0\nFrame Time: {1.0 / fps:.8f}\n"


def bvh_lines(fmt: Any, frames: np.ndarray, fps: int = 30) -> list[str]:
    m = vectors_to_bvh(np.asarray(frames, np.float32), fmt, fps=fps)
    return [" ".join(f"{v:.4f}" for v in row) for row in m.frames]


class BVHFileSink:
    """Accumulates frames and writes one BVH file on close."""

    def __init__(self, path: str | Path, fmt: Any, fps: int = 30) -> None:
        self.path, self.fmt, self.fps = Path(path), _human_format(fmt), fps
        self._frames: list[np.ndarray] = []

    def push(self, t: float, frame: np.ndarray) -> None:
        self._frames.append(np.asarray(frame, np.float32))

    def close(self) -> None:
        if self._frames:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            write_bvh(self.path, vectors_to_bvh(np.stack(self._frames), self.fmt, fps=self.fps))


class BVHSocketSink:
    """Streams BVH frames to every client connected to ``host:port`` (loopback by default).

    Frames are converted and sent from a background thread so a slow client never slows
    the behavioral loop; a client that cannot keep up loses frames (counted), it never
    blocks the stream.
    """

    def __init__(self, fmt: Any, host: str = "127.0.0.1", port: int = 0, fps: int = 30, max_queue: int = 300):
        self.fmt, self.fps = _human_format(fmt), fps
        self.header = bvh_header(fmt, fps).encode()
        self._srv = socket.create_server((host, port))
        self._srv.settimeout(0.2)
        self.address = self._srv.getsockname()[:2]
        self._clients: list[socket.socket] = []
        self._queue: list[np.ndarray] = []
        self._cv = threading.Condition()
        self._closed = False
        self.max_queue = max_queue
        self.sent = 0
        self.dropped = 0
        self._threads = [
            threading.Thread(target=self._accept, daemon=True),
            threading.Thread(target=self._send, daemon=True),
        ]
        for th in self._threads:
            th.start()

    def _accept(self) -> None:
        while not self._closed:
            try:
                conn, _ = self._srv.accept()
            except (TimeoutError, OSError):
                continue
            try:
                conn.sendall(self.header)
            except OSError:
                conn.close()
                continue
            with self._cv:
                self._clients.append(conn)

    def _send(self) -> None:
        while True:
            with self._cv:
                while not self._queue and not self._closed:
                    self._cv.wait(0.2)
                if self._closed and not self._queue:
                    return
                batch, self._queue = self._queue, []
                clients = list(self._clients)
            data = ("\n".join(bvh_lines(self.fmt, np.stack(batch), self.fps)) + "\n").encode()
            for c in clients:
                try:
                    c.sendall(data)
                except OSError:
                    with self._cv:
                        if c in self._clients:
                            self._clients.remove(c)
                    c.close()
            self.sent += len(batch)

    def push(self, t: float, frame: np.ndarray) -> None:
        with self._cv:
            if len(self._queue) >= self.max_queue:
                self._queue.pop(0)
                self.dropped += 1
            self._queue.append(np.asarray(frame, np.float32))
            self._cv.notify()

    def close(self) -> None:
        with self._cv:
            self._closed = True
            self._cv.notify_all()
        for th in self._threads:
            th.join(timeout=2.0)
        with self._cv:
            for c in self._clients:
                c.close()
            self._clients.clear()
        self._srv.close()


def receive_bvh(
    host: str,
    port: int,
    on_frame: Callable[[np.ndarray], None],
    max_frames: int | None = None,
    timeout_s: float = 10.0,
) -> tuple[str, int]:
    """Connect to a :class:`BVHSocketSink`, parse its header and call ``on_frame(values)``
    for every frame line; returns (header text, frames received). Stops at ``max_frames``,
    when the sender closes, or after ``timeout_s`` without data."""

    with socket.create_connection((host, port), timeout=timeout_s) as s:
        buf = b""
        header = None
        n = 0
        n_ch = 0
        while max_frames is None or n < max_frames:
            try:
                chunk = s.recv(65536)
            except TimeoutError:
                break
            if not chunk:
                break
            buf += chunk
            if header is None:
                marker = buf.find(b"Frame Time:")
                end = buf.find(b"\n", marker) if marker >= 0 else -1
                if end < 0:
                    continue
                header, buf = buf[: end + 1].decode(), buf[end + 1 :]
                _, channels = parse_hierarchy(header[: header.index("MOTION")])
                n_ch = sum(len(c) for c in channels)
            *lines, buf = buf.split(b"\n")
            for line in lines:
                vals = np.array(line.split(), dtype=np.float64)
                if vals.size != n_ch:
                    continue  # a partial line cannot happen on TCP; skip anything malformed
                on_frame(vals)
                n += 1
                if max_frames is not None and n >= max_frames:
                    break
        return header or "", n


# ---------------------------------------------------------------------------- verbal


@dataclass
class VerbalEvent:
    t: float
    prefill: str
    interrupt: bool
    reply: str | None = None
    latency_s: float | None = None
    error: str | None = None
    # speech output: when the utterance plays (queued behind the one playing), and what a
    # barge-in did to it (cut while playing, or flushed from the queue before it started)
    start_t: float | None = None
    end_t: float | None = None
    cut_t: float | None = None
    flushed: bool = False


WORDS_PER_S = 2.5  # speaking rate the output queue assumes for an utterance's duration


class LoggingVerbalSink:
    """Records every dialogue prefill (and logs it) for the report, and keeps the agent's
    speech output queue: utterances play one after the other, each for its word count at
    :data:`WORDS_PER_S`; :meth:`stop` (a barge-in) cuts the one playing and flushes the rest."""

    def __init__(self) -> None:
        self.events: list[VerbalEvent] = []
        self.stops: list[float] = []

    async def say(self, t: float, prefill: str, interrupt: bool) -> VerbalEvent:
        ev = VerbalEvent(t=t, prefill=prefill, interrupt=interrupt)
        busy = [e.end_t for e in self.events if e.end_t is not None and e.cut_t is None and not e.flushed]
        ev.start_t = max([t, *busy]) if not interrupt else t  # an interrupting line does not queue
        ev.end_t = ev.start_t + max(1, len(prefill.split())) / WORDS_PER_S
        self.events.append(ev)
        log.info("t=%.1fs dialogue prefill%s: %s", t, " (interrupt)" if interrupt else "", prefill)
        return ev

    def speaking(self, t: float) -> bool:
        """Whether an utterance is playing at ``t``."""
        return any(
            e.start_t is not None and e.start_t <= t < (e.cut_t or e.end_t or t) and not e.flushed
            for e in self.events
        )

    def stop(self, t: float) -> int:
        """Stop speaking at ``t``: the utterance playing is cut, queued ones are flushed.
        Returns how many utterances were cut or flushed."""
        n = 0
        for e in self.events:
            if e.flushed or e.cut_t is not None or e.start_t is None or e.end_t is None or e.end_t <= t:
                continue
            if e.start_t <= t:
                e.cut_t = t
            else:
                e.flushed = True
            n += 1
        self.stops.append(t)
        if n:
            log.info("t=%.2fs agent speech stopped: %d utterance(s) cut or flushed", t, n)
        return n

    async def aclose(self) -> None:
        pass


@dataclass
class OpenAIVerbalSink(LoggingVerbalSink):
    """Asks an OpenAI-compatible chat model to voice the prefill as one short utterance."""

    model: str = "gpt-4.1-mini"
    base_url: str | None = None
    api_key_env: str = "OPENAI_API_KEY"
    timeout_s: float = 10.0
    events: list[VerbalEvent] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._backend = OpenAIBackend(
            model=self.model,
            base_url=self.base_url,
            api_key_env=self.api_key_env,
            timeout_s=self.timeout_s,
            response_format="none",
        )

    async def say(self, t: float, prefill: str, interrupt: bool) -> VerbalEvent:
        ev = await super().say(t, prefill, interrupt)
        req = LLMRequest(
            messages=[
                {
                    "role": "system",
                    "content": "You are the voice of a social robot. Say the intended content as one "
                    'short, natural spoken sentence. Reply with a JSON object {"reply": str}.',
                },
                {
                    "role": "user",
                    "content": json.dumps({"intended_content": prefill, "interrupting": interrupt}),
                },
            ],
            max_tokens=80,
            purpose="verbal",
        )
        t0 = time.perf_counter()
        try:
            resp = await self._backend.complete(req)
            ev.reply = str((resp.parsed or {}).get("reply", resp.raw_text))
        except Exception as exc:  # the verbal channel must never take the runtime down
            ev.error = f"{type(exc).__name__}: {exc}"
        ev.latency_s = time.perf_counter() - t0
        return ev

    async def aclose(self) -> None:
        await self._backend.aclose()
