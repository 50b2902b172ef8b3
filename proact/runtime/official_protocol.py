"""``serve protocol=official``: the motion service speaking the authors' protocol, so that a
client written from their code connects unchanged.

Written from the behaviour of ``src/server/motion_server.py``, ``src/client/realtime_client.py``
and ``src/client/interruption_core.py`` of GitHub ``ProActRobot/ProAct-Official`` (commit
6b3affcc, read, not copied):

- ``WS /ws/motion?uid=<id>``: no ``uid`` -> closed with code 4000 before the handshake
  completes. Then one ``{"type": "motion", "data": {"id": uid, "audio_id", "speaker",
  "motion_b64", "shape", "dtype", "ts", "have_text", ...}}`` per window: ``motion_b64`` is
  base64 of an ``np.save`` file of a ``(frames, 31)`` float32 array in the layout below. A
  window is one generated chunk (``chunk_frames``), sent when its first frame's playback time
  comes on the session clock (the remaining frames only, when a late chunk missed some), so
  it reaches the client about one chunk ahead of the time it shows. Interrupts arrive as
  ``{"type": "interruption", "data": {"id": uid, "interruption": {"type", "source_turn",
  "target_turn", "audio_position_ms", "sequence"}, "ts"}}``; ``{"type": "end"}`` (proact's
  addition) before the socket closes.
- ``POST /api/v1/stream`` (and ``/stream``), header ``uid``: ``{"messages": [{"role",
  "content": [item, ...]}]}``. Items: ``input_audio`` (``{"data": base64 WAV, "speaker":
  "user"|"assistant", "format": "wav", "index", "turn", "sample_rate", "offset_ms"}``; any
  sample rate, mono or averaged to mono, resampled to the session's rate with scipy's
  ``resample_poly``, as their server does, and written from the session clock's position at
  arrival, as proact's ``/audio`` is), ``slow_thinking`` (``clip_texts.intent`` becomes the
  intention when ``motivation_score`` >= 4, their policy, and the generator has a
  ControlNet), ``turn_complete`` (acknowledged: proact's windows follow the session clock,
  not turns) and ``interruption``. Answer: ``{"id", "choices": {"role": "assistant",
  "content": "success", "finish_reason": "audio:<speaker>:<index>" | ...}}``.
- ``POST /api/v1/interrupt``, header ``uid``: ``{"interruption": {...}}`` or the event
  itself; a ``sequence`` not above the current one is **200 ``"ignored"``**, as theirs
  (proact's own protocol answers 409); ``{"id", "status": "ok"|"ignored", "sequence"}``.
- ``GET /api/v1/time`` -> ``{"server_time": ns}``; ``POST /api/v1/set_zero_time`` ->
  ``{"status": "ok", "zero_point": ns}``: the interruption sequence and audio indices
  restart (their ``reset_session``); proact's session clock and generator stream go on.
- ``GET /health`` / ``/api/v1/health`` -> ``{"status": "OK", "interruption_support": true,
  "text_support": ...}`` (503 ``warming_up`` before the session clock starts; proact's
  own health figures under ``"proact"``).

Where proact is stricter than theirs: a malformed field is a 422 naming it (theirs: 400 or
a silent default), audio during warm-up is a 503, a body over ``max_body_bytes`` a 413.

**The 31-value layout** (:class:`OfficialLayout`): waist 3 (yaw, roll, pitch) then, left
then right, arm 7 (shoulder pitch, roll, yaw, elbow, wrist roll, pitch, yaw) and hand 7
(thumb 0-2, middle 0-1, index 0-1): the hinges of their hierarchy after the legs
(:data:`proact.data.official.g1_bvh.OFFICIAL_JOINTS`, helpers left out), each the angle in
degrees on its hinge's axis, the unit of their BVH channels. A 23-DoF G1 has 11 of them
(waist yaw, and per arm shoulder pitch/roll/yaw, elbow, wrist roll); the other 20 (waist
roll and pitch, wrist pitch and yaw, the 14 hand joints) are **absent and filled with the
standardised zero, the scaler's mean**, and named in every message (``absent``). The
values are standardised as their ``output_scaler`` does, ``(x - mean) / std``, with
``official_stats`` (a stats.npz holding ``motion_mean`` and ``motion_std`` of 31 values, the
scaler's ``mean_`` and ``scale_``); without it they go out unstandardised (mean 0, std 1)
and every message says ``"standardised": false``. Their client inverse-transforms with
its scaler and then its pymo ``data_pipe``, which proact never unpickles: that the pipe maps
these 31 channels exactly so is read from their hierarchy, not run.
"""

