"""Contract tests of the DiT velocity estimator (tiny configs, seconds)."""

from __future__ import annotations

import pytest
import torch
import torch.nn.functional as F

from proact.errors import ConfigError
from proact.motion.dit import PRESETS, DiT, DiTConfig, count_params, main, preset_config, size_table

pytestmark = pytest.mark.usefixtures("one_torch_thread")

D, A = 9, 362


def _tiny(**kw) -> DiT:
    torch.manual_seed(0)
    return DiT(
        DiTConfig(motion_dim=D, audio_dim=A, width=32, depth=2, heads=4, mlp_ratio=2.0, max_len=64, **kw)
    )


def _randomise(model: torch.nn.Module, seed: int = 1) -> None:
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for p in model.parameters():
            p.copy_(torch.randn(p.shape, generator=g) * 0.2)


def _inputs(B=2, T=12, seed=0):
    g = torch.Generator().manual_seed(seed)
    return torch.randn(B, T, D, generator=g), torch.rand(B, generator=g), torch.randn(B, T, A, generator=g)


def test_zero_init_is_identity_and_outputs_zero():
    m = _tiny()
    x, t, a = _inputs()
    assert torch.equal(m(x, t, a), torch.zeros_like(x))
    # each block is the identity at init: all gates are zero
    cond = m.prepare(a)
    mod = m.modulation(cond, t)
    h = torch.randn(2, 12, 32)
    for i, blk in enumerate(m.blocks):
        assert torch.equal(blk(h, m.block_mod(mod, i)), h)


