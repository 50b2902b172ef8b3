"""CognitiveSystem against the real loopback server: concurrency, windows, conditions,
failure cycles, bounded context, record/replay and secret hygiene."""

from __future__ import annotations

import asyncio
import json
import logging
import statistics

import pytest

from proact.cognitive.llm.cassette import Cassette  # noqa: E402
from proact.cognitive.llm.loopback import growing_memory_responder  # noqa: E402
from proact.cognitive.llm.openai_backend import OpenAIBackend  # noqa: E402
from proact.cognitive.observations import Frame, TranscriptTurn  # noqa: E402
from proact.cognitive.plan import DIMENSIONS  # noqa: E402
from proact.cognitive.synthetic import long_session  # noqa: E402
from proact.cognitive.system import CognitiveSystem, SystemConfig  # noqa: E402
from proact.errors import CassetteMiss, ConfigError  # noqa: E402
from tests.llm_server import LLMTestServer, schema_instance

KEY_ENV = "PROACT_TEST_LLM_KEY"
SECRET = "sk-proact-sys-0a9b8c7d6e5f"


@pytest.fixture(autouse=True)
def key(monkeypatch):
    monkeypatch.setenv(KEY_ENV, SECRET)


def backend(srv, **kw):
    args = dict(api_key_env=KEY_ENV, timeout_s=2.0, max_retries=2, backoff_s=0.02, backoff_max_s=0.2)
    args.update(kw)
    return OpenAIBackend("loop-model", base_url=srv.url, **args)


def collect(system, turns, frames, duration, **kw):
    async def go():
        return [r async for r in system.run_timeline(turns, frames, duration, **kw)]

    return asyncio.run(go())


def waving_responder(body):
    """Memory: minimal; plan: social_protocol 5 with a wave and a greeting every cycle."""
    schema = body["response_format"]["json_schema"]["schema"]
    out = schema_instance(schema)
    if LLMTestServer.schema_name(body) == "behavior_plan":
        out["scores"] = {d: 1 for d in DIMENSIONS} | {"social_protocol": 5}
        out.update(
            motion_intent="Raise right hand and wave to greet",
            dialogue_prefill="Hello, welcome in!",
            triggered=["social_protocol"],
            reasoning="History check: none. A visitor arrived.",
        )
    return out


TURNS = [
    TranscriptTurn(t=float(t), speaker=s, text=x)
    for t, s, x in [
        (0.5, "user", "Hi, is this the robotics lab?"),
        (2.0, "agent", "Yes it is."),
        (3.5, "user", "Great, I'm here for the tour."),
        (5.5, "user", "Where should I put my bag?"),
    ]
]
FRAMES = [
    Frame(t=float(i) * 0.5, caption="a visitor with a backpack stands in the doorway") for i in range(20)
]


def test_encoder_and_planner_run_concurrently():
    with LLMTestServer(latency={"memory_bank": 0.3, "behavior_plan": 0.5}) as srv:
        system = CognitiveSystem(SystemConfig(condition="full"), backend(srv))
        # session time advances by each cycle's measured duration: 3 s holds >= 3 cycles even
        # when a loaded machine makes the first ones slow (1.6 s once held only 2)
        recs = collect(system, TURNS, FRAMES, duration=3.0)
    assert len(recs) >= 3
    walls = [r.wall_s for r in recs]
    # sequential calls can never take < 0.8 s (the server sleeps 0.3 + 0.5); concurrent ones
    # take ~max(0.3, 0.5). Judged on the median and the fastest cycle, not on every cycle: a
    # loaded CI machine once stretched one cycle to 1.13 s
    assert statistics.median(walls) < 0.75 and min(walls) < 0.7, walls
    # cycle wall <= 1.1 x the slower call (median: a loaded 2-core machine has spikes)
    assert statistics.median(r.wall_s / r.latency_s["cycle"] for r in recs) <= 1.1
    for r in recs:
        assert r.latency_s["planner"] >= 0.5 and r.latency_s["encoder"] >= 0.3
        assert r.latency_s["cycle"] == max(r.latency_s["planner"], r.latency_s["encoder"])
        assert r.t_end == pytest.approx(r.t_start + r.latency_s["cycle"])
    # the next cycle starts when the previous one ends (virtual clock = measured latency)
    assert all(b.t_start == a.t_end for a, b in zip(recs, recs[1:], strict=False))


