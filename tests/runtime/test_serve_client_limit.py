"""The motion service's client limit (issue 26), on a real server on 127.0.0.1: past
``max_clients`` a WebSocket client is told why and closed with 1013 (try again later), counted
in /health, and a place freed by a leaving client is given to the next one."""

from __future__ import annotations

import json
import time

import pytest

from tests.runtime.test_serve_boundary import Reader, start_service

pytest.importorskip("fastapi")
httpx = pytest.importorskip("httpx")
websockets = pytest.importorskip("websockets")


def _try_connect(url: str) -> tuple[dict, int | None]:
    """The first message a new client gets and the close code (None: still open)."""
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    with connect(url, open_timeout=10) as ws:
        first = json.loads(ws.recv(timeout=10))
        try:
            ws.recv(timeout=2)
        except ConnectionClosed as exc:
            return first, exc.rcvd.code if exc.rcvd is not None else None
        except TimeoutError:
            pass
        return first, None


def test_clients_past_the_limit_are_closed_with_1013(tmp_path, g1_mjcf) -> None:
    from proact.runtime.probe import wait_running
    from tests.runtime.test_runtime_loop import export_tiny_g1_generator

    ckpt = export_tiny_g1_generator(tmp_path / "model.pt")
    _, s = start_service(ckpt, 0.0, seconds=40.0, max_clients=2)
    try:
        wait_running(s.base)
        url = s.base.replace("http", "ws") + "/motion"
        a, b = Reader(url), Reader(url)
        a.wait_frames(3)
        b.wait_frames(3)
        first, code = _try_connect(url)
        assert first["type"] == "error" and "max_clients" in first["error"] and code == 1013
        health = httpx.get(f"{s.base}/health").json()
        assert health["clients_refused"] == 1 and len(health["clients"]) == 2
        b.stop.set()
        b.thread.join(5)
        deadline = time.monotonic() + 5
        while len(httpx.get(f"{s.base}/health").json()["clients"]) > 1 and time.monotonic() < deadline:
            time.sleep(0.1)
        first, code = _try_connect(url)  # the freed place
        assert first["type"] == "hello" and code is None
        a.stop.set()
        a.thread.join(5)
    finally:
        s.stop()