# no ``from __future__ import annotations``: FastAPI reads the endpoint annotations as objects
import base64
import io
import time
from typing import Any

import numpy as np

from proact.core.constants import FPS
from proact.errors import ConfigError
from proact.runtime import wire
from proact.runtime.serve import (
    Broadcast,
    Client,
    ClientLimit,
    ServeLimits,
    pump,
    read_request,
    release,
    warming_up,
    write_audio,
)

#: their InterruptionType values; "none" (their fallback) is taken as a manual interrupt
OFFICIAL_INTERRUPT_TYPES = ("user_interrupt", "agent_self", "manual", "none")
#: their motivation policy: a slow-thinking text conditions motion from this score on
MOTIVATION_THRESHOLD = 4


def official_names() -> list[str]:
    """The 31 values' hinge names, in order (their one home: :mod:`proact.data.official.motion_layout`)."""
    from proact.data.official.motion_layout import OFFICIAL_31

    return list(OFFICIAL_31)


class OfficialLayout:
    """G1 motion vectors (23 angles in rad, then the root) -> their standardised 31 values.

    ``x31[:, j] = (deg(angle of hinge j) - mean_j) / std_j`` for the hinges the robot has;
    ``0`` (the standardised mean) for the absent ones.
    """

    def __init__(self, joint_names: list[str], stats: str | None = None) -> None:
        self.names = official_names()
        have = {n.removesuffix("_joint"): i for i, n in enumerate(joint_names)}
        self.present = [j for j, n in enumerate(self.names) if n in have]
        self.source = [have[self.names[j]] for j in self.present]
        self.absent = [n for n in self.names if n not in have]
        self.mean, self.std = np.zeros(31, np.float32), np.ones(31, np.float32)
        self.standardised = stats is not None
        if stats is not None:
            self._load(stats)

    def _load(self, path: str) -> None:
        from pathlib import Path

        p = Path(path)
        if not p.is_file():
            raise ConfigError(f"official_stats={path}: file not found")
        with np.load(p) as z:
            for key in ("motion_mean", "motion_std"):
                if key not in z.files or z[key].size != 31:
                    raise ConfigError(
                        f"{p}: needs {key} with 31 values (the release's output_scaler), "
                        f"has {sorted(z.files)}"
                    )
            self.mean = np.asarray(z["motion_mean"], np.float32).reshape(31)
            self.std = np.asarray(z["motion_std"], np.float32).reshape(31)
        if not (np.isfinite(self.mean).all() and np.isfinite(self.std).all() and (self.std > 0).all()):
            raise ConfigError(f"{p}: motion_mean/motion_std hold NaN/Inf or a non-positive std")

    def convert(self, frames: np.ndarray) -> np.ndarray:
        """(T, >= 23) G1 vectors -> (T, 31) float32 standardised values."""
        frames = np.asarray(frames, np.float64)
        out = np.zeros((len(frames), 31), np.float32)
        deg = np.degrees(frames[:, self.source])
        out[:, self.present] = (deg - self.mean[self.present]) / self.std[self.present]
        return out

    def describe(self) -> dict:
        return {
            "layout": "waist 3 + 2 x (arm 7 + hand 7), degrees on each hinge's axis",
            "names": self.names,
            "absent": self.absent,
            "absent_filled_with": "the standardised zero (the scaler's mean)",
            "standardised": self.standardised,
        }


def encode_motion(x: np.ndarray) -> str:
    """base64 of an ``np.save`` file of ``x``, as their server sends motion."""
    bio = io.BytesIO()
    np.save(bio, x, allow_pickle=False)
    return base64.b64encode(bio.getvalue()).decode("ascii")


