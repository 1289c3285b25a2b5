"""Fault injection for sweeps: kills, interrupts and a full disk at random moments, then resume.

Every scenario interrupts a real ``imitation-game sweep`` (``--jobs 2``, local workers) at a random
moment once it has started (a random number of finished runs, then a random delay; ``FAULT_SEED``
picks them, 0 by default), resumes it with the same command line, and checks that the stored runs
equal those of an uninterrupted sweep, with no duplicates and no temporary files. The full disk is
a small tmpfs when this process may mount one (root on Linux), else an ``ENOSPC`` raised at the
write.
"""

from __future__ import annotations

import contextlib
import errno
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from processes import children, live_members, sweep_process

from baselines.cli import main
from baselines.reproduction import runs
from baselines.sweep import store

ROOT = Path(__file__).resolve().parents[1]
FLAGS = [
    "--seeds", "3", "--set", "experiment=fig2", "--set", "num_games=100", "--set", "num_samples=10",
    "--grid", "execution_noise=0.0,0.1", "--name", "faults",
]  # fmt: skip
TOTAL = 6
RANDOM = random.Random(int(os.environ.get("FAULT_SEED", "0")))


def rows_by_key(directory: Path) -> dict[str, list[dict]]:
    return {
        record["key"]: record["rows"]
        for record in store.RunStore(directory, runs.ROW_SCHEMA).records()
    }


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> dict[str, list[dict]]:
    """The uninterrupted sweep, played serially in this process."""
    directory = tmp_path_factory.mktemp("reference")
    assert (
        main(["sweep", "--out", str(directory), "--backend", "serial", "--no-progress", *FLAGS])
        == 0
    )
    result = rows_by_key(directory)
    assert len(result) == TOTAL
    return result


def stored(directory: Path) -> list[Path]:
    runs_directory = directory / "runs"
    if not runs_directory.is_dir():
        return []
    return [p for p in runs_directory.glob("*.json") if not p.name.startswith(".tmp-")]


def temporary_files(directory: Path) -> list[Path]:
    return list(directory.rglob(".tmp-*"))


def faults_sweep(out: Path) -> contextlib.AbstractContextManager[subprocess.Popen]:
    """The faults sweep (``FLAGS``) in a process of its own, two workers, writing to ``out``."""
    return sweep_process(["--out", str(out), "--jobs", "2", "--no-progress", *FLAGS])


def random_moment(process: subprocess.Popen, out: Path) -> bool:
    """Wait for a random number of stored runs and a random delay; False if the sweep ended first.

    The moments start once the sweep has begun (its spec is stored): before that the interpreter is
    still importing, nothing is written, and a Ctrl-C there is Python's own (see docs/FAILURES.md).
    """
    finished, delay = RANDOM.randrange(TOTAL), RANDOM.uniform(0.0, 0.3)
    deadline = time.monotonic() + 120
    while not (out / "sweep.json").exists() or len(stored(out)) < finished:
        if process.poll() is not None:
            return False
        assert time.monotonic() < deadline, "the sweep stalled"
        time.sleep(0.01)
    time.sleep(delay)
    return process.poll() is None


def wait_until_gone(group: int) -> None:
    for _ in range(200):  # the workers poll for their driver twice a second
        if not live_members(group):
            return
        time.sleep(0.05)
    pytest.fail(f"processes {live_members(group)} outlived the sweep")


def resume_and_compare(out: Path, reference, capsys) -> None:
    """Resume with the same command line (serially, in this process) and compare with reference."""
    capsys.readouterr()
    assert main(["sweep", "--out", str(out), "--backend", "serial", "--no-progress", *FLAGS]) == 0
    assert "Traceback" not in capsys.readouterr().err
    files = stored(out)
    assert len(files) == TOTAL  # one file per run: no duplicates, none missing
    assert rows_by_key(out) == reference
    assert temporary_files(out) == []
    assert not any((out / "failed").iterdir())


@pytest.mark.slow
@pytest.mark.parametrize("fault", ["kill worker", "kill driver", "kill group", "SIGINT", "SIGTERM"])
def test_a_sweep_interrupted_at_a_random_moment_resumes_to_the_same_runs(
    fault, reference, tmp_path, capsys
):
    out = tmp_path / "sweep"
    with faults_sweep(out) as process:
        if random_moment(process, out):
            if fault == "kill worker":
                workers = []
                while not workers and process.poll() is None:
                    workers = children(process.pid)
                    time.sleep(0.01)
                if workers:
                    os.kill(RANDOM.choice(workers), signal.SIGKILL)
            elif fault == "kill driver":
                os.kill(process.pid, signal.SIGKILL)
            elif fault == "kill group":
                os.killpg(process.pid, signal.SIGKILL)
            elif fault == "SIGINT":  # Ctrl-C reaches the whole foreground process group
                os.killpg(process.pid, signal.SIGINT)
            else:
                os.kill(process.pid, signal.SIGTERM)
        status = process.wait(timeout=180)
        error = process.stderr.read().decode()
        wait_until_gone(process.pid)
    assert "Traceback" not in error, error
    lines = error.splitlines()
    if fault in ("SIGINT", "SIGTERM") and status != 0:
        assert status == (130 if fault == "SIGINT" else 143), error
        assert len(lines) == 1, error
        assert "the same command resumes" in lines[0]
    elif fault == "kill worker" and status != 0:
        assert status == 1, error
        assert len(lines) == 1, error
        assert "1 run(s) failed" in lines[0]  # only the killed worker's run
    resume_and_compare(out, reference, capsys)


def _mount_tmpfs(path: Path, size: str) -> bool:
    if sys.platform != "linux" or os.geteuid() != 0 or shutil.which("mount") is None:
        return False
    path.mkdir(parents=True, exist_ok=True)
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)], capture_output=True
    )
    return done.returncode == 0


@pytest.fixture
def small_disk(tmp_path) -> Iterator[Path | None]:
    """A 64 KiB tmpfs (None if none can be mounted here)."""
    path = tmp_path / "disk"
    if not _mount_tmpfs(path, "64k"):
        yield None
        return
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], check=False)


def test_a_full_disk_fails_the_sweep_in_one_line_and_resume_completes_it(
    reference, small_disk, tmp_path, capsys, monkeypatch
):
    command = ["sweep", "--backend", "serial", "--no-progress", *FLAGS]
    if small_disk is not None:
        out = small_disk / "sweep"
        filler = small_disk / "filler"
        # leave room for the spec and about two records
        filler.write_bytes(b"\0" * (64 * 1024 - 12 * 1024))
    else:  # no tmpfs: the disk fills up at the third write
        out = tmp_path / "sweep"
        writes = []
        real = store.os.fsync

        def fsync(fd):
            writes.append(fd)
            if len(writes) >= 3:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            real(fd)

        monkeypatch.setattr(store.os, "fsync", fsync)
    status = main([*command, "--out", str(out)])
    error = capsys.readouterr().err
    assert status == 1
    assert len(error.splitlines()) == 1, error
    assert "No space left on device" in error
    assert temporary_files(out) == []  # the failed write cleaned up after itself
    assert len(stored(out)) < TOTAL
    # the user frees some space and runs the same command again
    if small_disk is not None:
        filler.unlink()
    else:
        monkeypatch.undo()
    resume_and_compare(out, reference, capsys)
