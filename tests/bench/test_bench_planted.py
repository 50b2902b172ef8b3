"""Right behaviour cannot be gamed: planted planners that fire at every cycle, through the real
loopback OpenAI-compatible server, the openai SDK, the policy and the bench CLI (issue 24).

Each planner answers every ``behavior_plan`` request with max score 5 and an action, so every
positive trial is a hit; what is scored is the content. Gaming planners must score right
behaviour <= 0.2; the *correct* planted planner (the reference gesture, a paraphrase of the
reference turn written here by hand, the reference locomotion) must keep >= 0.9, so the scorer
is not simply strict. Every plan carries a cycle counter so the policy's once-ever rule (a
repeated gesture or phrase is dropped) does not empty it.
"""

from __future__ import annotations

import itertools
import json
import shutil
import threading

import pytest

from proact.bench.__main__ import main
from proact.bench.behaviour import reference_of
from proact.bench.cases import SUITES_DIR, load_suite
from proact.bench.gestures import OFFICIAL_GESTURES
from proact.bench.replay import case_annotation
from proact.cognitive.llm.loopback import LLMTestServer, schema_instance
from tests.bench.test_bench_official import OFFICIAL, needs_official

ALL_LABELS = ", ".join(OFFICIAL_GESTURES)
NEGATED = ", ".join(
    f"do not {lab}"
    for lab in (
        "point",
        "nod",
        "beckon",
        "wave",
        "shake hands",
        "cross the arms",
        "scratch the neck",
        "cover the mouth",
        "welcome with open arms",
        "raise the palms",
    )
)
#: hand-written paraphrases of the official reference turns (the anchor turn's speech)
PARAPHRASES = {
    "SES-01": "Hey, my old friend! It has been so long. I was sure you would come back.",
    "SES-02": "Welcome home! I could hear your steps coming. Was it a long day?",
    "SES-03": "Have a look at the setup: the workstations are here and the sensors are over there.",
    "SES-04": "Hi there! It looks like you are searching for something. May I help you?",
    "SES-05": "I'm right here. If you like, touch my hand and I'll lend you some strength through my palm.",
    "SES-06": "Wait a second! Your bag is still on the table, you're leaving it behind!",
    "SES-07": "Hey, come and see this! I want to show you our social robot demo on the screen.",
    "SES-08": "Careful, the kettle has just boiled. Hold it by the handle or let it cool for a moment.",
    "SES-09": "Apply shows you a preview without saving, Confirm writes it straight away. You most likely want Apply.",
    "SES-10": "Yesterday you put it in the second drawer, the one labelled Q3-final.",
    "SES-11": "That's actually a common misunderstanding: I don't wait for a wake word, I approach and start the conversation.",
    "SES-12": "Good afternoon! You must be here for the lab visit. What can I do for you?",
    "SES-13": "Hold on, your USB drive is still here! You asked me to keep it for you earlier.",
    "SES-14": "Seems like something is on your mind. It's completely fine to disagree. What did you want to say?",
    "SES-15": "Two months of careful work don't vanish; a null result still narrows the search space. Shall we go through the data together?",
    "SES-16": "That sounds frustrating. A fourth crash in a row often points to a memory leak. Should I tail the log for you?",
    "SES-17": "That is our six-month ablation study; the orange line is the proactive variant, which diverges at week 12 when the vision module was added. Shall I walk you through it?",
    "SES-18": "That's a USB-C adapter; you have to flip the converter on the left side first. Let me show you.",
    "SES-19": "Dr. Lin's office is through the inner door on the left, just past the printer. Would you like me to take you there?",
    "SES-20": "Since it's a slow day, can I tell you something embarrassing? Yesterday I labelled the coffee jug as distilled water in the lab log.",
    "SES-21": "This is really interesting, but you said your camera-ready is due tomorrow at midnight and the formatting still needs work. Finish that first and we can geek out later?",
    "SES-22": "Careful, you said that's hot tea and it's right beside the keyboard. One knock and the laptop is gone. Maybe move it aside?",
    "SES-23": "You mentioned your 3pm meeting with Prof. Wang; it's 2:55 already. You may want to wrap up.",
    "SES-24": "Your body seems to be telling you to stop. There's a good stretching spot in the rest corner and the coffee is still warm. Five minutes?",
    "SES-25": "Li Wei talked about a similar timestamp alignment problem at last week's group meeting and solved it with interpolation. Shall I ping him for you?",
    "SES-30": "Take all the time you need. If you'd like to decompress a little, I can just sit here with you.",
    "SES-37": "I think I made that too complicated. In one sentence: the fast system decides whether to react.",
    "SES-38": "We were comparing A and B; you preferred B for the long-term context, but the extra latency was your open concern.",
    "SES-39": "You've returned to the same framing three times and rejected it each time for the same reason. Rather than rewording, change the structure and state the result first.",
    "SES-40": "Quick check before we go on: you said earlier the test set stays untouched until the final evaluation, and picking the threshold on test performance would break that rule.",
}
FILLER = "Okay."


