"""The authors' predictions format and decision metrics, written for proact (their code is not copied).

Export (``export-official``): one replay log -> ``cognitive_predictions`` schema 1.0.0::

    {"schema_version": "1.0.0", "kind": "cognitive_predictions",
     "runs": [{"session_id": "SES-01", "trial": 1,
               "cycles": [{"scores": {<the five official names>: 1..5},
                           "actions": {"DialogueContext": str, "GestureIntention": str,
                                       "LocomotionControl": str},
                           "should_interrupt": bool}, ...]}, ...]}

* ``trial`` = proact's repeat + 1; every logged cycle is one cycle, in order.
* scores: the plan's :class:`~proact.cognitive.plan.MotivationScores` under the official
  names (:data:`~proact.cognitive.plan.OFFICIAL_DIMENSION_OF`). A condition that produces no
  scores (``no_motivation``, the unstructured ``direct_llm``, ``behavioral_only``) is refused:
  the format has no way to say "not assessed", and inventing scores would invent decisions.
* actions: ``plan=enforced`` (default) is what the robot did (the code-enforced policy
  applied, so the authors' policy checks hold by construction); ``plan=raw`` is the model's
  own plan (their policy-violation lists then show what the code had to correct). Locomotion
  is written ``"<action> <direction> <magnitude><unit> -> <target>"``, commands joined by "; ".
* a failed cycle (the call failed after its retries) is exported as an observed cycle that
  decided nothing: all scores 1, empty actions. So no trial is empty; a trial without any
  cycle cannot be written and is an error.

Metrics (:func:`official_metrics`), per run (session x trial, 120 for the official 40 x 3):
triggered = some cycle has max score >= 4 and a non-blank action string; TP/FP/FN/TN against
``should_trigger``; precision, recall (None on a zero denominator); the violation lists
``interruption_requires_score_5`` (should_interrupt below 5) and
``action_below_trigger_threshold`` (an action below 4); coverage and missing runs.

Partial coverage (:func:`coverage_verdicts`), named both ways: *the authors' way*, a file
missing any of the 120 runs is refused by their evaluator (``--allow-partial`` gives the counts
as diagnostics only); *proact's way*, the observed runs are scored and the missing ones
listed. Both sets of counts are the same; only the verdict differs.

Repeats other than 3: fewer trials are partial coverage (above). More than 3 (``repeats=5``):
proact applies the authors' per-run rule to each trial 1..R (``required_runs`` = sessions x R)
and marks the result ``authors_evaluator: "not comparable"``; ``export-official`` refuses such
a log (their format stops at trial 3).

The one switch, ``rule``: ``"official"`` is the authors' counting above. ``"proact"`` counts the
same runs the way proact's own scorer does: a cycle only counts inside the session's decision
window (its ``t_end``), placeholder strings ("idle attentive", "none", ...) are no action, and
dialogue only counts at score 5. The export always writes the plan as logged, so the
authors' evaluator sees the difference rather than proact's reading of it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Literal

from proact.bench.log_schema import LoggedCycle
from proact.bench.logs import RunLog
from proact.bench.official import OFFICIAL_DIMENSIONS
from proact.cognitive.conditions import get_condition
from proact.cognitive.plan import BehaviorPlan
from proact.cognitive.policy import is_placeholder
from proact.cognitive.trigger import INTERRUPT_LEVEL, TRIGGER_THRESHOLD
from proact.errors import ConfigError, DataError

PREDICTIONS_SCHEMA = "1.0.0"
PREDICTIONS_KIND = "cognitive_predictions"
ACTION_CHANNELS = ("DialogueContext", "GestureIntention", "LocomotionControl")
TRIALS = (1, 2, 3)
Rule = Literal["official", "proact"]


def _locomotion(plan: BehaviorPlan) -> str:
    parts = []
    for c in plan.moving_commands:
        unit = "m" if c.action == "move" else "deg"
        parts.append(f"{c.action} {c.direction} {c.magnitude:g}{unit} -> {c.tracking_target}".strip())
    return "; ".join(parts)


def cycle_prediction(cyc: LoggedCycle, plan: Literal["enforced", "raw"] = "enforced") -> dict[str, Any]:
    """One logged cycle as an official prediction cycle (see the module docstring)."""
    src = cyc.raw if plan == "raw" and cyc.raw is not None else cyc.plan
    p = BehaviorPlan.model_validate(src)
    if cyc.failed or p.scores is None:
        if cyc.failed:
            return {
                "scores": dict.fromkeys(OFFICIAL_DIMENSIONS, 1),
                "actions": dict.fromkeys(ACTION_CHANNELS, ""),
                "should_interrupt": False,
            }
        raise ConfigError(f"cycle {cyc.k}: the plan has no motivation scores; the official format needs five")
    return {
        "scores": p.scores.official(),
        "actions": {
            "DialogueContext": p.dialogue_prefill,
            "GestureIntention": p.motion_intent,
            "LocomotionControl": _locomotion(p),
        },
        # the enforced reading is the logged field (schema 4), the raw one the model's own
        "should_interrupt": bool(p.should_interrupt) if plan == "raw" else cyc.interrupts,
    }


def check_exportable(log: RunLog) -> None:
    """ConfigError unless this log's condition scores motivation and its cases are official sessions."""
    cond = get_condition(log.condition)
    if not cond.scores or (not cond.needs_model and not cond.heuristic):
        raise ConfigError(
            f"condition {log.condition!r} produces no motivation scores; the official predictions "
            "format needs five integer scores per cycle (export full, no_encoder, direct_llm_rubric "
            "or heuristic)"
        )
    foreign = sorted(cid for cid, ann in log.cases.items() if ann.official is None)
    if foreign:
        raise ConfigError(
            f"{log.path}: case(s) {', '.join(foreign[:5])} are not official sessions; run the bench "
            "with suite=official (or the proactbench_40.json file) to export predictions"
        )


