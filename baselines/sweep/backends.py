"""Where a sweep's runs are played (local processes, Ray tasks, or in-process) and the sweep's driver.

:func:`play_runs` is the driver: it takes the directory's lock, cleans what a killed sweep left,
skips the runs that are already stored, hands the others to a backend, and stores each finished
run at once (:class:`~baselines.sweep.store.RunStore`, one atomic file per run), showing a progress
bar (tqdm, on stderr) with the runs done, running and left. Workers only compute: they return the
rows to the driver, which alone writes, so a Ray cluster needs no shared filesystem.
:func:`run_sweep` plays a spec's runs (and stores the spec); ``imitation-game reproduce``
(:mod:`baselines.reproduction.runner`) hands :func:`play_runs` its own runs, with its own seeds.

Backends (:data:`BACKENDS`)
---------------------------
* ``"local"`` (default): a :class:`concurrent.futures.ProcessPoolExecutor` with the ``spawn``
  start method (fresh interpreters: no state inherited from the driver) and ``jobs`` workers
  (default: every core this process may use). Workers exit when the driver dies, so a ``kill -9``
  of the driver leaves no orphans computing.
* ``"ray"``: one Ray task per run (``num_cpus=1``), on the cluster at ``address`` (``None``: the
  already initialised Ray, else a fresh local one with every core, never a cluster found by Ray's
  auto-detection; ``"HOST:PORT"``: that cluster, refused with a RuntimeError if it does not answer
  within :data:`RAY_CONNECT_TIMEOUT` seconds; ``"auto"``: the running cluster, same timeout).
  ``ray`` is imported only here (the ``ray`` extra). The cluster's workers must have this package
  installed. A run that raises is recorded as failed, never replayed by Ray; a run whose worker or
  node died is replayed by Ray up to :data:`RAY_TASK_RETRIES` times, then recorded as failed.
* ``"serial"``: in the driver's process, one run after another (debugging, tests).

At most ``jobs`` runs are in flight at once (so a killed sweep loses at most ``jobs`` runs of work),
and results never depend on the backend or on ``jobs``: the run function gets the run's parameters
and seed (:class:`~baselines.sweep.spec.Run`; in a sweep the seed is derived from the key,
:mod:`baselines.sweep.spec`) and nothing else.

Progress within a run: a run function may call :func:`report_progress` (e.g. once per block of
games); the driver's bar moves by those units while the run plays (``local`` and ``serial``; on
``ray`` the bar moves when a run finishes). ``warm_up``, if given to :func:`play_runs`, is called
once in the driver before any worker starts (e.g. to compile numba's kernels into its on-disk
cache, so that the workers load them instead of each compiling them).

A run that raises is recorded in ``failed/`` with its traceback and the sweep goes on; run the sweep
again to retry the failures. A local worker process that dies (e.g. killed for memory) fails the
one run it was playing; the runs of the other workers go on, and a new worker takes its place (a
worker with no run left exits at once). On
Ray the runs of a lost worker or node are replayed elsewhere (see above). An interrupted driver
(Ctrl-C, SIGTERM, a kill) keeps every run stored so far; the workers stop (local ones ignore
Ctrl-C and exit with the driver), and the same command resumes.
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import sys
import threading
import time
import traceback
from collections.abc import Callable, Container, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from baselines.sweep.spec import Run, SweepSpec
from baselines.sweep.store import KeyFunction, RowSchema, RunStore, package_version
from imitation_env.checks import is_integer

__all__ = [
    "BACKENDS",
    "RAY_CONNECT_TIMEOUT",
    "RAY_TASK_RETRIES",
    "Outcome",
    "RunFunction",
    "SweepSummary",
    "default_jobs",
    "play_runs",
    "report_progress",
    "run_sweep",
    "start_without_sigint",
]

RunFunction = Callable[[Mapping[str, Any], int], list[dict[str, Any]]]
RAY_CONNECT_TIMEOUT = 60.0
"""Seconds the ray backend waits for the cluster at ``address`` before giving up (RuntimeError)."""
RAY_TASK_RETRIES = 2
"""How often Ray replays a run whose worker or node died (never one that raised)."""
BACKENDS = ("local", "ray", "serial")
# one thread per worker: the runs are the parallelism (BLAS or numba threads would oversubscribe)
_THREAD_VARIABLES = (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "NUMBA_NUM_THREADS",
)


# Where report_progress sends (run key, units) in this process: the driver's callback (serial
# backend) or a worker's queue to the driver (local backend); None elsewhere (then a no-op).
_progress_sink: Callable[[tuple[str, int]], None] | None = None
_playing: str = ""  # the key of the run this process plays


def report_progress(units: int) -> None:
    """Tell the driver that the run playing in this process has done ``units`` more of its size.

    For the progress bar only (e.g. ``100`` after each block of 100 games, when the run's size is
    its number of games); a no-op outside a sweep. Never changes a result.
    """
    if _progress_sink is not None:
        _progress_sink((_playing, int(units)))


def default_jobs() -> int:
    """Return the number of cores this process may run on (at least 1)."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


