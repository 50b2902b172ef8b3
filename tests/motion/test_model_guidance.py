"""Model guidance: the shift, its gate, and that training with it learns the guided field."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from proact.errors import ConfigError
from proact.motion.flow import cfm_loss
from proact.motion.model_guidance import check_model_guidance, model_guidance_shift


class _Toy(nn.Module):
    """v(x, t | c) for 1-D motion frames; ``c`` (B,) in {-1, 0, +1}, 0 = the null condition."""

    def __init__(self) -> None:
        super().__init__()
        self.mlp = nn.Sequential(nn.Linear(5, 64), nn.SiLU(), nn.Linear(64, 64), nn.SiLU(), nn.Linear(64, 1))

    def forward(self, x: torch.Tensor, t: torch.Tensor, *, c: torch.Tensor) -> torch.Tensor:
        B, T, _ = x.shape
        cond = torch.stack([c == -1, c == 0, c == 1], -1).float()[:, None].expand(B, T, 3)
        return self.mlp(torch.cat([x, t[:, None, None].expand(B, T, 1), cond], -1))


def test_check_model_guidance_rejects_bad_values():
    assert check_model_guidance(1.0, 1.0) == (1.0, 1.0)
    with pytest.raises(ConfigError, match="model_guidance must be >= 1"):
        check_model_guidance(0.5, 0.3)
    with pytest.raises(ConfigError, match="model_guidance_until"):
        check_model_guidance(2.0, 0.0)


def test_shift_is_lambda_times_the_gap_on_gated_samples_only():
    def v_fn(x, t, *, c):
        return x + c[:, None, None]

    x = torch.zeros(4, 3, 1)
    t = torch.tensor([0.1, 0.1, 0.5, 0.1])
    kept = torch.tensor([True, False, True, True])
    c = torch.tensor([1.0, 1.0, 1.0, -2.0])
    shift = model_guidance_shift(v_fn, (), {"c": torch.zeros(4)}, kept, weight=4.0, until=0.3)
    got = shift(x, t, {"c": c}, v_fn(x, t, c=c))
    lam = 1 - 1 / 4
    # sample 1 dropped its condition, sample 2 is past `until`: both keep the plain target
    assert torch.allclose(got[:, 0, 0], torch.tensor([lam * 1.0, 0.0, 0.0, lam * -2.0]))


def test_training_with_model_guidance_learns_the_guided_velocity():
    """x1 = c (+-1) or, without the condition, either; at t = 0 the flow target's mean is
    E[x1 | c] - x0, so the plain conditional velocity is c - x0 and the guided one at scale w
    v_null + w (c - x0 - v_null). Trained with the shift, the plain call must give that."""
    torch.manual_seed(0)
    w = 3.0
    net = _Toy()
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)
    for _ in range(600):
        c = torch.randint(0, 2, (256,)).float() * 2 - 1
        x1 = c[:, None, None].expand(256, 2, 1).clone()
        drop = torch.rand(256) < 0.3
        cond = torch.where(drop, torch.zeros_like(c), c)
        t = torch.rand(256) * 0.2
        shift = model_guidance_shift(net, (), {"c": torch.zeros(256)}, ~drop, weight=w, until=0.3)
        loss = cfm_loss(net, x1, t=t, c=cond, target_shift=shift)
        opt.zero_grad()
        loss.backward()
        opt.step()
    x0 = torch.linspace(-1.5, 1.5, 7)[:, None, None].expand(7, 2, 1)
    with torch.no_grad():
        t0 = torch.zeros(7)
        v_plus = net(x0, t0, c=torch.ones(7))[:, 0, 0]
        v_null = net(x0, t0, c=torch.zeros(7))[:, 0, 0]
        v_minus = net(x0, t0, c=-torch.ones(7))[:, 0, 0]
    x = x0[:, 0, 0]
    # the guided combination of the net's own null velocity and E[u | c] = c - x0 (plain
    # training gives v = c - x0, at least 1.6 away from it on this grid)
    assert torch.allclose(v_plus, v_null + w * (1 - x - v_null), atol=0.3), v_plus - v_null
    assert torch.allclose(v_minus, v_null + w * (-1 - x - v_null), atol=0.3), v_minus - v_null
