"""``imitation-game sweep-report DIR``: a sweep's runs as a table (mean and std per grid point) and plots.

Per run, from its rows (one per 100-game block), for every measure ``m`` of the rows (``success``,
``categories``, ``distance``, ``cv``, ``ecv``: every numeric column but ``run``, ``seed``,
``block``, ``games``):

* ``m_final``: its value in the run's last block (for ``categories``: the repertoire size at the end,
  the paper's "reaches 345.46 after 10000 games"; for ``success``: the last 100 games);
* ``m_overall``: its mean over all the run's games, blocks weighted by their number of games (the
  paper's "averaged over the 10000 games, the imitation success is 0.80").

Blocks where a measure is missing (``cv`` with fewer than two non-empty repertoires) are left out;
a run where it is always missing has no value. Per *grid point* (the runs with the same values of
the parameters that vary across the directory's runs; the values each run used, defaults included,
as stored in its record) the table gives the number of runs and, per run measure, the mean and the
sample standard deviation (ddof 1; empty for a single run).

Outputs, in ``DIR/report/`` (or ``--out``): ``summary.csv`` (every run measure), ``summary.md``
(the markdown table printed on stdout: the main measures as mean +- std, every cell escaped by
:func:`markdown_cell`), and figures (matplotlib, Agg backend, PNG):

* ``<metric>_vs_<x>[_by_<hue>].png``: the metric (mean over runs, std as error bars) against the
  parameter ``x``, one line per value of ``hue``; one panel per combination of the other varying
  parameters;
* ``curves_<measure>.png``: the measure per block against games played (mean over runs, std
  shaded): convergence, or not.

The varying parameters are taken in the order of the sweep's grid (``sweep.json``), then by name;
one that the others determine (``feedback`` when ``experiment`` varies) is left out. Defaults:
``x`` is the first varying parameter with numeric values (else the first), ``hue`` the first other
one (none if there is no other), metrics ``success_final`` and ``categories_final``. The curves
have one panel per combination of the varying parameters but ``x``, one line per value of ``x``.
Unknown names give a ValueError listing the choices.

Every output is written atomically (:func:`baselines.sweep.store.atomic_write_bytes`: a temporary
file renamed onto the name, which replaces a symbolic link planted there instead of writing through
it); a ``DIR/report`` that is a symbolic link is refused. The figures' file names come from names
found in the records (parameters, measures): each is made by
:func:`baselines.sweep.store.safe_name`, so no name can lead out of the output directory.
"""

from __future__ import annotations

import csv
import io
import math
import unicodedata
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from baselines.sweep.store import (
    KeyFunction,
    RowSchema,
    RunStore,
    Upgrade,
    atomic_write_bytes,
    atomic_write_text,
    safe_name,
)
from imitation_env.checks import is_number

__all__ = [
    "DEFAULT_MAIN",
    "DEFAULT_METRICS",
    "GridPoint",
    "Report",
    "SampleStats",
    "TTest",
    "build_report",
    "main_measures",
    "markdown_cell",
    "plot_text",
    "sample_stats",
    "welch_t",
    "write_figure",
    "write_report",
]

_NOT_MEASURES = ("run", "seed", "block", "games")
DEFAULT_MAIN = ("success_overall", "success_final", "categories_final", "cv_final", "ecv_final")
"""The run measures a report prints by default: the paper's experiments' (where a sweep has them)."""
DEFAULT_METRICS = ("success_final", "categories_final")


class SampleStats(NamedTuple):
    """The statistics of a sample's finite values (see :func:`sample_stats`)."""

    mean: float | None  # None for no finite value
    sd: float | None  # the sample standard deviation (ddof = 1); None for fewer than 2 values
    sem: float | None  # sd / sqrt(n); None where sd is
    n: int  # how many finite values