@dataclass(frozen=True)
class Outcome:
    """What a worker returns for one run: the rows, or the error."""

    key: str
    rows: list[dict[str, Any]] | None
    elapsed: float
    host: str
    error: str | None = None


def execute(function: RunFunction, key: str, parameters: Mapping[str, Any], seed: int) -> Outcome:
    """Play one run in this process; return its Outcome (errors are caught and returned)."""
    global _playing
    _playing = key
    start = time.perf_counter()
    host = socket.gethostname()
    try:
        rows = function(dict(parameters), int(seed))
        if not isinstance(rows, list) or not all(isinstance(row, Mapping) for row in rows):
            raise TypeError(
                f"a run function must return a list of dicts, got {type(rows).__name__}"
            )
        rows = [dict(row) for row in rows]
    except Exception:
        return Outcome(key, None, time.perf_counter() - start, host, traceback.format_exc())
    return Outcome(key, rows, time.perf_counter() - start, host)


def _exit_with_parent(parent: int) -> None:
    while True:
        time.sleep(0.5)
        if os.getppid() != parent:
            os._exit(1)  # the driver is gone (killed): nobody would store this worker's result


def _init_worker(parent: int) -> None:
    for name in _THREAD_VARIABLES:
        # numba may be imported already (spawn re-imports the driver's main module, e.g.
        # baselines.cli): it has read NUMBA_NUM_THREADS, and a changed value would make its next
        # compilation raise. Its runs limit themselves to one thread (run_once) all the same.
        if name != "NUMBA_NUM_THREADS" or "numba" not in sys.modules:
            os.environ.setdefault(name, "1")
    # Ctrl-C reaches the whole process group: the driver alone handles it (and stops the workers)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_exit_with_parent, args=(parent,), daemon=True).start()


def start_without_sigint(process: Any) -> None:
    """Start ``process`` ignoring SIGINT from its first instruction on.

    A Ctrl-C reaches the whole process group: a worker still importing (before
    :func:`_init_worker` runs) would print a KeyboardInterrupt traceback of its imports. An
    ignored signal stays ignored across the spawn's exec (a blocked mask does not: the spawn
    resets it), and Python leaves an ignored SIGINT alone at start-up. The driver's main thread
    blocks SIGINT meanwhile, so a Ctrl-C sent to it during the start stays pending (Linux keeps a
    blocked signal even while it is ignored) and is delivered once the handler is back; one that
    the kernel hands to another thread of the driver (e.g. tqdm's monitor) during those few
    instants is lost, and a second Ctrl-C stops the sweep.
    """
    if threading.current_thread() is not threading.main_thread() or not hasattr(
        signal, "pthread_sigmask"
    ):  # signal handlers can only be set from the main thread; no masks on Windows
        process.start()
        return
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        handler = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            process.start()
        finally:
            signal.signal(signal.SIGINT, handler)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)


# -- backends: each yields ("started", run) and ("finished", run, outcome) events --------------


def _serial(
    runs: Sequence[Run], function: RunFunction, jobs: int | None, address: str | None,
    on_progress: Callable[[str, int], None],
):  # fmt: skip
    global _progress_sink
    for run in runs:
        yield ("started", run)
        previous, _progress_sink = _progress_sink, lambda item: on_progress(*item)
        try:
            outcome = execute(function, run.key, run.parameters, run.run_seed)
        finally:
            _progress_sink = previous
        yield ("finished", run, outcome)


