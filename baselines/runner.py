"""Play many runs of the paper's experiments in parallel, keeping every finished run on disk.

:func:`reproduce` is what ``imitation-game reproduce`` does:

1. Resolve the requested experiments (``fig4``/``fig5`` need the runs of ``fig2``/``fig3``; they
   are never played themselves) and make one task per (experiment, run index), with the run's
   seed from :func:`baselines.experiments.run_seed` (so results do not depend on ``jobs`` or on the
   order in which runs finish).
2. Skip every task whose result file already exists in ``OUT/runs/``. A file's name holds a key
   hashing everything the run depends on (experiment, parameters, games, seed, run index), so a
   changed setting never reuses a stale run.
3. Play the remaining tasks, longest first, in ``jobs`` worker processes (the ``spawn`` start
   method: safe with numba's threads, and the same on every platform), with a tqdm progress bar in
   games. Each finished run is written at once (a temporary file renamed into place), so an
   interrupted reproduction keeps its finished runs and a restart resumes where it stopped.
4. Write ``OUT/blocks.csv`` (the tidy rows of every run of this invocation, sorted by experiment,
   run, block), ``OUT/summary.json`` (:mod:`baselines.summary`) and the figures
   (:mod:`baselines.figures`).

Runs are single-threaded (:func:`~baselines.experiments.run_once` limits numba to one thread): the
parallelism is across runs, ``jobs`` worker processes.
"""

from __future__ import annotations

import csv
import hashlib
import json
import multiprocessing
import os
import tempfile
from collections.abc import Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from baselines.experiments import EXPERIMENTS, Experiment, resolve, run_once, run_seed
from baselines.parameters import GameParameters

__all__ = ["BLOCK_COLUMNS", "RunTask", "available_cores", "read_rows", "reproduce", "write_rows"]

BLOCK_COLUMNS = (
    "experiment", "run", "seed", "block", "games", "success", "categories", "distance", "cv", "ecv",
)  # fmt: skip
_INTS = ("run", "seed", "block", "games")
_FLOATS = ("success", "categories", "distance")
_OPTIONAL = ("cv", "ecv")
_FORMAT = 1  # bump when the meaning of a run file changes


def available_cores() -> int:
    """Return the number of cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


@dataclass(frozen=True)
class RunTask:
    """One run to play: an experiment, the parameters, the run index, its seed and its games."""

    experiment: Experiment
    parameters: GameParameters
    run: int
    seed: int
    games: int

    def key(self) -> str:
        """Return a short hash of everything the run's result depends on."""
        payload = json.dumps(
            {
                "format": _FORMAT,
                "experiment": self.experiment.as_dict(),
                "parameters": self.parameters.as_dict(),
                "run": self.run,
                "seed": self.seed,
                "games": self.games,
            },
            sort_keys=True,
        )
        return hashlib.sha256(payload.encode()).hexdigest()[:16]

    def path(self, out: Path) -> Path:
        """Return the result file of this run under ``out``."""
        return Path(out) / "runs" / f"{self.experiment.name}-run{self.run:03d}-{self.key()}.csv"


