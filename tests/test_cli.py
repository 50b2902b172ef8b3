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

REPO = Path(__file__).resolve().parents[1]


def _script(name: str, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run([sys.executable, str(REPO / "data_prep" / name), *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=120)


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
