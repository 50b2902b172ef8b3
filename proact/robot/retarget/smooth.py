"""The whole-clip pass: the joint trajectory nearest an unconstrained IK solution that the
G1 can execute (joint range, velocity and acceleration bounds), found over the whole clip.

Per joint (the problem separates), with ``r`` (T,) the unconstrained IK angles::

    min_q  1/2 |q - r|^2   s.t.  lo <= q <= hi,  |D1 q| <= v,  |D2 q| <= a

``D1``/``D2`` the first and second differences, ``v = vmax / fps``, ``a = amax / fps^2``.
A causal follower has to brake for a stroke only when it arrives; over the whole clip the
joint starts early and stops late, so a fast stroke costs the least the limits allow
(pybvh_bvh_example's right arm swing: see experiments/retarget_real/README.md).

Solved by ADMM (Boyd et al., *Distributed Optimization and Statistical Learning via the
Alternating Direction Method of Multipliers*, 2011, section 5) with the splitting
``z0 = q, z1 = D1 q, z2 = D2 q``: the q-update solves the banded system
``(I + rho (I + D1'D1 + D2'D2)) q = r + rho (z0 - u0 + D1'(z1 - u1) + D2'(z2 - u2))``
(one banded Cholesky factor for every joint and iteration, SciPy's ``cholesky_banded``),
the z-updates are clips onto the boxes, the u-updates add the residuals. It stops when
every residual is below ``tol`` (rad) or after ``max_iter`` iterations; the result is the
q-iterate, whose leftover violation is at most the residual (the caller's post-check
clips range and velocity exactly, and the joint check measures the output whatever it is).
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from proact._lazy import require


def _d1t(y: np.ndarray) -> np.ndarray:
    """``D1' y`` for ``y`` (T-1, J): (T, J), ``(D1' y)_t = y_{t-1} - y_t`` (zero outside)."""
    out = np.empty((len(y) + 1, y.shape[1]))
    out[0] = -y[0]
    np.subtract(y[:-1], y[1:], out=out[1:-1])
    out[-1] = y[-1]
    return out


@dataclass
class SmoothStats:
    iterations: int  # the most ADMM iterations any joint group took
    residual: float  # rad, the largest constraint residual at the end


def _difference_bands(T: int, rho: float, use_a: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Diagonals 0, 1, 2 of ``rho (I + D1'D1 [+ D2'D2])`` (T x T, symmetric banded)."""
    e = np.ones(T)
    d0 = rho * (1 + np.r_[1, 2 * e[2:], 1])
    d1 = -rho * e[1:]
    d2 = np.zeros(max(T - 2, 0))
    if use_a:
        d0 = d0 + rho * (np.r_[1, 5, 6 * e[4:], 5, 1] if T >= 4 else np.array([1.0, 4.0, 1.0]))
        d1 = d1 + rho * np.r_[-2, -4 * e[3:], -2][: T - 1]
        d2 = rho * e[2:]
    return d0, d1, d2


def _group_solver(H: np.ndarray, bands: tuple[np.ndarray, ...]) -> Any:
    """The q-update of one joint group of size g: ``(blockdiag H_t + bands (x) I_g) x = b``
    with the variables time-major (t g + j): a symmetric banded matrix of bandwidth 3 g - 1,
    factored once (SciPy's ``cholesky_banded``). ``H`` (T,g,g) the per-frame metric."""
    linalg = require("scipy.linalg", "the whole-clip retarget pass")
    T, g, _ = H.shape
    u = 3 * g - 1
    ab = np.zeros((u + 1, T * g))  # upper form: ab[u + i - j, j] = A[i, j], i <= j
    for dt, band in enumerate(bands):
        for j in range(g):  # the same joint dt frames apart
            cols = np.arange(dt, T) * g + j
            ab[u - dt * g, cols] += band
    for i in range(g):
        for j in range(i, g):
            ab[u + i - j, np.arange(T) * g + j] += H[:, i, j]
    cho = linalg.cholesky_banded(ab)
    # LAPACK's dpbtrs directly: cho_solve_banded's input checks cost as much as the solve here
    dpbtrs = linalg.lapack.dpbtrs
    return lambda b: dpbtrs(cho, b.reshape(-1), lower=0)[0].reshape(T, g)


_BLAS: list[Any] = []  # one threadpoolctl controller, made on first use


def _one_blas_thread() -> Any:
    """A context with BLAS on one thread: the banded solves are small, and on a loaded machine
    OpenBLAS's worker threads spin against each other (measured: 1.5-3x the CPU time of one
    thread on pybvh_bvh_example, 2-core container)."""
    if not _BLAS:
        try:  # optional, as for the speed harness: without it BLAS keeps its threads
            from threadpoolctl import ThreadpoolController

            _BLAS.append(ThreadpoolController())
        except ImportError:
            _BLAS.append(None)
    return _BLAS[0].limit(limits=1, user_api="blas") if _BLAS[0] is not None else contextlib.nullcontext()


