"""Record/replay cassettes for LLM calls.

An entry's key is ``sha256(canonical request)`` (model, base_url, messages with image bytes
replaced by their sha256, sampling parameters, schema; see ``base.canonical_request``) plus
the repeat index and an occurrence counter (the n-th identical request within this
cassette session), so three repeats of one case, or the same prompt on two cycles, are
distinct recordings.

Modes:
* ``record``: always call the inner backend and store the result (overwriting the key);
* ``replay``: answer from the cassette; on a miss call the inner backend and store it, or
  raise :class:`~proact.errors.CassetteMiss` if there is none;
* ``strict``: answer from the cassette only; a miss raises ``CassetteMiss`` (CI, offline).

Stored per entry: raw response text, parsed JSON, usage, latency, attempts, or the failure
(kind, message, attempts, latency) so that a recorded system-failure cycle replays as one; a
call the caller's guard cancelled (``asyncio.wait_for`` timing out) is stored as ``cancelled``
and replays as a ``TimeoutError``, which the Cognitive System counts as the same guard timeout.
Never stored: HTTP headers. Every occurrence of a secret (the inner backend's key and the
values of ``secret_envs``, if at least 8 characters long) in a stored string is replaced
by ``[REDACTED]``, and the written file is scrubbed once more as text.
"""

from __future__ import annotations

import asyncio
import json
import os
import threading
import time
from collections import Counter
from pathlib import Path
from typing import Any

from proact.errors import CassetteMiss, ConfigError, DataError

from .base import (
    LLMBackend,
    LLMCallError,
    LLMRequest,
    LLMResponse,
    OutputInvalid,
    request_key,
    validate_output,
)

MODES = ("record", "replay", "strict")
FORMAT = "proact-cassette/1"
MIN_SECRET_LEN = 8


