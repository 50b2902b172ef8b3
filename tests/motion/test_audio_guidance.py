"""Classifier-free guidance on the audio: the batch-of-2 velocity against separate calls, the
unguided steps, the streaming generator, and the defaults a checkpoint carries."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from proact.errors import ConfigError
from proact.motion.audio_guidance import AudioGuidedVelocity, check_audio_guidance, sampling_defaults
from proact.motion.dit import DiT, DiTConfig
from proact.motion.flow import euler_sample
from proact.motion.streaming import StreamingGenerator

pytestmark = pytest.mark.usefixtures("one_torch_thread")

D, A, T, L = 7, 362, 12, 4


def _net(seed=0) -> DiT:
    torch.manual_seed(seed)
    net = DiT(DiTConfig(motion_dim=D, width=32, depth=2, heads=4, mlp_ratio=2.0, max_len=40, audio_kernel=3))
    g = torch.Generator().manual_seed(seed + 1)
    with torch.no_grad():  # non-zero everywhere (AdaLN-Zero starts at zero), as after training
        for p in net.parameters():
            p.copy_(torch.randn(p.shape, generator=g) * 0.2)
    return net.eval()


def _audio(seed=0, B=1):
    return torch.randn(B, T, A, generator=torch.Generator().manual_seed(seed))


@torch.no_grad()
def test_a_guided_step_is_the_null_velocity_plus_w_times_the_audio_difference():
    net, a = _net(), _audio()
    x = torch.randn(1, T, D, generator=torch.Generator().manual_seed(3))
    prefix = torch.randn(1, L, D, generator=torch.Generator().manual_seed(4))
    x[:, :L] = prefix
    ts = torch.linspace(0, 1, 11)[:-1]
    guided = AudioGuidedVelocity(net.velocity_fn, a, weight=2.5, until=0.35)
    guided.bind_grid(ts, L, key=("euler", 10), prefix=prefix, times=ts.tolist())
    for k, t in enumerate(ts.tolist()):
        tt = torch.full((1,), t)
        vc = net(x, tt, a, prefix_len=L)
        vu = net(x, tt, torch.zeros_like(a), prefix_len=L)
        want = vu + 2.5 * (vc - vu) if t < 0.35 else vc
        got = guided.step(x, k)
        torch.testing.assert_close(got[:, L:], want[:, L:], rtol=1e-3, atol=1e-4)
        # the call interface (no grid) is the same function
        torch.testing.assert_close(guided(x, tt, prefix_len=L)[:, L:], want[:, L:], rtol=1e-3, atol=1e-4)
    assert (vc - vu).abs().max() > 1e-3  # the audio moves the velocity: the check has something to see
    # a batch whose samples sit on both sides of `until`: each gets its own rule
    a2, x2 = _audio(1, B=2), torch.randn(2, T, D, generator=torch.Generator().manual_seed(6))
    t2 = torch.tensor([0.1, 0.6])
    both = AudioGuidedVelocity(net.velocity_fn, a2, weight=2.5, until=0.35)(x2, t2)
    vc, vu = net(x2, t2, a2), net(x2, t2, torch.zeros_like(a2))
    torch.testing.assert_close(both[0], (vu + 2.5 * (vc - vu))[0], rtol=1e-3, atol=1e-4)
    torch.testing.assert_close(both[1], vc[1], rtol=1e-3, atol=1e-4)


@torch.no_grad()
def test_weight_one_is_the_plain_sampler_and_guidance_changes_the_motion():
    net, a = _net(), _audio()
    x0 = torch.randn(1, T, D, generator=torch.Generator().manual_seed(5))
    plain = euler_sample(net.velocity_fn(a), x0.clone(), steps=8)
    one = euler_sample(AudioGuidedVelocity(net.velocity_fn, a, 1.0, 1.0), x0.clone(), steps=8)
    two = euler_sample(AudioGuidedVelocity(net.velocity_fn, a, 2.0, 0.5), x0.clone(), steps=8)
    torch.testing.assert_close(one, plain, rtol=1e-3, atol=1e-4)
    assert (two - plain).abs().max() > 1e-2


def test_bad_weights_and_unknown_sampling_keys_are_refused():
    for w, until in ((0.0, 0.5), (-1.0, 0.5), (2.0, 0.0), (2.0, 1.5)):
        with pytest.raises(ConfigError, match="audio_guidance"):
            check_audio_guidance(w, until)
    with pytest.raises(ConfigError, match="unknown keys"):
        sampling_defaults({"audio_guidence": 2.0})
    assert sampling_defaults(None) == {}
    assert sampling_defaults({"audio_guidance": 2}) == {
        "audio_guidance": 2.0,
        "audio_guidance_until": 1.0,
        "seam_blend": 0,
    }


def test_the_streaming_generator_guides_chunks_without_intention_deterministically():
    net = _net()
    rng = np.random.default_rng(0)
    feats = rng.standard_normal((2, 3 * 6, 181)).astype(np.float32)

    def run(**kw):
        gen = StreamingGenerator(net, window=10, overlap=4, steps=6, seed=1, **kw)
        return gen.generate(feats[0], feats[1])

    plain, guided = run(), run(audio_guidance=2.0, audio_guidance_until=0.5)
    assert guided.shape == plain.shape == (18, D)
    assert np.abs(guided - plain).max() > 1e-3
    np.testing.assert_array_equal(run(audio_guidance=2.0, audio_guidance_until=0.5), guided)
    with pytest.raises(ConfigError, match="audio_guidance_until"):
        run(audio_guidance=2.0, audio_guidance_until=0.0)
