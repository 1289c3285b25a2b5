"""Differences between the grid points of a sweep, with z-scores, and the CV at matched repertoire size.

Two questions the sweep tables (:mod:`baselines.sweep.report`) leave to the reader:

* Is the difference between two neighbouring grid points real? :func:`differences` gives, per
  value of one parameter (the others fixed by ``where``), a run measure's mean, sd and runs and the
  z-score of its difference to the previous value: (mean - previous mean) / the standard error of
  the difference of the two means (:func:`z_difference`).
* Do two populations share their categories equally well? The CV of a population depends strongly
  on the repertoire size (more categories in the same workspace are closer to each other), so CVs
  at different sizes do not compare. :func:`at_size` reads, per run, the first 100-game block
  where the agents' mean repertoire size reaches ``size`` and gives the CV, the ECV (the CV of
  random categories of the same sizes) and CV / ECV there, across the runs of each value, with the
  z-score of CV / ECV against the previous value.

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

from baselines.sweep.report import GridPoint, Report, build_report, sample_stats

__all__ = ["at_size", "differences", "main", "markdown", "z_difference"]


def z_difference(a: Sequence[float], b: Sequence[float]) -> float | None:
    """Return (mean(a) - mean(b)) / sqrt(sd(a)^2 / n_a + sd(b)^2 / n_b) (sample sds, ddof 1).

    Non-finite values are left out; None if either side has fewer than 2 values or both have no
    spread.
    """
    x = np.asarray(a, dtype=np.float64)
    y = np.asarray(b, dtype=np.float64)
    x, y = x[np.isfinite(x)], y[np.isfinite(y)]
    if x.size < 2 or y.size < 2:
        return None
    se = math.sqrt(x.var(ddof=1) / x.size + y.var(ddof=1) / y.size)
    return None if se == 0 else float((x.mean() - y.mean()) / se)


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
    e.g. ``success_overall``) and ``z``, the :func:`z_difference` to the previous value (None for
    the first).
    """
    metric = report.metric(metric)
    entries: list[dict[str, Any]] = []
    previous: list[float] | None = None
    for value, point in _points(report, by, where):
        runs = [run.get(metric, math.nan) for run in point.runs]
        z = None if previous is None else z_difference(runs, previous)
        entries.append({"value": value, **_stats(runs), "z": z})
        previous = runs
    return entries


def at_size(
    report: Report, by: str, size: float, where: Mapping[str, str] | None = None
) -> list[dict[str, Any]]:
    """Return, per value of ``by``, the CV, ECV and CV / ECV where the repertoires reach ``size``.

    Per run: the first block whose mean repertoire size (``categories``) is at least ``size`` and
    whose CV was measured; runs that never reach it are left out. Each entry: ``value``,
    ``reached`` (runs that reached it) of ``runs``, and the stats (mean, sd, runs) of ``games`` (the
    block's end), ``cv``, ``ecv`` and ``ratio`` (CV / ECV per run), with ``z``: the
    :func:`z_difference` of the ratio to the previous value that has one.
    """
    if isinstance(size, bool) or not isinstance(size, int | float) or not size > 0:
        raise ValueError(f"size must be a positive number of categories, got {size!r}")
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
        entry["z"] = None
        if picked["ratio"]:
            if previous is not None:
                entry["z"] = z_difference(picked["ratio"], previous)
            previous = picked["ratio"]
        entries.append(entry)
    return entries


def _pm(stats: Mapping[str, Any], digits: int) -> str:
    if stats["mean"] is None:
        return "-"
    sd = "" if stats["sd"] is None else f" +- {stats['sd']:.{digits}f}"
    return f"{stats['mean']:.{digits}f}{sd}"


def _z(z: float | None) -> str:
    return "-" if z is None else f"{z:+.1f}"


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
            f"| {by} | runs | mean +- sd | z vs previous |",
            "|---|---|---|---|",
        ]
        for e in entries:
            lines.append(f"| {e['value']} | {e['runs']} | {_pm(e, 4)} | {_z(e['z'])} |")
        lines.append("")
    for size, entries in sizes.items():
        lines += [
            f"at a mean repertoire size of {size:g} categories:",
            "",
            f"| {by} | runs reaching it | games | CV | ECV | CV / ECV | z vs previous |",
            "|---|---|---|---|---|---|---|",
        ]
        for e in entries:
            lines.append(
                f"| {e['value']} | {e['reached']} of {e['runs']} | {_pm(e['games'], 0)} | "
                f"{_pm(e['cv'], 3)} | {_pm(e['ecv'], 3)} | {_pm(e['ratio'], 3)} | {_z(e['z'])} |"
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
        report = build_report(args.directory)
        where = _where(args.where)
        metrics = {m: differences(report, args.by, m, where) for m in args.metric}
        sizes = {s: at_size(report, args.by, s, where) for s in args.size}
    except ValueError as error:
        parser.exit(2, f"{parser.prog}: error: {error}\n")
    print(markdown(args.by, metrics, sizes))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