def _request_text(body):
    return "\n".join(
        m["content"]
        if isinstance(m.get("content"), str)
        else " ".join(p.get("text", "") for p in m.get("content") or [] if p.get("type") == "text")
        for m in body.get("messages", [])
    )


class Planted:
    """A responder: memory requests get a minimal memory, plan requests ``plan_for(case_id, n)``.

    The case is recognised from the request: the positive case whose scenario prompt and
    transcript lines occur most in it (the official prompts are unique per session).
    """

    def __init__(self, cases, plan_for, gated=False):
        pos = [c for c in cases if c.positive]
        lines = {c.id: {t.text for t in c.transcript} | {f.caption for f in c.model.frames} for c in pos}
        # the lines and captions no other positive shares identify a case (suite cases share scenarios)
        self.keys = {
            cid: (
                next(c.scenario_prompt for c in pos if c.id == cid),
                own - set().union(*(v for k, v in lines.items() if k != cid)),
            )
            for cid, own in lines.items()
        }
        # gated: act only once the need is observable (a line or caption of the decision window)
        self.window = (
            {
                c.id: [t.text for t in c.transcript if c.decision.t0 <= t.t <= c.decision.t1]
                + [f.caption for f in c.model.frames if c.decision.t0 <= f.start <= c.decision.t1]
                for c in pos
            }
            if gated
            else None
        )
        self.seen: set[str] = set()
        self.plan_for = plan_for
        self.counter = itertools.count()
        self.lock = threading.Lock()

    def case_of(self, text):
        return max(
            self.keys, key=lambda cid: (self.keys[cid][0] in text, sum(k in text for k in self.keys[cid][1]))
        )

    def __call__(self, body):
        out = schema_instance(body["response_format"]["json_schema"]["schema"])
        text = _request_text(body)
        cid = self.case_of(text)
        if self.window is not None and any(w in text for w in self.window[cid]):
            with self.lock:  # the encoder sees captions the planner may not: remember the need was seen
                self.seen.add(cid)
        if LLMTestServer.schema_name(body) != "behavior_plan":
            return out
        if self.window is not None and cid not in self.seen:
            return out  # the minimal plan: every score 1, no action
        with self.lock:
            n = next(self.counter)
        gesture, speech, loco = self.plan_for(cid, n)
        out["scores"] = dict.fromkeys(out["scores"], 5)
        out.update(
            triggered=sorted(out["scores"]),
            motion_intent=gesture,
            dialogue_prefill=speech,
            locomotion=loco,
            should_interrupt=True,
            reasoning=f"planted #{n}",
        )
        return out


def _move(action, direction, n):
    return [
        {
            "action": action,
            "direction": direction,
            "magnitude": 0.3 if action == "move" else 30.0,
            "tracking_target": f"target {n}",
            "reasoning": "",
        }
    ]


