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
* :func:`evaluate_population`: any trained population on the discrimination task's measures
  (:func:`baselines.reproduction.population.measure_over`), held out, beside the same seeds' reference
  rows (the paper's agents, the paper's agents with a judge that always says success, random play);
  :func:`population_table` formats it. ``imitation-game evaluate-population`` is its command.

Stable-Baselines3 and matplotlib are imported only when used.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from baselines.agents.learners import make_learner
from baselines.agents.policy import Policy
from baselines.agents.probes import FixedJudge
from baselines.agents.random_policy import RandomPolicy
from baselines.agents.rollout import evaluate
from baselines.reproduction.population import measure_over
from baselines.rl.intent import IntentPolicy
from imitation_env import imitation_game_v0
from imitation_env.body import ACTION_SIZE

__all__ = [
    "HELD_OUT_SEEDS",
    "REFERENCES",
    "HeldOut",
    "Panel",
    "add_arguments",
    "eval_callback",
    "evaluate_population",
    "plot_curve",
    "population_table",
    "print_tables",
    "seat_panels",
    "write_results",
]

HELD_OUT_SEEDS = (1000, 1001, 1002, 1003, 1004)
"""The held-out evaluation seeds of docs/LEARNED.md (the examples train from ``--seed 0``)."""

Table = dict[str, dict[str, Any]]
Actor = Callable[[np.ndarray], Any]
"""A trained policy: a flat observation (D,) float32 in, a flat normalised action (7,) out."""

REFERENCES: dict[str, Callable[[], Policy]] = {
    "paper's agents": lambda: make_learner("imitator"),
    "paper's agents, judge always success": lambda: FixedJudge(make_learner("imitator"), True),
    "random": RandomPolicy,
}
"""The reference rows of :func:`evaluate_population`, one population of each on the same seeds."""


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