def sample_stats(values: Iterable[float | None]) -> SampleStats:
    """Return the mean, sample sd, SEM and count of the finite values of ``values``.

    None, NaN and infinities are left out (a run that lacks a measure, a CV undefined for an empty
    repertoire). The one implementation of these statistics for the sweeps' reports, the
    comparisons, the summary and the instruments.
    """
    array = np.array([v for v in values if v is not None], dtype=np.float64)
    array = array[np.isfinite(array)]
    n = int(array.size)
    if n == 0:
        return SampleStats(None, None, None, 0)
    mean = float(array.mean())
    if n == 1:
        return SampleStats(mean, None, None, 1)
    sd = float(np.std(array, ddof=1))
    return SampleStats(mean, sd, sd / float(np.sqrt(n)), n)


class TTest(NamedTuple):
    """Welch's t-test of a difference of means (see :func:`welch_t`)."""

    t: float  # the difference over its standard error
    df: float  # the Welch-Satterthwaite degrees of freedom
    p: float  # two-sided, from the t distribution with df degrees of freedom


def welch_t(difference: float, *errors: tuple[float | None, int]) -> TTest | None:
    """Return Welch's t-test of ``difference``, a difference of means with the given errors.

    ``errors``: one (standard error, number of values) per mean in the difference; a standard error
    of 0 is a value taken as exact (it adds nothing to the error nor to the degrees of freedom).
    t = difference / sqrt(sum se^2); df = (sum se^2)^2 / sum(se^4 / (n - 1)) (Welch-Satterthwaite;
    one mean against an exact value: n - 1); p = 2 P(T_df > |t|). With few runs the t distribution
    is wider than the normal one (at df 9 |t| > 2.26 is needed for p < 0.05, not 1.96). None when a
    standard error is None, a mean with spread has fewer than 2 values, or all errors are 0. The
    one implementation of this test for the comparisons with the paper and between grid points.
    """
    if not errors or any(se is None or se < 0 for se, _ in errors):
        return None
    terms = [(float(se) ** 2, n) for se, n in errors if se]
    if not terms or any(n < 2 for _, n in terms):
        return None
    variance = sum(v for v, _ in terms)
    df = variance**2 / sum(v**2 / (n - 1) for v, n in terms)
    t = float(difference) / math.sqrt(variance)
    from scipy import stats  # here, not at the top: sweep workers import this module unused

    return TTest(t, float(df), float(2 * stats.t.sf(abs(t), df)))


@dataclass
class GridPoint:
    """The runs of one grid point: the varying parameters' values and each run's measures."""

    values: tuple[Any, ...]
    runs: list[dict[str, float]]  # per run: measure name -> value (NaN when missing)
    curves: dict[str, np.ndarray]  # measure -> (runs, blocks) per-block values (NaN when missing)
    games: np.ndarray  # (blocks,) games played at each block's end (of the longest run)

    def mean_std(self, measure: str) -> tuple[float, float]:
        """Return the mean and sample std (NaN for fewer than 2 values) of a run measure."""
        stats = sample_stats(run.get(measure, math.nan) for run in self.runs)
        return (
            math.nan if stats.mean is None else stats.mean,
            math.nan if stats.sd is None else stats.sd,
        )


