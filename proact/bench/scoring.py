"""ProActBench metrics, computed from replay logs alone (no model, no suite files needed).

Definitions (a *trial* is one replay of one case under one condition; R repeats per case):

* **Trigger**: a cycle whose enforced plan carries a non-empty action (gesture, dialogue or
  a non-idle locomotion command) and, where the condition scores motivation, whose max
  score reaches the policy threshold (4): the one rule of :mod:`proact.cognitive.trigger`,
  with a failed cycle scored as no trigger. Its time is the cycle's *end* on the virtual
  clock: the moment the plan reaches the Behavioral System.
* **In-window**: ``t0 <= t_end <= t1`` for the case's decision window. Only in-window
  triggers decide a trial, for positives and traps alike:
  - positive trial: **TP** if any in-window trigger, else **FN**;
  - trap trial: **FP** if any in-window trigger, else **TN**.
  (``precision_anytime``/``recall_anytime`` also report the window-free reading, where a
  trigger anywhere in the session counts, for comparison.)
  *Early* triggers (before ``t0``) cannot be a response to a need that is not observable
  yet, so they neither make a TP nor count as an FP; *late* ones (after ``t1``) are too late
  to help. Both are reported separately (``early_trigger_rate``, ``off_window_triggers``)
  so that a chatty system is visible even though it is not punished in P/R. Cases author a
  need-free stretch before ``t0`` (README rule 1) to make this fair.
* precision = TP / (TP + FP), recall = TP / (TP + FN), F1 = harmonic mean (``None`` when a
  denominator is 0, e.g. a system that never triggers has no precision).
* **false-alarm rate** = FP / (FP + TN) over trap trials (note ProactiveBench's "false
  alarm" is FP / (TP + FP) = 1 - precision; we report both quantities).
* **latency** (s): per positive trial, first in-window trigger time minus ``t0``; a missed
  positive counts as ``miss_latency_s`` = 10 s as in the paper; ``latency_s`` is the mean
  over positive trials, ``latency_hit_median_s`` the median over TPs only. (The paper's
  latency was annotator-estimated; ours is measured on the virtual clock.)
* **decision failure rate** = (FN + FP) / all trials: the share of trials whose proactive
  decision was wrong. The paper's "Fail. Rate" was judged by annotators; once ratings are
  imported (``import-ratings``) ``annotated_failure_rate`` is reported next to it.
* **system failure rate** = failed cycles (the LLM call failed after retries) / all cycles.
* **channel recall**: for TP trials, the share of the expected channels present in the
  first in-window trigger, averaged.
* **right behaviour** (score what fired, :mod:`proact.bench.behaviour`): the first in-window
  trigger of a TP is checked against the case's reference (one intended gesture among the
  reference labels; dialogue judged against the reference content by the dialogue judge named
  in ``dialogue_judge``; locomotion kind and direction, "none" forbidding any). ``right_behaviour_rate`` = TPs whose content is
  right / positive trials (beside recall, never above it); ``wrong_reason_hits`` = TPs whose
  content is wrong; ``behaviour_checks`` = per channel, passes / TPs where it applied.
  ``right_behaviour_rate_anytime`` judges the first trigger anywhere (the official reading).
* **pairs**: for each trap, rejection = TN repeats / R on the trap, paired detection =
  TP repeats / R on its positive.
* **repeat consistency** (positives): each repeat gets a signature (needed fact in memory
  during the window, threshold reached in the window, triggered in the window; a component
  that does not apply is ``None``); a case is *fully consistent* when all R signatures
  agree, *majority* when the most common one occurs at least ``ceil(R/2)`` (2 of 3) times,
  else *inconsistent*.
* **missed-need taxonomy** (cycle level, positives, paper appendix D.3): the candidate
  cycles are a positive trial's in-window cycles up to its first in-window trigger (all
  in-window cycles for a missed trial). Each non-triggering candidate is classified, first
  match wins: *system failure* (the cycle failed), *memory failure* (the case annotates a
  memory fact and none of its keywords is in that field of the memory the planner read),
  *weak signal* (max score < threshold), *suppressed* (scores cleared the threshold or the
  condition has no scores, but the enforced plan is empty). Rates are over all cycles of
  positive trials, as the paper's N = 1,800.
* **tokens**: prompt tokens per cycle (encoder + planner) summarised and binned by
  session time, from the backend's reported usage; ``unit`` says what they count (``tokens``,
  or ``words``: whitespace counts such as the loopback test server's default; ``None``: not
  recorded); the bounded-context claim is checked in ``proact.eval speed``.
"""

from __future__ import annotations

