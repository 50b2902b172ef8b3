"""User-study statistics for the full-system evaluation (paper section 6.2 and its appendix).

Two designs:

- **Observer study**: observers watch pairs of session videos (system A vs system B) and
  rate the pair on a -2..2 scale per question (negative favours A). Per system we collect
  the scores it received, oriented so that a higher score favours that system, and compare
  systems with a one-way ANOVA followed by Tukey's HSD.
- **Participant study**: each participant rates two conditions (e.g. full system vs
  behavioral only) on 1..5 Likert items (the paper's 5-point scale); conditions are compared within participants with
  a paired t-test and a Wilcoxon signed-rank test.

Ratings come from CSV files with a header; every malformed row raises
:class:`~proact.errors.DataError` naming the file and the row.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from proact._lazy import require
from proact.analysis.tables import read_table, write_table
from proact.errors import DataError

PAIRWISE_COLUMNS = ("observer", "question", "system_a", "system_b", "score")
LIKERT_COLUMNS = ("participant", "item", "condition", "score")


@dataclass
class TukeyPair:
    a: str
    b: str
    mean_diff: float  # mean(b) - mean(a)
    p_value: float
    ci_low: float
    ci_high: float
    significant: bool


@dataclass
class AnovaResult:
    question: str
    means: dict[str, float]
    counts: dict[str, int]
    f_stat: float
    p_value: float
    tukey: list[TukeyPair] = field(default_factory=list)


@dataclass
class PairedResult:
    item: str
    condition_a: str
    condition_b: str
    n: int
    mean_a: float
    mean_b: float
    t_stat: float
    t_p: float
    w_stat: float
    w_p: float


def _score(p: Path, row_no: int, raw: str, lo: int, hi: int) -> int:
    try:
        v = int(raw)
    except (TypeError, ValueError):
        raise DataError(p, f"row {row_no}: score {raw!r} is not an integer") from None
    if not lo <= v <= hi:
        raise DataError(p, f"row {row_no}: score {v} outside [{lo}, {hi}]")
    return v


def load_pairwise(path: str | Path) -> dict[str, dict[str, list[int]]]:
    """Read observer ratings -> ``{question: {system: [oriented scores]}}``.

    A pair score s in -2..2 means "s > 0 favours system_b"; system_b receives +s and
    system_a receives -s, so each system's list holds scores where higher is better.
    """
    p = Path(path)
    out: dict[str, dict[str, list[int]]] = defaultdict(lambda: defaultdict(list))
    for i, row in enumerate(read_table(p, PAIRWISE_COLUMNS), start=2):
        s = _score(p, i, row["score"], -2, 2)
        if row["system_a"] == row["system_b"]:
            raise DataError(p, f"row {i}: a system compared with itself ({row['system_a']})")
        out[row["question"]][row["system_b"]].append(s)
        out[row["question"]][row["system_a"]].append(-s)
    return {q: dict(v) for q, v in out.items()}


def anova_tukey(
    groups: dict[str, list[int]] | dict[str, list[float]], question: str = "", alpha: float = 0.05
) -> AnovaResult:
    """One-way ANOVA over the groups, then Tukey's HSD for every pair."""
    stats = require("scipy.stats", "user-study statistics")
    names = sorted(groups)
    data = [np.asarray(groups[n], dtype=float) for n in names]
    if len(data) < 2 or any(len(d) < 2 for d in data):
        raise ValueError("ANOVA needs at least two groups with two ratings each")
    f, p = stats.f_oneway(*data)
    tk = stats.tukey_hsd(*data)
    ci = tk.confidence_interval(confidence_level=1 - alpha)
    pairs = []
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            # scipy's statistic[i, j] is mean(i) - mean(j); report mean(b) - mean(a)
            pairs.append(
                TukeyPair(
                    a=names[i],
                    b=names[j],
                    mean_diff=float(-tk.statistic[i, j]),
                    p_value=float(tk.pvalue[i, j]),
                    ci_low=float(-ci.high[i, j]),
                    ci_high=float(-ci.low[i, j]),
                    significant=bool(tk.pvalue[i, j] < alpha),
                )
            )
    return AnovaResult(
        question=question,
        means={n: float(d.mean()) for n, d in zip(names, data, strict=True)},
        counts={n: len(d) for n, d in zip(names, data, strict=True)},
        f_stat=float(f),
        p_value=float(p),
        tukey=pairs,
    )


def load_likert(path: str | Path, lo: int = 1, hi: int = 5) -> dict[str, dict[str, dict[str, int]]]:
    """Read participant ratings -> ``{item: {condition: {participant: score}}}``."""
    p = Path(path)
    out: dict[str, dict[str, dict[str, int]]] = defaultdict(lambda: defaultdict(dict))
    for i, row in enumerate(read_table(p, LIKERT_COLUMNS), start=2):
        s = _score(p, i, row["score"], lo, hi)
        cell = out[row["item"]][row["condition"]]
        if row["participant"] in cell:
            raise DataError(
                p, f"row {i}: participant {row['participant']} rated {row['item']}/{row['condition']} twice"
            )
        cell[row["participant"]] = s
    return {k: dict(v) for k, v in out.items()}


