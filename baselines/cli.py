"""The ``imitation-game`` console script.

``imitation-game reproduce`` plays the paper's experiments (:mod:`baselines.experiments`) through
the environment's PettingZoo loop, in parallel (:mod:`baselines.runner`), writes ``blocks.csv``,
``summary.json`` and the figures into ``--out`` and prints the paper's numbers beside ours::

    imitation-game reproduce --quick                 # a minute or two on 2 cores
    imitation-game reproduce --out results/paper     # the paper's run counts (10, 10, 100, 10)
    imitation-game reproduce --experiments fig2 fig4 --runs 3 --games 4000 --jobs 2
    imitation-game reproduce --set noise_mode=relative --set shift_rate=0.3

Options: ``--experiments`` (names, space- or comma-separated; default all: fig2 fig3 fig4 fig5
fig6 fig6_5agents), ``--runs`` and ``--games`` (override every experiment's), ``--seed`` (base seed,
default 0), ``--out`` (default ``results/``), ``--jobs`` (default: all cores), ``--quick`` (a preset
of :data:`QUICK_RUNS` runs of :data:`QUICK_GAMES` games, unless ``--runs``/``--games`` are given),
``--set NAME=VALUE`` (override a :class:`~baselines.parameters.GameParameters` field), ``--no-progress``,
``--no-figures``, ``--backend local|ray|serial`` and ``--address ADDR`` (where the runs are played:
:mod:`baselines.sweep.backends`). Finished runs in ``--out`` are reused (see :mod:`baselines.runner`).
Exit status: 0, 1 when runs failed (run again to retry them) or another process writes into
``--out``, 2 for bad options.

``imitation-game sweep`` and ``sweep-report`` are registered from :mod:`baselines.sweep.cli`.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from collections.abc import Sequence

from baselines.experiments import DERIVED, EXPERIMENTS
from baselines.parameters import GameParameters

__all__ = ["QUICK_GAMES", "QUICK_RUNS", "main"]

ALL_EXPERIMENTS = ("fig2", "fig3", "fig4", "fig5", "fig6", "fig6_5agents")
QUICK_RUNS = 2
QUICK_GAMES = 10000


def _parameters(assignments: Sequence[str]) -> GameParameters:
    fields = {field.name: field for field in dataclasses.fields(GameParameters)}
    values = {}
    for assignment in assignments:
        name, sep, text = assignment.partition("=")
        if not sep or name not in fields:
            raise ValueError(
                f"--set expects NAME=VALUE with NAME one of {sorted(fields)}, got {assignment!r}"
            )
        default = getattr(GameParameters(), name)
        try:
            values[name] = type(default)(text) if not isinstance(default, str) else text
        except ValueError:
            raise ValueError(f"--set {name}: {text!r} is not a {type(default).__name__}") from None
    return GameParameters(**values)


def _experiments(values: Sequence[str] | None) -> list[str]:
    if not values:
        return list(ALL_EXPERIMENTS)
    names = [name for value in values for name in value.split(",") if name]
    known = set(EXPERIMENTS) | set(DERIVED)
    unknown = [name for name in names if name not in known]
    if unknown:
        raise ValueError(f"unknown experiment(s) {unknown}; known: {sorted(known)}")
    return names


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="imitation-game", description=__doc__.split("\n\n")[0])
    commands = parser.add_subparsers(dest="command", required=True)
    rep = commands.add_parser("reproduce", help="reproduce the paper's figures 2-6 and numbers")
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
    return parser


def _register_sweep_commands(commands: argparse._SubParsersAction) -> None:
    """Add ``sweep`` and ``sweep-report`` (:mod:`baselines.sweep.cli`); they set ``args.handler``."""
    from baselines.sweep.cli import register

    register(commands)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the console script; return the exit status."""
    from baselines.runner import reproduce
    from baselines.summary import format_table

    parser = _parser()
    args = parser.parse_args(argv)
    if getattr(args, "handler", None) is not None:  # sweep, sweep-report: baselines.sweep.cli
        return args.handler(args)
    try:
        parameters = _parameters(args.set)
        experiments = _experiments(args.experiments)
        runs, games = args.runs, args.games
        if args.quick:
            runs = QUICK_RUNS if runs is None else runs
            games = QUICK_GAMES if games is None else games
        start = time.perf_counter()
        summary = reproduce(
            experiments,
            args.out,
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
    except ValueError as error:
        parser.error(str(error))
    except RuntimeError as error:  # failed runs, another process writing into --out, no Ray
        print(f"imitation-game reproduce: error: {error}", file=sys.stderr)
        return 1
    elapsed = time.perf_counter() - start
    print(format_table(summary["experiments"]))
    print(f"\nwrote {args.out}/blocks.csv, summary.json and figures; wall time {elapsed:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
