"""The dual-system runtime on real components: a (tiny, untrained) DiT exported as model.pt,
the real feature extractors, the heuristic cognitive system, the MuJoCo G1 and, for the
failure cases, a real HTTP server on 127.0.0.1."""

from __future__ import annotations

import numpy as np
import pytest

from proact.audio.layout import feature_config
from proact.runtime.loop import DualSystemRuntime, RuntimeConfig
from proact.runtime.session import synthesize_session
from proact.runtime.sinks import RecorderSink


def export_tiny_g1_generator(
    path, scale: float = 0.01, preset: str = "tiny", features: dict | None = None
) -> str:
    """An untrained tiny DiT in the G1 format whose output stays near the standing pose."""
    import torch

    from proact.robot.g1 import G1MotionFormat, load_g1
    from proact.training.checkpoint import make_export, save_export
    from proact.training.nets import build_dit

    torch.manual_seed(0)
    net = build_dit(preset, motion_dim=29)
    stand = load_g1(floating=False, proxies=False, meshes=False).standing_pose()
    mean = np.concatenate([stand, [0.0, 0.0, 0.79], np.zeros(3)]).astype(np.float32)
    stats = {
        "motion_mean": mean,
        "motion_std": np.full(29, scale, np.float32),
        "audio_mean": np.zeros(362, np.float32),
        "audio_std": np.ones(362, np.float32),
    }
    cfg = {
        "stage": "backbone",
        "preset": preset,
        "features": features or feature_config(),
        "net": {
            "_target_": "proact.training.nets.build_dit",
            "preset": preset,
            "motion_dim": 29,
            "audio_dim": 362,
            "overrides": {},
        },
    }
    save_export(path, make_export(net.state_dict(), cfg, G1MotionFormat().to_dict(), stats))
    return str(path)


@pytest.fixture(scope="module")
def g1_ckpt(tmp_path_factory, g1_mjcf) -> str:
    return export_tiny_g1_generator(tmp_path_factory.mktemp("gen") / "model.pt")


def _runtime(ckpt: str, seconds: float, clock: str, cognitive=None, sinks=None, steps: int = 4, **kw):
    from proact.inference import load_generator

    gen = load_generator(ckpt, steps=steps)
    sess = synthesize_session(seconds, seed=1)
    return DualSystemRuntime(
        gen, sess, cognitive=cognitive, motion_sinks=sinks or [], cfg=RuntimeConfig(clock=clock, **kw)
    )


def test_fast_clock_schedule_and_counts(g1_ckpt) -> None:
    from proact.cognitive.system import CognitiveSystem, SystemConfig

    rec = RecorderSink()
    rt = _runtime(
        g1_ckpt, 8.0, "fast", cognitive=CognitiveSystem(SystemConfig(condition="heuristic")), sinks=[rec]
    )
    rep = rt.run()
    assert rep.chunks == 8 and rep.frames_published == 240 and rec.frames().shape == (240, 29)
    assert rep.late_chunks == 0 and rep.dropped_frames == 0
    assert rep.cognitive_cycles >= 1 and rep.real_time_factor > 1
    # frames are published on the 30 fps grid, after the features' look-ahead and the budget
    dt = np.diff(rec.times)
    assert np.allclose(dt, 1 / 30, atol=1e-6)
    assert rep.motion_latency_s == pytest.approx(rep.chunk_log[0]["audio_ready"] + rt.budget_s)


def test_fast_clock_counts_late_chunks_with_a_tight_budget(g1_ckpt) -> None:
    rep = _runtime(g1_ckpt, 6.0, "fast", steps=20, budget_s=1e-4).run()
    # chunks completed by the end-of-session flush are available before their playback
    # time; every chunk generated while the audio streams in misses a 0.1 ms budget
    streamed = [c for c in rep.chunk_log if c["audio_ready"] < rep.session_s]
    assert streamed and all(c["late"] and c["dropped_frames"] > 0 for c in streamed)
    assert rep.late_chunks >= len(streamed)  # a flushed chunk queued behind late ones can be late too
    # held frames are published in place of the late ones (the stream never stalls); only
    # the first chunk's missed frames have no earlier frame to hold
    assert rep.frames_published == 180 - rep.chunk_log[0]["dropped_frames"]


def _wall_check(rep, seconds: float) -> None:
    assert rep.chunks == int(seconds) and rep.dropped_frames == 0 and rep.late_chunks == 0
    assert rep.frames_published == int(seconds) * 30


