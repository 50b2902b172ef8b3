"""The motion service with real clients on 127.0.0.1: `python -m proact.runtime serve` in a
subprocess, WebSocket readers (one fast, one that stops reading), HTTP control and a clean
SIGTERM (issue 15)."""

from __future__ import annotations

import asyncio
import base64
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("fastapi")
pytest.importorskip("uvicorn")
pytest.importorskip("websockets")
pytest.importorskip("torch")

REPO = Path(__file__).resolve().parents[2]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _http(method: str, port: int, path: str, body: dict | None = None) -> tuple[int, dict]:
    import httpx

    r = httpx.request(method, f"http://127.0.0.1:{port}{path}", json=body, timeout=10.0)
    return r.status_code, r.json()


@pytest.fixture
def service(tmp_path, g1_mjcf):
    from test_runtime_loop import export_tiny_g1_generator

    ckpt = export_tiny_g1_generator(tmp_path / "m.pt")
    port = _free_port()
    env = dict(os.environ, PYTHONPATH=str(REPO))
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "proact.runtime",
            "serve",
            f"ckpt={ckpt}",
            "session=synth:16",
            f"port={port}",
            "steps=4",
            "max_queue=10",
            "vad=energy",
            f"out={tmp_path / 'out'}",
            "budget_s=0.5",
        ],
        cwd=REPO,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    deadline = time.time() + 60
    while time.time() < deadline:
        try:
            _http("GET", port, "/health")
            break
        except Exception:  # noqa: BLE001 - not up yet
            assert proc.poll() is None, proc.stdout.read()
            time.sleep(0.3)
    yield proc, port, tmp_path / "out"
    if proc.poll() is None:
        proc.kill()
        proc.wait()


def test_service_streams_to_clients_and_a_reader_that_stops_loses_only_its_frames(service) -> None:
    from proact.runtime.receive import receive_ws

    proc, port, out = service
    url = f"ws://127.0.0.1:{port}/motion"

    async def clients():
        fast = receive_ws(url, frames=240, timeout_s=10.0)
        # stops reading for 5 s on a 4 KiB socket buffer: the socket buffers fill (~2 s of
        # frames), then its queue of 10, and its oldest frames go -- for this client only
        slow = receive_ws(url, frames=150, timeout_s=15.0, stall_s=5.0)
        return await asyncio.gather(fast, slow)

    fast, slow = asyncio.run(clients())
    assert fast["hello"]["format"] == "g1_joint_angles" and fast["hello"]["fps"] == 30
    assert fast["received"] == 240 and fast["lost"] == 0
    assert np.all(np.diff(fast["seq"]) == 1) and np.asarray(fast["values"]).shape == (240, 29)
    # frames carry session time on the 30 fps grid
    assert np.allclose(np.diff(fast["t"]), 1 / 30, atol=0.02)
    assert slow["received"] == 150 and slow["lost"] > 0  # a gap in its sequence numbers
    code, health = _http("GET", port, "/health")
    assert code == 200 and health["status"] == "running" and health["error"] is None
    # counted per client, server side; which client connected first is a race, so each finds
    # its own row by the id its hello carried
    # (both have left: /health lists live clients and keeps the last ones that left, issue 26;
    # the server notices the second close a moment after the client made it)
    deadline = time.monotonic() + 5
    while health["clients_departed"] < 2 and time.monotonic() < deadline:
        time.sleep(0.1)
        health = _http("GET", port, "/health")[1]
    assert health["clients_departed"] >= 2
    by_id = {c["id"]: c for c in health["clients"] + health["departed_recent"]}
    assert fast["hello"]["client"] != slow["hello"]["client"]
    assert by_id[fast["hello"]["client"]]["dropped"] == 0 and by_id[slow["hello"]["client"]]["dropped"] > 0

    # control plane: audio in, an intention the backbone cannot take, interrupts with sequences
    pcm = (0.1 * np.sin(np.arange(1600) / 5) * 32767).astype("<i2").tobytes()
    code, res = _http(
        "POST", port, "/audio", {"channel": "user", "sr": 24000, "pcm16": base64.b64encode(pcm).decode()}
    )
    assert code == 200 and res["written"] == 1600
    code, res = _http("POST", port, "/audio", {"channel": "user", "sr": 16000, "pcm16": ""})
    assert code == 422 and "24000 Hz" in res["error"]
    code, res = _http("POST", port, "/audio", {"channel": "left", "sr": 24000, "pcm16": ""})
    assert code == 422 and res["field"] == "channel" and "'left'" in res["error"]
    code, res = _http("POST", port, "/intention", {"text": "wave"})
    assert code == 409 and "no ControlNet" in res["error"]
    # well ahead of the current number: the user audio just posted may still be detected as a
    # barge-in (which takes the next number) between this read and the POST
    seq = _http("GET", port, "/health")[1]["interrupt_seq"] + 100
    code, res = _http("POST", port, "/interrupt", {"sequence": seq, "type": "manual"})
    assert code == 200 and res["sequence"] == seq
    code, res = _http("POST", port, "/interrupt", {"sequence": seq})
    assert code == 409 and "stale" in res["error"]

    # SIGTERM: the runtime stops at its next block, reports, and the process exits 0
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=30) == 0, proc.stdout.read()
    rep = json.loads((out / "results.json").read_text())
    assert rep["error"] is None and rep["runtime"]["frames_published"] > 240
    assert any(e["kind"] == "manual" and e["sequence"] == seq for e in rep["runtime"]["barge_in"]["events"])