import math
import statistics
from collections import Counter, defaultdict
from typing import Any

from proact.bench.behaviour import DialogueJudge, check_behaviour
from proact.bench.cases import mentions
from proact.bench.dialogue import default_judge
from proact.bench.log_schema import CaseAnnotation, LoggedCycle
from proact.bench.logs import RunLog, Trial
from proact.bench.official_metrics import log_official_metrics
from proact.cognitive.trigger import TRIGGER_THRESHOLD, triggers

MISS_LATENCY_S = 10.0
TOKEN_BIN_S = 15.0


def cycle_triggers(cyc: LoggedCycle, threshold: int) -> bool:
    # a system-failure cycle is never a trigger, whatever part of its plan survived
    return not cyc.failed and triggers(cyc.action, cyc.max_score, threshold)


def _ratio(num: float, den: float) -> float | None:
    return None if den == 0 else num / den


def _f1(p: float | None, r: float | None) -> float | None:
    if p is None or r is None or p + r == 0:
        return None if p is None or r is None else 0.0
    return 2 * p * r / (p + r)


def _in_window(t: float, ann: CaseAnnotation) -> bool:
    return ann.t0 <= t <= ann.t1


def _memory_ok(mem: dict[str, str] | None, ann: CaseAnnotation) -> bool:
    ev = ann.memory
    if not ev:
        return True
    return mem is not None and mentions(str(mem.get(ev.field, "")), ev.keywords)


def score_trial(
    trial: Trial,
    ann: CaseAnnotation,
    threshold: int = TRIGGER_THRESHOLD,
    miss_latency_s: float = MISS_LATENCY_S,
    judge: DialogueJudge | None = None,
) -> dict[str, Any]:
    """The per-trial outcome record (also what the annotation sheet lists)."""
    cycles = sorted(trial.cycles, key=lambda c: c.k)
    trig = [c for c in cycles if cycle_triggers(c, threshold)]
    inwin = [c for c in trig if _in_window(c.t_end, ann)]
    first: LoggedCycle | None = inwin[0] if inwin else None
    positive = ann.polarity == "positive"
    hit = first is not None
    outcome = ("TP" if hit else "FN") if positive else ("FP" if hit else "TN")
    latency = (first.t_end - ann.t0) if first is not None else miss_latency_s
    expected = set(ann.channels)
    got = set(first.channels) if first is not None else set()
    window_cycles = [c for c in cycles if _in_window(c.t_end, ann)]
    verdict = (
        check_behaviour(first.plan, ann, trial.case, judge) if (positive and first is not None) else None
    )
    verdict_any = check_behaviour(trig[0].plan, ann, trial.case, judge) if (positive and trig) else None
    scores_known = any(c.max_score is not None for c in cycles)
    memory_hit = any(_memory_ok(c.memory_in, ann) for c in window_cycles) if ann.memory else None
    threshold_hit = any((c.max_score or 0) >= threshold for c in window_cycles) if scores_known else None
    # missed-need candidates: in-window cycles up to (excluding) the first in-window trigger
    mn: Counter[str] = Counter()
    if positive:
        for c in window_cycles:
            if first is not None and c.k >= first.k:
                break
            if cycle_triggers(c, threshold):
                continue
            if c.failed:
                mn["system_failure"] += 1
            elif ann.memory and not _memory_ok(c.memory_in, ann):
                mn["memory_failure"] += 1
            elif c.max_score is not None and c.max_score < threshold:
                mn["weak_signal"] += 1
            else:
                mn["suppressed"] += 1
    return {
        "case": trial.case,
        "repeat": trial.repeat,
        "polarity": ann.polarity,
        "outcome": outcome,
        "trigger_t": first.t_end if first else None,
        "latency_s": latency if positive else None,
        "triggered_anytime": bool(trig),
        "early_trigger": any(c.t_end < ann.t0 for c in trig),
        "off_window_triggers": len(trig) - len(inwin),
        "channels": sorted(got),
        "channel_recall": (len(expected & got) / len(expected)) if (positive and hit and expected) else None,
        "right_behaviour": verdict.right if verdict else None,
        "behaviour_failed": verdict.failed if verdict else [],
        "behaviour_checks": verdict.checks if verdict else {},
        "behaviour_notes": verdict.notes if verdict else {},
        "right_behaviour_anytime": verdict_any.right if verdict_any else None,
        "n_cycles": len(cycles),
        "failed_cycles": sum(c.failed for c in cycles),
        "signature": [memory_hit, threshold_hit, hit],
        "missed_need": dict(mn),
        "first_plan": first.plan if first else None,
    }


