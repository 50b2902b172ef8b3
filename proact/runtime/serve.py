"""The motion service: ``python -m proact.runtime serve``, the generator on one host and the
robot, a Blender character or a viewer elsewhere.

FastAPI on uvicorn. The wall-clock :class:`~proact.runtime.loop.DualSystemRuntime` runs as a
task of the server's event loop (its CPU work in worker threads, as always) and publishes
every 30 fps frame to :class:`Broadcast`, which hands it to each client's bounded queue.

**One session clock.** Everything the service stamps -- ``/audio`` writes, frames,
interrupts, ``/health`` -- reads the runtime's session clock
(:meth:`~proact.runtime.loop.DualSystemRuntime.session_time`), which starts when warm-up
ends. During warm-up ``/health`` says ``"status": "warming_up"`` with ``t`` null, and
``POST /audio`` is **refused with 503** (nothing is buffered: audio stamped before session
time 0 would be heard late by exactly the warm-up; a client retries once ``/health`` says
``running``).

proact's protocol (``protocol=proact``, the default):

- ``GET  /health``: status, session ``t``, frames, chunks, late chunks (generator stalls),
  hurried chunks (solved in fewer steps to stay on time), dropped frames, the interruption sequence, the live clients' sent/dropped counts
  (``clients``), how many have left (``clients_departed``) and the last
  :data:`RECENT_DEPARTED` of them (``departed_recent``);
- ``WS   /motion``: a ``hello`` message (fps, motion format, dims, joint names, ``client``:
  the id /health counts it under, the BVH header for human formats), then ``{"type":
  "frame", "seq": n, "t": session s it was published, "audio_t": the audio time the
  motion belongs to, "held": bool, "time": unix s, "interrupt_seq": k, "values": [...]}``
  per frame (``?format=bvh`` sends ``"line"`` instead of ``values``; a held frame repeats
  the last fresh one and carries its ``audio_t``), ``{"type": "interrupt", ...}`` when a
  barge-in or an interrupt request happens, and ``{"type": "end"}`` before the socket
  closes (at the session's end and on SIGINT/SIGTERM);
- ``POST /audio``: ``{"channel": "user"|"agent", "sr": Hz, "pcm16": base64}`` -- 16-bit
  mono samples at the session's rate, written into that stream from the session clock's
  current position on;
- ``POST /intention``: ``{"text": str | null}`` -- the ControlNet intention from the next chunk;
- ``POST /interrupt``: ``{"sequence": int, "type": "user_interrupt"|"manual"|"agent_self"}``
  -- stop the agent's speech and drop stale motion, as a barge-in does; a sequence not above
  the current one is stale and refused with 409 (the authors' server answers 200
  ``"ignored"`` instead; ``protocol=official`` does that).

``protocol=official`` mounts the authors' routes instead
(:mod:`proact.runtime.official_protocol`).

Faults (:mod:`proact.runtime.wire`): a malformed field is a 422 naming it, a body over
``max_body_bytes`` a 413; bodies are parsed and decoded in a worker thread. A connection
that has not completed its request within ``handshake_timeout_s`` is closed.

A client never slows the generator: ``push`` only enqueues (``put_nowait``); a full queue
drops that client's oldest frame and counts it (``dropped``) while every other client and
the runtime go on. A client that vanishes is removed when its send fails. On SIGINT/SIGTERM
the runtime is asked to stop, its sinks close (every client is sent ``end``), the queues
drain for up to ``shutdown_drain_s``, and then uvicorn shuts down.
"""

# no ``from __future__ import annotations``: FastAPI reads the endpoint annotations
# (WebSocket, Request, imported when the app is built) as objects, not as names to look up here
import asyncio
import json
import logging
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from proact._lazy import require
from proact.core.constants import FPS
from proact.errors import ConfigError
from proact.runtime import wire

log = logging.getLogger(__name__)

#: departed clients whose final counts /health still lists (the rest are only counted)
RECENT_DEPARTED = 16
#: the kinds of interrupt a request may name (the authors' InterruptionType values)
INTERRUPT_TYPES = ("user_interrupt", "manual", "agent_self")


