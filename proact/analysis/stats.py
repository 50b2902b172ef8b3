"""Paired tests vectorised over leading axes, so 1,000 simulated studies run in one call.

Every function takes paired differences ``d`` of shape ``(..., n)`` (the last axis holds the
pairs) and returns arrays of shape ``(...)``.

- :func:`paired_t`: the paired t-test, Cohen's d_z = mean(d) / sd(d) and the t interval of
  the mean difference.
- :func:`signed_rank`: the Wilcoxon signed-rank test as scipy's
  ``wilcoxon(zero_method="wilcox", correction=False, method="approx")``: zero differences
  dropped, average ranks for ties, normal approximation with the tie-corrected variance.
  The normal form is used at every n because rating data are full of ties and zeros, where
  no exact null distribution is tabulated. Effect size: the matched-pairs rank-biserial
  correlation r = (W+ - W-) / (W+ + W-).
- :func:`shapiro_p`: Shapiro-Wilk on the differences (loops; scipy has no batched form).
- :func:`holm`: Holm's step-down adjustment along the last axis.
"""

from __future__ import annotations

from types import ModuleType

import numpy as np

from proact._lazy import require


def _stats() -> ModuleType:
    return require("scipy.stats", "user-study statistics")


def paired_t(d: np.ndarray, alpha: float = 0.05) -> dict[str, np.ndarray]:
    """t statistic, two-sided p, d_z, mean and (1 - alpha) CI of ``d`` (..., n)."""
    st = _stats()
    d = np.asarray(d, float)
    n = d.shape[-1]
    mean = d.mean(-1)
    sd = d.std(-1, ddof=1)
    se = sd / np.sqrt(n)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(se > 0, mean / np.where(se > 0, se, 1.0), np.where(mean == 0, 0.0, np.sign(mean) * np.inf))
        dz = np.where(sd > 0, mean / np.where(sd > 0, sd, 1.0), np.where(mean == 0, 0.0, np.sign(mean) * np.inf))
    p = 2 * st.t.sf(np.abs(t), n - 1)
    half = st.t.ppf(1 - alpha / 2, n - 1) * se
    return {"t": t, "p": p, "d_z": dz, "mean": mean, "ci_low": mean - half, "ci_high": mean + half,
            "sd": sd, "n": np.full(mean.shape, n)}


def signed_rank(d: np.ndarray) -> dict[str, np.ndarray]:
    """W+ (sum of ranks of positive differences), z, two-sided p, rank-biserial r and the
    number of non-zero pairs, for ``d`` (..., n)."""
    st = _stats()
    d = np.asarray(d, float)
    a = np.abs(d)
    nz = a > 0
    n_r = nz.sum(-1)
    # zeros are the smallest |d|, so ranking all and subtracting the zero count gives each
    # non-zero difference its rank among the non-zero ones (ties averaged either way)
    ranks = st.rankdata(a, axis=-1) - (~nz).sum(-1, keepdims=True)
    w_plus = np.where(d > 0, ranks, 0.0).sum(-1)
    total = n_r * (n_r + 1) / 2.0
    tie = _tie_term(np.where(nz, a, -1.0))
    var = n_r * (n_r + 1) * (2 * n_r + 1) / 24.0 - tie / 48.0
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(var > 0, (w_plus - total / 2.0) / np.sqrt(np.where(var > 0, var, 1.0)), 0.0)
        r = np.where(total > 0, (2 * w_plus - total) / np.where(total > 0, total, 1.0), 0.0)
    p = np.where(var > 0, 2 * st.norm.sf(np.abs(z)), 1.0)
    return {"w_plus": w_plus, "z": z, "p": p, "r_rb": r, "n_nonzero": n_r}


def _tie_term(a: np.ndarray) -> np.ndarray:
    """sum over tie groups of (t^3 - t) among the non-negative entries of each row of ``a``
    (..., n); negative entries are excluded. Equals the sum over elements of (size of the
    element's group)^2 - 1, counted from the runs of each sorted row."""
    s = np.sort(a, axis=-1).reshape(-1, a.shape[-1])
    rows, n = s.shape
    start = np.concatenate([np.ones((rows, 1), bool), np.diff(s, axis=-1) != 0], axis=-1)
    run = np.cumsum(start, axis=-1) - 1 + np.arange(rows)[:, None] * n
    size = np.bincount(run.ravel(), minlength=rows * n)[run]
    return np.where(s >= 0, size.astype(float) ** 2 - 1, 0.0).sum(-1).reshape(a.shape[:-1])


def shapiro_p(d: np.ndarray) -> np.ndarray:
    """Shapiro-Wilk p of each row of ``d`` (..., n); NaN where it is undefined (n < 3 or
    every difference equal)."""
    st = _stats()
    d = np.asarray(d, float)
    flat = d.reshape(-1, d.shape[-1])
    out = np.full(len(flat), np.nan)
    for i, row in enumerate(flat):
        if len(row) >= 3 and np.ptp(row) > 0:
            out[i] = st.shapiro(row).pvalue
    return out.reshape(d.shape[:-1])


def choose_test(shapiro: np.ndarray, t_p: np.ndarray, w_p: np.ndarray, alpha: float = 0.05) -> dict:
    """The t-test where Shapiro-Wilk does not reject normality of the differences, the
    signed-rank test where it does (or where normality cannot be assessed)."""
    use_t = np.nan_to_num(np.asarray(shapiro, float), nan=0.0) >= alpha
    return {"use_t": use_t, "p": np.where(use_t, t_p, w_p)}


def holm(p: np.ndarray) -> np.ndarray:
    """Holm-adjusted p values along the last axis (same shape as ``p``)."""
    p = np.asarray(p, float)
    m = p.shape[-1]
    order = np.argsort(p, axis=-1)
    ps = np.take_along_axis(p, order, -1)
    adj = np.minimum(1.0, np.maximum.accumulate(ps * (m - np.arange(m)), axis=-1))
    out = np.empty_like(adj)
    np.put_along_axis(out, order, adj, -1)
    return out


def mean_ci(x: np.ndarray, alpha: float = 0.05) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and t interval along the last axis of ``x`` (..., n)."""
    r = paired_t(x, alpha)
    return r["mean"], r["ci_low"], r["ci_high"]