def feasible_trajectory(
    r: np.ndarray, lo: np.ndarray, hi: np.ndarray, v: np.ndarray | None, a: float | np.ndarray | None,
    metric: list[tuple[list[int], np.ndarray]] | None = None, rho: float = 1.0, tol: float = 1e-5,
    max_iter: int = 400,
) -> tuple[np.ndarray, SmoothStats]:  # fmt: skip
    """The solution of the module docstring's problem for ``r`` (T,J) with bounds ``lo``/``hi``
    (J,), per-step velocity ``v`` (J,) rad/frame and per-step^2 acceleration ``a`` rad/frame^2
    (None: that bound off). ``metric``: joint groups ``(columns, H (T,g,g))`` whose error is
    weighed ``(q_t - r_t)' H_t (q_t - r_t)`` instead of ``|q_t - r_t|^2`` (the groups are
    solved jointly, the other joints one by one). Returns (T,J) angles and the stats."""
    r = np.asarray(r, dtype=np.float64)
    if len(r) < 2 or (v is None and a is None):
        return np.clip(r, lo, hi), SmoothStats(0, 0.0)
    with _one_blas_thread():
        return _feasible(r, lo, hi, v, a, metric, rho, tol, max_iter)


def _feasible(
    r: np.ndarray, lo: np.ndarray, hi: np.ndarray, v: np.ndarray | None, a: float | np.ndarray | None,
    metric: list[tuple[list[int], np.ndarray]] | None, rho: float, tol: float, max_iter: int,
) -> tuple[np.ndarray, SmoothStats]:  # fmt: skip
    """:func:`feasible_trajectory` for a clip of two frames or more."""
    linalg = require("scipy.linalg", "the whole-clip retarget pass")
    T, J = r.shape
    use_a = a is not None and T >= 3
    vb = np.full(J, np.inf) if v is None else np.broadcast_to(np.asarray(v, dtype=np.float64), (J,))
    ab_ = np.broadcast_to(np.asarray(np.inf if a is None else a, dtype=np.float64), (J,))
    bands = _difference_bands(T, rho, use_a)
    out, stats = np.clip(r, lo, hi), SmoothStats(0, 0.0)
    grouped: list[int] = []
    jobs = []
    if metric:
        # one block-diagonal system for every group: fewer, larger solves per iteration
        grouped = [c for cols, _ in metric for c in cols]
        H = np.zeros((T, len(grouped), len(grouped)))
        k = 0
        for cols, Hg in metric:
            H[:, k : k + len(cols), k : k + len(cols)] = Hg
            k += len(cols)
        jobs.append((grouped, _group_solver(H, bands), np.einsum("tij,tj->ti", H, r[:, grouped])))
    rest = [j for j in range(J) if j not in grouped]
    if rest:
        ab = np.zeros((3, T))
        ab[2], ab[1, 1:], ab[0, 2:] = bands[0] + 1.0, bands[1], bands[2]
        cho = linalg.cholesky_banded(ab)
        dpbtrs = linalg.lapack.dpbtrs
        jobs.append((rest, lambda b: dpbtrs(cho, b, lower=0)[0], r[:, rest]))
    for cols, solve, hr in jobs:
        q, st = _admm(r[:, cols], hr, solve, lo[cols], hi[cols], vb[cols], ab_[cols] if use_a else None,
                      rho, tol, max_iter)  # fmt: skip
        out[:, cols] = q
        stats = SmoothStats(max(stats.iterations, st.iterations), max(stats.residual, st.residual))
    return out, stats


def _admm(
    r: np.ndarray, hr: np.ndarray, solve: Any, lo: np.ndarray, hi: np.ndarray, v: np.ndarray,
    a: np.ndarray | None, rho: float, tol: float, max_iter: int, alpha: float = 1.6,
) -> tuple[np.ndarray, SmoothStats]:  # fmt: skip
    """ADMM iterations of the module docstring for one joint group: ``hr`` = H r, ``solve`` the
    q-update's linear solve (:func:`_group_solver`)."""
    T = len(r)
    q = r.copy()
    z0, u0 = np.clip(q, lo, hi), np.zeros_like(q)
    z1, u1 = np.diff(q, axis=0), np.zeros((T - 1, r.shape[1]))
    use_a = a is not None
    z2, u2 = (np.diff(q, 2, axis=0), np.zeros((T - 2, r.shape[1]))) if use_a else (q[:0], q[:0])
    res, it = np.inf, 0
    for it in range(1, max_iter + 1):  # noqa: B007 - the count is returned
        rhs = hr + rho * (z0 - u0 + _d1t(z1 - u1))
        if use_a:
            rhs += rho * _d1t(_d1t(z2 - u2))
        q = solve(rhs)
        g0, g1 = q, np.diff(q, axis=0)
        # over-relaxation (Boyd et al. section 3.4.3): the z-updates see alpha Ax + (1 - alpha) z
        h0, h1 = alpha * g0 + (1 - alpha) * z0, alpha * g1 + (1 - alpha) * z1
        z0n, z1n = np.clip(h0 + u0, lo, hi), np.clip(h1 + u1, -v, v)
        u0 += h0 - z0n
        u1 += h1 - z1n
        res = max(np.abs(g0 - z0n).max(), np.abs(g1 - z1n).max())
        z0, z1 = z0n, z1n
        if a is not None:
            g2 = np.diff(q, 2, axis=0)
            h2 = alpha * g2 + (1 - alpha) * z2
            z2n = np.clip(h2 + u2, -a, a)
            u2 += h2 - z2n
            res = max(res, np.abs(g2 - z2n).max())
            z2 = z2n
        if res < tol:
            break
    return q, SmoothStats(it, float(res))
