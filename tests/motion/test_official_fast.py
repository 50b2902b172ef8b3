"""The released network's prepared velocity (proact/motion/official/fast.py, issue 28's speed
target): per-window work done once and block modulations reused across overlapping windows,
held against the plain forward at every call (``OfficialFlowNet.prepared = False``)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from proact.errors import ConfigError
from proact.motion.flow import euler_sample
from proact.motion.official import OfficialConfig, build_official_net
from proact.motion.official.fast import _TailCache
from proact.motion.streaming import StreamingGenerator


def _net(depth: int = 2):
    cfg = OfficialConfig(
        width=32, motion_dim=7, time_dim=16, max_len=40, depth=depth, stream_dim=181, heads=4
    )
    torch.manual_seed(0)
    net = build_official_net(cfg.to_dict(), flow=True, state=2).eval()
    with torch.no_grad():  # non-zero everywhere, the zero-initialised paths included
        for p in net.parameters():
            p.copy_(torch.randn_like(p) * 0.3)
    return net


def _streams(frames: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return (
        rng.standard_normal((frames, 181)).astype(np.float32),
        rng.standard_normal((frames, 181)).astype(np.float32),
    )


def _stream(net, a, u, prepared: bool, **kw) -> np.ndarray:
    net.prepared = prepared
    net.__dict__.pop("_official_tails", None)
    gen = StreamingGenerator(
        net, window=kw.pop("window", 24), overlap=kw.pop("overlap", 12), steps=6, seed=3, **kw
    )
    return gen.generate(a, u)


@pytest.mark.parametrize(
    "kw", [{}, {"initial": "rest"}, {"clamp": "path"}, {"window": 40, "overlap": 8}, {"group_rows": 30}]
)
def test_streaming_with_the_prepared_velocity_equals_the_plain_forward(kw, monkeypatch):
    """Six overlap-and-cache windows (four of them reusing the previous window's modulation
    rows; ``group_rows``: the batched modulations in groups of 2 steps, not all 6 at once):
    the motion equals the plain path's within 1e-5 (on this CPU: bit for bit)."""
    from proact.motion.official import fast

    kw = dict(kw)
    monkeypatch.setattr(fast, "GROUP_ROWS", kw.pop("group_rows", fast.GROUP_ROWS))
    net = _net()
    a, u = _streams(6 * 12 if "window" not in kw else 6 * 32)
    plain = _stream(net, a, u, False, **dict(kw))
    fast = _stream(net, a, u, True, **dict(kw))
    assert fast.shape == plain.shape and np.isfinite(fast).all()
    np.testing.assert_allclose(fast, plain, rtol=0, atol=1e-5)
    if kw.get("clamp") != "path":  # with a clean prefix the tail cache ran and is complete
        (tail,) = net.__dict__["_official_tails"].values()
        assert tail.complete


def test_the_reused_rows_are_read_and_a_different_stream_is_not_given_them():
    """Planting a wrong value in the cached rows changes the next window (so they are used);
    a new stream whose audio does not continue the cached one ignores them."""
    net = _net()
    a, u = _streams(48)
    net.prepared = True
    gen = StreamingGenerator(net, window=24, overlap=12, steps=6, seed=3)
    for i in range(3):
        gen.step(a[12 * i : 12 * (i + 1)], u[12 * i : 12 * (i + 1)])
    state = (gen._gen.get_state(), gen._audio_hist.clone(), gen._cache.clone())
    ((slot, tail),) = net.__dict__["_official_tails"].items()
    assert tail.complete
    saved = (tail.key, tail.audio_tail.clone(), tail.mods.clone())
    clean = gen.step(a[36:48], u[36:48])
    gen._gen.set_state(state[0])
    gen._audio_hist, gen._cache = state[1], state[2]
    with torch.inference_mode():
        net.__dict__["_official_tails"][slot] = _TailCache(saved[0], saved[1], saved[2] + 1.0, complete=True)
    planted = gen.step(a[36:48], u[36:48])
    assert np.abs(planted - clean).max() > 1e-3

    b, v = _streams(48, seed=1)  # the cache now holds stream a's rows
    other = StreamingGenerator(net, window=24, overlap=12, steps=6, seed=3).generate(b, v)
    np.testing.assert_allclose(other, _stream(net, b, v, False), rtol=0, atol=1e-5)


def test_single_calls_batches_and_out_of_order_steps_equal_the_plain_forward():
    net = _net()
    x, audio = torch.randn(3, 20, 7), torch.randn(3, 20, 362)
    with torch.no_grad():
        fn = net.velocity_fn(audio)
        for t in (0.0, 0.37, torch.tensor([0.1, 0.5, 0.9])):
            torch.testing.assert_close(fn(x, t), net(x, t, audio), rtol=0, atol=1e-6)
        one = audio[:1]
        prefix = torch.randn(1, 8, 7)
        ref = euler_sample(lambda y, t, prefix_len=None: net(y, t, one), x[:1], steps=5, prefix=prefix)
        torch.testing.assert_close(
            euler_sample(net.velocity_fn(one), x[:1], steps=5, prefix=prefix), ref, rtol=0, atol=1e-5
        )
        fn = net.velocity_fn(one)
        fn.bind_grid(torch.arange(5) / 5, 8)
        fn.step(x[:1], 0)
        v2 = fn.step(x[:1], 2)  # skipped a step: the tail store is dropped, the maths unchanged
        assert fn.store is None and not net.__dict__["_official_tails"]
        ref2 = net(x[:1], torch.tensor([0.4]), one)
        torch.testing.assert_close(v2[:, 8:], ref2[:, 8:], rtol=0, atol=1e-6)
        assert (v2[:, :8] == 0).all()  # the clamped prefix gets no velocity
    with pytest.raises(ConfigError, match="audio must be"):
        net.velocity_fn(torch.randn(1, 50, 362))
    with pytest.raises(ConfigError, match="does not match"):
        net.velocity_fn(audio)(x[:, :10], 0.5)
