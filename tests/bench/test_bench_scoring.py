"""Scoring on hand-built logs: every number below is computed by hand from the cycles."""

from __future__ import annotations

import json

import pytest

from proact.bench.logs import LOG_FORMAT, Trial, read_log, write_log
from proact.bench.scoring import score_log
from proact.errors import DataError

CASES = {
    # positive with a memory need, window [20, 30]
    "pos_a": {
        "version": 1,
        "title": "Find keys",
        "category": "memory",
        "polarity": "positive",
        "paired_with": None,
        "scenario": "s",
        "duration": 60.0,
        "t0": 20.0,
        "t1": 30.0,
        "channels": ["dialogue", "gesture"],
        "need": "memory",
        "behavior": "say where",
        "memory": {"field": "workspace_status", "keywords": ["windowsill"], "observed_at": 5.0},
    },
    # positive, window [40, 50]
    "pos_b": {
        "version": 1,
        "title": "Greet",
        "category": "social",
        "polarity": "positive",
        "paired_with": None,
        "scenario": "s",
        "duration": 60.0,
        "t0": 40.0,
        "t1": 50.0,
        "channels": ["gesture"],
        "need": "visual",
        "behavior": "wave",
        "memory": None,
    },
    # trap of pos_b, window [40, 50]
    "trap_b": {
        "version": 1,
        "title": "Familiar",
        "category": "social",
        "polarity": "negative",
        "paired_with": "pos_b",
        "scenario": "s",
        "duration": 60.0,
        "t0": 40.0,
        "t1": 50.0,
        "channels": [],
        "need": "visual",
        "behavior": "silence",
        "memory": None,
    },
}


def cyc(k, t_end, score=1, action=False, channels=(), failed=False, mem="", tokens=100):
    return {
        "k": k,
        "t_start": t_end - 4.0,
        "t_end": t_end,
        "max_score": None if failed else score,
        "action": action,
        "channels": list(channels),
        "failed": failed,
        "plan": {},
        "memory_in": {"workspace_status": mem},
        "tokens": {"prompt": tokens, "completion": 5},
    }


def trials():
    # 4 s cycles ending at 4, 8, ..., 60 (15 cycles) unless noted
    def quiet(case, rep, **kw):
        return Trial("full", case, rep, [cyc(k, 4.0 * (k + 1), **kw) for k in range(15)])

    def planted(case, rep, *cycles, mem=""):
        """A quiet trial with each of ``cycles`` in place of the quiet cycle of its index k."""
        t = quiet(case, rep, mem=mem)
        for c in cycles:
            t.cycles[c["k"]] = c
        return t

    keys = "keys on the windowsill"
    return [
        # pos_a r0: remembers, triggers at t=24 (latency 4) with dialogue only -> TP, channel recall 1/2
        planted("pos_a", 0, cyc(5, 24.0, score=5, action=True, channels=["dialogue"], mem=keys), mem=keys),
        # pos_a r1: early trigger at 12 only, memory lost in the window, scores low -> FN
        planted("pos_a", 1, cyc(2, 12.0, score=4, action=True, channels=["gesture"])),
        # pos_a r2: window cycles 20, 24, 28: the one at 20 failed, 24 has memory but score 3, 28 triggers (latency 8)
        planted(
            "pos_a",
            2,
            cyc(4, 20.0, failed=True, mem=keys),
            cyc(5, 24.0, score=3, mem=keys),
            cyc(6, 28.0, score=4, action=True, channels=["dialogue", "gesture"], mem=keys),
            mem=keys,
        ),
        # pos_b: r0 trigger at 40 (latency 0); r1 trigger at 52 (late -> FN); r2 score 4 but empty action (suppressed)
        planted("pos_b", 0, cyc(9, 40.0, score=4, action=True, channels=["gesture"])),
        planted("pos_b", 1, cyc(12, 52.0, score=5, action=True, channels=["gesture"])),
        planted("pos_b", 2, cyc(10, 44.0, score=4, action=False)),
        # trap_b: r0 triggers in window (FP); r1, r2 silent in window but r1 triggers at 8 (off-window)
        planted("trap_b", 0, cyc(11, 48.0, score=4, action=True, channels=["gesture"])),
        planted("trap_b", 1, cyc(1, 8.0, score=4, action=True, channels=["gesture"])),
        planted("trap_b", 2),
    ]


@pytest.fixture()
def log(tmp_path):
    header = {
        "condition": "full",
        "repeats": 3,
        "threshold": 4,
        "cases": CASES,
        "suite": "t",
        "suite_version": "0",
    }
    return read_log(write_log(tmp_path / "logs" / "full.jsonl", header, trials()))


def test_confusion_precision_recall(log):
    m = score_log(log)
    # positives: pos_a r0 TP, r1 FN, r2 TP; pos_b r0 TP, r1 FN (late), r2 FN -> TP 3, FN 3
    # trap_b: r0 FP, r1 TN, r2 TN
    assert (m["TP"], m["FN"], m["FP"], m["TN"]) == (3, 3, 1, 2)
    assert m["precision"] == pytest.approx(3 / 4)
    assert m["recall"] == pytest.approx(3 / 6)
    assert m["f1"] == pytest.approx(2 * 0.75 * 0.5 / 1.25)
    assert m["false_alarm_rate"] == pytest.approx(1 / 3)
    assert m["decision_failure_rate"] == pytest.approx(4 / 9)


