"""LLM backends behind one async interface (``base.LLMBackend.complete``).

``make_backend`` (:mod:`.factory`) builds every backend from a config mapping; the backend
modules import their heavy dependencies (openai, transformers) only when one is built.
"""

from __future__ import annotations

from .factory import make_backend

__all__ = ["make_backend"]