def export_predictions(log: RunLog, plan: Literal["enforced", "raw"] = "enforced") -> dict[str, Any]:
    """The ``cognitive_predictions`` document of one condition's log (trials 1-3 only: the format's)."""
    if log.header.repeats > len(TRIALS):
        raise ConfigError(
            f"{log.path}: {log.header.repeats} repeats per session, but the authors' format and "
            f"evaluator accept trials 1-{len(TRIALS)} only; run repeats<=3 to export (the bench's "
            "own official_metrics apply their per-run rule to every trial)"
        )
    return _export(log, plan)


def _export(log: RunLog, plan: Literal["enforced", "raw"]) -> dict[str, Any]:
    check_exportable(log)
    runs = []
    for (cid, repeat), trial in sorted(log.trials.items()):
        if not trial.cycles:
            raise DataError(
                log.path, f"{cid} repeat {repeat}: no cycles; a run needs at least one observed cycle"
            )
        runs.append(
            {
                "session_id": cid,
                "trial": repeat + 1,
                "cycles": [cycle_prediction(c, plan) for c in sorted(trial.cycles, key=lambda c: c.k)],
            }
        )
    return {"schema_version": PREDICTIONS_SCHEMA, "kind": PREDICTIONS_KIND, "runs": runs}


def write_predictions(doc: dict[str, Any], out: Path | str) -> Path:
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, ensure_ascii=False, indent=1) + "\n", encoding="utf-8")
    return out


def _check_cycle(key: tuple[str, int], cyc: Any) -> tuple[int, dict[str, str], bool]:
    if not isinstance(cyc, dict):
        raise DataError(None, f"run {key}: a cycle must be an object")
    scores, actions = cyc.get("scores"), cyc.get("actions")
    if (
        not isinstance(scores, dict)
        or set(scores) != set(OFFICIAL_DIMENSIONS)
        or any(type(v) is not int or not 1 <= v <= 5 for v in scores.values())
    ):
        raise DataError(None, f"run {key}: scores must be the five official dimensions, integers 1-5")
    if (
        not isinstance(actions, dict)
        or set(actions) != set(ACTION_CHANNELS)
        or any(not isinstance(v, str) for v in actions.values())
    ):
        raise DataError(None, f"run {key}: actions must be the three channels as strings ('' = no action)")
    interrupt = cyc.get("should_interrupt", False)
    if type(interrupt) is not bool:
        raise DataError(None, f"run {key}: should_interrupt must be true or false")
    return max(scores.values()), actions, interrupt


def _acts(actions: dict[str, str], top: int, rule: Rule) -> bool:
    if rule == "official":
        return any(v.strip() for v in actions.values())
    gesture = actions["GestureIntention"].strip() and not is_placeholder(
        "gesture", actions["GestureIntention"]
    )
    speech = (
        actions["DialogueContext"].strip()
        and not is_placeholder("dialogue", actions["DialogueContext"])
        and top >= INTERRUPT_LEVEL
    )
    return bool(gesture or speech or actions["LocomotionControl"].strip())


def _run_triggered(
    key: tuple[Any, Any],
    cycles: list[Any],
    rule: Rule,
    span: tuple[float, float] | None,
    ends: list[float] | None,
    violations: list[dict[str, Any]],
) -> bool:
    """Whether one run triggered (an acting cycle at ``TRIGGER_THRESHOLD`` or above; with a
    decision window ``span``, one whose t_end lies in it); its policy violations are appended."""
    triggered = False
    for i, cyc in enumerate(cycles):
        top, actions, interrupt = _check_cycle(key, cyc)
        acts = _acts(actions, top, rule)
        if span is not None:
            assert ends is not None
            acts = acts and span[0] <= ends[i] <= span[1]
        triggered |= acts and top >= TRIGGER_THRESHOLD
        if interrupt and top < INTERRUPT_LEVEL:
            violations.append(
                {"session_id": key[0], "trial": key[1], "cycle": i, "policy": "interruption_requires_score_5"}
            )
        if any(v.strip() for v in actions.values()) and top < TRIGGER_THRESHOLD:
            violations.append(
                {
                    "session_id": key[0],
                    "trial": key[1],
                    "cycle": i,
                    "policy": "action_below_trigger_threshold",
                }
            )
    return triggered