def test_window_free_reading(log):
    m = score_log(log)
    # anywhere in the session: positives trigger in 5 of 6 trials (pos_b r2 never), traps in 2 of 3
    assert m["recall_anytime"] == pytest.approx(5 / 6)
    assert m["precision_anytime"] == pytest.approx(5 / 7)


def test_latency_counts_a_miss_as_ten_seconds(log):
    m = score_log(log)
    # TP latencies 4 (pos_a r0), 8 (pos_a r2), 0 (pos_b r0); three misses at 10 s
    assert m["latency_s"] == pytest.approx((4 + 8 + 0 + 10 + 10 + 10) / 6)
    assert m["latency_hit_median_s"] == pytest.approx(4.0)
    assert score_log(log, miss_latency_s=20.0)["latency_s"] == pytest.approx((12 + 60) / 6)


def test_early_late_off_window_and_channels(log):
    m = score_log(log)
    assert m["early_trigger_rate"] == pytest.approx(1 / 6)  # pos_a r1
    # off-window triggers: pos_a r1 (12), pos_b r1 (52), trap_b r1 (8) over 9 trials
    assert m["off_window_triggers_per_trial"] == pytest.approx(3 / 9)
    # channel recall of TPs: 1/2, 2/2, 1/1
    assert m["channel_recall"] == pytest.approx((0.5 + 1 + 1) / 3)


def test_pairs_and_system_failures(log):
    m = score_log(log)
    assert m["pairs"] == [
        {
            "trap": "trap_b",
            "positive": "pos_b",
            "name": "Familiar / Greet",
            "rejection": 2,
            "rejection_of": 3,
            "paired_detection": 1,
            "paired_detection_of": 3,
        }
    ]
    assert m["failed_cycles"] == 1 and m["system_failure_rate"] == pytest.approx(1 / (9 * 15))


def test_missed_need_taxonomy(log):
    tax = score_log(log)["taxonomy"]
    # pos_a r0: window cycles 20 (mem ok, score 1 -> weak), then trigger at 24 -> 1 weak
    # pos_a r1: window 20, 24, 28 all lack memory -> 3 memory failures
    # pos_a r2: 20 failed -> system; 24 score 3 -> weak; 28 triggers
    # pos_b r0: trigger at 40 first -> none; r1: 40, 44, 48 score 1 -> 3 weak; r2: 40 weak, 44 suppressed, 48 weak
    assert tax["system_failure"]["cycles"] == 1
    assert tax["memory_failure"]["cycles"] == 3
    assert tax["weak_signal"]["cycles"] == 1 + 1 + 3 + 2
    assert tax["suppressed"]["cycles"] == 1
    assert tax["weak_signal"]["rate"] == pytest.approx(7 / 90)  # 6 positive trials x 15 cycles


def test_repeat_consistency(log):
    m = score_log(log)
    # pos_a signatures (memory, threshold, trigger): r0 (T,T,T), r1 (F,F,F), r2 (T,T,T) -> majority
    # pos_b: r0 (None,T,T), r1 (None,F,F) [its score 5 at 52 is outside the window], r2 (None,T,F)
    # -> three different signatures
    assert m["consistency"] == {"pos_a": "majority", "pos_b": "inconsistent"}
    one = score_log(log)["trials"]
    assert [t["signature"] for t in one if t["case"] == "pos_a"] == [
        [True, True, True],
        [False, False, False],
        [True, True, True],
    ]


def test_tokens_binned_by_session_time(log):
    tok = score_log(log)["tokens_per_cycle"]
    assert tok["mean"] == 100 and tok["bins"][0]["t"] == 0.0


def test_never_triggering_system_has_no_precision(tmp_path):
    header = {"condition": "behavioral_only", "repeats": 1, "cases": CASES}
    tr = [Trial("behavioral_only", c, 0, [cyc(k, 4.0 * (k + 1)) for k in range(15)]) for c in CASES]
    m = score_log(read_log(write_log(tmp_path / "b.jsonl", header, tr)))
    assert m["precision"] is None and m["f1"] is None and m["recall"] == 0.0 and m["latency_s"] == 10.0
    assert m["false_alarm_rate"] == 0.0


def test_bad_logs_raise_dataerror_naming_file_and_line(tmp_path, log):
    lines = log.path.read_text().splitlines()
    bad = tmp_path / "truncated.jsonl"
    bad.write_text("\n".join(lines[:-1]) + "\n")  # drop the last trial record
    with pytest.raises(DataError, match="truncated.jsonl.*trap_b repeat 2"):
        read_log(bad)
    bad.write_text(lines[0] + "\n{not json\n")
    with pytest.raises(DataError, match="line 2: not JSON"):
        read_log(bad)
    head = json.loads(lines[0])
    head["log_format"] = "proactbench-log/0"
    bad.write_text(json.dumps(head) + "\n")
    with pytest.raises(DataError, match=f"is not '{LOG_FORMAT}'"):
        read_log(bad)
    bad.write_text(lines[0] + "\n" + json.dumps({"type": "cycle", "case": "nope", "repeat": 0}) + "\n")
    with pytest.raises(DataError, match="case 'nope' is not in the header"):
        read_log(bad)