def _torch_actor(module: Any) -> Actor:
    """A torch module (tensor (1, D) -> tensor (1, 7), or a tuple led by it) as an :data:`Actor`."""
    import torch

    def act(observation: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            out = module(torch.as_tensor(observation, dtype=torch.float32).unsqueeze(0))
        if isinstance(out, tuple | list):  # e.g. (loc, scale) of a Gaussian head: its mean
            out = out[0]
        return np.asarray(out.detach().cpu().numpy(), dtype=np.float64).reshape(-1)

    return act


def _actor(seat: Any, agent: str) -> Policy | Actor:
    """One seat's trained policy as a :class:`Policy` or an :data:`Actor` (TypeError otherwise)."""
    if isinstance(seat, Policy):
        return seat
    torch = sys.modules.get("torch")  # a torch module implies torch is imported already
    if torch is not None and isinstance(seat, torch.nn.Module):
        return _torch_actor(seat)
    if callable(seat):
        return seat
    raise TypeError(
        f"the actor of {agent} must be callable (flat observation -> flat action), a torch "
        f"module or a Policy, got {type(seat).__name__}"
    )


def _probe(actor: Actor, agent: str, size: int) -> None:
    """Refuse an actor that does not map a flat observation (size,) to a flat action (7,)."""
    try:
        action = np.asarray(actor(np.zeros(size, dtype=np.float32)), dtype=np.float64)
    except Exception as error:  # the actor's own error, with the shape it was given
        raise ValueError(
            f"the actor of {agent} fails on a flat observation of shape ({size},): "
            f"{type(error).__name__}: {error} (are the intents and num_samples those of its "
            "training?)"
        ) from None
    if action.shape != (ACTION_SIZE + 1,):
        raise ValueError(
            f"the actor of {agent} returned shape {action.shape} for a flat observation of shape "
            f"({size},); expected a flat action ({ACTION_SIZE + 1},)"
        )


def evaluate_population(
    actor_for: Callable[[str], Any] | Mapping[str, Any],
    *,
    num_agents: int = 2,
    intents: int = 0,
    seeds: Sequence[int] = HELD_OUT_SEEDS,
    num_games: int = 500,
    last: int = 200,
    training_seeds: Sequence[int] = (),
    frame: str | None = None,
    references: bool = True,
    **env_kwargs: Any,
) -> Table:
    """Return the discrimination task's measures of a trained population, and its reference rows.

    ``actor_for(agent)`` (or ``actor_for[agent]``) is the seat's trained policy: a callable from
    the flat observation of ``parallel_env(obs_type="flat", action_type="normalized")``
    (``(14 + 3 T,)`` float32) with ``intents`` one-hot intent components appended
    (:mod:`baselines.rl.intent`) to the flat normalised action ``(7,)``; or a torch module doing
    the same on a batch of one; or a :class:`~baselines.agents.policy.Policy`, used as it is. It
    plays deterministically in the AEC loop, every seat of ``num_agents``, on the held-out
    ``seeds`` (:data:`HELD_OUT_SEEDS` by default), ``num_games`` games each, measured over the
    ``last`` games. ``env_kwargs`` go to ``imitation_game_v0.env`` (``num_samples``,
    ``calibrated``, ...; ``reward`` is always ``"discrimination"``); ``frame``: the observation's
    trajectory frame as in training (default ``"action"`` when calibrated, else ``"camera"``).

    Returns ``{"learned": ..., **reference rows}``, each row
    :func:`~baselines.reproduction.population.measure_over`'s dict (bits per game, ground-truth
    success, the initiators' own verdicts, distance in metres, distinguishable motions, CV and
    ECV in metres and their ratio: ``"per_seed"``, ``"mean"``, ``"std"``); the reference rows
    (:data:`REFERENCES`, unless ``references=False``) play the same seeds and games.

    Raises ``ValueError`` before anything is played for seeds that overlap ``training_seeds``
    (held out means never trained on), no seeds, or an actor that does not map a flat
    observation of the expected size to a flat action; ``TypeError`` for a seat that is no actor.
    """
    seeds = [int(seed) for seed in seeds]
    if not seeds:
        raise ValueError("evaluate_population needs at least one held-out seed")
    overlap = sorted(set(seeds) & {int(seed) for seed in training_seeds})
    if overlap:
        raise ValueError(
            f"held-out seeds {overlap} are training seeds: evaluate on seeds never trained on "
            f"(the default held-out seeds are {list(HELD_OUT_SEEDS)})"
        )
    # the flat game of training checks the arguments and gives the observation's size
    flat = imitation_game_v0.parallel_env(
        num_agents=num_agents,
        **{**env_kwargs, "reward": "discrimination"},
        obs_type="flat",
        action_type="normalized",
        frame=frame,
    )
    if frame is None:
        frame = "action" if env_kwargs.get("calibrated", True) else "camera"
    agents = [f"agent_{i}" for i in range(num_agents)]
    if isinstance(actor_for, Mapping):
        missing = [agent for agent in agents if agent not in actor_for]
        if missing:
            raise ValueError(f"actor_for has no actor for {missing}")
        seats = {agent: actor_for[agent] for agent in agents}
    elif callable(actor_for):
        seats = {agent: actor_for(agent) for agent in agents}
    else:
        raise TypeError(
            f"actor_for must map an agent to its actor (callable or mapping), "
            f"got {type(actor_for).__name__}"
        )
    shape = flat.observation_space(agents[0]).shape
    assert shape is not None  # a flat Box
    size = shape[0] + int(intents)
    population: dict[str, Policy] = {}
    for agent, seat in seats.items():
        actor = _actor(seat, agent)
        if isinstance(actor, Policy):
            population[agent] = actor
        else:
            _probe(actor, agent, size)
            population[agent] = IntentPolicy(actor, intents, frame)
    game = {"num_agents": num_agents, **env_kwargs}

    def learned() -> Mapping[str, Policy]:
        return population  # every seat is bound afresh at each seed's reset

    table = {"learned": measure_over(learned, seeds, num_games, last, **game)}
    if references:
        for name, make in REFERENCES.items():

            def fresh(make: Callable[[], Policy] = make) -> Mapping[str, Policy]:
                return {agent: make() for agent in agents}

            table[name] = measure_over(fresh, seeds, num_games, last, **game)
    return table


def population_table(table: Table, name: str = "learned") -> str:
    """Return ``table`` (:func:`evaluate_population`'s) as Markdown: mean +- sd over the seeds.

    ``name``: the label of the ``"learned"`` row. Distance in metres; CV / ECV with, in brackets,
    the seeds where it is defined.
    """

    def cell(row: Mapping[str, Any], key: str, digits: int) -> str:
        mean, std = row["mean"][key], row["std"][key]
        return "undefined" if mean is None else f"{mean:.{digits}f} ± {std:.{digits}f}"

    lines = [
        "| population | bits / game | ground-truth success | own verdicts | distance (m) "
        "| motions | CV / ECV (seeds) |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, row in table.items():
        lines.append(
            f"| {name if label == 'learned' else label} | {cell(row, 'bits', 2)} "
            f"| {cell(row, 'ground_truth_success', 2)} | {cell(row, 'judged_success', 2)} "
            f"| {cell(row, 'distance', 2)} | {cell(row, 'motions', 1)} "
            f"| {cell(row, 'cv_ratio', 3)} ({row['mean']['cv_defined']}) |"
        )
    return "\n".join(lines)
