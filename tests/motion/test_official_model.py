"""The authors' released architecture (issue 28): proact's implementation against fixtures made
by running their code (tests/data/official_model/README.md), the checkpoint importer and its
typed errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from proact.data.official.model_ckpt_import import import_release
from proact.errors import CheckpointError, ConfigError
from proact.motion.official import OfficialConfig, OfficialControlNet, OfficialGestureNet, official_sample

DATA = Path(__file__).parents[1] / "data" / "official_model" / "release_random.npz"
MODEL_YAML = """\
model:
  latent_dim: 32
  motion_dim: 31
  time_emb_dim: 16
  window_size_max_len: 24
  block_depth: 2
  style_encode: true
  mfcc_dim: 181
  cond_dropout_rate: 0.1
  encoder_kernel_size: 3
  mask_sel: causalMask
  condition_strategy: adaptive_layer_norm
  num_att_heads: 4
  attention_dropout_p: 0.1
  conv_dropout_p: 0.1
  conv_kernel_size: 3
  mlp_ratio: 4.0
  causal_mask_diagonal: 1
  use_DropKey: false
"""
CN_YAML = """\
controlnet:
  base_dit_checkpoint: ${oc.env:MOTION_BASE_CHECKPOINT,./base.pt}
  clip_dim: 24
  text_latent_dim: 32
  text_encoder_layers: 2
  text_length: 8
  max_time_len: 24
