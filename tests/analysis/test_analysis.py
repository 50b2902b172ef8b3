"""User-study statistics on generated ratings with known effects."""

from __future__ import annotations

import numpy as np
import pytest

from proact.analysis import ratings as R
from proact.errors import DataError


def test_anova_tukey_finds_the_planted_ordering(tmp_path) -> None:
    pw, lk = R.simulate_ratings(tmp_path, {"speech_only": 0.0, "motion": 0.6, "full": 1.5}, seed=1)
    res = R.analyse(pw, lk, baseline="speech_only")
    nat = next(r for r in res["observer"] if r["question"] == "naturalness")
    assert nat["means"]["full"] > nat["means"]["motion"] > nat["means"]["speech_only"]
    assert nat["p_value"] < 1e-3
    pair = next(t for t in nat["tukey"] if {t["a"], t["b"]} == {"full", "speech_only"})
    assert pair["significant"] and (pair["mean_diff"] > 0) == (pair["b"] == "full")
    part = {r["item"]: r for r in res["participant"]}
    assert part["active_agency"]["mean_b"] > part["active_agency"]["mean_a"]
    assert part["active_agency"]["t_p"] < 0.05 and part["active_agency"]["w_p"] < 0.05
    assert "Tukey HSD" in R.to_markdown(res)


def test_no_effect_is_not_significant(tmp_path) -> None:
    pw, _ = R.simulate_ratings(tmp_path, {"a": 0.0, "b": 0.0, "c": 0.0}, n_observers=30, seed=3)
    res = R.analyse(pw, None)
    assert all(r["p_value"] > 0.01 for r in res["observer"])


def test_anova_matches_hand_computation() -> None:
    g = {"x": [1.0, 2.0, 3.0], "y": [2.0, 3.0, 4.0], "z": [5.0, 6.0, 7.0]}
    r = R.anova_tukey(g)
    # between SS = 3*((2-3.67)^2 + (3-3.67)^2 + (6-3.67)^2) = 26; within SS = 6; F = (26/2)/(6/6)
    assert r.f_stat == pytest.approx(13.0)
    assert r.means == {"x": 2.0, "y": 3.0, "z": 6.0}


def test_bad_rows_name_file_and_row(tmp_path) -> None:
    p = tmp_path / "bad.csv"
    p.write_text("observer,question,system_a,system_b,score\no1,q,a,b,3\n")
    with pytest.raises(DataError, match=r"bad\.csv: row 2: score 3 outside"):
        R.load_pairwise(p)
    p.write_text("participant,item,condition\n")
    with pytest.raises(DataError, match="missing columns"):
        R.load_likert(p)
    with pytest.raises(DataError, match="does not exist"):
        R.load_likert(tmp_path / "nope.csv")


def test_cli_writes_json_and_report(tmp_path) -> None:
    pw, lk = R.simulate_ratings(tmp_path / "in", {"a": 0.0, "b": 1.0})
    assert R.main([f"pairwise={pw}", f"likert={lk}", f"out={tmp_path / 'out'}"]) == 0
    assert (tmp_path / "out" / "results.json").exists() and (tmp_path / "out" / "REPORT.md").read_text()
    assert np.isfinite(R.analyse(pw, None)["observer"][0]["f_stat"])
