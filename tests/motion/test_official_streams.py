"""experiments/speed/official_streams.py (issue 28 item 3): the release's server loop and
proact's StreamingGenerator on the same weights. Where their semantics coincide (the first
150-frame window: no cached frames, the same noise) they must give the same motion, up to the
release's Gaussian smoothing; after it the cached frames are handled differently."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import torch

from proact.motion.official import OfficialConfig, build_official_net
from proact.motion.official.sampler import gaussian_smooth
from proact.motion.streaming import StreamStats

REPO = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location(
    "official_streams", REPO / "experiments" / "speed" / "official_streams.py"
)
assert spec is not None and spec.loader is not None
streams = importlib.util.module_from_spec(spec)
spec.loader.exec_module(streams)


def _net():
    cfg = OfficialConfig(width=32, motion_dim=6, time_dim=16, max_len=150, depth=2, stream_dim=181, heads=4)
    torch.manual_seed(0)
    net = build_official_net(cfg.to_dict(), flow=True, state=1).eval()
    with torch.no_grad():
        for p in net.parameters():
            p.copy_(torch.randn_like(p) * 0.2)
    return net


def test_the_two_paths_agree_on_the_first_window_and_part_after_it():
    net, stats = _net(), StreamStats.identity(6)
    rng = np.random.default_rng(0)
    a, u = (
        rng.standard_normal((240, 181)).astype(np.float32),
        rng.standard_normal((240, 181)).astype(np.float32),
    )
    release = streams.release_path(net, stats, a, u, new=120, seed=0)["motion"]
    proact = streams.proact_path(net, None, stats, a, u, window=150, overlap=30, seed=0)["motion"]
    assert release.shape == proact.shape == (240, 6)
    # first window: both sample 150 frames from the same noise with nothing cached, and the
    # release smooths the whole window (9 taps) before returning its last 120 frames; proact
    # returns those 120 unsmoothed, so the first 4 (whose taps reach into the 30 not returned)
    # are left out
    smoothed = gaussian_smooth(torch.from_numpy(proact[:120])[None])[0].numpy()
    np.testing.assert_allclose(release[4:120], smoothed[4:], rtol=0, atol=1e-4)
    assert np.abs(release[120:] - proact[120:]).max() > 1e-2  # the cached frames' rules differ


def test_frame_difference_is_the_rms_in_std_units():
    a = np.zeros((10, 4), np.float32)
    b = np.tile(np.array([1.0, 2.0, 0.0, 0.0], np.float32), (12, 1))
    d = streams.frame_difference(a, b, std=np.array([1.0, 2.0, 1.0, 1.0], np.float32))
    assert d["frames"] == 10 and np.isclose(d["median"], np.sqrt(0.5)) and np.isclose(d["p95"], np.sqrt(0.5))
