"""Regression tests of the hardening audit: every CLI failure is one line on stderr, never a traceback."""

from __future__ import annotations

import errno
import os
import subprocess
import sys
from pathlib import Path

import pytest

from baselines import cli
from baselines.sweep import store

SWEEP = ["--seeds", "1", "--set", "experiment=fig2", "--set", "num_games=100", "--no-progress"]


def run_cli(argv, capsys) -> tuple[int, list[str]]:
    status = cli.main(argv)
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return status, err.splitlines()


def one_error(argv, capsys, status: int, *fragments: str) -> str:
    got, lines = run_cli(argv, capsys)
    assert got == status, lines
    assert len(lines) == 1, lines
    assert lines[0].startswith("imitation-game")
    assert "error:" in lines[0]
    for fragment in fragments:
        assert fragment in lines[0]
    return lines[0]


@pytest.fixture
def a_file(tmp_path) -> Path:
    path = tmp_path / "a_file"
    path.write_text("not a directory")
    return path


@pytest.mark.parametrize(
    "command",
    [
        ["reproduce", "--quick", "--no-progress"],
        ["sweep", *SWEEP],
        ["sweep", "--dry-run", *SWEEP],
    ],
)
def test_out_that_is_a_file_is_bad_input(command, a_file, capsys):
    one_error([*command, "--out", str(a_file)], capsys, 2, "not a directory")


@pytest.mark.parametrize("command", [["reproduce", "--quick"], ["sweep", *SWEEP]])
def test_out_that_cannot_be_created_is_bad_input(command, capsys):
    one_error([*command, "--out", "/proc/no/such/place"], capsys, 2, "cannot create")


@pytest.mark.parametrize("command", [["reproduce", "--quick"], ["sweep", *SWEEP]])
def test_out_that_is_empty_is_refused_not_the_current_directory(command, tmp_path, capsys):
    os.chdir(tmp_path)
    one_error([*command, "--out", ""], capsys, 2, "empty path")
    assert list(tmp_path.iterdir()) == []


def test_out_without_permission_is_bad_input(tmp_path, capsys, monkeypatch):
    def refuse(self, *args, **kwargs):
        raise PermissionError(errno.EACCES, "Permission denied", str(self))

    monkeypatch.setattr(Path, "mkdir", refuse)
    one_error(["sweep", *SWEEP, "--out", str(tmp_path / "x")], capsys, 2, "Permission denied")


def test_report_of_a_file_or_into_a_file_is_bad_input(a_file, tmp_path, capsys):
    one_error(["sweep-report", str(a_file)], capsys, 2, "not a directory")
    one_error(["sweep-report", str(tmp_path), "--out", str(a_file)], capsys, 2, "not a directory")
    one_error(["sweep-report", str(tmp_path)], capsys, 2, "no finished runs")


def test_a_full_disk_is_a_run_failure_in_one_line(tmp_path, capsys, monkeypatch):
    def full(path, text):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    monkeypatch.setattr(store, "atomic_write_text", full)
    line = one_error(["sweep", *SWEEP, "--out", str(tmp_path)], capsys, 1, "No space left")
    assert "sweep.json" in line


def test_sweep_without_a_spec_says_how_to_give_one(tmp_path, capsys):
    line = one_error(["sweep", "--out", str(tmp_path / "d")], capsys, 2, "SPEC.toml", "--seeds")
    assert "sweep.seeds" not in line
    assert not (tmp_path / "d").exists()


def test_usage_errors_are_one_line_with_status_2(capsys):
    one_error(["reproduce", "--runs", "x"], capsys, 2, "--runs", "--help")
    one_error(["frobnicate"], capsys, 2, "invalid choice")
    one_error([], capsys, 2, "required")


def test_interrupt_is_one_line_with_status_130(tmp_path, capsys, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "run_sweep", interrupted)
    got, lines = run_cli(["sweep", *SWEEP, "--out", str(tmp_path)], capsys)
    assert got == 130
    assert len(lines) == 1
    assert "interrupted" in lines[0]


# The console script with an exit hook that, once the command has returned, sends the process
# SIGTERM and SIGINT: what a signal during the interpreter's exit does.
_SIGNALLED_AT_EXIT = """
import atexit, os, signal, sys
def signal_itself():
    os.kill(os.getpid(), signal.SIGTERM)
    os.kill(os.getpid(), signal.SIGINT)
    print("exited after both signals")
atexit.register(signal_itself)
sys.argv = ["imitation-game", *sys.argv[1:]]
from baselines.cli import run
run()
"""


def test_the_console_script_keeps_its_status_when_signalled_while_it_exits(tmp_path):
    # A sweep's driver ends with the interpreter's exit, about half a second once numba's kernels
    # are loaded; SIGTERM or Ctrl-C there must not turn a finished command into a death by signal.
    command = [sys.executable, "-c", _SIGNALLED_AT_EXIT, "sweep", "--dry-run", *SWEEP]
    done = subprocess.run(
        [*command, "--out", str(tmp_path / "sweep")], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert "exited after both signals" in done.stdout
    assert "Traceback" not in done.stderr


@pytest.mark.parametrize(
    ("error", "status"),
    [
        (OSError(errno.EIO, "Input/output error"), 1),
        (RuntimeError("the cluster is gone"), 1),
        (ValueError("a bad value"), 2),
        (ZeroDivisionError("a bug"), 1),
    ],
)
def test_any_error_is_one_line_and_debug_shows_the_traceback(
    error, status, tmp_path, capsys, monkeypatch
):
    def fail(*args, **kwargs):
        raise error

    monkeypatch.setattr(cli, "reproduce", fail)
    argv = ["reproduce", "--out", str(tmp_path), "--no-progress"]
    line = one_error(argv, capsys, status)
    if isinstance(error, ZeroDivisionError):
        assert "--debug" in line
    for position in (["--debug", *argv], [*argv, "--debug"]):
        with pytest.raises(type(error)):
            cli.main(position)


def test_an_invalid_record_warning_is_one_line(tmp_path, capsys):
    assert cli.main(["sweep", *SWEEP, "--out", str(tmp_path)]) == 0
    record = next((tmp_path / "runs").glob("*.json"))
    record.write_text('{"rows": []}')
    capsys.readouterr()
    status, lines = run_cli(["sweep", *SWEEP, "--out", str(tmp_path)], capsys)
    assert status == 0
    assert len(lines) == 1
    assert lines[0].startswith("imitation-game sweep: warning:")
    assert "invalid" in lines[0]
    assert (tmp_path / "invalid" / record.name).exists()


@pytest.mark.parametrize(
    ("assignment", "name"),
    [("num_agents=100000", "num_agents"), ("num_samples=100000", "num_samples")],
)
def test_a_sweep_of_sizes_beyond_the_limits_is_refused_before_it_runs(
    assignment, name, tmp_path, capsys
):
    """A spec with num_agents=100000 used to run for ever."""
    argv = ["sweep", *SWEEP, "--set", assignment, "--out", str(tmp_path / "d")]
    one_error(argv, capsys, 2, name, "1000" if name == "num_agents" else "2000")
    assert not (tmp_path / "d").exists()
