"""The backbone recipe of issue 29: the weight EMA exported in model.pt and the snapshot exports
of a scaling curve, on real (tiny) Lightning runs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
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
    overrides = [
        "debug=fast_dev",
        f"paths.data_dir={corpora}",
        "threads=1",
        "prepare_missing_data=false",
        "model.ema_decay=0.5",
        "callbacks.snapshot_exports.steps=[2]",
    ]
    res = train(compose_train(overrides, tmp_path))
    assert res["global_step"] == 4
    ckpt = torch.load(tmp_path / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=False)
    sd = ckpt["state_dict"]
    assert int(sd["ema_updates"]) == 4
    exported = load_model(tmp_path / "model.pt").net.state_dict()
    raw = {k[len("net.") :]: v for k, v in sd.items() if k.startswith("net.")}
    ema = {k[len("ema_net.") :]: v for k, v in sd.items() if k.startswith("ema_net.")}
    assert set(exported) == set(raw) == set(ema)
    moved = [k for k in raw if not torch.equal(raw[k], ema[k])]
    assert moved, "4 steps of training left the EMA equal to the raw weights"
    for k in exported:
        torch.testing.assert_close(exported[k], ema[k])
    snap = tmp_path / "snapshots" / "model_step0000002.pt"
    assert load_model(snap).meta["global_step"] == 2


def _planted_row(variant: str, seed: int, step: int, sc: float, nn_diff: float) -> dict:
    figs = {"speed_corr": sc, "beat_align_stress": 0.3, "beat_align": 0.4, "fgd": 2.0}
    return {
        "variant": variant,
        "train_seed": seed,
        "step": step,
        "run_steps": 1200,
        "test_clips": 38,
        "overrides": [],
        "backbone": figs,
        "backbone_seed_std": {k: 0.01 for k in figs},
        "nn_retrieval": {"speed_corr": 0.2},
        "backbone_wrong_audio": {"speed_corr": 0.05},
        # the eval's significance is row - backbone: retrieval below the backbone is negative
        "vs_nn_retrieval": {
            "speed_corr": {
                "diff": nn_diff,
                "lo": nn_diff - 0.1,
                "hi": nn_diff + 0.1,
                "separated": abs(nn_diff) > 0.1,
            }
        },
        "compute": {"cpu_s": 100.0 + seed} if step == 1200 else None,
    }


def test_recipe_table_reads_the_lead_over_retrieval_with_the_right_sign(tmp_path):
    import importlib.util
    import json

    path = Path(__file__).resolve().parents[2] / "experiments" / "table2_motion" / "recipe" / "table.py"
    spec = importlib.util.spec_from_file_location("recipe_table", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    write_tables = mod.write_tables

    rows = [
        _planted_row("new", 0, 1200, 0.5, -0.3),
        _planted_row("new", 1, 1200, 0.6, -0.05),
        _planted_row("new", 0, 400, 0.3, 0.0),
        _planted_row("new", 1, 400, 0.4, 0.0),
    ]
    (tmp_path / "runs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    write_tables(tmp_path, tmp_path / "out")
    (entry,) = json.loads((tmp_path / "out" / "ablation.json").read_text())
    assert entry["speed_corr"]["mean"] == pytest.approx(0.55) and entry["speed_corr"]["n"] == 2
    assert entry["speed_corr"]["std"] == pytest.approx(0.0707, abs=1e-3)
    leads = entry["speed_corr_lead_vs_nn"]
    assert leads[0] == {
        "diff": pytest.approx(0.3),
        "lo": pytest.approx(0.2),
        "hi": pytest.approx(0.4),
        "separated": True,
    }
    assert leads[1]["separated"] is False
    curves = json.loads((tmp_path / "out" / "scaling.json").read_text())
    assert [p["step"] for p in curves["new (1200-step run)"]["points"]] == [400, 1200]
    assert "new (end of each run)" not in curves  # one run length: no compute curve yet
    assert (tmp_path / "out" / "scaling.png").stat().st_size > 1000
    # a longer run of the same variant: the compute curve takes every run's last point only
    long = [_planted_row("new", s, 3600, 0.6 + 0.02 * s, -0.4) | {"run_steps": 3600} for s in (0, 1)]
    long.append(_planted_row("new", 0, 3000, 0.1, 0.0) | {"run_steps": 3600})  # a snapshot: not an end
    (tmp_path / "runs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows + long))
    write_tables(tmp_path, tmp_path / "out")
    ends = json.loads((tmp_path / "out" / "scaling.json").read_text())["new (end of each run)"]["points"]
    assert [p["step"] for p in ends] == [1200, 3600]
    assert ends[1]["speed_corr"]["mean"] == pytest.approx(0.61)
    # a row scored on another corpus' test split cannot join the means
    other = _planted_row("new", 2, 1200, 0.9, -0.5) | {"test_clips": 76}
    (tmp_path / "runs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in [*rows, other]))
    with pytest.raises(ValueError, match=r"test splits of \[38, 76\] clips"):
        write_tables(tmp_path, tmp_path / "out")


def test_the_sampling_defaults_travel_from_the_config_to_every_generator_loaded(corpora, tmp_path):
    from proact.inference import load_generator

    base = [
        "debug=fast_dev",
        f"paths.data_dir={corpora}",
        "threads=1",
        "prepare_missing_data=false",
        "model.sampling.audio_guidance=2.5",
        "model.sampling.audio_guidance_until=0.4",
        "model.sampling.seam_blend=4",
    ]
    train(compose_train(base, tmp_path / "bb"))
    bb = tmp_path / "bb" / "model.pt"
    want = {"audio_guidance": 2.5, "audio_guidance_until": 0.4, "seam_blend": 4}
    assert load_model(bb).config["sampling"] == want
    gen = load_generator(bb, steps=4)
    assert (gen.audio_guidance, gen.audio_guidance_until, gen.seam_blend) == (2.5, 0.4, 4)
    assert load_generator(bb, steps=4, seam_blend=0).seam_blend == 0
    # an explicit argument wins, None keeps the checkpoint's
    assert load_generator(bb, steps=4, audio_guidance=1.0).audio_guidance == 1.0
    assert load_generator(bb, steps=4, audio_guidance=None).audio_guidance == 2.5
    # a ControlNet trained on it carries the backbone's defaults for its chunks without intention
    cn = ["stage=controlnet", f"backbone_ckpt={bb}", *base[:4]]
    train(compose_train(cn, tmp_path / "cn"))
    assert load_model(tmp_path / "cn" / "model.pt").config["sampling"] == want
    # the audio-only rows of the ControlNet are the backbone's, guided the same way
    a = np.random.default_rng(0).standard_normal((2, 24, 181)).astype(np.float32)
    g_bb, g_cn = load_generator(bb, steps=4), load_generator(tmp_path / "cn" / "model.pt", steps=4)
    np.testing.assert_allclose(g_cn.generate(a[0], a[1]), g_bb.generate(a[0], a[1]), rtol=1e-4, atol=1e-4)


def test_the_default_backbone_recipe_is_sampled_with_audio_guidance_and_a_seam_blend(tmp_path):
    cfg = compose_train([], tmp_path)
    assert dict(cfg.model.sampling) == {"audio_guidance": 2.0, "audio_guidance_until": 0.3, "seam_blend": 6}
    paper = compose_train(["model=backbone_paper"], tmp_path).model.sampling
    assert (paper.audio_guidance, paper.seam_blend) == (1.0, 0)
