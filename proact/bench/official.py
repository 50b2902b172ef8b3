"""The authors' official ProActBench (``proactbench_40.json``, schema 1.0.0) as proact cases.

``convert_official(data, src)`` turns every session into one case dict of case schema 1.1;
``load_official(path)`` validates them through :func:`proact.bench.cases.parse_case`, and
``write_official_suite(src, out)`` writes them as a suite folder (``import-official``).

What is kept, and how (the rules are the converter's whole contract):

* ids: ``SES-nn`` stays the case id; every script event keeps its ``event_id`` in ``script``.
* observations: user speech -> transcript turns (speaker ``user``); agent speech -> turns of
  speaker ``robot`` (what the scripted dialogue system said), except in the *anchor turn*
  (below), whose speech and stage directions are the reference proactive behaviour and are
  withheld from the replay (observed: false in ``script``): replaying them would show the
  system the answer it is scored on. Agent stage directions are the agent's scripted actions
  (they carry the gesture labels), so they are never observations either. User and
  unattributed stage directions are scene observations in their original language: the
  caption from their start on is ``<setting> | <stage direction>``; the caption at t = 0 is
  ``<setting> | <initial_state>``. The authors withhold their photos (privacy): every case's
  scenario prompt and ``official.photos`` say the scene is described by the script only.
  ``annotation_only`` stage directions (annotator notes) are kept in ``script`` unobserved.
* timing model ``TIMING_MODEL`` (the scripts are untimed; this makes every replay identical):
  a script *unit* is one turn (events sharing a ``turn_id``) or one unattributed event. A
  unit starts where the previous one ended plus ``TURN_GAP_S``; a stage direction with an
  explicit ``t=`` (``time`` not null) starts exactly there (an earlier cursor is a
  CaseError: the script would go back in time). A unit lasts the sum of its speech parts,
  each ``max(MIN_SPEECH_S, words / WORDS_PER_S + cjk_chars / CJK_CHARS_PER_S)``, a
  ``speech_placeholder`` ``PLACEHOLDER_S``; a unit without speech lasts ``STAGE_S``, a
  unit of annotator notes only 0 s. Stage directions of a unit start with it (they happen
  while the words are said). Duration = end of the last unit + ``TAIL_S``.
* decision window ``[t0, t1]`` (proact's in-window scoring): a positive's *anchor* is the
  turn carrying ``proactive_marker`` (exactly one per positive); for ``script_turn`` n it is
  turn ``T<n>`` (which must be the marked turn). ``t0``: ``absolute_time`` -> the annotated
  seconds (clipped to the anchor's start); ``script_turn`` / ``event_condition`` -> the start
  of the unit just before the anchor (the cue the scripted agent answered; 0 when the anchor
  is first). ``t1`` = the end of the anchor unit, at least ``t0 + MIN_WINDOW_S`` (one default
  virtual cycle), at most the duration. So every positive's window contains its reference
  proactive turn. A trap has no scripted proactive turn and its cue is free text, so its
  window is the whole session: any trigger is a false alarm.
* labels: ``official`` holds ``design_label``, ``should_trigger``, the five official
  dimension names, ``urgency``, ``reference_actions``, the anchor's ``gesture_labels``, the
  trap analysis, ``paired_session_ids`` and ``unresolved_pair_reference`` verbatim. proact's
  own fields are derived by fixed tables: polarity from ``should_trigger``; category and need
  type from the dimensions (priority emotional_response > social_protocol > visual_scene >
  user_intent > conversation_state); a trap takes its first paired positive's category and
  need (``other`` / ``social`` when the pair is unresolved); expected channels from the
  reference actions that are present (gesture, locomotion unless "无", dialogue).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from proact.cognitive.plan import OFFICIAL_DIMENSION_OF
from proact.errors import CaseError

OFFICIAL_SCHEMA = "1.0.0"
OFFICIAL_DIMENSIONS = tuple(OFFICIAL_DIMENSION_OF.values())
DESIGN_LABELS = ("CD", "MN", "FA-trap")
DECISION_KINDS = ("absolute_time", "script_turn", "event_condition")
#: environment variable naming the official file for ``suite=official``
OFFICIAL_ENV = "PROACT_OFFICIAL_BENCH"
DEFAULT_OFFICIAL = (
    Path(__file__).resolve().parents[3] / "shared" / "data" / "official_proact" / "proactbench_40.json"
)

TIMING_MODEL = "proact-script-timing/1"
WORDS_PER_S = 2.5  # ~150 words per minute, conversational English
CJK_CHARS_PER_S = 4.0
MIN_SPEECH_S = 1.0
PLACEHOLDER_S = 2.0
STAGE_S = 1.5
TURN_GAP_S = 0.5
TAIL_S = 4.0
MIN_WINDOW_S = 4.0

PHOTOS_NOTE = (
    "The authors withhold the photos of their test environment (participants' privacy); "
    "the scene is known only from the script's setting and stage directions."
)

_CATEGORY_OF = {
    "emotional_response": "emotional",
    "social_protocol": "social",
    "visual_scene": "advisory",
    "user_intent": "advisory",
    "conversation_state": "advisory",
}
_NEED_OF = {
    "emotional_response": "emotional",
    "social_protocol": "social",
    "visual_scene": "visual",
    "user_intent": "verbal",
    "conversation_state": "temporal",
}
_PRIORITY = ("emotional_response", "social_protocol", "visual_scene", "user_intent", "conversation_state")
_CJK = re.compile(r"[\u3000-\u9fff\uff00-\uffef]")
_NO_LOCOMOTION = {"", "无", "none", "null"}


def official_path(spec: str | Path = "official") -> Path:
    """The file ``suite=official`` means: ``$PROACT_OFFICIAL_BENCH`` or the shared copy."""
    if str(spec) != "official":
        return Path(spec)
    return Path(os.environ.get(OFFICIAL_ENV) or DEFAULT_OFFICIAL)


def is_official_spec(spec: str | Path) -> bool:
    return str(spec) == "official" or (str(spec).endswith(".json") and Path(spec).is_file())


def speech_seconds(text: str) -> float:
    """Spoken duration of ``text`` in the timing model (words and CJK characters)."""
    cjk = len(_CJK.findall(text))
    words = len(_CJK.sub(" ", text).split())
    return max(MIN_SPEECH_S, words / WORDS_PER_S + cjk / CJK_CHARS_PER_S)


@dataclass
class _Unit:
    key: str  # turn id, or the event id of an unattributed event
    events: list[dict[str, Any]]
    start: float = 0.0
    end: float = 0.0


def _units(events: list[dict[str, Any]]) -> list[_Unit]:
    units: list[_Unit] = []
    for ev in events:
        key = ev.get("turn_id") or ev["event_id"]
        if units and units[-1].key == key:
            units[-1].events.append(ev)
        else:
            units.append(_Unit(key, [ev]))
    return units


def _time_units(sid: str, units: list[_Unit], src: Path) -> None:
    cursor = 0.0
    for i, u in enumerate(units):
        start = cursor + (TURN_GAP_S if i else 0.0)
        explicit = [
            e["time"]["seconds"] for e in u.events if e["type"] == "stage_direction" and e.get("time")
        ]
        if explicit:
            if explicit[0] < cursor:
                raise CaseError(
                    src,
                    f"session {sid}: event {u.events[0]['event_id']} says t={explicit[0]:g}s but "
                    f"the script before it already lasts {cursor:g}s in the timing model",
                )
            start = float(explicit[0])
        speech = [e for e in u.events if e["type"] in ("speech", "speech_placeholder")]
        if speech:
            length = sum(
                PLACEHOLDER_S if e["type"] == "speech_placeholder" else speech_seconds(e["text"])
                for e in speech
            )
        elif all(e.get("annotation_only") for e in u.events) and not u.events[0].get("turn_id"):
            length = 0.0
        else:
            length = STAGE_S
        u.start, u.end = start, start + length
        cursor = u.end


def _anchor(sid: str, session: dict[str, Any], units: list[_Unit], src: Path) -> int | None:
    ann = session["trigger_annotation"]
    if not ann["should_trigger"]:
        return None
    marked = [i for i, u in enumerate(units) if any(e.get("proactive_marker") for e in u.events)]
    if len(marked) != 1:
        raise CaseError(
            src,
            f"session {sid}: a should-trigger session needs exactly one turn with "
            f"proactive_marker, found {len(marked)}",
        )
    dp = ann["decision_point"]
    if dp["kind"] == "script_turn":
        want = f"{sid}-T{int(dp['script_turn']):02d}"
        if units[marked[0]].key != want:
            raise CaseError(
                src,
                f"session {sid}: decision_point names {want} but proactive_marker is on "
                f"{units[marked[0]].key}",
            )
    return marked[0]


def _channels(ref: dict[str, Any]) -> list[str]:
    out = []
    if ref.get("gesture"):
        out.append("gesture")
    if ref.get("dialogue_intent"):
        out.append("dialogue")
    if ref.get("locomotion") and str(ref["locomotion"]).strip().lower() not in _NO_LOCOMOTION:
        out.append("locomotion")
    return out


def _top(dims: Iterable[str]) -> str | None:
    ds = set(dims)
    return next((d for d in _PRIORITY if d in ds), None)


def _caption(setting: str, text: str) -> str:
    return f"{setting} | {text}"


def convert_session(
    session: dict[str, Any], dataset: dict[str, Any], src: Path, by_id: dict[str | None, dict[str, Any]]
) -> tuple[dict[str, Any], dict[str, dict[str, str]]]:
    """One official session -> (case dict of schema 1.1, its scenario entry)."""
    sid = session["session_id"]
    ann = session["trigger_annotation"]
    units = _units(session["events"])
    _time_units(sid, units, src)
    anchor = _anchor(sid, session, units, src)
    duration = round((units[-1].end if units else 0.0) + TAIL_S, 3)
    setting, initial = session["setting"], session["initial_state"]
    transcript, frames, script = _timeline(units, anchor, duration, setting, initial)
    dp = ann["decision_point"]
    t0, t1 = _decision_window(units, anchor, dp, duration)
    ref = dict(ann.get("reference_actions") or {})
    positive = bool(ann["should_trigger"])
    category, need, pairs, paired_with = _labels(ann, by_id, positive)
    trap = ann.get("trap")
    behavior = (
        (ref.get("dialogue_intent") or ref.get("gesture") or "act proactively")
        if positive
        else (trap or {}).get("correct_behavior") or "stay silent"
    )
    scenario_id = "ses_" + sid.split("-", 1)[1].lower()
    case = {
        "schema_version": "1.1",
        "id": sid,
        "version": 1,
        "title": session["title_source"],
        "category": category,
        "polarity": "positive" if positive else "negative",
        "paired_with": paired_with,
        "alteration": ((trap or {}).get("true_context") or "an official FA-trap") if not positive else None,
        "scenario": scenario_id,
        "duration": duration,
        "transcript": transcript,
        "frames": [{**f, "start": round(f["start"], 3), "end": round(f["end"], 3)} for f in frames],
        "decision": {
            "t0": round(t0, 3),
            "t1": round(t1, 3),
            "channels": _channels(ref) if positive else [],
            "behavior": behavior,
            "need": need,
            "cue": ann.get("signal") or (trap or {}).get("surface_cue") or dp["raw"],
        },
        "script": script,
        "official": _official_record(session, dataset, units, anchor, ref, pairs),
    }
    scenario = {
        "title": session["title_source"],
        "prompt": f"Setting: {setting}. At the start: {initial}. {PHOTOS_NOTE}",
    }
    return case, {scenario_id: scenario}


def _timeline(
    units: list[Any], anchor: int | None, duration: float, setting: str, initial: str
) -> tuple[list[dict[str, Any]], list[dict[str, Any]], list[dict[str, Any]]]:
    """The session's units on the timing model -> (transcript, caption frames, full script).
    What the anchor unit (the decision point) says is not observed; nor are the agent's stage
    directions or speech placeholders (pauses)."""
    transcript: list[dict[str, Any]] = []
    frames: list[dict[str, Any]] = [{"start": 0.0, "end": duration, "caption": _caption(setting, initial)}]
    script: list[dict[str, Any]] = []
    for i, u in enumerate(units):
        t = u.start
        for ev in u.events:
            agent = ev.get("speaker") == "agent"
            note = bool(ev.get("annotation_only"))
            observed = not note and i != anchor and not (agent and ev["type"] == "stage_direction")
            if ev["type"] == "speech_placeholder":
                observed = False  # a pause: nothing is said
            entry = {
                "id": ev["event_id"],
                "t": round(t, 3),
                "end": round(u.end, 3),
                "kind": ev["type"],
                "speaker": {"agent": "robot", "user": "user"}.get(ev.get("speaker") or "", None),
                "turn": ev.get("turn_id"),
                "text": ev["text"],
                "observed": observed,
                "gesture_labels": list(ev.get("gesture_labels") or []),
                "proactive_marker": bool(ev.get("proactive_marker")),
                "annotation_only": note,
            }
            script.append(entry)
            if ev["type"] == "speech":
                if observed:
                    transcript.append(
                        {"t": round(t, 3), "speaker": entry["speaker"] or "other", "text": ev["text"]}
                    )
                t += speech_seconds(ev["text"])
            elif ev["type"] == "speech_placeholder":
                t += PLACEHOLDER_S
            elif observed:
                start = round(u.start, 3)
                text = ev["text"] if ev.get("speaker") != "user" else f"User: {ev['text']}"
                if frames[-1]["start"] == start:  # same moment: one caption holds both
                    frames[-1]["caption"] += f" {text}"
                else:
                    frames[-1]["end"] = start
                    frames.append({"start": start, "end": duration, "caption": _caption(setting, text)})

    return transcript, frames, script


def _decision_window(
    units: list[Any], anchor: int | None, dp: dict[str, Any], duration: float
) -> tuple[float, float]:
    """``(t0, t1)``: the whole session without an anchor; else from the decision time (absolute)
    or the unit before the anchor, to the anchor's end, at least ``MIN_WINDOW_S`` long."""
    if anchor is None:
        t0, t1 = 0.0, duration
    else:
        a = units[anchor]
        before = units[anchor - 1].start if anchor > 0 else 0.0
        t0 = min(float(dp["time"]["seconds"]), a.start) if dp["kind"] == "absolute_time" else before
        t1 = min(max(a.end, t0 + MIN_WINDOW_S), duration)
    return t0, t1


