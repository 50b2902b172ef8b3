"""A non-LLM heuristic baseline: keyword and rule scoring over transcript and captions.

This is NOT a language model and makes no claim to understand context. It exists so the
benchmark and the runtime work with no model at all, and as a floor any LLM condition must
beat. It is deterministic: the same inputs always give the same memory and plan.

How it scores (each rule raises one dimension to a fixed level; the max wins):
* emotional_need: distress words in the user's speech ("frustrated", "stressed", "tired",
  "failed", "upset", ...) -> 4, strong ones ("give up", "crying", "devastated") -> 5;
  joy words ("finally", "passed", "got the job", ...) -> 4.  A negation ("not", "n't",
  "no", "never") within the two words before a keyword cancels it.
* social_protocol: a caption showing someone arriving ("walks in", "enters", "arrives",
  "at the door") or the user saying hello -> 4 (wave); leaving ("bye", "heading out",
  "leaves") -> 4 (farewell wave).
* user_intent: a help request or question aimed at the robot ("can you", "help me",
  "where is", "how do i") -> 4; a question about where the user left something that the
  memory knows -> 5 with the location spoken; an explicit turn/move request -> 5 with a
  locomotion command; "remind me ..." is stored as an unresolved task and spoken back when
  the user says they are leaving.
* visual_scene_change: hazard words in a caption ("boiling", "smoke", "steam", "spill",
  "fire", "falls") -> 5 with a spoken warning.
* conversation_state: the user has been silent for >= 30 s while a question of theirs is
  unanswered -> 3 (below threshold: recorded, not acted on).

Its memory is rule-built (last caption with a person, placements "put/left my X on/in Y",
reminders, the robot's own actions), one sentence per field by construction.
"""

from __future__ import annotations

import functools
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

from ..memory import MemoryBank
from ..observations import Frame, TranscriptTurn
from ..plan import DIMENSIONS, BehaviorPlan, LocomotionCommand, MotivationScores
from ..policy import ActionHistory, user_visible

_NEG = re.compile(r"\b(not|no|never|don't|dont|isn't|wasn't|aren't|n't)\s+(\w+\s+)?$", re.I)

# keywords match whole words (or phrases); a trailing "*" marks a stem that may be continued
# ("frustrat*": frustrated, frustrating), so "ugh" no longer fires inside "thought"
DISTRESS = (
    "frustrat*",
    "stress*",
    "tired",
    "exhaust*",
    "failed",
    "fail",
    "upset",
    "sad",
    "worried",
    "anxious",
    "nervous",
    "overwhelm*",
    "annoyed",
    "ugh",
    "disappoint*",
    "lonely",
    "hurt",
)
STRONG_DISTRESS = ("give up", "crying", "devastat*", "terrible day", "can't take", "hopeless")
JOY = (
    "finally",
    "passed",
    "got the job",
    "we did it",
    "i did it",
    "excited",
    "great news",
    "promoted",
    "won",
)
HELLO = ("hello", "hi there", "good morning", "good afternoon", "good evening", "hey robot")
BYE = (
    "bye",
    "heading out",
    "see you",
    "i'm leaving",
    "im leaving",
    "i have to go",
    "gotta go",
    "leaving now",
)
ARRIVE = ("walks in", "enters", "entering", "arrives", "arriving", "at the door", "comes in", "steps in")
LEAVE_CAPTION = ("walks out", "leaves", "leaving", "exits", "heads to the door")
HELP = (
    "can you",
    "could you",
    "help me",
    "how do i",
    "how can i",
    "what should i",
    "where is",
    "any idea",
    "i can't figure",
    "i don't know how",
    "i'm lost",
    "which way",
)
HAZARD = ("boil*", "smok*", "steam*", "spill*", "fire", "falls", "falling", "overflow*", "burning", "spark*")
WHERE_LEFT = re.compile(
    r"where (did i|have i|'?d i) (put|leave|left|place|placed) (my |the )?(?P<obj>[\w ]+?)\??$", re.I
)
PUT = re.compile(
    r"\b(i'?ll |i |i'm |im )?(put|left|leave|place|placed|putting|leaving) (my |the )(?P<obj>[\w]+( [\w]+)?) "
    r"(?P<prep>on|in|under|next to|by|behind) (the |my )?(?P<loc>[\w]+( [\w]+)?)",
    re.I,
)
REMIND = re.compile(r"remind me (to |about |of )?(?P<task>[^.?!]+)", re.I)
TURN_REQ = re.compile(r"\b(turn|look) (to |towards |toward )?(the |your )?(?P<dir>left|right)\b", re.I)
MOVE_REQ = re.compile(r"\b(come (closer|here|over)|step (forward|closer)|move (forward|closer))\b", re.I)
BACK_REQ = re.compile(r"\b(step back|move back|back up|give me (some )?space)\b", re.I)


