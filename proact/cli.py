"""``key=value`` command-line overrides for the small scripts (Hydra drives training)."""

from __future__ import annotations

import json
from typing import Any

from proact.errors import ConfigError


def _coerce(v: str) -> Any:
    low = v.lower()
    if low in ("true", "false"):
        return low == "true"
    if low in ("none", "null"):
        return None
    try:
        return json.loads(v) if v[:1] in "[{" else int(v)
    except (ValueError, json.JSONDecodeError):
        try:
            return float(v)
        except ValueError:
            return v


def parse_overrides(argv: list[str], defaults: dict[str, Any] | None = None) -> dict[str, Any]:
    """``["out=data", "seed=1"]`` -> ``{"out": "data", "seed": 1}`` over ``defaults``.

    Unknown keys are rejected when ``defaults`` is given, so a typo cannot be ignored.
    """
    cfg = dict(defaults or {})
    for arg in argv:
        if "=" not in arg:
            raise ConfigError(f"expected key=value, got {arg!r}")
        k, v = arg.split("=", 1)
        k = k.lstrip("-").replace("-", "_")
        if defaults is not None and k not in defaults:
            raise ConfigError(f"unknown option {k!r}; known: {', '.join(sorted(defaults))}")
        cfg[k] = _coerce(v)
    return cfg