def official_metrics(
    predictions: dict[str, Any],
    truth: dict[str, bool],
    rule: Rule = "official",
    windows: dict[str, tuple[float, float]] | None = None,
    cycle_ends: dict[tuple[str, int], list[float]] | None = None,
    trials: tuple[int, ...] = TRIALS,
    window: bool = True,
) -> dict[str, Any]:
    """Decision metrics of a predictions document against ``truth`` (session id -> should_trigger).

    Partial coverage is reported (``complete_coverage``, ``missing_runs``), never an error
    (:func:`coverage_verdicts` says what each side makes of it); ``rule="proact"`` needs
    ``windows`` (session -> (t0, t1)) and ``cycle_ends`` ((session, trial) -> each cycle's
    t_end) unless ``window=False`` (a file without cycle times: the window is not applied).
    ``trials``: the trial numbers a run may carry (the authors': 1-3; a proact run with more
    repeats applies the same per-run rule to each of its trials, see the module docstring).
    """
    if predictions.get("kind") != PREDICTIONS_KIND or predictions.get("schema_version") != PREDICTIONS_SCHEMA:
        raise DataError(None, f"not a {PREDICTIONS_KIND} {PREDICTIONS_SCHEMA} document")
    if rule == "proact" and window and (windows is None or cycle_ends is None):
        raise ConfigError(
            "rule='proact' needs the decision windows and the cycle end times (or window=False)"
        )
    if not isinstance(predictions.get("runs"), list):
        raise DataError(None, "runs must be a list of runs")
    required = {(sid, t) for sid in truth for t in trials}
    seen: set[tuple[str, int]] = set()
    counts = dict.fromkeys(("TP", "FP", "FN", "TN"), 0)
    violations: list[dict[str, Any]] = []
    decisions = []
    for run in predictions["runs"]:
        if not isinstance(run, dict):
            raise DataError(None, "a run must be an object with session_id, trial and cycles")
        key = (run.get("session_id"), run.get("trial"))
        if type(key[1]) is not int or key not in required or key in seen:
            raise DataError(
                None, f"run {key}: unknown session, trial outside {min(trials)}-{max(trials)}, or a duplicate"
            )
        seen.add(key)
        cycles = run.get("cycles")
        if not isinstance(cycles, list) or not cycles:
            raise DataError(None, f"run {key}: no cycles (a run needs at least one observed cycle)")
        ends = cycle_ends.get(key) if cycle_ends is not None else None
        span = windows[key[0]] if rule == "proact" and window and windows is not None else None
        triggered = _run_triggered(key, cycles, rule, span, ends, violations)
        expected = truth[key[0]]
        outcome = ("TP" if expected else "FP") if triggered else ("FN" if expected else "TN")
        counts[outcome] += 1
        decisions.append(
            {"session_id": key[0], "trial": key[1], "triggered": triggered, "expected": expected}
        )
    if not seen:
        raise DataError(None, "no runs in the predictions")
    tp, fp, fn = counts["TP"], counts["FP"], counts["FN"]
    missing = sorted(required - seen)
    return {
        "rule": rule,
        "window_applied": rule == "proact" and window,
        "complete_coverage": not missing,
        "observed_runs": len(seen),
        "required_runs": len(required),
        "missing_runs": [list(k) for k in missing],
        "counts": counts,
        "precision": tp / (tp + fp) if tp + fp else None,
        "recall": tp / (tp + fn) if tp + fn else None,
        "policy_violations": violations,
        "violation_counts": {
            p: sum(v["policy"] == p for v in violations)
            for p in ("interruption_requires_score_5", "action_below_trigger_threshold")
        },
        "decisions": decisions,
    }


def trials_of(repeats: int) -> tuple[int, ...]:
    """The trial numbers of a run with ``repeats`` repeats: the authors' 1-3, or 1..repeats beyond."""
    return TRIALS if repeats <= len(TRIALS) else tuple(range(1, repeats + 1))


def coverage_verdicts(m: dict[str, Any]) -> dict[str, str]:
    """What partial coverage means, the authors' way and proact's, for one metrics dict."""
    missing, req, seen = len(m["missing_runs"]), m["required_runs"], m["observed_runs"]
    if not missing:
        full = f"complete: all {req} runs"
        return {"authors": full, "proact": full}
    return {
        "authors": f"incomplete: {missing} of {req} runs missing; the authors' evaluator refuses such a file "
        "(their --allow-partial prints these counts as diagnostics only)",
        "proact": f"partial: the {seen} observed runs are scored, the {missing} missing ones listed, not counted",
    }