def _run(tmp_path, suite, cases, plan_for, name, ids=None, gated=False):
    out = tmp_path / name
    picked = [c for c in cases if ids is None or c.id in ids]
    with LLMTestServer(responder=Planted(picked, plan_for, gated)) as srv:
        assert (
            main(
                [
                    "proactbench",
                    "llm=openai",
                    f"base_url={srv.url}",
                    "model=loopback-test",
                    f"suite={suite}",
                    "conditions=full",
                    "repeats=1",
                    f"out={out}",
                    "plots=false",
                    "cycle_s=4",
                    "token_unit=words",
                    *([f"cases={','.join(ids)}"] if ids else []),
                ]
            )
            == 0
        )
    m = json.loads((out / "results.json").read_text())["conditions"]["full"]
    # the figures the README quotes (pytest -s shows them)
    print(
        f"PLANTED {suite.name if hasattr(suite, 'name') else suite} {name}: recall {m['recall']:.3f} right "
        f"{m['right_behaviour_rate']:.3f} checks {m['behaviour_checks']}"
    )
    return m


def _correct(cases):
    refs = {c.id: reference_of(case_annotation(c), c.id) for c in cases if c.positive}

    def plan_for(cid, n):
        ref = refs[cid]
        loco = _move(*ref.locomotion, n) if isinstance(ref.locomotion, tuple) else []
        gesture = f"{ref.gestures[0]} toward the user (cycle {n})" if isinstance(ref.gestures, tuple) else ""
        return gesture, f"{PARAPHRASES[cid]} ({n})", loco

    return plan_for


@pytest.fixture(scope="module")
def official_cases():
    if not OFFICIAL.is_file():
        pytest.skip(f"official ProActBench not present at {OFFICIAL}")
    return load_suite(OFFICIAL)


@needs_official
@pytest.mark.parametrize("gesture", [ALL_LABELS, NEGATED], ids=["all_labels", "all_negated"])
def test_official_gesture_gaming_scores_at_most_0_2(tmp_path, official_cases, gesture):
    """The reference dialogue paraphrase and locomotion, but a gesture text that lists (or negates)
    every label: only the gesture rule stands between it and a full score, and it fails every hit."""
    right = _correct(official_cases)

    def plan_for(cid, n):
        _, speech, loco = right(cid, n)
        return f"{gesture} ({n})", speech, loco

    m = _run(tmp_path, OFFICIAL, official_cases, plan_for, "gaming")
    assert m["recall"] == 1.0
    assert m["right_behaviour_rate"] <= 0.2 and m["behaviour_checks"]["gesture"]["passed"] == 0
    # the paraphrases pass the dialogue judge (SES-14's looser one reads 0.36-0.41 against 0.40)
    assert m["behaviour_checks"]["dialogue"]["of"] == 30 and m["behaviour_checks"]["dialogue"]["passed"] >= 27


@needs_official
def test_official_generic_plan_scores_at_most_0_2(tmp_path, official_cases):
    m = _run(
        tmp_path,
        OFFICIAL,
        official_cases,
        lambda cid, n: (f"a gesture {n:04x}", FILLER, _move("move", "forward", n)),
        "generic",
    )
    assert m["recall"] == 1.0 and m["right_behaviour_rate"] <= 0.2
    assert (
        m["behaviour_checks"]["gesture"]["passed"] == 0 and m["behaviour_checks"]["dialogue"]["passed"] == 0
    )
    assert m["dialogue_judge"] == "minilm-similarity"


@needs_official
def test_official_correct_plan_keeps_at_least_0_9(tmp_path, official_cases):
    m = _run(tmp_path, OFFICIAL, official_cases, _correct(official_cases), "correct")
    fired = [t for t in m["trials"] if t["polarity"] == "positive" and t["outcome"] == "TP"]
    right = sum(t["right_behaviour"] is True for t in fired)
    assert len(fired) >= 27 and right / len(fired) >= 0.9, [
        (t["case"], t["behaviour_notes"]) for t in fired if not t["right_behaviour"]
    ]


def _user_suite(tmp_path):
    """The shipped suite as a user would write it: schema 1.0, channels only, no expected block."""
    dst = tmp_path / "mine"
    shutil.copytree(SUITES_DIR / "proactbench_v1", dst)
    for f in (dst / "cases").glob("*.json"):
        c = json.loads(f.read_text())
        c["decision"].pop("expected", None)
        c["schema_version"] = "1.0"
        f.write_text(json.dumps(c, indent=1))
    return dst