def paired_tests(ratings: dict[str, int], other: dict[str, int], item: str, a: str, b: str) -> PairedResult:
    """Paired t-test and Wilcoxon signed-rank test over the participants rating both."""
    stats = require("scipy.stats", "user-study statistics")
    ids = sorted(set(ratings) & set(other))
    if len(ids) < 3:
        raise ValueError(f"{item}: fewer than 3 participants rated both {a} and {b}")
    x = np.array([ratings[i] for i in ids], dtype=float)
    y = np.array([other[i] for i in ids], dtype=float)
    t, tp = stats.ttest_rel(y, x)
    if np.allclose(x, y):
        w, wp = 0.0, 1.0  # Wilcoxon is undefined when every difference is zero
    else:
        wr = stats.wilcoxon(y, x)
        w, wp = float(wr.statistic), float(wr.pvalue)
    return PairedResult(
        item=item,
        condition_a=a,
        condition_b=b,
        n=len(ids),
        mean_a=float(x.mean()),
        mean_b=float(y.mean()),
        t_stat=float(t),
        t_p=float(tp),
        w_stat=w,
        w_p=wp,
    )


def analyse(
    pairwise_csv: str | Path | None, likert_csv: str | Path | None, baseline: str | None = None
) -> dict:
    """Both analyses as one JSON-ready dict. ``baseline`` is the Likert reference condition."""
    out: dict = {}
    if pairwise_csv is not None:
        out["observer"] = [asdict(anova_tukey(g, q)) for q, g in sorted(load_pairwise(pairwise_csv).items())]
    if likert_csv is not None:
        res = []
        for item, conds in sorted(load_likert(likert_csv).items()):
            names = sorted(conds)
            ref = baseline if baseline in conds else names[0]
            for c in names:
                if c != ref:
                    res.append(asdict(paired_tests(conds[ref], conds[c], item, ref, c)))
        out["participant"] = res
    return out


def to_markdown(result: dict) -> str:
    lines = []
    for r in result.get("observer", []):
        lines += [
            f"### Observer ratings: {r['question']}",
            "",
            f"One-way ANOVA F = {r['f_stat']:.2f}, p = {r['p_value']:.3g}",
            "",
            "| system | mean | n |",
            "| --- | ---: | ---: |",
        ]
        lines += [f"| {k} | {v:+.2f} | {r['counts'][k]} |" for k, v in r["means"].items()]
        lines += ["", "| Tukey HSD pair | diff (b - a) | 95% CI | p |", "| --- | ---: | --- | ---: |"]
        lines += [
            f"| {t['a']} vs {t['b']} | {t['mean_diff']:+.2f} | [{t['ci_low']:+.2f}, {t['ci_high']:+.2f}] "
            f"| {t['p_value']:.3g}{' *' if t['significant'] else ''} |"
            for t in r["tukey"]
        ]
        lines.append("")
    if result.get("participant"):
        lines += [
            "### Participant ratings",
            "",
            "| item | a | b | n | mean a | mean b | t (p) | Wilcoxon W (p) |",
            "| --- | --- | --- | ---: | ---: | ---: | --- | --- |",
        ]
        lines += [
            f"| {r['item']} | {r['condition_a']} | {r['condition_b']} | {r['n']} | {r['mean_a']:.2f} | "
            f"{r['mean_b']:.2f} | {r['t_stat']:.2f} ({r['t_p']:.3g}) | {r['w_stat']:.1f} ({r['w_p']:.3g}) |"
            for r in result["participant"]
        ]
    return "\n".join(lines) + "\n"


def simulate_ratings(
    out_dir: str | Path,
    effects: dict[str, float],
    n_observers: int = 20,
    n_participants: int = 16,
    seed: int = 0,
) -> tuple[Path, Path]:
    """Write synthetic rating CSVs with known per-system effects (tests and the notebook).

    ``effects`` maps system name -> latent quality; observers see the difference of two
    systems plus noise, rounded and clipped to -2..2; participants rate the first and the
    best system on 1..5.
    """
    rng = np.random.default_rng(seed)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = list(effects)
    pw, lk = out / "observer_pairwise.csv", out / "participant_likert.csv"
    pairs = []
    for o in range(n_observers):
        for q in ("naturalness", "engagement"):
            for i in range(len(names)):
                for j in range(i + 1, len(names)):
                    s = effects[names[j]] - effects[names[i]] + rng.normal(0, 0.7)
                    pairs.append([f"o{o}", q, names[i], names[j], int(np.clip(np.rint(s), -2, 2))])
    write_table(pw, PAIRWISE_COLUMNS, pairs)
    base, best = names[0], max(names, key=lambda n: effects[n])
    likert = []
    for p_ in range(n_participants):
        person = rng.normal(0, 0.5)
        for item in ("active_agency", "perceived_presence"):
            for c in (base, best):
                s = 2.5 + effects[c] + person + rng.normal(0, 0.6)
                likert.append([f"p{p_}", item, c, int(np.clip(np.rint(s), 1, 5))])
    write_table(lk, LIKERT_COLUMNS, likert)
    return pw, lk


def main(argv: list[str] | None = None) -> int:
    """``python -m proact.analysis.ratings pairwise=... likert=... [baseline=...] [out=...]``."""
    import json
    import sys

    from proact.cli import parse_command

    args = parse_command(sys.argv[1:] if argv is None else argv, "analysis/ratings")
    res = analyse(args["pairwise"], args["likert"], args["baseline"])
    out = Path(args["out"])
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(res, indent=2))
    (out / "REPORT.md").write_text(to_markdown(res))
    print(to_markdown(res))
    print(f"wrote {out / 'results.json'} and {out / 'REPORT.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
