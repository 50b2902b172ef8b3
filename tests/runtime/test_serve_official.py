"""``serve protocol=official`` driven by a client written from the authors' documented
behaviour (ProActRobot/ProAct-Official: src/client/realtime_client.py, interruption_core.py
and their runtime smoke): health, clock sync, /ws/motion?uid=, WAV audio at their rates
through /api/v1/stream, one motion message per window of 31 values, interruptions answered
"ok"/"ignored" and broadcast, set_zero_time restarting the sequence. Real server on 127.0.0.1."""

from __future__ import annotations

import asyncio
import base64
import io
import json
import time

import numpy as np
import pytest

from tests.runtime.test_serve_boundary import start_service

pytest.importorskip("fastapi")
websockets = pytest.importorskip("websockets")
httpx = pytest.importorskip("httpx")
sf = pytest.importorskip("soundfile")

UID = "mic_user_001"  # their client's default PROACT_CLIENT_ID
HEADERS = {"uid": UID}


def wav_b64(x: np.ndarray, sr: int) -> str:
    buf = io.BytesIO()
    sf.write(buf, x, sr, format="WAV", subtype="PCM_16")
    return base64.b64encode(buf.getvalue()).decode()


def audio_message(b64: str, speaker: str, index: int, turn: int, rate: int, offset_ms: int) -> dict:
    """Their client's send_audio_chunk body."""
    return {
        "messages": [
            {
                "role": "user" if speaker == "user" else "assistant",
                "content": [
                    {
                        "type": "input_audio",
                        "input_audio": {
                            "data": b64,
                            "format": "wav",
                            "speaker": speaker,
                            "index": index,
                            "turn": turn,
                            "sample_rate": rate,
                            "offset_ms": offset_ms,
                        },
                    }
                ],
            }
        ]
    }


def decode_motion(b64: str) -> np.ndarray:
    return np.load(io.BytesIO(base64.b64decode(b64)), allow_pickle=False)


@pytest.fixture(scope="module")
def svc(tmp_path_factory, g1_mjcf):
    from proact.runtime.probe import wait_running
    from tests.runtime.test_runtime_loop import export_tiny_g1_generator

    ckpt = export_tiny_g1_generator(tmp_path_factory.mktemp("gen") / "model.pt")
    rt, s = start_service(ckpt, 0.0, seconds=60.0, protocol="official")
    wait_running(s.base)
    yield rt, s
    s.stop()


