"""Re-annotation of gesture clips with a vision LLM (paper Appendix B), resumable and audited.

Each :class:`~proact.data.annotate.AnnotationItem` (skeleton frames and catalogue metadata)
is sent to a vision model through any :class:`~proact.cognitive.llm.base.LLMBackend` (the
OpenAI-compatible one in practice). Every answer passes
:func:`~proact.data.annotate.check_captions` or is retried with the validation error fed
back; a clip that still fails is recorded as failed and retried on the next run. Accepted
captions are appended to a JSONL cache as they arrive, so an interrupted run resumes
without paying for finished clips; token usage is summed per run.

It lives here, above the cognitive layer, because it drives an LLM backend; the data side
(items, caption rules, cache, frames) is :mod:`proact.data.annotate`.
"""

from __future__ import annotations

import asyncio
import json
import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from proact.cognitive.llm.base import LLMRequest, image_part, text_part
from proact.data.annotate import CAPTION_SCHEMA, SYSTEM_PROMPT, AnnotationItem, check_captions, read_cache
from proact.errors import LLMError

log = logging.getLogger(__name__)


def build_messages(item: AnnotationItem, feedback: str | None = None) -> list[dict[str, Any]]:
    meta = "\n".join(f"{k}: {v}" for k, v in item.metadata.items() if v)
    parts = [text_part(f"Catalogue entry:\n{meta}\n\n{len(item.frames)} frames follow in time order.")]
    parts += [image_part(f) for f in item.frames]
    if feedback:
        parts.append(
            text_part(f"Your previous answer was rejected: {feedback}. Answer again following every rule.")
        )
    return [{"role": "system", "content": SYSTEM_PROMPT}, {"role": "user", "content": parts}]


@dataclass
class AnnotationReport:
    done: int = 0
    skipped_cached: int = 0
    failed: list[str] = field(default_factory=list)
    rejected_answers: int = 0
    prompt_tokens: int = 0
    completion_tokens: int = 0

    def to_dict(self) -> dict[str, Any]:
        return {
            "done": self.done,
            "skipped_cached": self.skipped_cached,
            "failed": self.failed,
            "rejected_answers": self.rejected_answers,
            "prompt_tokens": self.prompt_tokens,
            "completion_tokens": self.completion_tokens,
        }


async def annotate(
    items: Sequence[AnnotationItem],
    backend: Any,
    cache_path: str | Path,
    max_attempts: int = 3,
    concurrency: int = 4,
    progress: Callable[[int], None] | None = None,
) -> AnnotationReport:
    """Caption every item not already in the cache; append accepted records as they come."""
    cache = Path(cache_path)
    cache.parent.mkdir(parents=True, exist_ok=True)
    done = read_cache(cache)
    report = AnnotationReport(skipped_cached=sum(1 for it in items if it.clip_id in done))
    todo = [it for it in items if it.clip_id not in done]
    sem = asyncio.Semaphore(concurrency)
    lock = asyncio.Lock()

    async def one(item: AnnotationItem) -> None:
        feedback = None
        async with sem:
            for attempt in range(1, max_attempts + 1):
                req = LLMRequest(
                    messages=build_messages(item, feedback),
                    schema=CAPTION_SCHEMA,
                    schema_name="gesture_captions",
                    temperature=0.2,
                    max_tokens=300,
                    purpose="annotate",
                )
                try:
                    resp = await backend.complete(req)
                except LLMError as exc:
                    log.warning("%s: LLM call failed (%s)", item.clip_id, exc)
                    break
                report.prompt_tokens += resp.prompt_tokens
                report.completion_tokens += resp.completion_tokens
                try:
                    caps = check_captions(resp.parsed, item.lateral)
                except ValueError as exc:
                    report.rejected_answers += 1
                    feedback = str(exc)
                    continue
                rec = {
                    "clip_id": item.clip_id,
                    "captions": caps,
                    "attempts": attempt,
                    "prompt_tokens": resp.prompt_tokens,
                    "completion_tokens": resp.completion_tokens,
                    "model": getattr(backend, "model", ""),
                }
                async with lock:
                    with cache.open("a") as fh:
                        fh.write(json.dumps(rec) + "\n")
                report.done += 1
                if progress:
                    progress(1)
                return
        report.failed.append(item.clip_id)
        if progress:
            progress(1)

    await asyncio.gather(*(one(it) for it in todo))
    return report
