"""The one LLM backend factory: a config mapping in, a ready :class:`LLMBackend` out.

Every caller builds its backend here: the runtime (``llm.*`` overrides), the ProActBench CLI
(``llm=openai|local``; the bench then wraps it in its per-case cassette folder) and the
cognitive speed suite (the loopback server).

``cfg`` is ``{"kind": "openai"|"local", <the backend's keyword arguments>, "cassette":
{"path", "mode", "repeat"}}`` (cassette optional). The API key is never taken from ``cfg``:
only the *name* of its environment variable (``api_key_env``); a key-looking entry is
rejected. A strict cassette replays without building the live backend at all.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from proact.errors import ConfigError

from .base import LLMBackend
from .cassette import Cassette
from .local import LocalBackend
from .openai_backend import OpenAIBackend

KINDS = ("openai", "local")
_KEY_LIKE = ("api_key", "key", "token", "secret")


def make_backend(cfg: Mapping[str, Any]) -> LLMBackend:
    """Build the backend ``cfg`` describes (ConfigError for a bad kind, a key, no model)."""
    cfg = dict(cfg)
    for bad in _KEY_LIKE:
        if bad in cfg:
            raise ConfigError(
                f"llm.{bad} is not allowed in config files: put the key in an environment variable and set llm.api_key_env"
            )
    cassette = cfg.pop("cassette", None)
    kind = cfg.pop("kind", "openai")
    if kind not in KINDS:
        raise ConfigError(f"unknown llm.kind {kind!r} (openai or local)")
    if not cfg.get("model"):
        raise ConfigError(f"llm.kind={kind} needs a model name (llm.model=...)")
    strict = bool(cassette and cassette.get("mode") == "strict")
    inner: LLMBackend | None = None
    if kind == "openai" and not strict:
        inner = OpenAIBackend(**cfg)
    elif kind == "local":
        inner = LocalBackend(**cfg)
    if cassette:
        base_url = cfg.get("base_url") or ("https://api.openai.com/v1" if kind == "openai" else "local")
        return Cassette(inner=inner, model=cfg.get("model"), base_url=base_url, **cassette)
    if inner is None:  # unreachable: only a strict cassette skips the live backend
        raise ConfigError(f"llm.kind {kind!r}: no backend was built")
    return inner
