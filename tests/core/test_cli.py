"""``proact.cli.run_cli``: a ProactError becomes one ``error:`` line and exit status 2.

The data_prep scripts are run as real subprocesses on bad input: what a user types is
what is tested, traceback and exit status included.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from proact.cli import EXIT_BAD_INPUT, run_cli
from proact.errors import BVHError, ConfigError

REPO = Path(__file__).resolve().parents[2]


def _script(name: str, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run(
        [sys.executable, str(REPO / "data_prep" / name), *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )


def _assert_one_error_line(proc: subprocess.CompletedProcess, *needles: str) -> str:
    assert proc.returncode == EXIT_BAD_INPUT, (proc.returncode, proc.stderr)
    assert "Traceback" not in proc.stderr, proc.stderr
    errors = [ln for ln in proc.stderr.splitlines() if ln.startswith("error: ")]
    assert len(errors) == 1, proc.stderr
    for n in needles:
        assert n in errors[0], errors[0]
    return errors[0]


def test_prepare_synthetic_bad_option_is_one_error_line(tmp_path: Path) -> None:
    proc = _script("prepare_synthetic.py", f"out={tmp_path}", "n_clips=0", cwd=tmp_path)
    _assert_one_error_line(proc, "n_clips must be >= 1")
    assert not (tmp_path / "synthdyad").exists()


def test_prepare_photoreal_missing_folder_names_it(tmp_path: Path) -> None:
    missing = tmp_path / "no_such_speaker"
    proc = _script("prepare_photoreal.py", f"src={missing}", f"out={tmp_path / 'out'}", cwd=tmp_path)
    _assert_one_error_line(proc, str(missing), "does not exist")


def test_prepare_seg_unknown_key(tmp_path: Path) -> None:
    proc = _script("prepare_seg.py", "src=x", "clip_length=10", cwd=tmp_path)
    _assert_one_error_line(proc, "unknown option 'clip_length'")


def test_run_cli_exit_codes(capsys: pytest.CaptureFixture[str]) -> None:
    def ok(argv: list[str]) -> dict:
        return {"argv": argv}

    def status(argv: list[str]) -> int:
        return int(argv[0])

    def bad(argv: list[str]) -> None:
        raise BVHError("clip.bvh", "line 12: expected 6 values,\n got 5")

    with pytest.raises(SystemExit) as e:
        run_cli(ok, ["a=1"], configure_logging=False)
    assert e.value.code == 0
    with pytest.raises(SystemExit) as e:
        run_cli(status, ["3"], configure_logging=False)
    assert e.value.code == 3
    with pytest.raises(SystemExit) as e:
        run_cli(bad, [], configure_logging=False)
    assert e.value.code == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    # the multi-line message is folded into the single error line
    assert err == "error: clip.bvh: line 12: expected 6 values, got 5\n"


def test_run_cli_keeps_traceback_of_bugs() -> None:
    def bug(argv: list[str]) -> None:
        raise KeyError("not bad input")

    with pytest.raises(KeyError):
        run_cli(bug, [], configure_logging=False)


def test_run_cli_config_error_is_bad_input(capsys: pytest.CaptureFixture[str]) -> None:
    def typo(argv: list[str]) -> None:
        raise ConfigError("unknown option 'ouy'")

    with pytest.raises(SystemExit) as e:
        run_cli(typo, [], configure_logging=False)
    assert e.value.code == EXIT_BAD_INPUT
    assert capsys.readouterr().err == "error: unknown option 'ouy'\n"


# --- the one key=value parser every CLI uses, and the YAML defaults it reads ---------------


def test_parse_overrides_types_what_users_type() -> None:
    from proact.cli import parse_overrides

    got = parse_overrides(
        [
            "n=3",
            "x=0.5",
            "f=true",
            "g=False",
            "v=null",
            "w=none",
            "xs=[1,2]",
            'd={"a": 1}',
            "names=[a,b]",
            "s=synth:60",
            "e=",
            "lr=1e-3",
            "--dash-key=x",
        ]
    )
    assert got == {
        "n": 3,
        "x": 0.5,
        "f": True,
        "g": False,
        "v": None,
        "w": None,
        "xs": [1, 2],
        "d": {"a": 1},
        "names": ["a", "b"],
        "s": "synth:60",
        "e": "",
        "lr": 0.001,
        "dash_key": "x",
    }
    assert isinstance(got["n"], int) and isinstance(got["x"], float)
    # the later of a repeated key wins, as on a shell command line
    assert parse_overrides(["a=1", "a=2"]) == {"a": 2}


def test_parse_overrides_refuses_what_it_cannot_place() -> None:
    from proact.cli import parse_overrides

    defaults = {"out": None, "steps": 50, "llm": {}, "sim": {"meshes": True}, "recaption.model": None}
    with pytest.raises(ConfigError, match=r"expected key=value, got 'steps'"):
        parse_overrides(["steps"], defaults)
    with pytest.raises(
        ConfigError,
        match=r"unknown option 'stepz' \(unknown key; known: llm, out, "
        r"recaption.model, sim, steps\)",
    ):
        parse_overrides(["stepz=3"], defaults)
    with pytest.raises(ConfigError, match=r"steps must be a number .*integer 50.*'x'"):
        parse_overrides(["steps=x"], defaults)
    with pytest.raises(
        ConfigError, match=r"unknown option 'mesh' in group 'sim' \(unknown key; known: meshes\)"
    ):
        parse_overrides(["sim.mesh=false"], defaults)
    with pytest.raises(ConfigError, match="unknown option 'threshold.x'"):
        parse_overrides(["threshold.x=1"], defaults)
    with pytest.raises(ConfigError, match="cannot parse '\\[a, b' as a JSON or YAML"):
        parse_overrides(["xs=[a, b"])
    # a switch takes true/false only: bool("no") would have turned it on
    with pytest.raises(ConfigError, match=r"plots is a switch: give true or false, got 'no'"):
        parse_overrides(["plots=no"], {"plots": True})
    assert parse_overrides(["plots=false"], {"plots": True}) == {"plots": False}


def test_parse_overrides_groups_and_dotted_keys() -> None:
    from proact.cli import parse_overrides

    defaults = {"out": None, "llm": {}, "sim": {"meshes": True}, "recaption.model": None}
    got = parse_overrides(
        ["llm.model=m", "llm.base_url=http://h:1/v1", "sim.meshes=false", "recaption.model=vlm"], defaults
    )
    assert got == {
        "out": None,
        "llm": {"model": "m", "base_url": "http://h:1/v1"},
        "sim": {"meshes": False},
        "recaption.model": "vlm",
    }
    # the defaults (and their group dicts) are copied, never written through
    assert defaults["llm"] == {} and defaults["sim"] == {"meshes": True}
    assert parse_overrides([], defaults)["llm"] is not defaults["llm"]


def test_load_defaults_merges_bases_and_core_constants(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from proact import cli
    from proact.core import constants

    (tmp_path / "grp").mkdir()
    (tmp_path / "grp" / "base.yaml").write_text("a: 1\nb: base\nsteps: ${core:DEFAULT_FLOW_STEPS}\n")
    (tmp_path / "grp" / "cmd.yaml").write_text("defaults: [base]\nb: own\nc:\n  x: ${core:FPS}\n")
    (tmp_path / "grp" / "bad_ref.yaml").write_text("steps: ${core:NO_SUCH}\n")
    (tmp_path / "grp" / "list.yaml").write_text("- 1\n")
    (tmp_path / "grp" / "broken.yaml").write_text("a: [1\n")
    monkeypatch.setattr(constants, "CONFIG_DIR", tmp_path)
    assert cli.load_defaults("grp/cmd") == {
        "a": 1,
        "b": "own",
        "steps": constants.DEFAULT_FLOW_STEPS,
        "c": {"x": constants.FPS},
    }
    assert cli.parse_command(["a=2"], "grp/cmd")["a"] == 2
    with pytest.raises(ConfigError, match=r"bad_ref.yaml: steps: \$\{core:NO_SUCH\} names no constant"):
        cli.load_defaults("grp/bad_ref")
    with pytest.raises(ConfigError, match=r"list.yaml: expected a mapping"):
        cli.load_defaults("grp/list")
    with pytest.raises(ConfigError, match=r"broken.yaml: not valid YAML"):
        cli.load_defaults("grp/broken")
    with pytest.raises(ConfigError, match=r"nope.yaml: defaults file not found"):
        cli.load_defaults("grp/nope")


CLI_CONFIGS = [
    "runtime/check",
    "runtime/run",
    "runtime/record_study",
    "runtime/make_session",
    "runtime/serve",
    "eval/motion",
    "eval/seams",
    "eval/speed_features",
    "eval/speed_cognitive",
    "analysis/kit",
    "analysis/analyse",
    "analysis/simulate",
    "analysis/ratings",
]


@pytest.mark.parametrize("name", CLI_CONFIGS)
def test_every_cli_config_loads_and_its_core_values_are_the_constants(name: str) -> None:
    from proact.cli import config_path, load_defaults
    from proact.core import constants

    cfg = load_defaults(name)
    assert cfg, name
    # a default that is a core fact is named, not repeated: no literal copy of the flow steps
    # etc. in the command's file or the sibling files it builds on
    folder = config_path(name).parent
    lines = [ln for f in folder.glob("*.yaml") for ln in f.read_text().splitlines()]
    for key in ("steps", "ddim_steps", "window", "overlap"):
        if key in cfg:
            found = [ln for ln in lines if ln.startswith(f"{key}:")]
            assert found and all("${core:" in ln for ln in found), (name, key, found)
    if "steps" in cfg:
        assert cfg["steps"] == constants.DEFAULT_FLOW_STEPS


def test_runtime_defaults_are_what_the_commands_always_used() -> None:
    from proact.cli import load_defaults
    from proact.core.constants import DEFAULT_FLOW_STEPS, DEFAULT_OVERLAP, DEFAULT_TEMPOGRAM

    common = {
        "session": "synth:60",
        "ckpt": None,
        "controlnet": None,
        "cognitive": "heuristic",
        "steps": DEFAULT_FLOW_STEPS,
        "seed": 0,
        "seconds": None,
        "out": None,
        # issue 15: the budget is measured (None), causal features, chunk size and barge-in options
        "budget_s": None,
        "tempogram": DEFAULT_TEMPOGRAM,
        "overlap": DEFAULT_OVERLAP,
        # issue 26: 0.5 s chunks by default for run, serve and check
        "chunk_frames": 15,
        "barge_in": False,
        "vad": "auto",
        "compile": False,
        "clock": "fast",
        "dtype": "auto",
        # issue 28: the feature layout and the robot chosen from the checkpoint and configs/robot/
        "features": "auto",
        "robot": "g1_23dof",
        # issue 26: a chunk about to miss its deadline finishes its solve early (wall clock)
        "hurry": True,
    }
    assert load_defaults("runtime/check") == {
        **common,
        "out": "outputs/runtime/check",
        "render": True,
        "waive": "",
        "threshold": {},
        "sim": {},
        "llm": {},
    }
    assert load_defaults("runtime/run") == {
        **common,
        "out": "outputs/runtime/run",
        "port": 0,
        "host": "127.0.0.1",
        "llm": {},
    }
    assert load_defaults("runtime/record_study") == {
        **common,
        "out": "outputs/runtime/study",
        "seconds": 20,
        "configs": "speech_only,motion,planner,full",
        "cognitive": "auto",
        "llm": {},
    }
    assert load_defaults("runtime/make_session") == {"out": None, "seconds": 600.0, "seed": 0}
    assert load_defaults("runtime/check")["budget_s"] is None


def test_no_cli_parses_key_value_by_hand() -> None:
    # every CLI goes through proact.cli: a second split("=") parser is how the seven began
    import re

    hand = re.compile(r"\.split\(\"=\", 1\)|\.partition\(\"=\"\)")
    offenders = [
        str(p.relative_to(REPO))
        for d in ("proact", "data_prep")
        for p in (REPO / d).rglob("*.py")
        if p.name != "cli.py" and hand.search(p.read_text())
    ]
    assert not offenders, offenders


# ---- help: every command prints its options with their defaults (issue 27) -------------------

DATA_PREP = sorted(p.stem for p in (REPO / "data_prep").glob("*.py") if not p.name.startswith("_"))
#: python -m proact.<package> <command> -> the YAML holding its defaults
MODULE_COMMANDS = [
    ("proact.runtime", ["check"], "runtime/check"), ("proact.runtime", ["run"], "runtime/run"),
    ("proact.runtime", ["make-session"], "runtime/make_session"),
    ("proact.runtime", ["record-study"], "runtime/record_study"), ("proact.runtime", ["serve"], "runtime/serve"),
    ("proact.runtime", ["analyse"], "analysis/analyse"), ("proact.runtime.receive", [], "runtime/receive"),
    ("proact.bench", ["proactbench"], "bench/proactbench"), ("proact.bench", ["rescore"], "bench/rescore"),
    ("proact.bench", ["import-ratings"], "bench/import_ratings"), ("proact.bench", ["validate"], "bench/validate"),
    ("proact.bench", ["schema"], "bench/schema"), ("proact.bench", ["import-official"], "bench/import_official"),
    ("proact.bench", ["export-official"], "bench/export_official"),
    ("proact.bench", ["score-official"], "bench/score_official"),
    ("proact.eval", ["motion"], "eval/motion"), ("proact.eval", ["seams"], "eval/seams"),
    ("proact.eval", ["speed", "suite=retarget"], "eval/speed_retarget"),
    ("proact.eval", ["speed", "suite=generator"], "eval/speed_generator"),
    ("proact.eval", ["speed", "suite=features"], "eval/speed_features"),
    ("proact.eval", ["speed", "suite=cognitive"], "eval/speed_cognitive"),
    ("proact.analysis", ["kit"], "analysis/kit"), ("proact.analysis", ["analyse"], "analysis/analyse"),
    ("proact.analysis", ["simulate"], "analysis/simulate"), ("proact.analysis.ratings", [], "analysis/ratings"),
    ("proact.demo", [], "demo"), ("proact.demo", ["render"], "demo_render"),
]  # fmt: skip


def _assert_lists_defaults(text: str, name: str) -> None:
    """Every key of ``configs/<name>.yaml`` (bases merged) on its own line with its default."""
    import json

    from proact.cli import load_defaults

    lines = text.splitlines()
    for key, value in load_defaults(name).items():
        want = f"{key}={json.dumps(value, default=str)}"
        assert any(ln.strip().startswith(want) for ln in lines), (name, want, text)


def test_every_module_command_is_listed_here() -> None:
    """A new ``python -m proact.*`` subcommand or config must be added to MODULE_COMMANDS."""
    import importlib

    for pkg in ("proact.runtime", "proact.bench", "proact.analysis"):
        commands = importlib.import_module(f"{pkg}.__main__").COMMANDS
        listed = {args[0] for mod, args, _ in MODULE_COMMANDS if mod == pkg}
        assert set(commands) == listed, (pkg, sorted(commands))
    from proact.eval.__main__ import COMMANDS as EVAL
    from proact.eval.speed import SUITES

    assert {a[0] for m, a, _ in MODULE_COMMANDS if m == "proact.eval"} == set(EVAL)
    assert {
        a[1].split("=")[1] for m, a, _ in MODULE_COMMANDS if m == "proact.eval" and a[0] == "speed"
    } == set(SUITES)


@pytest.mark.parametrize("script", DATA_PREP)
def test_data_prep_help_prints_options_and_defaults(tmp_path: Path, script: str) -> None:
    word = ("--help", "-h", "help")[DATA_PREP.index(script) % 3]
    proc = _script(f"{script}.py", word, cwd=tmp_path)
    assert proc.returncode == 0 and "error" not in proc.stderr.lower(), proc.stderr
    _assert_lists_defaults(proc.stdout, f"data_prep/{script}")


@pytest.mark.parametrize("word", ["--help", "-h", "help"])
def test_help_words_anywhere_on_the_line(tmp_path: Path, word: str) -> None:
    proc = _script("retarget_to_g1.py", "bvh=x.bvh", word, "out=o", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "acc_limit=80.0" in proc.stdout and "rad/s^2 per joint" in proc.stdout  # the YAML's comment
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(("module", "args", "name"), MODULE_COMMANDS)
def test_module_command_help_prints_options_and_defaults(capsys: pytest.CaptureFixture[str], module: str,
                                                         args: list[str], name: str) -> None:  # fmt: skip
    import importlib

    mod = importlib.import_module(module if module.count(".") > 1 or module == "proact.demo"
                                  else f"{module}.__main__")  # fmt: skip
    word = ("--help", "-h", "help")[MODULE_COMMANDS.index((module, args, name)) % 3]
    with pytest.raises(SystemExit) as e:
        mod.main([*args, word])
    assert e.value.code == 0
    _assert_lists_defaults(capsys.readouterr().out, name)


def test_subprocess_help_of_a_module_command(tmp_path: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.run([sys.executable, "-m", "proact.eval", "speed", "suite=retarget", "--help"], cwd=REPO,
                          env=env, capture_output=True, text=True, timeout=120)  # fmt: skip
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr
    _assert_lists_defaults(proc.stdout, "eval/speed_retarget")


# ---- the typed schema OmegaConf enforces (issue 25: one config system, every override typed) ----


def test_every_override_is_typed_by_its_default() -> None:
    from proact.cli import parse_overrides

    defaults = {"alpha": 0.05, "steps": 50, "plots": True, "name": "x", "grp": {"fps": 30, "on": False}}
    # a float setting takes a number (kept as typed: cycle_s=20 stays 20); a string, a switch or
    # a list is refused, naming key and type
    assert parse_overrides(["alpha=1"], defaults)["alpha"] == 1
    for bad in ("x", "true", "[1,2]", ""):
        with pytest.raises(ConfigError, match=r"alpha must be a number \(its default is the float 0.05\)"):
            parse_overrides([f"alpha={bad}"], defaults)
    # an integer setting takes a number, never a switch (True is an int to Python)
    assert parse_overrides(["steps=12.5"], defaults)["steps"] == 12.5
    with pytest.raises(
        ConfigError, match=r"steps must be a number \(its default is the integer 50\), got True"
    ):
        parse_overrides(["steps=true"], defaults)
    with pytest.raises(ConfigError, match=r"steps must be a number .*got \{'a': 1\}"):
        parse_overrides(['steps={"a": 1}'], defaults)
    # the keys of a group are typed too
    with pytest.raises(
        ConfigError, match=r"grp.fps must be a number \(its default is the integer 30\), got 'x'"
    ):
        parse_overrides(["grp.fps=x"], defaults)
    with pytest.raises(ConfigError, match=r"grp.on is a switch: give true or false, got 1"):
        parse_overrides(["grp.on=1"], defaults)
    # a string default stays untyped on purpose: numbers and lists are meant (source_scale=0.01)
    assert parse_overrides(["name=0.01"], defaults)["name"] == 0.01
    assert parse_overrides(["name=[a,b]"], defaults)["name"] == ["a", "b"]


def test_a_number_setting_takes_the_words_its_yaml_offers(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from proact import cli
    from proact.core import constants

    (tmp_path / "grp").mkdir()
    (tmp_path / "grp" / "cmd.yaml").write_text('cycle_s: 4.0   # seconds, or "measured"\nsteps: 5\n')
    monkeypatch.setattr(constants, "CONFIG_DIR", tmp_path)
    assert cli.parse_command(["cycle_s=measured"], "grp/cmd")["cycle_s"] == "measured"
    assert cli.parse_command(["cycle_s=2.5"], "grp/cmd")["cycle_s"] == 2.5
    with pytest.raises(
        ConfigError,
        match=r"cycle_s must be a number or 'measured' \(its default is the float 4.0\), "
        r"got 'measure'",
    ):
        cli.parse_command(["cycle_s=measure"], "grp/cmd")
    with pytest.raises(
        ConfigError, match=r"steps must be a number \(its default is the integer 5\), got 'measured'"
    ):
        cli.parse_command(["steps=measured"], "grp/cmd")


def test_command_line_may_name_a_core_constant() -> None:
    from proact.cli import parse_overrides
    from proact.core.constants import DEFAULT_OVERLAP

    assert parse_overrides(["steps=${core:DEFAULT_OVERLAP}"], {"steps": 50}) == {"steps": DEFAULT_OVERLAP}
    with pytest.raises(ConfigError, match=r"the command line: steps: \$\{core:NOPE\} names no constant"):
        parse_overrides(["steps=${core:NOPE}"], {"steps": 50})


def test_one_core_resolver_for_the_cli_and_training() -> None:
    from omegaconf import OmegaConf

    from proact.cli import load_defaults
    from proact.training import resolvers
    from proact.training.resolvers import resolve_config

    resolvers.register_resolvers()
    assert not hasattr(resolvers, "core")  # no second definition of the resolver
    # a training config's reference and a CLI default's are read by the same function
    assert (
        resolve_config(OmegaConf.create({"w": "${core:DEFAULT_WINDOW}"})).w
        == load_defaults("eval/motion")["window"]
    )
    with pytest.raises(ConfigError, match=r"\$\{core:NOPE\} names no constant of proact.core.constants"):
        resolve_config(OmegaConf.create({"w": "${core:NOPE}"}))
