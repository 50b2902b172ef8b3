"""proact.train end to end on tiny corpora: outputs, reliability (kill + resume, NaN), errors.

Runs are real Lightning runs of a tiny DiT (debug=fast_dev) on corpora the tests write
themselves (proact.training.fixtures); only the kill/resume test needs subprocesses.
"""

from __future__ import annotations

import csv
import functools
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from proact.errors import CheckpointError, ConfigError, TrainingError
from proact.train import train
from proact.training.checkpoint import load_model
from proact.training.fixtures import compose_train, write_tiny_data_dir

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def corpora(tmp_path_factory) -> Path:
    """data_dir with tiny synthdyad (20 train clips = 5 batches of 4) and synthdyad_text."""
    return write_tiny_data_dir(tmp_path_factory.mktemp("data"), audio=(20, 4), text=(12, 4))


def _base(data_dir: Path) -> list[str]:
    return ["debug=fast_dev", f"paths.data_dir={data_dir}", "threads=1", "prepare_missing_data=false"]


def _run(overrides: list[str], out: Path) -> dict:
    return train(compose_train(overrides, out))


def test_fast_dev_backbone_writes_results_checkpoint_and_model(corpora, tmp_path):
    res = _run(_base(corpora), tmp_path)
    assert res["global_step"] == 4 and res["stage"] == "backbone" and res["preset"] == "tiny"
    on_disk = json.loads((tmp_path / "results.json").read_text())
    assert on_disk["global_step"] == 4
    assert on_disk["train_loss"]["steps_logged"] == 4
    assert (tmp_path / "summary.md").read_text().startswith("# Training run")
    assert (tmp_path / "loss.png").stat().st_size > 1000
    assert (tmp_path / "checkpoints" / "last.ckpt").exists()
    raw = torch.load(tmp_path / "model.pt", map_location="cpu", weights_only=True)
    assert raw["config"]["stage"] == "backbone" and raw["config"]["dit"]["width"] == 32
    assert raw["motion_format"]["name"] == "synthdyad"
    assert raw["stats"]["motion_mean"].shape == (raw["config"]["dit"]["motion_dim"],)
    model = load_model(tmp_path / "model.pt", expect_preset="tiny")
    d = model.net.cfg.motion_dim
    v = model.net(torch.randn(1, 8, d), torch.rand(1), torch.randn(1, 8, 362))
    assert v.shape == (1, 8, d) and torch.isfinite(v).all()
    with pytest.raises(CheckpointError, match="preset 'small' was requested"):
        load_model(tmp_path / "model.pt", expect_preset="small")
    samples = {p.suffix for p in (tmp_path / "samples").iterdir()}
    assert samples == {".npy", ".gif"}  # motion + its render


def test_nan_batch_stops_naming_step_and_batch(corpora, tmp_path):
    inject = [
        "+callbacks.nan._target_=proact.training.callbacks.InjectNaN",
        "+callbacks.nan.step=2",
        "+callbacks.nan.target=batch",
        "+callbacks.nan.key=audio",
    ]
    with pytest.raises(TrainingError, match=r"training step 2, batch \d+: input 'audio' has 1 NaN"):
        _run(_base(corpora) + inject, tmp_path)


def test_nan_loss_stops_naming_step_and_batch(corpora, tmp_path):
    inject = [
        "+callbacks.nan._target_=proact.training.callbacks.InjectNaN",
        "+callbacks.nan.step=1",
        "+callbacks.nan.target=weights",
    ]
    with pytest.raises(TrainingError, match=r"training step 1, batch \d+: loss is nan"):
        _run(_base(corpora) + inject, tmp_path)


def test_ckpt_path_last_without_checkpoint_is_an_error(corpora, tmp_path):
    with pytest.raises(CheckpointError, match="no last.ckpt"):
        _run(_base(corpora) + ["ckpt_path=last"], tmp_path)


def test_controlnet_needs_a_backbone_and_the_same_motion_format(corpora, tmp_path):
    with pytest.raises(ConfigError, match="backbone_ckpt="):
        _run(_base(corpora) + ["stage=controlnet"], tmp_path / "a")
    with pytest.raises(CheckpointError, match="does not exist"):
        _run(_base(corpora) + ["stage=controlnet", f"backbone_ckpt={tmp_path / 'nope.pt'}"], tmp_path / "b")


