"""Seam blending: the offset decays over k frames, the rest of a chunk is the sampler's."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from proact.errors import ConfigError
from proact.motion.audio_guidance import sampling_defaults
from proact.motion.dit import DiT, DiTConfig
from proact.motion.seam_blend import blend_seam, check_seam_blend
from proact.motion.streaming import StreamingGenerator, seam_metric

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def test_blend_continues_the_position_keeps_the_chunks_velocity_and_leaves_the_tail():
    g = torch.Generator().manual_seed(0)
    prefix = torch.cumsum(torch.randn(10, 5, generator=g) * 0.1, 0)
    new = torch.randn(30, 5, generator=g) + 3.0  # a chunk that starts far off
    out = blend_seam(prefix, new, 8)
    torch.testing.assert_close(out[0], 2 * prefix[-1] - prefix[-2])
    torch.testing.assert_close(out[1] - out[0], new[1] - new[0])
    torch.testing.assert_close(out[7:], new[7:])
    # C1 into the chunk: the offset falls monotonically to 0 and its last step is small
    off = (out - new)[:, 0] / (out - new)[0, 0]
    assert (off[1:7].diff() < 0).all() and off[6] < 0.15
    assert blend_seam(prefix, new, 0) is new and blend_seam(prefix[:1], new, 8) is new


def test_blend_lowers_the_boundary_jump_of_a_stepped_signal():
    t = np.linspace(0, 4 * np.pi, 90)
    chunks = [np.sin(t[i : i + 30])[:, None] + 0.5 * (i // 30) for i in (0, 30, 60)]
    raw = np.concatenate(chunks)
    blended = [torch.as_tensor(chunks[0])]
    for c in chunks[1:]:
        blended.append(blend_seam(blended[-1], torch.as_tensor(c), 8))
    smooth = torch.cat(blended).numpy()
    assert seam_metric(raw, chunk=30)["ratio_max"] > 5
    assert seam_metric(smooth, chunk=30)["ratio_max"] < 1
    # the blend's own frames are not a hiding place: counted as boundary, still well below raw
    assert seam_metric(smooth, chunk=30, halo=8)["ratio_max"] < 0.2 * seam_metric(raw, chunk=30)["ratio_max"]


def test_streaming_generator_blends_only_the_first_frames_after_a_prefix():
    torch.manual_seed(0)
    m = DiT(DiTConfig(motion_dim=6, width=32, depth=2, heads=4, mlp_ratio=2.0, max_len=64))
    rng = np.random.default_rng(0)
    a, u = rng.normal(size=(30, 181)).astype(np.float32), rng.normal(size=(30, 181)).astype(np.float32)
    plain = StreamingGenerator(m, window=20, overlap=10, steps=3).generate(a, u)
    blended = StreamingGenerator(m, window=20, overlap=10, steps=3, seam_blend=4).generate(a, u)
    np.testing.assert_array_equal(blended[:10], plain[:10])  # the first chunk has no prefix
    np.testing.assert_allclose(blended[14:20], plain[14:20], atol=1e-6)  # chunk 2 past the blend
    assert not np.allclose(blended[10:14], plain[10:14])
    np.testing.assert_allclose(blended[10], 2 * blended[9] - blended[8], atol=1e-5)
    np.testing.assert_allclose(blended[11] - blended[10], plain[11] - plain[10], atol=1e-5)


def test_seam_blend_is_checked_and_travels_as_a_sampling_default():
    assert check_seam_blend(8) == 8
    for bad in (-1, 2, 2.5, "x", None):
        with pytest.raises(ConfigError, match="seam_blend"):
            check_seam_blend(bad)
    assert (
        sampling_defaults({"audio_guidance": 2.0, "audio_guidance_until": 0.3, "seam_blend": 6})["seam_blend"]
        == 6
    )
    assert sampling_defaults({"audio_guidance": 2.0})["seam_blend"] == 0


def test_the_motion_report_names_the_blend_a_checkpoint_streamed_with():
    from proact.eval.motion.report import _guidance_note

    assert _guidance_note({"audio_guidance": 2.0, "audio_guidance_until": 0.3, "seam_blend": 6}) == (
        ", audio guidance 2 below t = 0.3, seam blend 6 frames"
    )
    assert _guidance_note({"audio_guidance": 1.0, "audio_guidance_until": 1.0, "seam_blend": 0}) == ""
    assert _guidance_note(None) == ""