@dataclass(frozen=True)
class ServeLimits:
    """The service's limits and timeouts (configs/runtime/serve.yaml, the one home)."""

    max_queue: int  # frames a WebSocket client may fall behind before its oldest are dropped
    max_body_bytes: int  # a larger request body is refused with 413
    handshake_timeout_s: float  # a connection without a complete request by then is closed
    keep_alive_s: int  # uvicorn's timeout_keep_alive: an idle keep-alive connection is closed
    max_header_bytes: int  # uvicorn's h11_max_incomplete_event_size
    ws_ping_interval_s: float | None  # WebSocket pings (None: off)
    ws_ping_timeout_s: float | None  # a peer that does not answer a ping by then is dropped
    shutdown_drain_s: float  # on a signal, how long the clients' queues may take to drain
    max_clients: int = 32  # motion clients served at once; the next get close 1013 (0: no limit)

    @classmethod
    def from_cfg(cls, cfg: Any) -> "ServeLimits":
        """The limits of a ``serve`` command's options (every key required)."""

        def opt(key: str) -> float | None:
            return None if cfg[key] is None else float(cfg[key])

        lim = cls(
            max_queue=int(cfg["max_queue"]),
            max_body_bytes=int(cfg["max_body_bytes"]),
            handshake_timeout_s=float(cfg["handshake_timeout_s"]),
            keep_alive_s=int(cfg["keep_alive_s"]),
            max_header_bytes=int(cfg["max_header_bytes"]),
            ws_ping_interval_s=opt("ws_ping_interval_s"),
            ws_ping_timeout_s=opt("ws_ping_timeout_s"),
            shutdown_drain_s=float(cfg["shutdown_drain_s"]),
            max_clients=int(cfg["max_clients"]),
        )
        if lim.max_queue < 1 or lim.max_body_bytes < 1 or lim.handshake_timeout_s <= 0:
            raise ConfigError("serve: max_queue and max_body_bytes must be >= 1 and handshake_timeout_s > 0")
        if lim.max_clients < 0:
            raise ConfigError(f"serve: max_clients must be >= 0 (0: no limit), got {lim.max_clients}")
        return lim


class ClientLimit(Exception):
    """The service already serves ``max_clients`` motion clients (the WebSocket is closed
    with 1013, try again later)."""

    code = 1013


class Encoded(str):
    """A message already encoded as JSON text (a frame, shared by every client's queue)."""

    type = "frame"


@dataclass
class Client:
    """One WebSocket client: its bounded queue and counts."""

    id: int
    queue: asyncio.Queue
    fmt: str = "values"
    sent: int = 0
    dropped: int = 0
    connected_t: float = field(default_factory=time.time)

    def offer(self, msg: dict | Encoded) -> None:
        """Enqueue without waiting: a full queue loses its oldest message (counted)."""
        if self.queue.full():
            try:
                self.queue.get_nowait()
                self.dropped += 1
            except asyncio.QueueEmpty:  # pragma: no cover - emptied by the sender meanwhile
                pass
        self.queue.put_nowait(msg)

    def stats(self) -> dict:
        return {
            "id": self.id,
            "format": self.fmt,
            "sent": self.sent,
            "dropped": self.dropped,
            "queued": self.queue.qsize(),
        }


