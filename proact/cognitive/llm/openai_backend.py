"""OpenAI-compatible chat-completions backend (OpenAI, vLLM, Ollama, llama.cpp, ...).

* The API key is read from an environment variable only (``api_key_env``); it is never
  accepted from a config file, never logged, and scrubbed from every error message.
* Structured output via ``response_format={"type": "json_schema", ...}``, or
  ``json_object_schema`` (``{"type": "json_object", "schema": ...}``, llama.cpp's Python server,
  which compiles the schema to a grammar), or ``json_object``/none for servers without it; the
  JSON is always re-validated in code because servers differ in enforcing ``minimum``/``maximum``.
* ``content=text`` sends each message's text parts as one string, for text-only chat templates.
* A 400 saying the prompt exceeds the context window is :class:`~.base.ContextOverflow`
  (the server's token counts), never retried.
* Requests go through the SDK's typed ``chat.completions.create``. Retries are done here with
  tenacity, not by the SDK (``max_retries=0``), so that every failure mode -
  timeout, connection error, 408/409/429/5xx, empty content, malformed JSON, invalid
  output - is retried the same way, counted, and bounded: exponential backoff
  ``backoff_s * 2**i`` capped at ``backoff_max_s``, or the server's Retry-After if it gives one
  (also capped). No jitter, so replays of a recorded run are timed identically.
* Build the backend before the event loop runs: constructing the client costs ~0.5 s and
  must not stall a running cycle.
"""

from __future__ import annotations

import asyncio
import email.utils
import logging
import os
import re
import time
from typing import Any

from proact._lazy import require
from proact.errors import ConfigError

from .base import (
    ContextOverflow,
    LLMBackend,
    LLMCallError,
    LLMRequest,
    LLMResponse,
    OutputInvalid,
    extract_json,
    validate_output,
)

log = logging.getLogger(__name__)

RETRY_STATUS = {408, 409, 429}
# json_schema: OpenAI's structured outputs; json_object_schema: the schema inside a json_object
# format, the convention of llama.cpp's Python server (which ignores a json_schema format)
FORMATS = ("json_schema", "json_object_schema", "json_object", "none")
# OpenAI's and llama.cpp's wording of a prompt that does not fit: "maximum context length is
# 4096 tokens. However, you requested 5000 tokens (4400 in the messages, 600 in the completion)"
_CTX_LIMIT = re.compile(r"context (?:length|window) (?:is|of) (\d+)", re.I)
_CTX_PROMPT = re.compile(
    r"\((\d+) in (?:the messages|your prompt)|requested tokens \((\d+)\)|resulted in (\d+) tokens", re.I
)


def context_overflow(
    message: str, code: str | None, purpose: str, max_tokens: int, attempts: int, latency_s: float
) -> ContextOverflow | None:
    """A :class:`ContextOverflow` when a 400's message says the prompt exceeded the context."""
    limit = _CTX_LIMIT.search(message)
    if code != "context_length_exceeded" and limit is None:
        return None
    prompt = _CTX_PROMPT.search(message)
    used = next((int(g) for g in prompt.groups() if g), None) if prompt else None
    return ContextOverflow(
        purpose, used, max_tokens, int(limit.group(1)) if limit else None, attempts, latency_s, message
    )


class _Retry(Exception):
    """A failed attempt worth another try: its kind and the server's Retry-After, if any."""

    def __init__(self, kind: str, retry_after: float | None = None) -> None:
        super().__init__(kind)
        self.kind, self.retry_after = kind, retry_after


def parse_retry_after(value: str | None) -> float | None:
    """Seconds from a Retry-After header (delta-seconds or an HTTP date), or None."""
    if not value:
        return None
    try:
        return max(0.0, float(value))
    except ValueError:
        pass
    try:
        when = email.utils.parsedate_to_datetime(value)
    except (TypeError, ValueError):
        return None
    return max(0.0, when.timestamp() - time.time())