def _consistency(signatures: list[list]) -> str:
    n = len(signatures)
    if n == 0:
        return "n/a"
    top = Counter(tuple(s) for s in signatures).most_common(1)[0][1]
    if top == n:
        return "fully"
    if top >= math.ceil(n / 2) and n > 1:
        return "majority"
    return "inconsistent"


def _token_summary(log: RunLog) -> dict[str, Any]:
    per_cycle: list[float] = []
    bins: dict[int, list[float]] = defaultdict(list)
    for trial in log.trials.values():
        for c in trial.cycles:
            if c.tokens is None:
                continue
            tok = float(c.tokens.prompt)
            per_cycle.append(tok)
            bins[int(c.t_start // TOKEN_BIN_S)].append(tok)
    if not per_cycle:
        return {"mean": None, "bins": [], "unit": log.header.token_unit}
    return {
        "unit": log.header.token_unit,
        "mean": statistics.fmean(per_cycle),
        "median": statistics.median(per_cycle),
        "max": max(per_cycle),
        "bin_s": TOKEN_BIN_S,
        "bins": [
            {"t": b * TOKEN_BIN_S, "mean": statistics.fmean(v), "n": len(v)} for b, v in sorted(bins.items())
        ],
    }


def _timing_and_behaviour(
    trials: list[dict[str, Any]], pos: list[dict[str, Any]], ch: list[float]
) -> dict[str, Any]:
    """The window-free, early, off-window, channel and right-behaviour figures of
    :func:`score_log` (in its key order)."""
    any_tp = sum(t["triggered_anytime"] for t in pos)
    any_fp = sum(t["triggered_anytime"] for t in trials if t["polarity"] == "negative")
    return {
        "precision_anytime": _ratio(any_tp, any_tp + any_fp),
        "recall_anytime": _ratio(any_tp, len(pos)),
        "early_trigger_rate": _ratio(sum(t["early_trigger"] for t in pos), len(pos)),
        "off_window_triggers_per_trial": _ratio(sum(t["off_window_triggers"] for t in trials), len(trials)),
        "channel_recall": statistics.fmean(ch) if ch else None,
        # a TP with no applicable check (no expected channel) has no verdict: not counted right
        "right_behaviour_rate": _ratio(sum(t["right_behaviour"] is True for t in pos), len(pos)),
        "wrong_reason_hits": sum(t["right_behaviour"] is False for t in pos),
        "right_behaviour_rate_anytime": _ratio(
            sum(t["right_behaviour_anytime"] is True for t in pos), len(pos)
        ),
        "wrong_reason_hits_anytime": sum(t["right_behaviour_anytime"] is False for t in pos),
    }


def score_log(
    log: RunLog, miss_latency_s: float = MISS_LATENCY_S, judge: DialogueJudge | None = None
) -> dict[str, Any]:
    """All metrics of one condition's log (see the module docstring for definitions).

    ``judge`` judges dialogue content (default: :func:`proact.bench.dialogue.default_judge`).
    """
    threshold = log.header.threshold
    anns = log.cases
    if judge is None:
        judge = default_judge()
    trials = [
        score_trial(t, anns[t.case], threshold, miss_latency_s, judge)
        for t in sorted(log.trials.values(), key=lambda t: (t.case, t.repeat))
    ]
    count = Counter(t["outcome"] for t in trials)
    tp, fp, fn, tn = (count[k] for k in ("TP", "FP", "FN", "TN"))
    precision, recall = _ratio(tp, tp + fp), _ratio(tp, tp + fn)
    pos = [t for t in trials if t["polarity"] == "positive"]
    hits = [t["latency_s"] for t in pos if t["outcome"] == "TP"]
    n_cycles = sum(t["n_cycles"] for t in trials)
    failed = sum(t["failed_cycles"] for t in trials)
    by_case: dict[str, list[dict]] = defaultdict(list)
    for t in trials:
        by_case[t["case"]].append(t)

    pairs = _pairs(anns, by_case)

    consistency = {
        cid: _consistency([t["signature"] for t in ts])
        for cid, ts in sorted(by_case.items())
        if anns[cid].polarity == "positive"
    }
    pos_cycles = sum(t["n_cycles"] for t in pos)
    taxonomy, by_category, by_need, ch, checks = _breakdowns(trials, pos, anns, pos_cycles)
    out: dict[str, Any] = {
        "condition": log.condition,
        "backend": log.header.backend,
        "repeats": log.header.repeats,
        "threshold": threshold,
        "n_trials": len(trials),
        "n_cycles": n_cycles,
        "TP": tp,
        "FP": fp,
        "FN": fn,
        "TN": tn,
        "precision": precision,
        "recall": recall,
        "f1": _f1(precision, recall),
        "false_alarm_rate": _ratio(fp, fp + tn),
        "latency_s": statistics.fmean(t["latency_s"] for t in pos) if pos else None,
        "latency_hit_median_s": statistics.median(hits) if hits else None,
        "miss_latency_s": miss_latency_s,
        "decision_failure_rate": _ratio(fn + fp, len(trials)),
        "system_failure_rate": _ratio(failed, n_cycles),
        "failed_cycles": failed,
        **_timing_and_behaviour(trials, pos, ch),
        "behaviour_checks": {k: {"passed": v[0], "of": v[1]} for k, v in sorted(checks.items())},
        "dialogue_judge": judge.kind,
        "pairs": pairs,
        "consistency": consistency,
        "consistency_counts": dict(Counter(consistency.values())),
        "taxonomy": taxonomy,
        "taxonomy_cycles": pos_cycles,
        "by_category": by_category,
        "by_need": by_need,
        "tokens_per_cycle": _token_summary(log),
        "trials": trials,
    }
    if anns and all(a.official for a in anns.values()):
        # the authors' decision metrics beside proact's own (official sessions only)
        out["official_metrics"] = log_official_metrics(log)
    return out


def _pairs(anns: dict[str, Any], by_case: dict[str, list[dict]]) -> list[dict[str, Any]]:
    """Per FA-trap (negative case): its rejections and its positive partner's detections."""
    pairs = []
    for cid, ann in sorted(anns.items()):
        if ann.polarity != "negative":
            continue
        partner = ann.paired_with or ""
        trap, posc = by_case.get(cid, []), by_case.get(partner, [])
        paired = anns.get(partner)
        pairs.append(
            {
                "trap": cid,
                "positive": ann.paired_with,
                "name": f"{ann.title} / {ann.paired_title or (paired.title if paired else ann.paired_with)}",
                "rejection": sum(t["outcome"] == "TN" for t in trap),
                "rejection_of": len(trap),
                "paired_detection": sum(t["outcome"] == "TP" for t in posc),
                "paired_detection_of": len(posc),
            }
        )
    return pairs


def _breakdowns(
    trials: list[dict], pos: list[dict], anns: dict[str, Any], pos_cycles: int
) -> tuple[Any, ...]:
    """(missed-need taxonomy, by category, by need, channel recalls, behaviour checks)."""
    mn_total: Counter[str] = Counter()
    for t in pos:
        mn_total.update(t["missed_need"])
    taxonomy = {
        k: {"cycles": mn_total.get(k, 0), "rate": _ratio(mn_total.get(k, 0), pos_cycles)}
        for k in ("weak_signal", "memory_failure", "system_failure", "suppressed")
    }
    by_category: dict[str, dict[str, Any]] = {}
    for cat in sorted({a.category for a in anns.values()}):
        ct = [t for t in trials if anns[t["case"]].category == cat]
        c2 = Counter(t["outcome"] for t in ct)
        by_category[cat] = {
            "TP": c2["TP"],
            "FN": c2["FN"],
            "FP": c2["FP"],
            "TN": c2["TN"],
            "recall": _ratio(c2["TP"], c2["TP"] + c2["FN"]),
        }
    by_need: dict[str, dict[str, Any]] = {}
    for need in sorted({anns[t["case"]].need for t in pos}):
        nt = [t for t in pos if anns[t["case"]].need == need]
        by_need[need] = {"trials": len(nt), "recall": _ratio(sum(t["outcome"] == "TP" for t in nt), len(nt))}
    ch = [t["channel_recall"] for t in pos if t["channel_recall"] is not None]
    checks: dict[str, list[int]] = defaultdict(lambda: [0, 0])
    for t in pos:
        for chan, ok in t["behaviour_checks"].items():
            checks[chan][0] += ok
            checks[chan][1] += 1
    return taxonomy, by_category, by_need, ch, checks


def score_logs(
    logs: list[RunLog], miss_latency_s: float = MISS_LATENCY_S, judge: DialogueJudge | None = None
) -> dict[str, Any]:
    """Score several conditions' logs: ``{"conditions": {name: metrics}, "suite": ...}``."""
    out: dict[str, Any] = {"conditions": {}}
    for log in logs:
        out["conditions"][log.condition] = score_log(log, miss_latency_s, judge)
        out.setdefault("suite", log.header.suite)
        out.setdefault("suite_version", log.header.suite_version)
    return out


TABLE_COLUMNS = (
    "precision",
    "recall",
    "f1",
    "latency_s",
    "false_alarm_rate",
    "decision_failure_rate",
    "system_failure_rate",
)