class Broadcast:
    """A motion sink that fans frames out to the connected clients, sequence-numbered.

    Args:
        motion_format: the generator's (``kind``, ``dim``, joint names, BVH conversion).
        max_queue: frames a client may fall behind before its oldest are dropped.
        interrupt_seq: callable returning the current interruption sequence (0 without).
        shown_frame: callable returning the audio-frame index of the motion just published
            (``DualSystemRuntime.shown_frame``); its time ``g / FPS`` is the frame's ``audio_t``.
    """

    def __init__(
        self,
        motion_format: Any,
        max_queue: int,
        interrupt_seq: Any = None,
        shown_frame: Any = None,
        max_clients: int = 0,
    ) -> None:
        if max_queue < 1:
            raise ConfigError(f"serve: max_queue must be >= 1, got {max_queue}")
        self.fmt, self.max_queue = motion_format, int(max_queue)
        self.max_clients, self.refused = int(max_clients), 0
        self.interrupt_seq = interrupt_seq or (lambda: 0)
        self.shown_frame = shown_frame or (lambda: None)
        self.clients: dict[int, Client] = {}
        self.departed = 0
        self.recent: deque[dict] = deque(maxlen=RECENT_DEPARTED)  # final counts of the last clients that left
        self.seq = 0
        self._next_id = 0
        self._last_shown: int | None = None
        self.last_t: float | None = None
        self.closed = False

    def hello(self) -> dict:
        from proact.runtime.sinks import bvh_header

        kind = getattr(self.fmt, "kind", "")
        msg: dict[str, Any] = {
            "type": "hello",
            "fps": FPS,
            "format": kind,
            "dim": int(getattr(self.fmt, "dim", 0)),
        }
        names = getattr(self.fmt, "joint_names", None) or getattr(
            getattr(self.fmt, "skeleton", None), "names", None
        )
        if names:
            msg["joint_names"] = list(names)
        if kind == "human_expmap":
            msg["bvh_header"] = bvh_header(self.fmt)
        return msg

    def connect(self, fmt: str = "values") -> Client:
        if fmt not in ("values", "bvh"):
            raise ConfigError(f"format={fmt!r}; expected values or bvh")
        if fmt == "bvh" and getattr(self.fmt, "kind", "") != "human_expmap":
            raise ConfigError(
                "format=bvh needs a human skeleton motion format; this generator streams "
                f"{getattr(self.fmt, 'kind', '?')!r} joint vectors"
            )
        if self.max_clients and len(self.clients) >= self.max_clients:
            # every client costs the event loop a send per frame (30 / s), on the loop that
            # also feeds the real-time path: past the limit a burst would starve it
            self.refused += 1
            raise ClientLimit(f"the service already serves {len(self.clients)} motion clients (max_clients)")
        self._next_id += 1
        c = Client(self._next_id, asyncio.Queue(self.max_queue), fmt)
        self.clients[c.id] = c
        if self.closed:
            c.offer({"type": "end", "seq": self.seq})
        return c

    def disconnect(self, c: Client) -> None:
        if self.clients.pop(c.id, None) is not None:
            self.departed += 1
            self.recent.append(c.stats())

    def push(self, t: float, frame: np.ndarray) -> None:
        from proact.runtime.sinks import bvh_lines

        values = np.asarray(frame, np.float32)
        g = self.shown_frame()
        held = g is not None and g == self._last_shown
        self._last_shown = g
        base = {
            "type": "frame",
            "seq": self.seq,
            "t": round(float(t), 4),
            "audio_t": None if g is None else round(g / FPS, 4),
            "held": held,
            "time": time.time(),
            "interrupt_seq": int(self.interrupt_seq()),
        }
        self.seq += 1
        self.last_t = float(t)
        # encoded once per frame, not once per client: 200 clients must not mean 200 JSON encodings
        text: dict[str, str] = {}
        for c in list(self.clients.values()):
            if c.fmt not in text:
                extra = (
                    {"line": bvh_lines(self.fmt, values[None], FPS)[0]}
                    if c.fmt == "bvh"
                    else {"values": values.tolist()}
                )
                text[c.fmt] = json.dumps({**base, **extra})
            c.offer(Encoded(text[c.fmt]))

    def event(self, msg: dict) -> None:
        for c in list(self.clients.values()):
            c.offer(msg)

    def close(self) -> None:
        self.closed = True
        for c in list(self.clients.values()):
            c.offer({"type": "end", "seq": self.seq})

    async def drained(self, timeout_s: float) -> bool:
        """Wait until every client's queue is empty (its ``end`` sent) or ``timeout_s`` passes."""
        deadline = time.perf_counter() + timeout_s
        while any(c.queue.qsize() for c in self.clients.values()) and time.perf_counter() < deadline:
            await asyncio.sleep(0.02)
        return not any(c.queue.qsize() for c in self.clients.values())

    def stats(self) -> dict:
        return {
            "clients": [c.stats() for c in self.clients.values()],
            "clients_departed": self.departed,
            "clients_refused": self.refused,
            "departed_recent": list(self.recent),
        }


