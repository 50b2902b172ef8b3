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
    acc, pred = gesture_accuracy(e[:4], ["a", "b", "a", "b"], np.concatenate([e[:4], e[:4]]), ["a", "b", "a", "b"] * 2)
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
