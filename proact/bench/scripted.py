"""A scripted stand-in "model" for the loopback OpenAI-compatible server. NOT a language model.

``scripted_responder(body)`` answers a chat-completions request body with a schema-valid
object whose motivation scores are a deterministic function of the request text (a hash),
so some cycles clear the threshold and act and most do not. It lets the LLM conditions'
whole path run without a model (openai SDK -> HTTP -> JSON schema -> re-validation ->
policy -> cassette -> replay -> logs -> scoring) for tests and for timing the cassette
replay; the resulting precision/recall say nothing about any model and must never be
reported as a result.

Use with ``proact.cognitive.llm.loopback.LLMTestServer(responder=scripted_responder)``.
"""

from __future__ import annotations

import hashlib
from typing import Any

from proact.cognitive.llm.loopback import schema_instance
from proact.cognitive.trigger import TRIGGER_THRESHOLD

# score drawn from a digit of the hash: mostly low, sometimes 4 or 5
_LEVELS = (1, 1, 1, 2, 2, 3, 3, 4, 5, 1)


def _text(body: dict[str, Any]) -> str:
    parts = []
    for msg in body.get("messages", []):
        content = msg.get("content")
        if isinstance(content, str):
            parts.append(content)
        elif isinstance(content, list):
            parts += [p.get("text", "") for p in content if p.get("type") == "text"]
    return "\n".join(parts)


def scripted_responder(body: dict[str, Any]) -> dict[str, Any]:
    fmt = (body.get("response_format") or {}).get("json_schema") or {}
    name, schema = fmt.get("name", ""), fmt.get("schema")
    text = _text(body)
    digest = hashlib.sha256(text.encode()).hexdigest()
    out = schema_instance(schema)
    if name == "memory_bank":
        # a memory that changes with the inputs, so the encoder's output is not constant
        for i, key in enumerate(sorted(out)):
            out[key] = f"Scripted note {digest[2 * i : 2 * i + 6]} after {len(text)} characters."
        return out
    if "scores" in out:
        dims = sorted(out["scores"])
        scores = {d: _LEVELS[int(digest[i], 16) % len(_LEVELS)] for i, d in enumerate(dims)}
        out["scores"] = scores
        out["triggered"] = [d for d in dims if scores[d] >= TRIGGER_THRESHOLD]
        top = max(scores.values())
    else:
        top = 5 if int(digest[0], 16) < 4 else 1
    out["reasoning"] = f"Scripted response {digest[:8]}."
    if top >= TRIGGER_THRESHOLD:
        out["motion_intent"] = f"Nod head slowly to acknowledge ({digest[8:12]})"
    if top == 5:
        out["dialogue_prefill"] = "I noticed that. Can I help with anything?"
    return out


def scripted_rule_breaker(body: dict[str, Any]) -> dict[str, Any]:
    """:func:`scripted_responder`, but a "model" that breaks the official policy on purpose.

    Deterministically (another digit of the same hash): it interrupts below score 5 and
    gestures below the trigger threshold, so that ``export-official plan=raw`` shows both
    violation lists (``interruption_requires_score_5``, ``action_below_trigger_threshold``)
    and ``plan=enforced`` shows what the code-enforced policy corrected. NOT a model either.
    """
    out = scripted_responder(body)
    if "should_interrupt" not in out:
        return out
    digest = hashlib.sha256(_text(body).encode()).hexdigest()
    top = max(out["scores"].values()) if isinstance(out.get("scores"), dict) else None
    if int(digest[20], 16) < 6:  # ~3 in 8 cycles
        out["should_interrupt"] = True
        if top is not None and top < TRIGGER_THRESHOLD:
            out["motion_intent"] = f"Wave both hands to get attention ({digest[21:25]})"
    return out


def scripted_judge(body: dict[str, Any]) -> dict[str, Any] | str:
    """A stand-in *judge* for ``rescore judge=llm-judge`` tests. NOT a model either.

    Answers a ``dialogue_rating`` request with rating 5 when the robot's line shares at least
    three words of four or more letters with the reference, else 1; other requests get
    :func:`scripted_responder`. It exercises the judge's path (rubric prompt -> HTTP ->
    schema -> cassette -> verdict), never a judgement worth reporting.
    """
    import json
    import re

    fmt = (body.get("response_format") or {}).get("json_schema") or {}
    if fmt.get("name") != "dialogue_rating":
        return scripted_responder(body)
    pair = json.loads(body["messages"][-1]["content"])

    def words(t: str) -> set[str]:
        return {w for w in re.findall(r"[a-z]+", t.lower()) if len(w) >= 4}

    shared = words(pair["reference"]) & words(pair["robot_said"])
    return {"rating": 5 if len(shared) >= 3 else 1, "reason": f"{len(shared)} content words shared"}
