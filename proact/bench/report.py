"""ProActBench reports: results.json, REPORT.md, plots, the annotation sheet and its import.

* ``write_report(results, out_dir, logs)`` writes ``results.json``, ``REPORT.md``,
  ``annotation_sheet.csv`` and ``plots/`` (motivation score per cycle over session time
  with the decision window shaded, one grid per condition; prompt tokens per cycle).
* ``import_ratings(sheet, results_json)`` reads a filled-in sheet (any number of
  annotators; one row per annotator x trial), averages the 1-5 Gesture / Dialogue /
  Locomotion / Overall ratings per condition, computes the annotated failure rate (share of
  rated trials marked as not matching the expected behaviour), stores them under
  ``conditions[c]["ratings"]`` and rewrites REPORT.md so the table shows them.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

from proact._lazy import require
from proact.bench.logs import RunLog
from proact.cognitive.conditions import CONDITIONS
from proact.cognitive.trigger import TRIGGER_THRESHOLD
from proact.errors import DataError

# the paper's Table 3 (for orientation only; a different suite, model and protocol)
PAPER_TABLE3: dict[str, dict[str, Any]] = {
    "full": {
        "precision": 0.878,
        "recall": 0.800,
        "latency_s": 3.7,
        "gesture": 4.34,
        "dialogue": 4.21,
        "locomotion": 4.50,
        "overall": 4.35,
        "failure_rate": 0.167,
    },
    "no_motivation": {
        "precision": 0.730,
        "recall": 0.722,
        "latency_s": 3.8,
        "gesture": 3.53,
        "dialogue": 3.30,
        "locomotion": 4.55,
        "overall": 3.79,
        "failure_rate": 0.275,
    },
    "direct_llm": {
        "precision": 0.600,
        "recall": 0.500,
        "latency_s": 5.4,
        "gesture": 3.53,
        "dialogue": 3.15,
        "locomotion": 4.40,
        "overall": 3.69,
        "failure_rate": 0.325,
    },
    "behavioral_only": {
        "precision": None,
        "recall": None,
        "latency_s": 4.7,
        "gesture": 3.37,
        "dialogue": 3.10,
        "locomotion": 4.23,
        "overall": 3.57,
        "failure_rate": 0.300,
    },
}
CONDITION_LABEL = {name: c.label for name, c in CONDITIONS.items()}
#: how the per-cycle prompt counts are named, by the log's token_unit
TOKEN_LABEL: dict[str | None, str] = {
    "tokens": "Prompt tokens per cycle (the backend's reported usage)",
    "words": "Prompt words per cycle (whitespace word counts reported by the server, not tokens)",
    None: "Prompt tokens per cycle (count unit not recorded)",
}
RATING_DIMS = ("gesture", "dialogue", "locomotion", "overall")
SHEET_COLUMNS = (
    "condition",
    "case",
    "repeat",
    "polarity",
    "outcome",
    "trigger_t",
    "expected_channels",
    "expected_behavior",
    "gesture_output",
    "dialogue_output",
    "locomotion_output",
    "matches_expected",
    *RATING_DIMS,
    "annotator",
    "notes",
)


def _fmt(v: Any, pct: bool = False, nd: int = 3) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "--"
    if pct:
        return f"{100 * v:.1f}%"
    return f"{v:.{nd}f}" if isinstance(v, float) else str(v)


def cell(v: Any) -> str:
    """A Markdown table cell: ``|`` escaped and line breaks written as ``<br>`` (a title with
    either would otherwise break the table)."""
    text = str(v).replace("\\", "\\\\").replace("|", "\\|")
    return "<br>".join(part.strip() for part in text.replace("\r\n", "\n").replace("\r", "\n").split("\n"))


def row(*cells: Any) -> str:
    """One Markdown table row, every cell through :func:`cell`."""
    return "| " + " | ".join(cell(c) for c in cells) + " |"


def _order(conds: dict[str, Any]) -> list[str]:
    # the paper's Table 3 rows in its order, then the other registered conditions
    pref = list(PAPER_TABLE3) + [c for c in CONDITIONS if c not in PAPER_TABLE3]
    return [c for c in pref if c in conds] + sorted(c for c in conds if c not in pref)


def _main_table(conds: dict[str, Any]) -> list[str]:
    """The paper's Table 3 layout, one row per condition."""
    lines: list[str] = []
    lines += [
        "",
        "## Main table (paper Table 3 layout)",
        "",
        "| Condition | Prec. | Recall | F1 | Latency (s) | False-alarm rate | Decision fail. | System fail. "
        "| Gesture | Dialogue | Loco. | Overall | Annot. fail. |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in _order(conds):
        m = conds[c]
        r = m.get("ratings") or {}
        lines.append(
            row(
                CONDITION_LABEL.get(c, c),
                _fmt(m["precision"]),
                _fmt(m["recall"]),
                _fmt(m["f1"]),
                _fmt(m["latency_s"], nd=2),
                _fmt(m["false_alarm_rate"], pct=True),
                _fmt(m["decision_failure_rate"], pct=True),
                _fmt(m["system_failure_rate"], pct=True),
                *(_fmt(r.get(d), nd=2) for d in RATING_DIMS),
                _fmt(r.get("annotated_failure_rate"), pct=True),
            )
        )
    return lines


def _paper_table() -> list[str]:
    """The paper's own Table 3, for orientation."""
    lines: list[str] = []
    lines += [
        "",
        "Paper (its own 40 recorded sessions, GPT-5.1, annotator latency; for orientation):",
        "",
        "| Condition | Prec. | Recall | Latency (s) | Gesture | Dialogue | Loco. | Overall | Fail. rate |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for c, p in PAPER_TABLE3.items():
        lines.append(
            row(
                CONDITION_LABEL[c],
                _fmt(p["precision"]),
                _fmt(p["recall"]),
                p["latency_s"],
                p["gesture"],
                p["dialogue"],
                p["locomotion"],
                p["overall"],
                _fmt(p["failure_rate"], pct=True),
            )
        )
    return lines


def _condition_section(c: str, m: dict[str, Any]) -> list[str]:
    """Condition ``c``'s own section: counts, pairs, taxonomy, recall breakdowns, tokens."""
    lines: list[str] = []
    lines += [
        f"## {CONDITION_LABEL.get(c, c)} (`{c}`)",
        "",
        f"TP {m['TP']}, FP {m['FP']}, FN {m['FN']}, TN {m['TN']} over {m['n_trials']} trials "
        f"({m['repeats']} repeats), {m['n_cycles']} cycles; early-trigger rate "
        f"{_fmt(m['early_trigger_rate'], pct=True)}, off-window triggers per trial "
        f"{_fmt(m['off_window_triggers_per_trial'], nd=2)}, channel recall {_fmt(m['channel_recall'])}, "
        f"window-free precision/recall {_fmt(m.get('precision_anytime'))}/{_fmt(m.get('recall_anytime'))}, "
        f"hit latency median {_fmt(m['latency_hit_median_s'], nd=2)} s; right behaviour "
        f"{_fmt(m.get('right_behaviour_rate'))} (recall {_fmt(m['recall'])}), wrong-reason hits "
        f"{m.get('wrong_reason_hits', '-')} (`proact/bench/behaviour.py`; dialogue judged by "
        f"{m.get('dialogue_judge', 'presence only (an older result)')}).",
        "",
        "| Trap / positive pair | Rejection | Paired detection |",
        "|---|---|---|",
    ]
    for p in m["pairs"]:
        lines.append(
            row(
                p["name"],
                f"{p['rejection']}/{p['rejection_of']}",
                f"{p['paired_detection']}/{p['paired_detection_of']}",
            )
        )
    tax = m["taxonomy"]
    lines += [
        "",
        f"Missed-need taxonomy (N = {m['taxonomy_cycles']} cycles of positive trials): "
        + "; ".join(
            f"{k.replace('_', ' ')} {v['cycles']} ({_fmt(v['rate'], pct=True)})" for k, v in tax.items()
        ),
        "",
        "Repeat consistency (positives): "
        + ", ".join(f"{k} {v}" for k, v in sorted(m["consistency_counts"].items())),
        "",
        "Recall by category: "
        + ", ".join(
            f"{k} {_fmt(v['recall'], nd=2)}" for k, v in m["by_category"].items() if v["recall"] is not None
        ),
        "",
        "Recall by need type: "
        + ", ".join(f"{k} {_fmt(v['recall'], nd=2)}" for k, v in m["by_need"].items()),
        "",
    ]
    tok = m["tokens_per_cycle"]
    what = TOKEN_LABEL.get(tok.get("unit"), TOKEN_LABEL[None])
    if tok.get("mean") is not None and tok["max"] == 0:
        lines += ["Prompt tokens per cycle: none (this condition makes no LLM calls).", ""]
    elif tok.get("mean") is not None:
        lines += [f"{what}: mean {tok['mean']:.0f}, median {tok['median']:.0f}, max {tok['max']:.0f}.", ""]
    return lines


def markdown(results: dict[str, Any]) -> str:
    conds = results["conditions"]
    run = results.get("run", {})
    lines = ["# ProActBench results", ""]
    lines.append(
        f"Suite `{results.get('suite')}` v{results.get('suite_version')}; "
        + ", ".join(f"{k}: {v}" for k, v in run.get("summary", {}).items())
    )
    lines += _main_table(conds) + _paper_table()
    lines += [
        "",
        "Ratings come from `python -m proact.bench import-ratings sheet=...` (blank until imported).",
        "Definitions of every metric: `proact/bench/scoring.py` (module docstring). Latency counts a miss as "
        f"{next(iter(conds.values()))['miss_latency_s'] if conds else 10} s.",
        "",
    ]
    for c in _order(conds):
        lines += _condition_section(c, conds[c])
    if run:
        lines += [
            "## Run",
            "",
            "```",
            json.dumps({k: v for k, v in run.items() if k != "summary"}, indent=1),
            "```",
            "",
        ]
    return "\n".join(lines)


def _plt():
    mpl = require("matplotlib", "ProActBench plots")
    mpl.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_scores(log: RunLog, path: Path, threshold: int = TRIGGER_THRESHOLD) -> Path:
    """Grid: per case, max motivation score per cycle (all repeats), window shaded, triggers marked."""
    plt = _plt()
    cases = sorted(log.cases)
    ncol = 5
    nrow = math.ceil(len(cases) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.0 * ncol, 1.7 * nrow), sharey=True, squeeze=False)
    colors = ("tab:blue", "tab:orange", "tab:purple", "tab:brown", "tab:pink")
    for ax, cid in zip(axes.flat, cases, strict=False):
        ann = log.cases[cid]
        ax.axvspan(ann.t0, ann.t1, color="tab:green" if ann.polarity == "positive" else "tab:red", alpha=0.2)
        ax.axhline(threshold, color="grey", lw=0.6, ls="--")
        for (case, rep), trial in sorted(log.trials.items()):
            if case != cid:
                continue
            cyc = sorted(trial.cycles, key=lambda c: c.k)
            xs = [c.t_end for c in cyc]
            ys = [c.max_score if c.max_score is not None else 0 for c in cyc]
            col = colors[rep % len(colors)]
            ax.plot(xs, ys, lw=0.8, color=col, drawstyle="steps-post")
            trig = [(c.t_end, ys[i]) for i, c in enumerate(cyc) if c.action and not c.failed]
            if trig:
                ax.scatter(*zip(*trig, strict=True), s=8, color=col, zorder=3)
            fails = [c.t_end for c in cyc if c.failed]
            if fails:
                ax.scatter(fails, [0.3] * len(fails), marker="x", s=10, color="black", zorder=3)
        ax.set_title(cid, fontsize=7)
        ax.set_xlim(0, ann.duration)
        ax.set_ylim(0, 5.5)
        ax.tick_params(labelsize=6)
    for ax in list(axes.flat)[len(cases) :]:
        ax.axis("off")
    fig.suptitle(
        f"{log.condition}: max motivation score per cycle (dots: action; x: failed cycle; "
        "green: need window, red: trap window)",
        fontsize=9,
    )
    # tight_layout on a 40-panel grid costs seconds; fixed margins do the same job here
    fig.subplots_adjust(
        left=0.04, right=0.99, bottom=0.04, top=1 - 0.9 / (1.7 * nrow), wspace=0.15, hspace=0.6
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=70)
    plt.close(fig)
    return path


def plot_tokens(results: dict[str, Any], path: Path) -> Path | None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 3.2))
    drawn = False
    for c in _order(results["conditions"]):
        tok = results["conditions"][c]["tokens_per_cycle"]
        bins = tok.get("bins") or []
        if bins:
            ax.plot(
                [b["t"] for b in bins],
                [b["mean"] for b in bins],
                marker="o",
                ms=3,
                label=f"{c} ({tok.get('unit') or 'unit not recorded'})",
            )
            drawn = True
    if not drawn:
        plt.close(fig)
        return None
    ax.set_xlabel("session time (s, bin start)")
    ax.set_ylabel("prompt tokens (or words, see legend) per cycle")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def write_sheet(results: dict[str, Any], logs: list[RunLog], path: Path) -> Path:
    """One row per trial for annotators: expected behaviour next to what the system did."""
    path.parent.mkdir(parents=True, exist_ok=True)
    anns = {cid: a for log in logs for cid, a in log.cases.items()}
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=SHEET_COLUMNS)
        w.writeheader()
        for c in _order(results["conditions"]):
            for t in results["conditions"][c]["trials"]:
                plan = t.get("first_plan") or {}
                ann = anns[t["case"]]
                w.writerow(
                    {
                        "condition": c,
                        "case": t["case"],
                        "repeat": t["repeat"],
                        "polarity": t["polarity"],
                        "outcome": t["outcome"],
                        "trigger_t": t["trigger_t"] if t["trigger_t"] is not None else "",
                        "expected_channels": "+".join(ann.channels) or "(silence)",
                        "expected_behavior": ann.behavior,
                        "gesture_output": plan.get("motion_intent", ""),
                        "dialogue_output": plan.get("dialogue_prefill", ""),
                        "locomotion_output": "; ".join(
                            f"{m['action']} {m['direction']} {m['magnitude']}"
                            for m in plan.get("locomotion", [])
                            if m["action"] != "idle"
                        ),
                        **{k: "" for k in ("matches_expected", *RATING_DIMS, "annotator", "notes")},
                    }
                )
    return path