def test_wall_clock_keeps_30fps_with_an_unreachable_backend(g1_ckpt, monkeypatch) -> None:
    import socket

    from proact.cognitive.llm.openai_backend import OpenAIBackend
    from proact.cognitive.system import CognitiveSystem, SystemConfig

    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nothing listens there: every call is refused
    monkeypatch.setenv("PROACT_TEST_KEY", "x")
    backend = OpenAIBackend(
        model="m",
        base_url=f"http://127.0.0.1:{port}/v1",
        api_key_env="PROACT_TEST_KEY",
        timeout_s=1.0,
        max_retries=1,
        backoff_s=0.05,
    )
    rec = RecorderSink()
    rt = _runtime(
        g1_ckpt,
        5.0,
        "wall",
        cognitive=CognitiveSystem(SystemConfig(condition="full"), backend),
        sinks=[rec],
        min_cycle_s=0.5,
    )
    rep = rt.run()
    _wall_check(rep, 5.0)
    assert rep.cognitive_cycles >= 1 and rep.cognitive_failures == rep.cognitive_cycles
    assert np.median(np.diff(rec.times)) == pytest.approx(1 / 30, abs=0.004)


def test_wall_clock_keeps_30fps_with_a_10s_backend(g1_ckpt, monkeypatch) -> None:
    from proact.cognitive.llm.openai_backend import OpenAIBackend
    from proact.cognitive.system import CognitiveSystem, SystemConfig
    from tests.llm_server import LLMTestServer

    monkeypatch.setenv("PROACT_TEST_KEY", "x")
    with LLMTestServer(latency=10.0) as srv:
        backend = OpenAIBackend(model="m", base_url=srv.url, api_key_env="PROACT_TEST_KEY", timeout_s=30.0)
        rec = RecorderSink()
        rt = _runtime(
            g1_ckpt,
            5.0,
            "wall",
            cognitive=CognitiveSystem(SystemConfig(condition="full"), backend),
            sinks=[rec],
        )
        rep = rt.run()
    _wall_check(rep, 5.0)
    assert rep.cognitive_cycles == 0  # the first answer would come after the session
    assert np.percentile(np.diff(rec.times), 95) < 1 / 30 + 0.02


def test_deployment_check_passes_and_fails_honestly(g1_ckpt, tmp_path) -> None:
    from proact.inference import load_generator
    from proact.runtime.check import evaluate, reports_of, run_check, thresholds_from

    sess = synthesize_session(4.0, seed=2)
    # behavioral only: the plan channels and locomotion have nothing to measure, so the check
    # passes only with those figures waived by name (issue 13: it failed to say so before)
    unmeasured = (
        "locomotion_pos_error",
        "locomotion_yaw_error",
        "move_error",
        "turn_error",
        "gestures",
        "dialogue",
        "locomotion",
        "plans_rejected_or_dropped",
    )
    ok = run_check(
        load_generator(g1_ckpt, steps=4),
        sess,
        tmp_path / "ok",
        sim_cfg={"meshes": False},
        render=False,
        runtime_cfg=RuntimeConfig(clock="fast"),
        waive=unmeasured,
    )
    assert ok["passed"], [c for c in ok["checks"] if not c["passed"]]
    report = (tmp_path / "ok" / "REPORT.md").read_text()
    assert report.startswith("# Deployment check: **PASS**")
    assert f"Waived (not measured, by name): {', '.join(unmeasured)}." in report
    assert ok["exercised"]["chunks_generated"] == 4 and ok["exercised"]["frames_simulated"] > 0
    # the same run without the waivers fails on exactly those figures, each "not measured"
    sim, rt = reports_of(ok)
    rows = evaluate(
        sim,
        rt,
        thresholds_from(None),
        substeps=ok["substeps"],
        commanded=ok["robot"]["commanded_joint_check"],
        ex=ok["exercised"],
        limb_p95="n/a",
    )
    assert {r["id"] for r in rows if not r["passed"]} == set(unmeasured)
    assert all(r["status"] == "not measured" and r["value"] is None for r in rows if not r["passed"])
    # the same untrained net with 100x the motion scale jerks far past the robot's limits
    wild = export_tiny_g1_generator(tmp_path / "wild.pt", scale=1.0)
    bad = run_check(
        load_generator(wild, steps=4), sess, tmp_path / "bad", sim_cfg={"meshes": False}, render=False
    )
    assert not bad["passed"]
    failed = {c["check"] for c in bad["checks"] if not c["passed"]}
    assert failed and "late chunks" not in failed


