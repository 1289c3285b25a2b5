"""Repertoire maps: every agent's action categories drawn in the workspace, at chosen games.

An action category's action is a gripper start point and end point (world frame, m). A map draws,
for each agent in its own colour, every category as a segment from its start point (circle) to its
end point (triangle), overlaid across agents, in two views of the workspace: from above (x, y) and
from the side (x, z). A shared repertoire shows as segments of different colours on top of each
other; private categories as segments of one colour alone.

:func:`record` plays one run (:func:`baselines.reproduction.experiments.run_once`, so exactly the
run a reproduction plays with that seed) and keeps the agents' categories at the chosen games;
:func:`draw` writes one PNG; :func:`animate` writes an animated GIF over the recorded games
(matplotlib's Pillow writer).

``imitation-game repertoire-map --experiment fig2 --seed 0 --games 10000 --at 1000 10000 --gif
--out DIR`` writes ``DIR/<experiment>_seed<seed>_<games>.png`` for each ``--at`` and, with
``--gif``, ``DIR/<experiment>_seed<seed>.gif`` over every ``--every`` games.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from baselines.agents.parameters import GameParameters
from baselines.agents.policy import Policy
from baselines.reproduction.experiments import Experiment, run_once
from imitation_env.robot import Arm

__all__ = ["animate", "draw", "record"]

if TYPE_CHECKING:
    import matplotlib.pyplot as plt

Snapshot = list[np.ndarray]  # one (K_i, 6) action set per agent, world frame, m


def _pyplot() -> Any:
    # matplotlib only where a map is drawn: the command line imports this module, and every
    # spawned sweep worker re-imports the command line without drawing anything
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def record(
    experiment: Experiment | str,
    seed: int,
    games: int,
    at: Sequence[int],
    parameters: GameParameters | None = None,
) -> dict[int, Snapshot]:
    """Play one run and return ``{games: each agent's categories (K_i, 6)}`` at the ``at`` games.

    ``at`` must hold multiples of 100 (block ends) or ``games`` itself, each in [100, games].
    """
    marks = sorted({int(g) for g in at})
    for mark in marks:
        if not (0 < mark <= games and (mark % 100 == 0 or mark == games)):
            raise ValueError(
                f"snapshot games must be block ends (multiples of 100) <= {games}, got {mark}"
            )
    snapshots: dict[int, Snapshot] = {}

    def keep(finished: int, policies: dict[str, Policy]) -> None:
        if finished in marks:
            sets = [policy.categories() for policy in policies.values()]
            snapshots[finished] = [
                np.empty((0, 6)) if s is None else np.array(s, dtype=np.float64) for s in sets
            ]

    run_once(
        experiment, parameters, seed, games, category_variance_every_block=False,
        instruments=False, on_block=keep,
    )  # fmt: skip
    return snapshots


def _box(arm: Arm) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(arm.workspace_low), np.asarray(arm.workspace_high)


def _draw_into(axes: Sequence[plt.Axes], snapshot: Snapshot, title: str, arm: Arm) -> None:
    low, high = _box(arm)
    colours = _pyplot().get_cmap("tab10")
    for ax, (i, j), name in zip(
        axes, ((0, 1), (0, 2)), ("from above (x, y)", "from the side (x, z)"), strict=True
    ):
        ax.clear()
        for agent, actions in enumerate(snapshot):
            colour = colours(agent % 10)
            if len(actions) == 0:
                continue
            start, end = actions[:, :3], actions[:, 3:]
            ax.plot(
                np.stack([start[:, i], end[:, i]]), np.stack([start[:, j], end[:, j]]),
                color=colour, alpha=0.35, linewidth=0.8,
            )  # fmt: skip
            ax.scatter(
                start[:, i],
                start[:, j],
                color=colour,
                marker="o",
                s=10,
                label=f"agent {agent} ({len(actions)})",
            )
            ax.scatter(end[:, i], end[:, j], color=colour, marker="^", s=10)
        ax.set_xlim(low[i], high[i])
        ax.set_ylim(low[j], high[j])
        ax.set_aspect("equal")
        ax.set_xlabel("xyz"[i] + " (m)")
        ax.set_ylabel("xyz"[j] + " (m)")
        ax.set_title(name, fontsize=9)
    axes[0].legend(fontsize=7, loc="upper right")
    axes[0].figure.suptitle(title, fontsize=10)


def draw(snapshot: Snapshot, path: str | Path, title: str = "", arm: Arm | None = None) -> Path:
    """Write the map of one ``snapshot`` (agents' action sets) to the PNG ``path``; return it."""
    arm = Arm() if arm is None else arm
    plt = _pyplot()
    figure, axes = plt.subplots(1, 2, figsize=(10, 4.5))
    _draw_into(axes, snapshot, title, arm)
    figure.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return path


def animate(
    snapshots: dict[int, Snapshot],
    path: str | Path,
    label: str = "",
    arm: Arm | None = None,
    fps: int = 4,
) -> Path:
    """Write an animated GIF of the ``snapshots`` (in order of games) to ``path``; return it."""
    if not snapshots:
        raise ValueError("animate needs at least one snapshot")
    arm = Arm() if arm is None else arm
    plt = _pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter

    figure, axes = plt.subplots(1, 2, figsize=(10, 4.5))
    order = sorted(snapshots)

    def frame(k: int) -> list:
        _draw_into(axes, snapshots[order[k]], f"{label} after {order[k]} games", arm)
        return []

    animation = FuncAnimation(figure, frame, frames=len(order))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    animation.save(path, writer=PillowWriter(fps=fps), dpi=60)  # small enough to commit
    plt.close(figure)
    return path
