"""Local transformers backend on a tiny causal LM built by the test (random weights, own tokenizer)."""

from __future__ import annotations

import asyncio

import pytest

from proact.cognitive.llm.base import LLMCallError, LLMRequest
from proact.cognitive.llm.local import LocalBackend
from proact.cognitive.memory import MemoryBank, memory_schema
from proact.errors import ConfigError


@pytest.fixture(scope="module")
def tiny_lm(tmp_path_factory):
    torch = pytest.importorskip("torch")
    transformers = pytest.importorskip("transformers")
    tokenizers = pytest.importorskip("tokenizers")
    torch.manual_seed(0)
    path = tmp_path_factory.mktemp("tiny_lm")
    tok = tokenizers.Tokenizer(tokenizers.models.WordLevel(unk_token="[UNK]"))
    tok.pre_tokenizer = tokenizers.pre_tokenizers.Whitespace()
    trainer = tokenizers.trainers.WordLevelTrainer(special_tokens=["[UNK]", "[EOS]"])
    tok.train_from_iterator(
        ['the user says hello { } " : , memory bank json object reply schema'] * 4, trainer
    )
    fast = transformers.PreTrainedTokenizerFast(tokenizer_object=tok, unk_token="[UNK]", eos_token="[EOS]")
    fast.save_pretrained(path)
    cfg = transformers.GPT2Config(
        vocab_size=fast.vocab_size,
        n_positions=4096,
        n_embd=32,
        n_layer=1,
        n_head=2,
        eos_token_id=fast.eos_token_id,
        bos_token_id=fast.eos_token_id,
    )
    transformers.GPT2LMHeadModel(cfg).save_pretrained(path)
    return str(path)


def request():
    return LLMRequest(
        messages=[
            {"role": "system", "content": "memory bank"},
            {"role": "user", "content": [{"type": "text", "text": "the user says hello"}]},
        ],
        schema=memory_schema(),
        schema_name="memory_bank",
        max_tokens=8,
        validate=MemoryBank.model_validate,
    )


@pytest.mark.slow  # torch + transformers import: ~30 s on a loaded 2-core machine
def test_local_backend_loads_lazily_generates_and_fails_typed(tiny_lm):
    backend = LocalBackend(tiny_lm, max_retries=1)
    assert backend._lm is None  # nothing loaded at construction
    with pytest.raises(LLMCallError) as info:
        asyncio.run(backend.complete(request()))
    # a random tiny model cannot write the JSON: that is a counted, typed failure after the retry
    assert info.value.attempts == 2 and info.value.kind in ("malformed_json", "empty", "schema_invalid")
    assert backend._lm is not None
    prompt = backend._prompt(request())
    assert "Reply with one JSON object" in prompt and "the user says hello" in prompt


def test_local_backend_needs_a_model():
    with pytest.raises(ConfigError):
        LocalBackend("")
