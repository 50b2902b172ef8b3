"""Analytic tests of the CondOT path, the CFM loss and the Euler sampler with prefix clamp."""

from __future__ import annotations

import math

import pytest
import torch

from proact.errors import ConfigError
from proact.motion.flow import cfm_loss, cond_ot_path, euler_sample

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _g(seed=0):
    return torch.Generator().manual_seed(seed)


def test_path_endpoints_and_target():
    x0, x1 = torch.randn(3, 5, 4, generator=_g()), torch.randn(3, 5, 4, generator=_g(1))
    xt, u = cond_ot_path(x0, x1, torch.zeros(3))
    assert torch.equal(xt, x0)
    xt, u = cond_ot_path(x0, x1, torch.ones(3))
    assert torch.equal(xt, x1) and torch.equal(u, x1 - x0)
    xt, _ = cond_ot_path(x0, x1, torch.full((3,), 0.25))
    torch.testing.assert_close(xt, 0.25 * x1 + 0.75 * x0)


def test_loss_zero_for_true_velocity_and_masks_prefix():
    x1 = torch.randn(2, 8, 3, generator=_g())
    x0 = torch.randn(2, 8, 3, generator=_g(1))
    t = torch.tensor([0.3, 0.8])
    seen = {}

    def oracle(xt, tt, prefix_len=None):
        seen["xt"], seen["pl"] = xt, prefix_len
        v = x1 - x0
        return v + 100.0 * (torch.arange(8) < 2)[None, :, None]  # wrong only on the prefix

    loss = cfm_loss(oracle, x1, prefix_len=2, t=t, x0=x0)
    assert loss.item() == pytest.approx(0.0, abs=1e-12)
    assert torch.equal(seen["xt"][:, :2], x1[:, :2])  # clean prefix
    torch.testing.assert_close(
        seen["xt"][:, 2:], (t[:, None, None] * x1 + (1 - t[:, None, None]) * x0)[:, 2:]
    )
    assert seen["pl"].tolist() == [2, 2]
    # with no prefix the prefix error counts: mean over (B, T, D) of 100^2 on 2 of 8 frames
    loss = cfm_loss(oracle, x1, t=t, x0=x0)
    assert loss.item() == pytest.approx(1e4 * 2 / 8, rel=1e-6)
    # a zero field costs the mean squared target over the supervised frames
    zero = lambda xt, tt, prefix_len=None: torch.zeros_like(xt)  # noqa: E731
    pl = torch.tensor([1, 3])
    loss = cfm_loss(zero, x1, prefix_len=pl, t=t, x0=x0)
    per = ((x1 - x0) ** 2).mean(-1)
    mask = torch.arange(8)[None, :] >= pl[:, None]
    assert loss.item() == pytest.approx((per * mask).sum().item() / mask.sum().item(), rel=1e-6)


def test_loss_passes_condition_through_and_rejects_bad_prefix():
    x1 = torch.randn(2, 6, 3)

    def fn(xt, t, audio, prefix_len=None, scale=1.0):
        assert audio.shape == (2, 6, 5) and scale == 2.0
        return torch.zeros_like(xt)

    cfm_loss(fn, x1, torch.zeros(2, 6, 5), scale=2.0)
    with pytest.raises(ConfigError, match="prefix_len"):
        cfm_loss(fn, x1, torch.zeros(2, 6, 5), prefix_len=6, scale=2.0)
    with pytest.raises(ConfigError, match="clamp"):
        cfm_loss(fn, x1, torch.zeros(2, 6, 5), clamp="soft", scale=2.0)


@pytest.mark.parametrize("steps", [1, 7, 50])
def test_euler_is_exact_for_gaussian_to_point_flow(steps):
    # the CondOT marginal field towards a single data point y is v = (y - x) / (1 - t); its
    # trajectories are straight lines, so Euler lands exactly on y for any step count
    y = torch.randn(2, 6, 3, generator=_g(3))
    x0 = torch.randn(2, 6, 3, generator=_g(4))
    v = lambda x, t, prefix_len=None: (y - x) / (1 - t)[:, None, None]  # noqa: E731
    torch.testing.assert_close(euler_sample(v, x0, steps=steps), y, rtol=1e-5, atol=1e-5)


