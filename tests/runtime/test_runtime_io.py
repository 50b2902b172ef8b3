"""Runtime inputs and outputs: recorded sessions, the BVH socket stream and its receiver."""

from __future__ import annotations

import json
import threading

import numpy as np
import pytest

from proact.errors import ConfigError, DataError
from proact.motion.representation import MotionFormat
from proact.motion.skeleton import synthetic_skeleton
from proact.runtime.loop import LatestSlot
from proact.runtime.session import RecordedSession, synthesize_session
from proact.runtime.sinks import BVHFileSink, BVHSocketSink, bvh_header, receive_bvh


def test_synthetic_session_round_trip(tmp_path) -> None:
    s = synthesize_session(12.0, seed=3)
    assert s.audio.shape[0] == 2 and abs(s.duration - 12.0) < 1e-6
    assert s.transcript and all(t.speaker in ("user", "agent") for t in s.transcript)
    assert len(s.frames) == 12
    again = synthesize_session(12.0, seed=3)
    assert np.array_equal(s.audio, again.audio) and s.transcript == again.transcript
    s.frames[0].jpeg = b"\xff\xd8fakejpeg"
    s.save(tmp_path / "sess")
    back = RecordedSession.load(tmp_path / "sess")
    assert back.sr == s.sr and back.transcript == s.transcript and back.frames[0].jpeg == b"\xff\xd8fakejpeg"
    assert np.abs(back.audio - s.audio).max() < 1e-4  # 16-bit PCM
    turns, frames = back.cognitive_inputs()
    assert turns[0].text == s.transcript[0].text and frames[1].caption == s.frames[1].caption


def test_bad_sessions_name_the_file(tmp_path) -> None:
    with pytest.raises(DataError, match="session.json missing"):
        RecordedSession.load(tmp_path)
    synthesize_session(3.0).save(tmp_path / "s")
    meta = tmp_path / "s" / "session.json"
    doc = json.loads(meta.read_text())
    doc["transcript"] = [{"t": 1.0}]
    meta.write_text(json.dumps(doc))
    with pytest.raises(DataError, match="session.json: malformed transcript"):
        RecordedSession.load(tmp_path / "s")
    doc["version"] = 99
    meta.write_text(json.dumps(doc))
    with pytest.raises(DataError, match="version"):
        RecordedSession.load(tmp_path / "s")


def test_latest_slot_keeps_only_the_newest() -> None:
    slot = LatestSlot()
    assert slot.take() is None
    slot.put(1)
    slot.put(2)
    assert slot.take() == 2 and slot.take() is None and slot.writes == 2


def _motion(fmt: MotionFormat, t: int) -> np.ndarray:
    rng = np.random.default_rng(0)
    ex = np.zeros((t, fmt.num_joints, 3))
    ex[:, 5:9] = 0.3 * np.sin(np.linspace(0, 3, t))[:, None, None] * rng.normal(size=(1, 4, 3))
    root = np.zeros((t, 3))
    root[:, 1] = 0.95
    return fmt.encode(ex, root)


def test_bvh_socket_stream_reaches_a_receiver(tmp_path) -> None:
    from proact.data.bvh.convert import vectors_to_bvh
    from proact.data.bvh.parse import parse_hierarchy

    fmt = MotionFormat(synthetic_skeleton(), "synth")
    x = _motion(fmt, 45)
    sink = BVHSocketSink(fmt)
    got: list[np.ndarray] = []
    result: dict = {}

    def rx() -> None:
        result["header"], result["n"] = receive_bvh(*sink.address, got.append, max_frames=45, timeout_s=5)

    th = threading.Thread(target=rx)
    th.start()
    import time

    deadline = time.time() + 5
    while not sink._clients and time.time() < deadline:  # wait for the connection
        time.sleep(0.01)
    for i, f in enumerate(x):
        sink.push(i / 30, f)
    th.join(timeout=10)
    sink.close()
    assert result["n"] == 45
    sk, channels = parse_hierarchy(result["header"][: result["header"].index("MOTION")])
    assert sk.names == fmt.skeleton.names
    want = vectors_to_bvh(x, fmt).frames
    assert np.allclose(np.stack(got), want, atol=1e-3)
    file_sink = BVHFileSink(tmp_path / "out.bvh", fmt)
    for i, f in enumerate(x):
        file_sink.push(i / 30, f)
    file_sink.close()
    assert (tmp_path / "out.bvh").read_text().count("\n") > 45


def test_bvh_output_rejects_robot_formats() -> None:
    class NotHuman:
        kind = "g1_joint_angles"

    with pytest.raises(ConfigError, match="human skeleton"):
        bvh_header(NotHuman())


def test_asr_engines_name_their_package_and_recorded_needs_none() -> None:
    from proact.errors import MissingExtraError
    from proact.runtime.asr import RecordedTranscript, Turn, build_asr

    for engine, pkg in (("vosk", "vosk"), ("faster-whisper", "faster-whisper")):
        try:
            __import__(pkg.replace("-", "_"))
        except ImportError:
            with pytest.raises(MissingExtraError, match=f"pip install {pkg}"):
                build_asr(engine, **({"model_path": "x"} if engine == "vosk" else {}))
    with pytest.raises(ConfigError, match="unknown ASR engine"):
        build_asr("nope")
    rec = RecordedTranscript([Turn(2.0, "user", "b"), Turn(1.0, "user", "a")])
    assert (
        [t.text for t in rec.until(1.5)] == ["a"]
        and [t.text for t in rec.until(5)] == ["b"]
        and rec.until(9) == []
    )
