"""The paper's figures 2 to 6 drawn from the tidy block rows (PNG, matplotlib's Agg backend).

* ``fig2``, ``fig3``, ``fig6``, ``fig6_5agents`` (the layout of figures 2, 3 and 6): against the
  number of games played, the number of categories (left axis) and the imitative success per 100
  games (right axis, 0 to 1), each averaged over the runs, with a band of +- one standard deviation
  across runs.
* ``fig4``, ``fig5`` (figures 4 and 5): the category variance CV of the learning agents and the ECV
  of agents with as many random categories, averaged over the runs, on a logarithmic axis.

Each function returns the path it wrote.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from baselines.reproduction.experiments import DERIVED, EXPERIMENTS

__all__ = ["plot_categories_and_success", "plot_category_variance", "write_figures"]


def _curves(rows: Sequence[dict[str, Any]], keys: Sequence[str]) -> dict[str, np.ndarray]:
    """Per block: games, and mean / population std (ddof = 0) across runs of each key (None skipped)."""
    blocks: dict[int, list[dict[str, Any]]] = {}
    for row in rows:
        blocks.setdefault(int(row["block"]), []).append(row)
    out: dict[str, list[float]] = {"games": []}
    for key in keys:
        out[key] = []
        out[key + "_std"] = []
    for _, group in sorted(blocks.items()):
        out["games"].append(float(group[0]["games"]))
        for key in keys:
            values = np.array([r[key] for r in group if r[key] is not None], dtype=np.float64)
            out[key].append(float(values.mean()) if values.size else np.nan)
            out[key + "_std"].append(float(values.std()) if values.size else np.nan)
    return {key: np.array(value) for key, value in out.items()}


def _figure():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _band(axis: Any, games: np.ndarray, curves: dict, key: str, color: str, alpha: float) -> None:
    """Shade mean +- 1 sd across runs of ``curves[key]`` on ``axis`` (the population sd, ddof = 0)."""
    low, high = curves[key] - curves[key + "_std"], curves[key] + curves[key + "_std"]
    axis.fill_between(games, low, high, color=color, alpha=alpha, linewidth=0)


def plot_categories_and_success(rows: Sequence[dict[str, Any]], title: str, path: Path) -> Path:
    """Write the figure-2/3/6 layout (categories and success against games) to ``path``."""
    plt = _figure()
    curves = _curves(rows, ("categories", "success"))
    runs = len({row["run"] for row in rows})
    figure, left = plt.subplots(figsize=(6.4, 4.6), dpi=120)
    right = left.twinx()
    games = curves["games"]
    left.plot(games, curves["categories"], color="tab:blue", label="number of categories")
    _band(left, games, curves, "categories", "tab:blue", 0.2)
    right.plot(games, curves["success"], color="tab:red", label="imitative success")
    _band(right, games, curves, "success", "tab:red", 0.15)
    left.set_xlabel("number of games")
    left.set_ylabel("number of categories", color="tab:blue")
    right.set_ylabel("imitative success (per 100 games)", color="tab:red")
    right.set_ylim(0.0, 1.05)
    left.set_ylim(bottom=0.0)
    left.set_xlim(0.0, games.max() if games.size else 1.0)
    handles = left.get_legend_handles_labels()[0] + right.get_legend_handles_labels()[0]
    left.legend(
        handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, frameon=False
    )
    left.set_title(f"{title}\nmean of {runs} runs, band: +- 1 sd across runs", fontsize="medium")
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)
    return path


def plot_category_variance(rows: Sequence[dict[str, Any]], title: str, path: Path) -> Path:
    """Write the figure-4/5 layout (CV and ECV against games, log scale) to ``path``."""
    plt = _figure()
    curves = _curves(rows, ("cv", "ecv"))
    runs = len({row["run"] for row in rows})
    figure, axis = plt.subplots(figsize=(6.4, 4.2), dpi=120)
    axis.plot(curves["games"], curves["cv"], color="tab:blue", label="CV (imitation game)")
    axis.plot(
        curves["games"],
        curves["ecv"],
        color="tab:gray",
        linestyle="--",
        label="ECV (random categories)",
    )
    axis.set_yscale("log")
    axis.set_xlabel("number of games")
    axis.set_ylabel("category variance (m, DTW)")
    axis.legend(fontsize="small")
    axis.set_title(f"{title}\nmean of {runs} runs", fontsize="medium")
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)
    return path


_TITLES = {
    "fig2": "Figure 2: 2 agents, imitator learns, feedback",
    "fig3": "Figure 3: 5 agents, imitator learns, feedback",
    "fig4": "Figure 4: category variance, 2 agents",
    "fig5": "Figure 5: category variance, 5 agents",
    "fig6": "Figure 6: 2 agents, initiator learns, no feedback, uncalibrated",
    "fig6_5agents": "Figure 6 variant: 5 agents, initiator learns",
}


def write_figures(
    rows: Sequence[dict[str, Any]], requested: Sequence[str], out: Path
) -> list[Path]:
    """Write ``{name}.png`` into ``out`` for every requested experiment; return the paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name in requested:
        source = DERIVED.get(name, name)
        selected = [row for row in rows if row["experiment"] == source]
        if not selected:
            continue
        path = out / f"{name}.png"
        if name in DERIVED:
            paths.append(plot_category_variance(selected, _TITLES.get(name, name), path))
        elif name in EXPERIMENTS:
            paths.append(plot_categories_and_success(selected, _TITLES.get(name, name), path))
    return paths
