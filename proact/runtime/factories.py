"""What a runtime command builds from its options: the session and the Cognitive System.

Shared by ``python -m proact.runtime`` (:mod:`proact.runtime.__main__`) and the user-study
recorder (:mod:`proact.runtime.study`), which is why it is not in ``__main__``: the recorder
importing the CLI module, which imports the recorder, was a cycle.
"""

from __future__ import annotations

import math
from typing import Any

from proact.cognitive.conditions import get_condition
from proact.cognitive.llm import make_backend
from proact.cognitive.system import CognitiveSystem, SystemConfig
from proact.errors import ConfigError
from proact.runtime.session import RecordedSession, synthesize_session


def load_session(spec: str, seed: int = 0) -> RecordedSession:
    """``synth:<seconds>`` (a synthesised session) or the folder of a recorded one."""
    if str(spec).startswith("synth:"):
        try:
            seconds = float(str(spec).split(":", 1)[1])
        except ValueError:
            raise ConfigError(f"session={spec}: synth:<seconds> needs a number of seconds") from None
        if not (math.isfinite(seconds) and seconds > 0):
            raise ConfigError(f"session={spec}: synth:<seconds> needs a finite positive number of seconds")
        return synthesize_session(seconds, seed=seed)
    return RecordedSession.load(spec)


def build_cognitive(name: str, scenario: str, llm: dict) -> Any:
    """The Cognitive System of condition ``name`` (None for none/off), with its LLM backend
    from ``llm`` when the condition needs a model."""
    if name in (None, "none", "off"):
        return None
    backend = None
    if get_condition(name).needs_model:
        if not llm.get("model"):
            raise ConfigError(f"cognitive={name} needs a model: llm.model=... [llm.base_url=...] "
                              "(key in the environment variable named by llm.api_key_env), or use cognitive=heuristic")
        backend = make_backend(llm)
    return CognitiveSystem(SystemConfig(condition=name, scenario_prompt=scenario), backend)
