"""The motion service: ``python -m proact.runtime serve``, the generator on one host and the
robot, a Blender character or a viewer elsewhere.

FastAPI on uvicorn. The wall-clock :class:`~proact.runtime.loop.DualSystemRuntime` runs as a
task of the server's event loop (its CPU work in worker threads, as always) and publishes
every 30 fps frame to :class:`Broadcast`, which hands it to each client's bounded queue:

- ``GET  /health``: session time, frames, chunks, late chunks (generator stalls), dropped
  frames, the interruption sequence and every client's sent/dropped counts;
- ``WS   /motion``: a ``hello`` message (fps, motion format, dims, joint names, ``client``: the id /health counts it under, the BVH
  header for human formats), then ``{"type": "frame", "seq": n, "t": session s,
  "time": unix s, "interrupt_seq": k, "values": [...]}`` per frame (``?format=bvh``
  sends ``"line"``, the frame's BVH channel values, instead of ``values``), and
  ``{"type": "interrupt", ...}`` when a barge-in or an interrupt request happens;
- ``POST /audio``: ``{"channel": "user"|"agent", "sr": Hz, "pcm16": base64}`` -- 16-bit
  mono samples written into that stream from the runtime's current position on;
- ``POST /intention``: ``{"text": str | null}`` -- the ControlNet intention from the next chunk;
- ``POST /interrupt``: ``{"sequence": int, "type": "user_interrupt"|"manual"}`` -- stop the
  agent's speech and drop stale motion, as a barge-in does; a sequence not above the
  current one is stale and refused (409), like the authors' motion server.

A client never slows the generator: ``push`` only enqueues (``put_nowait``); a full queue
drops that client's oldest frame and counts it (``dropped``) while every other client and
the runtime go on. A client that vanishes is removed when its send fails. SIGINT/SIGTERM
(uvicorn's handlers) end the runtime task, close the sockets and return.
"""

# no ``from __future__ import annotations``: FastAPI reads the endpoint annotations
# (WebSocket, imported when the app is built) as objects, not as names to look up here
import asyncio
import base64
import binascii
import logging
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from proact._lazy import require
from proact.core.constants import FPS
from proact.errors import ConfigError

log = logging.getLogger(__name__)


@dataclass
class Client:
    """One WebSocket client: its bounded queue and counts."""

    id: int
    queue: asyncio.Queue
    fmt: str = "values"
    sent: int = 0
    dropped: int = 0
    connected_t: float = field(default_factory=time.time)

    def offer(self, msg: dict) -> None:
        """Enqueue without waiting: a full queue loses its oldest message (counted)."""
        if self.queue.full():
            try:
                self.queue.get_nowait()
                self.dropped += 1
            except asyncio.QueueEmpty:  # pragma: no cover - emptied by the sender meanwhile
                pass
        self.queue.put_nowait(msg)

    def stats(self) -> dict:
        return {"id": self.id, "format": self.fmt, "sent": self.sent, "dropped": self.dropped,
                "queued": self.queue.qsize()}