class OfficialHub(Broadcast):
    """The broadcast in their message schema: one ``motion`` message per window, interrupts
    as ``interruption`` messages, each carrying the receiving client's ``uid``."""

    def __init__(self, runtime: Any, layout: OfficialLayout, max_queue: int, max_clients: int = 0) -> None:
        barge = runtime.barge
        super().__init__(
            runtime.gen.motion_format,
            max_queue,
            interrupt_seq=(lambda: barge.sequence) if barge is not None else None,
            shown_frame=lambda: runtime.shown_frame,
            max_clients=max_clients,
        )
        self.runtime, self.layout, self.n = runtime, layout, int(runtime.cfg.chunk_frames)
        self.uids: dict[int, str] = {}
        # the client's sequence is its own: the runtime's barge-in count (which the service's
        # own VAD also advances) is never compared with it
        self.client_seq = 0  # the last sequence accepted since the zero point
        self.requests: dict[int, dict] = {}  # the runtime's sequence -> the interrupt request's fields
        self._sent_window = -1
        self.windows = 0

    def connect_uid(self, uid: str) -> Client:
        c = self.connect("values")
        self.uids[c.id] = uid
        return c

    def disconnect(self, c: Client) -> None:
        self.uids.pop(c.id, None)
        super().disconnect(c)

    def push(self, t: float, frame: np.ndarray) -> None:
        g = self.shown_frame()
        self.seq += 1
        self.last_t = float(t)
        if g is None or g // self.n <= self._sent_window:
            return  # a held frame, or a window already sent
        k = g // self.n
        motion = self.runtime.schedule.queued_chunk(k)
        if motion is None:
            return
        self._sent_window = k
        x = self.layout.convert(np.asarray(motion)[g % self.n :])
        self.windows += 1
        data = {
            "audio_id": k + 1,
            "speaker": "user",
            "motion_b64": encode_motion(x),
            "shape": list(x.shape),
            "dtype": str(x.dtype),
            "ts": time.time(),
            "have_text": self.runtime.gen.intention is not None,
            "window": k,
            "t": round(float(t), 4),
            "audio_t": round(g / FPS, 4),
            "standardised": self.layout.standardised,
            "absent": self.layout.absent,
        }
        self._offer_all("motion", data)

    def _offer_all(self, kind: str, data: dict) -> None:
        for c in list(self.clients.values()):
            c.offer({"type": kind, "data": {"id": self.uids.get(c.id, ""), **data}})

    def event(self, msg: dict) -> None:
        if msg.get("type") != "interrupt":
            return
        seq = int(msg["sequence"])
        req = self.requests.get(seq, {})
        self._offer_all(
            "interruption",
            {
                "interruption": {
                    "type": req.get("type", msg.get("source", "user_interrupt")),
                    "source_turn": req.get("source_turn", 0),
                    "target_turn": req.get("target_turn", 0),
                    "audio_position_ms": req.get("audio_position_ms", 0),
                    "sequence": int(req.get("sequence", self.client_seq)),
                },
                "ts": time.time(),
                "t": msg.get("t"),
            },
        )


def _interruption(body: dict, where: str) -> dict:
    """An interruption event's fields, strictly typed (their optional ones default to 0)."""
    out = {
        "sequence": wire.strict_int(body, "sequence", where=where),
        "type": wire.one_of(body, "type", OFFICIAL_INTERRUPT_TYPES, default="manual", where=where),
    }
    for key in ("source_turn", "target_turn", "audio_position_ms"):
        out[key] = wire.strict_int(body, key, lo=0, where=where) if key in body else 0
    if "current_audio_id" in body and body["current_audio_id"] is not None:
        out["current_audio_id"] = wire.strict_int(body, "current_audio_id", lo=0, where=where)
    return out


def _audio_item(info: Any, where: str, sr: int) -> dict:
    """An ``input_audio`` item -> speaker, index and the samples at the session's rate."""
    if not isinstance(info, dict):
        raise wire.FieldError(where, f"expected an object, got {type(info).__name__}")
    speaker = wire.one_of(info, "speaker", ("user", "assistant", "agent"), default="user", where=where)
    wire.one_of(info, "format", ("wav",), default="wav", where=where)
    x, file_sr = wire.wav_samples(wire.b64_field(info, "data", where=where), f"{where}data")
    if info.get("sample_rate") is not None and wire.strict_int(info, "sample_rate", where=where) != file_sr:
        raise wire.FieldError(
            f"{where}sample_rate", f"{info['sample_rate']} but the WAV file says {file_sr} Hz"
        )
    index = wire.strict_int(info, "index", lo=0, where=where) if info.get("index") is not None else None
    return {
        "kind": "audio",
        "channel": 1 if speaker == "user" else 0,
        "speaker": speaker,
        "index": index,
        "samples": wire.resample_to(x, file_sr, sr),
    }


