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
    # the backbone is normalised over the union of both corpora (configs/data/synthdyad.yaml)
    from proact.data.datamodule import stats_of

    union = stats_of([data / "synthdyad", data / "synthdyad_text"])
    assert np.allclose(bb["motion_std"].numpy(), union["motion_std"], rtol=1e-5)
    assert not np.allclose(union["motion_std"], load_stats(data / "synthdyad")["motion_std"])
    train(
        compose_train(
            base + ["stage=controlnet", f"backbone_ckpt={tmp_path / 'bb' / 'model.pt'}"], tmp_path / "cn"
        )
    )
    cn = read_export(tmp_path / "cn" / "model.pt")["stats"]
    for k in ("motion_mean", "motion_std", "audio_mean", "audio_std"):
        assert torch.equal(cn[k], bb[k]), k
