"""OpenAI-compatible backend and cassettes against a real HTTP server on 127.0.0.1."""

from __future__ import annotations

import asyncio
import time
from pathlib import Path

import pytest

from proact.cognitive.llm import make_backend  # noqa: E402
from proact.cognitive.llm.base import (  # noqa: E402
    LLMCallError,
    LLMRequest,
    canonical_request,
    extract_json,
    image_part,
    request_key,
)
from proact.cognitive.llm.cassette import Cassette  # noqa: E402
from proact.cognitive.llm.openai_backend import OpenAIBackend, parse_retry_after  # noqa: E402
from proact.cognitive.plan import DIMENSIONS, parse_plan, plan_schema  # noqa: E402
from proact.errors import CassetteMiss, ConfigError, DataError  # noqa: E402
from tests.llm_server import LLMTestServer, schema_instance

KEY_ENV = "PROACT_TEST_LLM_KEY"
SECRET = "sk-proact-test-7f3a9c1e2d4b"


@pytest.fixture
def key(monkeypatch):
    monkeypatch.setenv(KEY_ENV, SECRET)
    return SECRET


def plan_request(text: str = "hello there") -> LLMRequest:
    return LLMRequest(
        messages=[{"role": "system", "content": "plan"}, {"role": "user", "content": text}],
        schema=plan_schema(),
        schema_name="behavior_plan",
        purpose="planner",
        validate=parse_plan,
    )


def backend(srv: LLMTestServer, **kw) -> OpenAIBackend:
    args = dict(api_key_env=KEY_ENV, timeout_s=1.0, max_retries=3, backoff_s=0.02, backoff_max_s=0.5)
    args.update(kw)
    return OpenAIBackend("loop-model", base_url=srv.url, **args)


def run(coro):
    return asyncio.run(coro)


def test_ok_call_records_usage_latency_and_sends_key(key):
    with LLMTestServer(latency=0.1) as srv:
        b = backend(srv)
        r = run(b.complete(plan_request("one two three")))
    assert r.attempts == 1 and r.value.motivation_score == 1
    assert r.prompt_tokens == srv.count_prompt_tokens(srv.requests[0]["body"]) == 4  # "plan" + 3 words
    assert r.completion_tokens > 0
    assert 0.1 <= r.latency_s < 1.0
    body = srv.requests[0]["body"]
    assert body["response_format"]["type"] == "json_schema"
    assert body["response_format"]["json_schema"]["name"] == "behavior_plan"
    headers = {k.lower(): v for k, v in srv.requests[0]["headers"].items()}
    assert headers["authorization"] == f"Bearer {key}"


@pytest.mark.parametrize(
    "mode", ["timeout", "429", "500", "malformed_json", "out_of_range", "empty", "disconnect"]
)
def test_each_failure_mode_is_retried(key, mode):
    with LLMTestServer(hang_s=1.5) as srv:
        b = backend(srv, timeout_s=0.4)
        srv.fail_next(mode, retry_after=0.15)
        t0 = time.perf_counter()
        r = run(b.complete(plan_request()))
        elapsed = time.perf_counter() - t0
    assert r.attempts == 2, mode
    assert srv.modes_served[mode] == 1 and srv.modes_served["ok"] == 1
    if mode == "429":
        assert elapsed >= 0.15  # honoured Retry-After, not the 0.02 s backoff
    if mode == "timeout":
        assert 0.4 <= elapsed < 1.5


@pytest.mark.parametrize("mode", ["500", "out_of_range", "empty"])
def test_persistent_failure_raises_typed_error_after_retries(key, mode):
    with LLMTestServer() as srv:
        b = backend(srv, max_retries=2)
        srv.fail_next(mode, n=5)
        with pytest.raises(LLMCallError) as info:
            run(b.complete(plan_request()))
    err = info.value
    assert err.attempts == 3 and len(err.errors) == 3
    assert err.kind == {"500": "http_500", "out_of_range": "schema_invalid", "empty": "empty"}[mode]
    assert len(srv.requests) == 3
    assert SECRET not in str(err)