def _stream_body(raw: bytes, sr: int) -> list[dict]:
    """``POST /api/v1/stream``'s content items, decoded and checked (worker thread)."""
    body = wire.parse_object(raw)
    msgs = body.get("messages")
    if not isinstance(msgs, list):
        raise wire.FieldError("messages", f"expected a list, got {type(msgs).__name__}")
    items = []
    for i, m in enumerate(msgs):
        content = m.get("content") if isinstance(m, dict) else None
        if not isinstance(content, list):
            raise wire.FieldError(f"messages[{i}].content", "expected a list of content items")
        for j, item in enumerate(content):
            where = f"messages[{i}].content[{j}]."
            kind = wire.one_of(
                item if isinstance(item, dict) else {},
                "type",
                ("input_audio", "slow_thinking", "turn_complete", "interruption"),
                where=where,
            )
            if kind == "input_audio":
                items.append(_audio_item(item.get("input_audio"), f"{where}input_audio.", sr))
            elif kind == "interruption":
                items.append(
                    {
                        "kind": "interruption",
                        **_interruption(item.get("interruption") or {}, f"{where}interruption."),
                    }
                )
            elif kind == "turn_complete":
                turn = wire.strict_int(
                    item.get("turn_complete") or {}, "turn", lo=0, where=f"{where}turn_complete."
                )
                items.append({"kind": "turn_complete", "turn": turn})
            else:
                items.append({"kind": "slow_thinking", "payload": item.get("slow_thinking")})
    return items


class OfficialSession:
    """The state their server keeps per session: audio indices, the sequence base, the zero point."""

    def __init__(self, runtime: Any, hub: OfficialHub, state: dict[str, Any]) -> None:
        self.rt, self.hub, self.state = runtime, hub, state
        self.audio_index = {"user": 0, "assistant": 0}
        self.zero_point_ns = 0

    def current(self) -> int:
        return self.hub.client_seq

    def interrupt(self, ev: dict) -> bool:
        """Their handler: a sequence above the current one is accepted, any other ignored."""
        barge = self.rt.barge
        if barge is None or ev["sequence"] <= self.current():
            return False
        self.hub.client_seq = int(ev["sequence"])
        expected = barge.sequence + 1  # the number the broadcast (inside interrupt) will carry
        self.hub.requests[expected] = ev
        kind = "manual" if ev["type"] == "none" else ev["type"]
        got = barge.interrupt(self.rt.session_time() or 0.0, kind).sequence
        if got != expected:  # a detected barge-in came in between
            self.hub.requests[got] = self.hub.requests.pop(expected)
        self.state["interrupts"] += 1
        return True

    def apply(self, item: dict) -> str:
        """One decoded content item -> its finish_reason (their wording)."""
        if item["kind"] == "audio":
            speaker = "assistant" if item["channel"] == 0 else "user"
            idx = item["index"] if item["index"] is not None else self.audio_index[speaker] + 1
            self.audio_index[speaker] = max(self.audio_index[speaker], idx)
            write_audio(self.rt, item["channel"], item["samples"], self.rt.session_time() or 0.0)
            self.state["audio_blocks"] += 1
            return f"audio:{item['speaker']}:{idx}"
        if item["kind"] == "interruption":
            return f"interruption:{'ok' if self.interrupt(item) else 'ignored'}"
        if item["kind"] == "turn_complete":
            return f"turn_complete:{item['turn']}"
        self._slow_thinking(item["payload"])
        return "slow_thinking"

    def _slow_thinking(self, payload: Any) -> None:
        if not isinstance(payload, dict) or not self.rt.gen.has_controlnet:
            return
        clip = payload.get("clip_texts")
        texts: dict = clip if isinstance(clip, dict) else {}
        score = payload.get("motivation_score", payload.get("intention_score"))
        intent = texts.get("intent")
        if (
            isinstance(score, (int, float))
            and score >= MOTIVATION_THRESHOLD
            and isinstance(intent, str)
            and intent
        ):
            self.rt.gen.set_intention(intent)
            self.state["intentions"] += 1

    def reset(self) -> int:
        """set_zero_time: a new zero point; their sequence and audio indices restart."""
        self.hub.client_seq = 0
        self.audio_index = {"user": 0, "assistant": 0}
        self.zero_point_ns = time.time_ns()
        return self.zero_point_ns


def mount(app: Any, runtime: Any, hub: Any, state: dict[str, Any], limits: ServeLimits) -> None:
    """Their routes on ``app``; ``hub`` must be the :class:`OfficialHub` :func:`make_hub` made."""
    if not isinstance(hub, OfficialHub):
        raise ConfigError("protocol=official needs the OfficialHub (build_app makes it)")
    sess = OfficialSession(runtime, hub, state)
    app.state.official = sess
    _time_routes(app, runtime, hub, state, sess)
    _stream_routes(app, runtime, state, limits, sess)
    _ws_route(app, hub)


