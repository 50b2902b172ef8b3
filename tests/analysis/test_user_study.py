"""The paper's user study: observer and participant kits, their import, the statistics and the
simulated false-positive rate and power."""

from __future__ import annotations

import csv
import itertools
import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from proact.analysis import simulate as S
from proact.analysis import stats
from proact.analysis.observer import load_observer, make_observer_kit
from proact.analysis.participant import load_participant, make_participant_kit
from proact.analysis.report import analyse_observer, analyse_participant, to_markdown, write_report
from proact.analysis.rubric import LIKERT_MAX, LIKERT_MIN, METRICS, OBSERVER_METRICS, PARTICIPANT_METRICS
from proact.errors import RatingsError

TOPICS = ("t1", "t2", "t3", "t4", "t5")


def _rows(p: Path) -> list[dict[str, str]]:
    return list(csv.DictReader(p.open(newline="")))


def _rewrite(p: Path, rows: list[dict[str, str]]) -> None:
    with p.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


# ---------------------------------------------------------------- statistics against scipy


def test_signed_rank_and_t_match_scipy_row_by_row() -> None:
    st = pytest.importorskip("scipy.stats")
    rng = np.random.default_rng(0)
    d = np.concatenate([rng.normal(0.3, 1, (20, 20)), rng.integers(-2, 3, (20, 20)).astype(float)])
    w, t = stats.signed_rank(d), stats.paired_t(d)
    for i, row in enumerate(d):
        ref = st.wilcoxon(row, zero_method="wilcox", correction=False, method="approx")
        assert w["p"][i] == pytest.approx(ref.pvalue, rel=1e-9)
        nz = row[row != 0]
        assert w["w_plus"][i] + (len(nz) * (len(nz) + 1) / 2 - w["w_plus"][i]) == pytest.approx(
            len(nz) * (len(nz) + 1) / 2
        )
        assert min(w["w_plus"][i], len(nz) * (len(nz) + 1) / 2 - w["w_plus"][i]) == pytest.approx(
            ref.statistic
        )
        assert t["p"][i] == pytest.approx(st.ttest_1samp(row, 0).pvalue, rel=1e-9)
    assert np.all(stats.signed_rank(np.zeros((2, 5)))["p"] == 1.0)


def test_effect_sizes_and_holm_by_hand() -> None:
    d = np.array([1.0, 2.0, 3.0, -1.0])
    # ranks of |d|: 1 -> 1.5, 1 -> 1.5, 2 -> 3, 3 -> 4; W+ = 8.5, W- = 1.5, r = 7 / 10
    assert stats.signed_rank(d)["r_rb"] == pytest.approx(0.7)
    assert stats.paired_t(d)["d_z"] == pytest.approx(1.25 / np.std(d, ddof=1))
    # Holm: sorted 0.01, 0.02, 0.04 -> 0.03, 0.04, 0.04 (monotone), back in the input order
    assert stats.holm(np.array([0.04, 0.01, 0.02])) == pytest.approx([0.04, 0.03, 0.04])
    chosen = stats.choose_test(
        np.array([0.5, 0.01, np.nan]), np.array([0.1, 0.2, 0.3]), np.array([0.7, 0.8, 0.9])
    )
    assert chosen["p"].tolist() == [0.1, 0.8, 0.9]


# ---------------------------------------------------------------- kits


def test_observer_kit_is_counterbalanced_blind_and_seeded(tmp_path) -> None:
    paths = make_observer_kit(tmp_path / "k", 10, TOPICS, seed=3)
    key = _rows(paths["key"])
    pairs = [r for r in key if r["kind"] == "pair" and r["metric"] == "naturalness"]
    per_obs = Counter(r["observer"] for r in pairs)
    assert set(per_obs.values()) == {12}  # 6 pairs x both orders
    for o in per_obs:
        mine = {(r["first_setting"], r["second_setting"]) for r in pairs if r["observer"] == o}
        assert mine == set(itertools.permutations("abcd", 2))
    # 10 observers = 2 x 5 topics: every ordered pair is shown on every topic exactly twice
    assert set(Counter((r["first_setting"], r["second_setting"], r["topic"]) for r in pairs).values()) == {2}
    att = [r for r in key if r["kind"] == "attention"]
    assert Counter((r["observer"], r["metric"]) for r in att) == {
        (o, m): 1 for o in per_obs for m in OBSERVER_METRICS
    }
    sheet = paths["sheet"].read_text()
    assert not any(f",{s}," in sheet for s in "abcd")  # observers see codes, not settings
    assert all(m.label in paths["rubric"].read_text() for m in METRICS[:3])
    again = make_observer_kit(tmp_path / "k2", 10, TOPICS, seed=3)
    other = make_observer_kit(tmp_path / "k3", 10, TOPICS, seed=4)
    assert again["key"].read_text() == paths["key"].read_text() != other["key"].read_text()