class OpenAIBackend(LLMBackend):
    name = "openai"

    def __init__(
        self,
        model: str,
        base_url: str | None = None,
        api_key_env: str = "OPENAI_API_KEY",
        timeout_s: float = 30.0,
        max_retries: int = 3,
        backoff_s: float = 0.5,
        backoff_max_s: float = 8.0,
        response_format: str = "json_schema",
        content: str = "parts",
    ) -> None:
        if response_format not in FORMATS:
            raise ConfigError(
                f"llm.response_format must be one of {', '.join(FORMATS)}, got {response_format!r}"
            )
        if content not in ("parts", "text"):
            raise ConfigError(f"llm.content must be parts or text, got {content!r}")
        if max_retries < 0 or timeout_s <= 0:
            raise ConfigError("llm.max_retries must be >= 0 and llm.timeout_s > 0")
        openai = require("openai", "the OpenAI-compatible LLM backend")
        key = os.environ.get(api_key_env)
        if not key:
            if base_url is None:
                raise ConfigError(
                    f"no API key: set the environment variable {api_key_env} (keys are read from the "
                    "environment only), or point llm.base_url at a local OpenAI-compatible server"
                )
            key = "no-key"  # local servers (vLLM, Ollama, llama.cpp) accept any key
            log.info("no %s set; using a placeholder key for %s", api_key_env, base_url)
        # scrubbing a placeholder of a few characters would mangle messages and hide nothing
        self._secret = key if key != "no-key" and len(key) >= 8 else None
        self.model = model
        self.base_url = base_url or "https://api.openai.com/v1"
        self.timeout_s = timeout_s
        self.max_retries = max_retries
        self.backoff_s = backoff_s
        self.backoff_max_s = backoff_max_s
        self.response_format = response_format
        self.content = content
        self._openai = openai
        self._client_args = dict(api_key=key, base_url=base_url, timeout=timeout_s, max_retries=0)
        self._client = openai.AsyncOpenAI(**self._client_args)
        self._loop: asyncio.AbstractEventLoop | None = None
        self._retired: list[Any] = []

    def _client_for_loop(self) -> Any:
        # an async HTTP client's pooled connections belong to the loop that opened them; a
        # driver that runs one asyncio.run per case would otherwise hit "Event loop is closed"
        loop = asyncio.get_running_loop()
        if self._loop is not None and self._loop is not loop:
            # keep the old client referenced: finalising it would touch its closed loop
            self._retired.append(self._client)
            self._client = self._openai.AsyncOpenAI(**self._client_args)
        self._loop = loop
        return self._client

    def _scrub(self, text: str) -> str:
        return text.replace(self._secret, "[REDACTED]") if self._secret else text

    def _format(self, request: LLMRequest) -> dict[str, Any] | None:
        if request.schema is None or self.response_format == "none":
            return None
        if self.response_format == "json_object":
            return {"type": "json_object"}
        if self.response_format == "json_object_schema":
            return {"type": "json_object", "schema": request.schema}
        return {
            "type": "json_schema",
            "json_schema": {"name": request.schema_name, "schema": request.schema, "strict": True},
        }

    def _messages(self, request: LLMRequest) -> list[dict[str, Any]]:
        """The messages as sent: content-part lists joined into one string for ``content=text``.

        Text-only chat templates (llama.cpp's jinja rendering of SmolLM2's, for one) concatenate
        ``content`` as a string and fail on a parts list; an image cannot be joined, so it is a
        ConfigError rather than a silently dropped frame.
        """
        if self.content == "parts":
            return request.messages
        out = []
        for msg in request.messages:
            parts = msg.get("content")
            if isinstance(parts, list):
                if any(p.get("type") != "text" for p in parts):
                    raise ConfigError(
                        f"{request.purpose or 'llm'} request carries images but llm.content=text "
                        "(a text-only model): use a vision model with llm.content=parts"
                    )
                msg = {**msg, "content": "\n\n".join(p.get("text", "") for p in parts)}
            out.append(msg)
        return out

    @staticmethod
    def _content(completion: Any) -> tuple[str | None, Any]:
        """The first choice's text and the usage of a typed ``ChatCompletion``."""
        try:
            text = completion.choices[0].message.content if completion.choices else None
        except (AttributeError, IndexError, TypeError) as exc:
            # the SDK builds a response without validating it: a body that is no chat
            # completion arrives as an object without these attributes
            raise OutputInvalid("malformed_response", f"response is not a chat completion: {exc}") from exc
        return text, getattr(completion, "usage", None)

    def _wait(self, state: Any) -> float:
        """Seconds before the next attempt: the server's Retry-After if it gave one, else
        ``backoff_s * 2**i``; both capped at ``backoff_max_s``."""
        exc = state.outcome.exception() if state.outcome else None
        retry_after = getattr(exc, "retry_after", None)
        if retry_after is not None:
            return min(retry_after, self.backoff_max_s)
        return min(self.backoff_s * (2 ** (state.attempt_number - 1)), self.backoff_max_s)

    def _retrying(self, purpose: str) -> Any:
        tenacity = require("tenacity", "the OpenAI-compatible LLM backend")
        total = self.max_retries + 1

        def before_sleep(state: Any) -> None:
            log.warning(
                "%s call attempt %d/%d failed (%s); retrying in %.2f s",
                purpose,
                state.attempt_number,
                total,
                state.outcome.exception().kind,
                state.next_action.sleep,
            )

        return tenacity.AsyncRetrying(
            stop=tenacity.stop_after_attempt(total),
            wait=self._wait,
            retry=tenacity.retry_if_exception_type(_Retry),
            before_sleep=before_sleep,
            reraise=True,
        )

    def _kwargs(self, request: LLMRequest) -> dict[str, Any]:
        kwargs: dict[str, Any] = {
            "model": self.model,
            "messages": self._messages(request),
            "temperature": request.temperature,
            "max_tokens": request.max_tokens,
        }
        if request.top_p is not None:
            kwargs["top_p"] = request.top_p
        if request.seed is not None:
            kwargs["seed"] = request.seed
        fmt = self._format(request)
        if fmt is not None:
            kwargs["response_format"] = fmt
        return kwargs

    async def _attempt(
        self,
        client: Any,
        kwargs: dict[str, Any],
        request: LLMRequest,
        attempt: int,
        errors: list[str],
        t0: float,
    ) -> LLMResponse:
        """One call. A retryable failure is :class:`_Retry` (its message kept in ``errors``)."""
        oa = self._openai
        try:
            completion = await client.chat.completions.create(**kwargs)
            text, usage = self._content(completion)
            parsed = extract_json(text or "")
            value = validate_output(request, parsed)
        except OutputInvalid as exc:
            raise self._retry(errors, exc.kind, str(exc)) from None
        except oa.APITimeoutError:
            raise self._retry(errors, "timeout", f"no answer within {self.timeout_s:g} s") from None
        except oa.APIConnectionError as exc:
            raise self._retry(errors, "connection", f"connection error: {exc}") from None
        except oa.APIStatusError as exc:
            raise self._status_failure(exc, request, attempt, errors, t0) from None
        return LLMResponse(
            parsed=parsed,
            raw_text=text or "",
            prompt_tokens=int(getattr(usage, "prompt_tokens", 0) or 0),
            completion_tokens=int(getattr(usage, "completion_tokens", 0) or 0),
            latency_s=time.perf_counter() - t0,
            attempts=attempt,
            model=self.model,
            value=value,
        )

    def _retry(self, errors: list[str], kind: str, msg: str, retry_after: float | None = None) -> _Retry:
        errors.append(self._scrub(msg))
        return _Retry(kind, retry_after)

    def _status_failure(
        self, exc: Any, request: LLMRequest, attempt: int, errors: list[str], t0: float
    ) -> Exception:
        """An HTTP error status as the exception to raise: overflow, rejected for good, or retryable."""
        status = exc.status_code
        msg = f"HTTP {status}: {exc.message}"
        if status == 400:
            over = context_overflow(
                str(exc.message),
                getattr(exc, "code", None),
                request.purpose,
                request.max_tokens,
                attempt,
                time.perf_counter() - t0,
            )
            if over is not None:
                return over
        if not (status in RETRY_STATUS or status >= 500):
            errors.append(self._scrub(msg))
            return LLMCallError(
                self._scrub(f"{request.purpose or 'llm'} call rejected ({msg}); not retried"),
                f"http_{status}",
                attempt,
                time.perf_counter() - t0,
                errors,
            )
        return self._retry(
            errors, f"http_{status}", msg, parse_retry_after(exc.response.headers.get("retry-after"))
        )

    async def complete(self, request: LLMRequest) -> LLMResponse:
        errors: list[str] = []
        t0 = time.perf_counter()
        client = self._client_for_loop()
        kwargs = self._kwargs(request)
        purpose = request.purpose or "llm"
        try:
            async for attempt in self._retrying(purpose):
                with attempt:
                    return await self._attempt(
                        client, kwargs, request, attempt.retry_state.attempt_number, errors, t0
                    )
        except _Retry as last:
            total = self.max_retries + 1
            raise LLMCallError(
                self._scrub(f"{purpose} call failed after {total} attempts: {errors[-1]}"),
                last.kind,
                total,
                time.perf_counter() - t0,
                errors,
            ) from None
        raise AssertionError("unreachable: tenacity either returned an attempt's result or raised")

    async def aclose(self) -> None:
        if self._loop is None or self._loop is asyncio.get_running_loop():
            await self._client.close()