def write_rows(rows: Sequence[dict[str, Any]], path: Path) -> None:
    """Write block rows to ``path`` as CSV (floats exact, None as an empty cell), atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    try:
        with os.fdopen(handle, "w", newline="") as stream:
            writer = csv.DictWriter(stream, fieldnames=BLOCK_COLUMNS)
            writer.writeheader()
            for row in rows:
                writer.writerow(
                    {
                        k: (
                            ""
                            if row[k] is None
                            else repr(row[k])
                            if isinstance(row[k], float)
                            else row[k]
                        )
                        for k in BLOCK_COLUMNS
                    }
                )
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def read_rows(path: Path) -> list[dict[str, Any]]:
    """Read block rows written by :func:`write_rows` (types restored)."""
    rows = []
    with open(path, newline="") as stream:
        for raw in csv.DictReader(stream):
            row: dict[str, Any] = {"experiment": raw["experiment"]}
            for key in _INTS:
                row[key] = int(raw[key])
            for key in _FLOATS:
                row[key] = float(raw[key])
            for key in _OPTIONAL:
                row[key] = float(raw[key]) if raw[key] != "" else None
            rows.append({key: row[key] for key in BLOCK_COLUMNS})
    return rows


def _play(task: RunTask) -> list[dict[str, Any]]:
    return run_once(task.experiment, task.parameters, task.seed, task.games, run=task.run)


def make_tasks(
    played: Sequence[str],
    runs: int | None,
    games: int | None,
    seed: int,
    parameters: GameParameters,
) -> list[RunTask]:
    """Return the tasks of the played experiments (``runs``/``games`` None: the paper's)."""
    tasks = []
    for name in played:
        experiment = EXPERIMENTS[name]
        count = experiment.runs if runs is None else runs
        length = experiment.games if games is None else games
        for run in range(count):
            tasks.append(RunTask(experiment, parameters, run, run_seed(seed, name, run), length))
    return tasks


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
) -> dict[str, Any]:
    """Play (or reuse) the runs, write blocks.csv, summary.json and figures; return the summary.

    ``runs`` and ``games`` override every experiment's (None: the paper's); ``jobs`` defaults to
    all available cores. The returned dict is what ``summary.json`` holds.
    """
    from baselines.figures import write_figures
    from baselines.summary import summarise

    for name, value in (("runs", runs), ("games", games), ("jobs", jobs)):
        if value is not None and (
            isinstance(value, bool) or not isinstance(value, int) or value < 1
        ):
            raise ValueError(f"{name} must be a positive integer, got {value!r}")
    parameters = GameParameters() if parameters is None else parameters
    requested, played = resolve(list(experiments))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    tasks = make_tasks(played, runs, games, seed, parameters)
    pending = [task for task in tasks if not task.path(out).exists()]
    jobs = available_cores() if jobs is None else jobs
    _play_all(pending, out, jobs, progress, skipped=len(tasks) - len(pending))

    rows: list[dict[str, Any]] = []
    for task in tasks:
        rows.extend(read_rows(task.path(out)))
    order = {name: i for i, name in enumerate(played)}
    rows.sort(key=lambda row: (order[row["experiment"]], row["run"], row["block"]))
    write_rows(rows, out / "blocks.csv")
    summary = {
        "seed": seed,
        "parameters": parameters.as_dict(),
        "experiments": summarise(rows, requested),
    }
    with open(out / "summary.json", "w") as stream:
        json.dump(summary, stream, indent=2)
        stream.write("\n")
    if figures:
        write_figures(rows, requested, out)
    return summary


def _play_all(tasks: list[RunTask], out: Path, jobs: int, progress: bool, skipped: int) -> None:
    from tqdm import tqdm

    # Longest first (agents x games), so that the last runs to finish are short ones.
    tasks = sorted(
        tasks, key=lambda t: (-t.experiment.num_agents * t.games, t.experiment.name, t.run)
    )
    bar = tqdm(
        total=sum(task.games for task in tasks),
        unit="game",
        unit_scale=True,
        desc=f"{len(tasks)} runs" + (f" ({skipped} already done)" if skipped else ""),
        disable=not progress or not tasks,
        dynamic_ncols=True,
    )
    with bar:
        if jobs == 1 or len(tasks) <= 1:
            for task in tasks:
                write_rows(_play(task), task.path(out))
                bar.update(task.games)
            return
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(min(jobs, len(tasks)), mp_context=context) as pool:
            futures = {pool.submit(_play, task): task for task in tasks}
            try:
                remaining = set(futures)
                while remaining:
                    done, remaining = wait(remaining, return_when=FIRST_COMPLETED)
                    for future in done:
                        task = futures[future]
                        write_rows(future.result(), task.path(out))
                        bar.update(task.games)
                        bar.set_postfix_str(f"{task.experiment.name} run {task.run}")
            except BaseException:
                pool.shutdown(wait=False, cancel_futures=True)
                raise