def write_audio(runtime: Any, channel: int, x: np.ndarray, t: float) -> int:
    """Write samples ``x`` into stream ``channel`` of the live session from session time ``t``
    on (the audio due from now) -> samples written (0 past the session's end).

    The feeder reads block ``i`` (session time ``[i, i + 1) * feed_s``) once the session clock
    has passed its end, so every sample at or after ``t`` is still unread when it is written."""
    sr = runtime.session.sr
    a = int(round(t * sr))
    buf = runtime.session.audio
    b = min(buf.shape[1], a + len(x))
    if b > a:
        buf[channel, a:b] = x[: b - a]
    return max(0, b - a)


def _audio_body(raw: bytes, sr: int) -> tuple[int, np.ndarray]:
    """``POST /audio``'s (channel, float samples) from its raw body (worker thread)."""
    body = wire.parse_object(raw)
    ch = {"agent": 0, "user": 1}[wire.one_of(body, "channel", ("user", "agent"))]
    got = wire.strict_int(body, "sr", 1, 1_000_000)
    if got != sr:
        raise wire.FieldError(
            "sr",
            f"{got} Hz but the session runs at {sr} Hz; resample before sending "
            "(protocol=official resamples)",
        )
    return ch, wire.pcm16_samples(wire.b64_field(body, "pcm16"))


def build_app(
    runtime: Any,
    limits: ServeLimits,
    *,
    protocol: str = "proact",
    official_stats: Any = None,
    on_done: Any = None,
) -> Any:
    """The FastAPI app serving ``runtime`` (a wall-clock DualSystemRuntime, not started): the
    runtime runs for the app's lifespan; ``protocol`` picks proact's routes
    (:func:`_control_routes`, :func:`_motion_route`) or the authors'
    (:func:`proact.runtime.official_protocol.mount`, with ``official_stats``)."""
    fastapi = require("fastapi", "the motion service")
    if protocol not in ("proact", "official"):
        raise ConfigError(f"serve: protocol={protocol!r}; expected proact or official")
    barge = runtime.barge
    if protocol == "official":
        from proact.runtime.official_protocol import make_hub, mount

        hub: Broadcast = make_hub(runtime, limits.max_queue, official_stats, limits.max_clients)
    else:
        hub = Broadcast(
            runtime.gen.motion_format if hasattr(runtime.gen, "motion_format") else None,
            max_queue=limits.max_queue,
            interrupt_seq=(lambda: barge.sequence) if barge is not None else None,
            shown_frame=lambda: runtime.shown_frame,
            max_clients=limits.max_clients,
        )
    runtime.sinks.append(hub)
    state: dict[str, Any] = {
        "report": None,
        "error": None,
        "intentions": 0,
        "interrupts": 0,
        "audio_blocks": 0,
        "audio_refused_warmup": 0,
    }
    app = fastapi.FastAPI(
        title="proact motion service", lifespan=_lifespan(runtime, hub, state, on_done, limits)
    )
    app.state.hub, app.state.runtime, app.state.run, app.state.limits = hub, runtime, state, limits
    app.state.protocol = protocol
    if protocol == "official":
        mount(app, runtime, hub, state, limits)
    else:
        _control_routes(app, runtime, hub, state, limits)
        _motion_route(app, hub)
    return app


def _lifespan(runtime: Any, hub: Broadcast, state: dict[str, Any], on_done: Any, limits: ServeLimits) -> Any:
    """The app's lifespan: the runtime runs from start-up (and a watchdog closes half-open
    connections); at shutdown the runtime is asked to stop and given 10 s to report."""
    from contextlib import asynccontextmanager

    barge = runtime.barge

    async def run_runtime() -> None:
        if barge is not None:
            # every barge-in the runtime detects is announced to the clients; the VAD runs in a
            # worker thread and the client queues belong to this loop
            loop = asyncio.get_running_loop()
            barge.on_event = lambda ev: loop.call_soon_threadsafe(
                hub.event,
                {"type": "interrupt", "sequence": ev.sequence, "t": ev.stopped_t, "source": ev.kind},
            )
        try:
            state["report"] = await runtime.run_async()
        except asyncio.CancelledError:
            raise
        except Exception as exc:  # reported by /health; the server stays up to say so
            log.exception("runtime failed")
            state["error"] = f"{type(exc).__name__}: {exc}"
        finally:
            hub.close()  # the runtime closed its sinks already unless it failed before
            if on_done is not None:
                on_done(state)

    @asynccontextmanager
    async def lifespan(app: Any):
        task = asyncio.create_task(run_runtime())
        watchdog = asyncio.create_task(_handshake_watchdog(app, limits.handshake_timeout_s))
        app.state.task = task
        try:
            yield
        finally:
            watchdog.cancel()
            # the runtime ends at its next audio block and reports; cancelled if it hangs
            runtime.request_stop()
            try:
                await asyncio.wait_for(task, timeout=10.0)
            except (asyncio.CancelledError, Exception):  # noqa: BLE001 - shutting down
                task.cancel()

    return lifespan


