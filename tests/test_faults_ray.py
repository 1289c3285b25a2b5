"""Ray faults: an address that does not answer, a stale cluster, a worker node lost mid-sweep.

The cluster test starts a real two-node Ray cluster on this machine with ``ray start`` (a head and
a second node), on free non-default ports and in a temporary directory of its own, so that it
cannot meet any other Ray on the machine; it kills only the processes it started (their process
groups) and never runs ``ray stop``. docs/FAILURES.md gives the commands for a real multi-machine
cluster.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from baselines.cli import main
from baselines.reproduction import runs
from baselines.sweep import store

ray = pytest.importorskip("ray")

ROOT = Path(__file__).resolve().parents[1]
# Runs of 6,000 games, long enough that the sweep is still running when the test kills a node
# after its first stored run (with 600, a fast machine finished all 8 within one poll).
FLAGS = [
    "--seeds", "4", "--set", "experiment=fig2", "--set", "num_games=6000", "--set", "num_samples=10",
    "--grid", "execution_noise=0.0,0.1", "--name", "cluster", "--no-progress",
]  # fmt: skip
TOTAL = 8


def environment() -> dict[str, str]:
    return {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), *sys.path]),
        "RAY_USAGE_STATS_ENABLED": "0",
    }


def cli(*argv: str, timeout: float = 600) -> subprocess.CompletedProcess:
    """Run ``imitation-game`` in a fresh interpreter (Ray must not start in the test process)."""
    return subprocess.run(
        [sys.executable, "-m", "baselines.cli", *argv],
        cwd=ROOT, env=environment(), capture_output=True, text=True, timeout=timeout,
    )  # fmt: skip


def closed_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_an_address_that_refuses_fails_at_once_in_one_line(tmp_path):
    start = time.monotonic()
    done = cli("sweep", "--out", str(tmp_path), "--backend", "ray", "--address",
               f"127.0.0.1:{closed_port()}", *FLAGS, timeout=120)  # fmt: skip
    assert time.monotonic() - start < 60
    assert done.returncode == 1, done.stderr
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr
    assert "cannot reach the Ray cluster" in lines[0]
    assert "Connection refused" in lines[0]


@pytest.mark.slow
def test_an_address_that_accepts_but_is_no_cluster_times_out_in_one_error_line(tmp_path):
    """It used to retry for ever ("Failed to connect to GCS ..." every 30 s)."""
    with socket.socket() as listener:
        listener.bind(("127.0.0.1", 0))
        listener.listen()
        address = f"127.0.0.1:{listener.getsockname()[1]}"
        script = (
            "import sys; from baselines.sweep import backends; backends.RAY_CONNECT_TIMEOUT = 5; "
            "from baselines.cli import main; sys.exit(main(sys.argv[1:]))"
        )
        start = time.monotonic()
        done = subprocess.run(
            [sys.executable, "-c", script, "sweep", "--out", str(tmp_path), "--backend", "ray",
             "--address", address, *FLAGS],
            cwd=ROOT, env=environment(), capture_output=True, text=True, timeout=120,
        )  # fmt: skip
    assert time.monotonic() - start < 60
    assert done.returncode == 1, done.stderr
    errors = [line for line in done.stderr.splitlines() if "error:" in line]
    assert len(errors) == 1, done.stderr
    assert "no Ray cluster answered" in errors[0]
    assert "Traceback" not in done.stderr


@pytest.mark.slow
def test_without_an_address_a_stale_cluster_is_ignored_and_a_local_ray_starts(tmp_path):
    """A crashed ``ray start`` leaves its address behind (RAY_ADDRESS here): it must not be used."""
    flags = ["--seeds", "1", "--set", "experiment=fig2", "--set", "num_games=100", "--no-progress"]
    env = {**environment(), "RAY_ADDRESS": f"127.0.0.1:{closed_port()}"}
    done = subprocess.run(
        [sys.executable, "-m", "baselines.cli", "sweep", "--out", str(tmp_path), "--backend",
         "ray", *flags],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "1/1 runs stored" in done.stdout


# -- the two-node cluster ------------------------------------------------------------------------


def free_ports(count: int) -> list[int]:
    probes = [socket.socket() for _ in range(count)]
    try:
        for probe in probes:
            probe.bind(("127.0.0.1", 0))
        return [probe.getsockname()[1] for probe in probes]
    finally:
        for probe in probes:
            probe.close()


def node_options(ports: list[int]) -> list[str]:
    """The options every node needs to stay off Ray's default ports (and off each other's)."""
    return [
        "--node-ip-address=127.0.0.1", "--num-cpus=1", "--object-store-memory=100000000",
        "--disable-usage-stats", "--block", f"--node-manager-port={ports[0]}",
        f"--object-manager-port={ports[1]}", f"--dashboard-agent-listen-port={ports[2]}",
        f"--dashboard-agent-grpc-port={ports[3]}", f"--runtime-env-agent-port={ports[4]}",
        f"--metrics-export-port={ports[5]}", f"--min-worker-port={ports[6]}",
        f"--max-worker-port={ports[6] + 40}",
    ]  # fmt: skip


def start_node(arguments: list[str], log: Path) -> subprocess.Popen:
    ray_script = Path(sys.executable).with_name("ray")
    with open(log, "w") as handle:
        return subprocess.Popen(
            [str(ray_script), "start", *arguments], env=environment(), start_new_session=True,
            stdout=handle, stderr=subprocess.STDOUT,
        )  # fmt: skip


def kill_group(process: subprocess.Popen) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.killpg(process.pid, signal.SIGKILL)
    with contextlib.suppress(subprocess.TimeoutExpired):
        process.wait(timeout=30)


def wait_for(condition, what: str, timeout: float = 300) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.5)


def alive_nodes(address: str) -> int:
    script = (
        f"import ray; ray.init(address={address!r}, log_to_driver=False, logging_level='ERROR'); "
        "print(sum(node['Alive'] for node in ray.nodes()))"
    )
    done = subprocess.run(
        [sys.executable, "-c", script], env=environment(), capture_output=True, text=True,
        timeout=120,
    )  # fmt: skip
    return int(done.stdout.strip().splitlines()[-1]) if done.returncode == 0 else 0


@pytest.fixture
def cluster() -> Iterator[tuple[str, subprocess.Popen]]:
    """A head and a second node; yields (address, the second node's process). Always torn down."""
    temp = Path(tempfile.mkdtemp(prefix="ray-", dir="/tmp"))  # short: Ray's socket paths
    ports = free_ports(16)
    address = f"127.0.0.1:{ports[0]}"
    head = start_node(
        ["--head", f"--port={ports[0]}", f"--temp-dir={temp}", "--include-dashboard=false",
         f"--ray-client-server-port={ports[1]}", *node_options(ports[2:9])],
        temp / "head.log",
    )  # fmt: skip
    nodes = [head]
    try:
        wait_for(lambda: _accepts(ports[0]), "the head node")
        worker = start_node([f"--address={address}", *node_options(ports[9:16])], temp / "node.log")
        nodes.append(worker)
        wait_for(lambda: alive_nodes(address) == 2, "the second node", timeout=300)
        yield address, worker
    finally:
        for node in reversed(nodes):
            kill_group(node)
        shutil.rmtree(temp, ignore_errors=True)


def _accepts(port: int) -> bool:
    try:
        socket.create_connection(("127.0.0.1", port), timeout=1).close()
    except OSError:
        return False
    return True


def rows_by_key(directory: Path) -> dict[str, list[dict]]:
    records = store.RunStore(directory, runs.ROW_SCHEMA).records()
    return {record["key"]: record["rows"] for record in records}


@pytest.mark.slow
def test_a_sweep_on_a_two_node_cluster_survives_losing_a_node(cluster, tmp_path, capsys):
    address, worker = cluster
    reference = tmp_path / "local"
    assert main(["sweep", "--out", str(reference), "--backend", "serial", *FLAGS]) == 0
    out = tmp_path / "cluster"
    command = [sys.executable, "-m", "baselines.cli", "sweep", "--out", str(out), "--backend",
               "ray", "--address", address, "--jobs", "2", *FLAGS]  # fmt: skip
    sweep = subprocess.Popen(
        command, cwd=ROOT, env=environment(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True, start_new_session=True,
    )  # fmt: skip
    try:
        runs_directory = out / "runs"
        wait_for(
            lambda: (
                (runs_directory.is_dir() and any(runs_directory.glob("*.json")))
                or sweep.poll() is not None
            ),
            "the first run on the cluster",
            timeout=300,
        )
        assert sweep.poll() is None, sweep.stderr.read()
        kill_group(worker)  # the second node dies mid-sweep, its tasks with it
        stored_before = len(list(runs_directory.glob("*.json")))
        _, stderr = sweep.communicate(timeout=600)
    finally:
        kill_group(sweep)
    assert stored_before < TOTAL, "the node was killed after the sweep ended"
    assert "Traceback" not in stderr, stderr
    if sweep.returncode != 0:  # Ray gave up on a lost task: the resume replays it
        assert sweep.returncode == 1, stderr
        again = subprocess.run(
            command, cwd=ROOT, env=environment(), capture_output=True, text=True, timeout=600
        )
        assert again.returncode == 0, again.stderr
    stored = [p for p in (out / "runs").glob("*.json") if not p.name.startswith(".tmp-")]
    assert len(stored) == TOTAL
    assert rows_by_key(out) == rows_by_key(reference)
