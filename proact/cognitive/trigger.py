"""The trigger rule, defined once: when a reasoning cycle counts as a proactive trigger.

A cycle triggers when its (enforced) plan carries an action on some channel and, where the
condition scores motivation, its maximum motivation score reaches :data:`TRIGGER_THRESHOLD`.
The policy (:mod:`proact.cognitive.policy`) applies it to live plans and ProActBench's
scoring (:mod:`proact.bench.scoring`) to logged cycles, so both read the same rule.
"""

from __future__ import annotations

#: the paper's motivation threshold: nothing is done below a max score of 4 (of 5)
TRIGGER_THRESHOLD = 4
#: the official rule (ProActBench's ``interruption_requires_score_5``): the robot may cut the
#: person off only at the top of the scale; enforced in code by the policy whatever its config
INTERRUPT_LEVEL = 5


def triggers(has_action: bool, max_score: int | None, threshold: int = TRIGGER_THRESHOLD) -> bool:
    """Whether a cycle with this action flag and max motivation score triggers.

    ``max_score`` is ``None`` for conditions without motivation assessment: an action alone
    then triggers.
    """
    if not has_action:
        return False
    return max_score is None or max_score >= threshold
