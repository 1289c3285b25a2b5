"""Differences between the grid points of a sweep, with Welch's t, and the CV at matched repertoire size.

Two questions the sweep tables (:mod:`baselines.sweep.report`) leave to the reader:

* Is the difference between two neighbouring grid points real? :func:`differences` gives, per
  value of one parameter (the others fixed by ``where``), a run measure's mean, sd and runs and
  Welch's t of its difference to the previous value: (mean - previous mean) / the standard error
  of the difference of the two means, with its two-sided p from the t distribution
  (:func:`t_difference`).
* Do two populations share their categories equally well? The CV of a population depends strongly
  on the repertoire size (more categories in the same workspace are closer to each other), so CVs
  at different sizes do not compare. :func:`at_size` reads, per run, the first 100-game block
  where the agents' mean repertoire size reaches ``size`` and gives the CV, the ECV (the CV of
  random categories of the same sizes) and CV / ECV there, across the runs of each value, with
  Welch's t of CV / ECV against the previous value.

``python -m baselines.reproduction.compare DIR --by PARAM [--where NAME=VALUE ...] [--metric M ...]
[--size N ...]`` prints both as markdown tables. Units: CV and ECV are DTW distances (m); sizes
are categories per agent; games are games of the whole population.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from baselines.reproduction.runs import upgrade
from baselines.sweep.report import (
    GridPoint,
    Report,
    TTest,
    build_report,
    sample_stats,
    welch_t,
)
from imitation_env import checks

__all__ = ["at_size", "differences", "main", "markdown", "t_difference"]


def t_difference(a: Sequence[float], b: Sequence[float]) -> TTest | None:
    """Return Welch's t-test of mean(a) - mean(b) (:func:`baselines.sweep.report.welch_t`).

    t = (mean(a) - mean(b)) / sqrt(sd(a)^2 / n_a + sd(b)^2 / n_b) (sample sds, ddof 1), with its
    Welch degrees of freedom and two-sided p. Non-finite values are left out; None if either side
    has fewer than 2 values or both have no spread.
    """
    x, y = sample_stats(a), sample_stats(b)
    if x.n < 2 or y.n < 2:
        return None
    assert x.mean is not None
    assert y.mean is not None
    return welch_t(x.mean - y.mean, (x.sem, x.n), (y.sem, y.n))


def _test(a: Sequence[float], previous: Sequence[float] | None) -> dict[str, float | None]:
    test = None if previous is None else t_difference(a, previous)
    return {"t": None, "p": None} if test is None else {"t": test.t, "p": test.p}


def _matches(value: Any, wanted: str) -> bool:
    return str(value).lower() == wanted.lower()


def _points(
    report: Report, by: str, where: Mapping[str, str] | None
) -> list[tuple[Any, GridPoint]]:
    """The grid points with ``where``, one per value of ``by``, in the report's order."""
    report.parameter(by, "by")
    where = dict(where or {})
    for name in where:
        report.parameter(name, "where")
    index = {name: i for i, name in enumerate(report.parameters)}
    chosen = [
        point
        for point in report.points
        if all(_matches(point.values[index[n]], v) for n, v in where.items())
    ]
    if not chosen:
        raise ValueError(f"no grid point has {where}")
    values = [point.values[index[by]] for point in chosen]
    if len({repr(v) for v in values}) != len(values):
        free = [n for n in report.parameters if n != by and n not in where]
        raise ValueError(f"several grid points per value of {by!r}: fix {free} with where")
    return list(zip(values, chosen, strict=True))


def _stats(values: Sequence[float]) -> dict[str, Any]:
    stats = sample_stats(values)
    return {"mean": stats.mean, "sd": stats.sd, "runs": stats.n}


def differences(
    report: Report, by: str, metric: str, where: Mapping[str, str] | None = None
) -> list[dict[str, Any]]:
    """Return, per value of ``by`` (``where`` fixing the other parameters), a run measure's stats.

    Each entry: ``value``, ``mean``, ``sd``, ``runs`` of ``metric`` (a :class:`Report` run measure,
    e.g. ``success_overall``), ``t`` and ``p``: :func:`t_difference` to the previous value (None
    for the first).
    """
    metric = report.metric(metric)
    entries: list[dict[str, Any]] = []
    previous: list[float] | None = None
    for value, point in _points(report, by, where):
        runs = [run.get(metric, math.nan) for run in point.runs]
        entries.append({"value": value, **_stats(runs), **_test(runs, previous)})
        previous = runs
    return entries


