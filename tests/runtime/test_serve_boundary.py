"""Latency at the user's boundary (issue 26): the motion service on 127.0.0.1 (uvicorn, real
sockets), a real HTTP client POSTing audio with a planted speech onset, a real WebSocket
client receiving the frames; one session clock whatever the warm-up takes.

Definitions (:mod:`proact.runtime.probe`): the onset is the POST body's first sample, written
at the session time ``at`` the service answers; the first frame *conditioned on it* is the
first non-held frame whose audio interval ``[audio_t, audio_t + 1/30)`` ends after ``at``;
POST -> frame is that frame's receive time minus the POST's send time (one perf_counter).
POST barge-in -> speech stopped is the receive time of the ``interrupt`` message minus the
POST's send time, with the agent's voice POSTed before the user's burst. The bounds here are
loose (a shared 2-core machine); the targets are measured by
``experiments/live/boundary_latency.py``.
"""

from __future__ import annotations

import asyncio
import signal
import threading
import time

import numpy as np
import pytest

pytest.importorskip("fastapi")
pytest.importorskip("uvicorn")
pytest.importorskip("websockets")
pytest.importorskip("torch")
httpx = pytest.importorskip("httpx")

WARMUP_DELAY_S = 3.0


def start_service(ckpt: str, delay_s: float, seconds: float = 40.0, **over):
    """The ``serve`` command's runtime and app (its YAML defaults, 4 flow steps, energy VAD) in a thread."""
    from proact.cli import load_defaults
    from proact.runtime.__main__ import _generator, runtime_config
    from proact.runtime.loop import DualSystemRuntime
    from proact.runtime.probe import ServiceThread, SlowWarmup
    from proact.runtime.serve import ServeLimits, build_app
    from proact.runtime.session import live_session
    from proact.runtime.sinks import LoggingVerbalSink

    cfg = {**load_defaults("runtime/serve"), "steps": 4, "vad": "energy", **over}
    gen = SlowWarmup(_generator(ckpt, cfg), delay_s)
    rt = DualSystemRuntime(
        gen,
        live_session(f"live:{seconds}"),
        verbal_sink=LoggingVerbalSink(),
        cfg=runtime_config(cfg, clock="wall"),
    )
    limits = ServeLimits.from_cfg(cfg)
    app = build_app(rt, limits, protocol=str(cfg["protocol"]))
    return rt, ServiceThread(app, limits).start()


class Reader:
    """A WebSocket reader in its own thread and event loop."""

    def __init__(self, url: str) -> None:
        from proact.runtime.probe import Recording, record

        self.rec, self.stop = Recording(), threading.Event()
        self.thread = threading.Thread(
            target=lambda: asyncio.run(record(url, self.stop, self.rec)), daemon=True
        )
        self.thread.start()

    def wait_frames(self, n: int, timeout_s: float = 20.0) -> None:
        deadline = time.monotonic() + timeout_s
        while len(self.rec.frames) < n and time.monotonic() < deadline:
            time.sleep(0.05)
        assert len(self.rec.frames) >= n, f"{len(self.rec.frames)} frames in {timeout_s} s"


def _wait(pred, timeout_s: float):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        got = pred()
        if got is not None:
            return got
        time.sleep(0.02)
    return None


@pytest.fixture(scope="module")
def ckpt(tmp_path_factory, g1_mjcf) -> str:
    from tests.runtime.test_runtime_loop import export_tiny_g1_generator

    return export_tiny_g1_generator(tmp_path_factory.mktemp("gen") / "model.pt")


def test_post_to_conditioned_frame_and_barge_in_on_one_session_clock(ckpt) -> None:
    from proact.runtime.probe import post_audio, speech_burst, wait_running

    rt, svc = start_service(ckpt, WARMUP_DELAY_S)
    sr = rt.session.sr
    burst = speech_burst(0.6, sr)
    try:
        # warm-up: /health says so, and audio is refused (nothing buffered), with a reason
        h0 = httpx.get(f"{svc.base}/health", timeout=5).json()
        assert h0["status"] == "warming_up" and h0["t"] is None
        _, ans, code = post_audio(svc.base, "user", burst, sr)
        assert code == 503 and "warming up" in ans["error"]
        wait_running(svc.base)
        reader = Reader(svc.base.replace("http", "ws") + "/motion")
        reader.wait_frames(45)

        # one clock: /health's t and the t of the frame being played differ by a frame or so,
        # not by the warm-up (3 s here); the frame shows audio of about one latency ago
        t_req = time.perf_counter()
        h = httpx.get(f"{svc.base}/health", timeout=5).json()
        playing = reader.rec.playing_at(t_req)
        assert h["status"] == "running" and playing is not None
        assert abs(h["t"] - playing["t"]) < 0.5, (h["t"], playing["t"])
        assert 0 < h["t"] - playing["audio_t"] < 1.5, (h["t"], playing["audio_t"])

        # POST -> the first frame conditioned on the planted onset
        t_post, ans, code = post_audio(svc.base, "user", burst, sr)
        assert code == 200 and ans["written"] == len(burst)
        got = _wait(lambda: reader.rec.first_conditioned(ans["at"], after=t_post), 5.0)
        assert got is not None, "no frame conditioned on the posted audio"
        t_frame, frame = got
        assert frame["t"] > ans["at"]  # published on the same clock, after its audio arrived
        assert (
            frame["audio_t"] + 1 / 30 > ans["at"] >= frame["audio_t"] - 0.5
        )  # the onset's frame, not a later one
        post_to_frame = t_frame - t_post
        assert 0 < post_to_frame < 3.0, post_to_frame

        # barge-in from a POST: the agent speaks (its voice POSTed), the user talks over it
        agent = speech_burst(3.0, sr, seed=1, channel=0)
        post_audio(svc.base, "agent", agent, sr)
        time.sleep(0.8)
        t_barge, ans_u, code = post_audio(svc.base, "user", burst, sr)
        assert code == 200
        got = _wait(lambda: reader.rec.first_interrupt(t_barge, source="user_interrupt"), 3.0)
        assert got is not None, "the user's POSTed speech over the agent raised no barge-in"
        t_int, msg = got
        assert msg["t"] >= ans_u["at"]  # stopped after the onset, on the same clock
        assert t_int - t_barge < 1.0, t_int - t_barge

        # SIGTERM's path: the runtime stops, every client gets `end` before the socket closes
        svc.server.handle_exit(signal.SIGTERM, None)
        assert _wait(lambda: True if reader.rec.ended else None, 15.0), "no end message before the close"
    finally:
        svc.stop()
    rep = svc.app.state.run["report"]
    assert rep is not None and rep.session_s < 40.0  # the time actually run, not the planned 40 s
    assert np.isclose(rep.session_s, rep.frames_published / 30, atol=1.5)