def test_participant_kit_orders_are_balanced(tmp_path) -> None:
    paths = make_participant_kit(tmp_path, 10, TOPICS, seed=0)
    key = _rows(paths["key"])
    first = Counter(r["configuration"] for r in key if r["session"] == "1")
    assert first == {"d": 5, "b": 5}
    for p in {r["participant"] for r in key}:
        mine = [r for r in key if r["participant"] == p]
        assert len({r["scenario"] for r in mine}) == 2 and len(mine) == 4
        assert mine[0]["configuration"] == mine[3]["configuration"] != mine[1]["configuration"]  # A B | B A
    assert len(_rows(paths["sheet"])) == 40 * len(PARTICIPANT_METRICS)
    assert f"{LIKERT_MIN} to {LIKERT_MAX}" in paths["instructions"].read_text()


# ---------------------------------------------------------------- import validation


def test_observer_import_names_every_bad_row_and_excludes_failed_checks(tmp_path) -> None:
    k = make_observer_kit(tmp_path / "k", 6, TOPICS, seed=0)
    filled = S.fill_observer_sheet(
        k["sheet"], k["key"], tmp_path / "f.csv", S.PAPER_LIKE_OBSERVER, attention_fail=0.0, seed=0
    )
    rows = _rows(filled)
    good = load_observer(filled, k["key"])
    assert good.excluded_blocks == [] and len(good.score_second) == 6 * 12 * 3
    bad = [dict(r) for r in rows]
    bad[0]["strength"] = "3"
    bad[1]["strength"] = ""
    bad[2]["chosen"], bad[2]["strength"] = "", "2"
    del bad[5]
    _rewrite(tmp_path / "bad.csv", bad)
    with pytest.raises(RatingsError) as ei:
        load_observer(tmp_path / "bad.csv", k["key"])
    msg = str(ei.value)
    assert "bad.csv" in msg and "row 2: strength '3'" in msg and "row 3: strength is missing" in msg
    assert "row 4: chosen" in msg and "no answer row" in msg and len(ei.value.problems) == 4
    # one observer fails the agency check: that block goes, the rest of their answers stay
    key = _rows(k["key"])
    check = next(r for r in key if r["kind"] == "attention" and r["metric"] == "agency")
    for r in rows:
        if (r["observer"], r["trial"], r["metric"]) == (check["observer"], check["trial"], "agency"):
            r["chosen"] = "first" if check["expected_chosen"] == "second" else "second"
    _rewrite(tmp_path / "att.csv", rows)
    res = load_observer(tmp_path / "att.csv", k["key"])
    assert res.excluded_blocks == [(check["observer"], "agency")]
    assert len(res.score_second) == len(good.score_second) - 12
    assert analyse_observer(res)["metrics"]["agency"]["observers"] == 5


def test_participant_import_names_every_bad_row(tmp_path) -> None:
    k = make_participant_kit(tmp_path, 4, TOPICS, seed=0)
    filled = S.fill_participant_sheet(k["sheet"], k["key"], tmp_path / "f.csv", S.PAPER_LIKE_PARTICIPANT)
    ok = load_participant(filled, k["key"])
    assert len(ok.units) == 8 and all(
        LIKERT_MIN <= v.min() and v.max() <= LIKERT_MAX for v in ok.full.values()
    )
    rows = _rows(filled)
    rows[0]["score"], rows[1]["score"], rows[2]["score"] = "6", "", "3.5"
    rows[3]["metric"] = "charm"
    _rewrite(tmp_path / "bad.csv", rows)
    with pytest.raises(RatingsError) as ei:
        load_participant(tmp_path / "bad.csv", k["key"])
    p = ei.value.problems
    assert p[:4] == [
        f"row 2: score '6' is not an integer in {LIKERT_MIN}..{LIKERT_MAX}",
        f"row 3: score is missing (p01 session 1 {PARTICIPANT_METRICS[1]})",
        f"row 4: score '3.5' is not an integer in {LIKERT_MIN}..{LIKERT_MAX}",
        "row 5: unknown metric 'charm'; known: " + ", ".join(PARTICIPANT_METRICS),
    ]
    assert any("no answer for" in x and PARTICIPANT_METRICS[3] in x for x in p)


# ---------------------------------------------------------------- analysis end to end


