"""The optional LLM dialogue judge (issue 24): ``rescore judge=llm-judge`` through the real
loopback server and openai SDK, recorded into a cassette and replayed offline. The "model" is
:func:`proact.bench.scripted.scripted_judge`, a word-overlap stand-in: this tests the path and
the labelling, not a judgement."""

from __future__ import annotations

import json

from proact.bench.__main__ import main
from proact.bench.cases import load_suite
from proact.bench.scripted import scripted_judge
from proact.cognitive.llm.loopback import LLMTestServer
from tests.bench.test_bench_official import _write, fixture
from tests.bench.test_bench_planted import Planted, _move

SAID = {
    "SES-01": ("welcome with open arms", "Hello there, welcome back to the lab!", ("move", "forward")),
    "SES-02": ("palms up", "Sure, sounds good to me.", None),
}


def test_llm_judge_records_and_replays_and_says_what_it_is(tmp_path):
    src = _write(tmp_path, fixture())
    cases = load_suite(src)

    def plan_for(cid, n):
        g, d, loco = SAID[cid]
        return f"{g} ({n})", f"{d} ({n})", _move(*loco, n) if loco else []

    run = tmp_path / "run"
    with LLMTestServer(responder=Planted(cases, plan_for)) as srv:
        assert (
            main(
                [
                    "proactbench",
                    "llm=openai",
                    f"base_url={srv.url}",
                    "model=loopback-test",
                    f"suite={src}",
                    "conditions=full",
                    "repeats=1",
                    f"out={run}",
                    "plots=false",
                    "token_unit=words",
                ]
            )
            == 0
        )
    cas = tmp_path / "judge_cassette"
    with LLMTestServer(responder=scripted_judge) as srv:
        assert (
            main(
                [
                    "rescore",
                    f"logs={run}",
                    f"out={tmp_path / 'rec'}",
                    "judge=llm-judge",
                    "llm=openai",
                    f"base_url={srv.url}",
                    "model=judge-stand-in",
                    f"cassette={cas}",
                    "cassette_mode=record",
                ]
            )
            == 0
        )
        asked = [r for r in srv.requests if LLMTestServer.schema_name(r["body"]) == "dialogue_rating"]
    rec = json.loads((tmp_path / "rec" / "results.json").read_text())["conditions"]["full"]
    pairs = [a["body"]["messages"][-1]["content"] for a in asked]
    assert rec["dialogue_judge"] == "llm-judge" and len(pairs) >= 2 and len(set(pairs)) == len(pairs)
    notes = {t["case"]: t["behaviour_notes"]["dialogue"] for t in rec["trials"] if t["outcome"] == "TP"}
    assert notes["SES-01"]["judge"] == "llm-judge" and notes["SES-01"]["rating"] == 5
    assert notes["SES-02"]["rating"] == 1  # a generic line against "I am here with you."
    assert rec["behaviour_checks"]["dialogue"] == {"passed": 1, "of": 2}
    # the rubric prompt is proact's own, sent as the system message
    assert "1 = unrelated to the reference" in asked[0]["body"]["messages"][0]["content"]
    # offline, strict: the same verdicts without a server
    assert (
        main(
            [
                "rescore",
                f"logs={run}",
                f"out={tmp_path / 'rep'}",
                "judge=llm-judge",
                "llm=replay",
                f"cassette={cas}",
            ]
        )
        == 0
    )
    rep = json.loads((tmp_path / "rep" / "results.json").read_text())["conditions"]["full"]
    assert rep["trials"] == rec["trials"]
    # the default judge on the same logs is labelled as what it is
    assert main(["rescore", f"logs={run}", f"out={tmp_path / 'mini'}"]) == 0
    mini = json.loads((tmp_path / "mini" / "results.json").read_text())["conditions"]["full"]
    assert mini["dialogue_judge"] == "minilm-similarity"
