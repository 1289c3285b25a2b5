"""Held-out evaluation of learned policies beside the paper's agents and random play, and its curves.

What the training examples (``examples/train_*.py``) share, for anyone who measures a learned policy
the way ``docs/LEARNED.md`` reports it:

* :func:`add_arguments`: the evaluation options (``--eval-seeds``, ``--eval-games``,
  ``--eval-every``, ``--curve-games``, ``--out``); the held-out seeds default to
  :data:`HELD_OUT_SEEDS`, never used in training.
* :class:`HeldOut`: the comparisons, each a :func:`baselines.agents.rollout.evaluate` on the same seeds, so
  every policy plays the same games. ``as_imitator(make, games)``: ``make()`` is the imitator of a
  two-agent game, ``pairing="fixed"``, against the paper's section-3 initiator. ``self_play(policy_for,
  games)``: ``policy_for(agent)`` plays every seat of the population. ``imitator_table`` and
  ``self_play_table`` put a learned policy beside the paper's agents and the random policy;
  ``imitator_baselines`` / ``self_play_baselines`` / ``baselines`` are those comparison rows alone.
  Every row is ``evaluate``'s dict (``mean_distance`` in metres, ``success_ratio``, per seed).
* :func:`print_tables` and :func:`write_results`: the console tables and ``results.json``.
* :class:`Panel`, :func:`plot_curve` and :func:`seat_panels`: a learning curve (the learned policy's
  held-out measurements against training steps, the comparison policies as horizontal lines) as a
  PNG, with matplotlib's Agg backend.
* :func:`eval_callback`: a Stable-Baselines3 callback that measures every ``n`` steps and keeps the
  time it spends out of the training time.

Stable-Baselines3 and matplotlib are imported only when used.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from baselines.agents.learners import make_learner
from baselines.agents.policy import Policy
from baselines.agents.random_policy import RandomPolicy
from baselines.agents.rollout import evaluate

__all__ = [
    "HELD_OUT_SEEDS",
    "HeldOut",
    "Panel",
    "add_arguments",
    "eval_callback",
    "plot_curve",
    "print_tables",
    "seat_panels",
    "write_results",
]

HELD_OUT_SEEDS = (1000, 1001, 1002, 1003, 1004)
"""The held-out evaluation seeds of docs/LEARNED.md (the examples train from ``--seed 0``)."""

Table = dict[str, dict[str, Any]]


def add_arguments(
    parser: argparse.ArgumentParser, *, eval_every: int, eval_every_help: str, out: str
) -> None:
    """Add ``--eval-seeds``, ``--eval-games``, ``--eval-every``, ``--curve-games``, ``--out``."""
    parser.add_argument("--eval-seeds", type=int, nargs="+", default=list(HELD_OUT_SEEDS))
    parser.add_argument("--eval-games", type=int, default=500, help="games per held-out seed")
    parser.add_argument("--eval-every", type=int, default=eval_every, help=eval_every_help)
    parser.add_argument("--curve-games", type=int, default=100, help="games per seed for the curve")
    parser.add_argument("--out", type=Path, default=Path(out))


class HeldOut:
    """The comparisons of docs/LEARNED.md on ``seeds``, for a population of ``agents``.

    ``game``: the population's game options (``imitation_game_v0.env`` keywords, e.g.
    ``reward="similarity"``) for :meth:`self_play`; :meth:`as_imitator` always plays the two-agent,
    fixed-pairing game against the paper's initiator.
    """

    def __init__(self, seeds: Sequence[int], agents: Sequence[str] = (), **game: Any) -> None:
        self.seeds = [int(seed) for seed in seeds]
        self.agents = list(agents)
        self.game = game

    def as_imitator(self, make: Callable[[], Policy], games: int) -> dict[str, Any]:
        """``make()`` as ``agent_1``, the imitator, against the paper's initiator ``agent_0``."""
        return evaluate(
            lambda: {"agent_0": make_learner("imitator"), "agent_1": make()},
            self.seeds,
            games,
            pairing="fixed",
        )

    def self_play(self, policy_for: Callable[[str], Policy], games: int) -> dict[str, Any]:
        """Every seat ``agent`` of the population played by ``policy_for(agent)``."""
        if not self.agents:
            raise ValueError("self_play needs the population's agents")
        return evaluate(
            lambda: {agent: policy_for(agent) for agent in self.agents},
            self.seeds,
            games,
            **self.game,
        )

    def imitator_baselines(self, games: int) -> Table:
        """The paper's imitator and the random policy as the imitator."""
        return {
            "paper's imitator": self.as_imitator(lambda: make_learner("imitator"), games),
            "random": self.as_imitator(RandomPolicy, games),
        }

    def self_play_baselines(self, games: int) -> Table:
        """Populations of the paper's agents and of random policies."""
        return {
            "paper's agents": self.self_play(lambda agent: make_learner("imitator"), games),
            "random": self.self_play(lambda agent: RandomPolicy(), games),
        }

    def baselines(self, games: int) -> dict[str, Table]:
        """``{"self_play": ..., "as_imitator": ...}``: both comparison tables."""
        return {
            "self_play": self.self_play_baselines(games),
            "as_imitator": self.imitator_baselines(games),
        }

    def imitator_table(
        self,
        name: str,
        make: Callable[[], Policy],
        games: int,
        more: Mapping[str, Callable[[], Policy]] | None = None,
    ) -> Table:
        """``make()`` as the imitator (row ``name``), then the baselines, then ``more``'s rows."""
        table = {name: self.as_imitator(make, games), **self.imitator_baselines(games)}
        for other, make_other in (more or {}).items():
            table[other] = self.as_imitator(make_other, games)
        return table

    def self_play_table(self, name: str, policy_for: Callable[[str], Policy], games: int) -> Table:
        """``policy_for(agent)`` in every seat (row ``name``), then the baseline populations."""
        return {name: self.self_play(policy_for, games), **self.self_play_baselines(games)}

    def point(
        self,
        policy_for: Callable[[str], Policy],
        make_imitator: Callable[[], Policy],
        games: int,
    ) -> dict[str, Any]:
        """One learning-curve point of a population: ``{"self_play": ..., "as_imitator": ...}``."""
        return {
            "self_play": self.self_play(policy_for, games),
            "as_imitator": self.as_imitator(make_imitator, games),
        }