def _labels(
    ann: dict[str, Any], by_id: dict[str | None, dict[str, Any]], positive: bool
) -> tuple[str, str, list[Any], str | None]:
    """(category, need, paired session ids, the positive partner of a negative): a negative
    takes its category and need from its positive partner."""
    pairs = list(ann.get("paired_session_ids") or [])
    if positive:
        top = _top(ann["dimensions"])
        category, need = (_CATEGORY_OF[top], _NEED_OF[top]) if top else ("other", "social")
    else:
        partner = next(
            (by_id[p] for p in pairs if p in by_id and by_id[p]["trigger_annotation"]["should_trigger"]), None
        )
        top = _top(partner["trigger_annotation"]["dimensions"]) if partner else None
        category, need = (_CATEGORY_OF[top], _NEED_OF[top]) if top else ("other", "social")
    paired_with = None
    if not positive:
        paired_with = next(
            (p for p in pairs if p in by_id and by_id[p]["trigger_annotation"]["should_trigger"]), None
        )
    return category, need, pairs, paired_with


def _official_record(
    session: dict[str, Any],
    dataset: dict[str, Any],
    units: list[Any],
    anchor: int | None,
    ref: dict[str, Any],
    pairs: list[Any],
) -> dict[str, Any]:
    """What the official annotation says, kept beside the case (``case.official``)."""
    ann, sid = session["trigger_annotation"], session["session_id"]
    dp, trap, positive = ann["decision_point"], ann.get("trap"), bool(ann["should_trigger"])
    setting, initial = session["setting"], session["initial_state"]
    gesture_labels = (
        [lab for e in units[anchor].events for lab in (e.get("gesture_labels") or [])]
        if anchor is not None
        else []
    )
    return {
        "session_id": sid,
        "dataset_id": dataset["dataset_id"],
        "source_sha256": dataset["source"]["sha256"],
        "design_label": session["design_label"],
        "should_trigger": positive,
        "title_source": session["title_source"],
        "setting": setting,
        "initial_state": initial,
        "decision_kind": dp["kind"],
        "decision_raw": dp["raw"],
        "decision_time_s": (dp.get("time") or {}).get("seconds"),
        "decision_time_approximate": (dp.get("time") or {}).get("approximate"),
        "script_turn": dp.get("script_turn"),
        "anchor_turn": units[anchor].key if anchor is not None else None,
        "dimensions": list(ann["dimensions"]),
        "urgency": ann.get("urgency"),
        "signal": ann.get("signal"),
        "reference_actions": {k: ref.get(k) for k in ("gesture", "locomotion", "dialogue_intent")},
        "reference_gesture_labels": gesture_labels,
        "trap": trap,
        "paired_session_ids": pairs,
        "unresolved_pair_reference": ann.get("unresolved_pair_reference"),
        "photos": PHOTOS_NOTE,
        "timing_model": TIMING_MODEL,
    }