def test_the_authors_client_connects_streams_and_interrupts(svc) -> None:
    rt, s = svc
    base, ws_url = s.base, s.base.replace("http", "ws") + f"/ws/motion?uid={UID}"
    h = httpx.get(f"{base}/api/v1/health", timeout=5).json()
    assert h["status"] == "OK" and h["interruption_support"] is True
    assert len(h["motion"]["names"]) == 31 and len(h["motion"]["absent"]) == 20
    t_ns = httpx.get(f"{base}/api/v1/time", timeout=5).json()["server_time"]
    assert isinstance(t_ns, int) and abs(t_ns - time.time_ns()) < 2e9

    async def client() -> dict:
        got: dict = {"motion": [], "interruption": []}
        async with websockets.connect(ws_url, max_size=None) as ws:

            async def read_until(kind: str, n: int, timeout_s: float = 10.0) -> None:
                deadline = time.monotonic() + timeout_s
                while len(got[kind]) < n:
                    pkt = json.loads(await asyncio.wait_for(ws.recv(), deadline - time.monotonic()))
                    if pkt["type"] in got and pkt["data"].get("id") == UID:
                        got[pkt["type"]].append(pkt["data"])

            async def read_manual(n: int) -> None:
                # the service's own VAD may also hear the POSTed user audio barge in: those
                # interruptions carry the client's current sequence, not a new one
                while sum(m["interruption"]["type"] == "manual" for m in got["interruption"]) < n:
                    await read_until("interruption", len(got["interruption"]) + 1)

            await read_until("motion", 3)
            # their rates: the user's microphone at 16 kHz, the agent's voice at 24 kHz, 1 s each
            user = 0.2 * np.sin(2 * np.pi * 220 * np.arange(16000) / 16000)
            agent = 0.2 * np.sin(2 * np.pi * 330 * np.arange(24000) / 24000)
            before = np.count_nonzero(rt.session.audio, axis=1)
            r1 = httpx.post(
                f"{base}/api/v1/stream",
                headers=HEADERS,
                timeout=10,
                json=audio_message(wav_b64(user, 16000), "user", 1, 1, 16000, 0),
            )
            r2 = httpx.post(
                f"{base}/api/v1/stream",
                headers=HEADERS,
                timeout=10,
                json=audio_message(wav_b64(agent, 24000), "assistant", 2, 1, 24000, 0),
            )
            got["stream"] = [r1.json(), r2.json()]
            got["written"] = np.count_nonzero(rt.session.audio, axis=1) - before
            r3 = httpx.post(
                f"{base}/api/v1/stream",
                headers=HEADERS,
                timeout=10,
                json={
                    "messages": [
                        {"role": "user", "content": [{"type": "turn_complete", "turn_complete": {"turn": 1}}]}
                    ]
                },
            )
            got["turn"] = r3.json()
            event = {
                "type": "manual",
                "source_turn": 1,
                "target_turn": 2,
                "audio_position_ms": 0,
                "timestamp_ms": int(time.time() * 1000),
                "sequence": 1,
                "current_audio_id": 2,
            }
            got["interrupt"] = httpx.post(
                f"{base}/api/v1/interrupt", headers=HEADERS, json=event, timeout=5
            ).json()
            await read_manual(1)
            got["stale"] = httpx.post(f"{base}/api/v1/interrupt", headers=HEADERS, json=event, timeout=5)
            got["reset"] = httpx.post(f"{base}/api/v1/set_zero_time", timeout=5).json()
            got["again"] = httpx.post(
                f"{base}/api/v1/interrupt", headers=HEADERS, json=event, timeout=5
            ).json()
            await read_manual(2)
            await read_until("motion", len(got["motion"]) + 2)
        return got

    got = asyncio.run(client())
    for m in got["motion"]:
        x = decode_motion(m["motion_b64"])
        assert x.ndim == 2 and x.shape[1] == 31 and np.isfinite(x).all()  # their smoke's check
        assert list(x.shape) == m["shape"] and m["dtype"] == "float32" and 1 <= x.shape[0] <= 15
        assert m["standardised"] is False and len(m["absent"]) == 20 and "left_hand_thumb_0" in m["absent"]
        absent_idx = [h["motion"]["names"].index(n) for n in m["absent"]]
        assert np.all(x[:, absent_idx] == 0.0)  # filled with the standardised zero
    windows = [m["window"] for m in got["motion"]]
    assert windows == sorted(set(windows))  # one message per window, in order
    assert got["stream"][0]["choices"]["finish_reason"] == "audio:user:1"
    assert got["stream"][1]["choices"]["finish_reason"] == "audio:assistant:2"
    # any rate in, the session's out: 1 s of user audio at 16 kHz, 1 s of agent audio at 24 kHz
    # resampled to the session's 16 kHz (a sample or two of the filters' edges may round to 0)
    assert rt.session.sr == 16000 and abs(int(got["written"][1]) - 16000) <= 40
    assert abs(int(got["written"][0]) - 16000) <= 40
    assert got["turn"]["choices"]["finish_reason"] == "turn_complete:1"
    assert got["interrupt"]["status"] == "ok" and got["interrupt"]["sequence"] == 1
    manual = [m["interruption"] for m in got["interruption"] if m["interruption"]["type"] == "manual"]
    assert [m["sequence"] for m in manual] == [1, 1]  # the second after set_zero_time restarted it
    vad = [m["interruption"] for m in got["interruption"] if m["interruption"]["type"] != "manual"]
    assert all(m["type"] == "user_interrupt" and m["sequence"] in (0, 1) for m in vad)
    assert got["stale"].status_code == 200 and got["stale"].json()["status"] == "ignored"  # theirs: not 409
    assert got["reset"]["status"] == "ok" and isinstance(got["reset"]["zero_point"], int)
    assert got["again"]["status"] == "ok"  # the sequence restarted with the new zero point


