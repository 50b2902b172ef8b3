"""Paired tests vectorised over leading axes, so 1,000 simulated studies run in one call.

Every function takes paired differences ``d`` of shape ``(..., n)`` (the last axis holds the
pairs) and returns arrays of shape ``(...)``.

- :func:`paired_t`: the paired t-test, Cohen's d_z = mean(d) / sd(d) and the t interval of
  the mean difference.
- :func:`signed_rank`: the Wilcoxon signed-rank test, scipy's
  ``wilcoxon(zero_method="wilcox", correction=False, method="approx")`` batched: zero
  differences dropped, average ranks for ties, normal approximation with the tie-corrected variance.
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
        t = np.where(
            se > 0, mean / np.where(se > 0, se, 1.0), np.where(mean == 0, 0.0, np.sign(mean) * np.inf)
        )
        dz = np.where(
            sd > 0, mean / np.where(sd > 0, sd, 1.0), np.where(mean == 0, 0.0, np.sign(mean) * np.inf)
        )
    p = 2 * st.t.sf(np.abs(t), n - 1)
    half = st.t.ppf(1 - alpha / 2, n - 1) * se
    return {
        "t": t,
        "p": p,
        "d_z": dz,
        "mean": mean,
        "ci_low": mean - half,
        "ci_high": mean + half,
        "sd": sd,
        "n": np.full(mean.shape, n),
    }


def signed_rank(d: np.ndarray) -> dict[str, np.ndarray]:
    """W+ (sum of ranks of positive differences), z, two-sided p, rank-biserial r and the
    number of non-zero pairs, for ``d`` (..., n): ``scipy.stats.wilcoxon`` batched over the
    leading axes.

    With ``n_r`` non-zero pairs, ``T = n_r (n_r + 1) / 2`` and tie groups of sizes ``t``:
    ``z = (W+ - T / 2) / sqrt(n_r (n_r + 1)(2 n_r + 1) / 24 - sum(t^3 - t) / 48)`` and
    ``r = (2 W+ - T) / T``. SciPy's one-sided ("greater") form returns ``W+`` and this signed
    ``z``; its two-sided form the p. A row with no non-zero pair has z = 0, r = 0, p = 1.
    """
    st = _stats()
    d = np.asarray(d, float)
    n_r = (d != 0).sum(-1)
    kw = {"zero_method": "wilcox", "correction": False, "method": "approx", "axis": -1}
    with np.errstate(divide="ignore", invalid="ignore"):  # rows of zeros only: handled below
        one = st.wilcoxon(d, alternative="greater", **kw)
        two = st.wilcoxon(d, **kw)
    some = n_r > 0
    w_plus = np.where(some, one.statistic, 0.0)
    total = n_r * (n_r + 1) / 2.0
    z = np.where(some, np.nan_to_num(one.zstatistic), 0.0)
    p = np.where(some, two.pvalue, 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(total > 0, (2 * w_plus - total) / np.where(total > 0, total, 1.0), 0.0)
    return {"w_plus": w_plus, "z": z, "p": p, "r_rb": r, "n_nonzero": n_r}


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