def test_asymmetric_windows_and_frame_sampling():
    turns = [TranscriptTurn(t=float(t), speaker="user", text=f"turn {t}") for t in range(0, 40)]
    frames = [Frame(t=float(t), caption="a person at the desk") for t in range(0, 40)]
    with LLMTestServer() as srv:
        system = CognitiveSystem(SystemConfig(condition="full", cycle_s=4.0), backend(srv))
        recs = collect(system, turns, frames, duration=36.0)
    r = recs[7]  # t_start = 28: previous cycle at 24, five intervals back at 8
    assert r.t_start == 28.0
    assert r.inputs["planner_turns"] == 4  # t in (24, 28]
    assert r.inputs["encoder_turns"] == 20  # t in (8, 28]
    assert r.inputs["encoder_frames"] == [25.0, 27.0, 28.0]  # 3 evenly spaced of 25..28
    assert r.inputs["planner_frame"] == 28.0
    enc_body = next(q["body"] for q in srv.requests if "Previous memory bank" in json.dumps(q["body"]))
    assert enc_body["response_format"]["json_schema"]["name"] == "memory_bank"


def test_policy_applied_and_once_ever_across_cycles():
    with LLMTestServer(responder=waving_responder) as srv:
        system = CognitiveSystem(SystemConfig(condition="full", cycle_s=2.0), backend(srv))
        recs = collect(system, TURNS, FRAMES, duration=6.0)
    first, second = recs[0], recs[1]
    assert first.triggered and first.plan.motion_intent.startswith("Raise right hand")
    assert first.plan.dialogue_prefill == "Hello, welcome in!"
    # the model repeats itself; the code does not
    assert second.raw_plan.motion_intent == first.raw_plan.motion_intent
    assert second.plan.motion_intent == "" and second.plan.dialogue_prefill == ""
    assert not second.triggered
    assert {r["rule"] for r in second.rules} == {"once_ever"}


def test_conditions_call_what_they_should():
    with LLMTestServer() as srv:
        names = {}
        for cond in ("full", "no_motivation", "direct_llm", "no_encoder", "direct_llm_rubric"):
            srv.requests.clear()
            system = CognitiveSystem(SystemConfig(condition=cond, cycle_s=2.0), backend(srv))
            recs = collect(system, TURNS, FRAMES, duration=4.0)
            assert len(recs) == 2 and all(r.failure is None for r in recs)
            names[cond] = sorted({srv.schema_name(q["body"]) for q in srv.requests})
            calls_per_cycle = len(srv.requests) / len(recs)
            if cond == "direct_llm":  # unstructured: no rubric in the prompt, no policy rules applied
                system_prompt = srv.requests[0]["body"]["messages"][0]["content"]
                assert "motivation score" not in system_prompt and "Step 1" not in system_prompt
                assert all(r.rules == [] and r.plan == r.raw_plan for r in recs)
            assert calls_per_cycle == (2 if cond in ("full", "no_motivation") else 1), cond
            if cond == "no_motivation":
                assert all(r.plan.scores is None and r.max_score is None for r in recs)
    assert names == {
        "full": ["behavior_plan", "memory_bank"],
        "no_motivation": ["behavior_plan_no_scores", "memory_bank"],
        "direct_llm": ["behavior_plan_no_scores"],  # issue 14: the unstructured baseline has no scores
        "no_encoder": ["behavior_plan"],
        "direct_llm_rubric": ["behavior_plan"],
    }
    # behavioral-only needs no model and never acts
    bo = CognitiveSystem(SystemConfig(condition="behavioral_only"))
    recs = collect(bo, TURNS, FRAMES, duration=20.0)
    assert len(recs) == 5 and not any(r.triggered for r in recs) and all(r.tokens == {} for r in recs)
    with pytest.raises(ConfigError, match="needs an LLM backend"):
        CognitiveSystem(SystemConfig(condition="full"))
    with pytest.raises(ConfigError, match="unknown cognitive condition"):
        SystemConfig(condition="magic")