def write_report(
    results: dict[str, Any], out_dir: Path, logs: list[RunLog], plots: bool = True
) -> dict[str, Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {}
    if plots:
        for log in logs:
            paths[f"scores_{log.condition}"] = plot_scores(
                log, out_dir / "plots" / f"scores_{log.condition}.png", log.header.threshold
            )
        tok = plot_tokens(results, out_dir / "plots" / "tokens_per_cycle.png")
        if tok:
            paths["tokens"] = tok
    paths["sheet"] = write_sheet(results, logs, out_dir / "annotation_sheet.csv")
    results.setdefault("run", {})["files"] = {k: str(p.relative_to(out_dir)) for k, p in paths.items()}
    paths["results"] = out_dir / "results.json"
    paths["results"].write_text(json.dumps(results, indent=1, sort_keys=True) + "\n")
    paths["report"] = out_dir / "REPORT.md"
    paths["report"].write_text(markdown(results))
    return paths


def _rating(path: Path, row_no: int, col: str, value: str) -> int | None:
    value = (value or "").strip()
    if not value:
        return None
    try:
        v = int(value)
    except ValueError:
        raise DataError(path, f"row {row_no}: column {col}: {value!r} is not an integer 1-5") from None
    if not 1 <= v <= 5:
        raise DataError(path, f"row {row_no}: column {col}: {v} is outside 1-5")
    return v


def read_ratings(sheet: Path | str) -> dict[str, dict[str, Any]]:
    """Per-condition rating means from a filled-in annotation sheet."""
    sheet = Path(sheet)
    if not sheet.is_file():
        raise DataError(sheet, "no such annotation sheet")
    with sheet.open(newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        missing = [
            c
            for c in ("condition", "case", "repeat", "matches_expected", *RATING_DIMS)
            if c not in (reader.fieldnames or [])
        ]
        if missing:
            raise DataError(sheet, f"missing column(s): {', '.join(missing)}")
        acc: dict[str, dict[str, list]] = {}
        for i, row in enumerate(reader, start=2):
            cond = (row.get("condition") or "").strip()
            if not cond:
                raise DataError(sheet, f"row {i}: column condition is empty")
            a = acc.setdefault(cond, {d: [] for d in (*RATING_DIMS, "matches")})
            for d in RATING_DIMS:
                v = _rating(sheet, i, d, row.get(d, ""))
                if v is not None:
                    a[d].append(v)
            m = (row.get("matches_expected") or "").strip().lower()
            if m:
                if m not in ("y", "n", "yes", "no", "1", "0", "true", "false"):
                    raise DataError(sheet, f"row {i}: column matches_expected: {m!r} is not y/n")
                a["matches"].append(m in ("y", "yes", "1", "true"))
    out = {}
    for cond, a in acc.items():
        out[cond] = {d: (sum(a[d]) / len(a[d]) if a[d] else None) for d in RATING_DIMS}
        out[cond]["n_rated"] = max((len(a[d]) for d in RATING_DIMS), default=0)
        out[cond]["n_match_judged"] = len(a["matches"])
        out[cond]["annotated_failure_rate"] = (
            sum(not x for x in a["matches"]) / len(a["matches"]) if a["matches"] else None
        )
    return out


def import_ratings(sheet: Path | str, results_path: Path | str) -> dict[str, Any]:
    results_path = Path(results_path)
    if results_path.is_dir():
        results_path = results_path / "results.json"
    if not results_path.is_file():
        raise DataError(results_path, "no results.json to import ratings into")
    results = json.loads(results_path.read_text())
    ratings = read_ratings(sheet)
    unknown = sorted(set(ratings) - set(results["conditions"]))
    if unknown:
        raise DataError(Path(sheet), f"conditions not in {results_path.name}: {', '.join(unknown)}")
    for cond, r in ratings.items():
        results["conditions"][cond]["ratings"] = r
    results_path.write_text(json.dumps(results, indent=1, sort_keys=True) + "\n")
    (results_path.parent / "REPORT.md").write_text(markdown(results))
    return results
