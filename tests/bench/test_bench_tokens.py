"""Token counts say what they count (issue 24): the loopback server's default usage is a
whitespace word count, labelled "words" in results and REPORT.md; with a real BPE tokenizer
the same runs report tokens; a cassette replay keeps the unit of its recording."""

from __future__ import annotations

import json

from proact.bench.__main__ import main
from proact.bench.logs import read_log
from proact.bench.scripted import scripted_responder
from proact.cognitive.llm.loopback import LLMTestServer
from tests.bench.test_bench_official import _write, fixture


def _run(tmp_path, name, tokenizer, unit, *extra):
    out = tmp_path / name
    with LLMTestServer(responder=scripted_responder, tokenizer=tokenizer) as srv:
        assert (
            main(
                [
                    "proactbench",
                    "llm=openai",
                    f"base_url={srv.url}",
                    "model=loopback-test",
                    f"suite={_write(tmp_path, fixture())}",
                    "conditions=full",
                    "repeats=1",
                    f"out={out}",
                    "plots=false",
                    f"token_unit={unit}",
                    *extra,
                ]
            )
            == 0
        )
    return out


def test_words_are_labelled_words_and_bpe_counts_are_tokens(tmp_path):
    words = _run(tmp_path, "words", "words", "words", f"cassette={tmp_path / 'cas'}", "cassette_mode=record")
    res = json.loads((words / "results.json").read_text())["conditions"]["full"]["tokens_per_cycle"]
    assert res["unit"] == "words" and res["mean"] > 0
    assert "Prompt words per cycle (whitespace word counts" in (words / "REPORT.md").read_text()
    bpe = _run(tmp_path, "bpe", "o200k_base", "tokens")
    log = read_log(bpe / "logs" / "full.jsonl")
    assert log.header.token_unit == "tokens"
    # the same prompts (a deterministic stand-in): BPE tokens in one log, whitespace words in the other
    wlog = read_log(words / "logs" / "full.jsonl")
    key = sorted(log.trials)[0]
    t_bpe, t_words = log.trials[key].cycles[0].tokens, wlog.trials[key].cycles[0].tokens
    assert t_bpe.prompt > 0 and t_words.prompt > 0 and t_bpe.prompt != t_words.prompt
    assert "Prompt tokens per cycle (the backend's reported usage)" in (bpe / "REPORT.md").read_text()
    # a strict replay of the words recording says words, from cassette.json
    rep = tmp_path / "replay"
    assert (
        main(
            [
                "proactbench",
                "llm=replay",
                f"cassette={tmp_path / 'cas'}",
                f"suite={_write(tmp_path, fixture())}",
                "conditions=full",
                "repeats=1",
                f"out={rep}",
                "plots=false",
            ]
        )
        == 0
    )
    assert read_log(rep / "logs" / "full.jsonl").header.token_unit == "words"


def test_report_names_the_dialogue_judge(tmp_path):
    run = tmp_path / "run"
    assert (
        main(
            [
                "proactbench",
                f"suite={_write(tmp_path, fixture())}",
                "conditions=heuristic",
                "repeats=1",
                f"out={run}",
                "plots=false",
            ]
        )
        == 0
    )
    assert "dialogue judged by minilm-similarity" in (run / "REPORT.md").read_text()