"""


@pytest.fixture(scope="module")
def fx() -> dict[str, np.ndarray]:
    with np.load(DATA) as z:
        return {k: z[k] for k in z.files}


def _their_state(fx, controlnet: bool) -> dict[str, torch.Tensor]:
    """The state dict as their trainer saves it: DDP(Gesture_Diffusion_double(net)).state_dict()."""
    full = {k[len("state/") :]: torch.from_numpy(v.copy()) for k, v in fx.items() if k.startswith("state/")}
    if controlnet:
        return full
    pre = "module.model.base_dit."
    out = {"module.model." + k[len(pre) :]: v for k, v in full.items() if k.startswith(pre)}
    out.update({k: v for k, v in full.items() if not k.startswith("module.model.")})  # schedule buffers
    return out


def _write_ckpt(path: Path, state: dict) -> Path:
    opt = torch.optim.AdamW([torch.nn.Parameter(torch.zeros(2))], lr=1e-4)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda step: 1.0)
    torch.save(
        {
            "epoch": 800,
            "model_state_dict": state,
            "optimizer_state_dict": opt.state_dict(),
            "scheduler_state_dict": sched.state_dict(),
        },
        path,
    )
    return path


def _files(tmp_path: Path, fx, controlnet: bool) -> tuple[Path, Path]:
    cfg = tmp_path / "config.yaml"
    cfg.write_text(MODEL_YAML + (CN_YAML if controlnet else ""))
    return _write_ckpt(tmp_path / "model_800.pt", _their_state(fx, controlnet)), cfg


def _imported(tmp_path: Path, fx, controlnet: bool):
    from proact.training.checkpoint import load_model

    ckpt, cfg = _files(tmp_path, fx, controlnet)
    summary = import_release(ckpt, cfg, tmp_path / "model.pt")
    loaded = load_model(summary["out"])
    return loaded, summary


def _t(a: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(np.ascontiguousarray(a))


def test_imported_audio_model_equals_the_release_velocity(tmp_path, fx):
    loaded, summary = _imported(tmp_path, fx, controlnet=False)
    net = loaded.net
    assert isinstance(net, OfficialGestureNet) and summary["kind"] == "audio" and summary["epoch"] == 800
    assert loaded.config["architecture"] == "official" and loaded.config["features"]["layout"] == "official"
    x, cond, steps, state = _t(fx["x"]), _t(fx["cond"]), _t(fx["steps"]), _t(fx["state_bt"])
    with torch.no_grad():
        v = net(x, steps, cond, state)
        v_null = net(x, steps, cond, state, keep_audio=False)
        v_b1 = net(x[:1], torch.tensor([250]), cond[:1], torch.tensor([2]))
    assert float(np.abs(fx["v"]).max()) > 0.1  # a velocity worth comparing, not all zeros
    np.testing.assert_allclose(v.numpy(), fx["v"], atol=1e-5, rtol=0)
    np.testing.assert_allclose(v_null.numpy(), fx["v_null"], atol=1e-5, rtol=0)
    np.testing.assert_allclose(v_b1.numpy(), fx["v_short"], atol=1e-5, rtol=0)
    assert not np.allclose(fx["v"], fx["v_null"], atol=1e-3)  # the null branch is another input


def test_imported_controlnet_equals_the_release_velocity(tmp_path, fx):
    loaded, summary = _imported(tmp_path, fx, controlnet=True)
    net = loaded.net
    assert isinstance(net, OfficialControlNet) and summary["kind"] == "controlnet"
    x, cond, steps, state, text = (_t(fx[k]) for k in ("x", "cond", "steps", "state_bt", "text"))
    with torch.no_grad():
        v = net(x, steps, cond, state, text)
    np.testing.assert_allclose(v.numpy(), fx["v_cn"], atol=1e-5, rtol=0)
    assert not np.allclose(fx["v_cn"], fx["v"], atol=1e-3)  # the text branch contributes


def _velocity(net, cond, state, text=None):
    def v(x, steps, keep_audio):
        return (
            net(x, steps, cond, state, keep_audio=keep_audio)
            if text is None
            else net(x, steps, cond, state, text, keep_audio=keep_audio)
        )

    return v


def test_50_step_samples_from_the_same_noise_equal_the_release(tmp_path, fx):
    (tmp_path / "a").mkdir()
    (tmp_path / "c").mkdir()
    audio, _ = _imported(tmp_path / "a", fx, controlnet=False)
    text_net, _ = _imported(tmp_path / "c", fx, controlnet=True)
    cond, state, text = _t(fx["cond"]), _t(fx["state_bt"]), _t(fx["text"])
    with torch.no_grad():
        plain = official_sample(
            _velocity(audio.net, cond[:1], torch.tensor([1])), _t(fx["sample_noise"]), steps=50
        )
        # guidance 3 and two consecutive windows stitched edge to edge
        guided = official_sample(
            _velocity(audio.net, cond, state), _t(fx["sample_cfg_noise"]), steps=50, guidance=3.0
        )
        texted = official_sample(
            _velocity(text_net.net, cond[:1], torch.tensor([1]), text[:1]),
            _t(fx["sample_text_noise"]),
            steps=50,
            stitch=False,
        )
    np.testing.assert_allclose(plain.numpy(), fx["sample"], atol=1e-4, rtol=0)
    np.testing.assert_allclose(guided.numpy(), fx["sample_cfg"], atol=1e-4, rtol=0)
    np.testing.assert_allclose(texted.numpy(), fx["sample_text"], atol=1e-4, rtol=0)
    assert float(np.abs(fx["sample"] - fx["sample_noise"]).max()) > 0.1  # the sampler moved the noise


def test_import_cli_writes_a_hashed_model_pt(tmp_path, fx, capsys):
    import importlib.util

    from proact.core.export import read_export

    ckpt, cfg = _files(tmp_path, fx, controlnet=True)
    spec = importlib.util.spec_from_file_location(
        "imp", Path(__file__).parents[2] / "data_prep" / "import_official_model.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = tmp_path / "out" / "model.pt"
    stats = tmp_path / "stats.npz"
    np.savez(
        stats,
        motion_mean=np.zeros(31),
        motion_std=np.full(31, 2.0),
        audio_mean=np.ones(181),
        audio_std=np.full(181, 3.0),
    )
    summary = mod.main([f"ckpt={ckpt}", f"config={cfg}", f"out={out}", f"stats={stats}"])
    export = read_export(out)  # recomputes and checks the hash
    assert export["sha256"] == summary["sha256"] and export["config"]["stage"] == "controlnet"
    assert export["config"]["official"]["epoch"] == 800
    assert any("norm1_object" in k for k in export["config"]["official"]["dropped_keys"])
    assert export["stats"]["audio_std"].shape == (362,) and float(export["stats"]["motion_std"][0]) == 2.0
    np.savez(
        stats,
        motion_mean=np.zeros(30),
        motion_std=np.ones(30),
        audio_mean=np.ones(181),
        audio_std=np.ones(181),
    )
    with pytest.raises(CheckpointError, match="motion_mean has 30 values; the config needs 31"):
        mod.main([f"ckpt={ckpt}", f"config={cfg}", f"out={out}", f"stats={stats}"])
    assert '"kind": "controlnet"' in capsys.readouterr().out


# ----- bad input ----------------------------------------------------------------------------------
def test_missing_and_unexpected_keys_are_listed(tmp_path, fx):
    ckpt, cfg = _files(tmp_path, fx, controlnet=False)
    state = _their_state(fx, controlnet=False)
    gone = "module.model.blocks.1.mlp.fc2.weight"
    state.pop(gone)
    state["module.model.blocks.0.extra_gate.weight"] = torch.zeros(3)
    _write_ckpt(ckpt, state)
    with pytest.raises(CheckpointError, match=r"blocks\.0\.extra_gate\.weight") as err:
        import_release(ckpt, cfg, tmp_path / "model.pt")
    assert "not the released audio model" in str(err.value)
    state.pop("module.model.blocks.0.extra_gate.weight")
    _write_ckpt(ckpt, state)
    with pytest.raises(CheckpointError, match=r"1 missing keys: blocks\.1\.fc2\.weight"):
        import_release(ckpt, cfg, tmp_path / "model.pt")
    assert not (tmp_path / "model.pt").exists()


def test_a_config_that_disagrees_names_the_key_and_both_shapes(tmp_path, fx):
    ckpt, cfg = _files(tmp_path, fx, controlnet=False)
    cfg.write_text(MODEL_YAML.replace("mlp_ratio: 4.0", "mlp_ratio: 2.0"))
    with pytest.raises(CheckpointError) as err:
        import_release(ckpt, cfg, tmp_path / "model.pt")
    msg = str(err.value)
    assert "blocks.0.mlp.fc1.weight (128, 32) vs model blocks.0.fc1.weight (64, 32)" in msg
    assert "shape mismatches" in msg


def test_truncated_file_another_architecture_and_wrong_kind(tmp_path, fx):
    ckpt, cfg = _files(tmp_path, fx, controlnet=False)
    data = ckpt.read_bytes()
    cut = tmp_path / "cut.pt"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(CheckpointError, match="truncated"):
        import_release(cut, cfg, tmp_path / "model.pt")
    # a proact DiT's weights saved in their trainer's wrapper: another architecture
    from proact.motion.dit import DiT, preset_config

    dit = DiT(preset_config("tiny", 31, audio_dim=362))
    other = _write_ckpt(tmp_path / "dit.pt", {"module.model." + k: v for k, v in dit.state_dict().items()})
    with pytest.raises(CheckpointError, match=r"keys are not the released audio model's.*in_proj\.weight"):
        import_release(other, cfg, tmp_path / "model.pt")
    (tmp_path / "cn").mkdir()
    ckpt_cn, _ = _files(tmp_path / "cn", fx, controlnet=True)
    with pytest.raises(
        CheckpointError, match="describes the audio model but the checkpoint holds the ControlNet"
    ):
        import_release(ckpt_cn, cfg, tmp_path / "model.pt", kind="audio")
    with pytest.raises(ConfigError, match="no 'controlnet:' section"):
        import_release(ckpt_cn, cfg, tmp_path / "model.pt")
    cfg.write_text(MODEL_YAML.replace("adaptive_layer_norm", "cross_attention"))
    with pytest.raises(ConfigError, match="cross_attention"):
        import_release(ckpt, cfg, tmp_path / "model.pt")


def test_released_size_and_runtime_feature_refusal():
    """The released configuration counts 46.56 M / 99.81 M parameters in their code (6144 /
    1,883,136 of them in layers their forward never reads, dropped on import)."""
    from proact.core.export import check_features

    model = dict(
        latent_dim=512,
        motion_dim=31,
        time_emb_dim=1280,
        window_size_max_len=150,
        block_depth=6,
        mfcc_dim=181,
        num_att_heads=8,
        mlp_ratio=4.0,
        conv_kernel_size=3,
        causal_mask_diagonal=1,
    )
    cn = dict(clip_dim=512, text_latent_dim=512, text_encoder_layers=2, text_length=77, max_time_len=150)
    with torch.device("meta"):
        a = OfficialGestureNet(OfficialConfig.from_release(model))
        c = OfficialControlNet(OfficialConfig.from_release(model, cn))
    assert sum(p.numel() for p in a.parameters()) == 46_559_775 - 6 * 1024
    assert sum(p.numel() for p in c.parameters()) == 99_808_327 - 1_883_136
    official = {"layout": "official", "tempogram": "centered", "fps": 30, "dim": 181}
    with pytest.raises(CheckpointError, match="layout"):
        check_features(official, {"tempogram": "centered", "fps": 30, "dim": 181})
    assert check_features(official, dict(official))


def test_model_official_trains_exports_and_reloads_like_the_other_backbones(tmp_path):
    """``model=official`` builds the released architecture from config, proact's BackboneModule
    trains it (2 steps, shrunk widths), the exported model.pt reloads to the same network."""
    from proact.motion.official import OfficialFlowNet
    from proact.train import train
    from proact.training.checkpoint import load_model
    from proact.training.fixtures import compose_train, write_tiny_data_dir

    data = write_tiny_data_dir(tmp_path / "data", audio=(4, 2), text=(2, 1))
    small = [
        "model.net.config.width=32",
        "model.net.config.time_dim=16",
        "model.net.config.depth=1",
        "model.net.config.heads=4",
    ]
    over = [
        "model=official",
        *small,
        "debug=fast_dev",
        f"paths.data_dir={data}",
        "threads=1",
        "prepare_missing_data=false",
        "trainer.max_steps=2",
        "trainer.val_check_interval=2",
    ]
    res = train(compose_train(over, tmp_path / "run"))
    assert res["global_step"] == 2
    m = load_model(tmp_path / "run" / "model.pt", expect_stage="backbone")
    assert isinstance(m.net, OfficialFlowNet) and m.net.cfg.width == 32 and m.net.state == 1
    x = torch.randn(1, 10, m.net.cfg.motion_dim)
    audio = torch.randn(1, 10, 2 * m.net.cfg.stream_dim)
    with torch.no_grad():  # proact's convention: flow time 0.5 is the release's step round(0.5 * 999) = 500
        same = m.net(x, torch.tensor([0.5]), audio)
        release = OfficialGestureNet.forward(m.net, x, torch.tensor([500]), audio, torch.tensor([1]))
    torch.testing.assert_close(same, release, rtol=0, atol=0)


def _tiny_flow_net():
    from proact.motion.official import build_official_net

    cfg = OfficialConfig(width=16, motion_dim=5, time_dim=8, max_len=24, depth=1, stream_dim=181, heads=2)
    torch.manual_seed(0)
    net = build_official_net(cfg.to_dict(), flow=True, state=1).eval()
    with torch.no_grad():
        for p in net.parameters():
            p.copy_(torch.randn_like(p) * 0.3)
    return net


def test_streaming_generator_drives_the_released_network():
    """proact's overlap-and-cache path on the released architecture: the cached frames come out
    unchanged at the start of the next window, and each step emits window - overlap frames."""
    from proact.motion.streaming import StreamingGenerator

    net = _tiny_flow_net()
    gen = StreamingGenerator(net, window=12, overlap=4, steps=5, seed=0)
    rng = np.random.default_rng(0)
    a, u = (
        rng.standard_normal((40, 181)).astype(np.float32),
        rng.standard_normal((40, 181)).astype(np.float32),
    )
    out = gen.generate(a, u)
    assert out.shape[1] == 5 and out.shape[0] >= 32 and np.isfinite(out).all()
    with pytest.raises(ConfigError, match="max_len 24"):
        StreamingGenerator(_tiny_flow_net(), window=30, overlap=4)


def test_release_server_stream_follows_the_prior_trajectory():
    """The release's server loop: the cached frames start at and follow the previous window's
    trajectory (zero velocity there), the new frames come out smoothed, the caches grow."""
    from proact.motion.official.sampler import ReleaseServerStream

    net = _tiny_flow_net()
    calls = []

    def velocity_for(audio):
        def v(x, s, keep):
            calls.append(x[0, :4].clone())
            return OfficialGestureNet.forward(net, x, s, audio, torch.ones(1, x.shape[1], dtype=torch.long))

        return v

    st = ReleaseServerStream(velocity_for, window=24, motion_dim=5, steps=4)
    with torch.no_grad():
        first = st.step(torch.randn(1, 16, 362))
        prior = st.traj[:, -8:].clone()
        calls.clear()
        second = st.step(torch.randn(1, 16, 362))
    assert first.shape == second.shape == (16, 5)
    assert st.audio.shape == (1, 32, 362) and st.traj.shape == (5, 32, 5)
    for i, x in enumerate(calls):  # before step i the prefix sits on the prior's step i
        torch.testing.assert_close(x, prior[i, :4], rtol=0, atol=0)


def test_compiled_and_undistributed_key_layouts_import_too(tmp_path, fx):
    """torch.compile inserts ``_orig_mod.``; a run without DDP has no ``module.``: both load."""
    from proact.training.checkpoint import load_model

    ckpt, cfg = _files(tmp_path, fx, controlnet=False)
    state = _their_state(fx, controlnet=False)
    compiled = {k.replace("module.model.", "module.model._orig_mod.", 1): v for k, v in state.items()}
    plain = {k[len("module.") :]: v for k, v in state.items()}
    ref = None
    for i, layout in enumerate((compiled, plain)):
        _write_ckpt(ckpt, layout)
        net = load_model(import_release(ckpt, cfg, tmp_path / f"m{i}.pt")["out"]).net
        sd = net.state_dict()
        ref = ref or sd
        for k, v in sd.items():
            torch.testing.assert_close(v, ref[k], rtol=0, atol=0)
