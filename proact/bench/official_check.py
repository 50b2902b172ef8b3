"""Strict checks of an official ProActBench file, every problem at once, before any conversion.

:func:`check_official` returns one line per problem, each naming the session and the field
(``session SES-07: field events[3].speaker: 'robot' is not agent, user or null``). What is
refused (the same kinds of input the authors' validator refuses; their release-specific
counts, 40 sessions and 152 turns, are not required so that fixtures and subsets load):

* an empty ``sessions`` list; a session that is not an object; a missing or malformed
  ``session_id`` (``SES-nn``); duplicate session ids (each named with its positions);
* booleans that are not JSON booleans: ``should_trigger``, and on stage directions
  ``proactive_marker`` / ``annotation_only`` (``"yes"``, ``1`` are refused, not read as true);
* ``design_label`` outside CD / MN / FA-trap; ``dimensions`` unknown or repeated; a
  should-trigger session's ``urgency`` not an integer 1-5; a trap without its three texts;
  ``paired_session_ids`` naming no other session of the file;
* events: an unknown ``type``; blank ``text``; a speaker of a turn other than ``agent`` /
  ``user`` (an unknown speaker is refused, never relabelled); an unattributed event that is
  not a stage direction with speaker null; a negative ``time.seconds``;
* size caps (:data:`MAX_EVENT_CHARS` per event, :data:`MAX_SESSION_CHARS` per session, text
  characters): the real file's longest event is 174 characters and longest session 679, so
  the caps leave an order of magnitude and stop a 10 MB turn from stalling a replay.
"""

from __future__ import annotations

import re
from collections import defaultdict
from typing import Any

from proact.bench.official import DESIGN_LABELS, OFFICIAL_DIMENSIONS

MAX_EVENT_CHARS = 2_000
MAX_SESSION_CHARS = 20_000
_SID = re.compile(r"^SES-[0-9]{2,3}$")
_EVENT_TYPES = ("speech", "stage_direction", "speech_placeholder")


def _is_bool(v: Any) -> bool:
    return type(v) is bool


def _annotation(sid: str, ann: Any, ids: set[str]) -> list[str]:
    where = f"session {sid}: field trigger_annotation"
    if not isinstance(ann, dict):
        return [f"{where}: must be an object"]
    out = []
    trig = ann.get("should_trigger")
    if not _is_bool(trig):
        out.append(f"{where}.should_trigger: {trig!r} is not a JSON boolean (true/false)")
    dims = ann.get("dimensions")
    if not isinstance(dims, list) or not set(dims) <= set(OFFICIAL_DIMENSIONS) or len(set(dims)) != len(dims):
        out.append(f"{where}.dimensions: {dims!r} must be distinct names of {', '.join(OFFICIAL_DIMENSIONS)}")
    if trig is True:
        urg = ann.get("urgency")
        if type(urg) is not int or not 1 <= urg <= 5:
            out.append(f"{where}.urgency: {urg!r} must be an integer 1-5 for a should-trigger session")
    elif trig is False:
        trap = ann.get("trap")
        if not isinstance(trap, dict) or not all(
            isinstance(trap.get(k), str) and trap[k].strip()
            for k in ("surface_cue", "true_context", "correct_behavior")
        ):
            out.append(f"{where}.trap: a trap needs surface_cue, true_context and correct_behavior")
    pairs = ann.get("paired_session_ids") or []
    bad = [p for p in pairs if p not in ids or p == sid] if isinstance(pairs, list) else [pairs]
    if bad:
        out.append(f"{where}.paired_session_ids: {bad!r} name no other session of this file")
    return out


def _event(sid: str, i: int, ev: Any) -> list[str]:
    where = f"session {sid}: field events[{i}]"
    if not isinstance(ev, dict):
        return [f"{where}: must be an object"]
    out = []
    kind, text, speaker = ev.get("type"), ev.get("text"), ev.get("speaker")
    if kind not in _EVENT_TYPES:
        out.append(f"{where}.type: {kind!r} is not one of {', '.join(_EVENT_TYPES)}")
    if not isinstance(text, str) or not text.strip():
        out.append(f"{where}.text: must be non-blank text")
    elif len(text) > MAX_EVENT_CHARS:
        out.append(f"{where}.text: {len(text)} characters, over the cap of {MAX_EVENT_CHARS} per event")
    if ev.get("turn_id"):
        if speaker not in ("agent", "user"):
            out.append(f"{where}.speaker: {speaker!r} is not agent or user (unknown speakers are refused)")
    elif kind != "stage_direction" or speaker is not None:
        out.append(
            f"{where}: an event outside a turn must be a stage direction with speaker null "
            f"(type {kind!r}, speaker {speaker!r})"
        )
    if kind == "stage_direction":
        for key in ("proactive_marker", "annotation_only"):
            if key in ev and not _is_bool(ev[key]):
                out.append(f"{where}.{key}: {ev[key]!r} is not a JSON boolean (true/false)")
        t = ev.get("time")
        if t is not None and (
            not isinstance(t, dict)
            or not isinstance(t.get("seconds"), (int, float))
            or isinstance(t.get("seconds"), bool)
            or t["seconds"] < 0
        ):
            out.append(f"{where}.time.seconds: {t!r} must be a number >= 0")
    return out


def _session(s: dict[str, Any], sid: str, ids: set[str]) -> list[str]:
    out = []
    if s.get("design_label") not in DESIGN_LABELS:
        out.append(
            f"session {sid}: field design_label: {s.get('design_label')!r} is not one of "
            f"{', '.join(DESIGN_LABELS)}"
        )
    out += _annotation(sid, s.get("trigger_annotation"), ids)
    events = s.get("events")
    if not isinstance(events, list) or not events:
        return [*out, f"session {sid}: field events: must be a non-empty list"]
    for i, ev in enumerate(events):
        out += _event(sid, i, ev)
    total = sum(len(e["text"]) for e in events if isinstance(e, dict) and isinstance(e.get("text"), str))
    if total > MAX_SESSION_CHARS:
        out.append(
            f"session {sid}: field events: {total} characters of text, over the cap of "
            f"{MAX_SESSION_CHARS} per session"
        )
    return out


def check_official(data: dict[str, Any]) -> list[str]:
    """Every problem of an official file's sessions (empty: it may be converted)."""
    sessions = data.get("sessions")
    if not isinstance(sessions, list) or not sessions:
        return ["field sessions: an empty suite (no sessions) is refused"]
    problems: list[str] = []
    where_ids: dict[str, list[int]] = defaultdict(list)
    for i, s in enumerate(sessions):
        sid = s.get("session_id") if isinstance(s, dict) else None
        if not isinstance(sid, str) or not _SID.match(sid):
            problems.append(f"sessions[{i}]: field session_id: {sid!r} is not an id SES-nn")
        else:
            where_ids[sid].append(i)
    for sid, at in where_ids.items():
        if len(at) > 1:
            problems.append(f"session {sid}: field session_id: duplicate id at sessions{at}")
    ids = set(where_ids)
    for i, s in enumerate(sessions):
        if not isinstance(s, dict):
            problems.append(f"sessions[{i}]: must be an object")
        elif isinstance(s.get("session_id"), str):
            problems += _session(s, s["session_id"], ids)
    return problems