def _worker(connection: Any, parent: int) -> None:
    """A local worker's loop: receive a run, send back its progress and Outcome, until told to stop.

    Messages to the driver: ``("progress", key, units)`` while a run plays, then its Outcome.
    """
    global _progress_sink
    _init_worker(parent)

    def send_progress(item: tuple[str, int]) -> None:
        connection.send(("progress", *item))

    _progress_sink = send_progress
    while True:
        try:
            task = connection.recv()
            if task is None:
                break
            connection.send(execute(*task))
        except (EOFError, OSError):  # the driver is gone: nobody would store the result
            break
    # Everything this process made went to the driver, which waits for it to exit: skip the
    # interpreter's teardown, which is slow once numba's kernels are loaded.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


def _local(
    runs: Sequence[Run], function: RunFunction, jobs: int | None, address: str | None,
    on_progress: Callable[[str, int], None],
):  # fmt: skip
    # One pipe per worker rather than a ProcessPoolExecutor: when a worker dies, its pipe reports
    # end-of-file, so exactly the run it was playing fails; an executor's pool breaks as a whole
    # and fails every run in flight.
    jobs = default_jobs() if jobs is None else jobs
    import multiprocessing
    from multiprocessing.connection import Connection, wait

    context = multiprocessing.get_context("spawn")
    queue = list(reversed(runs))
    workers: list[Any] = []  # processes, to stop them all at the end
    idle: list[tuple[Any, Any]] = []  # (connection, process)
    busy: dict[Any, tuple[Any, Run]] = {}  # connection -> (process, run)

    def spawn() -> None:
        here, there = context.Pipe()
        process = context.Process(target=_worker, args=(there, os.getpid()), daemon=True)
        start_without_sigint(process)
        there.close()  # only the worker holds its end now: its death is end-of-file here
        workers.append(process)
        idle.append((here, process))

    try:
        for _ in range(min(jobs, len(queue))):
            spawn()
        while queue or busy:
            while queue and idle:
                connection, process = idle.pop()
                run = queue[-1]
                try:
                    connection.send((function, run.key, run.parameters, run.run_seed))
                except OSError:  # it died while idle: no run lost, a new worker takes its place
                    connection.close()
                    process.join(timeout=5)
                    spawn()
                    continue
                queue.pop()
                busy[connection] = (process, run)
                yield ("started", run)
            for connection in wait(list(busy)):
                if not isinstance(connection, Connection):  # only the workers' pipes are waited on
                    raise TypeError(f"unexpected object ready: {connection!r}")
                process, run = busy[connection]
                try:
                    message = connection.recv()
                except (EOFError, OSError):
                    del busy[connection]
                    connection.close()
                    process.join(timeout=5)
                    outcome = Outcome(
                        run.key, None, 0.0, socket.gethostname(),
                        f"a worker process died while playing this run (pid {process.pid}, exit "
                        f"code {process.exitcode}: killed? out of memory?)",
                    )  # fmt: skip
                    if queue:
                        spawn()
                else:
                    if isinstance(message, tuple):  # ("progress", key, units): still playing
                        on_progress(message[1], message[2])
                        continue
                    del busy[connection]
                    if queue:
                        idle.append((connection, process))
                    else:  # nothing left for it: let it exit while the others finish
                        with contextlib.suppress(OSError):
                            connection.send(None)
                        connection.close()
                    outcome = message
                yield ("finished", run, outcome)
    finally:
        for process, _ in busy.values():  # interrupted mid-run: its result has nowhere to go
            process.kill()
        for connection, _ in idle:
            with contextlib.suppress(OSError):
                connection.send(None)
        for process in workers:
            process.join(timeout=5)
            if process.is_alive():
                process.kill()
                process.join()
        for connection in [*busy, *(c for c, _ in idle)]:
            connection.close()


