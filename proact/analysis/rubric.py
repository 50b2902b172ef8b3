"""The study's metrics and the rubric raters read (paper appendix "User Study").

Both studies share one definition per metric: what to judge, the behaviour that should
raise the rating and the behaviour that should lower it. The paper's markers are
paraphrased here in the project's own words so raters get the same criteria the paper
describes without its text. The observer study uses the first three metrics; the
participant study all six.

The four settings are the paper's ablation ladder a-d, rendered from one session by
:mod:`proact.runtime.study`.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Metric:
    key: str
    label: str
    judge: str  # what the rater looks at
    good: str  # markers that should raise the rating
    poor: str  # markers that should lower it


METRICS: tuple[Metric, ...] = (
    Metric(
        "naturalness",
        "Motion Naturalness",
        "How human-like and smooth does the body movement look, and how varied is it?",
        "gestures flow into one another; poses look safe and relaxed; beats of the motion land on "
        "stressed words",
        "rigid, robotic or looping movement; trembling or sudden snaps of a joint; poses that look "
        "strained or risky",
    ),
    Metric(
        "agency",
        "Active Agency",
        "Does the robot move the interaction forward by itself instead of only carrying out requests?",
        "starts a greeting or an exchange unprompted; steers or politely interrupts the person; "
        "proposes something and backs it with a movement",
        "waits to be addressed; answers only what it is asked; never takes a step, turn or gesture "
        "on its own initiative",
    ),
    Metric(
        "presence",
        "Perceived Presence",
        "Does the robot come across as a social partner that is aware of the person, rather than a "
        "machine running a script?",
        "keeps facing and attending to the person; listens with an engaged posture; reacts to how the "
        "person feels; turns its body toward whoever it attends to",
        "empty or frozen gaze; no body feedback while the person talks; moves as if nobody were there "
        "or regardless of the person's mood",
    ),
    Metric(
        "timeliness",
        "Response Timeliness",
        "Do speech and movement come at the right moment and at the right speed?",
        "short reaction times; voice and body start together; reacts promptly to what the person does",
        "long waits before answering; uncomfortable silences; the body stays frozen for a long time",
    ),
    Metric(
        "comfort",
        "Interaction Comfort",
        "How did you feel during the interaction: at ease, or under pressure?",
        "felt safe and in control; the conversation came as easily as with another person",
        "felt stressed or watched; had to bend your behaviour to what the robot could handle",
    ),
    Metric(
        "reengage",
        "Willingness to Re-engage",
        "Would you want to interact with this robot again?",
        "keen on another session; can picture it as an everyday assistant or companion",
        "it felt like a one-off curiosity; repeating it would be annoying",
    ),
)

BY_KEY: dict[str, Metric] = {m.key: m for m in METRICS}
OBSERVER_METRICS: tuple[str, ...] = ("naturalness", "agency", "presence")
PARTICIPANT_METRICS: tuple[str, ...] = tuple(m.key for m in METRICS)

# the paper's ladder; d is the full system, b is "w/o Cognitive System"
SETTINGS: dict[str, str] = {
    "a": "Speech-Only",
    "b": "+ Motion Generator",
    "c": "+ Behavior Planner (no Context Encoder)",
    "d": "+ Context Encoder (full)",
}
FULL = "d"
WITHOUT_COGNITIVE = "b"

# the participant questionnaire's 5-point scale, anchored on the markers above
LIKERT_MIN, LIKERT_MAX = 1, 5
LIKERT_ANCHORS: dict[int, str] = {
    1: "almost only the lowering markers were present",
    2: "mostly lowering markers, a good one now and then",
    3: "a mix of both, or neither stood out",
    4: "mostly raising markers, a lowering one now and then",
    5: "almost only the raising markers were present",
}
# observer preference strength: 0 = no preference; the chosen video gets +s, the other -s
STRENGTH_MAX = 2


def rubric_rows(keys: tuple[str, ...]) -> list[dict[str, str]]:
    """One CSV-ready row per metric in ``keys`` (columns metric, label, judge, good, poor)."""
    return [
        {
            "metric": k,
            "label": BY_KEY[k].label,
            "judge": BY_KEY[k].judge,
            "raises_rating": BY_KEY[k].good,
            "lowers_rating": BY_KEY[k].poor,
        }
        for k in keys
    ]
