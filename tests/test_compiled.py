"""torch.compile of the per-step networks (proact.motion.compiled): same motion as eager, the
first chunk of every variant checked, a mismatch refused."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from proact.errors import ConfigError, GraphMismatchError
from proact.motion.compiled import CompiledCheck, compile_step_networks, uncompiled
from proact.motion.dit import DiT, DiTConfig
from proact.motion.streaming import StreamingGenerator

pytestmark = pytest.mark.usefixtures("one_torch_thread")

D = 6


def _model(seed: int = 0) -> DiT:
    torch.manual_seed(seed)
    m = DiT(DiTConfig(motion_dim=D, width=32, depth=2, heads=4, mlp_ratio=2.0, max_len=64))
    g = torch.Generator().manual_seed(seed + 1)
    with torch.no_grad():
        for p in m.parameters():
            p.copy_(torch.randn(p.shape, generator=g) * 0.1)
    return m


def _audio(T: int = 60, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.normal(size=(T, 181)).astype(np.float32), rng.normal(size=(T, 181)).astype(np.float32)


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
    a, u = _audio()
    eager = StreamingGenerator(_model(), window=20, overlap=10, steps=4).generate(a, u)
    gen = StreamingGenerator(_model(), window=20, overlap=10, steps=4, compile=True)
    assert {"forward_new", "forward_prepared"} <= set(vars(gen.model))
    out = gen.generate(a, u)
    assert gen._compiled is not None and set(gen._compiled.max_err) == {("audio", True), ("audio", False)}
    assert max(gen._compiled.max_err.values()) <= 1e-4
    np.testing.assert_allclose(out, eager, rtol=1e-4, atol=1e-4)
    assert compile_step_networks(gen.model) == []  # already compiled: nothing replaced twice