def make_hub(runtime: Any, max_queue: int, stats: Any, max_clients: int = 0) -> OfficialHub:
    """The hub of a G1 generator's runtime, its layout standardised with ``stats`` (a path or None)."""
    names = getattr(runtime.gen.motion_format, "joint_names", None)
    if getattr(runtime.gen.motion_format, "kind", "") != "g1_joint_angles" or not names:
        raise ConfigError(
            "protocol=official streams the G1's joints: the generator must produce G1 joint angles "
            f"(got {getattr(runtime.gen.motion_format, 'kind', None)!r})"
        )
    return OfficialHub(runtime, OfficialLayout(list(names), stats), max_queue, max_clients)


def _time_routes(
    app: Any, runtime: Any, hub: OfficialHub, state: dict[str, Any], sess: OfficialSession
) -> None:
    from fastapi.responses import JSONResponse

    from proact.runtime.serve import _health

    @app.get("/health")
    @app.get("/api/v1/health")
    async def health() -> Any:
        own = _health(runtime, hub, state)
        status = {"running": "OK", "finished": "OK"}.get(own["status"], own["status"])
        code = 200 if status == "OK" else 503
        return JSONResponse(
            {
                "status": status,
                "interruption_support": runtime.barge is not None,
                "text_support": bool(runtime.gen.has_controlnet),
                "motion": hub.layout.describe(),
                "proact": own,
            },
            status_code=code,
        )

    @app.get("/api/v1/time")
    async def server_time() -> dict:
        return {"server_time": time.time_ns()}

    @app.post("/api/v1/set_zero_time")
    async def set_zero_time() -> dict:
        return {"status": "ok", "zero_point": sess.reset(), "session_t": runtime.session_time()}

    @app.get("/api/v1/interruption_stats")
    async def interruption_stats() -> dict:
        return {"current_sequence": sess.current(), "interrupted_audio_count": 0}


def _uid(request: Any) -> Any:
    from fastapi.responses import JSONResponse

    uid = request.headers.get("uid")
    if not uid:
        return None, JSONResponse(
            {"error": "uid: missing header (their client sends uid: <client id>)", "field": "uid"},
            status_code=422,
        )
    return uid, None


def _stream_routes(
    app: Any, runtime: Any, state: dict[str, Any], limits: ServeLimits, sess: OfficialSession
) -> None:
    from fastapi import Request

    async def stream(request: Request) -> Any:
        uid, bad = _uid(request)
        if bad is not None:
            return bad
        items = await read_request(request, limits, _stream_body, runtime.session.sr)
        if not isinstance(items, list):
            return items
        if runtime.session_time() is None and any(i["kind"] == "audio" for i in items):
            return warming_up(state)
        reason = "noop"
        for item in items:
            reason = sess.apply(item)
        return {"id": uid, "choices": {"role": "assistant", "content": "success", "finish_reason": reason}}

    app.post("/stream")(stream)
    app.post("/api/v1/stream")(stream)

    @app.post("/api/v1/interrupt")
    async def interrupt(request: Request) -> Any:
        uid, bad = _uid(request)
        if bad is not None:
            return bad
        ev = await read_request(request, limits, _interrupt_body)
        if not isinstance(ev, dict):
            return ev
        ok = sess.interrupt(ev)
        return {"id": uid, "status": "ok" if ok else "ignored", "sequence": sess.current()}


def _interrupt_body(raw: bytes) -> dict:
    body = wire.parse_object(raw)
    inner = body.get("interruption", body)
    if not isinstance(inner, dict):
        raise wire.FieldError("interruption", f"expected an object, got {type(inner).__name__}")
    return _interruption(inner, "interruption." if "interruption" in body else "")


def _ws_route(app: Any, hub: OfficialHub) -> None:
    from fastapi import WebSocket, WebSocketDisconnect

    @app.websocket("/ws/motion")
    async def ws_motion(ws: WebSocket, uid: str | None = None) -> None:
        if not uid:
            await ws.close(code=4000, reason="Missing uid in request")
            return
        await ws.accept()
        try:
            c = hub.connect_uid(uid)
        except ClientLimit as exc:
            await ws.close(code=ClientLimit.code, reason=str(exc)[:120])
            return
        try:
            await pump(ws, app, c)
        except (WebSocketDisconnect, RuntimeError, OSError):
            pass
        finally:
            await release(hub, c, ws)
