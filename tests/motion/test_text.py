"""Text encoders: the real packaged MiniLM, and a real (tiny, randomly initialised) CLIP text model."""

from __future__ import annotations

import json

import pytest
import torch

from proact.errors import ConfigError
from proact.motion.text import build_text_encoder

pytestmark = pytest.mark.usefixtures("one_torch_thread")

transformers = pytest.importorskip("transformers")


@pytest.fixture(scope="module")
def minilm():
    return build_text_encoder("minilm")


def test_minilm_shapes_mask_and_semantics(minilm):
    texts = ["The person waves the right hand.", "wave", "The individual nods slowly twice."]
    feats, mask = minilm.encode(texts)
    assert (
        minilm.dim == 384 and feats.shape[0] == 3 and feats.shape[2] == 384 and feats.dtype == torch.float32
    )
    assert mask.dtype == torch.bool and mask.shape == feats.shape[:2]
    assert mask[1].sum() < mask[0].sum()  # "wave" is shorter: padded
    assert torch.all(feats[1][~mask[1]] == 0)

    # mean-pooled features: paraphrases are closer than unrelated sentences
    def pooled(ts):
        f, m = minilm.encode(ts)
        v = (f * m[..., None]).sum(1) / m.sum(1, keepdim=True)
        return torch.nn.functional.normalize(v, dim=-1)

    a, b, c = pooled(
        [
            "The person waves hello with the right hand.",
            "Someone greets by waving a hand.",
            "The individual crosses both arms over the chest.",
        ]
    )
    assert (a @ b) > (a @ c)


def test_minilm_cache_and_batch_consistency(minilm):
    minilm.clear_cache()
    calls = minilm.calls
    f1, m1 = minilm.encode(["point to the left", "shrug"])
    f2, m2 = minilm.encode(["shrug", "point to the left", "shrug"])
    assert minilm.calls == calls + 1  # second call served from the cache
    n = int(m1[1].sum())
    torch.testing.assert_close(f2[0, :n], f1[1, :n])
    torch.testing.assert_close(f2[0], f2[2])
    # cached features equal a fresh single-string encoding (padding does not leak in)
    fresh = build_text_encoder("minilm", cache=False)
    f3, m3 = fresh.encode(["shrug"])
    torch.testing.assert_close(f3[0, : int(m3[0].sum())], f1[1, :n], rtol=1e-4, atol=1e-5)


def test_bad_inputs(minilm, tmp_path):
    with pytest.raises(ConfigError, match="list of strings"):
        minilm.encode("wave")
    with pytest.raises(ConfigError, match="item 1"):
        minilm.encode(["wave", 3])
    with pytest.raises(ConfigError, match="unknown text encoder"):
        build_text_encoder("bert-large")
    with pytest.raises(ConfigError, match="does not exist"):
        build_text_encoder("clip", path=str(tmp_path / "nope"))
    f, m = minilm.encode([])
    assert f.shape == (0, 0, 384)


def _bytes_to_unicode():
    bs = (
        list(range(ord("!"), ord("~") + 1))
        + list(range(ord("¡"), ord("¬") + 1))
        + list(range(ord("®"), ord("ÿ") + 1))
    )
    cs = bs[:]
    n = 0
    for b in range(256):
        if b not in bs:
            bs.append(b)
            cs.append(256 + n)
            n += 1
    return [chr(c) for c in cs]


def test_clip_from_local_folder(tmp_path):
    # a real CLIPTextModel + CLIP BPE tokenizer with a byte-level vocabulary, written here
    chars = _bytes_to_unicode()
    vocab = {c: i for i, c in enumerate(chars)}
    vocab.update({c + "</w>": len(chars) + i for i, c in enumerate(chars)})
    vocab["<|startoftext|>"] = len(vocab)
    vocab["<|endoftext|>"] = len(vocab)
    (tmp_path / "vocab.json").write_text(json.dumps(vocab))
    (tmp_path / "merges.txt").write_text("#version: 0.2\n")
    tok = transformers.CLIPTokenizer(str(tmp_path / "vocab.json"), str(tmp_path / "merges.txt"))
    tok.save_pretrained(tmp_path)
    cfg = transformers.CLIPTextConfig(
        vocab_size=len(vocab),
        hidden_size=32,
        intermediate_size=64,
        num_hidden_layers=2,
        num_attention_heads=4,
        max_position_embeddings=77,
        bos_token_id=vocab["<|startoftext|>"],
        eos_token_id=vocab["<|endoftext|>"],
    )
    torch.manual_seed(0)
    transformers.CLIPTextModel(cfg).save_pretrained(tmp_path)
    enc = build_text_encoder("clip", path=str(tmp_path))
    feats, mask = enc.encode(["wave", "a longer sentence"])
    assert enc.dim == 32 and feats.shape[0] == 2 and feats.shape[2] == 32
    assert mask[0].sum() < mask[1].sum()
    assert all(not p.requires_grad for p in enc.model.parameters())


def test_text_probe_separates_clear_captions_and_fails_on_scrambled_labels(minilm):
    from proact.eval.retrieval import text_probe_accuracy

    train = [
        "Wave hello to a friend.",
        "Greet someone with a wave.",
        "Nod your head to agree.",
        "Say yes by nodding.",
        "Clap your hands in applause.",
        "Applaud with both hands.",
    ]
    labels = ["wave", "wave", "nod", "nod", "clap", "clap"]
    test = ["A friendly wave of greeting.", "Agree with a nod.", "Give a round of clapping."]
    truth = ["wave", "nod", "clap"]
    r = text_probe_accuracy(minilm, train, labels, test, truth)
    assert r["accuracy"] == 1.0 and r["predicted_labels"] == truth and r["classes"] == 3
    again = text_probe_accuracy(minilm, train, labels, test, truth)
    assert again["predicted_labels"] == r["predicted_labels"]  # full-batch L-BFGS from zero: deterministic
    scrambled = text_probe_accuracy(
        minilm, train, ["nod", "nod", "clap", "clap", "wave", "wave"], test, truth
    )
    assert scrambled["accuracy"] == 0.0


def test_text_ceiling_script_holds_out_exactly_one_wording(minilm):
    """experiments/table2_motion/text_ceiling.py: the benchmark split tests on wording 2 only
    and never trains on it; per-kind accuracies and misreads agree with the overall figure."""
    import importlib.util
    from pathlib import Path

    from proact.data.synthdyad import CAPTION_KINDS, HELD_OUT_PARAPHRASE

    path = Path(__file__).resolve().parents[2] / "experiments" / "table2_motion" / "text_ceiling.py"
    spec = importlib.util.spec_from_file_location("text_ceiling", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    rows = [r for r in mod.wordings() if r[1] in ("wave", "nod", "clap")]
    assert {r[3] for r in rows} == set(range(6))
    res = mod.probe(minilm, rows, {0, 1, 3, 4, 5}, HELD_OUT_PARAPHRASE)
    held = [r for r in rows if r[3] == HELD_OUT_PARAPHRASE]
    assert res["n_test_captions"] == len(held) and res["n_train_captions"] == len(rows) - len(held)
    assert set(res["per_kind"]) == set(CAPTION_KINDS)
    assert len(res["misread"]) == round((1 - res["accuracy"]) * len(held))
    assert all(m["read_as"] != m["gesture"] for m in res["misread"])
