"""The Behavior Planner's output: the behaviour plan P_k and its motivation scores.

* :class:`MotivationScores`: five 1-5 salience scores (:data:`DIMENSIONS`); the cycle's
  motivation score is their maximum.
* :class:`BehaviorPlan`: the scores (``None`` for the "w/o motivation assessment"
  condition), the triggered dimensions, the three channels (gesture intent, dialogue,
  locomotion) and the reasoning. Its locomotion commands are
  :class:`proact.robot.locomotion.LocomotionCommand`, the one schema the runtime and the
  robot adapter also use.
* ``plan_schema()`` is the JSON schema sent to the LLM as structured output;
  ``parse_plan()`` re-validates what came back.
"""

from __future__ import annotations

import functools
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

# the one locomotion command schema: the planner emits exactly what the robot adapter runs
from proact.robot.locomotion import LocomotionCommand

from .strict_schema import strict_schema

__all__ = [
    "DIMENSIONS",
    "OFFICIAL_DIMENSION_OF",
    "BehaviorPlan",
    "Dimension",
    "LocomotionCommand",
    "MotivationScores",
    "parse_plan",
    "plan_schema",
]

Dimension = Literal[
    "visual_scene_change", "user_intent", "conversation_state", "social_protocol", "emotional_need"
]
DIMENSIONS: tuple[str, ...] = (
    "visual_scene_change",
    "user_intent",
    "conversation_state",
    "social_protocol",
    "emotional_need",
)
#: the one mapping of proact's dimension names onto the authors' official ones (ProActBench
#: predictions schema 1.0.0): same five dimensions, two spelled differently
OFFICIAL_DIMENSION_OF: dict[str, str] = {
    "visual_scene_change": "visual_scene",
    "user_intent": "user_intent",
    "conversation_state": "conversation_state",
    "social_protocol": "social_protocol",
    "emotional_need": "emotional_response",
}
Score = Annotated[int, Field(ge=1, le=5)]


class MotivationScores(BaseModel):
    """Five 1-5 salience scores; the cycle's motivation score is their maximum."""

    model_config = ConfigDict(extra="forbid")
    visual_scene_change: Score
    user_intent: Score
    conversation_state: Score
    social_protocol: Score
    emotional_need: Score

    @property
    def max(self) -> int:
        return max(getattr(self, d) for d in DIMENSIONS)

    def at_least(self, threshold: int) -> list[str]:
        return [d for d in DIMENSIONS if getattr(self, d) >= threshold]

    def official(self) -> dict[str, int]:
        """The scores under the authors' dimension names (:data:`OFFICIAL_DIMENSION_OF`)."""
        return {OFFICIAL_DIMENSION_OF[d]: getattr(self, d) for d in DIMENSIONS}

    @classmethod
    def baseline(cls) -> MotivationScores:
        return cls(**{d: 1 for d in DIMENSIONS})


class BehaviorPlan(BaseModel):
    """The plan P_k. Channels empty ("" / false / []) mean no proactive action there."""

    model_config = ConfigDict(extra="forbid")
    scores: MotivationScores | None = None
    triggered: list[Dimension] = Field(default_factory=list)
    motion_intent: str = Field(default="", description="body part + action, e.g. 'raise right hand and wave'")
    should_interrupt: bool = False
    dialogue_prefill: str = ""
    locomotion: list[LocomotionCommand] = Field(default_factory=list)
    reasoning: str = ""

    @property
    def motivation_score(self) -> int | None:
        return None if self.scores is None else self.scores.max

    @property
    def moving_commands(self) -> list[LocomotionCommand]:
        return [c for c in self.locomotion if c.action != "idle"]

    def has_action(self) -> bool:
        """True if any channel carries a proactive action."""
        return bool(self.motion_intent.strip() or self.dialogue_prefill.strip() or self.moving_commands)

    def channels(self) -> list[str]:
        out = []
        if self.motion_intent.strip():
            out.append("gesture")
        if self.dialogue_prefill.strip():
            out.append("dialogue")
        if self.moving_commands:
            out.append("locomotion")
        return out

    @classmethod
    def no_action(cls, reasoning: str = "", with_scores: bool = True) -> BehaviorPlan:
        return cls(scores=MotivationScores.baseline() if with_scores else None, reasoning=reasoning)


class _PlanOut(BehaviorPlan):
    scores: MotivationScores  # type: ignore[assignment]  # required when motivation is assessed


class _PlanNoScoresOut(BaseModel):
    model_config = ConfigDict(extra="forbid")
    motion_intent: str
    should_interrupt: bool
    dialogue_prefill: str
    locomotion: list[LocomotionCommand]
    reasoning: str


# built once (pydantic takes milliseconds per build, every cycle would pay it); the
# returned dicts are shared: treat them as read-only
@functools.cache
def plan_schema(with_scores: bool = True) -> dict[str, Any]:
    model = _PlanOut if with_scores else _PlanNoScoresOut
    return strict_schema(model)


def parse_plan(data: dict[str, Any], with_scores: bool = True) -> BehaviorPlan:
    """Validate an LLM's plan JSON (raises pydantic.ValidationError on a bad one)."""
    if with_scores:
        return BehaviorPlan.model_validate(_PlanOut.model_validate(data).model_dump())
    return BehaviorPlan.model_validate(_PlanNoScoresOut.model_validate(data).model_dump())
