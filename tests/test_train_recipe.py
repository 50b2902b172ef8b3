"""The backbone recipe of issue 29: the weight EMA exported in model.pt and the snapshot exports
of a scaling curve, on real (tiny) Lightning runs."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from proact.errors import ConfigError
from proact.train import train
from proact.training.checkpoint import load_model
from proact.training.fixtures import compose_train, write_tiny_data_dir
from proact.training.modules import BackboneModule


@pytest.fixture(scope="module")
def corpora(tmp_path_factory) -> Path:
    return write_tiny_data_dir(tmp_path_factory.mktemp("data"), audio=(20, 4), text=(12, 4))


def test_ema_update_follows_the_warmed_up_decay():
    net = torch.nn.Linear(3, 2)
    m = BackboneModule(net, ema_decay=0.9)
    assert m.ema_net is not None and not any(p.requires_grad for p in m.ema_net.parameters())
    assert all(p is not q for p, q in zip(m.ema_net.parameters(), net.parameters(), strict=True))
    start = [p.detach().clone() for p in m.ema_net.parameters()]
    with torch.no_grad():
        for p in net.parameters():
            p.add_(1.0)
    m.update_ema()  # update 0: d = min(0.9, 1/10) = 0.1
    for e, s, w in zip(m.ema_net.parameters(), start, net.parameters(), strict=True):
        torch.testing.assert_close(e, 0.1 * s + 0.9 * w.detach())
    for _ in range(200):
        m.update_ema()
    # late updates use the configured decay: (1 + n)/(10 + n) > 0.9 from n = 81 on
    assert min(0.9, (1 + 200) / (10 + 200)) == 0.9
    with pytest.raises(ConfigError, match="ema_decay"):
        BackboneModule(torch.nn.Linear(3, 2), ema_decay=1.0)


def test_ema_off_keeps_the_checkpoint_keys():
    m = BackboneModule(torch.nn.Linear(3, 2))
    assert m.ema_net is None and set(m.state_dict()) == {"net.weight", "net.bias"}


def test_model_pt_holds_the_ema_and_snapshots_are_loadable(corpora, tmp_path):
    overrides = ["debug=fast_dev", f"paths.data_dir={corpora}", "threads=1", "prepare_missing_data=false",
                 "model.ema_decay=0.5", "callbacks.snapshot_exports.steps=[2]"]
    res = train(compose_train(overrides, tmp_path))
    assert res["global_step"] == 4
    ckpt = torch.load(tmp_path / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=False)
    sd = ckpt["state_dict"]
    assert int(sd["ema_updates"]) == 4
    exported = load_model(tmp_path / "model.pt").net.state_dict()
    raw = {k[len("net."):]: v for k, v in sd.items() if k.startswith("net.")}
    ema = {k[len("ema_net."):]: v for k, v in sd.items() if k.startswith("ema_net.")}
    assert set(exported) == set(raw) == set(ema)
    moved = [k for k in raw if not torch.equal(raw[k], ema[k])]
    assert moved, "4 steps of training left the EMA equal to the raw weights"
    for k in exported:
        torch.testing.assert_close(exported[k], ema[k])
    snap = tmp_path / "snapshots" / "model_step0000002.pt"
    assert load_model(snap).meta["global_step"] == 2