@dataclass
class Report:
    """A sweep directory's runs, grouped by grid point."""

    parameters: list[str]  # the varying parameters, in grid order
    points: list[GridPoint]
    measures: list[str]  # the rows' measures (success, categories, ...)
    versions: list[str]  # package versions the runs were played with
    main: Sequence[str] = DEFAULT_MAIN  # the run measures the printed table shows, when present

    @property
    def metrics(self) -> list[str]:
        """Return the run measures: ``m_final`` and ``m_overall`` for every row measure ``m``."""
        return [f"{m}_{kind}" for m in self.measures for kind in ("final", "overall")]

    def metric(self, name: str) -> str:
        """Return the run measure ``name`` stands for (a row measure means its ``_final``)."""
        if name in self.measures:
            name = f"{name}_final"
        if name not in self.metrics:
            raise ValueError(f"unknown metric {name!r}; choose one of {self.metrics}")
        return name

    def parameter(self, name: str, what: str) -> str:
        """Return ``name`` if it is a varying parameter, else ValueError naming ``what``."""
        if name not in self.parameters:
            raise ValueError(
                f"{what} {name!r} is not a parameter that varies in this sweep; "
                f"varying: {self.parameters or 'none'}"
            )
        return name

    def default_x(self) -> str | None:
        """Return the first varying parameter with numeric values (else the first one, or None)."""
        for i, name in enumerate(self.parameters):
            if all(is_number(p.values[i]) for p in self.points):
                return name
        return self.parameters[0] if self.parameters else None

    def table(self, metrics: Sequence[str] | None = None) -> tuple[list[str], list[list[Any]]]:
        """Return (header, rows): parameters, runs, and per metric its mean and std."""
        metrics = self.metrics if metrics is None else list(metrics)
        header = [*self.parameters, "runs"]
        for metric in metrics:
            header += [f"{metric}_mean", f"{metric}_std"]
        rows = []
        for point in self.points:
            row: list[Any] = [*point.values, len(point.runs)]
            for metric in metrics:
                row += list(point.mean_std(metric))
            rows.append(row)
        return header, rows

    def markdown(self, metrics: Sequence[str] | None = None) -> str:
        """Return the table as markdown, each metric as ``mean ± std``."""
        if metrics is None:
            metrics = main_measures(self)
        header = [markdown_cell(name) for name in [*self.parameters, "runs", *metrics]]
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for point in self.points:
            cells = [markdown_cell(_text(value)) for value in point.values]
            cells.append(str(len(point.runs)))
            for metric in metrics:
                mean, std = point.mean_std(metric)
                cells.append(_number(mean) + ("" if math.isnan(std) else f" ± {_number(std)}"))
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines)


_MARKDOWN = {
    "\\": "\\\\",
    "|": "\\|",
    "`": "\\`",
    "*": "\\*",
    "<": "&lt;",
    ">": "&gt;",
    "&": "&amp;",
}


def markdown_cell(text: str) -> str:
    """Return ``text`` as one markdown table cell: ``\\ | ` * < > &`` escaped, every control
    character (newlines, NUL, ...) a space, so that a value cannot end its cell, its row or its
    table."""
    return "".join(" " if unicodedata.category(c)[0] == "C" else _MARKDOWN.get(c, c) for c in text)


def plot_text(text: str) -> str:
    """Return ``text`` for a figure's title, label or legend: ``$`` escaped (no mathtext, which
    refuses what it cannot parse) and control characters spaces."""
    return "".join(
        " " if unicodedata.category(c)[0] == "C" else ("\\$" if c == "$" else c) for c in text
    )


