"""StreamingGenerator: chunking, incremental feeding, normalisation, intentions, deadline, seams."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from proact.errors import ConfigError, DataError, GraphMismatchError
from proact.motion.compiled import CompiledCheck, compile_step_networks, uncompiled
from proact.motion.controlnet import ControlNetDiT
from proact.motion.dit import DiT, DiTConfig
from proact.motion.streaming import StreamingGenerator, StreamStats, seam_metric

pytestmark = pytest.mark.usefixtures("one_torch_thread")

D = 6


def _model(seed=0) -> DiT:
    torch.manual_seed(seed)
    m = DiT(DiTConfig(motion_dim=D, width=32, depth=2, heads=4, mlp_ratio=2.0, max_len=64))
    g = torch.Generator().manual_seed(seed + 1)
    with torch.no_grad():
        for p in m.parameters():
            p.copy_(torch.randn(p.shape, generator=g) * 0.1)
    return m


def _audio(T=120, seed=0):
    rng = np.random.default_rng(seed)
    return rng.normal(size=(T, 181)).astype(np.float32), rng.normal(size=(T, 181)).astype(np.float32)


def test_chunks_shapes_and_incremental_feeding_matches_whole_recording():
    a, u = _audio(125)
    gen = StreamingGenerator(_model(), window=20, overlap=10, steps=4)
    whole = gen.generate(a, u)
    assert whole.shape == (120, D) and np.isfinite(whole).all()
    gen.reset()
    chunks, i = [], 0
    for n in [3, 17, 1, 29, 40, 35]:  # arbitrary feeding sizes
        chunks += gen.push(a[i : i + n], u[i : i + n])
        i += n
    assert [c.shape for c in chunks] == [(10, D)] * 12
    np.testing.assert_array_equal(np.concatenate(chunks), whole)
    assert gen.monitor.chunks == 12 and gen.chunk_index == 12


def test_normalisation_statistics_are_applied():
    a, u = _audio(60)
    ident = StreamingGenerator(_model(), window=20, overlap=10, steps=3).generate(a, u)
    rng = np.random.default_rng(3)
    stats = dict(
        motion_mean=rng.normal(size=D),
        motion_std=rng.uniform(0.5, 2, D),
        audio_mean=rng.normal(size=362),
        audio_std=rng.uniform(0.5, 2, 362),
    )
    gen = StreamingGenerator(_model(), stats=stats, window=20, overlap=10, steps=3)
    am, asd = stats["audio_mean"], stats["audio_std"]
    raw_a, raw_u = a * asd[:181] + am[:181], u * asd[181:] + am[181:]  # normalise back to a, u
    out = gen.generate(raw_a.astype(np.float32), raw_u.astype(np.float32))
    np.testing.assert_allclose(out, ident * stats["motion_std"] + stats["motion_mean"], rtol=1e-4, atol=1e-4)


def test_stats_from_npz_and_bad_stats(tmp_path):
    StreamStats.identity(D)
    np.savez(
        tmp_path / "stats.npz",
        motion_mean=np.zeros(D),
        motion_std=np.ones(D),
        audio_mean=np.zeros(362),
        audio_std=np.ones(362),
    )
    assert StreamStats.from_any(tmp_path).motion_mean.shape == (D,)
    np.savez(tmp_path / "bad.npz", motion_mean=np.zeros(D))
    with pytest.raises(DataError, match="lack"):
        StreamStats.from_any(tmp_path / "bad.npz")
    with pytest.raises(ConfigError, match="stats have"):
        StreamingGenerator(_model(), stats=StreamStats.identity(D + 1), window=20, overlap=10)


def test_overlap_is_continuous_with_previous_chunk():
    # the window's first `overlap` frames are the previous emitted frames exactly: record them
    a, u = _audio(60)
    m = _model()
    seen = []
    orig = m.velocity_fn

    def spy(audio):
        v = orig(audio)

        def f(x, t, prefix_len=None):
            seen.append(x[0, :10].clone())
            return v(x, t, prefix_len)

        return f

    m.velocity_fn = spy
    gen = StreamingGenerator(m, window=20, overlap=10, steps=2)
    out = gen.generate(a, u)
    # chunk k (k >= 1) is conditioned on chunk k-1's frames (stats are identity)
    for k in range(1, 6):
        for call in seen[2 * k : 2 * k + 2]:
            np.testing.assert_array_equal(call.numpy(), out[(k - 1) * 10 : k * 10])


def test_rest_start_and_errors():
    a, u = _audio(20)
    gen = StreamingGenerator(_model(), window=20, overlap=10, steps=2, initial="rest")
    out = gen.step(a[:10], u[:10])
    assert out.shape == (10, D)
    with pytest.raises(DataError, match="needs 10 frames"):
        gen.step(a[:9], u[:9])
    bad = a[:10].copy()
    bad[2, 3] = np.nan
    with pytest.raises(DataError, match="NaN"):
        gen.step(bad, u[:10])
    with pytest.raises(ConfigError, match="no ControlNet"):
        gen.set_intention("wave")
    with pytest.raises(ConfigError, match="overlap"):
        StreamingGenerator(_model(), window=20, overlap=20)


@pytest.fixture(scope="module")
def minilm():
    from proact.motion.text import build_text_encoder

    return build_text_encoder("minilm")


def _controlnet(seed=0) -> ControlNetDiT:
    cn = ControlNetDiT(_model(seed), 384)
    g = torch.Generator().manual_seed(7)
    with torch.no_grad():  # as after ControlNet training: non-zero links and text projection
        for p in cn.control_parameters():
            if p.abs().sum() == 0:
                p.copy_(torch.randn(p.shape, generator=g) * 0.05)
    return cn


def test_intention_on_off_and_exact_base_without_intention(minilm):
    a, u = _audio(90)
    base_stream = StreamingGenerator(_model(), window=20, overlap=10, steps=3).generate(a, u)
    cn = _controlnet()
    gen = StreamingGenerator(cn, window=20, overlap=10, steps=3, text_encoder=minilm)
    np.testing.assert_array_equal(gen.generate(a, u), base_stream)  # no intention: exactly the base
    calls = minilm.calls
    out = gen.generate(
        a,
        u,
        intentions={3: "The person waves the right hand.", 5: None, 7: "The person waves the right hand."},
    )
    np.testing.assert_array_equal(out[:30], base_stream[:30])  # before the intention
    assert not np.allclose(out[30:50], base_stream[30:50])  # the branch acts
    assert gen.intention == "The person waves the right hand."
    assert minilm.calls <= calls + 1  # encoded once although set twice
    # the switch keeps continuity: the window after each switch starts from the emitted frames
    jumps = np.abs(np.diff(out, axis=0)).max(axis=1)
    assert np.isfinite(jumps).all()


def test_control_ramp(minilm):
    a, u = _audio(60)
    gen = StreamingGenerator(
        _controlnet(), window=20, overlap=10, steps=2, text_encoder=minilm, control_ramp_chunks=2
    )
    gen.set_intention("The person nods.")
    scales = []
    for i in range(3):
        gen.step(a[i * 10 : (i + 1) * 10], u[i * 10 : (i + 1) * 10])
        scales.append(gen._scale)
    assert scales == [0.5, 1.0, 1.0]
    gen.set_intention(None)
    gen.step(a[30:40], u[30:40])
    assert gen._scale == 0.5 and gen._ctx is not None
    gen.step(a[40:50], u[40:50])
    assert gen._scale == 0.0 and gen._ctx is None


def test_deadline_monitor_counts_late_chunks_and_returns_every_chunk():
    """The generator only counts misses against its budget; holding a frame on a miss is the
    runtime's playback schedule (the realtime worker mode was removed: nothing but tests used it)."""
    a, u = _audio(60)
    ref = StreamingGenerator(_model(), window=20, overlap=10, steps=3).generate(a, u)
    gen = StreamingGenerator(_model(), window=20, overlap=10, steps=3, budget_s=30.0)
    np.testing.assert_array_equal(gen.generate(a, u), ref)  # generous budget: nothing late
    assert gen.monitor.late == 0 and gen.monitor.chunks == 6
    sync = StreamingGenerator(_model(), window=20, overlap=10, steps=3, budget_s=0.0)
    np.testing.assert_array_equal(sync.generate(a, u), ref)  # a miss still returns the chunk
    assert sync.monitor.late == sync.monitor.chunks == 6
    with pytest.raises(TypeError):
        StreamingGenerator(_model(), window=20, overlap=10, steps=3, realtime=True)