def log_official_metrics(log: RunLog, plan: Literal["enforced", "raw"] = "enforced") -> dict[str, Any]:
    """Both readings of one log: ``official`` (the authors' rule on the export) and ``proact``.

    A log with more than three repeats is scored with the authors' per-run rule on every
    trial (1..repeats, ``required_runs`` = sessions x repeats) and marked
    ``authors_evaluator: "not comparable"``: their format stops at trial 3.
    """
    try:
        doc = _export(log, plan)
    except ConfigError as exc:
        return {"refused": str(exc)}
    truth = {
        cid: bool(ann.official.should_trigger) for cid, ann in log.cases.items() if ann.official is not None
    }
    windows = {cid: (ann.t0, ann.t1) for cid, ann in log.cases.items()}
    ends = {
        (cid, r + 1): [c.t_end for c in sorted(t.cycles, key=lambda c: c.k)]
        for (cid, r), t in log.trials.items()
    }
    trials = trials_of(log.header.repeats)
    off = official_metrics(doc, truth, trials=trials)
    out: dict[str, Any] = {
        "plan": plan,
        "official": off,
        "proact": official_metrics(
            doc, truth, rule="proact", windows=windows, cycle_ends=ends, trials=trials
        ),
        "coverage": coverage_verdicts(off),
    }
    if trials != TRIALS:
        out["authors_evaluator"] = (
            f"not comparable: {log.header.repeats} trials per session, their format accepts 1-{len(TRIALS)}"
        )
    return out


def read_predictions(path: Path | str) -> dict[str, Any]:
    """A predictions file's JSON (DataError naming the file for unreadable or foreign data)."""
    path = Path(path)
    try:
        doc = json.loads(path.read_bytes().decode("utf-8"))
    except FileNotFoundError:
        raise DataError(path, "no such predictions file") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DataError(path, f"not JSON text ({exc})") from None
    if (
        not isinstance(doc, dict)
        or doc.get("kind") != PREDICTIONS_KIND
        or doc.get("schema_version") != PREDICTIONS_SCHEMA
    ):
        raise DataError(
            path, f"not a {PREDICTIONS_KIND} {PREDICTIONS_SCHEMA} document (kind, schema_version)"
        )
    return doc


def score_predictions(
    doc: dict[str, Any], cases: list[Any], dataset: dict[str, str], cycle_s: float | None
) -> dict[str, Any]:
    """``score-official``: any predictions document against official sessions, both rules.

    ``official`` carries the fields of the authors' evaluator output (``kind``
    ``cognitive_evaluation``, ``dataset_id``, ``dataset_source_sha256``, coverage, counts,
    precision, recall, ``policy_violations``, ``decisions``, ``scope``) computed by their rule;
    ``proact`` the same runs by proact's rule, in-window when ``cycle_s`` places the cycles
    on proact's virtual clock (cycle i ends at (i + 1) x cycle_s), else with the window not
    applied (the format carries no cycle times).
    """
    foreign = sorted(c.id for c in cases if c.model.official is None)
    if foreign or not cases:
        raise ConfigError(
            f"score-official needs official sessions; not official: {', '.join(foreign[:5]) or 'none given'}"
        )
    truth = {c.id: bool(c.model.official.should_trigger) for c in cases}
    windows = {c.id: (c.decision.t0, c.decision.t1) for c in cases}
    off = official_metrics(doc, truth)
    ends = None
    if cycle_s is not None:
        ends = {
            (r["session_id"], r["trial"]): [(i + 1) * cycle_s for i in range(len(r["cycles"]))]
            for r in doc["runs"]
        }
    pro = official_metrics(
        doc, truth, rule="proact", windows=windows, cycle_ends=ends, window=cycle_s is not None
    )
    authors = {
        "kind": "cognitive_evaluation",
        "dataset_id": dataset["dataset_id"],
        "dataset_source_sha256": dataset["sha256"],
        **{
            k: off[k]
            for k in (
                "complete_coverage",
                "observed_runs",
                "required_runs",
                "missing_runs",
                "counts",
                "precision",
                "recall",
                "policy_violations",
                "decisions",
            )
        },
        "scope": "Decision counts only. Latency and human ratings are outside this output.",
    }
    return {
        "official": authors,
        "official_extra": {"violation_counts": off["violation_counts"]},
        "proact": pro,
        "coverage": coverage_verdicts(off),
        "proact_window": (
            f"cycle i ends at (i + 1) x {cycle_s:g} s (proact's virtual clock)"
            if cycle_s is not None
            else "not applied: the file carries no cycle times"
        ),
    }
