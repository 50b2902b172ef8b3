"""LLM backends behind one async interface (``base.LLMBackend.complete``).

Import the backend modules directly (``proact.cognitive.llm.openai_backend`` etc.); this
package imports nothing heavy. ``make_backend`` builds one from a config mapping.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .base import LLMBackend


def make_backend(cfg: dict[str, Any]) -> LLMBackend:
    """Build a backend from ``{"kind": "openai"|"local", ..., "cassette": {path, mode, repeat}}``.

    The API key is never taken from ``cfg``: only the *name* of its environment variable
    (``api_key_env``). A key-looking entry in ``cfg`` is rejected.
    """
    from proact.errors import ConfigError

    cfg = dict(cfg)
    for bad in ("api_key", "key", "token", "secret"):
        if bad in cfg:
            raise ConfigError(f"llm.{bad} is not allowed in config files: put the key in an environment variable and set llm.api_key_env")
    cassette = cfg.pop("cassette", None)
    kind = cfg.pop("kind", "openai")
    inner: LLMBackend | None = None
    if kind == "openai":
        from .openai_backend import OpenAIBackend

        if not (cassette and cassette.get("mode") == "strict"):
            inner = OpenAIBackend(**cfg)
    elif kind == "local":
        from .local import LocalBackend

        inner = LocalBackend(**cfg)
    else:
        raise ConfigError(f"unknown llm.kind {kind!r} (openai or local)")
    if cassette:
        from .cassette import Cassette

        base_url = cfg.get("base_url") or ("https://api.openai.com/v1" if kind == "openai" else "local")
        return Cassette(inner=inner, model=cfg.get("model"), base_url=base_url, **cassette)
    if inner is None:  # unreachable: only a strict cassette skips the live backend
        raise ConfigError(f"llm.kind {kind!r}: no backend was built")
    return inner
