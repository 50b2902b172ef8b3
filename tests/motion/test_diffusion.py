"""DDIM baseline: analytic oracle, schedules, loss targets, prefix clamp, and the shared backbone."""

from __future__ import annotations

import math

import pytest
import torch

from proact.errors import ConfigError
from proact.motion.diffusion import alphas_cumprod, ddim_sample, ddim_timesteps, ddpm_loss, model_time
from proact.motion.dit import DiT, DiTConfig

pytestmark = pytest.mark.usefixtures("one_torch_thread")

T_STEPS = 1000


def _abar_at(tau):
    abar = alphas_cumprod(T_STEPS, "cosine")
    s = torch.round((1 - tau.double()) * T_STEPS).long()
    return abar[s][:, None, None]  # float64: the oracle must not add rounding error


def _oracle(y, prediction):
    """Exact predictor for a point-mass data distribution at y."""

    def f(x, tau, prefix_len=None):
        a = _abar_at(tau)
        eps = (x - a.sqrt() * y) / (1 - a).sqrt()
        return eps if prediction == "epsilon" else a.sqrt() * eps - (1 - a).sqrt() * y

    return f


@pytest.mark.parametrize("prediction", ["epsilon", "v"])
@pytest.mark.parametrize("steps", [1, 10, 200])
def test_ddim_lands_on_point_mass(prediction, steps):
    g = torch.Generator().manual_seed(0)
    y = torch.randn(2, 6, 3, generator=g, dtype=torch.float64)
    xT = torch.randn(2, 6, 3, generator=g, dtype=torch.float64)
    out = ddim_sample(_oracle(y, prediction), xT, steps=steps, prediction=prediction)
    torch.testing.assert_close(out, y, rtol=1e-6, atol=1e-6)


def test_schedules_are_monotone_and_bounded():
    for kind in ("cosine", "linear"):
        a = alphas_cumprod(T_STEPS, kind)
        assert a.shape == (T_STEPS,) and torch.all(a[1:] < a[:-1])
        assert a[0] > 0.99 and a[-1] < 0.01
    grid = ddim_timesteps(200, T_STEPS)
    assert len(grid) == 200 == len(set(grid)) and grid[0] == 999 and grid[-1] == 0
    assert model_time(torch.tensor([0, 999]), T_STEPS).tolist() == pytest.approx([1.0, 0.001], rel=1e-4)
    with pytest.raises(ConfigError, match="schedule"):
        alphas_cumprod(10, "sigmoid")
    with pytest.raises(ConfigError, match="steps"):
        ddim_timesteps(0, 10)


def test_loss_targets_and_prefix_mask():
    g = torch.Generator().manual_seed(1)
    x1 = torch.randn(2, 8, 3, generator=g)
    noise = torch.randn(2, 8, 3, generator=g)
    s = torch.tensor([10, 700])
    abar = alphas_cumprod(T_STEPS, "cosine")[s].float()[:, None, None]
    seen = {}

    def eps_oracle(xs, tau, prefix_len=None):
        seen["xs"], seen["tau"], seen["pl"] = xs, tau, prefix_len
        return noise + 50.0 * (torch.arange(8) < 3)[None, :, None]

    loss = ddpm_loss(eps_oracle, x1, prefix_len=3, s=s, noise=noise)
    assert loss.item() == pytest.approx(0.0, abs=1e-10)
    assert torch.equal(seen["xs"][:, :3], x1[:, :3]) and seen["pl"].tolist() == [3, 3]
    torch.testing.assert_close(seen["xs"][:, 3:], (abar.sqrt() * x1 + (1 - abar).sqrt() * noise)[:, 3:])
    torch.testing.assert_close(seen["tau"], torch.tensor([0.99, 0.3]))
    v_target = abar.sqrt() * noise - (1 - abar).sqrt() * x1
    v_loss = ddpm_loss(lambda xs, tau, prefix_len=None: v_target, x1, s=s, noise=noise, prediction="v")
    assert v_loss.item() == pytest.approx(0.0, abs=1e-10)
    with pytest.raises(ConfigError, match="prediction"):
        ddpm_loss(eps_oracle, x1, prediction="x0")


@pytest.mark.parametrize("clamp", ["clean", "path"])
def test_prefix_clamp_exact(clamp):
    g = torch.Generator().manual_seed(2)
    xT = torch.randn(1, 9, 2, generator=g)
    prefix = torch.randn(1, 4, 2, generator=g)
    seen = []

    def f(x, tau, prefix_len=None):
        seen.append((x[:, :4].clone(), float(tau[0]), prefix_len))
        return torch.zeros_like(x)

    out = ddim_sample(f, xT, steps=5, prefix=prefix, clamp=clamp)
    assert torch.equal(out[:, :4], prefix) and len(seen) == 5
    abar = alphas_cumprod(T_STEPS, "cosine")
    for (xp, _tau, pl), s in zip(seen, ddim_timesteps(5, T_STEPS), strict=False):
        if clamp == "clean":
            assert torch.equal(xp, prefix) and pl == 4
        else:
            a = float(abar[s])
            torch.testing.assert_close(xp, math.sqrt(a) * prefix + math.sqrt(1 - a) * xT[:, :4])


def test_same_backbone_trains_and_samples():
    torch.manual_seed(0)
    net = DiT(DiTConfig(motion_dim=5, width=32, depth=1, heads=2, mlp_ratio=2.0, max_len=20))
    audio = torch.randn(2, 12, 362)
    x1 = torch.randn(2, 12, 5)
    opt = torch.optim.SGD(net.parameters(), lr=0.05)
    loss = ddpm_loss(net, x1, audio, prefix_len=torch.tensor([0, 4]))
    loss.backward()
    opt.step()
    out = ddim_sample(net.velocity_fn(audio), torch.randn(2, 12, 5), steps=4, prefix=x1[:, :4])
    assert out.shape == x1.shape and torch.isfinite(out).all() and torch.equal(out[:, :4], x1[:, :4])
