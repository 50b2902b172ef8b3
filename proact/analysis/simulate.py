"""Simulated studies with planted effects: answer sheets for the kits, and vectorised
repetitions for power and false-positive rates.

Observer model (per trial and metric): the latent preference for the second video is
``z = q[second] - q[first] + b_o + e`` with ``e ~ N(0, noise)`` and ``b_o ~ N(order_bias,
0.2)`` a per-observer lean toward the second video (cancelled by the counterbalanced
orders). The observer chooses the video ``z`` favours; strength 0 if ``|z| < cut[0]``, 1 if
``|z| < cut[1]``, else 2.

Participant model: a rating is ``clip(round(3 + q[config] + u_p + v_ps + e), 1, 5)`` with a
participant offset ``u_p ~ N(0, 0.5)``, a (participant, scenario) offset ``v_ps ~ N(0, 0.3)``
shared by both configurations and ``e ~ N(0, noise)``. The planted effect of a metric is
``q[full] - q[w/o]``.

Paper-sized defaults: 150 observers, 10 participants x 2 scenarios.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from proact.analysis.observer import ordered_pairs
from proact.analysis.participant import KEY_COLUMNS as P_KEY
from proact.analysis.rubric import (
    FULL,
    OBSERVER_METRICS,
    PARTICIPANT_METRICS,
    STRENGTH_MAX,
)
from proact.analysis.stats import choose_test, holm, paired_t, shapiro_p, signed_rank
from proact.analysis.tables import read_table, write_records

SETTINGS = ("a", "b", "c", "d")
# latent qualities chosen so the simulated setting means land near the paper's table
# (rows a-d; columns naturalness, agency, presence)
PAPER_LIKE_OBSERVER: dict[str, tuple[float, ...]] = {
    "a": (-0.36, -0.22, -0.4),
    "b": (0.12, -0.15, 0.03),
    "c": (0.11, 0.1, 0.11),
    "d": (0.13, 0.28, 0.25),
}
# full minus w/o Cognitive System, in rating points, per participant metric: the paper reports
# gains on agency, presence, comfort, re-engagement and comparable naturalness and timeliness
PAPER_LIKE_PARTICIPANT = {
    "naturalness": 0.0,
    "agency": 1.0,
    "presence": 0.9,
    "timeliness": 0.0,
    "comfort": 0.8,
    "reengage": 0.8,
}
CUT = (0.3, 1.0)


def _strength_signed(z: np.ndarray, cut: tuple[float, float] = CUT) -> np.ndarray:
    """Signed score of the second video for latent preferences ``z``."""
    s = np.where(np.abs(z) < cut[0], 0, np.where(np.abs(z) < cut[1], 1, STRENGTH_MAX))
    return (np.sign(z) * s).astype(int)


def observer_means(
    quality: dict[str, tuple[float, ...]],
    n_reps: int,
    n_observers: int = 150,
    noise: float = 1.0,
    order_bias: float = 0.1,
    seed: int = 0,
) -> np.ndarray:
    """(n_reps, n_metrics, n_observers, n_settings) per-observer mean signed scores, each
    observer rating every ordered pair of ``SETTINGS`` once per metric."""
    rng = np.random.default_rng(seed)
    q = np.array([quality[s] for s in SETTINGS], float)  # (S, M)
    pairs = ordered_pairs(SETTINGS)
    first = np.array([SETTINGS.index(a) for a, _ in pairs])
    second = np.array([SETTINGS.index(b) for _, b in pairs])
    n_m = q.shape[1]
    lean = rng.normal(order_bias, 0.2, (n_reps, n_m, n_observers, 1))
    z = (
        (q[second] - q[first]).T[None, :, None, :]
        + lean
        + rng.normal(0, noise, (n_reps, n_m, n_observers, len(pairs)))
    )
    y = _strength_signed(z)
    inc = np.zeros((len(pairs), len(SETTINGS)))  # +1 second, -1 first: the score each setting gets
    inc[np.arange(len(pairs)), second] = 1
    inc[np.arange(len(pairs)), first] = -1
    return (y @ inc) / np.abs(inc).sum(0)


def observer_rejections(means: np.ndarray, alpha: float = 0.05) -> dict[str, np.ndarray]:
    """Per-observer differences full minus each other setting, tested over observers.

    Returns rejection indicators (n_reps, n_metrics, n_settings - 1) for the signed-rank
    test (primary), the paired t-test and the Holm-adjusted signed-rank test.
    """
    full = SETTINGS.index(FULL)
    others = [i for i in range(len(SETTINGS)) if i != full]
    d = np.moveaxis(means[..., [full]] - means[..., others], -1, -2)  # (R, M, S-1, n_obs)
    w = signed_rank(d)["p"]
    t = paired_t(d)["p"]
    return {"wilcoxon": w < alpha, "t": t < alpha, "wilcoxon_holm": holm(w) < alpha}


def participant_ratings(
    effects: dict[str, float],
    n_reps: int,
    n_participants: int = 10,
    n_scenarios: int = 2,
    noise: float = 0.7,
    base: float = 3.0,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """(full, without) Likert ratings, each (n_reps, n_metrics, n_participants * n_scenarios)."""
    rng = np.random.default_rng(seed)
    eff = np.array([effects[m] for m in PARTICIPANT_METRICS])[None, :, None]
    n_m = len(PARTICIPANT_METRICS)
    person = np.repeat(rng.normal(0, 0.5, (n_reps, 1, n_participants)), n_scenarios, axis=-1)
    unit = person + rng.normal(0, 0.3, (n_reps, 1, n_participants * n_scenarios))
    shape = (n_reps, n_m, n_participants * n_scenarios)

    def rate(shift: np.ndarray | float) -> np.ndarray:
        return np.clip(np.rint(base + shift + unit + rng.normal(0, noise, shape)), 1, 5)

    return rate(eff / 2), rate(-eff / 2)


def participant_rejections(
    full: np.ndarray, without: np.ndarray, alpha: float = 0.05
) -> dict[str, np.ndarray]:
    """Rejection indicators (n_reps, n_metrics) for the paired t-test, the signed-rank test and
    the test chosen by Shapiro-Wilk on the differences."""
    d = full - without
    t = paired_t(d)["p"]
    w = signed_rank(d)["p"]
    chosen = choose_test(shapiro_p(d), t, w, alpha)["p"]
    return {"t": t < alpha, "wilcoxon": w < alpha, "chosen": chosen < alpha}


def fill_observer_sheet(
    sheet: str | Path,
    key: str | Path,
    out: str | Path,
    quality: dict[str, tuple[float, ...]],
    attention_fail: float = 0.05,
    seed: int = 0,
) -> Path:
    """Answer a kit's blank observer sheet as simulated observers would (the same model)."""
    rng = np.random.default_rng(seed)
    keyed = {(r["observer"], r["trial"], r["metric"]): r for r in read_table(key, ())}
    rows = read_table(sheet, ())
    lean = {o: rng.normal(0.1, 0.2) for o in sorted({r["observer"] for r in rows})}
    careless = {o: rng.random() < attention_fail for o in lean}
    for r in rows:
        k = keyed[(r["observer"], r["trial"], r["metric"])]
        if k["kind"] == "attention":
            r["chosen"], r["strength"] = (
                ("first" if k["expected_chosen"] == "second" else "second", "1")
                if careless[r["observer"]]
                else (k["expected_chosen"], "2")
            )
            continue
        m = OBSERVER_METRICS.index(r["metric"])
        z = (
            quality[k["second_setting"]][m]
            - quality[k["first_setting"]][m]
            + lean[r["observer"]]
            + rng.normal()
        )
        s = int(_strength_signed(np.array(z)))
        r["chosen"], r["strength"] = ("second" if s > 0 else "first" if s < 0 else ""), str(abs(s))
    return write_records(out, rows)