@functools.cache
def _word_re(word: str) -> re.Pattern[str]:
    stem = word.endswith("*")
    body = re.escape(word.rstrip("*").strip())
    return re.compile(r"(?<!\w)" + body + (r"\w*" if stem else r"(?!\w)"))


def _hits(text: str, words: tuple[str, ...]) -> list[str]:
    """The keywords found in ``text`` as whole words, each unless negated just before it."""
    low = text.lower()
    out = []
    for w in words:
        if any(not _NEG.search(low[: m.start()]) for m in _word_re(w).finditer(low)):
            out.append(w.rstrip("*"))
    return out


@dataclass
class HeuristicState:
    profile: str = ""
    placements: dict[str, str] = field(default_factory=dict)
    reminders: list[str] = field(default_factory=list)
    events: list[str] = field(default_factory=list)
    open_question_t: float | None = None
    last_user_t: float = 0.0
    person_seen: bool = False


class HeuristicCognition:
    """Rule-based encode + plan; see the module docstring. ``name`` = "heuristic"."""

    name = "heuristic"

    def __init__(self) -> None:
        self.state = HeuristicState()

    def reset(self) -> None:
        self.state = HeuristicState()

    # -- encoder --------------------------------------------------------------------------
    def encode(self, turns: list[TranscriptTurn], frames: list[Frame], history: ActionHistory) -> MemoryBank:
        s = self.state
        for f in frames:
            if f.caption and user_visible(f.caption):
                s.profile = f.caption.rstrip(".")
                s.person_seen = True
        for turn in turns:
            if turn.speaker != "user":
                if s.open_question_t is not None and turn.t >= s.open_question_t:
                    s.open_question_t = None
                continue
            s.last_user_t = max(s.last_user_t, turn.t)
            if "?" in turn.text:
                s.open_question_t = turn.t
            for pm in PUT.finditer(turn.text):
                s.placements[pm["obj"].lower()] = f"{pm['prep']} {pm['loc']}".lower()
            m = REMIND.search(turn.text)
            if m and m["task"].strip() not in s.reminders:
                s.reminders.append(m["task"].strip())
            s.events.append(f"user said '{turn.text[:60]}' at {turn.t:.0f}s")
        s.events = s.events[-3:]
        actions = [g.rstrip(" .") for _, g in history.gestures[-3:]] + [
            p[:40].rstrip(" .!?") for _, p in history.phrases[-2:]
        ]
        return MemoryBank(
            user_profile=f"The visible person: {s.profile}." if s.profile else "",
            user_mental_state="",
            event_timeline=("Recently, " + "; ".join(s.events) + ".") if s.events else "",
            workspace_status=("Placed items: " + ", ".join(f"{k} {v}" for k, v in s.placements.items()) + ".")
            if s.placements
            else "",
            unresolved_tasks=("Reminders requested: " + "; ".join(s.reminders) + ".") if s.reminders else "",
            robot_actions=("Robot did: " + "; ".join(actions) + ".") if actions else "",
        )

    # -- planner --------------------------------------------------------------------------
    def plan(
        self, turns: list[TranscriptTurn], frame: Frame | None, now: float, history: ActionHistory
    ) -> BehaviorPlan:
        s = self.state
        scores = {d: 1 for d in DIMENSIONS}
        reasons: list[str] = []
        gesture, speech = "", ""
        loco: list[LocomotionCommand] = []
        user_text = " ".join(t.text for t in turns if t.speaker == "user")
        caption = frame.caption if frame is not None and frame.caption else ""

        def raise_to(dim: str, level: int, why: str) -> None:
            if level > scores[dim]:
                scores[dim] = level
            reasons.append(f"{dim}={level}: {why}")

        if hz := _hits(caption, HAZARD):
            raise_to("visual_scene_change", 5, f"hazard in view ({hz[0].strip()})")
            speech = f"Careful, I can see something needs attention: {caption.rstrip('.')}."
        if st := _hits(user_text, STRONG_DISTRESS):
            raise_to("emotional_need", 5, f"strong distress ({st[0]})")
            gesture = gesture or "Lower both hands slowly and tilt the head to show concern"
            speech = speech or "That sounds really hard. I'm here with you; take your time."
        elif d := _hits(user_text, DISTRESS):
            raise_to("emotional_need", 4, f"distress ({d[0].strip()})")
            gesture = gesture or "Tilt the head slightly and open the hands to show empathy"
        if j := _hits(user_text, JOY):
            raise_to("emotional_need", 4, f"joy ({j[0].strip()})")
            gesture = gesture or "Raise both arms with open hands to celebrate"
        if _hits(caption, ARRIVE) or _hits(user_text, HELLO):
            raise_to("social_protocol", 4, "someone arrives or greets")
            gesture = gesture or "Raise the right hand and wave to greet"
        leaving = _hits(user_text, BYE) or _hits(caption, LEAVE_CAPTION)
        if leaving:
            raise_to("social_protocol", 4, "the user is leaving")
            gesture = gesture or "Raise the right hand and wave goodbye"
            if s.reminders:
                raise_to("user_intent", 5, "a requested reminder is pending")
                speech = speech or f"Before you go, you asked me to remind you to {s.reminders[0]}."
        speech, gesture = self._user_requests(turns, raise_to, speech, gesture, loco)
        if scores["user_intent"] < 4 and _hits(user_text, HELP):
            raise_to("user_intent", 4, "help request or question")
            gesture = gesture or "Nod the head to acknowledge the request"
        if s.open_question_t is not None and now - max(s.open_question_t, s.last_user_t) >= 30.0:
            raise_to("conversation_state", 3, "a question of the user has gone unanswered for 30 s")

        ms = MotivationScores(**scores)
        triggered = ms.at_least(4)
        if not triggered:
            gesture, speech, loco = "", "", []
        elif ms.max < 5:
            speech = ""
        return BehaviorPlan(
            scores=ms,
            triggered=triggered,  # type: ignore[arg-type]
            motion_intent=gesture,
            should_interrupt=bool(speech) and scores["visual_scene_change"] == 5,
            dialogue_prefill=speech,
            locomotion=loco,
            reasoning="heuristic: " + ("; ".join(reasons) if reasons else "no rule fired"),
        )

    def _user_requests(
        self,
        turns: list[TranscriptTurn],
        raise_to: Callable[[str, int, str], None],
        speech: str,
        gesture: str,
        loco: list[LocomotionCommand],
    ) -> tuple[str, str]:
        """The rules on each user turn: where was an object left (memory recall), turn, come
        closer, step back (appended to ``loco``) -> the (speech, gesture) so far."""
        s = self.state
        for turn in turns:
            if turn.speaker != "user":
                continue
            m = WHERE_LEFT.search(turn.text.strip())
            if m:
                obj = m["obj"].strip().lower()
                loc = next((v for k, v in s.placements.items() if k in obj or obj in k), None)
                if loc:
                    raise_to("user_intent", 5, f"asks where the {obj} is; memory has it")
                    speech = speech or f"You put your {obj} {loc}."
                else:
                    raise_to("user_intent", 4, f"asks where the {obj} is; not in memory")
                    gesture = gesture or "Tilt the head and shrug the shoulders to show uncertainty"
            if m := TURN_REQ.search(turn.text):
                raise_to("user_intent", 5, f"asks the robot to turn {m['dir']}")
                # TURN_REQ only matches left/right; spelled out so the Literal type holds
                side: Literal["left", "right"] = "left" if m["dir"].lower() == "left" else "right"
                loco.append(
                    LocomotionCommand(
                        action="turn",
                        direction=side,
                        magnitude=45.0,
                        tracking_target="direction the user pointed to",
                        reasoning="explicit request",
                    )
                )
            elif MOVE_REQ.search(turn.text):
                raise_to("user_intent", 5, "asks the robot to come closer")
                loco.append(
                    LocomotionCommand(
                        action="move",
                        direction="forward",
                        magnitude=0.4,
                        tracking_target="user",
                        reasoning="explicit request",
                    )
                )
            elif BACK_REQ.search(turn.text):
                raise_to("user_intent", 5, "asks the robot to step back")
                loco.append(
                    LocomotionCommand(
                        action="move",
                        direction="backward",
                        magnitude=0.4,
                        tracking_target="user",
                        reasoning="explicit request",
                    )
                )
        return speech, gesture
