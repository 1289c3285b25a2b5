"""The ``imitation-game`` console script.

``imitation-game reproduce`` plays the paper's experiments (:mod:`baselines.reproduction.experiments`) through
the environment's PettingZoo loop, in parallel (:mod:`baselines.reproduction.runner`), writes ``blocks.csv``,
``summary.json`` and the figures into ``--out`` and prints the paper's numbers beside ours::

    imitation-game reproduce --quick                 # the reduced runs (README, "Set-up")
    imitation-game reproduce --out results/paper     # the paper's run counts (10, 10, 100, 10)
    imitation-game reproduce --experiments fig2 fig4 --runs 3 --games 4000 --jobs 2
    imitation-game reproduce --set noise_mode=relative --set shift_rate=0.3

Options: ``--experiments`` (names, space- or comma-separated; default all: fig2 fig3 fig4 fig5
fig6 fig6_5agents), ``--runs`` and ``--games`` (override every experiment's), ``--seed`` (base seed,
default 0), ``--out`` (default ``results/``), ``--jobs`` (default: all cores), ``--quick`` (a preset
of :data:`QUICK_RUNS` runs of :data:`QUICK_GAMES` games, unless ``--runs``/``--games`` are given),
``--set NAME=VALUE`` (override a :class:`~baselines.agents.parameters.GameParameters` field),
``--no-progress``, ``--no-figures``, ``--backend local|ray|serial`` and ``--address ADDR``
(where the runs are played: :mod:`baselines.sweep.backends`). Finished runs in ``--out`` are reused (see
:mod:`baselines.reproduction.runner`).
Exit status: 0, 1 when runs failed (run again to retry them) or another process writes into
``--out``, 2 for bad options.

``imitation-game sweep`` and ``sweep-report``::

    imitation-game sweep SPEC.toml --out DIR [--backend local|ray] [--jobs N] [--address ADDR]
    imitation-game sweep --set experiment=fig2 --set num_games=3000 --grid shift_rate=0.1,0.2 --seeds 10 \
        --out DIR
    imitation-game sweep SPEC.toml --out DIR --dry-run        # validate, count the runs, play nothing
    imitation-game sweep-report DIR [--x PARAM --hue PARAM --metric METRIC] [--out REPORT_DIR]

``sweep`` validates the spec (:mod:`baselines.sweep.spec`; flags ``--seeds``, ``--set``, ``--grid``
and ``--name`` add to or override the file), then plays every run not yet stored in ``DIR``
(:mod:`baselines.sweep.backends`; kill it at any time and start it again to finish). Exit status:
0 when every run of the spec is stored, 1 when some runs failed (see ``DIR/failed/``; run again to
retry them) or another sweep holds ``DIR``, 2 for a bad spec or bad options.

``imitation-game train-sweep SPEC.toml --out DIR`` takes the same options and plays a grid of
training configurations x seeds instead: each run trains a learned population and measures it on
held-out seeds (:mod:`baselines.rl.training_runs`; the spec sets ``MarlConfig``'s fields).

``sweep-report`` writes ``summary.csv``, ``summary.md`` and figures (:mod:`baselines.sweep.report`)
and prints the markdown table, for either kind of sweep (the directory's ``sweep.json`` says
which).

Errors: every failure is one line on stderr, ``imitation-game COMMAND: error: ...``, never a
traceback (``--debug``, before or after the command, shows it): exit status 2 for bad input (an
option, a spec, an ``--out`` that is a file, unwritable or cannot be created), 1 for a failure of
the run (failed runs, a full disk, a lost Ray cluster, another process holding the directory),
130 when interrupted (Ctrl-C) and 143 when terminated (SIGTERM): the finished runs are kept,
the same command resumes. Warnings (e.g. an invalid run record moved aside) are one line each
too. See docs/FAILURES.md.

``imitation-game evaluate-population PATH --kind marl|sb3|torch-export [--seeds S ...] [--games N]
[--last N] [--agents N] [--intents M] [--num-samples T] [--identity] [--training-seeds S ...]``: a
trained population's discrimination-task measures on held-out seeds, beside the paper's agents,
the paper's agents with a judge that always says success, and random play on the same seeds
(:func:`baselines.rl.evaluation.evaluate_population`). ``marl``: a checkpoint of
:func:`baselines.rl.marl.save` (its config gives the agents, intents, samples and training seed);
``sb3``: a Stable-Baselines3 PPO zip (``PPO.load``: pickle-based, only for files you trust), one
shared policy; ``torch-export``: a ``torch.export.save`` program (e.g. a TorchRL or BenchMARL
policy's network), a batch of one flat observation -> flat action, every seat. Load only files
you trust. Exit status 2 for a missing file, a file of another kind or held-out seeds that
overlap the training seeds.

``imitation-game fig6-readings DIR [DIR ...] --out OUT``: figure 6 under each reading of sections
5.1/5.2 found in the sweep directories (:mod:`baselines.reproduction.readings`).
``imitation-game repertoire-map --experiment fig2 --seed 0 --games 10000 --at 1000 10000 [--gif
--every 500] --out DIR``: the agents' categories drawn in the workspace
(:mod:`baselines.reproduction.maps`).
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import os
import signal
import sys
import threading
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

from baselines.agents.parameters import GameParameters
from baselines.reproduction.experiments import EXPERIMENTS, NAMES, resolve
from baselines.reproduction.maps import animate, draw, record
from baselines.reproduction.readings import markdown, tabulate
from baselines.reproduction.readings import write as write_readings
from baselines.reproduction.runner import MAX_GAMES, check_sizes, reproduce
from baselines.reproduction.runs import ROW_SCHEMA, default_schema, run_experiment
from baselines.reproduction.summary import format_table
from baselines.sweep.backends import run_sweep
from baselines.sweep.report import DEFAULT_MAIN, DEFAULT_METRICS, write_report
from baselines.sweep.spec import (
    MAX_SEED,
    Schema,
    flag_overrides,
    load_spec,
    parameters_from_dataclass,
    parse_assignments,
    record_key,
    spec_from_flags,
    upgrade,
)
from baselines.sweep.store import RowSchema, RunStore

__all__ = ["QUICK_GAMES", "QUICK_RUNS", "BadInput", "build_parser", "main"]

QUICK_RUNS = 2
QUICK_GAMES = 10000


def _parameters(assignments: Sequence[str]) -> GameParameters:
    fields = parameters_from_dataclass(GameParameters, "GameParameters")
    return GameParameters(**parse_assignments(assignments, fields, "--set"))


def _experiments(values: Sequence[str] | None) -> list[str]:
    if values is None:
        return list(NAMES)
    names = [name.strip() for value in values for name in value.split(",") if name.strip()]
    if not names:
        raise BadInput(f"--experiments {' '.join(values)!r}: no experiment named")
    requested, _ = resolve(names)
    return requested


class BadInput(ValueError):
    """A command line the CLI refuses (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (and raised, so that ``main`` returns 2)."""

    def error(self, message: str) -> Any:  # argparse's would print the usage and exit
        raise BadInput(f"{message} (see {self.prog} --help)")


def _add_debug(parser: argparse.ArgumentParser, default: Any) -> None:
    parser.add_argument(
        "--debug", action="store_true", default=default, help="show the traceback of an error"
    )


def build_parser() -> argparse.ArgumentParser:
    """Return the console script's argument parser (every subcommand and its options)."""
    parser = _Parser(prog="imitation-game", description=__doc__.split("\n\n")[0])
    _add_debug(parser, False)
    commands = parser.add_subparsers(dest="command", required=True)
    rep = commands.add_parser("reproduce", help="reproduce the paper's figures 2-6 and numbers")
    rep.set_defaults(handler=reproduce_command)
    _add_debug(rep, argparse.SUPPRESS)
    rep.add_argument("--experiments", nargs="+", metavar="NAME", help="default: all")
    rep.add_argument("--runs", type=int, help="runs per experiment (default: the paper's)")
    rep.add_argument("--games", type=int, help="games per run (default: 10000)")
    rep.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    rep.add_argument("--out", default="results", help="output directory (default results/)")
    rep.add_argument("--jobs", type=int, help="worker processes (default: all cores)")
    rep.add_argument(
        "--quick", action="store_true", help=f"{QUICK_RUNS} runs x {QUICK_GAMES} games"
    )
    rep.add_argument(
        "--set", action="append", default=[], metavar="NAME=VALUE", help="override a parameter"
    )
    rep.add_argument("--no-progress", action="store_true", help="no progress bar")
    rep.add_argument("--no-figures", action="store_true", help="do not draw the figures")
    rep.add_argument(
        "--backend",
        choices=("local", "ray", "serial"),
        default="local",
        help="local processes (default), Ray tasks, or serial in this process",
    )
    rep.add_argument("--address", metavar="ADDR", help="Ray cluster address (--backend ray)")
    _register_sweep_commands(commands)
    readings = commands.add_parser(
        "fig6-readings", help="figure 6 under each reading of sections 5.1/5.2 (from sweeps)"
    )
    readings.add_argument("directories", nargs="+", metavar="DIR", help="sweep directories")
    readings.add_argument("--out", required=True, metavar="DIR", help="output directory")
    readings.set_defaults(handler=readings_command)
    _add_debug(readings, argparse.SUPPRESS)
    maps = commands.add_parser("repertoire-map", help="the agents' categories in the workspace")
    maps.add_argument("--experiment", default="fig2", choices=sorted(EXPERIMENTS))
    _add_debug(maps, argparse.SUPPRESS)
    maps.add_argument("--seed", type=int, default=0, help="the run's seed (default 0)")
    maps.add_argument("--games", type=int, default=10000, help="games to play (default 10000)")
    maps.add_argument("--at", type=int, nargs="+", default=[], help="games of the PNG maps")
    maps.add_argument("--gif", action="store_true", help="also an animated GIF over the run")
    maps.add_argument("--every", type=int, default=500, help="games between GIF frames")
    maps.add_argument("--out", required=True, metavar="DIR", help="output directory")
    maps.add_argument(
        "--set", action="append", default=[], metavar="NAME=VALUE", help="override a parameter"
    )
    maps.set_defaults(handler=maps_command)
    _register_evaluate_command(commands)
    return parser


KINDS = ("marl", "sb3", "torch-export")


def _register_evaluate_command(subparsers: Any) -> None:
    """Add the ``evaluate-population`` subcommand."""
    evaluate = subparsers.add_parser(
        "evaluate-population",
        help="a trained population on held-out seeds, beside the paper's agents and random play",
    )
    evaluate.add_argument("path", metavar="PATH", help="the saved policy")
    evaluate.add_argument("--kind", required=True, choices=KINDS, help="what PATH holds")
    evaluate.add_argument("--seeds", type=int, nargs="+", help="held-out seeds (default 1000-1004)")
    evaluate.add_argument("--games", type=int, default=500, help="games per seed (default 500)")
    evaluate.add_argument(
        "--last", type=int, default=200, help="final games measured (default 200)"
    )
    evaluate.add_argument("--agents", type=int, help="population size (default: marl's, else 2)")
    evaluate.add_argument("--intents", type=int, help="intent components (default: marl's, else 0)")
    evaluate.add_argument("--num-samples", type=int, help="T (default: marl's, else 50)")
    evaluate.add_argument(
        "--identity", action="store_true", help="sb3: the model was trained with agent identity"
    )
    evaluate.add_argument(
        "--training-seeds", type=int, nargs="+", default=[], help="refuse these as held-out seeds"
    )
    evaluate.set_defaults(handler=evaluate_command)
    _add_debug(evaluate, argparse.SUPPRESS)


def _load(kind: str, path: Path, args: argparse.Namespace) -> tuple[Any, dict[str, Any]]:
    """Return ``(actor_for, settings)`` of the saved policy; BadInput if PATH is not of ``kind``.

    ``settings``: the population's ``num_agents``, ``intents``, ``num_samples`` and
    ``training_seeds`` that the file knows (a marl checkpoint's config).
    """
    if kind == "marl":
        from baselines.rl.marl import held_out_settings, load_population

        try:
            population, config = load_population(path)
        except Exception as error:
            raise BadInput(f"{path}: not a marl checkpoint ({_one_line(error)})") from None
        known = {"num_agents": config.num_agents, "intents": config.intents}
        for option, name in (("--agents", "num_agents"), ("--intents", "intents")):
            given = getattr(args, option[2:])
            if given is not None and given != known[name]:
                raise BadInput(f"{option} {given}: the checkpoint's population has {known[name]}")
        # its policies encode their intents (and identities) themselves
        settings = {
            "num_agents": config.num_agents,
            "intents": 0,
            "num_samples": config.num_samples,
            **held_out_settings(config),
        }
        return population, {**settings, "training_seeds": [config.seed]}
    agents = 2 if args.agents is None else args.agents
    intents = 0 if args.intents is None else args.intents
    settings = {"num_agents": agents, "intents": intents}
    if args.num_samples is not None:
        settings["num_samples"] = args.num_samples
    if kind == "sb3":
        from stable_baselines3 import PPO

        from baselines.rl.marl import MarlConfig, sb3_population

        try:
            model = PPO.load(path, device="cpu")
        except Exception as error:
            raise BadInput(
                f"{path}: not a Stable-Baselines3 PPO zip ({_one_line(error)})"
            ) from None
        config = MarlConfig(
            library="sb3",
            num_agents=agents,
            intents=intents,
            identity=args.identity,
            num_samples=settings.get("num_samples", 50),
        )
        # sb3_population encodes the intents itself
        return sb3_population(model, config), {**settings, "intents": 0, "training_seeds": []}
    import torch

    try:
        module = torch.export.load(str(path)).module()
    except Exception as error:
        raise BadInput(f"{path}: not a torch.export program ({_one_line(error)})") from None
    return (lambda agent: module), {**settings, "training_seeds": []}


def evaluate_command(args: argparse.Namespace) -> int:
    """Run ``imitation-game evaluate-population``; return the exit status."""
    from baselines.rl.evaluation import HELD_OUT_SEEDS, evaluate_population, population_table

    path = Path(args.path)
    if not path.is_file():
        raise BadInput(f"{path}: no such file")
    if args.identity and args.kind != "sb3":
        raise BadInput("--identity applies to --kind sb3 (a marl checkpoint knows its own)")
    if args.num_samples is not None and args.kind == "marl":
        raise BadInput("--num-samples: a marl checkpoint knows its own")
    seeds = list(HELD_OUT_SEEDS) if args.seeds is None else args.seeds
    actor_for, settings = _load(args.kind, path, args)
    training = sorted({*settings.pop("training_seeds"), *args.training_seeds})
    table = evaluate_population(
        actor_for,
        seeds=seeds,
        num_games=args.games,
        last=args.last,
        training_seeds=training,
        **settings,
    )
    print(
        f"{path} ({args.kind}), held-out seeds {seeds}, {args.games} games each, last {args.last}"
    )
    print(population_table(table, name=f"{path.name}"))
    return 0


def readings_command(args: argparse.Namespace) -> int:
    """Run ``imitation-game fig6-readings``; return the exit status."""
    for directory in args.directories:
        if not Path(directory).is_dir():
            raise BadInput(f"{directory}: not a directory")
    _checked_out("--out", args.out, create=False)
    entries = tabulate(args.directories, key=_sweep_key())
    out = _checked_out("--out", args.out)
    print(markdown(entries))
    print("\nwrote " + ", ".join(str(path) for path in write_readings(entries, out)))
    return 0


def maps_command(args: argparse.Namespace) -> int:
    """Run ``imitation-game repertoire-map``; return the exit status."""
    parameters = _parameters(args.set)
    if not 100 <= args.games <= MAX_GAMES:
        raise BadInput(f"--games must be in [100, {MAX_GAMES}] (MAX_GAMES), got {args.games}")
    if not 0 <= args.seed < MAX_SEED:
        raise BadInput(f"--seed must be in [0, 2**63), got {args.seed}")
    for mark in args.at:
        if not (0 < mark <= args.games and (mark % 100 == 0 or mark == args.games)):
            raise BadInput(f"--at {mark}: must be a multiple of 100 in [100, --games {args.games}]")
    if args.every < 100 or args.every % 100:
        raise BadInput(f"--every must be a positive multiple of 100, got {args.every}")
    frames = list(range(args.every, args.games + 1, args.every)) if args.gif else []
    if not args.at and not frames:
        raise BadInput("give --at GAMES ... or --gif")
    out = _checked_out("--out", args.out)
    snapshots = record(args.experiment, args.seed, args.games, [*args.at, *frames], parameters)
    stem = f"{args.experiment}_seed{args.seed}"
    written = [
        draw(snapshots[g], Path(out) / f"{stem}_{g}.png", f"{args.experiment}, seed "
             f"{args.seed}, after {g} games")
        for g in sorted(set(args.at))
    ]  # fmt: skip
    if frames:
        gif = Path(out) / f"{stem}.gif"
        written.append(animate({g: snapshots[g] for g in frames}, gif, args.experiment))
    print("wrote " + ", ".join(str(path) for path in written))
    return 0


def _register_sweep_commands(subparsers: Any) -> None:
    """Add the ``sweep``, ``train-sweep`` and ``sweep-report`` subcommands; each sets
    ``handler(args) -> status``."""
    for command, kind, what in (
        ("sweep", "experiments", "parameters of the paper's experiments"),
        ("train-sweep", "training", "training configurations (MarlConfig's fields)"),
    ):
        _register_sweep(subparsers, command, kind, what)

    report = subparsers.add_parser(
        "sweep-report",
        help="tables (mean/std per grid point) and plots of a sweep directory",
        description="Aggregate a sweep directory into summary.csv, summary.md and figures.",
    )
    report.add_argument("directory", metavar="DIR", help="the sweep directory")
    report.add_argument("--x", metavar="PARAM", help="parameter on the x axis")
    report.add_argument("--hue", metavar="PARAM", help="one line per value of this parameter")
    report.add_argument(
        "--metric", metavar="METRIC", help="e.g. success_final, categories_final, bits_final"
    )
    report.add_argument("--out", metavar="DIR", help="where to write (default DIR/report)")
    report.set_defaults(handler=report_command)
    _add_debug(report, argparse.SUPPRESS)


def _register_sweep(subparsers: Any, command: str, kind: str, what: str) -> None:
    """Add one sweep subcommand playing ``kind``'s runs (:func:`_runs`)."""
    sweep = subparsers.add_parser(
        command,
        help=f"run a grid of {what} x seeds (local cores or Ray), resumable",
        description="Run every run of a sweep spec not yet stored in --out. Spec format: see "
        "baselines/sweep/spec.py or the files in sweeps/.",
    )
    sweep.add_argument("spec", nargs="?", metavar="SPEC.toml", help="the sweep spec (TOML)")
    sweep.add_argument("--out", required=True, metavar="DIR", help="the sweep directory")
    sweep.add_argument(
        "--backend",
        choices=("local", "ray", "serial"),
        default="local",
        help="local processes (default), Ray tasks, or serial in this process (debugging)",
    )
    sweep.add_argument("--jobs", type=int, metavar="N", help="runs at once (default: all cores)")
    sweep.add_argument("--address", metavar="ADDR", help="Ray cluster address (ray backend)")
    sweep.add_argument("--seeds", metavar="SEEDS", help="10 (0..9), 1,2,3 or 0-9; overrides")
    sweep.add_argument(
        "--set", action="append", default=[], metavar="NAME=VALUE", help="a fixed parameter"
    )
    sweep.add_argument(
        "--grid", action="append", default=[], metavar="NAME=V1,V2", help="a grid parameter"
    )
    sweep.add_argument("--name", help="the sweep's name (overrides the spec's)")
    sweep.add_argument("--dry-run", action="store_true", help="validate and count; play nothing")
    sweep.add_argument("--no-progress", action="store_true", help="no progress bar")
    sweep.set_defaults(handler=sweep_command, kind=kind)
    _add_debug(sweep, argparse.SUPPRESS)


def _checked_out(option: str, value: str, create: bool = True) -> Path:
    """Return ``value`` as the directory to write into, created; BadInput if it cannot be."""
    if not value.strip():
        raise BadInput(f"{option}: empty path (give a directory)")
    path = Path(value)
    if path.exists() and not path.is_dir():
        raise BadInput(f"{option} {value}: exists and is not a directory")
    if not create:
        return path
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise BadInput(f"{option} {value}: cannot create it ({error.strerror})") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise BadInput(f"{option} {value}: not writable")
    return path


@dataclass(frozen=True)
class _Runs:
    """What a kind of sweep plays: its run function, the spec's schema, the rows it returns, and
    the measures its report prints and plots."""

    function: Callable[..., Any]
    schema: Callable[[], Schema]
    rows: RowSchema
    main: Sequence[str] = DEFAULT_MAIN
    metrics: Sequence[str] = DEFAULT_METRICS

    def key(self) -> Any:
        """Return the key function its records are checked with on read."""
        schema = self.schema()
        return functools.partial(
            record_key, defaults=schema.defaults(), renamed=schema.renamed, unkeyed=schema.unkeyed
        )

    def upgrade(self) -> Any:
        """Return the function that reads its records' parameters under today's names."""
        return functools.partial(upgrade, renamed=self.schema().renamed)


def _runs(kind: str) -> _Runs:
    """Return the runs of ``kind``: ``"experiments"`` (the paper's) or ``"training"``."""
    if kind == "training":
        from baselines.rl.training_runs import (
            MAIN_MEASURES,
            TRAINING_ROWS,
            train_run,
            training_schema,
        )

        return _Runs(train_run, training_schema, TRAINING_ROWS, MAIN_MEASURES, MAIN_MEASURES[:2])
    return _Runs(run_experiment, default_schema, ROW_SCHEMA)


def _sweep_key() -> Any:
    """Return the key function of the default run function's sweeps (records checked on read)."""
    return _runs("experiments").key()


def _directory_kind(directory: Path) -> str:
    """Return the kind of the sweep stored in ``directory`` (its ``sweep.json``'s function)."""
    spec = RunStore(directory).read_spec() or {}
    return "training" if str(spec.get("function", "")).endswith(":train_run") else "experiments"


def sweep_command(args: argparse.Namespace) -> int:
    """Run ``imitation-game sweep`` or ``train-sweep``; return the exit status."""
    runs = _runs(getattr(args, "kind", "experiments"))
    schema = runs.schema()
    if args.spec is not None:
        overrides = flag_overrides(args.seeds, args.set, args.grid, args.name)
        spec = load_spec(args.spec, schema, overrides)
    elif args.seeds is None:
        what = "--set/--grid without --seeds" if args.set or args.grid else "no sweep"
        raise BadInput(
            f"{what}: give a SPEC.toml, or --seeds with --set/--grid "
            "(e.g. --seeds 3 --set experiment=fig2)"
        )
    else:
        spec = spec_from_flags(schema, args.seeds, args.set, args.grid, args.name)
    if args.jobs is not None and args.jobs < 1:
        raise BadInput(f"--jobs must be at least 1, got {args.jobs}")
    if args.address is not None and args.backend != "ray":
        raise BadInput("--address is for --backend ray")
    out = _checked_out("--out", args.out, create=not args.dry_run)
    if args.dry_run:
        stored = RunStore(out, runs.rows, spec.record_key).finished()
        keys = {run.key for run in spec.runs()}
        grid = ", ".join(f"{name} ({len(values)})" for name, values in spec.grid.items())
        print(
            f"{spec.name}: {len(spec.points())} grid points [{grid or 'no grid'}] x "
            f"{len(spec.seeds)} seeds = {len(keys)} runs; {len(keys & stored)} already in {args.out}"
        )
        return 0
    summary = run_sweep(
        spec, out, runs.function, backend=args.backend, jobs=args.jobs, address=args.address,
        progress=not args.no_progress, rows=runs.rows,
    )  # fmt: skip
    temporary, invalid = summary.cleaned
    if temporary or invalid:
        print(
            f"cleaned {temporary} temporary file(s); moved {invalid} invalid record(s) to "
            f"{out / 'invalid'}"
        )
    print(
        f"{spec.name}: {summary.skipped + summary.finished}/{summary.total} runs stored in "
        f"{args.out} ({summary.finished} now, {summary.skipped} already)"
    )
    if summary.failed:
        key, failure = next(iter(summary.failed.items()))
        last = failure.strip().splitlines()[-1] if failure.strip() else failure
        print(
            f"imitation-game sweep: error: {len(summary.failed)} run(s) failed (details in "
            f"{args.out}/failed/; run again to retry); e.g. {key}: {last}",
            file=sys.stderr,
        )
        return 1
    print(f"next: imitation-game sweep-report {args.out}")
    return 0


def report_command(args: argparse.Namespace) -> int:
    """Run ``imitation-game sweep-report``; return the exit status."""
    directory = Path(args.directory)
    if not directory.is_dir():
        raise BadInput(f"{args.directory}: not a directory")
    out = _checked_out("--out", args.out, create=False) if args.out is not None else None
    runs = _runs(_directory_kind(directory))
    report, written = write_report(
        directory, out=out, x=args.x, hue=args.hue, metric=args.metric, rows=runs.rows,
        key=runs.key(), main=runs.main, default_metrics=runs.metrics, upgrade=runs.upgrade(),
    )  # fmt: skip
    print(written[1].read_text().rstrip())  # summary.md
    if len(report.versions) > 1:
        print(f"\nnote: the runs were played with different versions: {report.versions}")
    print("\nwrote " + ", ".join(str(path) for path in written))
    return 0


def reproduce_command(args: argparse.Namespace) -> int:
    """Run ``imitation-game reproduce``; return the exit status."""
    parameters = _parameters(args.set)
    experiments = _experiments(args.experiments)
    runs, games = args.runs, args.games
    if args.quick:
        runs = QUICK_RUNS if runs is None else runs
        games = QUICK_GAMES if games is None else games
    try:
        check_sizes(runs, games, args.jobs, args.seed)
    except ValueError as error:
        raise BadInput(f"--{error}") from None
    if args.address is not None and args.backend != "ray":
        raise BadInput("--address is for --backend ray")
    out = _checked_out("--out", args.out)
    start = time.perf_counter()
    summary = reproduce(
        experiments,
        out,
        runs=runs,
        games=games,
        seed=args.seed,
        jobs=args.jobs,
        parameters=parameters,
        progress=not args.no_progress,
        figures=not args.no_figures,
        backend=args.backend,
        address=args.address,
    )
    elapsed = time.perf_counter() - start
    print(format_table(summary["experiments"]))
    print(f"\nwrote {args.out}/blocks.csv, summary.json and figures; wall time {elapsed:.1f} s")
    return 0


@contextlib.contextmanager
def _one_line_warnings(prog: str) -> Iterator[None]:
    """Show warnings as one line each on stderr (not Python's two, with a source line)."""

    def show(message: Any, category: Any, *args: Any, **kwargs: Any) -> None:
        print(f"{prog}: warning: {message}", file=sys.stderr)

    with warnings.catch_warnings():
        warnings.showwarning = show
        yield


class _Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C: the workers stop, the finished runs stay, one line is printed."""


@contextlib.contextmanager
def _terminate_as_interrupt(exiting: bool = False) -> Iterator[None]:
    """Inside the block, SIGTERM raises :class:`_Terminated` (handled like Ctrl-C).

    ``exiting``: the process exits right after the block (the console script). From the block's
    end on SIGINT and SIGTERM are ignored: the command's work is done (or already interrupted), and
    a signal during the interpreter's exit, about half a second once numba's kernels are loaded,
    would otherwise turn its status into a death by signal.
    """

    def terminate(signum: int, frame: Any) -> None:
        raise _Terminated

    if threading.current_thread() is not threading.main_thread():
        yield  # signal handlers can only be set from the main thread
        return
    previous = signal.signal(signal.SIGTERM, terminate)
    try:
        yield
    finally:
        if exiting:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
        else:
            signal.signal(signal.SIGTERM, previous)


def _one_line(error: BaseException) -> str:
    if isinstance(error, OSError) and error.strerror:
        where = f"{error.filename}: " if error.filename else ""
        return f"{where}{error.strerror}"
    text = " ".join(str(error).split()) or type(error).__name__
    if isinstance(error, ValueError | RuntimeError | OSError):
        return text
    return f"{type(error).__name__}: {text} (run with --debug for the traceback)"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the console script; return the exit status (0; 1 run failed; 2 bad input; 130 Ctrl-C, 143 SIGTERM).

    Every error is one line on stderr unless ``--debug`` is given (then the traceback).
    """
    return _main(argv, exiting=False)


def run() -> NoReturn:
    """The ``imitation-game`` console script: :func:`main`, then exit with its status.

    Unlike a caller of :func:`main`, the process ends here, so SIGINT and SIGTERM are ignored once
    the command has finished (see ``_terminate_as_interrupt``).
    """
    sys.exit(_main(None, exiting=True))


def _main(argv: Sequence[str] | None, exiting: bool) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    prog = "imitation-game"
    try:
        args = build_parser().parse_args(argv)
        prog = f"imitation-game {args.command}"
        with _one_line_warnings(prog), _terminate_as_interrupt(exiting):
            return args.handler(args)
    except KeyboardInterrupt as interrupt:
        if debug:
            raise
        terminated = isinstance(interrupt, _Terminated)
        print(
            f"{prog}: {'terminated' if terminated else 'interrupted'}; the finished runs are "
            "kept: the same command resumes",
            file=sys.stderr,
        )
        return 143 if terminated else 130
    except Exception as error:
        if debug:
            raise
        # ValueError is bad input (options, specs, the output directory), found before anything
        # runs; the rest is a failure of the run (failed runs, a full disk, another sweep, Ray)
        status = 2 if isinstance(error, ValueError) else 1
        print(f"{prog}: error: {_one_line(error)}", file=sys.stderr)
        return status


if __name__ == "__main__":
    run()