def test_plans_route_to_channels_and_backbones_skip_gestures(g1_ckpt) -> None:
    from proact.cognitive.plan import BehaviorPlan
    from proact.cognitive.system import CycleRecord
    from proact.runtime.sinks import LoggingVerbalSink

    class Robot:
        def __init__(self) -> None:
            self.cmds: list = []

        def submit_locomotion(self, cmd, t) -> None:
            self.cmds.append((t, cmd))

    plan = BehaviorPlan.model_validate(
        {
            "motion_intent": "wave the right hand",
            "dialogue_prefill": "Hello there.",
            "should_interrupt": False,
            "locomotion": [{"action": "turn", "direction": "left", "magnitude": 30}],
        }
    )
    rec = CycleRecord(
        k=0,
        condition="full",
        t_start=0.0,
        t_end=1.0,
        inputs={},
        raw_plan=plan,
        plan=plan,
        rules=[],
        memory={},
        tokens={},
        latency_s={},
        attempts={},
        triggered=True,
        max_score=5,
    )
    robot, verbal = Robot(), LoggingVerbalSink()
    rt = _runtime(g1_ckpt, 3.0, "fast")
    rt.robot, rt.verbal = robot, verbal
    rt.router.slot.put(rec)
    rt.router.apply(1.5)
    assert (
        rt.router.applied == {"gesture": 0, "dialogue": 1, "locomotion": 1}
        and rt.router.skipped_gestures == 1
    )
    # the command reaches the robot as the plan's typed LocomotionCommand, never re-parsed
    assert robot.cmds == [(1.5, plan.locomotion[0])] and robot.cmds[0][1] is plan.locomotion[0]
    assert verbal.events[0].prefill == "Hello there."
    assert rt.gen.intention is None  # the audio-only backbone was never asked to take an intention


def test_runtime_refuses_a_checkpoint_trained_on_other_features(tmp_path) -> None:
    from proact.errors import CheckpointError
    from proact.inference import load_generator

    centred = export_tiny_g1_generator(tmp_path / "centred.pt", features=feature_config("centered"))
    gen = load_generator(centred, steps=2)
    assert gen.features["tempogram"] == "centered"
    sess = synthesize_session(2.0, seed=1)
    with pytest.raises(CheckpointError, match=r"centred\.pt: .*tempogram='centered'.*tempogram='causal'"):
        DualSystemRuntime(gen, sess, cfg=RuntimeConfig())  # the default runtime computes causal features
    rt = DualSystemRuntime(gen, sess, cfg=RuntimeConfig(tempogram="centered", budget_s=1.0))
    assert rt.run().features["tempogram"] == "centered"


def test_latency_is_measured_from_stamps_on_both_clocks(g1_ckpt) -> None:
    """Every played frame is stamped; with a fixed playback offset all frames share one
    latency (to the feed granularity), which the stamps must reproduce from the schedule."""
    for clock in ("fast", "wall"):
        rt = _runtime(g1_ckpt, 4.0, clock, budget_s=0.3)
        rep = rt.run()
        assert rep.late_chunks == 0 and rep.latency_frames == rep.frames_published == 120
        lat = rt.stamps.latencies()
        # frame g's block (feed_frames=3) arrives at its end; it plays budget after chunk 0's
        # features (chunk + look-ahead, rounded up to a block) plus g / 30
        ready0 = rep.chunk_log[0]["audio_ready"]
        g = np.arange(120)
        expect = ready0 + 0.3 + g / 30 - (g // 3 + 1) * 0.1
        tol = 1e-6 if clock == "fast" else 0.05  # wall: the event loop's scheduling jitter
        np.testing.assert_allclose(lat, expect, atol=tol)
        assert rep.latency_median_s == pytest.approx(np.median(lat))
        assert rep.latency_p95_s >= rep.latency_median_s > 0
        # causal features: ~0.2 s of look-ahead, so a 1 s chunk with a 0.3 s budget stays under 1.5 s
        assert rep.features["tempogram"] == "causal" and rep.latency_median_s < 1.5


def test_measured_budget_and_half_second_chunks(g1_ckpt) -> None:
    from proact.errors import ConfigError
    from proact.inference import load_generator

    gen = load_generator(g1_ckpt, steps=4, window=45, overlap=30)
    sess = synthesize_session(3.0, seed=1)
    with pytest.raises(ConfigError, match="chunk_frames=30 but the generator emits 15"):
        DualSystemRuntime(gen, sess, cfg=RuntimeConfig())
    rt = DualSystemRuntime(gen, sess, cfg=RuntimeConfig(chunk_frames=15))
    rep = rt.run()
    assert rep.chunks == 6 and rep.chunk_frames == 15 and rep.frames_published == 90
    # the budget was measured (budget_margin x the slowest warm-up call), not assumed
    assert 0 < rep.budget_s <= rt.chunk_s and rt.cfg.budget_s is None
    assert rep.latency_median_s < 1.0
    # this 4-step tiny model warms up in milliseconds: the floor keeps its budget above the
    # scheduling pauses of a live process
    assert rep.budget_s >= rt.cfg.budget_floor_s
    with pytest.raises(ConfigError, match="budget_floor_s"):
        RuntimeConfig(chunk_frames=15, budget_floor_s=-1.0)
