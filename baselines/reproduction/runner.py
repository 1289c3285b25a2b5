"""Play many runs of the paper's experiments in parallel, keeping every finished run on disk.

:func:`reproduce` is what ``imitation-game reproduce`` does:

1. Resolve the requested experiments (``fig4``/``fig5`` need the runs of ``fig2``/``fig3``; they
   are never played themselves) and make one :class:`~baselines.sweep.spec.Run` per (experiment,
   run index) (:func:`make_runs`). Its parameters are the experiment (every field), the
   :class:`~baselines.agents.parameters.GameParameters`, the run index and the number of games; its seed
   is :func:`baselines.reproduction.experiments.run_seed` of (base seed, experiment, run index), not a sweep's
   key-derived seed, so results depend neither on ``jobs``, the backend, nor the order in which runs
   finish; its key hashes the parameters and that seed (:func:`baselines.sweep.spec.run_key`), so
   a changed setting never reuses a stale run.
2. Warm numba's kernel cache in this process (:func:`warm_up`: one block of each experiment), so
   that the worker processes load the compiled kernels instead of each compiling them.
3. Hand the runs, longest first (agents x games), to the sweep's driver
   (:func:`baselines.sweep.backends.play_runs`, :func:`play_run` playing each) with ``OUT`` as
   its directory (layout: :mod:`baselines.sweep.store`). It takes ``OUT``'s lock (one reproduction
   or sweep writes into a directory at a time), deletes what a killed one left, skips every run
   whose record ``OUT/runs/<key>.json`` exists, plays the others on the backend (``local``:
   ``jobs`` ``spawn`` worker processes, which exit if the driver dies; ``ray``; ``serial``, also
   used for ``jobs=1`` or a single run to play) with a tqdm progress bar in games (moved after every
   100-game block of every run), and writes each finished run at once (temporary file,
   ``fsync``, rename), so an interrupted reproduction keeps its finished runs and a restart
   resumes where it stopped. A run that raises, or whose worker
   dies, is recorded in ``OUT/failed/`` while the others go on; then :func:`reproduce` raises
   RuntimeError and writes no outputs (run it again to retry the failed runs).
4. Write ``OUT/blocks.csv`` (the tidy rows of every run of this invocation, sorted by experiment,
   run, block; with the instrument columns of :mod:`baselines.reproduction.instruments`),
   ``OUT/instruments.json`` (each run's success by role and pair and its turnover, per
   experiment), ``OUT/summary.json`` (:mod:`baselines.reproduction.summary`) and the figures
   (:mod:`baselines.reproduction.figures`).

Runs are single-threaded (:func:`~baselines.reproduction.experiments.run_once` limits numba to
one thread): the parallelism is across runs, ``jobs`` worker processes (or Ray tasks).
"""

from __future__ import annotations

import csv
import io
import json
import sys
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from baselines.agents.parameters import GameParameters
from baselines.reproduction.experiments import (
    BLOCK_GAMES,
    EXPERIMENTS,
    Experiment,
    resolve,
    run_once,
    run_seed,
)
from baselines.reproduction.figures import write_figures
from baselines.reproduction.runs import ROW_SCHEMA
from baselines.reproduction.summary import summarise
from baselines.sweep.backends import default_jobs, play_runs, report_progress
from baselines.sweep.spec import Run, run_key
from baselines.sweep.store import RunStore, atomic_write_text
from imitation_env.checks import integer

__all__ = [
    "BLOCK_COLUMNS",
    "MAX_GAMES",
    "MAX_RUNS",
    "check_sizes",
    "make_runs",
    "play_run",
    "read_rows",
    "record_key",
    "reproduce",
    "warm_up",
    "write_rows",
]

BLOCK_COLUMNS = (
    "experiment", "run", "seed", "block", "games", "success", "categories", "distance", "cv", "ecv",
    "adds_empty", "adds_random", "adds_failure", "adds_other", "removals", "aligned", "mutual",
    "random_success",
)  # fmt: skip
"""The columns of ``blocks.csv``: every row column but ``instruments`` (in ``instruments.json``)."""
MAX_RUNS = 10_000
"""The most runs per experiment :func:`reproduce` plays (the paper's most is 100)."""
MAX_GAMES = 1_000_000
"""The most games per run :func:`reproduce` plays (the paper's most is 10000)."""
_INTS = ("run", "seed", "block", "games")
_FLOATS = ("success", "categories", "distance")
_OPTIONAL = (
    "cv", "ecv", "adds_empty", "adds_random", "adds_failure", "adds_other", "removals", "aligned",
    "mutual", "random_success",
)  # fmt: skip
_OPTIONAL_INTS = ("adds_empty", "adds_random", "adds_failure", "adds_other", "removals")