def fill_participant_sheet(
    sheet: str | Path, key: str | Path, out: str | Path, effects: dict[str, float], seed: int = 0
) -> Path:
    """Answer a kit's blank participant sheet with the participant model above."""
    rng = np.random.default_rng(seed)
    keyed = {(r["participant"], r["session"]): r for r in read_table(key, P_KEY)}
    person = {p: rng.normal(0, 0.5) for p, _ in keyed}
    unit = {(p, r["scenario"]): person[p] + rng.normal(0, 0.3) for (p, _), r in keyed.items()}
    rows = read_table(sheet, ())
    for r in rows:
        k = keyed[(r["participant"], r["session"])]
        sign = 0.5 if k["configuration"] == FULL else -0.5
        v = 3.0 + sign * effects[r["metric"]] + unit[(r["participant"], k["scenario"])] + rng.normal(0, 0.7)
        r["score"] = str(int(np.clip(np.rint(v), 1, 5)))
    return write_records(out, rows)


def simulated_rates(
    n_reps: int = 1000,
    observer_quality: dict | None = None,
    participant_effects: dict | None = None,
    n_observers: int = 150,
    n_participants: int = 10,
    seed: int = 0,
    alpha: float = 0.05,
) -> dict:
    """Rejection rates over ``n_reps`` studies: under the given effects (power) and with every
    effect zero (false-positive rate), for every test family, pooled and per comparison."""
    oq = observer_quality or PAPER_LIKE_OBSERVER
    pe = participant_effects or PAPER_LIKE_PARTICIPANT
    null_q = {s: (0.0,) * len(OBSERVER_METRICS) for s in SETTINGS}
    null_e = dict.fromkeys(PARTICIPANT_METRICS, 0.0)
    others = [s for s in SETTINGS if s != FULL]
    out: dict = {
        "n_reps": n_reps,
        "alpha": alpha,
        "n_observers": n_observers,
        "n_participant_pairs": n_participants * 2,
        "observer": {},
        "participant": {},
    }
    for label, q, e, off in (("power", oq, pe, 0), ("false_positive", null_q, null_e, 1)):
        rej = observer_rejections(observer_means(q, n_reps, n_observers, seed=seed + off), alpha)
        fam = {}
        for k, v in rej.items():
            per = {
                f"{m}:{s}_vs_{FULL}": float(v[:, i, j].mean())
                for i, m in enumerate(OBSERVER_METRICS)
                for j, s in enumerate(others)
            }
            # Holm controls the family (one metric, three settings): count a study once per metric
            pooled = float(v.any(-1).mean()) if k.endswith("holm") else float(v.mean())
            fam[k] = {"pooled": pooled, "per_comparison": per}
        out["observer"][label] = fam
        full, without = participant_ratings(e, n_reps, n_participants, seed=seed + 10 + off)
        prej = participant_rejections(full, without, alpha)
        out["participant"][label] = {
            k: {
                "pooled": float(v.mean()),
                "per_metric": {m: float(v[:, i].mean()) for i, m in enumerate(PARTICIPANT_METRICS)},
            }
            for k, v in prej.items()
        }
    return out
