"""The default run function of a sweep: one run of :func:`baselines.reproduction.experiments.run_once`.

A run function is any picklable callable ``(parameters: dict, seed: int) -> list[dict]`` returning
tidy rows; the sweep machinery (:mod:`baselines.sweep.backends`) only ever calls it. The default,
:func:`run_experiment`, plays one run of a paper experiment with the parameters a spec sets, and
:func:`default_schema` says which parameters those are, introspected, never listed by hand:

* ``experiment`` (required): a name of :data:`baselines.reproduction.experiments.EXPERIMENTS`;
* the :class:`~baselines.reproduction.experiments.Experiment` fields but its ``name`` and ``runs``
  (``num_agents``, ``feedback``, ``calibrated``, ``learner``, ``num_games``, ``selection``: the section
  5.1 category selection strategies, ``failure_rule``: the initiator learner's): they override the
  named experiment's (so ``experiment = "fig6"`` with ``num_agents = 5`` is the game without
  feedback in a population of 5);
* the :class:`~baselines.agents.parameters.GameParameters` fields (``execution_noise``,
  ``observation_noise``, ``shift_rate``, ...);
* :func:`~baselines.reproduction.experiments.run_once`'s own plain keywords
  (``category_variance_every_block``).

Each has the environment's name where the environment has the setting. Every environment argument
must be one of them or be explained in :data:`ENV_NOT_SWEPT` (e.g. ``reward``: the category
learners read the verdict); a spec that names such an argument gets that explanation.
:data:`RENAMED` keeps the runs of the parameters' earlier names (``games``, ``noise``): their keys
and seeds, and their records read under today's names.

The run's ``seed`` is run_once's seed (the environment's reset seed); ``run`` in the rows is 0
(the sweep's files record the spec seed and the derived seed).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from baselines.agents.parameters import GameParameters
from baselines.reproduction.experiments import EXPERIMENTS, Experiment, run_once
from baselines.sweep import spec
from baselines.sweep.spec import (
    Parameter,
    Schema,
    parameters_from_callable,
    parameters_from_dataclass,
)
from baselines.sweep.store import Column
from imitation_env import imitation_game_v0

__all__ = [
    "ENV_NOT_SWEPT",
    "RENAMED",
    "ROW_SCHEMA",
    "check",
    "default_schema",
    "resolve",
    "run_experiment",
    "split",
    "upgrade",
]

ROW_SCHEMA = {
    "experiment": Column(str),
    "run": Column(int, 0),
    "seed": Column(int, 0),
    "block": Column(int, 0),
    "games": Column(int, 1),
    "success": Column(float, 0.0, 1.0),
    "categories": Column(float, 0.0),
    "distance": Column(float, 0.0),
    "cv": Column(float, 0.0, optional=True),
    "ecv": Column(float, 0.0, optional=True),
}
"""The rows of :func:`~baselines.reproduction.experiments.run_once` (one per 100-game block): a
stored record whose rows do not match is invalid (:mod:`baselines.sweep.store`). ``success`` is the
block's success ratio, ``categories`` the mean repertoire size, ``distance`` the mean ground-truth
DTW distance (m), ``cv``/``ecv`` the category variance and its random expectation (null when not
computed). The instrument columns (:data:`baselines.reproduction.instruments.COLUMNS`) are not
required, so that records stored before they existed stay valid."""

RENAMED = {"games": ("num_games",), "noise": ("execution_noise", "observation_noise")}
"""The parameters' earlier names (:data:`baselines.sweep.spec.Renamed`): ``games`` became
``num_games``; the one ``noise`` became both levels."""

ENV_NOT_SWEPT = {
    "reward": "the category learners read the verdict, whatever the reward",
    "pairing": "the paper's games draw a random pair every game (run_once keeps the default)",
    "obs_type": "the paper's agents read the Dict observation (the flat one is for MARL learners)",
    "action_type": "the paper's agents act in metres (normalised actions are for MARL learners)",
    "frame": "applies to the flat observation only, which the paper's agents do not read",
    "max_cycles": "run_once plays whole games: set num_games",
    "intents": "the paper's initiators draw their own categories (intents are for MARL learners)",
    "similarity": "a training shaping of reward='discrimination', which the category learners "
    "do not read",
    "similarity_end": "anneals the similarity shaping (for MARL learners)",
    "similarity_horizon": "anneals the similarity shaping (for MARL learners)",
    "discrimination_window": "the window of reward='discrimination', which the category learners "
    "do not read",
}
"""Environment arguments a sweep of run_once cannot set, and why."""

_RENAMED_HINTS = {
    "games": "renamed num_games (the environment's name)",
    "noise": "now execution_noise and observation_noise (the environment's names); to move both "
    'together, grid one and tie the other: [tie] observation_noise = "execution_noise"',
}

_EXPERIMENT_EXCLUDED = ("name", "runs")
_RUN_ONCE_EXCLUDED = (
    "experiment_or_config",
    "parameters",
    "seed",
    "games",
    "run",
    "policy_factory",
    "on_block",
)


def _groups() -> dict[str, dict[str, Parameter]]:

    experiment = {
        "experiment": Parameter(
            "experiment", str, choices=tuple(EXPERIMENTS), source="EXPERIMENTS", required=True
        )
    }
    fields = parameters_from_dataclass(Experiment, "Experiment")
    for name in _EXPERIMENT_EXCLUDED:
        fields.pop(name, None)
    return {
        "experiment": experiment,
        "Experiment": fields,
        "GameParameters": parameters_from_dataclass(GameParameters, "GameParameters"),
        "run_once": parameters_from_callable(run_once, "run_once", exclude=_RUN_ONCE_EXCLUDED),
    }


def split(parameters: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """Return a run's parameters sorted by destination (the groups of :func:`default_schema`)."""
    groups = _groups()
    result: dict[str, dict[str, Any]] = {group: {} for group in groups}
    for name, value in parameters.items():
        for group, members in groups.items():
            if name in members:
                result[group][name] = value
                break
        else:
            raise ValueError(f"unknown parameter {name!r}")
    return result