def write_rows(rows: Sequence[Mapping[str, Any]], path: Path) -> None:
    """Write block rows to ``path`` as CSV (floats exact, None as an empty cell), atomically."""
    stream = io.StringIO()
    writer = csv.DictWriter(stream, fieldnames=BLOCK_COLUMNS)
    writer.writeheader()
    for row in rows:
        values = {k: row.get(k) for k in BLOCK_COLUMNS}  # older rows lack the instrument columns
        writer.writerow(
            {
                k: ("" if v is None else repr(v) if isinstance(v, float) else v)
                for k, v in values.items()
            }
        )
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, stream.getvalue())


def read_rows(path: Path) -> list[dict[str, Any]]:
    """Read block rows written by :func:`write_rows` (e.g. ``blocks.csv``; types restored)."""
    rows = []
    with open(path, newline="") as stream:
        for raw in csv.DictReader(stream):
            row: dict[str, Any] = {"experiment": raw["experiment"]}
            for key in _INTS:
                row[key] = int(raw[key])
            for key in _FLOATS:
                row[key] = float(raw[key])
            for key in _OPTIONAL:
                value = raw.get(key, "")  # older files lack the instrument columns
                if value in ("", None):
                    row[key] = None
                else:
                    row[key] = int(value) if key in _OPTIONAL_INTS else float(value)
            rows.append({key: row[key] for key in BLOCK_COLUMNS})
    return rows


def play_run(parameters: Mapping[str, Any], seed: int) -> list[dict[str, Any]]:
    """Play one run of :func:`make_runs` (the sweep backends' run function); return its rows.

    Reports its games to the progress bar after every block (:func:`report_progress`).
    """
    played = [0]

    def block_done(games: int, policies: Mapping[str, Any]) -> None:
        report_progress(games - played[0])
        played[0] = games

    return run_once(
        Experiment(**parameters["experiment"]),
        GameParameters(**parameters["parameters"]),
        seed,
        parameters["games"],
        run=parameters["run"],
        on_block=block_done,
    )


def warm_up(runs: Sequence[Run], progress: bool = True) -> None:
    """Play one block of each experiment of ``runs`` in this process (nothing is stored).

    The first use of numba's kernels compiles them into its on-disk cache (once per machine and
    version); the workers of the pool then load them instead of each compiling them.
    With ``progress``, says so on stderr (and, after two seconds, that the kernels are compiling).
    """
    start = time.perf_counter()
    first: dict[str, Run] = {}
    for run in runs:
        first.setdefault(run.parameters["experiment"]["name"], run)
    if progress:
        print("reproduce: loading the numba kernels ...", file=sys.stderr, flush=True)
    notice = threading.Timer(
        2.0,
        lambda: print(
            "reproduce: compiling the numba kernels (once per machine and version, then cached) ...",
            file=sys.stderr,
            flush=True,
        ),
    )
    if progress:
        notice.start()
    try:
        for run in first.values():
            run_once(
                Experiment(**run.parameters["experiment"]),
                GameParameters(**run.parameters["parameters"]),
                seed=0,
                games=min(BLOCK_GAMES, run.parameters["games"]),
            )
    finally:
        notice.cancel()
    elapsed = time.perf_counter() - start
    if progress:
        print(f"reproduce: kernels ready in {elapsed:.1f} s", file=sys.stderr, flush=True)


def record_key(record: Mapping[str, Any]) -> str:
    """Return the key a reproduction's run record's ``parameters`` and ``run_seed`` give (the
    rule of :func:`make_runs`; its store checks every record against it on read)."""
    return run_key(record["parameters"], record["run_seed"])


def make_runs(
    played: Sequence[str],
    runs: int | None,
    games: int | None,
    seed: int,
    parameters: GameParameters,
) -> list[Run]:
    """Return the runs of the played experiments (``runs``/``games`` None: the paper's)."""
    result = []
    for name in played:
        experiment = EXPERIMENTS[name]
        count = experiment.runs if runs is None else runs
        length = experiment.num_games if games is None else games
        for index in range(count):
            values = {
                "experiment": experiment.as_dict(),
                "parameters": parameters.as_dict(),
                "run": index,
                "games": length,
            }
            derived = run_seed(seed, name, index)
            point = (("experiment", name), ("run", index))
            key = record_key({"parameters": values, "run_seed": derived})
            result.append(Run(values, seed, key, derived, point))
    return result


