"""The deployment check cannot pass what it did not check (issue 13), on real components:
the tiny G1-format DiT of test_runtime_loop, the real feature extractors, the real
CognitiveSystem talking HTTP to the loopback OpenAI-compatible server, the real policy,
DualSystemRuntime, SimSink and the MuJoCo G1."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from proact.errors import ConfigError
from proact.runtime.check import (
    FIGURES,
    SimSink,
    evaluate,
    exercised,
    parse_waivers,
    reports_of,
    run_check,
    thresholds_from,
)
from proact.runtime.loop import DualSystemRuntime, RuntimeConfig
from proact.runtime.session import synthesize_session

pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(scope="module")
def g1_ckpt(tmp_path_factory, g1_mjcf) -> str:
    from test_runtime_loop import export_tiny_g1_generator

    return export_tiny_g1_generator(tmp_path_factory.mktemp("gen") / "model.pt")


def _plan(locomotion: list[dict], user_intent: int = 5) -> dict:
    """A complete behavior_plan answer, as a model would send it (every field present)."""
    scores = {
        d: 1
        for d in (
            "visual_scene_change",
            "user_intent",
            "conversation_state",
            "social_protocol",
            "emotional_need",
        )
    }
    scores["user_intent"] = user_intent
    return {
        "scores": scores,
        "triggered": ["user_intent"] if user_intent >= 4 else [],
        "motion_intent": "",
        "should_interrupt": False,
        "dialogue_prefill": "",
        "locomotion": locomotion,
        "reasoning": "History check: nothing done yet. The user asked.",
    }


def test_session_shorter_than_one_chunk_is_refused(g1_ckpt, tmp_path) -> None:
    from proact.inference import load_generator

    gen = load_generator(g1_ckpt, steps=4)
    with pytest.raises(ConfigError, match="shorter than one chunk"):
        run_check(
            gen, synthesize_session(0.9, seed=0), tmp_path / "short", sim_cfg={"meshes": False}, render=False
        )
    assert not (tmp_path / "short" / "results.json").exists()  # refused before anything ran
    with pytest.raises(ConfigError, match="waive: unknown figure"):
        run_check(gen, synthesize_session(2.0, seed=0), tmp_path / "w", waive=("locomotion_pos_eror",))


@pytest.mark.parametrize("spec", ["synth:-5", "synth:0", "synth:abc", "synth:nan", "synth:inf"])
def test_bad_synthetic_session_is_one_error_line_and_exit_2(spec, capsys) -> None:
    from proact.runtime.__main__ import main

    assert main(["check", f"session={spec}", "ckpt=unused.pt"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: session={spec}:")


def test_waiver_names_are_checked_and_parsed(capsys) -> None:
    assert parse_waivers("[locomotion_pos_error, turn_error]") == ("locomotion_pos_error", "turn_error")
    assert parse_waivers("dialogue") == ("dialogue",) and parse_waivers(["gestures"]) == ("gestures",)
    assert parse_waivers("") == ()
    from proact.runtime.__main__ import main

    assert main(["check", "session=synth:2", "ckpt=unused.pt", "waive=[locomotion_pos_eror]"]) == 2
    assert "unknown figure(s) ['locomotion_pos_eror']" in capsys.readouterr().err


def test_plans_move_and_turn_the_simulated_g1(g1_ckpt, g1_mjcf, monkeypatch) -> None:
    """Planner JSON over HTTP -> parse -> policy -> runtime -> SimSink -> MuJoCo: "move forward
    1.0 m" is executed within 0.1 m and "turn left 90 deg" within 10 deg (pelvis pose in the sim)."""
    from proact.cognitive.llm.openai_backend import OpenAIBackend
    from proact.cognitive.system import CognitiveSystem, SystemConfig
    from proact.inference import load_generator
    from proact.robot.sim import SimG1
    from tests.llm_server import LLMTestServer, schema_instance

    planner_calls: list[int] = []

    def responder(body: dict) -> dict:
        fmt = body["response_format"]["json_schema"]
        if fmt["name"] != "behavior_plan":
            return schema_instance(fmt["schema"])
        k = len(planner_calls)
        planner_calls.append(k)
        if k == 0:  # cycle 0 (t = 0-2 s)
            return _plan(
                [
                    {
                        "action": "move",
                        "direction": "forward",
                        "magnitude": 1.0,
                        "tracking_target": "user",
                        "reasoning": "asked to come closer",
                    }
                ]
            )
        if k == 4:  # cycle 4 (t = 8-10 s): the move has ended by then
            return _plan(
                [
                    {
                        "action": "turn",
                        "direction": "left",
                        "magnitude": 90.0,
                        "tracking_target": "poster",
                        "reasoning": "asked to face the poster",
                    }
                ]
            )
        return _plan([], user_intent=1)

    monkeypatch.setenv("PROACT_TEST_KEY", "x")
    sess = synthesize_session(18.0, seed=4)
    with LLMTestServer(responder=responder) as srv:
        backend = OpenAIBackend(model="m", base_url=srv.url, api_key_env="PROACT_TEST_KEY", timeout_s=10.0)
        cognitive = CognitiveSystem(SystemConfig(condition="full", cycle_s=2.0), backend)
        sim = SimG1(mjcf=str(g1_mjcf), meshes=False)
        sink = SimSink(sim)
        rt = DualSystemRuntime(
            load_generator(g1_ckpt, steps=4),
            sess,
            cognitive=cognitive,
            motion_sinks=[sink],
            robot=sink,
            cfg=RuntimeConfig(clock="fast"),
        )
        rep = rt.run()
    assert len(planner_calls) == 9  # cycles at t = 0, 2, ..., 16 s
    assert [st for _, _, st in sink.commands] == ["accepted", "accepted"]
    hist = sim.loco.history
    assert [(h.cmd.action, h.cmd.direction, h.cmd.magnitude) for h in hist] == [
        ("move", "forward", 1.0),
        ("turn", "left", 90.0),
    ]
    assert all(sim.t >= h.end for h in hist)  # both finished inside the session

    # the pelvis as MuJoCo has it (qpos of the floating base), before, between and after
    poses = np.asarray(sim.report().per_frame["pelvis_pose"])
    p0 = poses[0]
    between = poses[int(round(hist[0].end * 30)) - 1]
    d = sim.data
    w, x, y, z = d.qpos[3:7]
    final_yaw = math.degrees(math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))
    assert between[0] - p0[0] == pytest.approx(1.0, abs=0.1) and abs(between[1] - p0[1]) < 0.1
    assert final_yaw - math.degrees(p0[2]) == pytest.approx(90.0, abs=10.0)
    assert d.qpos[0] - p0[0] == pytest.approx(1.0, abs=0.1)  # the turn is in place

    # the check reads the same execution and passes its locomotion figures
    summary = sim.report()
    ex = exercised(summary, rep, sink.commands)
    assert ex["locomotion_commanded"] == 2 and ex["locomotion_executed"] == 2
    assert ex["plans_triggered"] == 2 and ex["plans_taken"] == 2 and ex["plans_dropped"] == 0
    rows = {
        r["id"]: r
        for r in evaluate(
            summary, rep, thresholds_from(None), substeps=sim.cfg.substeps, ex=ex, limb_p95="n/a"
        )
    }
    for fid in (
        "move_error",
        "turn_error",
        "locomotion",
        "locomotion_pos_error",
        "plans_rejected_or_dropped",
    ):
        assert rows[fid]["status"] == "pass", rows[fid]
    assert rows["move_error"]["value"] < 0.1 and rows["turn_error"]["value"] < 10.0
    # nothing exercised gestures or dialogue here: those read "not measured", and fail
    assert rows["gestures"]["status"] == rows["dialogue"]["status"] == "not measured"
    assert not rows["gestures"]["passed"]