def at_size(
    report: Report, by: str, size: float, where: Mapping[str, str] | None = None
) -> list[dict[str, Any]]:
    """Return, per value of ``by``, the CV, ECV and CV / ECV where the repertoires reach ``size``.

    Per run: the first block whose mean repertoire size (``categories``) is at least ``size`` and
    whose CV was measured; runs that never reach it are left out. Each entry: ``value``,
    ``reached`` (runs that reached it) of ``runs``, and the stats (mean, sd, runs) of ``games`` (the
    block's end), ``cv``, ``ecv`` and ``ratio`` (CV / ECV per run), with ``t`` and ``p``:
    :func:`t_difference` of the ratio to the previous value that has one.
    """
    checks.number("size (categories)", size, 0.0, low_open=True)
    missing = [m for m in ("categories", "cv", "ecv") if m not in report.measures]
    if missing:
        raise ValueError(f"the sweep's rows have no {missing} (was the CV measured?)")
    entries: list[dict[str, Any]] = []
    previous: list[float] | None = None
    for value, point in _points(report, by, where):
        picked: dict[str, list[float]] = {"games": [], "cv": [], "ecv": [], "ratio": []}
        categories, cv, ecv = (point.curves[m] for m in ("categories", "cv", "ecv"))
        for run in range(categories.shape[0]):
            usable = (categories[run] >= size) & np.isfinite(cv[run]) & np.isfinite(ecv[run])
            usable &= ecv[run] > 0
            if not usable.any():
                continue
            block = int(np.argmax(usable))
            picked["games"].append(float(point.games[block]))
            picked["cv"].append(float(cv[run, block]))
            picked["ecv"].append(float(ecv[run, block]))
            picked["ratio"].append(float(cv[run, block] / ecv[run, block]))
        entry: dict[str, Any] = {
            "value": value,
            "reached": len(picked["ratio"]),
            "runs": int(categories.shape[0]),
        }
        entry.update({name: _stats(values) for name, values in picked.items()})
        entry.update(t=None, p=None)
        if picked["ratio"]:
            entry.update(_test(picked["ratio"], previous))
            previous = picked["ratio"]
        entries.append(entry)
    return entries


def _pm(stats: Mapping[str, Any], digits: int) -> str:
    if stats["mean"] is None:
        return "-"
    sd = "" if stats["sd"] is None else f" +- {stats['sd']:.{digits}f}"
    return f"{stats['mean']:.{digits}f}{sd}"


def _t(entry: Mapping[str, Any]) -> str:
    if entry["t"] is None:
        return "-"
    return f"{entry['t']:+.1f} (p {entry['p']:.2g})"


def markdown(
    by: str,
    metrics: Mapping[str, Sequence[Mapping[str, Any]]],
    sizes: Mapping[float, Sequence[Mapping[str, Any]]],
) -> str:
    """Return :func:`differences` (per metric) and :func:`at_size` (per size) entries as markdown."""
    lines: list[str] = []
    for metric, entries in metrics.items():
        lines += [
            f"{metric}:",
            "",
            f"| {by} | runs | mean +- sd | Welch t vs previous (p) |",
            "|---|---|---|---|",
        ]
        for e in entries:
            lines.append(f"| {e['value']} | {e['runs']} | {_pm(e, 4)} | {_t(e)} |")
        lines.append("")
    for size, entries in sizes.items():
        lines += [
            f"at a mean repertoire size of {size:g} categories:",
            "",
            f"| {by} | runs reaching it | games | CV | ECV | CV / ECV | Welch t vs previous (p) |",
            "|---|---|---|---|---|---|---|",
        ]
        for e in entries:
            lines.append(
                f"| {e['value']} | {e['reached']} of {e['runs']} | {_pm(e['games'], 0)} | "
                f"{_pm(e['cv'], 3)} | {_pm(e['ecv'], 3)} | {_pm(e['ratio'], 3)} | {_t(e)} |"
            )
        lines.append("")
    return "\n".join(lines)


def _where(pairs: Sequence[str]) -> dict[str, str]:
    where = {}
    for pair in pairs:
        name, sep, value = pair.partition("=")
        if not sep or not name:
            raise ValueError(f"--where takes NAME=VALUE, got {pair!r}")
        where[name] = value
    return where


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: print the tables of :func:`differences` and :func:`at_size` (module docstring)."""
    parser = argparse.ArgumentParser(prog="python -m baselines.reproduction.compare")
    parser.add_argument("directory", type=Path, help="a sweep directory")
    parser.add_argument("--by", required=True, help="the parameter whose values are compared")
    parser.add_argument("--where", action="append", default=[], help="NAME=VALUE: fix a parameter")
    parser.add_argument("--metric", action="append", default=[], help="a run measure")
    parser.add_argument("--size", action="append", type=float, default=[], help="categories")
    args = parser.parse_args(argv)
    try:
        report = build_report(args.directory, upgrade=upgrade)
        where = _where(args.where)
        metrics = {m: differences(report, args.by, m, where) for m in args.metric}
        sizes = {s: at_size(report, args.by, s, where) for s in args.size}
    except ValueError as error:
        parser.exit(2, f"{parser.prog}: error: {error}\n")
    print(markdown(args.by, metrics, sizes))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