def write_figure(figure: Any, path: Path) -> Path:
    """Save a matplotlib ``figure`` as a PNG to ``path`` atomically (dpi 110); return ``path``."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=110)
    atomic_write_bytes(path, buffer.getvalue())
    return path


def _text(value: Any) -> str:
    return _number(value) if isinstance(value, float) else str(value)


def _number(value: float) -> str:
    if math.isnan(value):
        return ""
    return f"{value:.4g}" if abs(value) < 1000 else f"{value:.1f}"


def _sort_key(value: Any) -> tuple[int, Any]:
    if isinstance(value, bool):
        return (0, int(value))
    if is_number(value):
        return (1, value)
    return (2, repr(value))


def _run_measures(rows: Sequence[Mapping[str, Any]], measures: Sequence[str]) -> dict[str, float]:
    result: dict[str, float] = {}
    games = np.array([row.get("games", i + 1) for i, row in enumerate(rows)], dtype=float)
    weights = np.diff(np.concatenate([[0.0], games]))
    for measure in measures:
        values = np.array([_float(row.get(measure)) for row in rows], dtype=float)
        present = np.isfinite(values)
        result[f"{measure}_final"] = float(values[-1]) if rows else math.nan
        result[f"{measure}_overall"] = (
            float(np.average(values[present], weights=weights[present]))
            if present.any() and weights[present].sum() > 0
            else math.nan
        )
    return result


def _float(value: Any) -> float:
    return float(value) if is_number(value) else math.nan


def build_report(
    directory: str | Path,
    rows: RowSchema | None = None,
    key: KeyFunction | None = None,
    main: Sequence[str] = DEFAULT_MAIN,
    upgrade: Upgrade | None = None,
) -> Report:
    """Return the :class:`Report` of a sweep directory; ValueError if it holds no finished run.

    Only valid records count (:mod:`baselines.sweep.store`; ``rows`` is the row schema, ``key``
    the key function, ``upgrade`` the record parameters' renames, if any). ``main``: the run
    measures its printed table shows (by default the paper's experiments': success and categories,
    final and overall, CV and ECV).
    """
    store = RunStore(directory, rows, key, upgrade)
    records = store.records()
    if not records:
        raise ValueError(f"{directory}: no finished runs (is it a sweep directory?)")
    values = [record.get("resolved") or record["parameters"] for record in records]
    spec = store.read_spec() or {}
    varying = _varying(_parameter_names(spec.get("grid", {}), values), values)
    measures = _row_measures(records)
    points = [
        _grid_point(point, members, measures)
        for point, members in _group_by_point(records, values, varying)
    ]
    versions = sorted({str(record.get("version")) for record in records})
    return Report(varying, points, measures, versions, tuple(main))


def _parameter_names(grid: Iterable[str], values: Sequence[Mapping[str, Any]]) -> list[str]:
    """Return the spec's grid parameters, in its order, then the runs' other ones, sorted."""
    names: list[str] = []
    for name in [*grid, *sorted({n for v in values for n in v})]:
        if name not in names:
            names.append(name)
    return names


def _varying(names: Sequence[str], values: Sequence[Mapping[str, Any]]) -> list[str]:
    """Return the ``names`` that are grid dimensions of the runs' parameter ``values``."""
    varying: list[str] = []
    for name in names:
        # a parameter that the ones kept so far determine (e.g. feedback, by experiment) adds
        # no grid dimension: leave it out
        seen: dict[tuple[str, ...], str] = {}
        for used in values:
            seen.setdefault(tuple(repr(used.get(n)) for n in varying), repr(used.get(name)))
        if any(repr(used.get(name)) != seen[tuple(repr(used.get(n)) for n in varying)]
               for used in values):  # fmt: skip
            varying.append(name)
    return varying


def _row_measures(records: Sequence[Mapping[str, Any]]) -> list[str]:
    """Return the numeric row fields of the records, in the order they first appear."""
    measures: list[str] = []
    for record in records:
        for row in record["rows"]:
            for name, value in row.items():
                if name not in _NOT_MEASURES and name not in measures and is_number(value):
                    measures.append(name)
    return measures


def _group_by_point(
    records: Sequence[dict[str, Any]],
    values: Sequence[Mapping[str, Any]],
    varying: Sequence[str],
) -> list[tuple[tuple[Any, ...], list[dict[str, Any]]]]:
    """Return ``(point, its records)`` per grid point (the ``varying`` values), sorted by point."""
    groups: dict[tuple[str, ...], tuple[tuple[Any, ...], list[dict[str, Any]]]] = {}
    for record, used in zip(records, values, strict=True):
        point = tuple(used.get(name) for name in varying)
        groups.setdefault(tuple(repr(v) for v in point), (point, []))[1].append(record)
    return sorted(groups.values(), key=lambda g: [_sort_key(v) for v in g[0]])


def _grid_point(
    point: tuple[Any, ...], members: list[dict[str, Any]], measures: Sequence[str]
) -> GridPoint:
    """Return the :class:`GridPoint` of ``point``'s records, its runs in seed order."""
    members.sort(key=lambda record: record["seed"])
    runs = [_run_measures(record["rows"], measures) for record in members]
    blocks = max(len(record["rows"]) for record in members)
    curves = {}
    for measure in measures:
        curve = np.full((len(members), blocks), np.nan)
        for i, record in enumerate(members):
            curve[i, : len(record["rows"])] = [_float(r.get(measure)) for r in record["rows"]]
        curves[measure] = curve
    longest = max(members, key=lambda record: len(record["rows"]))
    games = np.array([row.get("games", i + 1) for i, row in enumerate(longest["rows"])])
    return GridPoint(point, runs, curves, games)


def main_measures(report: Report) -> list[str]:
    """Return the run measures the printed table shows (the report's ``main`` it has)."""
    return [m for m in report.main if m in report.metrics]


def _label(names: Sequence[str], values: Sequence[Any]) -> str:
    text = ", ".join(f"{n}={_text(v)}" for n, v in zip(names, values, strict=True))
    return plot_text(text or "all runs")


def _panel_figure(report: Report, others: Sequence[int]) -> tuple[Any, Any, Any, dict]:
    """Group the grid points into one panel per value of the ``others`` parameters (indices).

    Returns ``(plt, figure, axes, panels)``: pyplot on the Agg backend, a figure of up to three
    panels a row sharing the y axis, its axes ``(rows, columns)``, and panel key -> grid points.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels: dict[tuple[str, ...], list[GridPoint]] = {}
    for point in report.points:
        panels.setdefault(tuple(repr(point.values[i]) for i in others), []).append(point)
    columns = min(len(panels), 3)
    rows = math.ceil(len(panels) / columns)
    figure, axes = plt.subplots(
        rows, columns, figsize=(5 * columns, 3.6 * rows), squeeze=False, sharey=True
    )
    return plt, figure, axes, panels


def _plot_metric(report: Report, metric: str, x: str, hue: str | None, path: Path) -> None:
    ix = report.parameters.index(x)
    ih = None if hue is None else report.parameters.index(hue)
    others = [i for i in range(len(report.parameters)) if i not in (ix, ih)]
    plt, figure, axes, panels = _panel_figure(report, others)
    count = len(panels)
    xs_all = sorted(
        {repr(p.values[ix]): p.values[ix] for p in report.points}.values(), key=_sort_key
    )
    numeric = all(is_number(v) for v in xs_all)
    position = {repr(v): (v if numeric else i) for i, v in enumerate(xs_all)}
    for axis, points in zip(axes.flat, panels.values(), strict=False):
        lines: dict[str, list[GridPoint]] = {}
        for point in points:
            lines.setdefault("" if ih is None else repr(point.values[ih]), []).append(point)
        for members in sorted(
            lines.values(), key=lambda m: _sort_key(m[0].values[ih] if ih is not None else 0)
        ):
            members.sort(key=lambda p: _sort_key(p.values[ix]))
            stats = np.array([p.mean_std(metric) for p in members])
            axis.errorbar(
                [position[repr(p.values[ix])] for p in members], stats[:, 0],
                yerr=np.nan_to_num(stats[:, 1]), marker="o", capsize=3,
                label=None if ih is None else plot_text(f"{hue}={_text(members[0].values[ih])}"),
            )  # fmt: skip
        axis.set_title(
            _label([report.parameters[i] for i in others], [points[0].values[i] for i in others]),
            fontsize=9,
        )
        axis.set_xlabel(plot_text(x))
        if not numeric:
            axis.set_xticks(range(len(xs_all)), [plot_text(_text(v)) for v in xs_all])
        axis.grid(alpha=0.3)
        if ih is not None:
            axis.legend(fontsize=8)
    for axis in axes.flat[count:]:
        axis.set_visible(False)
    for axis in axes[:, 0]:
        axis.set_ylabel(plot_text(metric))
    figure.suptitle(plot_text(f"{metric} (mean ± std over runs)"))
    figure.tight_layout()
    write_figure(figure, path)
    plt.close(figure)


def _column_stats(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per column of (runs, blocks): mean and sample std of the finite values (std 0 if < 2)."""
    mean = np.full(values.shape[1], np.nan)
    std = np.zeros(values.shape[1])
    for j, column in enumerate(values.T):
        stats = sample_stats(column.tolist())
        if stats.mean is not None:
            mean[j] = stats.mean
        if stats.sd is not None:
            std[j] = stats.sd
    return mean, std


def _plot_curves(report: Report, measure: str, x: str | None, path: Path) -> None:
    ix = None if x is None else report.parameters.index(x)
    others = [i for i in range(len(report.parameters)) if i != ix]
    plt, figure, axes, panels = _panel_figure(report, others)
    count = len(panels)
    for axis, points in zip(axes.flat, panels.values(), strict=False):
        for point in points:
            mean, std = _column_stats(point.curves[measure])
            games = point.games[: mean.size]
            label = "all runs" if ix is None else plot_text(f"{x}={_text(point.values[ix])}")
            (line,) = axis.plot(games, mean, label=label)
            axis.fill_between(games, mean - std, mean + std, color=line.get_color(), alpha=0.15)
        axis.set_title(
            _label([report.parameters[i] for i in others], [points[0].values[i] for i in others]),
            fontsize=9,
        )
        axis.set_xlabel("games")
        if measure in ("cv", "ecv"):
            axis.set_yscale("log")
        axis.grid(alpha=0.3)
        axis.legend(fontsize=7)
    for axis in axes.flat[count:]:
        axis.set_visible(False)
    for axis in axes[:, 0]:
        axis.set_ylabel(plot_text(f"{measure} (per 100-game block)"))
    figure.suptitle(plot_text(f"{measure} per block (mean ± std over runs)"))
    figure.tight_layout()
    write_figure(figure, path)
    plt.close(figure)


def write_report(
    directory: str | Path,
    out: str | Path | None = None,
    x: str | None = None,
    hue: str | None = None,
    metric: str | None = None,
    rows: RowSchema | None = None,
    key: KeyFunction | None = None,
    main: Sequence[str] = DEFAULT_MAIN,
    default_metrics: Sequence[str] = DEFAULT_METRICS,
    upgrade: Upgrade | None = None,
) -> tuple[Report, list[Path]]:
    """Write the summary table and the figures of a sweep directory; return the report and files.

    ``out`` defaults to ``DIR/report``. Raises ValueError for names that are not varying parameters
    or metrics, and for a ``DIR/report`` that is a symbolic link (before writing anything).
    ``rows``, ``key``, ``main``, ``upgrade``: :func:`build_report`'s; ``default_metrics``: the metrics plotted
    when ``metric`` is not given. A measure's curves (its rows against the games) are drawn only
    when some run has more than one row.
    """
    report = build_report(directory, rows, key, main, upgrade)
    metrics = list(default_metrics) if metric is None else [report.metric(metric)]
    metrics = [m for m in metrics if m in report.metrics]
    if x is not None:
        report.parameter(x, "--x")
    if hue is not None:
        report.parameter(hue, "--hue")
        if hue == x:
            raise ValueError(f"--hue {hue!r} is also --x; choose two different parameters")
        if x is None:
            raise ValueError("--hue needs --x")
    if x is None and report.parameters:
        x = report.default_x()
        hue = next((name for name in report.parameters if name != x), None)
    if out is None:
        out = Path(directory) / "report"
        if out.is_symlink():  # it would lead the report out of the sweep directory
            raise ValueError(f"{out}: is a symbolic link; refusing to write through it")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    header, table = report.table()
    stream = io.StringIO()
    writer = csv.writer(stream)
    writer.writerow(header)
    for row in table:
        writer.writerow(["" if isinstance(v, float) and math.isnan(v) else v for v in row])
    path = out / "summary.csv"
    atomic_write_text(path, stream.getvalue())
    written.append(path)
    shown = main_measures(report) + [m for m in metrics if m not in main_measures(report)]
    path = out / "summary.md"
    atomic_write_text(path, report.markdown(shown) + "\n")
    written.append(path)
    if x is not None:
        for name in metrics:
            suffix = f"_by_{hue}" if hue is not None else ""
            path = out / f"{safe_name(f'{name}_vs_{x}{suffix}')}.png"
            _plot_metric(report, name, x, hue, path)
            written.append(path)
    for name in metrics:
        measure = name.rsplit("_", 1)[0]
        if all(point.curves[measure].shape[1] < 2 for point in report.points):
            continue  # one row per run: no curve to draw
        path = out / f"{safe_name(f'curves_{measure}')}.png"
        _plot_curves(report, measure, x, path)
        written.append(path)
    return report, written
