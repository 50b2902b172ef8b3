"""The evaluation models train through `proact.train` stages and give usable features."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from proact.eval.feature_extractor import build_ae, fgd_features, windows
from proact.eval.metrics import frechet_distance_features
from proact.eval.retrieval import gesture_accuracy, info_nce, r_precision
from proact.training.fixtures import compose_train, write_tiny_corpus


def test_autoencoder_shapes_and_windows() -> None:
    ae = build_ae("tiny", motion_dim=10, window=60)
    x = torch.randn(3, 60, 10)
    assert ae.encode(x).shape == (3, 8) and ae(x).shape == x.shape
    assert windows(np.zeros((2, 150, 10)), 60).shape == (4, 60, 10)  # 2 windows per clip, tail dropped
    f = fgd_features(ae, np.random.default_rng(0).normal(size=(4, 150, 10)).astype(np.float32))
    assert f.shape == (8, 8)


def test_r_precision_perfect_and_random() -> None:
    rng = np.random.default_rng(0)
    e = rng.normal(size=(64, 16))
    e /= np.linalg.norm(e, axis=1, keepdims=True)
    perfect = r_precision(e, e)
    assert perfect["top1"] == 1.0 and perfect["mm_dist"] == pytest.approx(0.0)
    rand = r_precision(e, rng.permutation(e))
    assert rand["top3"] < 0.3
    acc, pred = gesture_accuracy(
        e[:4], ["a", "b", "a", "b"], np.concatenate([e[:4], e[:4]]), ["a", "b", "a", "b"] * 2
    )
    assert acc == 1.0 and pred == ["a", "b", "a", "b"]


def test_info_nce_ignores_paraphrase_negatives() -> None:
    m = torch.eye(4)
    t = torch.eye(4)
    t[1] = t[0]  # two captions of the same gesture
    with_labels = info_nce(m, t, 0.1, labels=["a", "a", "b", "c"])
    without = info_nce(m, t, 0.1)
    assert with_labels < without


@pytest.mark.parametrize("stage,kind", [("fgd_ae", "audio"), ("retrieval", "text")])
def test_eval_stage_trains_and_exports(tmp_path, stage: str, kind: str) -> None:
    from proact.train import train
    from proact.training.checkpoint import load_model

    root = "synthdyad" if kind == "audio" else "synthdyad_text"
    write_tiny_corpus(tmp_path / "data" / root, kind=kind)
    over = [f"stage={stage}", "debug=fast_dev", f"paths.data_dir={tmp_path / 'data'}", "trainer.max_steps=6"]
    if stage == "retrieval":
        over += ["model.net.preset=tiny"]
    res = train(compose_train(over, tmp_path / "run"))
    assert res["stage"] == stage and res["global_step"] == 6
    m = load_model(tmp_path / "run" / "model.pt", expect_stage=stage)
    x = torch.randn(2, 60 if stage == "fgd_ae" else 150, m.net.cfg.motion_dim)
    out = m.net.encode(x) if stage == "fgd_ae" else m.net.encode_motion(x)
    assert torch.isfinite(out).all()


def test_fgd_separates_shifted_distributions() -> None:
    torch.manual_seed(0)
    ae = build_ae("tiny", motion_dim=6, window=60).eval()
    rng = np.random.default_rng(1)
    a = rng.normal(size=(16, 150, 6)).astype(np.float32)
    b = rng.normal(size=(16, 150, 6)).astype(np.float32)
    c = a + 2.0
    same = frechet_distance_features(fgd_features(ae, a), fgd_features(ae, b))
    shifted = frechet_distance_features(fgd_features(ae, a), fgd_features(ae, c))
    assert shifted > 5 * same


def test_recaption_caches_and_bertscore_ranks(tmp_path, monkeypatch) -> None:
    import asyncio

    from proact.cognitive.llm.openai_backend import OpenAIBackend
    from proact.eval.recaption import Recaptioner, bertscore_f1
    from tests.llm_server import LLMTestServer

    monkeypatch.setenv("PROACT_TEST_KEY", "x")

    def responder(body):
        n = sum(1 for p in body["messages"][0]["content"] if p.get("type") == "image_url")
        return {"caption": "The person waves the right hand." if n == 2 else "The person nods the head."}

    frames = [[b"\xff\xd8one", b"\xff\xd8two"], [b"\xff\xd8three"]]
    with LLMTestServer(responder=responder) as srv:
        backend = OpenAIBackend(model="vlm", base_url=srv.url, api_key_env="PROACT_TEST_KEY")
        rc = Recaptioner(backend, tmp_path / "caps.jsonl")
        caps = asyncio.run(rc.caption_all(frames))
        assert caps == ["The person waves the right hand.", "The person nods the head."]
        again = Recaptioner(backend, tmp_path / "caps.jsonl")  # a rerun reads the cache
        assert asyncio.run(again.caption_all(frames)) == caps and len(srv.requests) == 2
    f1 = bertscore_f1(caps, ["The person waves a hand.", "The person waves a hand."])
    assert f1[0] > f1[1]