def test_non_finite_and_unmeasured_figures_fail(g1_ckpt, tmp_path) -> None:
    from proact.inference import load_generator

    waive = (
        "locomotion_pos_error",
        "locomotion_yaw_error",
        "move_error",
        "turn_error",
        "gestures",
        "dialogue",
        "locomotion",
        "plans_rejected_or_dropped",
    )
    res = run_check(
        load_generator(g1_ckpt, steps=4),
        synthesize_session(2.0, seed=0),
        tmp_path / "c",
        sim_cfg={"meshes": False},
        render=False,
        waive=waive,
    )
    th = thresholds_from(None)
    assert res["passed"] and {r["id"] for r in res["checks"]} == set(FIGURES)
    sim, rt = reports_of(res)  # the typed reports back from results.json
    cj, n = res["robot"]["commanded_joint_check"], res["substeps"]
    assert (
        evaluate(
            sim,
            rt,
            th,
            substeps=n,
            commanded=cj,
            ex=res["exercised"],
            waive=waive,
            limb_p95=res["limb_direction_p95_deg"],
        )
        == res["checks"]
    )
    for bad in (float("nan"), float("inf")):
        runtime = replace(rt, real_time_factor=bad)
        row = next(
            r
            for r in evaluate(sim, runtime, th, substeps=n, ex=res["exercised"], waive=waive)
            if r["id"] == "real_time_factor"
        )
        assert row["status"] == "non-finite" and not row["passed"]
    # a waiver does not excuse a figure that was measured and is over its limit
    robot = replace(sim, vel_violations=3)
    row = next(
        r
        for r in evaluate(robot, rt, th, substeps=n, ex=res["exercised"], waive=("vel_violations",))
        if r["id"] == "vel_violations"
    )
    assert row["status"] == "FAIL" and not row["passed"]
    # a generator that retargets but does not report its limb directions is not measured
    row = next(
        r
        for r in evaluate(sim, rt, th, substeps=n, ex=res["exercised"], limb_p95=None)
        if r["id"] == "limb_direction_p95"
    )
    assert row["status"] == "not measured" and not row["passed"]
    row = next(
        r
        for r in evaluate(
            sim, rt, th, substeps=n, ex=res["exercised"], limb_p95={"left_upper_arm": 31.0, "right_shin": 4.0}
        )
        if r["id"] == "limb_direction_p95"
    )
    assert row["value"] == 31.0 and row["status"] == "FAIL"
    # zero frames: every robot figure reads not measured
    empty = replace(sim, frames=0, tracking_rmse_per_joint={}, min_self_distance=None, locomotion=[])
    rows = evaluate(empty, rt, th, substeps=n, commanded=cj, ex=res["exercised"], limb_p95="n/a")
    assert {r["id"] for r in rows if r["status"] == "not measured"} >= {
        "targets_out_of_range",
        "vel_violations",
        "torque_saturation",
        "min_self_distance",
        "tracking_rmse",
    }


def test_retargeting_generator_reports_limb_directions(tmp_path, g1_mjcf) -> None:
    """A human-format model driven through the retargeter: the check's limb figure is measured
    from the retargeter's per-frame human/robot bone angles, and forgotten on reset."""
    from test_runtime_study import export_tiny_human

    from proact.inference import load_generator
    from proact.robot.limbs import LIMBS
    from proact.runtime.__main__ import RetargetedGenerator

    gen = RetargetedGenerator(load_generator(export_tiny_human(tmp_path / "bb.pt"), steps=2))
    assert gen.limb_direction_p95_deg() is None  # nothing streamed: not measured, not zero
    z = np.zeros((30, 181), np.float32)
    for _ in range(2):
        assert gen.step(z, z).shape == (30, 29)
    seen = gen._limb_errors  # one angle per streamed frame and limb, from Retargeter.last
    p95 = gen.limb_direction_p95_deg()
    assert p95 is not None and set(p95) == set(LIMBS)
    assert all(len(v) == 60 for v in seen.values())
    assert p95 == {k: pytest.approx(float(np.percentile(v, 95))) for k, v in seen.items()}
    gen.reset()
    assert gen.limb_direction_p95_deg() is None
