"""The study analysis: observer pairwise scores and participant ratings -> JSON, a markdown
report with tables shaped like the paper's, and PNG plots.

Observer study. The score a setting gets is the mean signed score over every answer it was
part of (the paper's table). Its confidence interval and its test against the full system
(d) are taken over observers: each observer gives one mean per setting, and the test is the
Wilcoxon signed-rank test on the per-observer differences d minus X, with Holm's correction
over the compared settings. Why over observers: an observer's answers share that observer's
leniency, and the two videos of a trial get +s and -s, so individual answers are not
independent observations; the observer is the unit that is. Why signed-rank: the
per-observer means are bounded and discrete (steps of 1/6), so normality is not assumed.
The paired t-test on the same differences and the paper's own analysis (one-way ANOVA over
the pooled answers, Tukey HSD, with Levene's test and Shapiro-Wilk on the residuals for its
assumptions) are reported beside it.

Participant study. Per metric, the paired differences full minus w/o Cognitive System over
the (participant, scenario) pairs: paired t-test with Cohen's d_z, Wilcoxon signed-rank with
the rank-biserial r, Shapiro-Wilk on the differences, and the test chosen accordingly (t
when normality is not rejected at alpha, signed-rank otherwise). The chosen test decides the
asterisk; Holm over the six metrics is reported too.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from proact._lazy import require
from proact.analysis.observer import ObserverRatings
from proact.analysis.participant import ParticipantRatings
from proact.analysis.rubric import (
    BY_KEY,
    FULL,
    OBSERVER_METRICS,
    PARTICIPANT_METRICS,
    SETTINGS,
    WITHOUT_COGNITIVE,
)
from proact.analysis.stats import choose_test, holm, mean_ci, paired_t, shapiro_p, signed_rank
from proact.errors import DataError


def _f(x: np.ndarray | float) -> float:
    return float(np.asarray(x))


def analyse_observer(r: ObserverRatings, alpha: float = 0.05) -> dict:
    """Per metric: setting means with CIs over observers, tests against ``FULL``, the paper's
    ANOVA/Tukey with its assumption checks."""
    st = require("scipy.stats", "user-study statistics")
    if FULL not in r.settings:
        raise DataError(
            None, f"the observer ratings have no full-system setting {FULL!r} (settings {r.settings})"
        )
    out: dict = {
        "settings": list(r.settings),
        "observers_total": r.observers_total,
        "excluded_blocks": [list(b) for b in r.excluded_blocks],
        "metrics": {},
    }
    full = r.settings.index(FULL)
    others = [s for s in r.settings if s != FULL]
    for m in OBSERVER_METRICS:
        ids, means = r.per_observer_means(m)  # (n_obs, S)
        if len(ids) < 3:
            raise DataError(None, f"{m}: {len(ids)} observers left after attention exclusions; need >= 3")
        mu, lo, hi = mean_ci(means.T, alpha)
        d = np.stack([means[:, full] - means[:, r.settings.index(s)] for s in others])  # (S-1, n_obs)
        w, t = signed_rank(d), paired_t(d, alpha)
        w_holm = holm(w["p"])
        pooled = _pooled_scores(r, m)
        f = st.f_oneway(*pooled.values())
        tk = st.tukey_hsd(*pooled.values())
        resid = np.concatenate([v - v.mean() for v in pooled.values()])
        names = list(pooled)
        out["metrics"][m] = {
            "observers": len(ids),
            "settings": {
                s: {
                    "mean": _f(mu[j]),
                    "ci_low": _f(lo[j]),
                    "ci_high": _f(hi[j]),
                    "n_answers": int(len(pooled[s])),
                }
                for j, s in enumerate(r.settings)
            },
            "vs_full": {
                s: {
                    "mean_diff": _f(t["mean"][i]),
                    "wilcoxon_w_plus": _f(w["w_plus"][i]),
                    "wilcoxon_p": _f(w["p"][i]),
                    "wilcoxon_p_holm": _f(w_holm[i]),
                    "rank_biserial_r": _f(w["r_rb"][i]),
                    "t": _f(t["t"][i]),
                    "t_p": _f(t["p"][i]),
                    "d_z": _f(t["d_z"][i]),
                    "significant": bool(w_holm[i] < alpha),
                }
                for i, s in enumerate(others)
            },
            "paper_anova": {
                "f": _f(f.statistic),
                "p": _f(f.pvalue),
                "levene_p": _f(st.levene(*pooled.values()).pvalue),
                "shapiro_residuals_p": _f(st.shapiro(resid[:5000]).pvalue),
                "tukey_p_vs_full": {s: _f(tk.pvalue[names.index(FULL), names.index(s)]) for s in others},
            },
        }
    return out


def _pooled_scores(r: ObserverRatings, metric: str) -> dict[str, np.ndarray]:
    """Every signed score each setting received on ``metric`` (the paper's ANOVA groups)."""
    sel = r.metric == metric
    y, a, b = r.score_second[sel], r.first[sel], r.second[sel]
    return {s: np.concatenate([y[b == s], -y[a == s]]).astype(float) for s in r.settings}


def analyse_participant(r: ParticipantRatings, alpha: float = 0.05) -> dict:
    """Per metric: both configurations' mean and SD, the paired tests, effect sizes and the
    normality-chosen test."""
    d = np.stack([r.differences(m) for m in PARTICIPANT_METRICS])  # (6, n)
    if d.shape[1] < 3:
        raise DataError(None, f"{d.shape[1]} paired samples; the paired tests need >= 3")
    t, w, sw = paired_t(d, alpha), signed_rank(d), shapiro_p(d)
    ch = choose_test(sw, t["p"], w["p"], alpha)
    ch_holm = holm(ch["p"])
    res = {}
    for i, m in enumerate(PARTICIPANT_METRICS):
        res[m] = {
            "full_mean": float(r.full[m].mean()),
            "full_sd": float(r.full[m].std(ddof=1)),
            "without_mean": float(r.without[m].mean()),
            "without_sd": float(r.without[m].std(ddof=1)),
            "mean_diff": _f(t["mean"][i]),
            "ci_low": _f(t["ci_low"][i]),
            "ci_high": _f(t["ci_high"][i]),
            "t": _f(t["t"][i]),
            "t_p": _f(t["p"][i]),
            "d_z": _f(t["d_z"][i]),
            "wilcoxon_w_plus": _f(w["w_plus"][i]),
            "wilcoxon_p": _f(w["p"][i]),
            "rank_biserial_r": _f(w["r_rb"][i]),
            "shapiro_p": None if np.isnan(sw[i]) else _f(sw[i]),
            "chosen_test": "paired t" if ch["use_t"][i] else "Wilcoxon signed-rank",
            "chosen_p": _f(ch["p"][i]),
            "chosen_p_holm": _f(ch_holm[i]),
            "significant": bool(ch["p"][i] < alpha),
            "tests_agree": bool((t["p"][i] < alpha) == (w["p"][i] < alpha)),
        }
    return {"pairs": len(r.units), "participants": len({u[0] for u in r.units}), "metrics": res}


def to_markdown(res: dict, alpha: float = 0.05) -> str:
    lines = ["# User study", ""]
    obs = res.get("observer")
    if obs:
        lines += [
            "## Observer study (pairwise)",
            "",
            f"{obs['observers_total']} observers; {len(obs['excluded_blocks'])} (observer, metric) blocks "
            "dropped for a failed attention check. Mean signed pairwise score per setting; * = differs "
            f"from the full system (d) by Wilcoxon signed-rank over observers, Holm-adjusted p < {alpha}.",
            "",
            "| System | " + " | ".join(f"{BY_KEY[m].label} ↑" for m in OBSERVER_METRICS) + " |",
            "| --- |" + " ---: |" * len(OBSERVER_METRICS),
        ]
        for s in obs["settings"]:
            cells = []
            for m in OBSERVER_METRICS:
                v = obs["metrics"][m]["settings"][s]["mean"]
                star = "*" if s != FULL and obs["metrics"][m]["vs_full"][s]["significant"] else ""
                cells.append(f"{v:+.3f}{star}")
            lines.append(f"| {s}) {SETTINGS.get(s, s)} | " + " | ".join(cells) + " |")
        lines += [
            "",
            "| metric | setting | 95% CI | diff d - X | Wilcoxon p (Holm) | r_rb | t p | d_z | "
            "paper ANOVA/Tukey p |",
            "| --- | --- | --- | ---: | --- | ---: | ---: | ---: | ---: |",
        ]
        for m in OBSERVER_METRICS:
            mm = obs["metrics"][m]
            for s in obs["settings"]:
                ci = mm["settings"][s]
                if s == FULL:
                    lines.append(f"| {m} | {s} | [{ci['ci_low']:+.3f}, {ci['ci_high']:+.3f}] | | | | | | |")
                    continue
                v = mm["vs_full"][s]
                lines.append(
                    f"| {m} | {s} | [{ci['ci_low']:+.3f}, {ci['ci_high']:+.3f}] | {v['mean_diff']:+.3f} "
                    f"| {v['wilcoxon_p']:.3g} ({v['wilcoxon_p_holm']:.3g}) | {v['rank_biserial_r']:+.2f} "
                    f"| {v['t_p']:.3g} | {v['d_z']:+.2f} | {mm['paper_anova']['tukey_p_vs_full'][s]:.3g} |"
                )
        lines += [
            "",
            "Paper's analysis, assumption checks (one-way ANOVA over pooled answers):",
            "",
            "| metric | F | p | Levene p | Shapiro-Wilk p (residuals) |",
            "| --- | ---: | ---: | ---: | ---: |",
        ]
        lines += [
            f"| {m} | {a['f']:.2f} | {a['p']:.3g} | {a['levene_p']:.3g} | {a['shapiro_residuals_p']:.3g} |"
            for m, a in ((m, obs["metrics"][m]["paper_anova"]) for m in OBSERVER_METRICS)
        ]
        lines.append("")
    par = res.get("participant")
    if par:
        lines += [
            "## Participant study (1-5 Likert)",
            "",
            f"{par['participants']} participants, {par['pairs']} paired samples: full system (d) vs w/o "
            f"Cognitive System (b). * = the test chosen by Shapiro-Wilk on the differences gives p < {alpha}.",
            "",
            "| metric | full mean ± SD | w/o mean ± SD | diff [95% CI] | t p | d_z | Wilcoxon p | r_rb "
            "| Shapiro p | chosen | p (Holm) |",
            "| --- | --- | --- | --- | ---: | ---: | ---: | ---: | ---: | --- | --- |",
        ]
        for m in PARTICIPANT_METRICS:
            v = par["metrics"][m]
            sw = "n/a" if v["shapiro_p"] is None else f"{v['shapiro_p']:.3g}"
            lines.append(
                f"| {BY_KEY[m].label}{'*' if v['significant'] else ''} | {v['full_mean']:.2f} ± "
                f"{v['full_sd']:.2f} | {v['without_mean']:.2f} ± {v['without_sd']:.2f} | "
                f"{v['mean_diff']:+.2f} [{v['ci_low']:+.2f}, {v['ci_high']:+.2f}] | {v['t_p']:.3g} | "
                f"{v['d_z']:+.2f} | {v['wilcoxon_p']:.3g} | {v['rank_biserial_r']:+.2f} | {sw} | "
                f"{v['chosen_test']} | {v['chosen_p']:.3g} ({v['chosen_p_holm']:.3g}) |"
            )
        lines.append("")
    return "\n".join(lines)


def plot(res: dict, out_dir: str | Path) -> list[Path]:
    """observer_scores.png (setting means with 95% CIs per metric) and participant_ratings.png
    (means ± SD of both configurations per metric)."""
    plt = require("matplotlib.pyplot", "user-study plots")
    out = Path(out_dir)
    paths = []
    if res.get("observer"):
        obs = res["observer"]
        fig, axes = plt.subplots(
            1, len(OBSERVER_METRICS), figsize=(4 * len(OBSERVER_METRICS), 3.2), sharey=True
        )
        for ax, m in zip(axes, OBSERVER_METRICS, strict=True):
            v = obs["metrics"][m]["settings"]
            s = obs["settings"]
            mu = np.array([v[k]["mean"] for k in s])
            err = np.array([[mu[i] - v[k]["ci_low"], v[k]["ci_high"] - mu[i]] for i, k in enumerate(s)]).T
            ax.bar(s, mu, yerr=err, capsize=3, color=["#bbb"] * (len(s) - 1) + ["#c44"])
            ax.axhline(0, color="k", lw=0.5)
            ax.set_title(BY_KEY[m].label)
        axes[0].set_ylabel("mean pairwise score (95% CI)")
        fig.tight_layout()
        paths.append(out / "observer_scores.png")
        fig.savefig(paths[-1], dpi=100)
        plt.close(fig)
    if res.get("participant"):
        par = res["participant"]["metrics"]
        x = np.arange(len(PARTICIPANT_METRICS))
        fig, ax = plt.subplots(figsize=(9, 3.2))
        for off, key, label in (
            (-0.2, "without", f"w/o Cognitive System ({WITHOUT_COGNITIVE})"),
            (0.2, "full", f"Full System ({FULL})"),
        ):
            ax.bar(
                x + off,
                [par[m][f"{key}_mean"] for m in PARTICIPANT_METRICS],
                0.4,
                yerr=[par[m][f"{key}_sd"] for m in PARTICIPANT_METRICS],
                capsize=3,
                label=label,
            )
        ax.set_xticks(
            x,
            [BY_KEY[m].label + ("*" if par[m]["significant"] else "") for m in PARTICIPANT_METRICS],
            rotation=20,
            fontsize=8,
        )
        ax.set_ylim(0, 5.5)
        ax.set_ylabel("rating 1-5 (mean ± SD)")
        ax.legend(fontsize=8)
        fig.tight_layout()
        paths.append(out / "participant_ratings.png")
        fig.savefig(paths[-1], dpi=100)
        plt.close(fig)
    return paths


def write_report(res: dict, out_dir: str | Path) -> dict[str, Path]:
    """results.json, REPORT.md and the plots under ``out_dir``."""
    import matplotlib

    matplotlib.use("Agg")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(res, indent=1))
    (out / "REPORT.md").write_text(to_markdown(res))
    pngs = plot(res, out)
    return {"json": out / "results.json", "markdown": out / "REPORT.md", **{p.stem: p for p in pngs}}