def _build(parameters: Mapping[str, Any]) -> tuple[Any, Any, dict[str, Any]]:
    """Return (Experiment, GameParameters, run_once keywords) of a run's parameters."""

    parts = split(parameters)
    experiment = dataclasses.replace(
        EXPERIMENTS[parts["experiment"]["experiment"]], **parts["Experiment"]
    )
    return experiment, GameParameters(**parts["GameParameters"]), parts["run_once"]


def check(parameters: Mapping[str, Any]) -> None:
    """Raise ValueError if the experiment, GameParameters or the environment refuse ``parameters``."""

    experiment, game, _ = _build(parameters)
    imitation_game_v0.raw_env(
        num_agents=experiment.num_agents,
        feedback=experiment.feedback,
        calibrated=experiment.calibrated,
        num_games=experiment.num_games,
        **game.env_kwargs(),
    )


def resolve(parameters: Mapping[str, Any]) -> dict[str, Any]:
    """Return every value a run of ``parameters`` uses: experiment, its fields, GameParameters, ..."""
    experiment, game, run_kwargs = _build(parameters)
    result: dict[str, Any] = {"experiment": parameters["experiment"]}
    result.update(
        {k: v for k, v in dataclasses.asdict(experiment).items() if k not in _EXPERIMENT_EXCLUDED}
    )
    result.update(game.as_dict())
    for name, parameter in _groups()["run_once"].items():
        result[name] = run_kwargs.get(name, parameter.default)
    return result


def default_schema() -> Schema:
    """Return the parameters a spec may set for :func:`run_experiment`, with its check and hints.

    Raises RuntimeError if an environment argument is neither a parameter nor in
    :data:`ENV_NOT_SWEPT` (a new argument must be wired or explained before sweeps use it).
    """
    parameters: dict[str, Parameter] = {}
    for members in _groups().values():
        for name, parameter in members.items():
            parameters.setdefault(name, parameter)
    environment = parameters_from_callable(
        imitation_game_v0.raw_env.__init__, "environment", exclude=("render_mode",)
    )
    stray = [name for name in environment if name not in parameters and name not in ENV_NOT_SWEPT]
    if stray:
        raise RuntimeError(
            f"environment argument(s) {stray} are neither sweep parameters nor in ENV_NOT_SWEPT"
        )
    return Schema(
        parameters,
        check=check,
        hints={**ENV_NOT_SWEPT, **_RENAMED_HINTS},
        resolve=resolve,
        renamed=RENAMED,
    )


def upgrade(parameters: Mapping[str, Any]) -> dict[str, Any]:
    """Return a stored run's parameters under today's names (:data:`RENAMED`)."""
    return spec.upgrade(parameters, RENAMED)


def run_experiment(parameters: Mapping[str, Any], seed: int) -> list[dict[str, Any]]:
    """Play one run of ``parameters["experiment"]`` with the other parameters; return its rows.

    The rows are run_once's: one per 100-game block (success, categories, distance, cv, ecv).
    """
    experiment, game, run_kwargs = _build(parameters)
    return run_once(experiment, game, seed=int(seed), games=experiment.num_games, **run_kwargs)
