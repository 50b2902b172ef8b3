"""Barge-in on real audio streams: the VADs, the agent's speech output and the wall-clock
runtime reacting to planted user onsets (issue 15)."""

from __future__ import annotations

import asyncio

import numpy as np
import pytest

from proact.errors import ConfigError
from proact.runtime.interrupt import BargeIn
from proact.runtime.session import RecordedSession, synthesize_barge_in_session
from proact.runtime.sinks import LoggingVerbalSink
from proact.runtime.vad import EnergyVAD, make_vad


def _push_blocks(vad, x: np.ndarray, sr: int, block_s: float = 0.1) -> list:
    n = int(block_s * sr)
    return [e for i in range(0, len(x), n) for e in vad.push(x[i : i + n])]


@pytest.mark.parametrize("kind", ["energy", "webrtc"])
def test_vads_find_the_planted_onsets_of_a_recorded_session(kind, tmp_path) -> None:
    if kind == "webrtc":
        pytest.importorskip("webrtcvad")
    sess = RecordedSession.load(synthesize_barge_in_session(40.0, seed=3).save(tmp_path / "s"))
    assert len(sess.barge_in_onsets) >= 3  # planted, saved and read back
    vad = make_vad(kind, sess.sr)
    assert vad.kind == kind
    starts = [e.t for e in _push_blocks(vad, sess.audio[1], sess.sr) if e.kind == "start"]
    for t in sess.barge_in_onsets:
        # the VAD places the onset within two 30 ms frames of the planted one
        assert min(abs(np.array(starts) - t)) <= 0.07, (t, starts)


def test_energy_vad_smoothing_and_bad_settings() -> None:
    sr = 16000
    vad = EnergyVAD(sr, onset_frames=2, hang_frames=3)
    tone = 0.3 * np.sin(2 * np.pi * 200 * np.arange(int(0.03 * sr)) / sr).astype(np.float32)
    quiet = np.zeros_like(tone)
    # one loud frame is a click, not speech; two start it; two quiet frames do not end it
    assert vad.push(np.concatenate([tone, quiet])) == []
    ev = vad.push(np.concatenate([tone, tone, quiet, quiet, tone]))
    assert [(e.kind, e.frame) for e in ev] == [("start", 2)]
    ev = vad.push(np.concatenate([quiet, quiet, quiet]))
    assert [(e.kind, e.frame) for e in ev] == [("end", 7)]
    with pytest.raises(ConfigError, match="vad='silero'"):
        make_vad("silero", sr)
    with pytest.raises(ConfigError, match="onset_frames"):
        EnergyVAD(sr, onset_frames=0)


def test_verbal_sink_stop_cuts_the_playing_utterance_and_flushes_the_queue() -> None:
    sink = LoggingVerbalSink()
    for t in (0.0, 0.1):
        asyncio.run(sink.say(t, "one two three four five", False))  # 2 s each at 2.5 words/s
    assert sink.events[1].start_t == pytest.approx(2.0)  # queued behind the first
    assert sink.speaking(1.0) and not sink.speaking(4.5)
    assert sink.stop(1.0) == 2
    assert sink.events[0].cut_t == 1.0 and sink.events[1].flushed
    assert not sink.speaking(1.0) and not sink.speaking(2.5)


def test_barge_in_mutes_the_rest_of_the_agent_utterance_and_counts_sequences() -> None:
    sr = 16000
    n = int(0.1 * sr)
    speech = (0.3 * np.sin(2 * np.pi * 180 * np.arange(n) / sr)).astype(np.float32)
    silence = np.zeros(n, np.float32)
    sink = LoggingVerbalSink()
    asyncio.run(sink.say(0.0, " ".join(["w"] * 20), False))

    class Gen:
        intention = "wave"

        def set_intention(self, text):
            self.intention = text

    gen = Gen()
    b = BargeIn(sr, "energy", sink, gen)
    outs = [b.step(speech, silence, 0.1 * (i + 1)) for i in range(3)]  # the agent speaks alone
    assert b.sequence == 0 and all(np.array_equal(o, speech) for o in outs)
    out = b.step(speech, speech, 0.4)  # the user starts: barge-in
    assert b.sequence == 1 and gen.intention is None and sink.events[0].cut_t == 0.4
    assert np.all(out[int(0.06 * sr) :] == 0)  # muted from the onset on (two frames to decide)
    assert np.all(b.step(speech, speech, 0.5) == 0)  # the rest of the agent's utterance is muted
    for i in range(7):  # the agent's (recorded) utterance ends (0.6 s hangover): muting ends with it
        b.step(silence, silence, 0.6 + 0.1 * i)
    assert np.array_equal(b.step(speech, silence, 1.4), speech)
    b.step(speech, speech, 1.5)  # a new user onset over the agent's next utterance: barge-in #2
    b.step(speech, speech, 1.6)  # the user keeps talking: no new onset
    assert b.sequence == 2
    s = b.summary()
    assert s["barge_ins"] == 2 and s["user_onsets"] == 2 and s["verbal_flushed"] == 1 and s["vad"] == "energy"
    assert s["events"][0]["agent_muted_until"] is not None


def test_wall_clock_runtime_reacts_to_every_planted_barge_in(tmp_path, g1_mjcf) -> None:
    pytest.importorskip("torch")
    from test_runtime_loop import export_tiny_g1_generator

    from proact.inference import load_generator
    from proact.runtime.loop import DualSystemRuntime, RuntimeConfig
    from proact.runtime.sinks import RecorderSink

    with pytest.raises(ConfigError, match="clock=wall"):
        RuntimeConfig(clock="fast", barge_in=True)
    sess = synthesize_barge_in_session(14.0, seed=3)
    assert len(sess.barge_in_onsets) >= 2
    sink = LoggingVerbalSink()
    # the agent starts talking with its first turn (3.3 s, before it the user speaks alone)
    asyncio.run(sink.say(3.4, " ".join(["w"] * 30), False))
    gen = load_generator(export_tiny_g1_generator(tmp_path / "m.pt"), steps=4)
    rt = DualSystemRuntime(
        gen,
        sess,
        motion_sinks=[RecorderSink()],
        verbal_sink=sink,
        cfg=RuntimeConfig(clock="wall", barge_in=True, vad="energy", budget_s=0.3),
    )
    rep = rt.run()
    b = rep.barge_in
    assert b["barge_ins"] >= len(sess.barge_in_onsets)
    for t in sess.barge_in_onsets:
        ev = next(e for e in b["events"] if t <= e["stopped_t"] < t + 1.0)
        assert ev["stopped_t"] - t < 0.4  # one 0.1 s block, two VAD frames and the processing
        # the next chunk made after it is listening motion, within a chunk + look-ahead + T_gen
        assert ev["listening_t"] is not None and ev["listening_t"] - ev["stopped_t"] < 1.0 + 0.3 + 0.5
    assert sink.events[0].cut_t is not None and sink.stops
    assert b["stale_chunks_dropped"] >= 1 and rep.dropped_frames > 0  # dropped stale frames, the pose held