def test_non_retryable_status_is_not_retried(key):
    with LLMTestServer() as srv:
        b = OpenAIBackend(
            "m", base_url=srv.url.replace("/v1", "/nowhere"), api_key_env=KEY_ENV, max_retries=3
        )
        with pytest.raises(LLMCallError) as info:
            run(b.complete(plan_request()))
    assert info.value.attempts == 1 and info.value.kind == "http_404"


def test_retry_after_parsing():
    assert parse_retry_after("1.5") == 1.5
    assert parse_retry_after(None) is None
    assert parse_retry_after("Wed, 21 Oct 2015 07:28:00 GMT") == 0.0  # a date in the past
    assert parse_retry_after("soon") is None


def test_key_only_from_environment(monkeypatch):
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    with pytest.raises(ConfigError, match="OPENAI_API_KEY"):
        OpenAIBackend("gpt-4.1-mini")  # official endpoint, no key in the environment
    with pytest.raises(ConfigError, match="not allowed in config"):
        make_backend({"kind": "openai", "model": "m", "api_key": "sk-leak"})


def test_extract_json_variants():
    assert extract_json('{"a": 1}') == {"a": 1}
    assert extract_json('Here:\n```json\n{"a": 2}\n```') == {"a": 2}
    assert extract_json('prefix {"a": 3} suffix') == {"a": 3}
    with pytest.raises(Exception, match="empty"):
        extract_json("  ")


def test_canonical_request_hashes_images_and_keys_sampling():
    jpeg = b"\xff\xd8\xff" + b"x" * 50
    r1 = LLMRequest(messages=[{"role": "user", "content": [image_part(jpeg)]}])
    canon = canonical_request(r1, "m", "u")
    assert "base64" not in str(canon) and "image_sha256" in str(canon)
    r2 = LLMRequest(messages=r1.messages, temperature=0.7)
    r3 = LLMRequest(messages=[{"role": "user", "content": [image_part(jpeg + b"y")]}])
    keys = {request_key(r, "m", "u") for r in (r1, r2, r3)}
    assert len(keys) == 3
    assert request_key(r1, "m", "u") != request_key(r1, "m2", "u")


def test_cassette_record_then_replay_without_server(key, tmp_path):
    path = tmp_path / "c.json"
    with LLMTestServer(latency=0.05) as srv:
        srv.fail_next("500", n=10, schema="never")  # queued for another schema: must not fire
        inner = backend(srv)
        cas = Cassette(path, "record", inner=inner)

        async def go():
            a = await cas.complete(plan_request("same"))
            b = await cas.complete(plan_request("same"))  # same request again: its own entry
            srv.fail_next("500", n=10)
            with pytest.raises(LLMCallError):
                await cas.complete(plan_request("fails"))
            return a, b

        a, b = run(go())
        srv.clear_failures()
    assert len(cas.entries) == 3
    # replay with the server gone
    rep = Cassette(path, "strict", model="loop-model", base_url=srv_url(path, inner))

    async def again():
        x = await rep.complete(plan_request("same"))
        y = await rep.complete(plan_request("same"))
        with pytest.raises(LLMCallError) as info:
            await rep.complete(plan_request("fails"))
        return x, y, info.value

    x, y, err = run(again())
    assert (
        x.from_cassette
        and x.parsed == a.parsed
        and x.latency_s == a.latency_s
        and x.prompt_tokens == a.prompt_tokens
    )
    assert y.parsed == b.parsed
    assert err.kind == "http_500" and err.attempts == 4
    # a third identical request, or another repeat index, is a miss in strict mode
    with pytest.raises(CassetteMiss):
        run(rep.complete(plan_request("same")))
    with pytest.raises(CassetteMiss):
        run(
            Cassette(path, "strict", model="loop-model", base_url=inner.base_url, repeat=1).complete(
                plan_request("same")
            )
        )
    with pytest.raises(CassetteMiss):
        Cassette(tmp_path / "missing.json", "strict")
    assert SECRET not in path.read_text()


