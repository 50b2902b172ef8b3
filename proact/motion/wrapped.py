"""A view of a streaming generator that changes what ``step`` returns and nothing else.

The runtime drives a :class:`~proact.motion.streaming.StreamingGenerator` through a few
attributes (:class:`proact.runtime.types.ChunkGenerator`); a wrapper that turns its frames
into something else (retargeted robot angles, the authors' 31 values as G1 joints) passes
the rest through unchanged. :class:`GeneratorView` is that pass-through, once.
"""

from __future__ import annotations

from typing import Any


class GeneratorView:
    """Passes intention, ControlNet, feature record, checkpoint, chunk size and ``reset`` on
    to the wrapped generator ``gen``; subclasses define ``step``."""

    def __init__(self, gen: Any) -> None:
        self.gen = gen

    def reset(self) -> None:
        self.gen.reset()

    def set_intention(self, text: str | None) -> None:
        self.gen.set_intention(text)

    @property
    def intention(self) -> str | None:
        return self.gen.intention

    @property
    def has_controlnet(self) -> bool:
        return bool(self.gen.has_controlnet)

    @property
    def features(self) -> dict | None:
        return self.gen.features

    @property
    def checkpoint(self) -> str | None:
        return self.gen.checkpoint

    @property
    def new(self) -> int:
        return int(self.gen.new)
