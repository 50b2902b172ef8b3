"""The static-buffer chunk runner (the CUDA-graph path of StreamingGenerator), run on the CPU:
bit for bit the plain eager path; host-free step masks; the compiled step in one graph."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from proact.errors import ConfigError
from proact.motion.controlnet import ControlNetDiT
from proact.motion.dit import DiT, DiTConfig, preset_config
from proact.motion.flow import euler_sample
from proact.motion.graph_runner import StaticChunkRunner, weights_fingerprint
from proact.motion.streaming import StreamingGenerator

pytestmark = pytest.mark.usefixtures("one_torch_thread")

D, TEXT_DIM = 6, 24


def _controlnet(prefix_attention: str = "isolated", seed: int = 0) -> ControlNetDiT:
    torch.manual_seed(seed)
    base = DiT(
        DiTConfig(
            motion_dim=D,
            width=32,
            depth=2,
            heads=4,
            mlp_ratio=2.0,
            max_len=64,
            prefix_attention=prefix_attention,
        )
    )
    cn = ControlNetDiT(base, TEXT_DIM)
    g = torch.Generator().manual_seed(seed + 1)
    with torch.no_grad():  # live weights everywhere (the zero-initialised paths too)
        for p in cn.parameters():
            p.copy_(torch.randn(p.shape, generator=g) * 0.1)
    return cn


class HashTokens:
    """Text features drawn from a generator seeded by the string: distinct captions give distinct
    contexts, the empty caption included. The runner sees only the context tensors."""

    calls = 0

    def encode(self, texts: list[str]) -> tuple[torch.Tensor, torch.Tensor]:
        self.calls += 1
        feats = [
            torch.randn(5, TEXT_DIM, generator=torch.Generator().manual_seed(sum(map(ord, t)) + len(t)))
            for t in texts
        ]
        return torch.stack(feats), torch.ones(len(texts), 5, dtype=torch.bool)


def _audio(T: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.normal(size=(T, 181)).astype(np.float32), rng.normal(size=(T, 181)).astype(np.float32)


INTENTIONS = {1: "The person waves the right hand.", 3: None, 4: "The person nods."}


@pytest.mark.parametrize("dtype", ["fp32", "bf16"])
@pytest.mark.parametrize("prefix_attention", ["isolated", "full"])
@pytest.mark.parametrize(
    "setting",
    [
        dict(),  # audio-only chunks, then ControlNet chunks
        dict(guidance=2.5, guidance_until=0.4, control_until=0.7),  # guided: step masks mid-chunk
        dict(control_ramp_chunks=3),  # residual scale 1/3, 2/3: the scale buffer changes per chunk
        dict(initial="rest"),  # the first chunk with a prefix
        dict(window=30, overlap=20),  # the prefix grows 10 -> 20 frames: a variant per length
    ],
)
def test_static_buffer_runner_equals_plain_eager_bit_for_bit(dtype, prefix_attention, setting):
    cfg = {"window": 20, "overlap": 10, "steps": 6, **setting}
    a, u = _audio(150)
    plain = StreamingGenerator(
        _controlnet(prefix_attention), text_encoder=HashTokens(), dtype=dtype, graphs=False, **cfg
    )
    static = StreamingGenerator(
        _controlnet(prefix_attention), text_encoder=HashTokens(), dtype=dtype, graphs=True, **cfg
    )
    assert static._runner is not None and plain._runner is None
    ref = plain.generate(a, u, INTENTIONS)
    out = static.generate(a, u, INTENTIONS)
    assert torch.equal(torch.from_numpy(out), torch.from_numpy(ref))
    # every chunk went through the runner's buffers: the first chunk, audio-only, ControlNet
    # (and guided) variants each got their own
    kinds = {k[0] for k in static._runner.variants}
    assert kinds == {"audio", "guided" if "guidance" in setting else "control"}
    assert static._runner.builds == 0  # the CPU never captures


def test_runner_reuses_buffers_and_drops_variants_when_weights_change():
    calls: list[int] = []

    def body(x, s):
        calls.append(x.data_ptr())
        return x * s

    lin = torch.nn.Linear(2, 2)
    r = StaticChunkRunner(body, "cpu", capture=False, fingerprint=lambda: weights_fingerprint(lin))
    x1, x2 = torch.ones(3), torch.full((3,), 2.0)
    assert torch.equal(r.run("k", dict(x=x1, s=0.5)), torch.full((3,), 0.5))
    assert torch.equal(r.run("k", dict(x=x2, s=3.0)), torch.full((3,), 6.0))  # copy_ / fill_
    assert calls[0] == calls[1] and calls[0] not in (x1.data_ptr(), x2.data_ptr())  # a static buffer
    r.run("k", dict(x=torch.ones(4), s=1.0))  # another shape: another variant
    assert len(r.variants) == 2
    with torch.no_grad():
        lin.weight.add_(1.0)  # an optimiser step, in place
    r.run("k", dict(x=x1, s=1.0))
    assert len(r.variants) == 1  # graphs of the old weights are gone
    with pytest.raises(ConfigError, match="CUDA"):
        StaticChunkRunner(body, "cpu", capture=True)


def test_graphs_option_is_checked():
    cn = _controlnet()
    assert StreamingGenerator(cn, window=20, overlap=10).graphs is False  # auto on the CPU: plain path
    with pytest.raises(ConfigError, match="sampler='flow'"):
        StreamingGenerator(cn, window=20, overlap=10, sampler="ddim", graphs=True)
    with pytest.raises(ConfigError, match="graphs"):
        StreamingGenerator(cn, window=20, overlap=10, graphs="yes")


def test_step_masks_come_from_the_host_grid(monkeypatch):
    """The guided / control_until masks are read from the sampler's host times: a chunk reads
    nothing back from the device (on CUDA the read-back would break the capture)."""
    cn = _controlnet()
    a = torch.randn(1, 20, cn.cfg.audio_dim)
    enc = HashTokens()
    ctx = cn.encode_text(*enc.encode(["wave"]), 20)
    null = cn.encode_text(*enc.encode([""]), 20)
    x0, prefix = torch.randn(1, 20, D), torch.randn(1, 10, D)
    with torch.inference_mode():
        ref = euler_sample(
            cn.velocity_fn(
                a, text_ctx=ctx, control_until=0.7, guidance=2.0, null_ctx=null, guidance_until=0.4
            ),
            x0,
            steps=10,
            prefix=prefix,
        )
    reads: list[tuple] = []
    real_cpu, real_tolist = torch.Tensor.cpu, torch.Tensor.tolist

    def cpu(t, *args, **kw):
        reads.append(("cpu", tuple(t.shape)))
        return real_cpu(t, *args, **kw)

    def tolist(t):
        if t.dim() and t.shape[0] == 10:  # the 10-step grid
            reads.append(("tolist", tuple(t.shape)))
        return real_tolist(t)

    monkeypatch.setattr(torch.Tensor, "cpu", cpu)
    with torch.inference_mode():
        v = cn.velocity_fn(
            a, text_ctx=ctx, control_until=0.7, guidance=2.0, null_ctx=null, guidance_until=0.4
        )
        monkeypatch.setattr(torch.Tensor, "tolist", tolist)
        # the host grid is built by the sampler itself (a CPU arange): only that one tolist
        out = euler_sample(v, x0, steps=10, prefix=prefix)
    assert reads == [("tolist", (10,))]
    assert torch.equal(out, ref)
    # steps 0-3 (t < 0.4) guided, 4-7 on the branch unguided, 8-9 on the base: the grid is
    # float32, where 4 * 0.1 = 0.40000001 (not before 0.4) and 7 * 0.1 = 0.69999999 (before 0.7)
    assert v.on == [True] * 4 + [False] * 6 and v.text.on == [True] * 8 + [False] * 2
    with pytest.raises(ConfigError, match="host times"):
        v.bind_grid(torch.zeros(10), 10, key=("euler", 10), prefix=prefix, times=[0.0] * 9)


def test_compiled_step_has_no_graph_breaks():
    """The per-step networks the speed suite compiles trace as one graph each: the ControlNet's
    stacked weights come in as an argument, their version check stays outside."""
    torch.manual_seed(0)
    base = DiT(preset_config("tiny", D))
    cn = ControlNetDiT(base, TEXT_DIM).eval()
    a, l = torch.randn(1, 20, base.cfg.audio_dim), 10
    x, prefix, grid = torch.randn(1, 20, D), torch.randn(1, l, D), torch.arange(4) / 4.0
    with torch.inference_mode():
        ctx = cn.encode_text(torch.randn(1, 5, TEXT_DIM), None, 20)
        v = cn.velocity_fn(a, text_ctx=ctx)
        v.bind_grid(grid, l, key=("euler", 4), prefix=prefix)
        fused = torch._dynamo.explain(cn.forward_fused)(
            x[:, l:], v.buf[:, :, l:], v.buf_final[:, l:], v.cond, kv=v.kv, offset=l, weights=v.weights
        )
        bv = base.velocity_fn(a)
        bv.bind_grid(grid, l, key=("euler", 4), prefix=prefix)
        new = torch._dynamo.explain(base.forward_new)(x[:, l:], bv.buf[:, l:], bv.kv, l)
        # the check it replaces: fetching the weights inside splits the function at the check
        inside = torch._dynamo.explain(cn.forward_fused)(
            x[:, l:], v.buf[:, :, l:], v.buf_final[:, l:], v.cond, kv=v.kv, offset=l
        )
    assert (fused.graph_count, fused.graph_break_count) == (1, 0)
    assert (new.graph_count, new.graph_break_count) == (1, 0)
    assert inside.graph_break_count > 0