def srv_url(path: Path, inner: OpenAIBackend) -> str:
    return inner.base_url


def test_cassette_replay_mode_fills_misses_and_revalidates(key, tmp_path):
    path = tmp_path / "c.json"
    with LLMTestServer() as srv:
        cas = Cassette(path, "replay", inner=backend(srv))
        run(cas.complete(plan_request("a")))
        assert len(srv.requests) == 1
        cas2 = Cassette(path, "replay", inner=backend(srv))
        run(cas2.complete(plan_request("a")))
        assert len(srv.requests) == 1 and cas2.hits == 1
    # a stored plan that no longer validates is a typed failure, not a silent pass
    import json

    data = json.loads(path.read_text())
    entry = next(iter(data["entries"].values()))
    entry["parsed"]["scores"] = {d: 9 for d in DIMENSIONS}
    path.write_text(json.dumps(data))
    with pytest.raises(LLMCallError, match="validation"):
        run(Cassette(path, "strict", model="loop-model", base_url=cas.base_url).complete(plan_request("a")))
    path.write_text("{not json")
    with pytest.raises(DataError, match="c.json"):
        Cassette(path, "replay")


def test_secret_scrubbed_even_if_server_echoes_it(key, tmp_path):
    # a misbehaving server that puts the key into its reply must not get it into the cassette
    def echo(body):
        plan = schema_instance(body["response_format"]["json_schema"]["schema"])
        plan["reasoning"] = f"my key is {SECRET}"
        return plan

    with LLMTestServer(responder=echo) as srv:
        cas = Cassette(tmp_path / "c.json", "record", inner=backend(srv, max_retries=0))
        run(cas.complete(plan_request()))
    text = (tmp_path / "c.json").read_text()
    assert SECRET not in text and "[REDACTED]" in text


def test_loopback_bpe_token_count(key):
    pytest.importorskip("bpe_openai")
    import bpe_openai

    enc = bpe_openai.get_encoding("o200k_base")
    text = "Tokenisation of unusual words: antidisestablishmentarianism!"
    with LLMTestServer(tokenizer="o200k_base") as srv:
        r = run(backend(srv).complete(plan_request(text)))
    assert r.prompt_tokens == len(enc.encode("plan")) + len(enc.encode(text))
    assert r.prompt_tokens != len(("plan " + text).split())
    with pytest.raises(ValueError, match="bpe-openai|Unsupported|unknown"):
        LLMTestServer(tokenizer="no_such_encoding")


def test_short_placeholder_key_does_not_mangle_cassette(monkeypatch, tmp_path):
    monkeypatch.setenv(KEY_ENV, "x")  # a local server's placeholder, not a secret
    with LLMTestServer() as srv:
        cas = Cassette(tmp_path / "c.json", "record", inner=backend(srv))
        first = run(cas.complete(plan_request()))
    again = run(
        Cassette(tmp_path / "c.json", "strict", model="loop-model", base_url=cas.base_url).complete(
            plan_request()
        )
    )
    assert again.raw_text == first.raw_text and "[REDACTED]" not in (tmp_path / "c.json").read_text()


def test_a_call_the_guard_cancelled_is_recorded_and_replays_as_the_same_timeout(key, tmp_path):
    """A slow real server, the Cognitive System's guard (asyncio.wait_for) cancelling the call:
    the recording keeps it, and a strict replay fails the same way instead of missing it."""
    path = tmp_path / "c.json"
    with LLMTestServer(latency=1.0) as srv:
        cas = Cassette(path, "record", inner=backend(srv))
        with pytest.raises(TimeoutError):
            run(asyncio.wait_for(cas.complete(plan_request("slow")), 0.2))
    (entry,) = cas.entries.values()
    assert entry["kind"] == "cancelled" and 0.15 < entry["latency_s"] < 1.0
    rep = Cassette(path, "strict", model=cas.model, base_url=cas.base_url)
    with pytest.raises(TimeoutError, match="guard cancelled"):
        run(rep.complete(plan_request("slow")))
