"""ControlNet contract: exact base at init and without text; the base never changes in training."""

from __future__ import annotations

import pytest
import torch

from proact.errors import ConfigError
from proact.motion.controlnet import ControlNetDiT
from proact.motion.dit import DiT, DiTConfig
from proact.motion.flow import cfm_loss, euler_sample

pytestmark = pytest.mark.usefixtures("one_torch_thread")

D, A, E = 7, 362, 16


def _trained_looking_base(seed=0) -> DiT:
    torch.manual_seed(seed)
    base = DiT(DiTConfig(motion_dim=D, width=32, depth=2, heads=4, mlp_ratio=2.0, max_len=40))
    g = torch.Generator().manual_seed(seed + 1)
    with torch.no_grad():  # non-zero weights everywhere, as after training
        for p in base.parameters():
            p.copy_(torch.randn(p.shape, generator=g) * 0.2)
    return base


def _inputs(B=2, T=10, L=5, seed=0):
    g = torch.Generator().manual_seed(seed)
    x, t, a = torch.randn(B, T, D, generator=g), torch.rand(B, generator=g), torch.randn(B, T, A, generator=g)
    text = torch.randn(B, L, E, generator=g)
    mask = torch.ones(B, L, dtype=torch.bool)
    mask[1, 3:] = False
    return x, t, a, text, mask


def test_equals_base_exactly_at_init_and_without_text():
    base = _trained_looking_base()
    cn = ControlNetDiT(base, E)
    x, t, a, text, mask = _inputs()
    ref = base(x, t, a, prefix_len=3)
    assert ref.abs().mean() > 1e-2
    assert torch.equal(cn(x, t, a, text, mask, prefix_len=3), ref)
    assert torch.equal(cn(x, t, a, None, prefix_len=3), ref)
    # the copy really is a copy: same blocks, same block modulation
    for b, c in zip(base.blocks, cn.blocks, strict=False):
        for pb, pc in zip(b.parameters(), c.parameters(), strict=False):
            assert torch.equal(pb, pc) and pb.data_ptr() != pc.data_ptr()
    # the prepared (once-per-chunk) path is the same function
    v = cn.velocity_fn(a, text, mask)
    assert torch.equal(v(x, t, prefix_len=3), ref)


def _train(cn: ControlNetDiT, steps=4):
    opt = torch.optim.Adam(cn.control_parameters(), lr=1e-2)
    g = torch.Generator().manual_seed(5)
    losses = []
    for _ in range(steps):
        x1, _, a, text, mask = _inputs(seed=int(torch.randint(0, 1000, (1,), generator=g)))
        loss = cfm_loss(cn, x1, a, prefix_len=torch.tensor([0, 2]), generator=g, text=text, text_mask=mask)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(loss.item())
    return losses


def test_base_never_changes_while_controlnet_trains():
    base = _trained_looking_base()
    before = {k: v.clone() for k, v in base.state_dict().items()}
    cn = ControlNetDiT(base, E)
    assert all(not p.requires_grad for p in base.parameters())
    links_before = [lin.weight.clone() for lin in cn.zero_links]
    cn.train()
    assert not base.training  # frozen base stays in eval mode
    _train(cn)
    for k, v in base.state_dict().items():
        assert torch.equal(v, before[k]), k
    # ...while the branch did learn: the links left zero and the output now differs from the base
    assert any(not torch.equal(b, lin.weight) for b, lin in zip(links_before, cn.zero_links, strict=False))
    x, t, a, text, mask = _inputs(seed=9)
    with torch.no_grad():
        assert not torch.allclose(cn(x, t, a, text, mask), base(x, t, a))
        assert torch.equal(cn(x, t, a, None), base(x, t, a))  # text off -> exactly the base


def test_text_changes_output_after_training_and_mask_is_respected():
    cn = ControlNetDiT(_trained_looking_base(), E)
    _train(cn, steps=3)
    x, t, a, text, mask = _inputs()
    with torch.no_grad():
        out = cn(x, t, a, text, mask)
        text2 = text.clone()
        text2[1, 3:] += 5.0  # only padded tokens of sample 1 change
        out2 = cn(x, t, a, text2, mask)
        torch.testing.assert_close(out2, out)
        text2[1, 0] += 5.0
        assert not torch.allclose(cn(x, t, a, text2, mask)[1], out[1])
        # control scale 0 switches the branch off exactly
        assert torch.equal(cn(x, t, a, text, mask, control_scale=0.0), cn.base(x, t, a))


def test_sampling_with_controlnet_and_bad_inputs():
    cn = ControlNetDiT(_trained_looking_base(), E)
    x0, _, a, text, mask = _inputs()
    out = euler_sample(cn.velocity_fn(a, text, mask), x0, steps=3, prefix=x0[:, :2] * 0 + 1.0)
    assert out.shape == x0.shape and torch.equal(out[:, :2], torch.ones(2, 2, D))
    with pytest.raises(ConfigError, match="text must be"):
        cn(x0, torch.zeros(2), a, text[..., :3], None)
    with pytest.raises(ConfigError, match="base must be a DiT"):
        ControlNetDiT(torch.nn.Linear(2, 2), E)


def test_unfrozen_variant_trains_the_base_too():
    base = _trained_looking_base()
    before = base.blocks[0].qkv.weight.clone()
    cn = ControlNetDiT(base, E, freeze_base=False)
    opt = torch.optim.SGD([p for p in cn.parameters() if p.requires_grad], lr=0.1)
    x1, _, a, text, mask = _inputs()
    cfm_loss(cn, x1, a, text=text, text_mask=mask).backward()
    opt.step()
    assert not torch.equal(before, base.blocks[0].qkv.weight)