def test_euler_linear_field_matches_closed_form():
    a, n = -1.3, 40
    x0 = torch.randn(1, 4, 2, dtype=torch.float64, generator=_g())
    out = euler_sample(lambda x, t, prefix_len=None: a * x, x0, steps=n)
    torch.testing.assert_close(out, x0 * (1 + a / n) ** n)  # the Euler recursion exactly
    assert (out - x0 * math.exp(a)).abs().max() < 0.05 * x0.abs().max()  # and close to the ODE
    const = euler_sample(lambda x, t, prefix_len=None: torch.full_like(x, 2.0), x0, steps=13)
    torch.testing.assert_close(const, x0 + 2.0)


@pytest.mark.parametrize("clamp", ["clean", "path"])
def test_prefix_clamp_exact_at_every_call_and_end(clamp):
    B, T, D, l, steps = 2, 10, 3, 4, 9
    x0 = torch.randn(B, T, D, generator=_g())
    prefix = torch.randn(B, l, D, generator=_g(1))
    calls = []

    def v(x, t, prefix_len=None):
        calls.append((x[:, :l].clone(), float(t[0]), prefix_len))
        return torch.randn(x.shape, generator=_g(len(calls)))

    out = euler_sample(v, x0, steps=steps, prefix=prefix, clamp=clamp)
    assert torch.equal(out[:, :l], prefix)
    assert len(calls) == steps
    for k, (xp, tk, pl) in enumerate(calls):
        assert tk == pytest.approx(k / steps)
        if clamp == "clean":
            assert torch.equal(xp, prefix) and pl == l
        else:
            torch.testing.assert_close(xp, (1 - tk) * x0[:, :l] + tk * prefix)
            assert pl is None


def test_sampler_rejects_bad_arguments():
    x0 = torch.zeros(1, 5, 2)
    v = lambda x, t, prefix_len=None: x  # noqa: E731
    with pytest.raises(ConfigError, match="steps"):
        euler_sample(v, x0, steps=0)
    with pytest.raises(ConfigError, match="prefix"):
        euler_sample(v, x0, prefix=torch.zeros(1, 5, 2))
    with pytest.raises(ConfigError, match="clamp"):
        euler_sample(v, x0, prefix=torch.zeros(1, 2, 2), clamp="x")


def test_smoothness_term_matches_the_frame_difference_of_the_clean_estimate():
    x1 = torch.randn(2, 7, 3, generator=_g())
    x0 = torch.randn(2, 7, 3, generator=_g(1))
    t = torch.tensor([0.3, 0.8])
    err = torch.randn(2, 7, 3, generator=_g(2))
    fn = lambda xt, tt, prefix_len=None: (x1 - x0) + err  # noqa: E731
    tb = t[:, None, None]
    x1_hat = tb * x1 + (1 - tb) * x0 + (1 - tb) * ((x1 - x0) + err)
    smooth_ref = (x1_hat.diff(dim=1) - x1.diff(dim=1)).pow(2).mean()
    flow_ref = err.pow(2).mean()
    loss, terms = cfm_loss(fn, x1, t=t, x0=x0, smooth_weight=2.0, return_terms=True)
    assert terms["flow"].item() == pytest.approx(flow_ref.item(), rel=1e-5)
    assert terms["smooth"].item() == pytest.approx(smooth_ref.item(), rel=1e-5)
    assert loss.item() == pytest.approx(flow_ref.item() + 2.0 * smooth_ref.item(), rel=1e-5)
    # weight 0 is the plain loss; the "v" space drops the (1 - t) factor
    assert cfm_loss(fn, x1, t=t, x0=x0).item() == pytest.approx(flow_ref.item(), rel=1e-5)
    _, terms = cfm_loss(fn, x1, t=t, x0=x0, smooth_weight=1.0, smooth_space="v", return_terms=True)
    assert terms["smooth"].item() == pytest.approx(err.diff(dim=1).pow(2).mean().item(), rel=1e-5)
    # a constant (low-frequency) error costs nothing in the smoothness term
    const = lambda xt, tt, prefix_len=None: (x1 - x0) + 0.5  # noqa: E731
    _, terms = cfm_loss(const, x1, t=t, x0=x0, smooth_weight=1.0, return_terms=True)
    assert terms["smooth"].item() == pytest.approx(0.0, abs=1e-10) and terms["flow"].item() > 0.2