def _ray(
    runs: Sequence[Run], function: RunFunction, jobs: int | None, address: str | None,
    on_progress: Callable[[str, int], None],
):  # fmt: skip
    try:
        import ray
    except ImportError:
        raise RuntimeError("the ray backend needs Ray: pip install 'imitation-env[ray]'") from None
    started_here = False
    if not ray.is_initialized():
        _ray_init(ray, address, RAY_CONNECT_TIMEOUT)
        started_here = True
    try:
        if jobs is None:
            jobs = max(1, int(ray.cluster_resources().get("CPU", 1)))
        # retries cover lost workers and nodes only (retry_exceptions is off): a run that raises
        # is recorded as failed, a run whose node died is played again elsewhere
        remote = ray.remote(num_cpus=1, max_retries=RAY_TASK_RETRIES)(execute)
        function_ref = ray.put(function)
        queue = list(reversed(runs))
        in_flight: dict[Any, Run] = {}
        while queue or in_flight:
            while queue and len(in_flight) < jobs:
                run = queue.pop()
                in_flight[remote.remote(function_ref, run.key, run.parameters, run.run_seed)] = run
                yield ("started", run)
            done, _ = ray.wait(list(in_flight), num_returns=1)
            for ref in done:
                run = in_flight.pop(ref)
                try:
                    outcome = ray.get(ref)
                except Exception as error:  # the task's worker died
                    outcome = Outcome(run.key, None, 0.0, "ray", f"Ray task failed: {error}")
                yield ("finished", run, outcome)
    finally:
        if started_here:
            ray.shutdown()


def _reachable(address: str, timeout: float) -> str | None:
    """Return why ``host:port`` cannot be reached by TCP within ``timeout`` s (None if it can)."""
    host, sep, port = address.rpartition(":")
    if not sep or not host or not port.isdigit():
        return f"not HOST:PORT ({address!r})"
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout).close()
    except OSError as error:
        return error.strerror or str(error) or type(error).__name__
    return None


def _ray_init(ray: Any, address: str | None, timeout: float) -> None:
    """Start a local Ray (``address`` None) or connect to ``address`` within ``timeout`` seconds.

    Without an address Ray would look for a running cluster (RAY_ADDRESS, then the address file
    of the latest ``ray start``) and, if that cluster has died, retry connecting to it for ever:
    ``"local"`` always starts a fresh instance. An address that does not answer raises
    RuntimeError instead of hanging.
    """
    if address is None:
        ray.init(
            address="local", log_to_driver=False, include_dashboard=False, logging_level="ERROR"
        )
        return
    if address != "auto" and not address.startswith("ray://"):
        problem = _reachable(address, timeout)
        if problem is not None:
            raise RuntimeError(
                f"cannot reach the Ray cluster at {address} ({problem}); is `ray start --head` "
                "running there? (leave out --address to start a local Ray)"
            )
    failure: list[BaseException] = []

    def connect() -> None:
        try:
            # ERROR: Ray's INFO lines ("Connecting to ...") would break the CLI's one-line output
            ray.init(address=address, log_to_driver=False, logging_level="ERROR")
        except BaseException as error:  # handed to the caller's thread
            failure.append(error)

    # Ray retries an address that accepts connections but has no live cluster behind it for ever
    thread = threading.Thread(target=connect, daemon=True, name="ray-init")
    thread.start()
    thread.join(timeout)
    if thread.is_alive():
        raise RuntimeError(
            f"no Ray cluster answered at {address} within {timeout:.0f} s (a stale address? a "
            "crashed `ray start`?); check `ray status --address ADDR` on the head node"
        )
    if failure:
        error = failure[0]
        raise RuntimeError(f"cannot connect to the Ray cluster at {address}: {error}") from error


_BACKENDS = {"local": _local, "ray": _ray, "serial": _serial}


# -- the driver ---------------------------------------------------------------------------------


@dataclass
class SweepSummary:
    """What a sweep did: runs in the spec, already stored, stored now, failed (key -> error)."""

    total: int
    skipped: int
    finished: int = 0
    failed: dict[str, str] = field(default_factory=dict)
    cleaned: tuple[int, int] = (0, 0)  # temporary files deleted, invalid records moved aside

    @property
    def complete(self) -> bool:
        """True when every run of the spec is stored."""
        return self.skipped + self.finished == self.total