async def _handshake_watchdog(app: Any, timeout_s: float) -> None:
    """Close every HTTP connection that has not completed a request's headers within
    ``timeout_s`` of being seen (uvicorn times out idle keep-alive connections, but not one
    that never finishes its first request: a half-open handshake would be held forever)."""
    first_seen: dict[int, float] = {}
    period = min(1.0, timeout_s / 4)
    while True:
        await asyncio.sleep(period)
        server = getattr(app.state, "server", None)
        conns = list(getattr(getattr(server, "server_state", None), "connections", ()))
        now = time.monotonic()
        alive = set()
        for proto in conns:
            # uvicorn's HTTP protocols (h11, httptools) set ``cycle`` once a request's headers
            # are in; a WebSocket connection is a protocol without it after the upgrade
            if not hasattr(proto, "cycle") or proto.cycle is not None:
                continue
            alive.add(id(proto))
            t0 = first_seen.setdefault(id(proto), now)
            transport = getattr(proto, "transport", None)
            if now - t0 >= timeout_s and transport is not None and not transport.is_closing():
                log.info("closing a connection without a complete request after %.1f s", now - t0)
                transport.close()
        for k in set(first_seen) - alive:
            del first_seen[k]


def _health(runtime: Any, hub: Broadcast, state: dict[str, Any]) -> dict:
    rep, barge, t = state["report"], runtime.barge, runtime.session_time()
    status = (
        "error"
        if state["error"]
        else "finished"
        if rep is not None
        else "warming_up"
        if t is None
        else "running"
    )
    return {
        "status": status,
        "error": state["error"],
        "t": t,
        "frames_sent": hub.seq,
        "chunks": rep.chunks if rep else None,
        "late_chunks": rep.late_chunks if rep else None,
        "hurried_chunks": rep.hurried_chunks if rep else None,
        "dropped_frames": rep.dropped_frames if rep else None,
        "interrupt_seq": barge.sequence if barge is not None else 0,
        "intentions": state["intentions"],
        "interrupts": state["interrupts"],
        "audio_blocks": state["audio_blocks"],
        "audio_refused_warmup": state["audio_refused_warmup"],
        **hub.stats(),
    }


def warming_up(state: dict[str, Any]) -> Any:
    """The 503 answer to audio sent before the session clock started."""
    from fastapi.responses import JSONResponse

    state["audio_refused_warmup"] += 1
    return JSONResponse(
        {
            "error": "warming up: the session clock has not started, so this audio has no session "
            "time to be written at; nothing was kept. Retry when GET /health says "
            "status=running"
        },
        status_code=503,
        headers={"Retry-After": "1"},
    )


async def read_request(request: Any, limits: ServeLimits, parse: Any, *args: Any) -> Any:
    """``parse(raw_body, *args)`` in a worker thread -> its value, or the 413/422 response."""
    from fastapi.responses import JSONResponse
    from starlette.concurrency import run_in_threadpool

    try:
        raw = await wire.read_body(request, limits.max_body_bytes)
        return await run_in_threadpool(parse, raw, *args)
    except wire.BodyTooLarge as exc:
        return JSONResponse({"error": str(exc), "field": "body"}, status_code=413)
    except wire.FieldError as exc:
        return JSONResponse({"error": str(exc), "field": exc.field}, status_code=422)


