"""A ControlNet (and the joint baseline) normalise text-motion data in the backbone's units."""

from __future__ import annotations

import numpy as np
import torch

from proact.training.fixtures import compose_train, write_tiny_corpus


def test_controlnet_uses_and_exports_the_backbone_stats(tmp_path) -> None:
    from proact.data.clips import load_stats
    from proact.train import train
    from proact.training.checkpoint import read_export

    data = tmp_path / "data"
    write_tiny_corpus(data / "synthdyad", kind="audio", seed=0)
    write_tiny_corpus(data / "synthdyad_text", kind="text", seed=5)
    own = load_stats(data / "synthdyad_text")
    base = ["debug=fast_dev", f"paths.data_dir={data}", "trainer.max_steps=2"]
    train(compose_train(base, tmp_path / "bb"))
    bb = read_export(tmp_path / "bb" / "model.pt")["stats"]
    assert not np.allclose(bb["motion_mean"].numpy(), own["motion_mean"])  # the corpora differ
    train(compose_train(base + ["stage=controlnet", f"backbone_ckpt={tmp_path / 'bb' / 'model.pt'}"], tmp_path / "cn"))
    cn = read_export(tmp_path / "cn" / "model.pt")["stats"]
    for k in ("motion_mean", "motion_std", "audio_mean", "audio_std"):
        assert torch.equal(cn[k], bb[k]), k
