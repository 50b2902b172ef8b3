"""The one CSV reader and writers of proact.analysis (kits, fillers and ratings share them)."""

from __future__ import annotations

import pytest

from proact.analysis import ratings as R
from proact.analysis.tables import read_table, write_records, write_table
from proact.errors import DataError


def test_records_round_trip_in_header_order(tmp_path) -> None:
    p = write_table(tmp_path / "t.csv", ("b", "a"), [[" 2 ", "x"], ["3", "y"]])
    assert p.read_text().splitlines() == ["b,a", " 2 ,x", "3,y"]
    rows = read_table(p, ("a",))
    assert rows == [{"b": "2", "a": "x"}, {"b": "3", "a": "y"}]  # cells stripped
    q = write_records(tmp_path / "r.csv", rows)
    assert q.read_text().splitlines() == ["b,a", "2,x", "3,y"]


def test_a_short_row_reads_as_empty_cells(tmp_path) -> None:
    (tmp_path / "s.csv").write_text("a,b,c\n1\n")
    assert read_table(tmp_path / "s.csv", ("a", "b", "c")) == [{"a": "1", "b": "", "c": ""}]


def test_directory_and_missing_columns_name_the_path(tmp_path) -> None:
    # the ratings loaders used to open a directory and fail with IsADirectoryError
    with pytest.raises(DataError, match=f"{tmp_path.name}: file does not exist"):
        R.load_pairwise(tmp_path)
    (tmp_path / "few.csv").write_text("observer,question\n")
    with pytest.raises(DataError, match=r"few\.csv: missing columns \['system_a', 'system_b', 'score'\]"):
        R.load_pairwise(tmp_path / "few.csv")