def check_sizes(
    runs: int | None, games: int | None, jobs: int | None = None, seed: int = 0
) -> None:
    """Raise ValueError (naming the argument and its cap) unless ``runs`` is in [1,
    :data:`MAX_RUNS`], ``games`` in [1, :data:`MAX_GAMES`], ``jobs`` >= 1 (None: the default)
    and ``seed`` >= 0; TypeError for a value that is not an integer."""
    for name, value, high in (("runs", runs, MAX_RUNS), ("games", games, MAX_GAMES),
                              ("jobs", jobs, None)):  # fmt: skip
        if value is not None:
            integer(name, value, 1, high)
    integer("seed", seed, 0)


def reproduce(
    experiments: Sequence[str],
    out: Path | str,
    runs: int | None = None,
    games: int | None = None,
    seed: int = 0,
    jobs: int | None = None,
    parameters: GameParameters | None = None,
    progress: bool = True,
    figures: bool = True,
    backend: str = "local",
    address: str | None = None,
) -> dict[str, Any]:
    """Play (or reuse) the runs, write blocks.csv, summary.json and figures; return the summary.

    ``runs`` and ``games`` override every experiment's (None: the paper's); ``jobs`` defaults to
    all available cores (Ray: all the cluster's CPUs); ``backend`` and ``address`` are
    :func:`~baselines.sweep.backends.play_runs`'. The returned dict is what ``summary.json``
    holds. Raises ValueError for bad arguments (``runs`` above :data:`MAX_RUNS`, ``games`` above
    :data:`MAX_GAMES` included, before anything is written), RuntimeError when runs failed (see the module
    docstring), :class:`~baselines.sweep.store.SweepLocked` if another process writes into ``out``.
    """
    check_sizes(runs, games, jobs, seed)
    parameters = GameParameters() if parameters is None else parameters
    requested, played = resolve(list(experiments))
    out = Path(out)
    todo = make_runs(played, runs, games, seed, parameters)
    store = RunStore(out, ROW_SCHEMA, record_key)
    if backend == "local" and address is None:  # a worker is no use for one run at a time
        stored = store.finished()
        if (jobs or default_jobs()) == 1 or sum(run.key not in stored for run in todo) <= 1:
            backend = "serial"
    # Longest first (agents x games), so that the last runs to finish are short ones.
    order = sorted(
        todo,
        key=lambda run: (
            -run.parameters["experiment"]["num_agents"] * run.parameters["games"],
            run.parameters["experiment"]["name"],
            run.parameters["run"],
        ),
    )
    done = play_runs(
        order, out, play_run, backend, jobs, address, progress,
        name="reproduce", size=lambda run: run.parameters["games"], unit="game", rows=ROW_SCHEMA,
        warm_up=lambda: warm_up(order, progress), key=record_key,
    )  # fmt: skip
    if done.failed:
        error = next(iter(done.failed.values())).strip()
        raise RuntimeError(
            f"{len(done.failed)} of {done.total} runs failed (tracebacks in {out / 'failed'}; "
            f"run again to retry them), e.g. {error.splitlines()[-1] if error else '?'}"
        )

    rows: list[dict[str, Any]] = []
    for run in todo:
        record = store.load(run.key)
        if record is None:
            raise RuntimeError(f"the record of a finished run vanished: {store.path(run.key)}")
        for row in record["rows"]:
            kept = {name: row.get(name) for name in BLOCK_COLUMNS}
            if row.get("instruments") is not None:
                kept["instruments"] = row["instruments"]
            rows.append(kept)
    position = {name: i for i, name in enumerate(played)}
    rows.sort(key=lambda row: (position[row["experiment"]], row["run"], row["block"]))
    write_rows(rows, out / "blocks.csv")
    per_run: dict[str, list[Any]] = {}
    for row in rows:
        if "instruments" in row:
            per_run.setdefault(row["experiment"], []).append(
                {"run": row["run"], "seed": row["seed"], **json.loads(row["instruments"])}
            )
    atomic_write_text(out / "instruments.json", json.dumps(per_run, indent=1) + "\n")
    summary = {
        "seed": seed,
        "parameters": parameters.as_dict(),
        "experiments": summarise(rows, requested),
    }
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    if figures:
        write_figures(rows, requested, out)
    return summary