def test_seam_metric_detects_steps_and_passes_smooth_motion():
    t = np.arange(300) / 30.0
    smooth = np.stack([np.sin(2 * np.pi * f * t + p) for f, p in [(0.5, 0.1), (1.3, 2.0), (0.8, 4.0)]], -1)
    res = seam_metric(smooth, chunk=30)
    assert res["boundaries"] == 9 and res["ok"] and res["ratio_max"] <= 1.0
    stepped = smooth.copy()
    for b in range(30, 300, 30):
        stepped[b:] += 0.2  # a position step at every boundary (a few frames of motion)
    res = seam_metric(stepped, chunk=30)
    assert not res["ok"] and res["ratio_max"] > 2 and res["frac_above_p99"] == 1.0
    joints = np.repeat(smooth[:, None, :], 4, axis=1)  # (T, J, 3)
    assert seam_metric(joints, chunk=30)["ok"]
    with pytest.raises(DataError, match="boundary"):
        seam_metric(smooth[:20], chunk=30)


def test_bf16_network_keeps_fp32_state_and_tracks_fp32():
    from proact.motion.streaming import resolve_dtype

    a, u = _audio(60)
    ref = StreamingGenerator(_model(), window=20, overlap=10, steps=8).generate(a, u)
    gen = StreamingGenerator(_model(), window=20, overlap=10, steps=8, dtype="bf16")
    assert gen.dtype == torch.bfloat16 and next(gen.model.parameters()).dtype == torch.bfloat16
    out = gen.generate(a, u)
    assert out.dtype == np.float32 and gen._cache.dtype == torch.float32
    # bf16 weights/activations, fp32 accumulation of the Euler steps: close, not equal
    err = np.abs(out - ref)
    assert 0 < err.max() < 0.1 * np.abs(ref).max()
    assert resolve_dtype("fp32") == torch.float32 and resolve_dtype(torch.float16) == torch.float16
    assert resolve_dtype("auto", "cpu") in (torch.float32, torch.bfloat16)
    with pytest.raises(ConfigError, match="dtype"):
        resolve_dtype("int3")


