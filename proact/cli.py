"""``key=value`` command-line overrides for the small scripts (Hydra drives training),
and :func:`run_cli`, the one way a script turns a :class:`~proact.errors.ProactError`
into an ``error:`` line and exit status 2."""

from __future__ import annotations

import json
import logging
import sys
from collections.abc import Callable
from typing import Any, NoReturn

from proact.errors import ConfigError, ProactError

#: exit status of a script refused on bad input (argparse's convention, and ``proact.runtime``'s)
EXIT_BAD_INPUT = 2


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


def run_cli(main: Callable[[list[str]], Any], argv: list[str] | None = None, *,
            configure_logging: bool = True) -> NoReturn:
    """Run a script's ``main(argv)`` and exit: 0 on success, 2 with one ``error:`` line on stderr
    when it raises a :class:`~proact.errors.ProactError` (bad input, a missing extra).

    Use as ``if __name__ == "__main__": run_cli(main)``. Other exceptions keep their traceback on
    purpose: they are bugs, not bad input, and the traceback is what a bug report needs.
    ``main`` may return anything (a results dict, ``None``); an ``int`` is taken as the exit
    status, as ``python -m proact.runtime`` commands return one.
    """
    args = list(sys.argv[1:] if argv is None else argv)
    if configure_logging:
        logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        result = main(args)
    except ProactError as exc:
        # one line: a multi-line message would read as several errors in a log
        msg = " ".join(str(exc).split()) or type(exc).__name__
        print(f"error: {msg}", file=sys.stderr)
        raise SystemExit(EXIT_BAD_INPUT) from None
    # bool is an int subclass; a script returning True/False means a result, not a status
    code = result if isinstance(result, int) and not isinstance(result, bool) else 0
    raise SystemExit(code)
