"""The one way every script reads its settings (Hydra drives training): ``key=value``
overrides over defaults loaded from ``configs/<group>/<name>.yaml``, and :func:`run_cli`, the
one way a script turns a :class:`~proact.errors.ProactError` into an ``error:`` line and exit
status 2.

OmegaConf does the work: it reads the YAML homes, merges a file's ``defaults:`` bases, resolves
``${core:NAME}`` (:func:`register_core_resolver`, the one registration of that resolver) and
types every override by a :func:`schema` built from the defaults' own types, closed to unknown
keys. What stays here is the value grammar below (:func:`coerce`: OmegaConf's dotlist would read
values as YAML, where ``note=a #b`` loses ``#b``, ``t=1:30`` is 90 and ``x=`` is null) and the
messages, which name the key and what it takes.

What a user may type::

    key=value            a key of the command's defaults (``--key=value`` and ``key-name`` too)
    group.key=value      a key inside a group (a mapping in the defaults, e.g. ``llm.model=...``)
    n=3  x=0.5  f=true  v=null  xs=[1,2]  d={"a": 1}  names=[a,b]

Values: ``true``/``false`` -> bool, ``null``/``none`` -> None, integers, floats, JSON
lists/objects (YAML flow lists such as ``[a,b]`` when not JSON); anything else stays a string.
``${core:NAME}`` names a core constant, as in the YAML. Then each value must fit its default's
type (:func:`schema`): a switch takes true/false, a number a number (or a word its YAML comment
quotes), a group only its own keys; a string or list setting takes any value.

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
from typing import Any, NoReturn, cast

import yaml
from omegaconf import AnyNode, BooleanNode, DictConfig, FloatNode, ListConfig, OmegaConf
from omegaconf.errors import ConfigKeyError, OmegaConfBaseException, UnsupportedValueType, ValidationError

from proact.core import constants
from proact.errors import ConfigError, ProactError

#: exit status of a script refused on bad input (argparse's convention, and ``proact.runtime``'s)
EXIT_BAD_INPUT = 2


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
    path, _, bases = _load_yaml(name)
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
    for base in bases:
        out = _yaml_comments(base) | out
    return out


def help_text(name: str) -> str:
    """The options of the command whose defaults are ``configs/<name>.yaml``: one line each,
    ``key=<default>`` and the YAML's comment, in the file's order (merged bases first)."""
    defaults = load_defaults(name)
    notes = _yaml_comments(name)
    text = config_path(name).read_text().splitlines()
    header = [
        ln.lstrip("#").strip()
        for ln in text[: next((i for i, ln in enumerate(text) if not ln.startswith("#")), 0)]
    ]
    lines = [*header, f"options (key=value; defaults from {config_path(name)}):"]
    width = min(
        40, max((len(k) + len(json.dumps(v, default=str)) + 1 for k, v in defaults.items()), default=0)
    )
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


def _unknown(key: str, known: Iterable[Any], where: str = "") -> ConfigError:
    return ConfigError(
        f"unknown option {key!r}{where} (unknown key; known: {', '.join(sorted(map(str, known)))})"
    )


# ---- the schema of a command: its YAML defaults' own types, enforced by OmegaConf nodes ------


class _Number(FloatNode):
    """A number setting: an int or a float, kept as given (record-study's integer ``seconds``
    takes 12.5, a float's ``cycle_s=20`` stays 20, as the hand parser had them), or one of
    ``words`` (:func:`_words`); never another string, a bool, list or mapping. OmegaConf 2.3 has
    no ``Union[int, float]``: this is a float node that does not convert (its numeric ref type
    makes OmegaConf refuse a container in its place)."""

    def __init__(self, value: Any = None, words: Iterable[str] = (), **kwargs: Any) -> None:
        self.words = frozenset(words)  # before FloatNode's init validates the default
        super().__init__(value, **kwargs)

    def _validate_and_convert_impl(self, value: Any) -> Any:
        if isinstance(value, str) and value in self.words:
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValidationError("not a number")
        return value

    def __deepcopy__(self, memo: dict[int, Any]) -> _Number:
        res = _Number(words=self.words)
        self._deepcopy_impl(res, memo)
        return res


def _node(default: Any, words: Iterable[str] = ()) -> Any:
    """The typed node a default stands for: a bool is a switch (true/false only: ``bool("no")``
    would be True), an int or a float a :class:`_Number`; a non-empty mapping is a group with its own
    keys, an empty one takes any key (the consumer checks them, e.g. the deployment check's
    thresholds). A string, list or null default stays untyped: ``dtype=[fp32,bf16]``,
    ``source_scale=0.01`` and ``test=a`` (for a list of names) are meant."""
    if isinstance(default, bool):
        return BooleanNode(default, flags={"convert": False})
    if isinstance(default, (int, float)):
        return _Number(default, words)
    if isinstance(default, Mapping):
        return schema(default, closed=bool(default))
    return default if isinstance(default, list) else AnyNode(default)


def schema(
    defaults: Mapping[str, Any], words: Mapping[str, Iterable[str]] | None = None, closed: bool = True
) -> DictConfig:
    """A command's typed config: a copy of ``defaults`` that refuses a value of the wrong type
    (:func:`_node`; ``words``: see :func:`_words`) and, ``closed``, an unknown key (OmegaConf's
    struct flag)."""
    nodes = {k: _node(v, (words or {}).get(k, ())) for k, v in defaults.items()}
    return OmegaConf.create(nodes, flags={"struct": closed})


def _wrong_type(key: str, default: Any, value: Any, words: Iterable[str] | None = None) -> ConfigError:
    if isinstance(default, bool):
        return ConfigError(f"{key} is a switch: give true or false, got {value!r}")
    kind = "the integer " if isinstance(default, int) else "the float " if isinstance(default, float) else ""
    what = ("a number" if kind else f"a {type(default).__name__}") + "".join(
        f" or {w!r}" for w in sorted(words or ())
    )
    return ConfigError(f"{key} must be {what} (its default is {kind}{default!r}), got {value!r}")


def _words(name: str) -> dict[str, set[str]]:
    """Key -> the words its YAML comment quotes: a number setting takes those too
    (``cycle_s: 4.0  # ... or "measured"``), so the one home of a setting says what it takes."""
    return {key: set(re.findall(r'"(\w+)"', note)) for key, note in _yaml_comments(name).items()}


def override(cfg: DictConfig, key: str, value: Any) -> None:
    """Set ``key`` (``group.key`` inside a group) of a :func:`schema` config: a typed
    :class:`~proact.errors.ConfigError` names the key and what it takes. A key that is itself in
    the defaults wins over the group reading (``recaption.model`` of ``eval/motion``)."""
    group, dot, sub = key.partition(".")
    if key in cfg:
        parent, name = cfg, key
    elif dot and isinstance(cfg.get(group), DictConfig):
        parent, name = cfg[group], sub
    else:
        raise _unknown(key, cfg.keys())
    try:
        parent[name] = value
    except ConfigKeyError:
        raise _unknown(name, parent.keys(), f" in group {group!r}") from None
    except (ValidationError, UnsupportedValueType):
        words = getattr(parent._get_node(name), "words", ())
        raise _wrong_type(key, parent[name], value, words) from None  # the assignment left the default


def parse_overrides(
    argv: Iterable[str],
    defaults: Mapping[str, Any] | None = None,
    words: Mapping[str, set[str]] | None = None,
) -> dict[str, Any]:
    """``["out=data", "seed=1", "llm.model=m"]`` -> ``{"out": "data", "seed": 1, "llm": {"model": "m"}}``
    over a copy of ``defaults``, typed by :func:`schema` (a typo cannot be ignored; ``words``: see
    :func:`_words`). Without ``defaults`` every key is taken as typed."""
    argv = list(argv)
    if defaults is None:
        if wants_help(argv):  # the speed harness: its suite's settings are the ones to show
            suite = split_overrides([a for a in argv if a not in HELP_WORDS]).get("suite")
            if suite:
                _print_help(f"eval/speed_{suite}")
        return {key: coerce(text) for key, text in split_overrides(argv).items()}
    return typed(defaults, {key: coerce(text) for key, text in split_overrides(argv).items()}, words)


def typed(
    defaults: Mapping[str, Any], values: Mapping[str, Any], words: Mapping[str, Iterable[str]] | None = None
) -> dict[str, Any]:
    """``values`` (typed Python, e.g. from :func:`coerce`; ``group.key`` for a group's key) over
    a copy of ``defaults``, each checked by :func:`override` against :func:`schema`."""
    cfg = schema(defaults, words)
    for key, value in values.items():
        override(cfg, key, value)
    return _container(cfg, "the command line")


def config_path(name: str) -> Path:
    """``"runtime/check"`` -> ``<CONFIG_DIR>/runtime/check.yaml``."""
    return Path(constants.CONFIG_DIR) / f"{name}.yaml"


def _load_yaml(name: str) -> tuple[Path, DictConfig, list[str]]:
    """``configs/<name>.yaml`` read by OmegaConf, its ``defaults:`` list taken off (sibling names)."""
    path = config_path(name)
    if not path.is_file():
        raise ConfigError(
            f"{path}: defaults file not found (is PROACT_CONFIG_DIR={constants.CONFIG_DIR} "
            "the repository's configs/?)"
        )
    try:
        doc = OmegaConf.load(path)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML: {exc}") from None
    if not isinstance(doc, DictConfig):
        raise ConfigError(f"{path}: expected a mapping of settings, got a list")
    bases = doc.pop("defaults", [])
    bases = OmegaConf.to_container(bases) if OmegaConf.is_config(bases) else bases
    if not isinstance(bases, list) or not all(isinstance(b, str) for b in bases):
        raise ConfigError(f"{path}: 'defaults' must be a list of sibling config names, got {bases!r}")
    folder = name.rpartition("/")[0]
    return path, doc, [f"{folder}/{b}" if folder else b for b in bases]


def load_defaults(name: str) -> dict[str, Any]:
    """A command's defaults from ``configs/<name>.yaml``.

    A top-level ``defaults: [base, ...]`` list merges sibling files first (``runtime/check``
    lists ``common``), the file's own keys over them (OmegaConf's merge); a value ``${core:NAME}``
    is :data:`proact.core.constants` ``NAME`` (the ``core`` resolver).
    """
    path, doc, bases = _load_yaml(name)
    merged = OmegaConf.merge(*(OmegaConf.create(load_defaults(b)) for b in bases), _container(doc, str(path)))
    return _container(merged, str(path))


def _container(cfg: DictConfig | ListConfig, where: str) -> dict[str, Any]:
    """``cfg`` as plain Python, every ``${core:NAME}`` resolved; a bad reference is a
    :class:`~proact.errors.ConfigError` naming ``where`` and the key."""
    register_core_resolver()
    try:
        return cast(dict[str, Any], OmegaConf.to_container(cfg, resolve=True))
    except OmegaConfBaseException as exc:
        cause: BaseException | None = exc
        while cause is not None and not isinstance(cause, ProactError):
            cause = cause.__cause__ or cause.__context__
        raise ConfigError(f"{where}: {exc.full_key}: {str(cause or exc).splitlines()[0]}") from None


def core_constant(name: str) -> Any:
    """``${core:NAME}``: :mod:`proact.core.constants` ``NAME``, so a config names a shared value
    instead of repeating it."""
    if not re.fullmatch(r"[A-Z][A-Z0-9_]*", name) or not hasattr(constants, name):
        raise ConfigError(f"${{core:{name}}} names no constant of proact.core.constants")
    return getattr(constants, name)


def register_core_resolver() -> None:
    """Register ``${core:NAME}`` (:func:`core_constant`) with OmegaConf, idempotent: the one
    registration, used by the CLI defaults here and the Hydra training configs
    (:func:`proact.training.resolvers.register_resolvers`)."""
    if not OmegaConf.has_resolver("core"):
        OmegaConf.register_new_resolver("core", core_constant)


def parse_command(argv: Iterable[str], name: str) -> dict[str, Any]:
    """``argv`` over the defaults of ``configs/<name>.yaml``: what every CLI's command reads.

    A help word prints :func:`help_text` and exits 0."""
    argv = list(argv)
    if wants_help(argv):
        _print_help(name)
    return parse_overrides(argv, load_defaults(name), _words(name))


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


def run_cli(
    main: Callable[[list[str]], Any], argv: list[str] | None = None, *, configure_logging: bool = True
) -> NoReturn:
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