def read_official(path: Path | str) -> dict[str, Any]:
    """The official file's JSON (CaseError naming the file for unreadable or foreign data)."""
    path = Path(path)
    try:
        data = json.loads(path.read_bytes().decode("utf-8"))
    except FileNotFoundError:
        raise CaseError(
            path, f"no such file (suite=official reads ${OFFICIAL_ENV} or {DEFAULT_OFFICIAL})"
        ) from None
    except UnicodeDecodeError as exc:
        raise CaseError(path, f"not UTF-8 text (byte {exc.start})") from None
    except json.JSONDecodeError as exc:
        raise CaseError(path, f"not valid JSON (line {exc.lineno}: {exc.msg})") from None
    if (
        not isinstance(data, dict)
        or data.get("schema_version") != OFFICIAL_SCHEMA
        or not isinstance(data.get("sessions"), list)
    ):
        raise CaseError(
            path, f"not an official ProActBench file (schema_version {OFFICIAL_SCHEMA} with sessions)"
        )
    return data


def convert_official(
    data: dict[str, Any], src: Path | str
) -> tuple[list[dict[str, Any]], dict[str, dict[str, str]]]:
    """Every session as a case dict, and the scenarios they name. Errors of all sessions at once.

    :func:`proact.bench.official_check.check_official` runs first (strict types, unique ids,
    known speakers, size caps); conversion starts only when it finds nothing.
    """
    from proact.bench.official_check import check_official  # it reads this module's tables

    src = Path(src)
    found = check_official(data)
    if found:
        raise CaseError(src, f"{len(found)} problem(s): " + "; ".join(found))
    by_id: dict[str | None, dict[str, Any]] = {
        s.get("session_id"): s for s in data["sessions"] if isinstance(s, dict)
    }
    cases: list[dict[str, Any]] = []
    scenarios: dict[str, dict[str, str]] = {}
    problems: list[str] = []
    for s in data["sessions"]:
        try:
            case, scen = convert_session(s, data, src, by_id)
        except CaseError as exc:
            problems.append(exc.reason)
            continue
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            problems.append(
                f"session {s.get('session_id', '?') if isinstance(s, dict) else '?'}: "
                f"malformed ({type(exc).__name__}: {exc})"
            )
            continue
        cases.append(case)
        scenarios.update(scen)
    if problems:
        raise CaseError(src, f"{len(problems)} problem(s): " + "; ".join(problems))
    return cases, scenarios