class Broadcast:
    """A motion sink that fans frames out to the connected clients, sequence-numbered.

    Args:
        motion_format: the generator's (``kind``, ``dim``, joint names, BVH conversion).
        max_queue: frames a client may fall behind before its oldest are dropped.
        interrupt_seq: callable returning the current interruption sequence (0 without).
    """

    def __init__(self, motion_format: Any, max_queue: int = 2 * FPS, interrupt_seq: Any = None) -> None:
        if max_queue < 1:
            raise ConfigError(f"serve: max_queue must be >= 1, got {max_queue}")
        self.fmt, self.max_queue = motion_format, int(max_queue)
        self.interrupt_seq = interrupt_seq or (lambda: 0)
        self.clients: dict[int, Client] = {}
        self.gone: list[dict] = []  # stats of clients that left
        self.seq = 0
        self._next_id = 0
        self.last_t: float | None = None

    def hello(self) -> dict:
        from proact.runtime.sinks import bvh_header

        kind = getattr(self.fmt, "kind", "")
        msg: dict[str, Any] = {"type": "hello", "fps": FPS, "format": kind, "dim": int(getattr(self.fmt, "dim", 0))}
        names = getattr(self.fmt, "joint_names", None) or getattr(getattr(self.fmt, "skeleton", None), "names", None)
        if names:
            msg["joint_names"] = list(names)
        if kind == "human_expmap":
            msg["bvh_header"] = bvh_header(self.fmt)
        return msg

    def connect(self, fmt: str = "values") -> Client:
        if fmt not in ("values", "bvh"):
            raise ConfigError(f"format={fmt!r}; expected values or bvh")
        if fmt == "bvh" and getattr(self.fmt, "kind", "") != "human_expmap":
            raise ConfigError("format=bvh needs a human skeleton motion format; this generator streams "
                              f"{getattr(self.fmt, 'kind', '?')!r} joint vectors")
        self._next_id += 1
        c = Client(self._next_id, asyncio.Queue(self.max_queue), fmt)
        self.clients[c.id] = c
        return c

    def disconnect(self, c: Client) -> None:
        if self.clients.pop(c.id, None) is not None:
            self.gone.append(c.stats())

    def push(self, t: float, frame: np.ndarray) -> None:
        from proact.runtime.sinks import bvh_lines

        values = np.asarray(frame, np.float32)
        base = {"type": "frame", "seq": self.seq, "t": round(float(t), 4), "time": time.time(),
                "interrupt_seq": int(self.interrupt_seq())}
        self.seq += 1
        self.last_t = float(t)
        line = None
        for c in list(self.clients.values()):
            if c.fmt == "bvh":
                if line is None:
                    line = bvh_lines(self.fmt, values[None], FPS)[0]
                c.offer({**base, "line": line})
            else:
                c.offer({**base, "values": values.tolist()})

    def event(self, msg: dict) -> None:
        for c in list(self.clients.values()):
            c.offer(msg)

    def close(self) -> None:
        for c in list(self.clients.values()):
            c.offer({"type": "end", "seq": self.seq})

    def stats(self) -> list[dict]:
        return [c.stats() for c in self.clients.values()] + self.gone


def _pcm16(body: dict, sr: int) -> np.ndarray:
    """The float samples of an ``/audio`` body (422 on a bad one, via ConfigError)."""
    if int(body.get("sr", -1)) != sr:
        raise ConfigError(f"audio: sr={body.get('sr')!r} but the session runs at {sr} Hz; resample before sending")
    try:
        raw = base64.b64decode(str(body.get("pcm16", "")), validate=True)
    except (binascii.Error, ValueError) as exc:
        raise ConfigError(f"audio: pcm16 is not base64 ({exc})") from None
    if len(raw) % 2:
        raise ConfigError(f"audio: pcm16 holds {len(raw)} bytes, not whole 16-bit samples")
    return np.frombuffer(raw, "<i2").astype(np.float32) / 32768.0


def build_app(runtime: Any, *, max_queue: int = 2 * FPS, on_done: Any = None) -> Any:
    """The FastAPI app serving ``runtime`` (a wall-clock DualSystemRuntime, not started): the
    runtime runs for the app's lifespan, :func:`_control_routes` take audio, intentions and
    interrupts and report health, :func:`_motion_route` streams the frames."""
    fastapi = require("fastapi", "the motion service")

    barge = runtime.barge
    hub = Broadcast(runtime.gen.motion_format if hasattr(runtime.gen, "motion_format") else None,
                    max_queue=max_queue, interrupt_seq=(lambda: barge.sequence) if barge is not None else None)
    runtime.sinks.append(hub)
    state: dict[str, Any] = {"report": None, "error": None, "intentions": 0, "interrupts": 0, "audio_blocks": 0,
                             "t0": None}
    app = fastapi.FastAPI(title="proact motion service", lifespan=_lifespan(runtime, hub, state, on_done))
    app.state.hub, app.state.runtime, app.state.run = hub, runtime, state
    _control_routes(app, runtime, hub, state)
    _motion_route(app, hub)
    return app


