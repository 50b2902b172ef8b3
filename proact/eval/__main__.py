"""``python -m proact.eval COMMAND [key=value ...]``.

Subcommands live in their own modules and are imported only when called, so adding one
is adding a module plus one line in ``COMMANDS`` ("module:function", the function takes the
remaining argv and returns an exit code).
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from collections.abc import Sequence

from proact.errors import ProactError

COMMANDS: dict[str, str] = {
    "speed": "proact.eval.speed:main",
    "motion": "proact.eval.motion:main",
    "seams": "proact.eval.seams:main",
}


def _available() -> list[str]:
    return [c for c, target in COMMANDS.items() if importlib.util.find_spec(target.split(":")[0]) is not None]


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help", "help"):
        print(f"usage: python -m proact.eval COMMAND [key=value ...]\ncommands: {', '.join(_available())}")
        return 0
    cmd, rest = args[0], args[1:]
    if cmd not in COMMANDS:
        print(f"error: unknown command {cmd!r}; available: {', '.join(_available())}", file=sys.stderr)
        return 2
    mod_name, func = COMMANDS[cmd].split(":")
    if importlib.util.find_spec(mod_name) is None:
        print(
            f"error: command {cmd!r} ({mod_name}) is not implemented yet; "
            f"available: {', '.join(_available())}",
            file=sys.stderr,
        )
        return 2
    try:
        return int(getattr(importlib.import_module(mod_name), func)(rest) or 0)
    except ProactError as exc:  # bad input: one clear line, no traceback
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