@pytest.mark.parametrize("mode", ["timeout", "429", "500", "malformed_json", "out_of_range", "empty"])
def test_failures_become_counted_failure_cycles(mode):
    with LLMTestServer(responder=waving_responder, hang_s=1.0) as srv:
        system = CognitiveSystem(
            SystemConfig(condition="full", cycle_s=2.0),
            backend(srv, timeout_s=0.3, max_retries=1, backoff_max_s=0.05),
        )
        srv.fail_next(mode, n=2, schema="behavior_plan", retry_after=0.05)  # both attempts of cycle 0
        recs = collect(system, TURNS, FRAMES, duration=6.0)
    fail, ok = recs[0], recs[1]
    assert fail.failure is not None and fail.failure.startswith("planner:")
    assert not fail.triggered and fail.raw_plan is None and fail.attempts["planner"] == 2
    assert fail.memory["user_profile"] == "ok."  # the encoder still updated memory
    assert ok.failure is None and ok.triggered  # the system goes on
    assert sum(r.failure is not None for r in recs) == 1


def test_encoder_failure_keeps_previous_memory():
    with LLMTestServer() as srv:
        system = CognitiveSystem(SystemConfig(condition="full", cycle_s=2.0), backend(srv, max_retries=0))
        srv.fail_next("500", n=1, schema="memory_bank")
        recs = collect(system, TURNS, FRAMES, duration=4.0)
    assert recs[0].failure.startswith("encoder:") and recs[0].failure_kind == "http_500"
    assert recs[0].memory == {k: "" for k in recs[0].memory}
    assert recs[1].failure is None and recs[1].memory["user_profile"] == "ok."


def test_call_guard_never_hangs():
    with LLMTestServer(hang_s=3.0) as srv:
        system = CognitiveSystem(
            SystemConfig(condition="full", call_timeout_s=0.5), backend(srv, timeout_s=10.0, max_retries=0)
        )
        srv.fail_next("timeout", n=2)
        rec = asyncio.run(system.cycle(0.0, TURNS, FRAMES))
    assert rec.failure is not None and "guard_timeout" in rec.failure_kind
    assert rec.wall_s < 1.5


def _bounded_run(condition: str, minutes: float = 60.0, cycle_s: float = 60.0):
    turns, frames = long_session(minutes, turn_every_s=6.0, words_per_turn=12)
    with LLMTestServer(responder=growing_memory_responder) as srv:
        system = CognitiveSystem(SystemConfig(condition=condition, cycle_s=cycle_s), backend(srv))
        return collect(system, turns, frames, duration=minutes * 60.0)


def _at(recs, minute: float):
    return min(recs, key=lambda r: abs(r.t_start - minute * 60.0))


def test_bounded_context_full_stays_flat_no_encoder_grows():
    full = _bounded_run("full")
    flat5, flat60 = _at(full, 5).prompt_tokens, _at(full, 60).prompt_tokens
    assert flat5 > 0
    assert abs(flat60 - flat5) / flat5 <= 0.05, (flat5, flat60)
    # the memory really was pushed to its bound (the responder grows it every cycle)
    assert max(len(v) for v in full[-1].memory.values()) > 300
    grow = _bounded_run("no_encoder")
    g5, g60 = _at(grow, 5).prompt_tokens, _at(grow, 60).prompt_tokens
    assert g60 > 3 * g5, (g5, g60)


def test_record_then_replay_identical_without_server(tmp_path, caplog):
    caplog.set_level(logging.DEBUG)
    path = tmp_path / "cassette.json"
    cfg = SystemConfig(condition="full", cycle_s=None)
    with LLMTestServer(
        responder=waving_responder, latency={"memory_bank": 0.05, "behavior_plan": 0.08}
    ) as srv:
        inner = backend(srv, max_retries=1)
        srv.fail_next("500", n=2, schema="behavior_plan")  # a recorded system-failure cycle
        recorded = collect(
            CognitiveSystem(cfg, Cassette(path, "record", inner=inner)), TURNS, FRAMES, duration=0.8
        )
    assert recorded[0].failure is not None and any(r.triggered for r in recorded)
    replay = Cassette(path, "strict", model="loop-model", base_url=inner.base_url)
    replayed = collect(CognitiveSystem(cfg, replay), TURNS, FRAMES, duration=0.8)
    assert [r.comparable() for r in replayed] == [r.comparable() for r in recorded]
    # a different condition asks different questions: strict replay refuses instead of guessing
    with pytest.raises(CassetteMiss):
        collect(
            CognitiveSystem(
                SystemConfig(condition="no_encoder"),
                Cassette(path, "strict", model="loop-model", base_url=inner.base_url),
            ),
            TURNS,
            FRAMES,
            0.8,
        )
    # the key is nowhere: not in the cassette, the records, or the logs
    (tmp_path / "records.json").write_text(json.dumps([r.to_dict() for r in recorded + replayed]))
    for f in tmp_path.rglob("*"):
        if f.is_file():
            assert SECRET not in f.read_text(errors="replace"), f
    assert SECRET not in caplog.text