def _lifespan(runtime: Any, hub: Broadcast, state: dict[str, Any], on_done: Any) -> Any:
    """The app's lifespan: the runtime runs from start-up and is asked to stop at shutdown."""
    from contextlib import asynccontextmanager

    barge = runtime.barge

    async def run_runtime() -> None:
        state["t0"] = time.perf_counter()
        if barge is not None:
            # every barge-in the runtime detects is announced to the clients; the VAD runs in a
            # worker thread and the client queues belong to this loop
            loop = asyncio.get_running_loop()
            barge.on_event = lambda ev: loop.call_soon_threadsafe(
                hub.event, {"type": "interrupt", "sequence": ev.sequence, "t": ev.stopped_t, "source": ev.kind})
        try:
            state["report"] = await runtime.run_async()
        except asyncio.CancelledError:
            raise
        except Exception as exc:  # reported by /health; the server stays up to say so
            log.exception("runtime failed")
            state["error"] = f"{type(exc).__name__}: {exc}"
        finally:
            if on_done is not None:
                on_done(state)

    @asynccontextmanager
    async def lifespan(app: Any):
        task = asyncio.create_task(run_runtime())
        app.state.task = task
        try:
            yield
        finally:
            # the runtime ends at its next audio block and reports; cancelled if it hangs
            runtime.request_stop()
            try:
                await asyncio.wait_for(task, timeout=10.0)
            except (asyncio.CancelledError, Exception):  # noqa: BLE001 - shutting down
                task.cancel()

    return lifespan


def _control_routes(app: Any, runtime: Any, hub: Broadcast, state: dict[str, Any]) -> None:
    """``GET /health``, ``POST /audio``, ``POST /intention``, ``POST /interrupt``."""
    from fastapi.responses import JSONResponse

    barge = runtime.barge

    def session_t() -> float | None:
        return None if state["t0"] is None else time.perf_counter() - state["t0"]

    @app.get("/health")
    async def health() -> dict:
        rep = state["report"]
        return {"status": "error" if state["error"] else "finished" if rep is not None else "running",
                "error": state["error"], "t": session_t(), "frames_sent": hub.seq,
                "chunks": rep.chunks if rep else None, "late_chunks": rep.late_chunks if rep else None,
                "dropped_frames": rep.dropped_frames if rep else None,
                "interrupt_seq": barge.sequence if barge is not None else 0,
                "intentions": state["intentions"], "interrupts": state["interrupts"],
                "audio_blocks": state["audio_blocks"], "clients": hub.stats()}

    @app.post("/audio")
    async def audio(body: dict) -> Any:
        ch = {"agent": 0, "user": 1}.get(str(body.get("channel")))
        try:
            if ch is None:
                raise ConfigError(f"audio: channel={body.get('channel')!r}; expected user or agent")
            x = _pcm16(body, runtime.session.sr)
        except ConfigError as exc:
            return JSONResponse({"error": str(exc)}, status_code=422)
        t = session_t() or 0.0
        a = int(round(t * runtime.session.sr))
        buf = runtime.session.audio
        b = min(buf.shape[1], a + len(x))
        buf[ch, a:b] = x[: max(0, b - a)]
        state["audio_blocks"] += 1
        return {"written": int(max(0, b - a)), "at": t}

    @app.post("/intention")
    async def intention(body: dict) -> Any:
        text = body.get("text")
        if text is not None and not isinstance(text, str):
            return JSONResponse({"error": f"intention: text must be a string or null, got {text!r}"}, status_code=422)
        try:
            runtime.gen.set_intention(text or None)
        except ConfigError as exc:  # e.g. an audio-only backbone has no ControlNet branch
            return JSONResponse({"error": f"intention: {exc}"}, status_code=409)
        state["intentions"] += 1
        return {"intention": text or None, "t": session_t()}

    @app.post("/interrupt")
    async def interrupt(body: dict) -> Any:
        if barge is None:
            return JSONResponse({"error": "interrupt: the service runs without barge_in=1"}, status_code=409)
        seq = body.get("sequence")
        if not isinstance(seq, int) or seq <= barge.sequence:
            return JSONResponse({"error": f"interrupt: stale sequence {seq!r} (current {barge.sequence})",
                                 "current": barge.sequence}, status_code=409)
        ev = barge.interrupt(session_t() or 0.0, str(body.get("type", "manual")), sequence=seq)
        state["interrupts"] += 1  # announced to the clients by barge.on_event
        return {"sequence": ev.sequence, "stopped_t": ev.stopped_t}


