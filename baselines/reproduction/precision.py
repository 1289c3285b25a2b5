"""The paper's headline numbers from many runs: our mean and sd known well, against the paper's.

The figures keep the paper's numbers of runs (10 for figures 2 and 3): the sd of 10 runs is
uncertain by about a quarter of itself, enough to move a comparison with the paper across the
line. :func:`tabulate` reads a sweep directory of the experiments with their defaults (the
``experiment`` parameter varying, nothing else; ``sweeps/precision.toml``: 100 runs of each) and
gives, per experiment and measure (:data:`MEASURES`):

* ``mean``, ``sd``, ``sem``, ``runs``, ``min``, ``max`` across runs, and ``sd_interval``: the 95%
  confidence interval of the sd (chi-square, for normally distributed values);
* where the paper gives the number (:data:`~baselines.reproduction.experiments.PAPER_PRINTED`;
  for the categories each count of :data:`~baselines.reproduction.experiments.PAPER_COUNTS`),
  ``comparison``: :func:`baselines.reproduction.summary.compare_to_paper` (Welch's t at both ends
  of the paper's rounding interval, under both readings of its "+-"), with the count's ``text``;

and per experiment ``correlation``: Pearson's r between the runs' categories at the end and
their success, with its two-sided p (do runs with more categories succeed less?).

``python -m baselines.reproduction.precision DIR --out OUT`` prints the table and writes
``OUT/precision.json`` and ``OUT/precision.md``. Units: categories per agent; success a fraction.
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from baselines.reproduction.experiments import EXPERIMENTS, PAPER_COUNTS, PAPER_PRINTED, PAPER_RUNS
from baselines.reproduction.runs import upgrade
from baselines.reproduction.summary import compare_to_paper
from baselines.sweep.report import build_report, sample_stats
from baselines.sweep.store import RunStore

__all__ = ["MEASURES", "main", "markdown", "tabulate", "write"]

MEASURES: dict[str, tuple[str, str]] = {
    "categories": ("categories_final", "categories at the end"),
    "categories_overall": ("categories_overall", "categories averaged over the run"),
    "success": ("success_overall", "imitative success over all games"),
}
"""Our measure name -> (the sweep report's run measure, its label)."""


def _sd_interval(sd: float | None, n: int) -> list[float] | None:
    if sd is None or n < 2:
        return None
    from scipy import stats  # here, not at the top: as in the summary, only when needed

    low, high = stats.chi2.ppf([0.975, 0.025], n - 1)
    return [sd * math.sqrt((n - 1) / low), sd * math.sqrt((n - 1) / high)]


def _correlation(x: Sequence[float], y: Sequence[float]) -> dict[str, float | None]:
    from scipy import stats

    if len(x) < 3 or len(set(x)) < 2 or len(set(y)) < 2:
        return {"r": None, "p": None, "runs": len(x)}
    result = stats.pearsonr(x, y)
    return {"r": float(result.statistic), "p": float(result.pvalue), "runs": len(x)}


def tabulate(directory: str | Path) -> dict[str, dict[str, Any]]:
    """Return ``{experiment: {"measures": {measure: entry}, "correlation": ...}}`` (module docstring).

    Raises ValueError when the directory's runs vary in anything but the experiment (the numbers
    must be the experiments' defaults) or hold no experiment with a paper number.
    """
    report = build_report(directory, upgrade=upgrade)
    if report.parameters not in ([], ["experiment"]):
        raise ValueError(
            f"{directory}: the runs must differ in the experiment only, not in {report.parameters}"
        )
    # one experiment only: it varies nowhere, so the report does not name it; its records do
    only = (
        None if report.parameters else RunStore(directory, upgrade=upgrade).records()[0]["resolved"]
    )
    table: dict[str, dict[str, Any]] = {}
    for point in report.points:
        name = point.values[0] if only is None else only.get("experiment")
        if name not in EXPERIMENTS:
            continue
        measures: dict[str, Any] = {}
        values: dict[str, list[float]] = {}
        for measure, (column, label) in MEASURES.items():
            runs = [run[column] for run in point.runs if math.isfinite(run.get(column, math.nan))]
            values[measure] = runs
            stats = sample_stats(runs)
            entry: dict[str, Any] = {
                "label": label,
                "mean": stats.mean,
                "sd": stats.sd,
                "sem": stats.sem,
                "runs": stats.n,
                "min": min(runs) if runs else None,
                "max": max(runs) if runs else None,
                "sd_interval": _sd_interval(stats.sd, stats.n),
            }
            key = measure.partition("_")[0]
            printed = PAPER_PRINTED.get(name, {}).get(key)
            counts = PAPER_COUNTS.get(name, {})
            compared = printed is not None and (key != "categories" or measure in counts)
            if compared and runs:
                assert printed is not None
                comparison = compare_to_paper(runs, *printed, PAPER_RUNS[name][0])
                if measure in counts:
                    comparison["text"] = counts[measure]
                entry["comparison"] = comparison
            measures[measure] = entry
        table[name] = {
            "measures": measures,
            "correlation": _correlation(values["categories"], values["success"]),
        }
    if not any(name in PAPER_PRINTED for name in table):
        raise ValueError(f"{directory}: no runs of an experiment the paper gives numbers for")
    return table


def _t(comparison: dict[str, Any], reading: str) -> str:
    ends = comparison[f"t_{reading}"]
    if ends is None:
        return "-"
    verdict = "consistent" if comparison[f"consistent_{reading}"] else "not consistent"
    return (
        f"{ends[0]:+.1f} .. {ends[1]:+.1f} (df {comparison[f'df_{reading}']:.0f}, p "
        f"{comparison[f'p_{reading}']:.2g}: {verdict})"
    )


def markdown(table: dict[str, dict[str, Any]]) -> str:
    """Return :func:`tabulate`'s table as markdown, one line per experiment and measure."""
    lines = [
        "| experiment | measure | paper (interval) | ours: mean +- sd (runs) | sd 95% interval "
        "| min .. max | t if +- is sd | t if +- is SEM |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, entry in table.items():
        for measure, m in entry["measures"].items():
            if m["mean"] is None:
                continue
            digits = 3 if measure == "success" else 2
            sd = "-" if m["sd"] is None else f"{m['sd']:.{digits}f}"
            ours = f"{m['mean']:.{digits}f} +- {sd} ({m['runs']})"
            band = m["sd_interval"]
            band_text = "-" if band is None else f"{band[0]:.{digits}f} - {band[1]:.{digits}f}"
            spread = f"{m['min']:.{digits}f} .. {m['max']:.{digits}f}"
            c = m.get("comparison")
            if c is None:
                paper, by_sd, by_sem = "-", "-", "-"
            else:
                low, high = c["paper_interval"]
                pm = "" if c["paper_pm"] is None else f" +- {c['paper_pm']:g}"
                paper = f"{c['paper']:g}{pm} ([{low:g}, {high:g}])"
                if "t_if_exact" in c:
                    by_sd, by_sem = _t(c, "if_exact") + " (no +-: exact)", ""
                else:
                    by_sd, by_sem = _t(c, "if_pm_is_sd"), _t(c, "if_pm_is_sem")
            lines.append(
                f"| {name} | {m['label']} | {paper} | {ours} | {band_text} | {spread} | {by_sd} "
                f"| {by_sem} |"
            )
    lines.append("")
    lines.append(
        "t: Welch's t of (ours - paper) against the low and the high end of the paper's rounding "
        "interval, its degrees of freedom and the two-sided p at the nearer end (1 if ours lies "
        "inside); consistent: p >= 0.05. sd 95% interval: chi-square, for normal values."
    )
    correlations = [
        f"{name} r = {c['r']:+.2f} (p {c['p']:.2g}, {c['runs']} runs)"
        for name, entry in table.items()
        if (c := entry["correlation"])["r"] is not None
    ]
    if correlations:
        lines.append("")
        lines.append(
            "Across runs, categories at the end against success: " + "; ".join(correlations) + "."
        )
    return "\n".join(lines)


def write(table: dict[str, dict[str, Any]], out: str | Path) -> list[Path]:
    """Write ``precision.json`` and ``precision.md`` into ``out``; return their paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "precision.json", out / "precision.md"]
    paths[0].write_text(json.dumps(table, indent=1) + "\n")
    paths[1].write_text(markdown(table) + "\n")
    return paths


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: tabulate a sweep directory and write the outputs (module docstring)."""
    parser = argparse.ArgumentParser(prog="python -m baselines.reproduction.precision")
    parser.add_argument("directory", type=Path, help="a sweep directory (sweeps/precision.toml)")
    parser.add_argument("--out", required=True, type=Path, help="output directory")
    args = parser.parse_args(argv)
    try:
        table = tabulate(args.directory)
    except ValueError as error:
        parser.exit(2, f"{parser.prog}: error: {error}\n")
    print(markdown(table))
    for path in write(table, args.out):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