def _steps(path: Path, key: str = "train/loss") -> list[int]:
    with path.open(newline="") as f:
        return [int(r["step"]) for r in csv.DictReader(f) if r.get(key)]


def _val_at(path: Path, step: int) -> float:
    with path.open(newline="") as f:
        vals = [
            float(r["val/loss"]) for r in csv.DictReader(f) if r.get("val/loss") and int(r["step"]) == step
        ]
    assert vals, f"no val/loss at step {step} in {path}"
    return vals[0]


def test_kill_mid_epoch_then_resume_continues_the_same_curve(corpora, tmp_path):
    """SIGKILL at step 7 (mid epoch 0 of 10 batches; last.ckpt from step 6), then rerun in the same folder."""
    run = tmp_path / "run"
    cmd = [
        sys.executable,
        "-m",
        "proact.train",
        *_base(corpora),
        f"hydra.run.dir={run}",
        "trainer.max_steps=10",
        "trainer.val_check_interval=3",
        "callbacks.last_checkpoint.every_n_train_steps=3",
        "model.decay=none",
    ]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    kill = ["+callbacks.kill._target_=proact.training.callbacks.KillAtStep", "+callbacks.kill.step=7"]
    first = subprocess.run(cmd + kill, cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
    assert first.returncode == -9, first.stderr[-3000:]
    assert not (run / "results.json").exists()
    ckpt = torch.load(run / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=False)
    assert ckpt["global_step"] == 6
    killed_rows = (run / "loss_history.csv").read_text().splitlines()
    assert [int(r.split(",")[0]) for r in killed_rows[1:]] == list(range(7))  # step 6 ran, was not saved

    # same command, no ckpt_path: the run folder's last.ckpt is picked up automatically
    second = subprocess.run(
        cmd + ["initial_validation=true"], cwd=REPO, env=env, capture_output=True, text=True, timeout=300
    )
    assert second.returncode == 0, second.stderr[-3000:]
    res = json.loads((run / "results.json").read_text())
    assert res["resumed_from"].endswith("last.ckpt") and res["global_step"] == 10

    # one curve: steps 0..9 once each; the rows before the checkpoint are the killed run's own
    rows = (run / "loss_history.csv").read_text().splitlines()
    assert [int(r.split(",")[0]) for r in rows[1:]] == list(range(10))
    assert rows[:7] == killed_rows[:7]
    # Lightning's CSV logs: the killed run up to step 6, the resumed run from step 6 on
    v0, v1 = run / "csv" / "version_0" / "metrics.csv", run / "csv" / "version_1" / "metrics.csv"
    assert max(_steps(v0)) == 6 and min(_steps(v1)) == 6 and max(_steps(v1)) == 9
    # the restored weights are the checkpointed ones: their val loss (fixed noise) equals the
    # killed run's val loss at step 6
    # (Lightning logs the validation after optimiser step 6 at step index 5)
    assert res["val_loss_resumed_start"] == pytest.approx(_val_at(v0, 5), rel=1e-5, abs=1e-6)


def test_audio_augmentation_matches_the_paper_rates():
    from proact.training.modules import augment_audio

    torch.manual_seed(0)
    audio = torch.ones(64, 5, 362)
    gaussian, dropped, kept = 0, 0, 0
    for _ in range(400):
        out, noise = augment_audio(audio, dropout=0.2, gaussian_prob=0.3)
        if noise:
            gaussian += 1
            assert out.std() > 0.5 and not torch.equal(out, audio)
            continue
        per_sample = out.flatten(1)
        zero = (per_sample == 0).all(1)
        assert torch.equal(per_sample[~zero], torch.ones_like(per_sample[~zero]))  # kept samples untouched
        dropped += int(zero.sum())
        kept += int((~zero).sum())
    assert gaussian / 400 == pytest.approx(0.3, abs=0.06)
    assert dropped / (dropped + kept) == pytest.approx(0.2, abs=0.02)


def test_wandb_logger_is_offline_without_a_key(tmp_path, monkeypatch):
    pytest.importorskip("wandb")
    from proact.training.loggers import wandb_logger

    monkeypatch.delenv("WANDB_API_KEY", raising=False)
    monkeypatch.delenv("WANDB_MODE", raising=False)
    lg = wandb_logger(project="proact-test", save_dir=str(tmp_path))
    assert lg._offline is True and os.environ["WANDB_MODE"] == "offline"
    monkeypatch.setenv("WANDB_API_KEY", "x" * 40)
    monkeypatch.delenv("WANDB_MODE", raising=False)
    assert wandb_logger(project="proact-test", save_dir=str(tmp_path))._offline is False


@pytest.mark.slow
def test_wandb_offline_run_writes_a_local_run(corpora, tmp_path, monkeypatch):
    pytest.importorskip("wandb")
    monkeypatch.delenv("WANDB_API_KEY", raising=False)
    monkeypatch.delenv("WANDB_MODE", raising=False)
    _run(_base(corpora) + ["logger=wandb", "trainer.max_steps=2"], tmp_path)
    runs = list((tmp_path / "wandb").glob("offline-run-*"))
    assert len(runs) == 1 and list(runs[0].glob("*.wandb"))
    assert (tmp_path / "csv" / "version_0" / "metrics.csv").exists()  # the CSV logger stays on


def test_missing_corpus_errors(tmp_path):
    from proact.errors import DataError
    from proact.training.data import prepare_corpus

    with pytest.raises(DataError, match="only synthdyad and synthdyad_text"):
        prepare_corpus(tmp_path / "photoreal")
    with pytest.raises(ConfigError, match="prepare_missing_data=false"):
        _run(["debug=fast_dev", f"paths.data_dir={tmp_path}", "prepare_missing_data=false"], tmp_path / "out")


def test_flow_loss_options_reach_the_loss_and_bad_keys_fail():
    from proact.errors import ConfigError
    from proact.training.modules import BackboneModule, flow_loss_options
    from proact.training.nets import build_dit

    torch.manual_seed(0)
    net = build_dit("tiny", motion_dim=5, audio_dim=362)
    batch = {
        "motion": torch.randn(3, 8, 5),
        "audio": torch.randn(3, 8, 362),
        "prefix_len": torch.tensor([0, 2, 4]),
    }
    plain = BackboneModule(net).eval()
    smooth = BackboneModule(net, flow_loss={"smooth_weight": 3.0, "time_sampling": "logit_normal"}).eval()
    g = lambda: torch.Generator().manual_seed(5)  # noqa: E731
    l0, e0 = plain.compute_loss(batch, generator=g())
    assert l0.item() == pytest.approx(e0["flow"].item())
    l1, e1 = smooth.compute_loss(batch, generator=g())
    assert e1["smooth"].item() > 0
    assert l1.item() == pytest.approx(e1["flow"].item() + 3.0 * e1["smooth"].item(), rel=1e-5)
    with pytest.raises(ConfigError, match="unknown options"):
        flow_loss_options({"smooth_wieght": 1.0})
    with pytest.raises(ConfigError, match="smooth_weight"):
        BackboneModule(net, flow_loss={"smooth_weight": -1.0})


def test_fast_dev_backbone_with_smoothness_loss_and_bf16(corpora, tmp_path):
    res = _run(
        _base(corpora) + ["model.flow_loss.smooth_weight=1.0", "trainer.precision=bf16-mixed"], tmp_path
    )
    assert res["global_step"] == 4 and res["precision"] == "bf16-mixed"
    cfg = (tmp_path / "config.yaml").read_text()
    assert "smooth_weight: 1.0" in cfg


def test_controlnet_text_lr_scale_makes_a_second_param_group():
    import types

    from proact.errors import ConfigError
    from proact.motion.controlnet import ControlNetDiT
    from proact.training.modules import ControlNetModule
    from proact.training.nets import build_dit

    enc = types.SimpleNamespace(dim=16, encode=None)
    cn = ControlNetDiT(build_dit("tiny", motion_dim=5, audio_dim=362), text_dim=16)
    opt = functools.partial(torch.optim.AdamW, lr=2e-3)
    one = ControlNetModule(cn, enc, optimizer=opt).configure_optimizers()
    assert len(one.param_groups) == 1
    mod = ControlNetModule(cn, enc, optimizer=opt, text_lr_scale=5.0)
    groups = mod.configure_optimizers().param_groups
    assert [g["lr"] for g in groups] == [pytest.approx(2e-3), pytest.approx(1e-2)]
    text_ids = {id(p) for p in cn.text.parameters()}
    assert {id(p) for p in groups[1]["params"]} == text_ids
    assert not any(id(p) in text_ids for p in groups[0]["params"])
    assert not any(p.requires_grad for p in cn.base.parameters())
    assert sum(len(g["params"]) for g in groups) == len(mod.trainable_parameters())
    with pytest.raises(ConfigError, match="text_lr_scale"):
        ControlNetModule(cn, enc, text_lr_scale=0.0)


def test_controlnet_caption_dropout_trains_on_the_empty_caption():
    from proact.errors import ConfigError
    from proact.motion.controlnet import NULL_CAPTION, ControlNetDiT
    from proact.motion.text import build_text_encoder
    from proact.training.modules import ControlNetModule
    from proact.training.nets import build_dit

    enc = build_text_encoder("minilm")
    cn = ControlNetDiT(build_dit("tiny", motion_dim=5, audio_dim=362), text_dim=enc.dim)
    batch = {
        "motion": torch.randn(64, 12, 5),
        "audio": torch.randn(64, 12, 362),
        "prefix_len": torch.zeros(64, dtype=torch.long),
        "caption": ["wave hello"] * 64,
    }
    torch.manual_seed(0)
    mod = ControlNetModule(cn, enc, caption_dropout=0.3)
    mod.train()
    mod.compute_loss(batch)
    assert NULL_CAPTION in mod.text.cache and "wave hello" in mod.text.cache
    plain = ControlNetModule(cn, enc)
    plain.train()
    plain.compute_loss(batch)
    assert NULL_CAPTION not in plain.text.cache
    mod.eval()  # validation sees every caption
    mod.text.cache.clear()
    mod.compute_loss(batch)
    assert NULL_CAPTION not in mod.text.cache
    with pytest.raises(ConfigError, match="caption_dropout"):
        ControlNetModule(cn, enc, caption_dropout=1.0)


def test_token_dropout_hides_tokens_in_training_only():
    from proact.errors import ConfigError
    from proact.motion.controlnet import ControlNetDiT
    from proact.training.modules import ControlNetModule, drop_tokens
    from proact.training.nets import build_dit

    mask = torch.zeros(400, 20, dtype=torch.bool)
    lens = torch.randint(1, 21, (400,))
    for i, n in enumerate(lens.tolist()):
        mask[i, :n] = True
    out = drop_tokens(mask, 0.3, torch.Generator().manual_seed(0))
    assert out[:, 0].all()  # every caption keeps its first token
    assert not (out & ~mask).any()  # padding never turns into a token
    hidden = (mask & ~out)[:, 1:].sum() / mask[:, 1:].sum()
    assert 0.27 < float(hidden) < 0.33
    assert torch.equal(drop_tokens(mask, 0.0), mask)

    seen = []

    class Recorder:
        dim = 16

        def encode(self, texts):
            f, m = torch.ones(len(texts), 6, 16), torch.ones(len(texts), 6, dtype=torch.bool)
            return f, m

    cn = ControlNetDiT(build_dit("tiny", motion_dim=5, audio_dim=362), text_dim=16)
    orig = cn.text.features

    def spy(text, m, frames):
        seen.append(m.clone())
        return orig(text, m, frames)

    cn.text.features = spy  # type: ignore[method-assign]
    batch = {
        "motion": torch.randn(32, 12, 5),
        "audio": torch.randn(32, 12, 362),
        "prefix_len": torch.zeros(32, dtype=torch.long),
        "caption": ["a"] * 32,
    }
    mod = ControlNetModule(cn, Recorder(), token_dropout=0.5)
    mod.train()
    mod.compute_loss(batch, generator=torch.Generator().manual_seed(1))
    assert not seen[-1].all() and seen[-1][:, 0].all()
    mod.eval()
    mod.compute_loss(batch, generator=torch.Generator().manual_seed(1))
    assert seen[-1].all()  # validation and inference see every token
    with pytest.raises(ConfigError, match="token_dropout"):
        ControlNetModule(cn, Recorder(), token_dropout=1.0)


def test_joint_text_task_uses_the_controlnet_recipe():
    """The ablation's text batches get caption dropout and the text_aux term, and their own
    flow-loss options; its audio batches keep the backbone's."""
    from proact.errors import ConfigError
    from proact.motion.controlnet import NULL_CAPTION, ControlNetDiT
    from proact.motion.text import build_text_encoder
    from proact.training.modules import JointModule
    from proact.training.nets import build_dit

    enc = build_text_encoder("minilm")
    torch.manual_seed(0)
    net = ControlNetDiT(
        build_dit("tiny", motion_dim=5, audio_dim=362), text_dim=enc.dim, freeze_base=False, text_aux=True
    )

    def mk() -> dict:
        return {
            "motion": torch.randn(32, 12, 5),
            "audio": torch.randn(32, 12, 362),
            "prefix_len": torch.zeros(32, dtype=torch.long),
        }

    batch = {"audio": mk(), "text": {**mk(), "caption": ["wave hello"] * 32}}
    mod = JointModule(
        net,
        enc,
        caption_dropout=0.3,
        text_aux_weight=1.0,
        text_flow_loss={"smooth_weight": 4.0, "smooth_space": "v"},
    )
    mod.train()
    loss, extra = mod.compute_loss(batch, generator=torch.Generator().manual_seed(0))
    assert torch.isfinite(loss) and "text_aux" in extra
    assert NULL_CAPTION in mod.text.cache
    assert mod.text_flow_loss["smooth_weight"] == 4.0 and mod.flow_loss == {}
    plain = JointModule(net, enc)
    plain.train()
    _, extra = plain.compute_loss(batch, generator=torch.Generator().manual_seed(0))
    assert "text_aux" not in extra and NULL_CAPTION not in plain.text.cache
    assert plain.text_flow_loss is plain.flow_loss
    no_aux = ControlNetDiT(
        build_dit("tiny", motion_dim=5, audio_dim=362), text_dim=enc.dim, freeze_base=False
    )
    with pytest.raises(ConfigError, match="text_aux"):
        JointModule(no_aux, enc, text_aux_weight=1.0)
    with pytest.raises(ConfigError, match="caption_dropout"):
        JointModule(net, enc, caption_dropout=1.5)


def test_text_aux_head_reaches_the_text_adapter_from_the_first_step():
    """Behind the zero projection and zero links the flow loss gives the text adapter's decoder
    no gradient at initialisation; the auxiliary caption -> motion head does."""
    from proact.errors import ConfigError
    from proact.motion.controlnet import ControlNetDiT
    from proact.motion.text import build_text_encoder
    from proact.training.modules import ControlNetModule
    from proact.training.nets import build_dit

    enc = build_text_encoder("minilm")
    batch = {
        "motion": torch.randn(4, 12, 5),
        "audio": torch.randn(4, 12, 362),
        "prefix_len": torch.zeros(4, dtype=torch.long),
        "caption": ["wave", "nod", "clap", "bow"],
    }
    grads = {}
    for w in (0.0, 1.0):
        torch.manual_seed(0)
        cn = ControlNetDiT(build_dit("tiny", motion_dim=5, audio_dim=362), text_dim=enc.dim, text_aux=True)
        mod = ControlNetModule(cn, enc, text_aux_weight=w)
        mod.train()
        loss, terms = mod.compute_loss(batch)
        loss.backward()
        grads[w] = sum(float(p.grad.abs().sum()) for p in cn.text.decoder.parameters() if p.grad is not None)
        assert ("text_aux" in terms) == (w > 0)
    assert grads[0.0] == 0.0 and grads[1.0] > 0.0
    plain = ControlNetDiT(build_dit("tiny", motion_dim=5, audio_dim=362), text_dim=enc.dim)
    with pytest.raises(ConfigError, match="text_aux"):
        ControlNetModule(plain, enc, text_aux_weight=1.0)


def _fit(mod, batch: dict, steps: int, lr: float = 3e-3) -> dict:
    """``steps`` Adam steps of a module on one batch; the last step's loss terms."""
    opt = torch.optim.Adam(mod.trainable_parameters(), lr=lr)
    for _ in range(steps):
        opt.zero_grad()
        loss, terms = mod.compute_loss(batch)
        loss.backward()
        opt.step()
    return terms


def test_text_cls_head_names_the_captions_gesture():
    """The text_cls head reads the gesture from the caption through the text adapter, skips
    dropped captions, and refuses labels it was not built with."""
    from proact.errors import ConfigError, DataError
    from proact.motion.controlnet import ControlNetDiT
    from proact.motion.text import build_text_encoder
    from proact.training.modules import ControlNetModule
    from proact.training.nets import build_dit

    enc = build_text_encoder("minilm")
    labels = ["bow", "nod", "wave"]
    captions = ["bend forward at the waist", "agree with a nod", "say hello with the hand", "tip the head"]
    batch = {
        "motion": torch.randn(4, 12, 5),
        "audio": torch.randn(4, 12, 362),
        "prefix_len": torch.zeros(4, dtype=torch.long),
        "caption": captions,
        "label": ["bow", "nod", "wave", "nod"],
    }
    torch.manual_seed(0)
    cn = ControlNetDiT(build_dit("tiny", motion_dim=5, audio_dim=362), text_dim=enc.dim, text_labels=labels)
    mod = ControlNetModule(cn, enc, text_cls_weight=1.0)
    mod.train()
    _, terms = mod.compute_loss(batch)
    assert float(terms["text_cls"]) == pytest.approx(float(torch.log(torch.tensor(3.0))), abs=0.3)
    terms = _fit(mod, batch, steps=40)
    assert float(terms["text_cls"]) < 0.1  # four captions, learned through the adapter
    text, mask = mod.text(captions, torch.device("cpu"))
    pred = cn.text_cls_logits(cn.text.features(text, mask, 12)).argmax(1).tolist()
    assert [labels[i] for i in pred] == batch["label"]
    # dropped (empty) captions name no gesture: an all-dropped batch gives 0
    feats = cn.text.features(text, mask, 12)
    assert float(mod.recipe.cls_loss(cn, feats, [""] * 4, batch["label"])) == 0.0
    with pytest.raises(DataError, match="clap"):
        mod.recipe.cls_loss(cn, feats, captions, ["bow", "nod", "wave", "clap"])
    with pytest.raises(ConfigError, match="distinct"):
        ControlNetDiT(
            build_dit("tiny", motion_dim=5, audio_dim=362), text_dim=enc.dim, text_labels=["a", "a"]
        )
    plain = ControlNetDiT(build_dit("tiny", motion_dim=5, audio_dim=362), text_dim=enc.dim)
    with pytest.raises(ConfigError, match="text_cls_weight"):
        ControlNetModule(plain, enc, text_cls_weight=1.0)


def test_model_guidance_shift_starts_at_zero_and_grows_with_the_branch():
    """Behind the zero links the caption changes nothing, so the guidance shift is exactly 0 at
    the first step; once the branch follows its captions the shift is not; no shift in eval."""
    from proact.errors import ConfigError
    from proact.motion.controlnet import ControlNetDiT
    from proact.motion.text import build_text_encoder
    from proact.training.modules import ControlNetModule
    from proact.training.nets import build_dit

    enc = build_text_encoder("minilm")
    torch.manual_seed(0)
    batch = {
        "motion": torch.randn(8, 12, 5),
        "audio": torch.randn(8, 12, 362),
        "prefix_len": torch.zeros(8, dtype=torch.long),
        "caption": ["wave hello", "bow deeply", "nod twice", "clap"] * 2,
        "label": ["wave", "bow", "nod", "clap"] * 2,
    }
    base = build_dit("tiny", motion_dim=5, audio_dim=362)
    with torch.no_grad():  # a fresh DiT's modulation and output layers are zero: gradient-free links
        for lin in (base.mod_t, base.mod_a, base.out):
            lin.weight.normal_(0.0, 0.05)
    cn = ControlNetDiT(base, text_dim=enc.dim, text_aux=True)
    mod = ControlNetModule(
        cn, enc, caption_dropout=0.25, text_aux_weight=1.0, model_guidance=3.0, model_guidance_until=1.0
    )
    mod.train()
    _, terms = mod.compute_loss(batch, generator=torch.Generator().manual_seed(0))
    assert float(terms["shift"]) == 0.0
    terms = _fit(mod, batch, steps=30)
    assert float(terms["shift"]) > 0.0
    mod.eval()
    assert "shift" not in mod.compute_loss(batch)[1]
    with pytest.raises(ConfigError, match="needs caption_dropout"):
        ControlNetModule(cn, enc, model_guidance=3.0)
    with pytest.raises(ConfigError, match="model_guidance must be >= 1"):
        ControlNetModule(cn, enc, caption_dropout=0.1, model_guidance=0.5)