def describe_point(point: Mapping[str, Any]) -> str:
    """``"self-play distance X m, as imitator Y m"`` for a :meth:`HeldOut.point`."""
    return (
        f"self-play distance {point['self_play']['mean_distance']:.3f} m, "
        f"as imitator {point['as_imitator']['mean_distance']:.3f} m"
    )


def print_tables(tables: Mapping[str, Table], seeds: Sequence[int], games: int) -> None:
    """Print each table under its title: distance and success of every row."""
    played = f"({len(seeds)} seeds x {games} games)"
    for title, table in tables.items():
        print(title, played)
        for name, result in table.items():
            print(
                f"  {name:22s} distance {result['mean_distance']:.3f} m  "
                f"success {result['success_ratio']:.3f}"
            )


def write_results(path: Path, results: Mapping[str, Any]) -> Path:
    """Write ``results`` as indented JSON to ``path``; return the path."""
    path.write_text(json.dumps(results, indent=2))
    return path


@dataclass
class Panel:
    """One axis of a learning curve.

    ``values``: the learned policy's measurement at each point; ``baselines``: name -> level,
    drawn as grey horizontal lines; ``legend``: its ``loc`` (``None``: no legend).
    """

    values: Sequence[float]
    baselines: Mapping[str, float]
    title: str | None = None
    ylabel: str | None = None
    log: bool = True
    legend: str | None = "best"

    @classmethod
    def of(
        cls, points: Sequence[Mapping[str, Any]], table: Table, key: str = "mean_distance", **kwargs
    ) -> Panel:
        """``key`` of every curve point and of every row of ``table``."""
        return cls(
            [point[key] for point in points],
            {name: result[key] for name, result in table.items()},
            **kwargs,
        )


BASELINE_STYLES = ("--", ":", "-.")


def plot_curve(
    path: Path,
    steps: Sequence[float],
    panels: Sequence[Panel],
    *,
    label: str,
    xlabel: str,
    title: str,
    sharey: bool = False,
) -> Path:
    """Draw ``panels`` side by side against ``steps`` (the learned curve is ``label``)."""
    if any(len(panel.baselines) > len(BASELINE_STYLES) for panel in panels):
        raise ValueError(f"at most {len(BASELINE_STYLES)} baselines per panel")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, len(panels), figsize=(10, 3.8), sharey=sharey, squeeze=False)
    for axis, panel in zip(axes[0], panels, strict=True):
        axis.plot(steps, panel.values, "o-", label=label)
        for (name, level), style in zip(panel.baselines.items(), BASELINE_STYLES, strict=False):
            axis.axhline(level, linestyle=style, color="grey", label=name)
        if panel.log:
            axis.set_yscale("log")
        axis.set_xlabel(xlabel)
        if panel.title:
            axis.set_title(panel.title)
        if panel.ylabel:
            axis.set_ylabel(panel.ylabel)
        if panel.legend:
            axis.legend(loc=panel.legend)
    figure.suptitle(title)
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)
    print(f"wrote {path}")
    return path


def seat_panels(results: Mapping[str, Any], label: str) -> list[Panel]:
    """Self-play and as-imitator distance panels of a population's ``results`` (curve, baselines)."""
    curve, baselines = results["curve"], results["curve_baselines"]
    return [
        Panel.of(
            [point["self_play"] for point in curve],
            baselines["self_play"],
            title=f"self-play (every seat {label})",
            ylabel="mean DTW distance (m), held-out seeds",
        ),
        Panel.of(
            [point["as_imitator"] for point in curve],
            baselines["as_imitator"],
            title="as the imitator vs the paper's initiator",
        ),
    ]


def eval_callback(every: int, measure: Callable[[Any, int], None]):
    """A Stable-Baselines3 callback calling ``measure(model, num_timesteps)`` every ``every`` steps.

    It measures at the first step, then whenever ``every`` more steps have passed; its
    ``eval_seconds`` is the time spent measuring (to leave out of the training time).
    """
    from stable_baselines3.common.callbacks import BaseCallback

    class EvalEvery(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.next_eval = 0
            self.eval_seconds = 0.0

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next_eval:
                start = time.perf_counter()
                measure(self.model, self.num_timesteps)
                self.eval_seconds += time.perf_counter() - start
                self.next_eval += every
            return True

    return EvalEvery()