def _control_routes(
    app: Any, runtime: Any, hub: Broadcast, state: dict[str, Any], limits: ServeLimits
) -> None:
    """``GET /health``, ``POST /audio``, ``POST /intention``, ``POST /interrupt``."""
    from fastapi import Request
    from fastapi.responses import JSONResponse

    barge = runtime.barge

    @app.get("/health")
    async def health() -> dict:
        return _health(runtime, hub, state)

    @app.post("/audio")
    async def audio(request: Request) -> Any:
        if runtime.session_time() is None:
            return warming_up(state)
        got = await read_request(request, limits, _audio_body, runtime.session.sr)
        if not isinstance(got, tuple):
            return got
        ch, x = got
        t = runtime.session_time()
        written = write_audio(runtime, ch, x, t)
        state["audio_blocks"] += 1
        return {"written": written, "at": t}

    @app.post("/intention")
    async def intention(request: Request) -> Any:
        body = await read_request(request, limits, wire.parse_object)
        if not isinstance(body, dict):
            return body
        text = body.get("text")
        if text is not None and not isinstance(text, str):
            return JSONResponse(
                {"error": f"text: expected a string or null, got {text!r}", "field": "text"}, status_code=422
            )
        try:
            runtime.gen.set_intention(text or None)
        except ConfigError as exc:  # e.g. an audio-only backbone has no ControlNet branch
            return JSONResponse({"error": f"intention: {exc}"}, status_code=409)
        state["intentions"] += 1
        return {"intention": text or None, "t": runtime.session_time()}

    @app.post("/interrupt")
    async def interrupt(request: Request) -> Any:
        if barge is None:
            return JSONResponse({"error": "interrupt: the service runs without barge_in=1"}, status_code=409)
        body = await read_request(request, limits, _interrupt_body)
        if not isinstance(body, tuple):
            return body
        seq, kind = body
        if seq <= barge.sequence:
            return JSONResponse(
                {
                    "error": f"interrupt: stale sequence {seq} (current {barge.sequence})",
                    "current": barge.sequence,
                },
                status_code=409,
            )
        ev = barge.interrupt(runtime.session_time() or 0.0, kind, sequence=seq)
        state["interrupts"] += 1  # announced to the clients by barge.on_event
        return {"sequence": ev.sequence, "stopped_t": ev.stopped_t}


def _interrupt_body(raw: bytes) -> tuple[int, str]:
    """``POST /interrupt``'s (sequence, type): a JSON integer >= 1 and a known type."""
    body = wire.parse_object(raw)
    return wire.strict_int(body, "sequence"), wire.one_of(body, "type", INTERRUPT_TYPES, default="manual")


async def pump(ws: Any, app: Any, c: Client) -> None:
    """Send client ``c``'s queue to ``ws`` until its ``end`` message (frames go as the JSON text
    :class:`Broadcast` encoded once for every client)."""
    transport = _transport_of(app, ws)
    while True:
        msg = await c.queue.get()
        # the client is behind while bytes wait in the transport: hand it nothing more,
        # so the backlog stays in its bounded queue (oldest dropped, counted) and what it
        # does get is fresh, instead of seconds of frames piling up in socket buffers
        while transport is not None and transport.get_write_buffer_size() > 0 and not transport.is_closing():
            await asyncio.sleep(1.0 / FPS)
        if isinstance(msg, Encoded):
            await ws.send_text(msg)
            c.sent += 1
            continue
        await ws.send_json(msg)
        c.sent += 1
        if msg["type"] == "end":
            break


async def release(hub: Broadcast, c: Client, ws: Any) -> None:
    """Forget client ``c`` (its final counts kept) and close its socket if it is still open."""
    hub.disconnect(c)
    try:
        await ws.close()
    except Exception:  # noqa: BLE001 - already closed
        pass


def _motion_route(app: Any, hub: Broadcast) -> None:
    """``WS /motion``: every published frame to each client through its own bounded queue."""
    from fastapi import WebSocket, WebSocketDisconnect

    @app.websocket("/motion")
    async def motion(ws: WebSocket, format: str = "values") -> None:  # noqa: A002 - the query name
        await ws.accept()
        try:
            c = hub.connect(format)
        except (ConfigError, ClientLimit) as exc:
            await ws.send_json({"type": "error", "error": str(exc)})
            await ws.close(code=ClientLimit.code if isinstance(exc, ClientLimit) else 1008)
            return
        try:
            # the client's id, as /health counts its frames: a client can find its own row
            await ws.send_json({**hub.hello(), "client": c.id})
            await pump(ws, app, c)
        except (WebSocketDisconnect, RuntimeError, OSError):
            pass  # the client went away: only its own queue is affected
        finally:
            await release(hub, c, ws)


