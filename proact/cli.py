"""The one way every script reads its settings (Hydra drives training): ``key=value``
overrides over defaults loaded from ``configs/<group>/<name>.yaml``, and :func:`run_cli`, the
one way a script turns a :class:`~proact.errors.ProactError` into an ``error:`` line and exit
status 2.

What a user may type::

    key=value            a key of the command's defaults (``--key=value`` and ``key-name`` too)
    group.key=value      a key inside a group (a mapping in the defaults, e.g. ``llm.model=...``)
    n=3  x=0.5  f=true  v=null  xs=[1,2]  d={"a": 1}  names=[a,b]

Values: ``true``/``false`` -> bool, ``null``/``none`` -> None, integers, floats, JSON
lists/objects (YAML flow lists such as ``[a,b]`` when not JSON); anything else stays a string.

Help: ``-h``, ``--help`` or ``help`` anywhere on a command line prints the command's options
with their defaults and the YAML's comment for each (:func:`help_text`), then exits 0. The
speed harness (``python -m proact.eval speed suite=NAME --help``), which keeps no defaults
of its own, shows its suite's (``configs/eval/speed_<NAME>.yaml``).
"""

from __future__ import annotations

import json
import logging
import re
import sys
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any, NoReturn

from proact.core import constants
from proact.errors import ConfigError, ProactError

#: exit status of a script refused on bad input (argparse's convention, and ``proact.runtime``'s)
EXIT_BAD_INPUT = 2

# a YAML default may name a core constant instead of repeating its value, so the value
# has one home (proact.core.constants) and the YAML cannot drift from it
_CORE_REF = re.compile(r"^\$\{core:([A-Z][A-Z0-9_]*)\}$")


def coerce(text: str) -> Any:
    """One command-line value typed: ``"3"`` -> 3, ``"[1,2]"`` -> [1, 2], ``"x"`` -> ``"x"``."""
    low = text.lower()
    if low in ("true", "false"):
        return low == "true"
    if low in ("none", "null"):
        return None
    for number in (int, float):
        try:
            return number(text)
        except ValueError:
            pass
    if text[:1] in ("[", "{"):
        try:
            return json.loads(text)
        except json.JSONDecodeError:
            return _yaml_flow(text)
    return text


def _yaml_flow(text: str) -> Any:
    import yaml

    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"cannot parse {text!r} as a JSON or YAML list/mapping: {exc}") from None


HELP_WORDS = ("-h", "--help", "help")


def wants_help(argv: Iterable[str]) -> bool:
    """Whether a help word (:data:`HELP_WORDS`) is on the command line."""
    return any(a in HELP_WORDS for a in argv)


def _yaml_comments(name: str) -> dict[str, str]:
    """Top-level key -> its comment in ``configs/<name>.yaml`` and the files its ``defaults:``
    list merges (the line's own ``# ...``, else the comment lines just above the key)."""
    import yaml

    path = config_path(name)
    out: dict[str, str] = {}
    above: list[str] = []
    key_line = re.compile(r"^([A-Za-z_][\w.-]*):(.*)$")
    lines = path.read_text().splitlines()
    while lines and lines[0].startswith("#"):  # the file's header describes the command, not a key
        lines.pop(0)
    for line in lines:
        if line.startswith("#") or (line.startswith(" ") and line.strip().startswith("#")):
            above.append(line.strip().lstrip("#").strip())
            continue
        m = key_line.match(line)
        if m:
            value, _, inline = m.group(2).partition(" #")
            out[m.group(1)] = inline.strip() or " ".join(above[-3:])
        if not line.startswith(" "):
            above = []
    doc = yaml.safe_load(path.read_text()) or {}
    folder = name.rpartition("/")[0]
    for base in doc.get("defaults", []) if isinstance(doc, dict) else []:
        out = _yaml_comments(f"{folder}/{base}" if folder else base) | out
    return out


def help_text(name: str) -> str:
    """The options of the command whose defaults are ``configs/<name>.yaml``: one line each,
    ``key=<default>`` and the YAML's comment, in the file's order (merged bases first)."""
    defaults = load_defaults(name)
    notes = _yaml_comments(name)
    text = config_path(name).read_text().splitlines()
    header = [ln.lstrip("#").strip() for ln in text[: next((i for i, ln in enumerate(text) if not ln.startswith("#")), 0)]]
    lines = [*header, f"options (key=value; defaults from {config_path(name)}):"]
    width = min(40, max((len(k) + len(json.dumps(v, default=str)) + 1 for k, v in defaults.items()), default=0))
    for key, value in defaults.items():
        if key == "defaults":
            continue
        opt = f"{key}={json.dumps(value, default=str)}"
        lines.append(f"  {opt:<{width}}  {notes.get(key, '')}".rstrip())
    return "\n".join(lines)


def _print_help(name: str) -> NoReturn:
    print(help_text(name))
    raise SystemExit(0)


def split_overrides(argv: Iterable[str]) -> dict[str, str]:
    """``["--out=x", "n-clips=3"]`` -> ``{"out": "x", "n_clips": "3"}``: keys normalised, values
    untouched (the later of a repeated key wins)."""
    out: dict[str, str] = {}
    for arg in argv:
        key, sep, value = arg.partition("=")
        key = key.strip().lstrip("-+").replace("-", "_")
        if not sep or not key:
            raise ConfigError(f"expected key=value, got {arg!r}")
        out[key] = value
    return out


def _unknown(key: str, known: Iterable[str], where: str = "") -> ConfigError:
    return ConfigError(f"unknown option {key!r}{where} (unknown key; known: {', '.join(sorted(known))})")