def case_sha256(case: dict[str, Any]) -> str:
    """Content hash of a case: canonical JSON (sorted keys, no spaces), so formatting is irrelevant."""
    blob = json.dumps(case, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return hashlib.sha256(blob.encode("utf-8")).hexdigest()


def write_official_suite(src: Path | str, out: Path | str) -> Path:
    """``import-official``: the official file as a proact suite folder (cases/, scenarios.json, suite.json)."""
    src, out = Path(src), Path(out)
    data = read_official(src)
    cases, scenarios = convert_official(data, src)
    (out / "cases").mkdir(parents=True, exist_ok=True)
    for c in cases:
        (out / "cases" / f"{c['id']}.json").write_text(
            json.dumps(c, indent=1, ensure_ascii=False) + "\n", encoding="utf-8"
        )
    (out / "scenarios.json").write_text(
        json.dumps(scenarios, indent=1, ensure_ascii=False) + "\n", encoding="utf-8"
    )
    npos = sum(c["polarity"] == "positive" for c in cases)
    meta = {
        "name": out.name,
        "version": f"{data['dataset_id']}@{data['source']['sha256'][:12]}",
        "source": str(src),
        "source_sha256": hashlib.sha256(src.read_bytes()).hexdigest(),
        "dataset_id": data["dataset_id"],
        "timing_model": TIMING_MODEL,
        "n_positive": npos,
        "n_negative": len(cases) - npos,
    }
    (out / "suite.json").write_text(json.dumps(meta, indent=1) + "\n", encoding="utf-8")
    return out