def _motion_route(app: Any, hub: Broadcast) -> None:
    """``WS /motion``: every published frame to each client through its own bounded queue."""
    from fastapi import WebSocket, WebSocketDisconnect

    @app.websocket("/motion")
    async def motion(ws: WebSocket, format: str = "values") -> None:  # noqa: A002 - the query name
        await ws.accept()
        try:
            c = hub.connect(format)
        except ConfigError as exc:
            await ws.send_json({"type": "error", "error": str(exc)})
            await ws.close(code=1008)
            return
        transport = _transport_of(app, ws)
        try:
            # the client's id, as /health counts its frames: a client can find its own row
            await ws.send_json({**hub.hello(), "client": c.id})
            while True:
                msg = await c.queue.get()
                # the client is behind while bytes wait in the transport: hand it nothing more,
                # so the backlog stays in its bounded queue (oldest dropped, counted) and what it
                # does get is fresh, instead of seconds of frames piling up in socket buffers
                while transport is not None and transport.get_write_buffer_size() > 0 and not transport.is_closing():
                    await asyncio.sleep(1.0 / FPS)
                await ws.send_json(msg)
                c.sent += 1
                if msg["type"] == "end":
                    break
        except (WebSocketDisconnect, RuntimeError, OSError):
            pass  # the client went away: only its own queue is affected
        finally:
            hub.disconnect(c)
            try:
                await ws.close()
            except Exception:  # noqa: BLE001 - already closed
                pass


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


def serve(runtime: Any, host: str = "127.0.0.1", port: int = 8765, max_queue: int = 2 * FPS,
          on_ready: Any = None) -> dict:
    """Run the service until the session ends (then keep serving /health until a signal) or
    SIGINT/SIGTERM; returns the run state (``report``: the RuntimeReport)."""
    # Any: mypy takes no attribute of a module held in a variable as a base class (_Server)
    uvicorn: Any = require("uvicorn", "the motion service")
    if runtime.cfg.clock != "wall":
        raise ConfigError("serve streams live: the runtime needs clock=wall")
    app = build_app(runtime, max_queue=max_queue)
    config = uvicorn.Config(app, host=host, port=int(port), log_level="warning", lifespan="on", ws_ping_interval=None)

    class _Server(uvicorn.Server):
        def handle_exit(self, sig: int, frame: Any) -> None:
            # shut down gracefully and return (uvicorn would re-raise the signal afterwards,
            # killing the process before the run's results are written)
            super().handle_exit(sig, frame)
            self._captured_signals.clear()
            log.info("signal %d: shutting the motion service down", sig)

    server = _Server(config)
    app.state.server = server
    if on_ready is not None:
        server_started = server.startup

        async def startup(sockets: Any = None) -> None:
            await server_started(sockets=sockets)
            on_ready(server)

        server.startup = startup  # type: ignore[method-assign]
    server.run()
    return app.state.run
