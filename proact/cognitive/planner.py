"""Behavior Planner: P_k = Planner(T_{k-1:k}, V_k^(1), B_{k-1}, P_{k-1}).

Variants (same output schema unless noted):
* ``full``: memory + transcript since the last cycle + the latest frame, with motivation
  assessment (``planner.md``).
* ``no_motivation``: the same inputs, no scoring step; output schema without scores
  (``planner_no_motivation.md``).
* ``no_encoder``: the full uncompressed transcript and caption history instead of memory.
* ``direct``: one call replacing encoder and planner, full history, with the rubric (``direct.md``).
* ``direct_unstructured``: the paper's Direct-LLM baseline: one call, full history, no rubric
  and no channel rules, output schema without scores (``direct_unstructured.md``).
"""

from __future__ import annotations

import json
from functools import partial

from .llm.base import LLMBackend, LLMRequest, text_part
from .memory import MemoryBank
from .observations import Frame, TranscriptTurn
from .plan import BehaviorPlan, parse_plan, plan_schema
from .policy import ActionHistory
from .prompting import frame_parts, memory_block, plan_block, render_template, transcript_block

VARIANTS = {
    "full": ("planner.md", True),
    "no_motivation": ("planner_no_motivation.md", False),
    "no_encoder": ("planner.md", True),
    "direct": ("direct.md", True),
    "direct_unstructured": ("direct_unstructured.md", False),
}
_UNCOMPRESSED = ("no_encoder", "direct", "direct_unstructured")


class BehaviorPlanner:
    def __init__(
        self,
        backend: LLMBackend,
        scenario_prompt: str = "",
        variant: str = "full",
        temperature: float = 0.0,
        max_tokens: int = 600,
        seed: int | None = None,
        history_limit: int | None = 8,
    ):
        if variant not in VARIANTS:
            raise ValueError(f"unknown planner variant {variant!r}; known: {sorted(VARIANTS)}")
        template, self.with_scores = VARIANTS[variant]
        self.variant = variant
        self.backend = backend
        self.system_prompt = render_template(template, scenario_prompt)
        self.temperature, self.max_tokens, self.seed = temperature, max_tokens, seed
        # the uncompressed conditions see the whole history; the full system a bounded tail
        self.history_limit = None if variant in _UNCOMPRESSED else history_limit

    def build_request(
        self,
        turns: list[TranscriptTurn],
        frame: Frame | None,
        memory: MemoryBank | None,
        prev_plan: BehaviorPlan | None,
        history: ActionHistory,
        now: float,
        caption_history: list[Frame] | None = None,
    ) -> LLMRequest:
        uncompressed = self.variant in _UNCOMPRESSED
        content = [text_part(f"Current time: t={now:.1f}s")]
        if uncompressed:
            captions = "\n".join(f"t={f.t:.1f}s: {f.caption}" for f in (caption_history or []) if f.caption)
            content.append(text_part(f"## Scene captions so far\n{captions or '(none)'}"))
            content.append(text_part(f"## Dialogue (whole session)\n{transcript_block(turns)}"))
        else:
            content.append(text_part(f"## Memory bank\n{memory_block(memory or MemoryBank())}"))
            content.append(text_part(f"## Dialogue (since the previous cycle)\n{transcript_block(turns)}"))
        content.append(text_part(f"## Previous decision\n{plan_block(prev_plan)}"))
        content.append(
            text_part(f"## Action history\n{json.dumps(history.to_prompt(self.history_limit), indent=1)}")
        )
        content += frame_parts([frame] if frame is not None else [], "## Camera (current frame)")
        return LLMRequest(
            messages=[
                {"role": "system", "content": self.system_prompt},
                {"role": "user", "content": content},
            ],
            schema=plan_schema(self.with_scores),
            schema_name="behavior_plan" if self.with_scores else "behavior_plan_no_scores",
            temperature=self.temperature,
            max_tokens=self.max_tokens,
            seed=self.seed,
            purpose="direct" if self.variant.startswith("direct") else "planner",
            validate=partial(parse_plan, with_scores=self.with_scores),
        )

    async def __call__(self, *args, **kwargs):
        return await self.backend.complete(self.build_request(*args, **kwargs))