def test_prepared_controlnet_grid_path_equals_plain_calls():
    cn = ControlNetDiT(_trained_looking_base(), E)
    _train(cn, steps=2)
    x0, _, a, text, mask = _inputs()
    prefix = torch.randn(2, 3, D)
    plain = lambda x, t, prefix_len=None: cn(x, t, a, text, mask, prefix_len=prefix_len)  # noqa: E731
    with torch.inference_mode():
        fast = euler_sample(cn.velocity_fn(a, text, mask), x0, steps=5, prefix=prefix)
        ref = euler_sample(plain, x0, steps=5, prefix=prefix)
        torch.testing.assert_close(fast, ref, rtol=1e-3, atol=1e-3)
        ctx = cn.encode_text(text, mask, x0.shape[1])
        again = euler_sample(cn.velocity_fn(a, text_ctx=ctx), x0, steps=5, prefix=prefix)
        torch.testing.assert_close(again, fast, rtol=0, atol=0)
        half = euler_sample(cn.velocity_fn(a, text_ctx=ctx, control_scale=0.5), x0, steps=4)
        ref = euler_sample(
            lambda x, t, prefix_len=None: cn(x, t, a, text, mask, prefix_len=prefix_len, control_scale=0.5),
            x0,
            steps=4,
        )
        torch.testing.assert_close(half, ref, rtol=1e-3, atol=1e-3)


def test_text_modulation_path_is_zero_at_init_learns_and_can_be_switched_off():
    x, t, a, text, mask = _inputs()
    plain = ControlNetDiT(_trained_looking_base(), E, text_modulation=False)
    assert plain.text_mod is None
    cn = ControlNetDiT(_trained_looking_base(), E)
    assert cn.text_mod is not None and cn.text_mod.weight.abs().sum() == 0
    with torch.no_grad():
        torch.testing.assert_close(cn(x, t, a, text, mask), cn.base(x, t, a), rtol=0, atol=0)
    _train(cn, steps=3)
    assert cn.text_mod.weight.abs().sum() > 0  # it trains with the rest of the control path
    # a state dict with the path does not load into a network without it (a clear key error)
    with pytest.raises(RuntimeError, match="text_mod"):
        plain.load_state_dict(cn.state_dict())


def test_control_until_runs_the_late_steps_on_the_base_alone():
    cn = ControlNetDiT(_trained_looking_base(), E)
    _train(cn, steps=2)
    x0, _, a, text, mask = _inputs()
    prefix = torch.randn(2, 3, D)
    ts = torch.arange(6, dtype=torch.float32) / 6  # an Euler grid: 0, 1/6, ..., 5/6
    with torch.inference_mode():
        ctx = cn.encode_text(text, mask, x0.shape[1])
        cut = cn.velocity_fn(a, text_ctx=ctx, control_until=0.5)
        full = cn.velocity_fn(a, text_ctx=ctx)
        base = cn.base.velocity_fn(a)
        for v in (cut, full, base):
            v.bind_grid(ts, 3, key=("euler", 6), prefix=prefix)
        x = torch.randn_like(x0)
        torch.testing.assert_close(cut.step(x, 1), full.step(x, 1), rtol=0, atol=0)  # t = 1/6: branch on
        torch.testing.assert_close(cut.step(x, 4), base.step(x, 4), rtol=0, atol=0)  # t = 2/3: base alone
        assert not torch.allclose(full.step(x, 4), base.step(x, 4))
        same = euler_sample(cn.velocity_fn(a, text_ctx=ctx, control_until=1.0), x0, steps=6, prefix=prefix)
        torch.testing.assert_close(
            same, euler_sample(cn.velocity_fn(a, text_ctx=ctx), x0, steps=6, prefix=prefix), rtol=0, atol=0
        )
    with pytest.raises(ConfigError, match="control_until"):
        cn.velocity_fn(a, text_ctx=ctx, control_until=0.0)


def test_guidance_extrapolates_from_the_empty_caption_until_guidance_until():
    cn = ControlNetDiT(_trained_looking_base(), E)
    _train(cn, steps=2)
    x0, _, a, text, mask = _inputs()
    null_text, null_mask = torch.randn(2, 2, E), torch.ones(2, 2, dtype=torch.bool)
    ts = torch.arange(6, dtype=torch.float32) / 6
    with torch.inference_mode():
        ctx, null = cn.encode_text(text, mask, x0.shape[1]), cn.encode_text(null_text, null_mask, x0.shape[1])
        g = cn.velocity_fn(a, text_ctx=ctx, guidance=3.0, null_ctx=null, guidance_until=0.5)
        vt, vn = cn.velocity_fn(a, text_ctx=ctx), cn.velocity_fn(a, text_ctx=null)
        for v in (g, vt, vn):
            v.bind_grid(ts, 0, key=("euler", 6))
        x = torch.randn_like(x0)
        torch.testing.assert_close(g.step(x, 1), vn.step(x, 1) + 3.0 * (vt.step(x, 1) - vn.step(x, 1)))
        torch.testing.assert_close(g.step(x, 4), vt.step(x, 4), rtol=0, atol=0)  # t = 2/3: unguided
        t = torch.full((2,), 0.2)
        plain = cn(x, t, a, null_text, null_mask) + 3.0 * (
            cn(x, t, a, text, mask) - cn(x, t, a, null_text, null_mask)
        )
        torch.testing.assert_close(g(x, t), plain, rtol=1e-4, atol=1e-4)
        assert cn.velocity_fn(a, text_ctx=ctx, guidance=1.0).__class__.__name__ == "PreparedControlVelocity"
    with pytest.raises(ConfigError, match="null_ctx"):
        cn.velocity_fn(a, text_ctx=ctx, guidance=2.0)
