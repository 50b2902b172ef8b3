"""The motion service's faults (issue 26), on a real server on 127.0.0.1: every malformed field
is a 422 naming it, a body over the limit a 413, strict /interrupt types, half-open
connections closed, /health listing live clients and counting departed ones, a large
/audio parsed off the event loop."""

from __future__ import annotations

import base64
import json
import socket
import time

import numpy as np
import pytest

from tests.runtime.test_serve_boundary import Reader, start_service

pytest.importorskip("fastapi")
httpx = pytest.importorskip("httpx")


@pytest.fixture(scope="module")
def svc(tmp_path_factory, g1_mjcf):
    from proact.runtime.probe import wait_running
    from tests.runtime.test_runtime_loop import export_tiny_g1_generator

    ckpt = export_tiny_g1_generator(tmp_path_factory.mktemp("gen") / "model.pt")
    rt, s = start_service(ckpt, 0.0, seconds=60.0, max_body_bytes=2_000_000, handshake_timeout_s=1.0)
    wait_running(s.base)
    yield rt, s
    s.stop()


def _post(base: str, path: str, body) -> tuple[int, dict]:
    content = body if isinstance(body, bytes) else json.dumps(body).encode()
    r = httpx.post(f"{base}{path}", content=content, headers={"content-type": "application/json"}, timeout=10)
    return r.status_code, r.json()


@pytest.mark.parametrize("sr", [None, "abc", [16000], "16000", 16000.9, 16000.0, True, 1e23, -5])
def test_a_malformed_sr_is_a_422_naming_it(svc, sr) -> None:
    _, s = svc
    code, res = _post(s.base, "/audio", {"channel": "user", "sr": sr, "pcm16": ""})
    assert code == 422 and res["field"] == "sr" and res["error"].startswith("sr:"), res


def test_other_malformed_fields_and_bodies_are_422s_naming_them(svc) -> None:
    rt, s = svc
    code, res = _post(s.base, "/audio", b'{"channel": "user", "sr": NaN, "pcm16": ""}')
    assert code == 422 and res["field"] == "sr" and "NaN" in res["error"]
    for body, name in [
        ({"sr": rt.session.sr, "pcm16": ""}, "channel"),
        ({"channel": "user", "sr": rt.session.sr, "pcm16": "!!"}, "pcm16"),
        ({"channel": "user", "sr": rt.session.sr, "pcm16": 5}, "pcm16"),
        ({"channel": "user", "sr": rt.session.sr, "pcm16": "AAA="}, "pcm16"),  # 2 bytes: fine
        (b"[1, 2]", "body"),
        (b"{not json", "body"),
    ]:
        code, res = _post(s.base, "/audio", body)
        if name == "pcm16" and body.get("pcm16") == "AAA=":  # type: ignore[union-attr]
            assert code == 200
            continue
        assert code == 422 and res["field"] == name, (body, res)
    code, res = _post(s.base, "/intention", {"text": 3})
    assert code == 422 and res["field"] == "text"


def test_a_body_over_the_limit_is_a_413_with_or_without_a_length(svc) -> None:
    _, s = svc
    big = json.dumps({"channel": "user", "sr": 16000, "pcm16": "A" * 2_100_000}).encode()
    code, res = _post(s.base, "/audio", big)
    assert code == 413 and "max_body_bytes" in res["error"]

    def chunks():  # no Content-Length: the limit is enforced while the body streams in
        for i in range(0, len(big), 65536):
            yield big[i : i + 65536]

    r = httpx.post(
        f"{s.base}/audio", content=chunks(), headers={"content-type": "application/json"}, timeout=10
    )
    assert r.status_code == 413


@pytest.mark.parametrize(
    "seq,field",
    [
        (True, "sequence"),
        (1e23, "sequence"),
        ("5", "sequence"),
        (2.5, "sequence"),
        (None, "sequence"),
        (10**30, "sequence"),
        (0, "sequence"),
    ],
)
def test_interrupt_sequences_are_strict_integers(svc, seq, field) -> None:
    _, s = svc
    code, res = _post(s.base, "/interrupt", {"sequence": seq, "type": "manual"})
    assert code == 422 and res["field"] == field, res


def test_interrupt_types_and_stale_sequences(svc) -> None:
    rt, s = svc
    code, res = _post(s.base, "/interrupt", {"sequence": rt.barge.sequence + 1, "type": 7})
    assert code == 422 and res["field"] == "type"
    seq = rt.barge.sequence + 1
    assert _post(s.base, "/interrupt", {"sequence": seq, "type": "agent_self"})[0] == 200
    code, res = _post(s.base, "/interrupt", {"sequence": seq})
    assert code == 409 and "stale" in res["error"] and res["current"] >= seq


def test_half_open_connections_are_closed(svc) -> None:
    _, s = svc
    port = int(s.base.rsplit(":", 1)[1])
    socks = []
    for payload in (b"", b"GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\n"):  # nothing, and half a request
        k = socket.create_connection(("127.0.0.1", port), timeout=10)
        k.sendall(payload)
        socks.append(k)
    t0 = time.monotonic()
    for k in socks:
        assert k.recv(1024) == b""  # closed by the service, not by us
        k.close()
    assert time.monotonic() - t0 < 6.0  # handshake_timeout_s = 1 (plus the watchdog's period)


def test_health_lists_live_clients_and_counts_departed_ones(svc) -> None:
    _, s = svc
    before = httpx.get(f"{s.base}/health").json()
    reader = Reader(s.base.replace("http", "ws") + "/motion")
    reader.wait_frames(5)
    live = httpx.get(f"{s.base}/health").json()
    assert len(live["clients"]) == len(before["clients"]) + 1
    reader.stop.set()
    reader.thread.join(5)
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline:
        after = httpx.get(f"{s.base}/health").json()
        if after["clients_departed"] == before["clients_departed"] + 1:
            break
        time.sleep(0.1)
    assert after["clients_departed"] == before["clients_departed"] + 1
    assert len(after["clients"]) == len(before["clients"])
    assert after["departed_recent"][-1]["sent"] >= 5


def test_a_large_audio_post_does_not_stall_the_stream(svc) -> None:
    rt, s = svc
    reader = Reader(s.base.replace("http", "ws") + "/motion")
    reader.wait_frames(10)
    x = (0.01 * np.random.default_rng(0).standard_normal(rt.session.sr * 45)).astype(
        np.float32
    )  # 45 s: 1.9 MB
    body = {
        "channel": "user",
        "sr": rt.session.sr,
        "pcm16": base64.b64encode((x * 32767).astype("<i2").tobytes()).decode(),
    }
    t0 = time.perf_counter()
    code, res = _post(s.base, "/audio", body)
    t1 = time.perf_counter()
    assert code == 200 and res["written"] > 0
    time.sleep(0.3)
    reader.stop.set()
    times = np.array([t for t, _ in reader.rec.frames if t0 - 0.2 <= t <= t1 + 0.3])
    assert len(times) > 3
    # frames kept coming at 30 fps while the body was parsed (in a worker thread)
    assert np.diff(times).max() < 0.5, np.diff(times).max()
