"""Local transformers backend: any causal LM directory (or hub id when online).

The model is loaded lazily on the first call (so building the system stays cheap), and
generation runs in a worker thread (``asyncio.to_thread``) so the event loop keeps serving
the other component while this one generates; one lock serialises generations because a
single model instance is not re-entrant. Images cannot be fed to a text-only model: an
image part becomes "[image omitted]" (the frame's caption, when there is one, is already in
the text). The JSON schema is appended to the system prompt; the reply is parsed with the
same extraction (plain / fenced / outermost braces) and validated in code. A retry samples
at ``retry_temperature`` because a greedy retry would repeat the same output.
"""

from __future__ import annotations

import asyncio
import json
import threading
import time
from typing import Any

from proact._lazy import require
from proact.errors import ConfigError

from .base import (
    LLMBackend,
    LLMCallError,
    LLMRequest,
    LLMResponse,
    OutputInvalid,
    extract_json,
    validate_output,
)


class LocalBackend(LLMBackend):
    name = "local"

    def __init__(
        self,
        model: str,
        device: str = "cpu",
        max_retries: int = 1,
        retry_temperature: float = 0.7,
        dtype: str = "float32",
        max_new_tokens: int | None = None,
    ) -> None:
        if not model:
            raise ConfigError("llm.model must name a causal LM directory for the local backend")
        self.model = model
        self.base_url = "local"
        self.device = device
        self.max_retries = max_retries
        self.retry_temperature = retry_temperature
        self.dtype = dtype
        self.max_new_tokens = max_new_tokens
        self._lm: Any = None
        self._tok: Any = None
        self._load_lock = threading.Lock()
        self._gen_lock = threading.Lock()

    def _load(self) -> None:
        with self._load_lock:
            if self._lm is not None:
                return
            torch = require("torch", "the local LLM backend")
            tf = require("transformers", "the local LLM backend")
            self._tok = tf.AutoTokenizer.from_pretrained(self.model)
            self._lm = tf.AutoModelForCausalLM.from_pretrained(self.model, dtype=getattr(torch, self.dtype))
            self._lm.to(self.device).eval()

    @staticmethod
    def _flatten(content: Any) -> str:
        if isinstance(content, str):
            return content
        out = []
        for part in content:
            out.append(part.get("text", "") if part.get("type") == "text" else "[image omitted]")
        return "\n".join(out)

    def _prompt(self, request: LLMRequest) -> str:
        msgs = [{"role": m["role"], "content": self._flatten(m["content"])} for m in request.messages]
        if request.schema is not None and msgs and msgs[0]["role"] == "system":
            msgs[0]["content"] += "\n\nReply with one JSON object matching this schema:\n" + json.dumps(
                request.schema
            )
        if getattr(self._tok, "chat_template", None):
            return self._tok.apply_chat_template(msgs, tokenize=False, add_generation_prompt=True)
        return "\n\n".join(f"{m['role'].upper()}:\n{m['content']}" for m in msgs) + "\n\nASSISTANT:\n"

    def _generate(self, prompt: str, request: LLMRequest, temperature: float) -> tuple[str, int, int]:
        torch = require("torch")
        enc = self._tok(prompt, return_tensors="pt").to(self.device)
        kwargs: dict[str, Any] = {"max_new_tokens": self.max_new_tokens or request.max_tokens}
        if temperature > 0:
            kwargs.update(do_sample=True, temperature=temperature)
            if request.seed is not None:
                torch.manual_seed(request.seed)
        else:
            kwargs.update(do_sample=False)
        pad = self._tok.pad_token_id if self._tok.pad_token_id is not None else self._tok.eos_token_id
        with self._gen_lock, torch.no_grad():
            out = self._lm.generate(**enc, pad_token_id=pad, **kwargs)
        new = out[0, enc["input_ids"].shape[1] :]
        return (
            self._tok.decode(new, skip_special_tokens=True),
            int(enc["input_ids"].shape[1]),
            int(new.shape[0]),
        )

    async def complete(self, request: LLMRequest) -> LLMResponse:
        tenacity = require("tenacity", "the local LLM backend")
        t0 = time.perf_counter()
        await asyncio.to_thread(self._load)
        prompt = self._prompt(request)
        errors: list[str] = []
        total = self.max_retries + 1
        try:
            # a malformed or invalid output is tried again at once (no backoff: nothing to wait for)
            async for attempt in tenacity.AsyncRetrying(
                stop=tenacity.stop_after_attempt(total),
                reraise=True,
                retry=tenacity.retry_if_exception_type(OutputInvalid),
            ):
                with attempt:
                    n = attempt.retry_state.attempt_number
                    return await self._attempt(prompt, request, n, errors, t0)
        except OutputInvalid as last:
            raise LLMCallError(
                f"{request.purpose or 'llm'} local call failed after {total} attempts: {errors[-1]}",
                last.kind,
                total,
                time.perf_counter() - t0,
                errors,
            ) from None
        raise AssertionError("unreachable: tenacity either returned an attempt's result or raised")

    async def _attempt(
        self, prompt: str, request: LLMRequest, n: int, errors: list[str], t0: float
    ) -> LLMResponse:
        temp = request.temperature if n == 1 else max(request.temperature, self.retry_temperature)
        text, p_tok, c_tok = await asyncio.to_thread(self._generate, prompt, request, temp)
        try:
            parsed = extract_json(text)
            value = validate_output(request, parsed)
        except OutputInvalid as exc:
            errors.append(str(exc))
            raise
        return LLMResponse(parsed, text, p_tok, c_tok, time.perf_counter() - t0, n, self.model, value=value)