SEND_BUFFER_BYTES = 16384
"""Kernel send buffer of a motion client's socket: about 25 frames of JSON, so a stalled
client's backlog builds up in its own bounded queue, where it is counted."""


def _transport_of(app: Any, ws: Any) -> Any:
    """The asyncio transport of ``ws``'s connection (uvicorn's), its socket's send buffer
    set to :data:`SEND_BUFFER_BYTES`; None under another server (then only the server's own
    flow control bounds a stalled client)."""
    import socket

    server = getattr(app.state, "server", None)
    peer = tuple(ws.scope.get("client") or ())
    for proto in getattr(getattr(server, "server_state", None), "connections", ()):
        t = getattr(proto, "transport", None)
        if t is not None and tuple(t.get_extra_info("peername") or ())[:2] == peer:
            sock = t.get_extra_info("socket")
            if sock is not None:
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, SEND_BUFFER_BYTES)
            return t
    return None


def make_server(app: Any, host: str, port: int, limits: ServeLimits) -> Any:
    """A uvicorn server for ``app`` whose first SIGINT/SIGTERM stops the runtime, lets every
    client receive ``end`` and only then shuts down (a second signal: at once)."""
    # Any: mypy takes no attribute of a module held in a variable as a base class (_Server)
    uvicorn: Any = require("uvicorn", "the motion service")
    config = uvicorn.Config(
        app,
        host=host,
        port=int(port),
        log_level="warning",
        lifespan="on",
        ws_ping_interval=limits.ws_ping_interval_s,
        ws_ping_timeout=limits.ws_ping_timeout_s,
        timeout_keep_alive=limits.keep_alive_s,
        h11_max_incomplete_event_size=limits.max_header_bytes,
    )

    class _Server(uvicorn.Server):
        draining = False

        def handle_exit(self, sig: int, frame: Any) -> None:
            loop = getattr(self, "loop", None)
            if self.draining or loop is None:
                super().handle_exit(sig, frame)
            else:
                self.draining = True
                log.info("signal %d: stopping the runtime, then the motion service", sig)
                loop.call_soon_threadsafe(lambda: asyncio.ensure_future(self.drain(sig, frame)))
            # shut down gracefully and return (uvicorn would re-raise the signal afterwards,
            # killing the process before the run's results are written)
            self._captured_signals.clear()

        async def drain(self, sig: int, frame: Any) -> None:
            app.state.runtime.request_stop()
            task = getattr(app.state, "task", None)
            if task is not None:
                try:
                    await asyncio.wait_for(asyncio.shield(task), timeout=10.0)
                except (TimeoutError, asyncio.CancelledError):
                    pass
            app.state.hub.close()
            await app.state.hub.drained(limits.shutdown_drain_s)
            await asyncio.sleep(0.05)  # the senders' last send_json completes
            uvicorn.Server.handle_exit(self, sig, frame)
            self._captured_signals.clear()

        async def startup(self, sockets: Any = None) -> None:
            self.loop = asyncio.get_running_loop()
            await super().startup(sockets=sockets)

    server = _Server(config)
    app.state.server = server
    return server


def serve(
    runtime: Any,
    limits: ServeLimits,
    host: str = "127.0.0.1",
    port: int = 0,
    protocol: str = "proact",
    official_stats: Any = None,
    on_ready: Any = None,
) -> dict:
    """Run the service until the session ends (then keep serving /health until a signal) or
    SIGINT/SIGTERM; returns the run state (``report``: the RuntimeReport)."""
    if runtime.cfg.clock != "wall":
        raise ConfigError("serve streams live: the runtime needs clock=wall")
    app = build_app(runtime, limits, protocol=protocol, official_stats=official_stats)
    server = make_server(app, host, port, limits)
    if on_ready is not None:
        server_started = server.startup

        async def startup(sockets: Any = None) -> None:
            await server_started(sockets=sockets)
            on_ready(server)

        server.startup = startup  # type: ignore[method-assign]
    server.run()
    return app.state.run
