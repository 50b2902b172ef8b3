"""The CSV tables of the user-study kits and ratings: one reader and two writers.

Every sheet, key and ratings file of :mod:`proact.analysis` goes through these, so a missing
file or column is refused the same way (:class:`~proact.errors.DataError` naming the file)
wherever it is read.
"""

from __future__ import annotations

import csv
from collections.abc import Iterable, Sequence
from pathlib import Path

from proact.errors import DataError


def read_table(path: str | Path, columns: tuple[str, ...]) -> list[dict[str, str]]:
    """CSV rows as dicts of stripped text (a short row's missing cells are ``""``).

    DataError naming the file when it is not a file or lacks one of ``columns``.
    """
    p = Path(path)
    if not p.is_file():
        raise DataError(p, "file does not exist")
    with p.open(newline="") as fh:
        reader = csv.DictReader(fh)
        missing = [c for c in columns if c not in (reader.fieldnames or [])]
        if missing:
            raise DataError(p, f"missing columns {missing}; expected {list(columns)}")
        return [{k: (v or "").strip() for k, v in r.items() if k is not None} for r in reader]


def write_table(path: Path, columns: Sequence[str], rows: Iterable[Sequence[object]]) -> Path:
    """A header row of ``columns``, then one line per row (cells in column order)."""
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        w.writerows(rows)
    return path


def write_records(path: str | Path, rows: list[dict[str, str]]) -> Path:
    """Dict rows under a header of the first row's keys, in its order (a key a row lacks is
    written empty, as :class:`csv.DictWriter` does)."""
    keys = list(rows[0])
    return write_table(Path(path), keys, [[r.get(k, "") for k in keys] for r in rows])