class Cassette(LLMBackend):
    name = "cassette"

    def __init__(
        self,
        path: str | os.PathLike[str],
        mode: str = "replay",
        inner: LLMBackend | None = None,
        model: str | None = None,
        base_url: str | None = None,
        repeat: int = 0,
        secret_envs: tuple[str, ...] = ("OPENAI_API_KEY",),
        autosave: bool = True,
    ) -> None:
        if mode not in MODES:
            raise ConfigError(f"cassette mode must be one of {MODES}, got {mode!r}")
        if mode == "record" and inner is None:
            raise ConfigError("cassette mode 'record' needs an inner backend to call")
        self.path = Path(path)
        self.mode = mode
        self.inner = inner
        self.model = model or (inner.model if inner else "")
        self.base_url = base_url or (inner.base_url if inner else "")
        self.repeat = repeat
        self.autosave = autosave
        candidates = [os.environ.get(e) for e in secret_envs] + [getattr(inner, "_secret", None)]
        # a very short "key" (a placeholder for a local server) cannot be scrubbed without
        # mangling unrelated text, and protects nothing
        self._secrets = sorted(
            {c for c in candidates if c and len(c) >= MIN_SECRET_LEN}, key=len, reverse=True
        )
        self._seen: Counter[str] = Counter()
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0
        self.entries: dict[str, dict[str, Any]] = self._load()

    def _load(self) -> dict[str, dict[str, Any]]:
        if not self.path.exists():
            if self.mode == "strict":
                raise CassetteMiss(f"{self.path}: cassette file does not exist (strict mode)")
            return {}
        try:
            data = json.loads(self.path.read_text())
        except json.JSONDecodeError as exc:
            raise DataError(self.path, f"cassette is not valid JSON: {exc}") from exc
        if (
            not isinstance(data, dict)
            or data.get("format") != FORMAT
            or not isinstance(data.get("entries"), dict)
        ):
            raise DataError(self.path, f"not a cassette (expected format {FORMAT!r} with an 'entries' map)")
        return data["entries"]

    def _redact(self, text: str) -> str:
        for s in self._secrets:
            text = text.replace(s, "[REDACTED]")
        return text

    def _redact_obj(self, obj: Any) -> Any:
        """Scrub secrets from every string value (keys are ours and left alone)."""
        if isinstance(obj, str):
            return self._redact(obj)
        if isinstance(obj, dict):
            return {k: self._redact_obj(v) for k, v in obj.items()}
        if isinstance(obj, list):
            return [self._redact_obj(v) for v in obj]
        return obj

    def save(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        blob = json.dumps(
            {"format": FORMAT, "model": self.model, "base_url": self.base_url, "entries": self.entries},
            indent=1,
            sort_keys=True,
        )
        tmp = self.path.with_suffix(self.path.suffix + ".tmp")
        tmp.write_text(self._redact(blob))
        tmp.replace(self.path)

    def key_for(self, request: LLMRequest) -> str:
        base = request_key(request, self.model, self.base_url)
        with self._lock:
            n = self._seen[base]
            self._seen[base] += 1
        return f"{base}:r{self.repeat}:n{n}"

    async def complete(self, request: LLMRequest) -> LLMResponse:
        key = self.key_for(request)
        entry = self.entries.get(key) if self.mode != "record" else None
        if entry is not None:
            self.hits += 1
            return self._from_entry(entry, request, key)
        if self.mode == "strict" or self.inner is None:
            self.misses += 1
            raise CassetteMiss(
                f"{self.path}: no recording for {request.purpose or 'request'} {key[:16]}... "
                f"(repeat {self.repeat}); re-record with cassette mode 'record'"
            )
        self.misses += 1
        t0 = time.perf_counter()
        try:
            resp = await self.inner.complete(request)
        except asyncio.CancelledError:
            # the caller's guard (asyncio.wait_for) gave up on the call: recorded, so that the
            # replay fails the cycle the same way instead of missing the entry
            self._store(key, request, {"kind": "cancelled", "latency_s": time.perf_counter() - t0})
            raise
        except LLMCallError as exc:
            self._store(
                key,
                request,
                {
                    "kind": "error",
                    "error_kind": exc.kind,
                    "message": self._redact(str(exc)),
                    "attempts": exc.attempts,
                    "latency_s": exc.latency_s,
                    "errors": [self._redact(e) for e in exc.errors],
                },
            )
            raise
        self._store(
            key,
            request,
            {
                "kind": "ok",
                "raw_text": resp.raw_text,
                "parsed": resp.parsed,
                "prompt_tokens": resp.prompt_tokens,
                "completion_tokens": resp.completion_tokens,
                "latency_s": resp.latency_s,
                "attempts": resp.attempts,
                "model": resp.model,
            },
        )
        return resp

    def _store(self, key: str, request: LLMRequest, entry: dict[str, Any]) -> None:
        entry["purpose"] = request.purpose
        entry["schema_name"] = request.schema_name
        entry["prompt_chars"] = request.text_chars()
        with self._lock:
            self.entries[key] = self._redact_obj(entry)
        if self.autosave:
            self.save()

    def _from_entry(self, entry: dict[str, Any], request: LLMRequest, key: str) -> LLMResponse:
        if entry.get("kind") == "cancelled":
            raise TimeoutError(
                f"recorded: the caller's guard cancelled this call after {entry['latency_s']:.1f} s"
            )
        if entry.get("kind") == "error":
            raise LLMCallError(
                entry["message"],
                entry["error_kind"],
                entry["attempts"],
                entry["latency_s"],
                entry.get("errors"),
            )
        try:
            value = validate_output(request, entry["parsed"])
        except OutputInvalid as exc:
            # the recording no longer fits the schema: replaying it would hide a change
            raise LLMCallError(
                f"cassette entry {key[:16]}...: {exc}", exc.kind, entry["attempts"], entry["latency_s"]
            ) from None
        return LLMResponse(
            parsed=entry["parsed"],
            raw_text=entry["raw_text"],
            prompt_tokens=entry["prompt_tokens"],
            completion_tokens=entry["completion_tokens"],
            latency_s=entry["latency_s"],
            attempts=entry["attempts"],
            model=entry.get("model", self.model),
            from_cassette=True,
            value=value,
        )

    async def aclose(self) -> None:
        if self.inner is not None:
            await self.inner.aclose()