def test_analysis_finds_the_planted_effects_and_not_the_absent_ones(tmp_path) -> None:
    ko = make_observer_kit(tmp_path / "o", 150, TOPICS, seed=0)
    kp = make_participant_kit(tmp_path / "p", 10, TOPICS, seed=0)
    big = {"a": (-0.6, -0.4, -0.6), "b": (0.2, -0.3, 0.0), "c": (0.2, 0.1, 0.1), "d": (0.2, 0.5, 0.5)}
    fo = S.fill_observer_sheet(ko["sheet"], ko["key"], tmp_path / "fo.csv", big, seed=1)
    fp = S.fill_participant_sheet(
        kp["sheet"],
        kp["key"],
        tmp_path / "fp.csv",
        {**dict.fromkeys(PARTICIPANT_METRICS, 0.0), "agency": 1.5, "comfort": 1.5},
        seed=2,
    )
    res = {
        "observer": analyse_observer(load_observer(fo, ko["key"])),
        "participant": analyse_participant(load_participant(fp, kp["key"])),
    }
    obs = res["observer"]["metrics"]
    assert all(obs[m]["vs_full"]["a"]["significant"] for m in OBSERVER_METRICS)
    assert obs["agency"]["vs_full"]["b"]["significant"] and obs["agency"]["vs_full"]["c"]["significant"]
    # no planted difference between b, c and d on naturalness
    assert not obs["naturalness"]["vs_full"]["b"]["significant"]
    assert not obs["naturalness"]["vs_full"]["c"]["significant"]
    means = [obs["agency"]["settings"][s]["mean"] for s in "abcd"]
    assert means == sorted(means) and abs(sum(means)) < 1e-9  # zero-sum pairs, balanced design
    par = res["participant"]["metrics"]
    assert par["agency"]["significant"] and par["comfort"]["significant"] and par["agency"]["d_z"] > 0.8
    assert not par["timeliness"]["significant"]
    md = to_markdown(res)
    assert "| a) Speech-Only |" in md and "Shapiro" in md and "Wilcoxon" in md
    out = write_report(res, tmp_path / "out")
    assert out["observer_scores"].stat().st_size > 5000 and out["participant_ratings"].stat().st_size > 5000


def test_cli_kit_and_analyse_report_bad_rows_and_exit_2(tmp_path) -> None:
    run = [sys.executable, "-m", "proact.analysis"]
    assert (
        subprocess.run(
            run + ["kit", f"out={tmp_path}", "observers=5", "participants=2"], check=True, capture_output=True
        ).returncode
        == 0
    )
    o, p = tmp_path / "observer", tmp_path / "participant"
    fo = S.fill_observer_sheet(
        o / "observer_sheet.csv",
        o / "observer_key.csv",
        tmp_path / "fo.csv",
        S.PAPER_LIKE_OBSERVER,
        attention_fail=0.0,
    )
    fp = S.fill_participant_sheet(
        p / "participant_sheet.csv", p / "participant_key.csv", tmp_path / "fp.csv", S.PAPER_LIKE_PARTICIPANT
    )
    args = [
        f"observer_sheet={fo}",
        f"observer_key={o / 'observer_key.csv'}",
        f"participant_sheet={fp}",
        f"participant_key={p / 'participant_key.csv'}",
        f"out={tmp_path / 'out'}",
    ]
    ok = subprocess.run(
        [sys.executable, "-m", "proact.runtime", "analyse"] + args, capture_output=True, text=True
    )
    assert ok.returncode == 0, ok.stderr
    assert (tmp_path / "out" / "results.json").exists() and "Observer study" in ok.stdout
    rows = _rows(fp)
    rows[7]["score"] = "0"
    _rewrite(fp, rows)
    bad = subprocess.run(run + ["analyse"] + args, capture_output=True, text=True)
    assert bad.returncode == 2 and "row 9: score '0'" in bad.stderr and "fp.csv" in bad.stderr


# ---------------------------------------------------------------- simulated studies


def _assert_rates(res: dict) -> None:
    for study in ("observer", "participant"):
        for family, v in res[study]["false_positive"].items():
            assert 0.035 <= v["pooled"] <= 0.065, (study, family, v["pooled"])


def test_false_positive_rate_and_power_over_1000_simulated_studies() -> None:
    res = S.simulated_rates(1000, seed=0)
    _assert_rates(res)
    obs, par = res["observer"]["power"]["wilcoxon"]["per_comparison"], res["participant"]["power"]["chosen"]
    # paper-sized planted effects: a, and b/c on agency and presence, are found almost always
    assert min(obs["agency:a_vs_d"], obs["agency:b_vs_d"], obs["presence:c_vs_d"]) > 0.8
    assert obs["naturalness:b_vs_d"] < 0.3  # tiny planted gap: rarely significant, as in the paper
    assert par["per_metric"]["agency"] > 0.8 and par["per_metric"]["naturalness"] < 0.1


def test_fpr_with_no_effect_is_nominal_on_another_seed() -> None:
    _assert_rates(S.simulated_rates(1000, seed=7))
