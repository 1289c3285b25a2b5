"""Sweeps run as processes of their own, and live processes read from Linux's /proc, for the tests
that kill sweeps and check what is left."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@contextlib.contextmanager
def sweep_process(arguments: list[str]) -> Iterator[subprocess.Popen]:
    """Run ``imitation-game sweep ARGUMENTS`` (this tree's code) in a session of its own.

    Yields the driver's ``Popen`` (stderr piped, stdout discarded); on exit kills the whole
    session (driver and workers) with SIGKILL, reaps the driver and closes its stderr.
    """
    command = [sys.executable, "-m", "baselines.cli", "sweep", *arguments]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), *sys.path])}
    process = subprocess.Popen(
        command, cwd=ROOT, env=env, start_new_session=True,
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
    )  # fmt: skip
    try:
        yield process
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)
        process.wait()
        assert process.stderr is not None
        process.stderr.close()


def _live() -> Iterator[tuple[int, list[str], Path]]:
    """Yield (pid, the stat fields after the command name, /proc/PID) of every non-zombie process."""
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:  # the process ended while we looked
            continue
        if fields[0] != "Z":
            yield int(stat.parent.name), fields, stat.parent


def live_members(group: int) -> list[int]:
    """Return the live (not zombie) processes of a process group ([] where there is no /proc)."""
    return [pid for pid, fields, _ in _live() if int(fields[2]) == group]


def children(pid: int) -> list[int]:
    """Return the live child processes of ``pid`` that are sweep workers (multiprocessing spawn)."""
    found = []
    for child, fields, directory in _live():
        if int(fields[1]) != pid:
            continue
        try:
            command = (directory / "cmdline").read_bytes()
        except OSError:
            continue
        if b"spawn_main" in command:
            found.append(child)
    return found
