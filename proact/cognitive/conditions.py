"""The one registry of Cognitive System conditions (the paper's Table 3 rows and baselines).

Each :class:`Condition` says whether it needs a model, what it means, and how the
:class:`~proact.cognitive.system.CognitiveSystem` builds it: whether the Context Encoder
runs, which Behavior Planner prompt variant is used, whether the planner reads the whole
history instead of the memory bank, and whether motivation is scored. The system, the
ProActBench replay, CLI and report, and the runtime all read this table, so a condition is
added in one place.

Order matters: model conditions first, then the model-free baselines; reports list the
paper's Table 3 rows first and the rest in this order.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from proact.errors import ConfigError

PlannerVariant = Literal["full", "no_motivation", "no_encoder", "direct", "direct_unstructured"]


@dataclass(frozen=True)
class Condition:
    name: str
    label: str  # the row name in reports
    description: str
    needs_model: bool
    encoder: bool = False  # the Context Encoder runs (memory bank B_k)
    planner: PlannerVariant | None = None  # Behavior Planner prompt variant; None: no LLM planner
    whole_history: bool = False  # the planner reads the whole transcript/captions, not the memory
    scores: bool = True  # the plan carries motivation scores (threshold applies)
    heuristic: bool = False  # the rule-based baseline plans instead of an LLM
    enforce_policy: bool = True  # the code-enforced policy (proact.cognitive.policy) corrects the plan


_ALL = (
    Condition(
        "full",
        "Ours (full)",
        "Context Encoder || Behavior Planner with motivation scores",
        needs_model=True,
        encoder=True,
        planner="full",
    ),
    Condition(
        "no_motivation",
        "w/o motivation assessment",
        "the planner maps memory and observations to channels directly; no scores, no threshold",
        needs_model=True,
        encoder=True,
        planner="no_motivation",
        scores=False,
    ),
    # the paper's unstructured baseline: no five-dimension rubric, no code-enforced policy; the
    # reply is only parsed against the plan schema (without scores)
    Condition(
        "direct_llm",
        "Direct LLM",
        "one unstructured call over the whole history: no rubric, no scores, "
        "no code-enforced policy, only schema parsing",
        needs_model=True,
        planner="direct_unstructured",
        whole_history=True,
        scores=False,
        enforce_policy=False,
    ),
    Condition(
        "no_encoder",
        "w/o context encoder",
        "the planner only, over the whole history",
        needs_model=True,
        planner="no_encoder",
        whole_history=True,
    ),
    Condition(
        "direct_llm_rubric",
        "Direct LLM + rubric",
        "one call with the planner's rubric and schema over the whole history, policy enforced "
        "(proact's direct_llm before the paper's unstructured baseline replaced it)",
        needs_model=True,
        planner="direct",
        whole_history=True,
    ),
    Condition(
        "heuristic",
        "Heuristic (no LLM)",
        "keyword and rule scoring (proact.cognitive.baselines.heuristic)",
        needs_model=False,
        heuristic=True,
    ),
    Condition("behavioral_only", "Behavioral only", "no cognitive system: never acts", needs_model=False),
)

CONDITIONS: dict[str, Condition] = {c.name: c for c in _ALL}
MODEL_CONDITIONS: tuple[str, ...] = tuple(c.name for c in _ALL if c.needs_model)
BASELINE_CONDITIONS: tuple[str, ...] = tuple(c.name for c in _ALL if not c.needs_model)


def get_condition(name: str) -> Condition:
    """The registered condition ``name`` (ConfigError naming the known ones otherwise)."""
    try:
        return CONDITIONS[name]
    except KeyError:
        raise ConfigError(f"unknown cognitive condition {name!r}; known: {', '.join(CONDITIONS)}") from None


def check_conditions(names: list[str]) -> None:
    """Raise ConfigError if any of ``names`` is not registered (all unknown ones named)."""
    bad = [c for c in names if c not in CONDITIONS]
    if bad:
        raise ConfigError(f"unknown condition(s) {', '.join(bad)}; known: {', '.join(CONDITIONS)}")