def _reference_forward(m: DiT, x, t, a):
    """Textbook AdaLN-Zero: per block Linear(SiLU(concat(time_emb, audio_emb))) per token."""
    W, T = m.cfg.width, x.shape[1]
    temb = m.time(t)[:, None, :].expand(-1, T, -1)
    c = F.silu(torch.cat([temb, m.audio(a)], dim=-1))
    weight = torch.cat([m.mod_t.weight, m.mod_a.weight], dim=1)
    h = m.in_proj(x) + m.pos[:T]
    for i, blk in enumerate(m.blocks):
        mod = F.linear(c, weight[i * 6 * W : (i + 1) * 6 * W], m.mod_t.bias[i * 6 * W : (i + 1) * 6 * W])
        sh1, sc1, g1, sh2, sc2, g2 = mod.chunk(6, dim=-1)
        y = F.layer_norm(h, (W,)) * (1 + sc1) + sh1
        B = x.shape[0]
        q, k, v = blk.qkv(y).view(B, T, 3, blk.heads, W // blk.heads).permute(2, 0, 3, 1, 4)
        att = torch.softmax(q @ k.transpose(-1, -2) / (W // blk.heads) ** 0.5, dim=-1) @ v
        h = h + g1 * blk.proj(att.transpose(1, 2).reshape(B, T, W))
        y = F.layer_norm(h, (W,)) * (1 + sc2) + sh2
        h = h + g2 * blk.fc2(F.gelu(blk.fc1(y)))
    f = m.cfg.depth * 6 * W
    mod = F.linear(c, weight[f:], m.mod_t.bias[f:])
    sh, sc = mod.chunk(2, dim=-1)
    return m.out(F.layer_norm(h, (W,)) * (1 + sc) + sh)


def test_precomputed_conditioning_equals_textbook_adaln():
    m = _tiny()
    _randomise(m)
    x, t, a = _inputs()
    ref = _reference_forward(m, x, t, a)
    out = m(x, t, a)
    assert out.abs().mean() > 1e-2  # random weights give a non-trivial output
    torch.testing.assert_close(out, ref, rtol=1e-4, atol=1e-4)
    v = m.velocity_fn(a)
    torch.testing.assert_close(v(x, t), out, rtol=0, atol=0)


def test_audio_changes_output_per_frame_and_batch_is_independent():
    m = _tiny()
    _randomise(m)
    x, t, a = _inputs()
    a2 = a.clone()
    a2[:, 5] += 3.0
    assert not torch.allclose(m(x, t, a), m(x, t, a2))
    full = m(x, t, a)
    one = m(x[1:], t[1:], a[1:])
    torch.testing.assert_close(full[1:], one, rtol=1e-4, atol=1e-3)


def test_prefix_frames_get_clean_time():
    m = _tiny()
    _randomise(m)
    _, t, a = _inputs()
    cond = m.prepare(a)
    mod = m.modulation(cond, t, prefix_len=torch.tensor([3, 5]))
    at_t = m.modulation(cond, t)
    at_one = m.modulation(cond, torch.ones(2))
    torch.testing.assert_close(mod[0, :3], at_one[0, :3])
    torch.testing.assert_close(mod[0, 3:], at_t[0, 3:])
    torch.testing.assert_close(mod[1, :5], at_one[1, :5])
    torch.testing.assert_close(mod[1, 5:], at_t[1, 5:])


def test_block_residuals_enter_the_stream():
    m = _tiny()
    _randomise(m)
    x, t, a = _inputs()
    zeros = [torch.zeros(2, 12, 32) for _ in m.blocks]
    torch.testing.assert_close(m(x, t, a, block_residuals=zeros), m(x, t, a), rtol=0, atol=0)
    res = [torch.randn(2, 12, 32) for _ in m.blocks]
    assert not torch.allclose(m(x, t, a, block_residuals=res), m(x, t, a))
    with pytest.raises(ConfigError, match="block residuals"):
        m(x, t, a, block_residuals=zeros[:1])


def test_bad_shapes_raise_config_error():
    m = _tiny()
    x, t, a = _inputs()
    with pytest.raises(ConfigError, match="audio"):
        m(x, t, a[..., :100])
    with pytest.raises(ConfigError, match="x must be"):
        m(x[..., :4], t, a)
    with pytest.raises(ConfigError, match="max_len"):
        m(torch.zeros(1, 65, D), torch.zeros(1), torch.zeros(1, 65, A))
    with pytest.raises(ConfigError, match="divisible"):
        DiTConfig(motion_dim=D, width=30, heads=4)
    with pytest.raises(ConfigError, match="unknown"):
        preset_config("huge", D)
    with pytest.raises(ConfigError, match="unknown fields"):
        DiTConfig.from_dict({"motion_dim": 3, "colour": 1})


def test_learned_positions_and_config_roundtrip():
    m = _tiny(pos_encoding="learned")
    assert isinstance(m.pos, torch.nn.Parameter)
    cfg = DiTConfig.from_dict(m.cfg.to_dict())
    assert cfg == m.cfg


def _params_by_hand(cfg: DiTConfig) -> int:
    """The DiT's parameter count from its layer shapes: Linear(i, o) has i*o + o (i*o without
    bias), Conv1d(c, c, k) c*c*k + c; LayerNorms have no affine (AdaLN supplies it)."""
    W, D, A, L = cfg.width, cfg.motion_dim, cfg.audio_dim, cfg.depth
    H = int(round(W * cfg.mlp_ratio))
    M = 6 * W * L + 2 * W  # shift/scale/gate x2 per block, shift/scale of the final layer

    def lin(i: int, o: int, bias: bool = True) -> int:
        return i * o + (o if bias else 0)

    in_proj = lin(D, W)
    pos = cfg.max_len * W if cfg.pos_encoding == "learned" else 0  # sinusoidal: a buffer
    time_mlp = lin(cfg.time_freq_dim, W) + lin(W, W)
    audio_enc = lin(A, W) + (W * W * cfg.audio_kernel + W) + lin(W, W)
    block = lin(W, 3 * W) + lin(W, W) + lin(W, H) + lin(H, W)  # qkv, proj, fc1, fc2
    adaln = lin(W, M) + lin(W, M, bias=False)  # time half with the bias, audio half without
    return in_proj + pos + time_mlp + audio_enc + L * block + adaln + lin(W, D)


@pytest.mark.parametrize(
    "name, overrides, expected",
    [
        # tiny with D=9, worked by hand (W=64, L=2, H=128, M=896): in_proj 640, time MLP 20608,
        # audio encoder 47936, 2 blocks x 33216, AdaLN 58240 + 57344, out 585
        ("tiny", {}, 251785),
        ("small", {}, None),
        ("small", {"pos_encoding": "learned", "audio_kernel": 3, "mlp_ratio": 2.5, "max_len": 90}, None),
    ],
)
def test_param_count_matches_the_layer_shapes(name: str, overrides: dict, expected: int | None) -> None:
    cfg = preset_config(name, D, **overrides)
    by_hand = _params_by_hand(cfg)
    if expected is not None:
        assert by_hand == expected
    assert count_params(DiT(cfg)) == by_hand


def _controlnet_params_by_hand(cfg: DiTConfig, text_dim: int, text_modulation: bool, text_aux: bool) -> int:
    """The ControlNet's count from its layer shapes (proact/motion/controlnet.py): the base, a
    copy of the blocks and of their AdaLN rows, the text adapter (input Linear, learned queries,
    2 pre-norm decoder layers with self- and cross-attention, a LayerNorm, the zero projection),
    the optional text modulation and text_aux head, one zero link per block."""
    W, D, L = cfg.width, cfg.motion_dim, cfg.depth
    H = int(round(W * cfg.mlp_ratio))
    n = 6 * W * L

    def lin(i: int, o: int, bias: bool = True) -> int:
        return i * o + (o if bias else 0)

    block = lin(W, 3 * W) + lin(W, W) + lin(W, H) + lin(H, W)
    attn = lin(W, 3 * W) + lin(W, W)  # nn.MultiheadAttention: in_proj + out_proj
    decoder_layer = 2 * attn + lin(W, H) + lin(H, W) + 3 * 2 * W
    adapter = lin(text_dim, W) + cfg.max_len * W + 2 * decoder_layer + 2 * W + lin(W, W)
    extra = (lin(W, n) if text_modulation else 0) + (lin(W, D) if text_aux else 0)
    return (
        _params_by_hand(cfg) + L * block + lin(W, n) + lin(W, n, bias=False) + adapter + extra + L * lin(W, W)
    )


RELEASED_AUDIO, RELEASED_CONTROLNET = 46.56e6, 99.81e6  # ProAct-Official 6b3affcc, counted by running it


@pytest.mark.parametrize("motion_dim", [31, 75])  # the release's 31 values, proact's 23-joint layout
def test_paper_preset_has_the_released_models_size(motion_dim):
    """Issue 28: `paper` is the authors' released size within 1 %, the backbone alone and with
    the text ControlNet as model=controlnet_paper builds it (text_modulation off)."""
    from proact.core.constants import TEXT_DIM
    from proact.motion.controlnet import ControlNetDiT

    cfg = preset_config("paper", motion_dim)
    n_audio = _params_by_hand(cfg)
    n_cn = _controlnet_params_by_hand(cfg, TEXT_DIM, text_modulation=False, text_aux=True)
    assert abs(n_audio / RELEASED_AUDIO - 1) < 0.01, n_audio
    assert abs(n_cn / RELEASED_CONTROLNET - 1) < 0.01, n_cn
    with torch.device("meta"):
        base = DiT(cfg)
        assert count_params(base) == n_audio
        assert count_params(ControlNetDiT(base, TEXT_DIM, text_modulation=False, text_aux=True)) == n_cn
        # with the AdaLN text path (the `controlnet` default) it is 10 % over: why controlnet_paper turns it off
        full = count_params(ControlNetDiT(base, TEXT_DIM))
    assert full == _controlnet_params_by_hand(cfg, TEXT_DIM, text_modulation=True, text_aux=False)
    assert full / RELEASED_CONTROLNET - 1 > 0.05


def test_presets_and_size_report(capsys):
    # issue 28: `paper` is now the released model's size; the 6 x 1280 model is `w1280`
    assert (PRESETS["paper"]["width"], PRESETS["paper"]["depth"], PRESETS["paper"]["heads"]) == (512, 6, 8)
    assert (
        PRESETS["w1280"]["width"] == 1280
        and PRESETS["w1280"]["depth"] == 6
        and PRESETS["w1280"]["heads"] == 8
    )
    rows = {r["preset"]: r for r in size_table(75, 150, 50)}
    for name in PRESETS:  # the size report's figure is the architecture's, not a second count
        assert rows[name]["params"] == _params_by_hand(preset_config(name, 75)), name
    # the concatenated (time || audio) AdaLN doubles the modulation input of a textbook DiT:
    # 6 blocks x (12 + 12) x 1280^2 = 236 M in the blocks
    assert 230e6 < rows["w1280"]["params"] < 270e6
    assert 40 < rows["w1280"]["gflops_forward"] < 70
    assert 46.1e6 < rows["paper"]["params"] < 47.1e6
    main(["--frames", "60"])
    out = capsys.readouterr().out
    assert "paper" in out and "w1280" in out and "small" in out and "GFLOPs" in out


def test_prepared_grid_path_equals_plain_calls_and_cache_follows_weights():
    from proact.motion.diffusion import ddim_sample
    from proact.motion.flow import euler_sample

    m = _tiny()
    _randomise(m)
    x0, _, a = _inputs()
    prefix = torch.randn(2, 4, D)
    plain = lambda x, t, prefix_len=None: m(x, t, a, prefix_len=prefix_len)  # noqa: E731
    with torch.inference_mode():
        for clamp in ("clean", "path"):
            fast = euler_sample(m.velocity_fn(a), x0, steps=6, prefix=prefix, clamp=clamp)
            ref = euler_sample(plain, x0, steps=6, prefix=prefix, clamp=clamp)
            torch.testing.assert_close(fast, ref, rtol=1e-3, atol=1e-3)
        torch.testing.assert_close(
            ddim_sample(m.velocity_fn(a), x0, steps=5, prefix=prefix),
            ddim_sample(plain, x0, steps=5, prefix=prefix),
            rtol=1e-3,
            atol=1e-3,
        )
        before = euler_sample(m.velocity_fn(a), x0, steps=3)
    with torch.no_grad():
        m.mod_t.bias.add_(0.5)  # a weight update must invalidate the cached time table
    with torch.inference_mode():
        after = euler_sample(m.velocity_fn(a), x0, steps=3)
        torch.testing.assert_close(after, euler_sample(plain, x0, steps=3), rtol=1e-3, atol=1e-3)
    assert not torch.allclose(before, after)


def test_isolated_prefix_does_not_see_noisy_frames():
    m = _tiny()
    _randomise(m)
    x, t, a = _inputs()
    x2 = x.clone()
    x2[:, 5:] += 1.0
    out, out2 = m(x, t, a, prefix_len=5), m(x2, t, a, prefix_len=5)
    torch.testing.assert_close(out[:, :5], out2[:, :5], rtol=1e-5, atol=1e-5)  # prefix: unaffected
    assert not torch.allclose(out[:, 5:], out2[:, 5:])  # the noisy frames do see the prefix
    full = _tiny(prefix_attention="full")
    full.load_state_dict(m.state_dict())
    assert not torch.allclose(full(x, t, a, prefix_len=5)[:, :5], full(x2, t, a, prefix_len=5)[:, :5])
    # per-sample prefix lengths build per-sample masks
    both = m(x, t, a, prefix_len=torch.tensor([5, 2]))
    torch.testing.assert_close(both[0], out[0], rtol=1e-5, atol=1e-5)