# ----- compile=True (proact.motion.compiled) ------------------------------------------------
def test_uncompiled_sets_the_compiled_methods_aside_and_back() -> None:
    m = _model()
    m.forward_new = lambda *a, **k: "compiled"  # type: ignore[method-assign]
    with uncompiled(m):
        assert "forward_new" not in vars(m) and m.forward_new.__func__ is DiT.forward_new
    assert m.forward_new() == "compiled"


def test_the_check_refuses_a_variant_that_differs_from_eager() -> None:
    m = _model()
    check = CompiledCheck(m, tol=1e-4)
    calls: list[bool] = []

    def body(x: torch.Tensor) -> torch.Tensor:
        compiled = "forward_new" in vars(m)
        calls.append(compiled)
        return x + (1e-2 if compiled else 0.0)  # a compiled path that is off by 1e-2

    m.forward_new = m.forward_new  # type: ignore[method-assign]  # stands for the compiled one
    x = torch.ones(3)
    with pytest.raises(GraphMismatchError, match="'audio'.*differs from eager by 0.01"):
        check.run("audio", body, x)
    assert calls == [True, False]
    # within tolerance: checked once, then never again
    ok = CompiledCheck(m, tol=0.1)
    ok.run("audio", body, x)
    ok.run("audio", body, x)
    assert calls[2:] == [True, False, True] and ok.max_err["audio"] == pytest.approx(1e-2, rel=1e-4)


def test_compile_and_graphs_are_exclusive() -> None:
    with pytest.raises(ConfigError, match="exclusive"):
        StreamingGenerator(_model(), window=20, overlap=10, steps=2, graphs=True, compile=True)


@pytest.mark.slow
def test_compiled_stream_equals_eager_and_checks_both_variants() -> None:
    a, u = _audio(60)
    eager = StreamingGenerator(_model(), window=20, overlap=10, steps=4).generate(a, u)
    gen = StreamingGenerator(_model(), window=20, overlap=10, steps=4, compile=True)
    assert {"forward_new", "forward_prepared"} <= set(vars(gen.model))
    out = gen.generate(a, u)
    assert gen._compiled is not None and set(gen._compiled.max_err) == {("audio", True), ("audio", False)}
    assert max(gen._compiled.max_err.values()) <= 1e-4
    np.testing.assert_allclose(out, eager, rtol=1e-4, atol=1e-4)
    assert compile_step_networks(gen.model) == []  # already compiled: nothing replaced twice