def test_the_official_protocol_refuses_what_their_server_refuses_and_names_fields(svc) -> None:
    _, s = svc

    async def no_uid() -> None:
        async with websockets.connect(s.base.replace("http", "ws") + "/ws/motion"):
            pass

    with pytest.raises(websockets.InvalidStatus):  # closed before the handshake completes, as theirs
        asyncio.run(no_uid())
    r = httpx.post(f"{s.base}/api/v1/stream", json={"messages": []}, timeout=5)
    assert r.status_code == 422 and r.json()["field"] == "uid"
    bad = audio_message("!!", "user", 1, 1, 16000, 0)
    r = httpx.post(f"{s.base}/api/v1/stream", headers=HEADERS, json=bad, timeout=5)
    assert r.status_code == 422 and r.json()["field"] == "messages[0].content[0].input_audio.data"
    ok = audio_message(wav_b64(np.zeros(800), 16000), "user", 1, 1, 22050, 0)  # says 22050, file says 16000
    r = httpx.post(f"{s.base}/api/v1/stream", headers=HEADERS, json=ok, timeout=5)
    assert r.status_code == 422 and r.json()["field"].endswith("sample_rate")
    r = httpx.post(f"{s.base}/api/v1/interrupt", headers=HEADERS, json={"sequence": True}, timeout=5)
    assert r.status_code == 422 and r.json()["field"] == "sequence"
    assert httpx.post(f"{s.base}/audio", json={}, timeout=5).status_code in (
        404,
        405,
    )  # proact's routes are not mounted


def test_the_31_value_layout_and_its_standardisation(tmp_path) -> None:
    from proact.motion.g1_format import G1_23_JOINTS
    from proact.runtime.official_protocol import OfficialLayout

    lay = OfficialLayout(list(G1_23_JOINTS))
    assert lay.names[:3] == ["waist_yaw", "waist_roll", "waist_pitch"]
    assert lay.names[3:10] == [
        "left_shoulder_pitch",
        "left_shoulder_roll",
        "left_shoulder_yaw",
        "left_elbow",
        "left_wrist_roll",
        "left_wrist_pitch",
        "left_wrist_yaw",
    ]
    assert lay.names[10:17] == [
        "left_hand_thumb_0",
        "left_hand_thumb_1",
        "left_hand_thumb_2",
        "left_hand_middle_0",
        "left_hand_middle_1",
        "left_hand_index_0",
        "left_hand_index_1",
    ]
    assert len(lay.present) == 11 and len(lay.absent) == 20
    frames = np.zeros((2, 29))
    frames[:, G1_23_JOINTS.index("left_elbow_joint")] = np.pi / 2
    mean, std = np.arange(31, dtype=np.float32), np.full(31, 2.0, np.float32)
    np.savez(tmp_path / "s.npz", motion_mean=mean, motion_std=std)
    z = OfficialLayout(list(G1_23_JOINTS), str(tmp_path / "s.npz")).convert(frames)
    j = lay.names.index("left_elbow")
    assert z[0, j] == pytest.approx((90.0 - mean[j]) / 2.0)
    assert z[0, lay.names.index("waist_roll")] == 0.0  # absent: the standardised zero
    np.savez(tmp_path / "bad.npz", motion_mean=mean[:29], motion_std=std[:29])
    from proact.errors import ConfigError

    with pytest.raises(ConfigError, match="31 values"):
        OfficialLayout(list(G1_23_JOINTS), str(tmp_path / "bad.npz"))
