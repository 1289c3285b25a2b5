"""Figure 6 under every reading of sections 5.1/5.2 the text supports: the table and the curves.

The game without feedback (section 5.2) is described in a few sentences that leave four choices
open. :data:`READINGS` names each choice, its values and the sentences that support each value;
:func:`tabulate` reads the runs of sweeps over these switches (``sweeps/fig6_readings.toml``,
``sweeps/fig6_long.toml``; any sweep directory of the ``fig6`` experiment) and gives, per reading
(one combination of the switches), the number of categories over time (mean, sd, SEM across runs
at 5000 games and every 10000 games), the growth of the repertoire over the last 10000 games of the
longest runs (:func:`growth`, with its t against no growth), the success over the first 10000
games, and Welch's t against the paper's
9.04 +- 0.89 categories and 0.82 +- 0.01 success at 10000 games under both readings of its "+-",
at the end of its rounding interval nearer ours
(:func:`baselines.reproduction.summary.compare_to_paper`, 100 runs).

``python -m baselines.reproduction.readings DIR [DIR ...] --out OUT`` writes ``OUT/fig6_readings.md``
(the table), ``OUT/fig6_readings.json`` and ``OUT/fig6_readings.png`` (categories against games,
one line per reading, +-1 sd band).
"""

from __future__ import annotations

import argparse
import json
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from baselines.reproduction.experiments import PAPER_PRINTED, PAPER_RUNS
from baselines.reproduction.runs import ROW_SCHEMA, resolve, upgrade
from baselines.reproduction.summary import compare_to_paper
from baselines.sweep.report import markdown_cell, plot_text, sample_stats, welch_t, write_figure
from baselines.sweep.store import InvalidRecordWarning, KeyFunction, RunStore, atomic_write_text
from imitation_env import checks

__all__ = ["READINGS", "SWITCHES", "growth", "main", "markdown", "tabulate", "write"]

SWITCHES = ("success_rule", "imitator_random_add", "failure_rule", "high_success")
"""The run parameters that make a reading (the rest are the reproduction's defaults)."""

READINGS: dict[str, dict[str, Any]] = {
    "success_rule": {
        "default": "none",
        "values": {
            "none": "5.2: 'The initiator shifts its original action category a towards the action "
            "category a'_rec of the observed imitation.' On a success a'_rec is a: the shift is "
            "the identity.",
            "shift_observation": "5.1: 'If the initiator's action category and the "
            "categorization of the imitation are equal [...] the initiator adapts its categories "
            "to resemble the imitated action even more.' Uncalibrated, the initiator knows the "
            "imitated action only as O2, so a's observation moves towards O2.",
        },
    },
    "imitator_random_add": {
        "default": True,
        "values": {
            True: "3: 'Agents are forced to invent and share new random action categories because "
            "with a small probability (e.g. 0.02) new random action categories are added to their "
            "repertoire'; 5.1: 'Both initiator and imitator are keeping success scores, removing "
            "bad actions and randomly adding new actions.'",
            False: "5.2: 'the initiator updates its action categories and the imitator does not.'",
        },
    },
    "failure_rule": {
        "default": "high_success_shift",
        "values": {
            "high_success_shift": "5.2: 'In case of a failure, this same shift can be done in case "
            "of an action category a with high success. If the action category a does not have "
            "high success, it is not useful to add a new action category [...] no new action "
            "category is added.' (no update is named for low success)",
            "always_shift": "The same sentences read as ruling out only the addition: the shift "
            "is done on every failure.",
        },
    },
    "high_success": {
        "default": 0.5,
        "values": {
            0.5: "3: 'has been successful in the past (i.e. its success-ratio is above 0.5)'.",
            0.7: "3: a category 'not successfully imitated' is one whose success ratio is below "
            "0.7 (the removal rule).",
        },
    },
}
"""Each open choice of sections 5.1/5.2: its default (our reading) and the text behind each value."""

_MARKS = (5000, 10000, 20000, 30000, 40000, 50000)


def _reading_of(resolved: dict[str, Any]) -> tuple[Any, ...]:
    return tuple(resolved[name] for name in SWITCHES)


def _label(reading: Sequence[Any]) -> str:
    changes = [
        f"{name}={value}"
        for name, value in zip(SWITCHES, reading, strict=True)
        if value != READINGS[name]["default"]
    ]
    return ", ".join(changes) if changes else "default"


def _stats(values: Sequence[float]) -> dict[str, float | None]:
    stats = sample_stats(values)
    return {"mean": stats.mean, "sd": stats.sd, "sem": stats.sem, "runs": stats.n}