def _function_name(function: Callable[..., Any]) -> str:
    return f"{getattr(function, '__module__', '?')}:{getattr(function, '__qualname__', repr(function))}"


def run_sweep(
    spec: SweepSpec,
    directory: str | Path,
    function: RunFunction,
    backend: str = "local",
    jobs: int | None = None,
    address: str | None = None,
    progress: bool = True,
    *,
    rows: RowSchema | None = None,
) -> SweepSummary:
    """Play every run of ``spec`` not yet stored in ``directory``; return what was done.

    :func:`play_runs` of ``spec.runs()``, storing the spec as ``sweep.json``; the arguments are
    :func:`play_runs`'; every stored record is checked against the spec's keys
    (:meth:`~baselines.sweep.spec.SweepSpec.record_key`).
    """
    return play_runs(
        spec.runs(), directory, function, backend, jobs, address, progress,
        name=spec.name, spec=spec.to_dict(), rows=rows, key=spec.record_key,
    )  # fmt: skip


def play_runs(
    runs: Sequence[Run],
    directory: str | Path,
    function: RunFunction,
    backend: str = "local",
    jobs: int | None = None,
    address: str | None = None,
    progress: bool = True,
    *,
    name: str = "runs",
    spec: Mapping[str, Any] | None = None,
    size: Callable[[Run], int] | None = None,
    unit: str = "run",
    rows: RowSchema | None = None,
    warm_up: Callable[[], None] | None = None,
    key: KeyFunction | None = None,
) -> SweepSummary:
    """Play every run of ``runs`` not yet stored in ``directory``, in their order; return what was done.

    Each run is ``function(run.parameters, run.run_seed)``, stored under ``run.key`` (a key given
    twice is one run). ``function`` (e.g. :func:`baselines.reproduction.runs.run_experiment`)
    must be picklable (a module-level function) for the ``local`` and ``ray`` backends. ``jobs``:
    runs at once (default: every local core; for Ray, every CPU of the cluster). ``spec`` (plain
    data), if given, is stored as ``sweep.json`` with the number of runs, the version and the
    function. The progress bar is labelled ``name`` and counts ``size(run)`` ``unit`` per run
    (default: 1 run), moved within a run by :func:`report_progress`. ``warm_up()``, if given, is
    called once before the first run when there is one to play (not on ``ray``, whose workers may
    be other machines). ``rows``, the run function's row schema
    (:class:`~baselines.sweep.store.Column` by name), if given, validates every stored record: one
    that fails is moved to ``invalid/`` and played again, and a run whose rows fail is recorded as
    failed, not stored. ``key``, the rule that made the runs' keys from a record's fields, if
    given, checks every stored record the same way (a record whose parameters were edited is
    moved to ``invalid/`` and played again). Raises ValueError for an unknown backend or a bad ``jobs``,
    :class:`~baselines.sweep.store.SweepLocked` if another sweep writes there.
    """
    jobs = _checked_jobs(backend, jobs, address)
    runs = list({run.key: run for run in runs}.values())  # a key names one run
    store = RunStore(directory, rows, key)
    version = package_version()
    with store.lock():
        cleaned = store.clean()
        if spec is not None:
            store.write_spec(
                {**spec, "runs": len(runs), "version": version,
                 "function": _function_name(function)}
            )  # fmt: skip
        stored = store.finished()
        todo = [run for run in runs if run.key not in stored]
        summary = SweepSummary(len(runs), len(runs) - len(todo), cleaned=cleaned)
        if todo and warm_up is not None and backend != "ray":
            warm_up()
        bar = _RunsBar(name, summary, runs, todo, stored, progress, unit, size)
        running = 0
        try:
            for event in _BACKENDS[backend](todo, function, jobs, address, bar.on_progress):
                if event[0] == "started":
                    running += 1
                else:
                    _, run, outcome = event
                    running -= 1
                    _store_outcome(store, run, outcome, version, function, summary)
                    bar.run_done(run)
                bar.show(summary, running)
        finally:
            bar.close()
    return summary