def test_smoothness_term_treats_the_clamped_prefix_as_exact():
    x1 = torch.randn(2, 6, 3, generator=_g())
    x0 = torch.randn(2, 6, 3, generator=_g(1))
    t = torch.tensor([0.5, 0.5])
    # wrong by +1 on every frame: zero frame-difference error except at the prefix boundary
    fn = lambda xt, tt, prefix_len=None: (x1 - x0) + 1.0  # noqa: E731
    _, terms = cfm_loss(fn, x1, t=t, x0=x0, smooth_weight=1.0, return_terms=True)
    assert terms["smooth"].item() == pytest.approx(0.0, abs=1e-10)
    pl = torch.tensor([0, 2])
    _, terms = cfm_loss(fn, x1, t=t, x0=x0, prefix_len=pl, smooth_weight=1.0, return_terms=True)
    # sample 0: 5 pairs, all 0; sample 1: 4 pairs touch a supervised frame (1-2, 2-3, ...),
    # the boundary pair (1, 2) jumps by (1 - t) * 1 = 0.5 -> squared 0.25
    assert terms["smooth"].item() == pytest.approx(0.25 / 9, rel=1e-5)


def test_time_sampling_options():
    from proact.motion.flow import sample_flow_time

    t = sample_flow_time(20000, torch.device("cpu"), generator=_g())
    assert 0 <= t.min() and t.max() < 1 and abs(t.mean().item() - 0.5) < 0.01
    t = sample_flow_time(20000, torch.device("cpu"), "logit_normal", 1.0, 1.0, generator=_g())
    assert (
        0 < t.min()
        and t.max() < 1
        and t.median().item() == pytest.approx(torch.sigmoid(torch.tensor(1.0)).item(), abs=0.01)
    )
    with pytest.raises(ConfigError, match="time sampling"):
        sample_flow_time(4, torch.device("cpu"), "beta")
    with pytest.raises(ConfigError, match="smooth_space"):
        cfm_loss(lambda x, t, prefix_len=None: x, torch.randn(2, 4, 3), smooth_space="acc")


def test_time_sampling_uniform_mix_keeps_a_uniform_share():
    from proact.motion.flow import sample_flow_time

    t = sample_flow_time(
        40000, torch.device("cpu"), "logit_normal", -2.0, 1.0, generator=_g(), uniform_mix=0.5
    )
    # logit-normal(-2, 1) puts ~0.1 % above 0.8; half the samples uniform puts ~10 % there
    frac_high = (t > 0.8).float().mean().item()
    assert 0.09 < frac_high < 0.11
    assert 0.44 < (t < 0.2).float().mean().item() < 0.49  # 0.5 * 0.73 + 0.5 * 0.2
    with pytest.raises(ConfigError, match="uniform_mix"):
        sample_flow_time(4, torch.device("cpu"), "logit_normal", uniform_mix=1.5)


def test_boundary_weight_scales_the_first_frames_after_the_prefix():
    x1 = torch.randn(2, 6, 3, generator=_g())
    x0 = torch.randn(2, 6, 3, generator=_g(1))
    t = torch.tensor([0.5, 0.5])
    err = torch.zeros(2, 6, 3)
    err[1, 2] = 1.0  # sample 1 is wrong on its first generated frame only
    fn = lambda xt, tt, prefix_len=None: (x1 - x0) + err  # noqa: E731
    pl = torch.tensor([0, 2])
    plain = cfm_loss(fn, x1, t=t, x0=x0, prefix_len=pl)
    # supervised frames: 6 of sample 0, 4 of sample 1; one error of mean 1 over 10 weights
    assert plain.item() == pytest.approx(1 / 10, rel=1e-5)
    # frames 2, 3 of sample 1 weigh 4; sample 0 has no prefix, so no seam and weight 1
    weighted = cfm_loss(fn, x1, t=t, x0=x0, prefix_len=pl, boundary_weight=3.0, boundary_frames=2)
    assert weighted.item() == pytest.approx(4 / (6 + 2 * 4 + 2), rel=1e-5)
    # an error after the boundary frames is not up-weighted
    err.zero_()
    err[1, 5] = 1.0
    late = cfm_loss(fn, x1, t=t, x0=x0, prefix_len=pl, boundary_weight=3.0, boundary_frames=2)
    assert late.item() == pytest.approx(1 / 16, rel=1e-5)