def growth(runs: Sequence[Sequence[dict[str, Any]]], span: int = 10000) -> dict[str, Any] | None:
    """Return how fast the repertoire still grows at the end of ``runs`` (categories per 1000 games).

    Per run: (categories at its last block - categories ``span`` games earlier) / (span / 1000);
    the runs must all have the same length, at least ``2 * span`` games (so the measured stretch is
    past the first ``span`` games), else None. Returns ``from``/``to`` (games), ``mean``, ``sd``,
    ``sem``, ``runs`` of the per-run rates, ``t`` = mean / SEM and its two-sided ``p`` (the
    t-test against a repertoire that no longer grows, :func:`baselines.sweep.report.welch_t`;
    None for one run or no spread).
    """
    span = checks.integer("span (games)", span, 1)
    if not runs:
        return None
    lengths = {rows[-1]["games"] for rows in runs}
    if len(lengths) != 1:
        raise ValueError(f"runs of different lengths {sorted(lengths)}: pass runs of one length")
    end = lengths.pop()
    if end < 2 * span:
        return None
    start = end - span
    rates = []
    for rows in runs:
        at = {row["games"]: row["categories"] for row in rows}
        if start not in at:
            raise ValueError(f"a run has no block ending at game {start}")
        rates.append((at[end] - at[start]) / (span / 1000))
    stats = _stats(rates)
    mean, sem = stats["mean"], stats["sem"]
    test = None if mean is None else welch_t(mean, (sem, len(rates)))
    t, p = (None, None) if test is None else (test.t, test.p)
    return {"from": start, "to": end, **stats, "t": t, "p": p}


def tabulate(
    directories: Sequence[str | Path], key: KeyFunction | None = None
) -> list[dict[str, Any]]:
    """Return one entry per reading found in the sweep ``directories`` (fig6 runs only).

    Only valid records count, read as a sweep's are (:class:`~baselines.sweep.store.RunStore`
    with :data:`~baselines.reproduction.runs.ROW_SCHEMA`; ``key``: its key function, if any); a
    record without the values its run used (``resolved``, older records) gets them from its
    parameters (:func:`~baselines.reproduction.runs.resolve`), and one whose values do not say
    its reading is left out with an :class:`~baselines.sweep.store.InvalidRecordWarning`.

    Each entry: ``reading`` (the switches' values), ``label``, ``runs`` per games length,
    ``categories`` ``{games: {mean, sd, sem, runs}}`` over every run that reached those games,
    ``curve`` (games, mean, sd of the categories per 100-game block, over the runs of the longest
    length), ``growth`` (:func:`growth` of the runs of the longest length), and ``at_10000``:
    :func:`compare_to_paper` of the categories and of the success over the first 10000 games, for
    the runs that reached 10000 games.
    """
    groups: dict[tuple[Any, ...], list[list[dict[str, Any]]]] = {}
    for directory in directories:
        store = RunStore(directory, ROW_SCHEMA, key, upgrade)
        for record in store.records():
            resolved = record.get("resolved")
            if resolved is None:
                try:
                    resolved = resolve(record["parameters"])
                except (TypeError, ValueError, KeyError) as error:
                    warnings.warn(
                        f"{store.path(record['key'])}: its parameters do not say its reading "
                        f"({type(error).__name__}: {error}); not counted",
                        InvalidRecordWarning,
                        stacklevel=2,
                    )
                    continue
            if resolved.get("experiment") != "fig6" or resolved.get("num_agents") != 2:
                continue
            missing = [name for name in SWITCHES if name not in resolved]
            if missing:
                warnings.warn(
                    f"{store.path(record['key'])}: resolved has no {missing}; not counted",
                    InvalidRecordWarning,
                    stacklevel=2,
                )
                continue
            groups.setdefault(_reading_of(resolved), []).append(record["rows"])
    if not groups:
        raise ValueError(f"no runs of fig6 with 2 agents in {list(map(str, directories))}")
    paper_categories = PAPER_PRINTED["fig6"]["categories"]
    paper_success = PAPER_PRINTED["fig6"]["success"]
    paper_runs = PAPER_RUNS["fig6"][0]
    entries = []
    for reading, runs in sorted(groups.items(), key=lambda item: _label(item[0]) != "default"):
        lengths = sorted({rows[-1]["games"] for rows in runs})
        categories = {}
        for mark in _MARKS:
            at = [row["categories"] for rows in runs for row in rows if row["games"] == mark]
            if at:
                categories[str(mark)] = _stats(at)
        early = [rows for rows in runs if rows[-1]["games"] >= 10000]
        at_10000 = None
        if early:
            cats = [next(r["categories"] for r in rows if r["games"] == 10000) for rows in early]
            success = [float(np.mean([r["success"] for r in rows[:100]])) for rows in early]
            at_10000 = {
                "categories": compare_to_paper(
                    cats, paper_categories[0], paper_categories[1], paper_runs
                ),
                "success": compare_to_paper(
                    success, paper_success[0], paper_success[1], paper_runs
                ),
            }
        longest = [rows for rows in runs if rows[-1]["games"] == lengths[-1]]
        values = np.array([[row["categories"] for row in rows] for rows in longest])
        curve = {
            "games": [row["games"] for row in longest[0]],
            "mean": values.mean(axis=0).tolist(),
            "sd": (values.std(axis=0, ddof=1) if len(longest) > 1 else 0 * values[0]).tolist(),
            "runs": len(longest),
        }
        entries.append(
            {
                "reading": dict(zip(SWITCHES, reading, strict=True)),
                "label": _label(reading),
                "runs": {str(n): sum(rows[-1]["games"] == n for rows in runs) for n in lengths},
                "categories": categories,
                "curve": curve,
                "growth": growth(longest),
                "at_10000": at_10000,
            }
        )
    return entries


