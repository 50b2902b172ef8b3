"""Context Encoder: B_k = Encoder(B_{k-1}; T_{k-5:k}, V_k^(3), P_{k-1}).

It sees the transcript of the last five inter-cycle intervals, three frames sampled evenly
since the previous cycle, the previous plan and the previous memory, and returns the new
one-sentence-per-field memory bank (validated by :class:`MemoryBank`, which also enforces
the one-sentence bound if the model ignores it).
"""

from __future__ import annotations

from .llm.base import LLMBackend, LLMRequest, text_part
from .memory import MemoryBank, memory_schema
from .observations import Frame, TranscriptTurn
from .plan import BehaviorPlan
from .prompting import frame_parts, memory_block, plan_block, render_template, transcript_block


def sample_uniform(frames: list[Frame], n: int) -> list[Frame]:
    """``n`` frames at evenly spaced indices (first and last included), all if fewer."""
    if len(frames) <= n:
        return list(frames)
    if n == 1:
        return [frames[-1]]
    idx = [round(i * (len(frames) - 1) / (n - 1)) for i in range(n)]
    return [frames[i] for i in idx]


class ContextEncoder:
    template = "encoder.md"

    def __init__(
        self,
        backend: LLMBackend,
        scenario_prompt: str = "",
        temperature: float = 0.0,
        max_tokens: int = 600,
        seed: int | None = None,
    ):
        self.backend = backend
        self.system_prompt = render_template(self.template, scenario_prompt)
        self.temperature, self.max_tokens, self.seed = temperature, max_tokens, seed

    def build_request(
        self,
        memory: MemoryBank,
        turns: list[TranscriptTurn],
        frames: list[Frame],
        prev_plan: BehaviorPlan | None,
        now: float,
    ) -> LLMRequest:
        content = [
            text_part(f"Current time: t={now:.1f}s\n\n## Previous memory bank\n{memory_block(memory)}"),
            text_part(f"## Previous decision\n{plan_block(prev_plan)}"),
            text_part(f"## Dialogue (last 5 cycles)\n{transcript_block(turns)}"),
            *frame_parts(frames, "## Camera (frames sampled since the previous cycle)"),
        ]
        return LLMRequest(
            messages=[
                {"role": "system", "content": self.system_prompt},
                {"role": "user", "content": content},
            ],
            schema=memory_schema(),
            schema_name="memory_bank",
            temperature=self.temperature,
            max_tokens=self.max_tokens,
            seed=self.seed,
            purpose="encoder",
            validate=MemoryBank.model_validate,
        )

    async def __call__(self, *args, **kwargs):
        return await self.backend.complete(self.build_request(*args, **kwargs))