def _check_type(key: str, default: Any, value: Any) -> None:
    # a numeric setting given "x" would otherwise fail with a traceback far from the command
    # line; a float for an integer default stays allowed (record-study's seconds=12.5)
    if isinstance(default, int) and not isinstance(default, bool) and isinstance(value, (str, list, dict)):
        raise ConfigError(f"{key} must be a number (its default is the integer {default}), got {value!r}")
    # bool("no") is True: a switch given anything but true/false would silently turn on
    if isinstance(default, bool) and value is not None and not isinstance(value, bool):
        raise ConfigError(f"{key} is a switch: give true or false, got {value!r}")


def parse_overrides(argv: Iterable[str], defaults: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """``["out=data", "seed=1", "llm.model=m"]`` -> ``{"out": "data", "seed": 1, "llm": {"model": "m"}}``
    over a copy of ``defaults``.

    With ``defaults`` a key must be one of them (a typo cannot be ignored) and an integer
    default takes only integers. A default that is a mapping is a group: ``group.key=value``
    sets one of its keys; an empty mapping takes any key (the consumer checks them, e.g. the
    deployment check's thresholds), a non-empty one only its own. A key that is itself in the
    defaults wins over the group reading (``recaption.model`` of ``eval/motion``). Without
    ``defaults`` every key is taken as typed.
    """
    argv = list(argv)
    if defaults is None and wants_help(argv):
        # the speed harness: its suite's settings are the ones to show
        suite = split_overrides([a for a in argv if a not in HELP_WORDS]).get("suite")
        if suite:
            _print_help(f"eval/speed_{suite}")
    cfg: dict[str, Any] = {k: dict(v) if isinstance(v, Mapping) else v for k, v in (defaults or {}).items()}
    for key, text in split_overrides(argv).items():
        value = coerce(text)
        if defaults is None or key in defaults:
            if defaults is not None:
                _check_type(key, defaults[key], value)
            cfg[key] = value
            continue
        group, dot, sub = key.partition(".")
        if not dot or not isinstance(defaults.get(group), Mapping):
            raise _unknown(key, defaults)
        if defaults[group] and sub not in defaults[group]:
            raise _unknown(sub, defaults[group], f" in group {group!r}")
        cfg[group][sub] = value
    return cfg


def config_path(name: str) -> Path:
    """``"runtime/check"`` -> ``<CONFIG_DIR>/runtime/check.yaml``."""
    return Path(constants.CONFIG_DIR) / f"{name}.yaml"


def load_defaults(name: str) -> dict[str, Any]:
    """A command's defaults from ``configs/<name>.yaml``.

    A top-level ``defaults: [base, ...]`` list merges sibling files first (``runtime/check``
    lists ``common``), the file's own keys over them; a value ``${core:NAME}`` is
    :data:`proact.core.constants` ``NAME``.
    """
    import yaml

    path = config_path(name)
    if not path.is_file():
        raise ConfigError(f"{path}: defaults file not found (is PROACT_CONFIG_DIR={constants.CONFIG_DIR} "
                          "the repository's configs/?)")
    try:
        doc = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML: {exc}") from None
    if not isinstance(doc, dict):
        raise ConfigError(f"{path}: expected a mapping of settings, got {type(doc).__name__}")
    bases = doc.pop("defaults", [])
    if not isinstance(bases, list) or not all(isinstance(b, str) for b in bases):
        raise ConfigError(f"{path}: 'defaults' must be a list of sibling config names, got {bases!r}")
    folder = name.rpartition("/")[0]
    merged: dict[str, Any] = {}
    for base in bases:
        merged.update(load_defaults(f"{folder}/{base}" if folder else base))
    merged.update({k: _resolve(v, path, k) for k, v in doc.items()})
    return merged


def _resolve(value: Any, path: Path, key: str) -> Any:
    if isinstance(value, dict):
        return {k: _resolve(v, path, f"{key}.{k}") for k, v in value.items()}
    if isinstance(value, list):
        return [_resolve(v, path, key) for v in value]
    if isinstance(value, str) and (m := _CORE_REF.match(value)):
        try:
            return core_constant(m.group(1))
        except ConfigError as exc:
            raise ConfigError(f"{path}: {key}: {exc}") from None
    return value


def core_constant(name: str) -> Any:
    """``${core:NAME}``: :mod:`proact.core.constants` ``NAME``, so a config names a shared value
    instead of repeating it. The one resolver of that syntax: the CLI defaults here and the Hydra
    training configs (:func:`proact.training.resolvers.core`) both call it."""
    if not re.fullmatch(r"[A-Z][A-Z0-9_]*", name) or not hasattr(constants, name):
        raise ConfigError(f"${{core:{name}}} names no constant of proact.core.constants")
    return getattr(constants, name)


def parse_command(argv: Iterable[str], name: str) -> dict[str, Any]:
    """``argv`` over the defaults of ``configs/<name>.yaml``: what every CLI's command reads.

    A help word prints :func:`help_text` and exits 0."""
    argv = list(argv)
    if wants_help(argv):
        _print_help(name)
    return parse_overrides(argv, load_defaults(name))


def dispatch(commands: Mapping[str, Callable[[list[str]], int]], argv: list[str], doc: str | None) -> int:
    """Run the subcommand ``argv[0]`` of a multi-command CLI (``python -m proact.runtime check
    ...``) on the rest of ``argv``: the module's ``doc`` for help, one ``error:`` line and exit 2
    for an unknown command or a :class:`~proact.errors.ProactError` from the command."""
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(doc or "")
        return 0
    if argv[0] not in commands:
        print(f"error: unknown command {argv[0]!r}; available: {', '.join(commands)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        return commands[argv[0]](argv[1:])
    except ProactError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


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