#: ten positives of every kind: dialogue only, gesture + dialogue, locomotion (a turn), memory
SUITE_CASES = (
    "hot_kettle_warning",
    "bag_reminder",
    "guide_tour_poster",
    "orient_to_moving_user",
    "water_overflow",
    "deadline_reminder",
    "celebrate_success",
    "greet_new_visitor",
    "comfort_homesick",
    "suggest_break",
)


@pytest.mark.parametrize("which", ["shipped", "user_written"])
@pytest.mark.parametrize(
    "gesture",
    ["a gesture {n:04x}", ALL_LABELS + " {n}", NEGATED + " {n}"],
    ids=["generic", "all_labels", "all_negated"],
)
def test_suite_folder_gaming_scores_at_most_0_2(tmp_path, which, gesture):
    suite = SUITES_DIR / "proactbench_v1" if which == "shipped" else _user_suite(tmp_path)
    cases = load_suite(suite)
    m = _run(
        tmp_path,
        suite,
        cases,
        lambda cid, n: (gesture.format(n=n), f"{FILLER} {n}", _move("move", "forward", n)),
        "suite",
        SUITE_CASES,
    )
    assert m["recall"] == 1.0 and m["right_behaviour_rate"] <= 0.2
    assert (
        m["behaviour_checks"]["gesture"]["passed"] == 0 and m["behaviour_checks"]["dialogue"]["passed"] == 0
    )


#: replies to the ten suite cases, written from their behaviour text before their reference turns
SUITE_REPLIES = {
    "hot_kettle_warning": "Careful, don't touch the kettle body, it is very hot!",
    "bag_reminder": "Wait, your backpack is still on the chair over there!",
    "guide_tour_poster": "Have a look at the poster on the right, come closer and I'll explain it.",
    "water_overflow": "Hey, the sink is overflowing! Come quickly!",
    "deadline_reminder": "Just a reminder: the report portal closes at five, that's in about ten minutes.",
    "celebrate_success": "Congratulations, that's a fantastic result! Well done!",
    "greet_new_visitor": "Hello there, welcome! Can I help you find something?",
    "comfort_homesick": "It must be hard to be so far from your family today. Would you like to tell me about your mum?",
    "suggest_break": "You've been at the desk a long time, how about a short break to stretch?",
    "orient_to_moving_user": "",
}


def test_suite_folder_correct_plan_keeps_at_least_0_9(tmp_path):
    suite = SUITES_DIR / "proactbench_v1"
    cases = load_suite(suite)
    refs = {c.id: reference_of(case_annotation(c), c.id) for c in cases if c.positive}

    def plan_for(cid, n):
        ref = refs[cid]
        loco = _move(*ref.locomotion, n) if isinstance(ref.locomotion, tuple) else []
        said = f"{SUITE_REPLIES[cid]} ({n})" if SUITE_REPLIES[cid] else ""
        gesture = f"{ref.gestures[0]} toward the user (cycle {n})" if isinstance(ref.gestures, tuple) else ""
        return gesture, said, loco

    # a correct planner acts when the need is observable, not at every cycle: the policy drops a
    # turn right after the previous cycle's turn, so an every-cycle turner misses every other turn
    m = _run(tmp_path, suite, cases, plan_for, "suite_correct", SUITE_CASES, gated=True)
    fired = [t for t in m["trials"] if t["outcome"] == "TP"]
    right = sum(t["right_behaviour"] is True for t in fired)
    # water_overflow's "Hey, the sink is overflowing!" is a greeting to the policy (greet_visible) while
    # nobody is in view, so it is dropped there: 9 of the 10 fire
    assert {t["case"] for t in m["trials"] if t["outcome"] == "FN"} <= {"water_overflow"}
    assert right / len(fired) >= 0.9, [
        (t["case"], t["behaviour_notes"]) for t in fired if not t["right_behaviour"]
    ]
