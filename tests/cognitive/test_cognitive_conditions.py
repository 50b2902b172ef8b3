"""One trigger rule, one condition registry: the policy and the bench scoring agree on real cycles."""

from __future__ import annotations

import asyncio

import pytest

from proact.bench.cases import load_suite
from proact.bench.log_schema import LogHeader
from proact.bench.replay import ReplayConfig, replay_trial
from proact.bench.report import CONDITION_LABEL, _order
from proact.bench.scoring import cycle_triggers
from proact.cognitive.conditions import BASELINE_CONDITIONS, CONDITIONS, MODEL_CONDITIONS, get_condition
from proact.cognitive.policy import PolicyConfig
from proact.cognitive.system import CognitiveSystem, SystemConfig
from proact.cognitive.trigger import TRIGGER_THRESHOLD, triggers
from proact.errors import ConfigError


def test_trigger_rule_at_the_threshold():
    assert TRIGGER_THRESHOLD == 4  # the paper's threshold
    assert not triggers(True, TRIGGER_THRESHOLD - 1) and triggers(True, TRIGGER_THRESHOLD)
    assert not triggers(False, 5) and triggers(True, None) and not triggers(False, None)
    assert triggers(True, 3, threshold=3) and not triggers(True, 4, threshold=5)
    assert PolicyConfig().threshold == TRIGGER_THRESHOLD
    assert LogHeader(condition="full", repeats=1, cases={}).threshold == TRIGGER_THRESHOLD


def test_policy_and_scoring_agree_on_every_cycle_of_a_real_replay():
    case = load_suite("proactbench_v1", ["hot_kettle_warning"])[0]
    cfg = ReplayConfig(conditions=["heuristic"], repeats=1)
    trial, _ = asyncio.run(replay_trial(case, "heuristic", 0, None, cfg))
    # logged "triggered" is the policy's is_triggered on the live plan; scoring re-derives it from the log
    got = [(c.triggered, cycle_triggers(c, TRIGGER_THRESHOLD)) for c in trial.cycles if not c.failed]
    assert {a for a, _ in got} == {True, False}  # both outcomes occur, so the comparison means something
    assert all(a == b for a, b in got)


def test_registry_is_the_one_list_of_conditions():
    assert set(MODEL_CONDITIONS) | set(BASELINE_CONDITIONS) == set(CONDITIONS)
    # issue 14: direct_llm is the paper's unstructured baseline; the rubric variant keeps its own name
    assert MODEL_CONDITIONS == ("full", "no_motivation", "direct_llm", "no_encoder", "direct_llm_rubric")
    assert not CONDITIONS["direct_llm"].scores and not CONDITIONS["direct_llm"].enforce_policy
    assert CONDITIONS["direct_llm_rubric"].scores and CONDITIONS["direct_llm_rubric"].enforce_policy
    assert BASELINE_CONDITIONS == ("heuristic", "behavioral_only")
    for name, cond in CONDITIONS.items():
        assert CONDITION_LABEL[name] == cond.label
        if cond.needs_model:
            with pytest.raises(ConfigError, match="needs an LLM backend"):
                CognitiveSystem(SystemConfig(condition=name))
        else:
            assert CognitiveSystem(SystemConfig(condition=name)).planner is None
    assert _order(dict.fromkeys(CONDITIONS)) == [
        "full",
        "no_motivation",
        "direct_llm",
        "behavioral_only",
        "no_encoder",
        "direct_llm_rubric",
        "heuristic",
    ]
    with pytest.raises(ConfigError, match="unknown cognitive condition 'nope'; known: full, "):
        get_condition("nope")
    with pytest.raises(ConfigError, match="unknown condition"):
        ReplayConfig(conditions=["full", "nope"])