def test_wall_clock_mode_keeps_cadence_and_sees_turns_as_they_pass():
    import time

    turns = [
        TranscriptTurn(t=0.0, speaker="user", text="hello"),
        TranscriptTurn(t=0.5, speaker="user", text="later"),
    ]
    system = CognitiveSystem(SystemConfig(condition="heuristic", default_cycle_s=0.25))
    t0 = time.monotonic()
    recs = collect(system, turns, FRAMES, duration=0.9, clock="wall")
    elapsed = time.monotonic() - t0
    assert 3 <= len(recs) <= 4 and 0.75 <= elapsed < 1.5
    starts = [r.t_start for r in recs]
    assert all(0.2 <= b - a < 0.5 for a, b in zip(starts, starts[1:], strict=False))
    seen = [r.inputs["all_turns"] for r in recs]
    assert seen[0] == 1 and seen[-1] == 2  # the t=0.5 turn appears only once its time has passed


def test_make_backend_strict_cassette_needs_no_server(tmp_path):
    from proact.cognitive.llm import make_backend

    with LLMTestServer(responder=waving_responder) as srv:
        rec = make_backend(
            {
                "kind": "openai",
                "model": "loop-model",
                "base_url": srv.url,
                "api_key_env": KEY_ENV,
                "cassette": {"path": str(tmp_path / "c.json"), "mode": "record"},
            }
        )
        a = collect(CognitiveSystem(SystemConfig(cycle_s=2.0), rec), TURNS, FRAMES, duration=4.0)
        url = srv.url
    rep = make_backend(
        {
            "kind": "openai",
            "model": "loop-model",
            "base_url": url,
            "cassette": {"path": str(tmp_path / "c.json"), "mode": "strict"},
        }
    )
    assert rep.inner is None
    b = collect(CognitiveSystem(SystemConfig(cycle_s=2.0), rep), TURNS, FRAMES, duration=4.0)
    assert [r.comparable() for r in a] == [r.comparable() for r in b] and a[0].triggered


def test_jpeg_frames_are_sent_as_data_urls():
    import io

    from PIL import Image

    def jpeg(shade: int) -> bytes:
        buf = io.BytesIO()
        Image.new("RGB", (16, 16), (shade, shade, shade)).save(buf, format="JPEG")
        return buf.getvalue()

    frames = [Frame(t=float(t), jpeg=jpeg(10 * t)) for t in range(6)]
    with LLMTestServer() as srv:
        system = CognitiveSystem(SystemConfig(condition="full", cycle_s=5.0), backend(srv))
        rec = asyncio.run(system.cycle(5.0, TURNS, frames))
    assert rec.failure is None and rec.inputs["encoder_frames"] == [0.0, 2.0, 5.0]
    by_schema = {srv.schema_name(q["body"]): q["body"] for q in srv.requests}

    def images(body):
        parts = body["messages"][1]["content"]
        return [p["image_url"]["url"] for p in parts if p["type"] == "image_url"]

    enc, plan = images(by_schema["memory_bank"]), images(by_schema["behavior_plan"])
    assert len(enc) == 3 and len(plan) == 1
    assert all(u.startswith("data:image/jpeg;base64,") for u in enc + plan)
    assert plan[0] == enc[-1]  # the planner sees the latest frame
    assert rec.tokens["encoder"]["prompt"] >= 3 * srv.image_tokens


def test_time_must_not_go_back():
    system = CognitiveSystem(SystemConfig(condition="behavioral_only"))
    asyncio.run(system.cycle(10.0, TURNS, FRAMES))
    with pytest.raises(ConfigError, match="before the previous one"):
        asyncio.run(system.cycle(5.0, TURNS, FRAMES))
    system.reset()
    assert asyncio.run(system.cycle(5.0, TURNS, FRAMES)).k == 0
