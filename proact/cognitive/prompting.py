"""Prompt templates and the rendering of observations into chat messages.

Templates live in ``prompts/*.md``; ``<<scenario_prompt>>`` is replaced by the case's
scenario and ``<<include:NAME.md>>`` by another template, so the planner variants share one
copy of each rule. Observations become one user message: text sections plus JPEG frames as
data-URL image parts (a frame with only a caption is described in text).
"""

from __future__ import annotations

import json
import re
from functools import lru_cache
from pathlib import Path
from typing import Any

from proact.errors import ConfigError

from .llm.base import image_part, text_part
from .memory import MemoryBank
from .observations import Frame, TranscriptTurn
from .plan import BehaviorPlan

PROMPT_DIR = Path(__file__).parent / "prompts"
_INCLUDE = re.compile(r"<<include:([\w.-]+)>>")


@lru_cache(maxsize=32)
def _read(name: str) -> str:
    path = PROMPT_DIR / name
    if not path.exists():
        raise ConfigError(f"prompt template {name} not found in {PROMPT_DIR.name}/")
    return path.read_text()


def render_template(name: str, scenario_prompt: str) -> str:
    text = _read(name)
    for _ in range(3):  # nested includes, bounded
        text = _INCLUDE.sub(lambda m: _read(m.group(1)).strip(), text)
    scenario = scenario_prompt.strip() or "A general social interaction; no special scenario was given."
    return text.replace("<<scenario_prompt>>", scenario).strip() + "\n"


def transcript_block(turns: list[TranscriptTurn], empty: str = "(nobody spoke)") -> str:
    return "\n".join(t.line() for t in turns) if turns else empty


def plan_block(plan: BehaviorPlan | None) -> str:
    if plan is None:
        return "(none: this is the first cycle)"
    data = plan.model_dump(exclude={"reasoning"})
    return json.dumps(data, separators=(",", ":"))


def memory_block(memory: MemoryBank) -> str:
    if memory.is_empty():
        return "(empty: nothing remembered yet)"
    return json.dumps(memory.levels(), indent=1)


def frame_parts(frames: list[Frame], heading: str) -> list[dict[str, Any]]:
    parts: list[dict[str, Any]] = []
    if not frames:
        return [text_part(f"{heading}\n(no camera frame)")]
    lines = [heading]
    for f in frames:
        desc = f"frame t={f.t:.1f}s"
        if f.caption:
            desc += f": {f.caption}"
        if f.jpeg is not None:
            desc += " (image follows)"
        lines.append(desc)
    parts.append(text_part("\n".join(lines)))
    for f in frames:
        if f.jpeg is not None:
            parts.append(image_part(f.jpeg))
    return parts