def _checked_jobs(backend: str, jobs: int | None, address: str | None) -> int | None:
    """Check play_runs' backend arguments; return the runs at once (one for ``serial``)."""
    if backend not in _BACKENDS:
        raise ValueError(f"backend must be one of {list(BACKENDS)}, got {backend!r}")
    if jobs is not None and not (is_integer(jobs) and jobs >= 1):
        raise ValueError(f"jobs must be a positive integer, got {jobs!r}")
    if address is not None and backend != "ray":
        raise ValueError(f"address is for the ray backend, not {backend!r}")
    return 1 if backend == "serial" else jobs


def _store_outcome(
    store: RunStore,
    run: Run,
    outcome: Outcome,
    version: str,
    function: RunFunction,
    summary: SweepSummary,
) -> None:
    """Store a played run's record, or its failure if it raised or its rows are invalid."""
    error = outcome.error
    if error is None:
        try:
            store.write(_record(run, outcome, version, function))
            summary.finished += 1
        except ValueError as invalid:  # the run function's rows are invalid
            error = str(invalid)
    if error is not None:
        store.write_failure(
            run.key,
            {"parameters": run.parameters, "seed": run.seed,
             "run_seed": run.run_seed, "error": error, "version": version},
        )  # fmt: skip
        summary.failed[run.key] = error


class _RunsBar:
    """play_runs' progress bar: ``size(run)`` units a run, moved by a playing run's reports.

    A run's reports never move the bar past its size, and what they moved is deducted when it
    ends, so the bar counts each run exactly once whatever its reports said.
    """

    def __init__(
        self,
        name: str,
        summary: SweepSummary,
        runs: Sequence[Run],
        todo: Sequence[Run],
        stored: Container[str],
        enabled: bool,
        unit: str,
        size: Callable[[Run], int] | None,
    ) -> None:
        self._weigh = size or (lambda run: 1)
        self._bar = _progress(
            name, summary, len(todo), enabled, unit, scale=size is not None,
            total=sum(map(self._weigh, runs)),
            initial=sum(self._weigh(run) for run in runs if run.key in stored),
        )  # fmt: skip
        self._todo = len(todo)
        self._playing = {run.key: run for run in todo}
        self._reported: dict[str, int] = {}

    def on_progress(self, key: str, units: int) -> None:
        """Move the bar by ``units`` of run ``key``, if it is still playing."""
        # a late message of a finished run is dropped
        if key in self._playing:
            units = min(units, self._weigh(self._playing[key]) - self._reported.get(key, 0))
            self._reported[key] = self._reported.get(key, 0) + units
            self._bar.update(units)

    def run_done(self, run: Run) -> None:
        """Move the bar by what is left of ``run``'s units."""
        del self._playing[run.key]
        self._bar.update(self._weigh(run) - self._reported.pop(run.key, 0))

    def show(self, summary: SweepSummary, running: int) -> None:
        """Show the runs playing, left to start and failed."""
        left = self._todo - summary.finished - len(summary.failed) - running
        self._bar.set_postfix_str(
            f"running={running} left={left} failed={len(summary.failed)}", refresh=False
        )

    def close(self) -> None:
        self._bar.close()


def _record(run: Run, outcome: Outcome, version: str, function: RunFunction) -> dict[str, Any]:
    return {
        "key": run.key,
        "seed": run.seed,
        "run_seed": run.run_seed,
        "parameters": dict(run.parameters),
        "point": dict(run.point),
        "resolved": run.resolved,
        "function": _function_name(function),
        "version": version,
        "elapsed": round(outcome.elapsed, 4),
        "host": outcome.host,
        "rows": outcome.rows,
    }


class _NoBar:
    def update(self, n: int) -> None:
        pass

    def set_postfix_str(self, text: str, refresh: bool = True) -> None:
        pass

    def close(self) -> None:
        pass


def _progress(
    name: str, summary: SweepSummary, todo: int, enabled: bool, unit: str, scale: bool,
    total: int, initial: int,
) -> Any:  # fmt: skip
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    print(
        f"{name}: {summary.total} runs, {summary.skipped} already stored, {todo} to play",
        file=sys.stderr,
    )
    return tqdm(
        total=total, initial=initial, unit=unit, unit_scale=scale, desc=name, file=sys.stderr,
        dynamic_ncols=True, smoothing=0.1,
    )  # fmt: skip
