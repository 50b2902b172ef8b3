"""The observer study kit and its import (paper appendix "Observer-based evaluation").

Design. Each observer watches trials of two 60 s videos of the same topic recorded by two
different settings, played one after the other, and answers one question per metric: which
video was better, and how strongly (0 = no preference, 1 = somewhat, 2 = clearly). Every
observer sees every ordered pair of settings once (with four settings: 6 pairs x 2
presentation orders = 12 trials), so order effects cancel within each observer. The topic of
ordered pair ``k`` for observer ``o`` is ``topics[(o + k) % len(topics)]``: over any
``len(topics)`` consecutive observers each ordered pair is shown once on every topic. Trial
order is shuffled per observer (seeded). Videos are named by blind codes; the key that maps
codes to settings stays with the experimenter.

Attention checks. One instructed-response item per metric per observer (a real pair whose
question tells the observer exactly which answer to give), at a random position. A failed
check drops that observer's answers for that metric ("responses failing these checks were
excluded", per test category); the count of dropped blocks is reported.

Scoring (our reading of the paper). The chosen video gets ``+s`` and the other ``-s``, where
``s`` in {0, 1, 2} is the stated strength; the paper's example ("chosen rated 1, the other
gets -1") fixes the inverse as the negation, so every pair sums to zero and with a balanced
design the setting means sum to zero, as the paper's table does (-0.523 + 0.175 + 0.159 +
0.187 ~ 0).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from proact.analysis.rubric import BY_KEY, OBSERVER_METRICS, STRENGTH_MAX, rubric_rows
from proact.analysis.tables import read_table, write_records, write_table
from proact.errors import ConfigError, DataError, RatingsError

SHEET_COLUMNS = (
    "observer",
    "trial",
    "metric",
    "first_video",
    "second_video",
    "question",
    "chosen",
    "strength",
)
KEY_COLUMNS = (
    "observer",
    "trial",
    "metric",
    "kind",
    "topic",
    "first_setting",
    "second_setting",
    "expected_chosen",
    "expected_strength",
)
VIDEO_COLUMNS = ("video", "setting", "topic", "source")
CHOICES = ("first", "second")


def ordered_pairs(settings: tuple[str, ...]) -> list[tuple[str, str]]:
    """Every ordered pair of distinct settings: n (n - 1) trials, both orders of each pair."""
    return list(itertools.permutations(settings, 2))


def make_observer_kit(
    out_dir: str | Path,
    n_observers: int,
    topics: tuple[str, ...],
    settings: tuple[str, ...] = ("a", "b", "c", "d"),
    seed: int = 0,
    source: str = "{topic}/{setting}.mp4",
) -> dict[str, Path]:
    """Write the kit: blank ``observer_sheet.csv``, the experimenter's ``observer_key.csv``
    and ``videos.csv``, ``rubric_observer.csv`` and ``instructions_observer.md``.

    ``source`` formats the recorded file of a (setting, topic) for ``videos.csv``.
    """
    if n_observers < 1 or len(settings) < 2 or not topics:
        raise ConfigError("an observer kit needs >= 1 observer, >= 2 settings and >= 1 topic")
    if len(set(settings)) != len(settings) or len(set(topics)) != len(topics):
        raise ConfigError(f"settings {settings} and topics {topics} must be distinct")
    rng = np.random.default_rng(seed)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cells = [(s, t) for t in topics for s in settings]
    codes = [f"v{c:04d}" for c in rng.choice(10_000, size=len(cells), replace=False)]
    video = dict(zip(cells, codes, strict=True))
    pairs = ordered_pairs(settings)
    sheet, key = [], []
    for o in range(n_observers):
        oid = f"o{o + 1:03d}"
        trials = [(a, b, topics[(o + k) % len(topics)]) for k, (a, b) in enumerate(pairs)]
        order = rng.permutation(len(trials))
        # one attention item per metric, slotted into random positions of the real sequence
        checks = {
            m: (int(rng.integers(0, len(trials) + 1)), CHOICES[int(rng.integers(0, 2))])
            for m in OBSERVER_METRICS
        }
        seq: list[tuple[str, str, str, str | None]] = [(*trials[int(i)], None) for i in order]
        for m, (pos, _) in sorted(checks.items(), key=lambda kv: -kv[1][0]):
            a, b = (str(x) for x in rng.choice(settings, 2, replace=False))
            seq.insert(pos, (a, b, topics[int(rng.integers(0, len(topics)))], m))
        for n, (a, b, topic, check_metric) in enumerate(seq, start=1):
            # an attention trial asks only its one instructed question, so it adds no pair data
            for m in (check_metric,) if check_metric else OBSERVER_METRICS:
                attention = check_metric == m
                want = checks[m][1] if attention else ""
                question = (
                    f"Attention check: for this question pick the {want} video with strength 2."
                    if attention
                    else f"{BY_KEY[m].label}: {BY_KEY[m].judge} Which video, and how "
                    f"strongly (0 none, 1 somewhat, 2 clearly)?"
                )
                sheet.append([oid, n, m, video[(a, topic)], video[(b, topic)], question, "", ""])
                key.append(
                    [
                        oid,
                        n,
                        m,
                        "attention" if attention else "pair",
                        topic,
                        a,
                        b,
                        want,
                        str(STRENGTH_MAX) if attention else "",
                    ]
                )
    paths = {
        "sheet": out / "observer_sheet.csv",
        "key": out / "observer_key.csv",
        "videos": out / "videos.csv",
        "rubric": out / "rubric_observer.csv",
        "instructions": out / "instructions_observer.md",
    }
    write_table(paths["sheet"], SHEET_COLUMNS, sheet)
    write_table(paths["key"], KEY_COLUMNS, key)
    write_table(
        paths["videos"],
        VIDEO_COLUMNS,
        [[video[(s, t)], s, t, source.format(setting=s, topic=t)] for s, t in cells],
    )
    write_records(paths["rubric"], rubric_rows(OBSERVER_METRICS))
    paths["instructions"].write_text(_instructions())
    return paths


def _instructions() -> str:
    lines = [
        "# Observer instructions",
        "",
        "Each trial plays two videos of about one minute, one after the other, of a robot in the same "
        "situation. For each question, decide which of the two was better on that quality and fill in "
        "`chosen` (`first` or `second`) and `strength` (0 = no preference, 1 = somewhat better, "
        "2 = clearly better). With strength 0, `chosen` may stay empty.",
        "",
        "Judge only what the question asks; use the markers below. Some questions tell you exactly "
        "what to answer: follow them.",
        "",
    ]
    for k in OBSERVER_METRICS:
        m = BY_KEY[k]
        lines += [
            f"## {m.label}",
            "",
            m.judge,
            "",
            f"- counts in favour: {m.good}",
            f"- counts against: {m.poor}",
            "",
        ]
    return "\n".join(lines)


@dataclass
class ObserverRatings:
    """Valid pair answers after attention exclusions, one entry per answer.

    ``score_second`` is the signed score of the second video (+s when it was chosen, -s
    when the first was); the first video's score is its negation.
    """

    settings: tuple[str, ...]
    observer: np.ndarray  # (n,) str
    metric: np.ndarray  # (n,) str
    topic: np.ndarray  # (n,) str
    first: np.ndarray  # (n,) str
    second: np.ndarray  # (n,) str
    score_second: np.ndarray  # (n,) int in -2..2
    observers_total: int = 0
    excluded_blocks: list[tuple[str, str]] = field(default_factory=list)  # (observer, metric) dropped

    def per_observer_means(self, metric: str) -> tuple[list[str], np.ndarray]:
        """(observer ids, (n_obs, n_settings) mean signed score each setting received)."""
        sel = self.metric == metric
        ids = sorted(set(self.observer[sel].tolist()))
        idx = {o: i for i, o in enumerate(ids)}
        col = {s: j for j, s in enumerate(self.settings)}
        tot = np.zeros((len(ids), len(self.settings)))
        cnt = np.zeros_like(tot)
        for o, a, b, y in zip(
            self.observer[sel], self.first[sel], self.second[sel], self.score_second[sel], strict=True
        ):
            i = idx[o]
            tot[i, col[b]] += y
            tot[i, col[a]] -= y
            cnt[i, col[a]] += 1
            cnt[i, col[b]] += 1
        if (cnt == 0).any():
            raise DataError(
                None,
                f"{metric}: some observers never saw some settings; the per-observer "
                "comparison needs every setting in every observer's list",
            )
        return ids, tot / cnt


def load_observer(sheet: str | Path, key: str | Path) -> ObserverRatings:
    """Join a filled ``observer_sheet.csv`` with its ``observer_key.csv`` and validate it.

    Every bad row (unknown or missing answer row, chosen not first/second, strength not
    0..2, a preference without a choice) is collected and raised together as one
    :class:`~proact.errors.RatingsError`; failed attention checks are not errors: they drop
    the observer's block for that metric.
    """
    sheet_p = Path(sheet)
    rows = read_table(sheet_p, ("observer", "trial", "metric", "chosen", "strength"))
    keyed = {(r["observer"], r["trial"], r["metric"]): r for r in read_table(key, KEY_COLUMNS)}
    problems: list[str] = []
    answers: dict[tuple[str, str, str], tuple[str, int]] = {}
    for n, r in enumerate(rows, start=2):
        k = (r["observer"], r["trial"], r["metric"])
        if k not in keyed:
            problems.append(f"row {n}: observer {k[0]!r} trial {k[1]!r} metric {k[2]!r} is not in the key")
            continue
        if k in answers:
            problems.append(f"row {n}: observer {k[0]} trial {k[1]} {k[2]} answered twice")
            continue
        ch, st = r["chosen"].lower(), r["strength"]
        if st == "":
            problems.append(f"row {n}: strength is missing ({k[0]} trial {k[1]} {k[2]})")
            continue
        if st not in {str(s) for s in range(STRENGTH_MAX + 1)}:
            problems.append(f"row {n}: strength {st!r} is not one of 0..{STRENGTH_MAX}")
            continue
        if ch not in CHOICES and not (ch in ("", "none") and st == "0"):
            problems.append(
                f"row {n}: chosen {r['chosen']!r} must be 'first' or 'second'"
                + (" (empty only with strength 0)" if ch in ("", "none") else "")
            )
            continue
        answers[k] = (ch, int(st))
    seen = {(r["observer"], r["trial"], r["metric"]) for r in rows}
    missing = [k for k in keyed if k not in seen]
    problems += [
        f"key row observer {o} trial {t} {m}: no answer row in the sheet" for o, t, m in missing[:50]
    ]
    if len(missing) > 50:
        problems.append(f"... and {len(missing) - 50} more unanswered key rows")
    if problems:
        raise RatingsError(sheet_p, problems)
    failed = sorted(
        {
            (k[0], k[2])
            for k, r in keyed.items()
            if r["kind"] == "attention" and answers[k] != (r["expected_chosen"], int(r["expected_strength"]))
        }
    )
    drop = set(failed)
    keep = [(k, r) for k, r in keyed.items() if r["kind"] == "pair" and (k[0], k[2]) not in drop]
    settings = tuple(
        sorted({r["first_setting"] for r in keyed.values()} | {r["second_setting"] for r in keyed.values()})
    )

    def signed(k: tuple[str, str, str]) -> int:
        ch, st = answers[k]
        return st if ch == "second" else -st if ch == "first" else 0

    return ObserverRatings(
        settings=settings,
        observer=np.array([k[0] for k, _ in keep], dtype=object),
        metric=np.array([k[2] for k, _ in keep], dtype=object),
        topic=np.array([r["topic"] for _, r in keep], dtype=object),
        first=np.array([r["first_setting"] for _, r in keep], dtype=object),
        second=np.array([r["second_setting"] for _, r in keep], dtype=object),
        score_second=np.array([signed(k) for k, _ in keep], dtype=int),
        observers_total=len({k[0] for k in keyed}),
        excluded_blocks=failed,
    )
