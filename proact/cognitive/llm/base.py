"""The one async LLM interface every backend implements.

``await backend.complete(LLMRequest(...)) -> LLMResponse``. A request is an OpenAI-style
message list (images as ``data:image/jpeg;base64,...`` URLs inside ``image_url`` parts),
an optional JSON schema for structured output plus the pydantic validator applied to the
parsed JSON, and sampling parameters. A backend either returns a response whose ``parsed``
passed validation, or raises :class:`LLMCallError` (an ``LLMError``) after its retries;
the error carries the attempts and the time spent so the caller can count a failed cycle.
"""

from __future__ import annotations

import base64
import hashlib
import json
import re
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from proact.errors import LLMError


class LLMCallError(LLMError):
    """A call that failed for good (after retries); ``kind`` names the last failure mode."""

    def __init__(
        self, message: str, kind: str, attempts: int, latency_s: float, errors: list[str] | None = None
    ):
        super().__init__(message)
        self.kind = kind
        self.attempts = attempts
        self.latency_s = latency_s
        self.errors = errors or []


class ContextOverflow(LLMCallError):
    """The prompt plus the completion budget does not fit the model's context window.

    Never retried and never truncated: the same prompt would overflow again, and a cut prompt
    would silently change what the model was asked. ``prompt_tokens`` and ``n_ctx`` are the
    server's own counts (``None`` where its message gave none).
    """

    def __init__(
        self,
        purpose: str,
        prompt_tokens: int | None,
        completion_tokens: int,
        n_ctx: int | None,
        attempts: int,
        latency_s: float,
        detail: str = "",
    ) -> None:
        self.purpose, self.prompt_tokens, self.n_ctx = purpose, prompt_tokens, n_ctx
        self.completion_tokens = completion_tokens
        got = "?" if prompt_tokens is None else str(prompt_tokens)
        ctx = "?" if n_ctx is None else str(n_ctx)
        msg = (
            f"{purpose or 'llm'} prompt does not fit the model's context: {got} prompt tokens + "
            f"{completion_tokens} completion tokens > {ctx}"
        )
        super().__init__(msg, "context_overflow", attempts, latency_s, [detail] if detail else [])


class OutputInvalid(Exception):
    """Raised inside a backend when a model's output fails parsing or validation (retryable)."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


@dataclass
class LLMRequest:
    """One chat-completion request.

    ``validate`` turns the parsed JSON into the checked object (e.g. a pydantic model) or
    raises; it is not part of the request's identity (``schema`` is).
    """

    messages: list[dict[str, Any]]
    schema: dict[str, Any] | None = None
    schema_name: str = "output"
    temperature: float = 0.0
    max_tokens: int = 800
    top_p: float | None = None
    seed: int | None = None
    purpose: str = ""  # "encoder", "planner", ... for logs only
    validate: Callable[[Any], Any] | None = field(default=None, repr=False, compare=False)

    def sampling(self) -> dict[str, Any]:
        return {
            "temperature": self.temperature,
            "max_tokens": self.max_tokens,
            "top_p": self.top_p,
            "seed": self.seed,
        }

    def text_chars(self) -> int:
        """Characters of text in the messages (a tokenizer-free prompt-size proxy)."""
        total = 0
        for msg in self.messages:
            content = msg.get("content")
            if isinstance(content, str):
                total += len(content)
            elif isinstance(content, list):
                total += sum(len(p.get("text", "")) for p in content if p.get("type") == "text")
        return total


@dataclass
class LLMResponse:
    parsed: Any
    raw_text: str
    prompt_tokens: int
    completion_tokens: int
    latency_s: float
    attempts: int = 1
    model: str = ""
    from_cassette: bool = False
    value: Any = None  # the validated object (request.validate(parsed)), or parsed if none


class LLMBackend(ABC):
    """Async backend. ``name`` and ``model`` identify it in logs and cassette keys."""

    name: str = "base"
    model: str = ""
    base_url: str = ""

    @abstractmethod
    async def complete(self, request: LLMRequest) -> LLMResponse: ...

    async def aclose(self) -> None:  # noqa: B027 - optional hook
        """Release network resources (call inside the loop that used the backend)."""


# ----------------------------------------------------------------------------- helpers


def image_part(jpeg: bytes) -> dict[str, Any]:
    """An OpenAI ``image_url`` content part carrying a JPEG as a data URL."""
    return {
        "type": "image_url",
        "image_url": {"url": "data:image/jpeg;base64," + base64.b64encode(jpeg).decode()},
    }


def text_part(text: str) -> dict[str, Any]:
    return {"type": "text", "text": text}


_DATA_URL = re.compile(r"^data:(?P<mime>[\w/+.-]+);base64,(?P<data>.*)$", re.S)


def _hash_images(node: Any) -> Any:
    if isinstance(node, dict):
        if node.get("type") == "image_url":
            url = (node.get("image_url") or {}).get("url", "")
            m = _DATA_URL.match(url)
            digest = hashlib.sha256(base64.b64decode(m["data"]) if m else url.encode()).hexdigest()
            return {"type": "image_url", "image_sha256": digest}
        return {k: _hash_images(v) for k, v in node.items()}
    if isinstance(node, list):
        return [_hash_images(v) for v in node]
    return node


def canonical_request(request: LLMRequest, model: str, base_url: str) -> dict[str, Any]:
    """The identity of a request: model, endpoint, messages (images by hash), sampling, schema."""
    return {
        "model": model,
        "base_url": base_url,
        "messages": _hash_images(request.messages),
        "sampling": request.sampling(),
        "schema_name": request.schema_name,
        "schema": request.schema,
    }


def request_key(request: LLMRequest, model: str, base_url: str) -> str:
    blob = json.dumps(canonical_request(request, model, base_url), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()


_FENCE = re.compile(r"```(?:json)?\s*(.*?)```", re.S)


def extract_json(text: str) -> Any:
    """Parse JSON from a model's text: plain, inside a ``` fence, or the outermost {...}."""
    if text is None or not text.strip():
        raise OutputInvalid("empty", "the model returned empty content")
    candidates = [text.strip()]
    candidates += [m.strip() for m in _FENCE.findall(text)]
    start, end = text.find("{"), text.rfind("}")
    if 0 <= start < end:
        candidates.append(text[start : end + 1])
    for cand in candidates:
        try:
            return json.loads(cand)
        except json.JSONDecodeError:
            continue
    raise OutputInvalid("malformed_json", f"no JSON object in the model output ({len(text)} chars)")


def validate_output(request: LLMRequest, parsed: Any) -> Any:
    """Apply the request's validator; a failure becomes a retryable OutputInvalid."""
    if request.validate is None:
        return parsed
    try:
        return request.validate(parsed)
    except Exception as exc:  # pydantic.ValidationError or a validator's ValueError
        first = str(exc).splitlines()
        raise OutputInvalid("schema_invalid", f"output failed validation: {' | '.join(first[:4])}") from exc
