"""The participant study kit and its import (paper appendix "Participant-based evaluation").

Design. Each participant draws two scenarios at random and meets the robot four times: both
scenarios, each with both configurations (full system, setting d, and w/o Cognitive System,
setting b). Which configuration comes first is randomised per participant, balanced over
participants (half start with each), and reversed for the second scenario (A B | B A) so
that learning over the four sessions does not favour either configuration. After each
session the participant rates all six metrics on a 1-5 scale anchored on the rubric's
markers. Each (participant, scenario) gives one paired sample per metric: 10 participants x
2 scenarios = 20 pairs, as in the paper.

The sheet the participant fills names sessions only; which configuration ran in each
session is in the experimenter's key.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from proact.analysis.rubric import (
    BY_KEY,
    FULL,
    LIKERT_ANCHORS,
    LIKERT_MAX,
    LIKERT_MIN,
    PARTICIPANT_METRICS,
    WITHOUT_COGNITIVE,
    rubric_rows,
)
from proact.analysis.tables import read_table, write_records, write_table
from proact.errors import ConfigError, RatingsError

SHEET_COLUMNS = ("participant", "session", "metric", "question", "score")
KEY_COLUMNS = ("participant", "session", "scenario", "configuration")
CONFIGURATIONS = (FULL, WITHOUT_COGNITIVE)


def make_participant_kit(
    out_dir: str | Path,
    n_participants: int,
    scenarios: tuple[str, ...],
    per_participant: int = 2,
    seed: int = 0,
) -> dict[str, Path]:
    """Write ``participant_sheet.csv`` (blank), ``participant_key.csv``, ``rubric_participant.csv``
    and ``instructions_participant.md``."""
    if n_participants < 1 or not 1 <= per_participant <= len(scenarios):
        raise ConfigError(
            f"a participant kit needs >= 1 participant and 1 <= per_participant <= "
            f"{len(scenarios)} scenarios (got {n_participants}, {per_participant})"
        )
    rng = np.random.default_rng(seed)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    starts_full = rng.permutation(np.arange(n_participants) % 2 == 0)
    sheet, key = [], []
    for p in range(n_participants):
        pid = f"p{p + 1:02d}"
        drawn = [scenarios[i] for i in rng.choice(len(scenarios), per_participant, replace=False)]
        first = CONFIGURATIONS if starts_full[p] else CONFIGURATIONS[::-1]
        session = 0
        for j, scen in enumerate(drawn):
            for conf in first if j % 2 == 0 else first[::-1]:
                session += 1
                key.append([pid, session, scen, conf])
                for m in PARTICIPANT_METRICS:
                    sheet.append([pid, session, m, f"{BY_KEY[m].label}: {BY_KEY[m].judge}", ""])
    paths = {
        "sheet": out / "participant_sheet.csv",
        "key": out / "participant_key.csv",
        "rubric": out / "rubric_participant.csv",
        "instructions": out / "instructions_participant.md",
    }
    write_table(paths["sheet"], SHEET_COLUMNS, sheet)
    write_table(paths["key"], KEY_COLUMNS, key)
    write_records(paths["rubric"], rubric_rows(PARTICIPANT_METRICS))
    lines = [
        "# Participant questionnaire",
        "",
        f"After each session, rate every question from {LIKERT_MIN} to {LIKERT_MAX} using the markers below:",
        "",
    ]
    lines += [f"- {k}: {v}" for k, v in sorted(LIKERT_ANCHORS.items(), reverse=True)] + [""]
    for k in PARTICIPANT_METRICS:
        metric = BY_KEY[k]
        lines += [
            f"## {metric.label}",
            "",
            metric.judge,
            "",
            f"- raises the score: {metric.good}",
            f"- lowers the score: {metric.poor}",
            "",
        ]
    paths["instructions"].write_text("\n".join(lines))
    return paths


@dataclass
class ParticipantRatings:
    """Paired ratings: row ``i`` of each metric's arrays is one (participant, scenario)."""

    units: list[tuple[str, str]]  # (participant, scenario)
    full: dict[str, np.ndarray]  # metric -> (n_pairs,) scores of setting d
    without: dict[str, np.ndarray]  # metric -> (n_pairs,) scores of setting b

    def differences(self, metric: str) -> np.ndarray:
        """(n_pairs,) full minus w/o Cognitive System."""
        return self.full[metric] - self.without[metric]


def load_participant(sheet: str | Path, key: str | Path) -> ParticipantRatings:
    """Join a filled sheet with its key; every bad or missing answer is named by row in one
    :class:`~proact.errors.RatingsError`, as is a (participant, scenario) lacking one of the
    two configurations."""
    sheet_p = Path(sheet)
    rows = read_table(sheet_p, ("participant", "session", "metric", "score"))
    keyed = {(r["participant"], r["session"]): r for r in read_table(key, KEY_COLUMNS)}
    problems: list[str] = []
    score: dict[tuple[str, str, str], int] = {}
    for n, r in enumerate(rows, start=2):
        k = (r["participant"], r["session"], r["metric"])
        if (k[0], k[1]) not in keyed:
            problems.append(f"row {n}: participant {k[0]!r} session {k[1]!r} is not in the key")
        elif k[2] not in PARTICIPANT_METRICS:
            problems.append(f"row {n}: unknown metric {k[2]!r}; known: {', '.join(PARTICIPANT_METRICS)}")
        elif k in score:
            problems.append(f"row {n}: {k[0]} session {k[1]} {k[2]} answered twice")
        elif r["score"] == "":
            problems.append(f"row {n}: score is missing ({k[0]} session {k[1]} {k[2]})")
        elif r["score"] not in {str(s) for s in range(LIKERT_MIN, LIKERT_MAX + 1)}:
            problems.append(f"row {n}: score {r['score']!r} is not an integer in {LIKERT_MIN}..{LIKERT_MAX}")
        else:
            score[k] = int(r["score"])
    answered = {(r["participant"], r["session"], r["metric"]) for r in rows}
    for p, s in keyed:
        gone = [m for m in PARTICIPANT_METRICS if (p, s, m) not in answered]
        if gone:
            problems.append(f"key participant {p} session {s}: no answer for {', '.join(gone)}")
    cells: dict[tuple[str, str], dict[str, str]] = {}
    for (p, s), r in keyed.items():
        cells.setdefault((p, r["scenario"]), {})[r["configuration"]] = s
    units = sorted(cells)
    for u in units:
        if set(cells[u]) != set(CONFIGURATIONS):
            problems.append(
                f"key participant {u[0]} scenario {u[1]}: configurations {sorted(cells[u])}, "
                f"need exactly {list(CONFIGURATIONS)}"
            )
    if problems:
        raise RatingsError(sheet_p, problems)
    return ParticipantRatings(
        units=units,
        full={
            m: np.array([score[(p, cells[(p, sc)][FULL], m)] for p, sc in units], float)
            for m in PARTICIPANT_METRICS
        },
        without={
            m: np.array([score[(p, cells[(p, sc)][WITHOUT_COGNITIVE], m)] for p, sc in units], float)
            for m in PARTICIPANT_METRICS
        },
    )