def _fmt(stats: dict[str, Any] | None, digits: int = 1) -> str:
    if not stats:
        return "-"
    sd = "" if stats["sd"] is None else f" +- {stats['sd']:.{digits}f}"
    return f"{stats['mean']:.{digits}f}{sd} ({stats['runs']})"


def _z(comparison: dict[str, Any]) -> str:
    sd, sem = comparison["t_nearest_if_pm_is_sd"], comparison["t_nearest_if_pm_is_sem"]
    return "-" if sd is None else f"{sd:+.1f} / {sem:+.1f}"


def _growth_text(rate: dict[str, Any] | None) -> str:
    if rate is None:
        return "-"
    sd = "" if rate["sd"] is None else f" +- {rate['sd']:.2f}"
    t = "" if rate["t"] is None else f" (t = {rate['t']:+.1f})"
    return f"{rate['mean']:.2f}{sd}{t}"


def markdown(entries: Sequence[dict[str, Any]]) -> str:
    """Return the table of :func:`tabulate`'s entries as markdown."""
    lines = [
        "| reading | categories at 5000 | at 10000 | t (sd / SEM) | success (first 10000) "
        "| t (sd / SEM) | at 20000 | at 30000 | at 40000 | at 50000 | growth at the end (t) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for entry in entries:
        c, at = entry["categories"], entry["at_10000"]
        success = "-" if at is None else (
            f"{at['success']['ours_mean']:.3f} +- {at['success']['ours_sd'] or 0:.3f}"
        )  # fmt: skip
        lines.append(
            f"| {markdown_cell(entry['label'])} | {_fmt(c.get('5000'))} | {_fmt(c.get('10000'))} | "
            f"{'-' if at is None else _z(at['categories'])} | {success} | "
            f"{'-' if at is None else _z(at['success'])} | {_fmt(c.get('20000'))} | "
            f"{_fmt(c.get('30000'))} | {_fmt(c.get('40000'))} | {_fmt(c.get('50000'))} | "
            f"{_growth_text(entry['growth'])} |"
        )
    lines.append("")
    lines.append(
        "Categories: mean +- sd (runs) across runs at that game; paper at 10000: 9.04 +- 0.89 "
        "categories, success 0.82 +- 0.01 (100 runs); t: Welch's t of (ours - paper) at the end "
        "of the paper's rounding interval nearer ours (9.04: [9.035, 9.045]; 0.82: [0.815, 0.825]), "
        "the paper's +- read as a standard deviation / as a standard error; growth: "
        "categories per 1000 games over the last 10000 games of the longest runs, mean +- sd, and "
        "its t against no growth (mean / SEM)."
    )
    return "\n".join(lines)


def write(entries: Sequence[dict[str, Any]], out: str | Path) -> list[Path]:
    """Write ``fig6_readings.md``, ``.json`` and ``.png`` (categories over games) into ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "fig6_readings.md", out / "fig6_readings.json", out / "fig6_readings.png"]
    atomic_write_text(paths[0], markdown(entries) + "\n")
    atomic_write_text(paths[1], json.dumps(list(entries), indent=1) + "\n")
    figure, axis = plt.subplots(figsize=(8, 4.5))
    for entry in entries:
        curve = entry["curve"]
        games, mean, sd = (np.asarray(curve[k], dtype=float) for k in ("games", "mean", "sd"))
        label = plot_text(f"{entry['label']} ({curve['runs']} runs)")
        (line,) = axis.plot(games, mean, label=label)
        axis.fill_between(games, mean - sd, mean + sd, color=line.get_color(), alpha=0.15)
    axis.axhline(9.04, color="black", linestyle=":", label="paper at 10000: 9.04")
    axis.set_xlabel("games")
    axis.set_ylabel("categories per agent")
    axis.set_title("Figure 6 (no feedback, 2 agents) under each reading of sections 5.1/5.2")
    axis.legend(fontsize=7)
    figure.tight_layout()
    write_figure(figure, paths[2])
    plt.close(figure)
    return paths


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: tabulate the sweep directories and write the outputs (module docstring)."""
    parser = argparse.ArgumentParser(prog="python -m baselines.reproduction.readings")
    parser.add_argument("directories", nargs="+", help="sweep directories with fig6 runs")
    parser.add_argument("--out", required=True, help="output directory")
    args = parser.parse_args(argv)
    entries = tabulate(args.directories)
    print(markdown(entries))
    for path in write(entries, args.out):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
