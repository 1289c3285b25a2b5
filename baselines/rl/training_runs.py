"""The training sweep's run function: one learned population trained, then measured on held-out seeds.

``imitation-game train-sweep SPEC.toml --out DIR`` runs a grid of training configurations x seeds
with the sweep machinery of :mod:`baselines.sweep` (local or on Ray, resumable after a kill), the
way ``imitation-game sweep`` runs the paper's experiments; ``imitation-game sweep-report DIR``
tabulates either. One run is :func:`train_run`:

1. :func:`train_population`: train :class:`~baselines.rl.marl.MarlConfig` with its library
   (``library="sb3"``: shared IPPO with Stable-Baselines3 over SuperSuit,
   :func:`~baselines.rl.marl.train_sb3`; ``"torchrl"``: IPPO or MAPPO, shared or per agent,
   :func:`~baselines.rl.marl.train`), seeded by the run's seed;
2. measure the trained population, deterministic actions, on the first ``held_out`` of
   :data:`~baselines.rl.evaluation.HELD_OUT_SEEDS` (never a training seed), ``eval_games`` games
   each, the last ``eval_last`` measured
   (:func:`baselines.reproduction.population.measure_over`).

The parameters a spec may set (:func:`training_schema`) are :class:`~baselines.rl.marl.MarlConfig`'s
fields (``library``, ``num_agents``, ``intents``, ``intent_init``, ``similarity``, ``frames``, ...; not
``seed``, which is the run's, nor ``log_dir``) and :func:`train_run`'s evaluation keywords
(``held_out``, ``eval_games``, ``eval_last``), checked before anything runs by building the
``MarlConfig``. ``num_threads`` is not in a run's key: the vector env's threads change no value,
so a run's key, seed and stored record are the same for every number of threads (a sweep
resumed with other threads keeps its runs).

A run returns one row (:data:`TRAINING_ROWS`): the held-out measures' means over the held-out seeds
(``bits`` per game, ``ground_truth_success``, ``judged_success``, ``distance`` in metres,
``motions``, ``cv_ratio``), the training's environment steps (``frames``), its wall-clock seconds
(``train_seconds``, the machine's, not the code's), the training bits per game of its last
batch (``train_bits``, stochastic actions, shaped training game), the distinct motions of the
actor's intents before and after training (``intent_motions_start``, ``intent_motions_end``), the
intents given a fresh motion (``redrawn``; :class:`~baselines.rl.invention.Invention`; the three
null without intents) and the PPO minibatches left out because their gradient was not finite
(``skipped_minibatches``; TorchRL's trainings, null for SB3's). These four are absent from records
stored before they were measured. The spread a report shows is over the sweep's seeds, that is,
over training seeds.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import Any

from baselines.agents.policy import Policy
from baselines.reproduction.population import measure_over
from baselines.rl.evaluation import HELD_OUT_SEEDS
from baselines.rl.marl import (
    RENAMED,
    MarlConfig,
    held_out_settings,
    population,
    sb3_population,
    train,
    train_sb3,
)
from baselines.sweep.spec import Parameter, Schema, parameters_from_dataclass
from baselines.sweep.store import Column
from imitation_env import checks

__all__ = [
    "MAIN_MEASURES",
    "TRAINING_ROWS",
    "train_population",
    "train_run",
    "training_schema",
]

TRAINING_ROWS = {
    "frames": Column(int, 1),
    "train_seconds": Column(float, 0.0),
    "train_bits": Column(float, optional=True),
    "bits": Column(float, 0.0),
    "ground_truth_success": Column(float, 0.0, 1.0),
    "judged_success": Column(float, 0.0, 1.0),
    "distance": Column(float, 0.0),
    "motions": Column(float, 0.0),
    "cv_ratio": Column(float, 0.0, optional=True),
    "intent_motions_start": Column(int, 0, optional=True),
    "intent_motions_end": Column(int, 0, optional=True),
    "redrawn": Column(int, 0, optional=True),
    "skipped_minibatches": Column(int, 0, optional=True),
}
"""The one row of a training run (see the module docstring); a stored record whose row does not
match is invalid (:mod:`baselines.sweep.store`)."""

MAIN_MEASURES = (
    "bits_final",
    "motions_final",
    "ground_truth_success_final",
    "cv_ratio_final",
    "intent_motions_end_final",
)
"""The run measures ``sweep-report`` prints for a training sweep."""

_NOT_SWEPT = {
    "seed": "a run's seed is the sweep's (derived from the run's key): set [sweep] seeds",
    "log_dir": "a training sweep keeps no TensorBoard logs (its record holds the held-out measures)",
}


# Settings of how a run is computed, never of what: the vector env's threads give the same values
# for every number, so a run's key, seed and record are the same whatever the number.
_UNKEYED = frozenset({"num_threads"})

_EVALUATION = {
    "held_out": Parameter("held_out", int, 5, None, "train_run"),
    "eval_games": Parameter("eval_games", int, 500, None, "train_run"),
    "eval_last": Parameter("eval_last", int, 200, None, "train_run"),
}


def _split(parameters: Mapping[str, Any], seed: int) -> tuple[MarlConfig, dict[str, int]]:
    """Return the run's MarlConfig and evaluation keywords; ValueError for a refused value."""
    unknown = sorted(set(parameters) - set(training_schema().parameters))
    if unknown:
        raise ValueError(f"unknown training parameter(s) {unknown}")
    evaluation = {name: p.default for name, p in _EVALUATION.items()}
    evaluation.update({k: v for k, v in parameters.items() if k in _EVALUATION})
    checks.integer("held_out", evaluation["held_out"], 1, len(HELD_OUT_SEEDS))
    checks.integer("eval_games", evaluation["eval_games"], 1)
    checks.integer("eval_last", evaluation["eval_last"], 1, evaluation["eval_games"])
    fields = {k: v for k, v in parameters.items() if k not in _EVALUATION}
    return MarlConfig(**fields, seed=int(seed)), evaluation


def check(parameters: Mapping[str, Any]) -> None:
    """Raise ValueError or TypeError if MarlConfig or the evaluation refuse ``parameters``."""
    _split(parameters, 0)


def resolve(parameters: Mapping[str, Any]) -> dict[str, Any]:
    """Return every value a training run of ``parameters`` uses (MarlConfig's and the evaluation's)."""
    config, evaluation = _split(parameters, 0)
    values = dataclasses.asdict(config)
    for name in _NOT_SWEPT:
        values.pop(name)
    return {**values, **evaluation}


def training_schema() -> Schema:
    """Return the parameters a training sweep's spec may set, with their check and hints."""
    parameters = parameters_from_dataclass(MarlConfig, "MarlConfig")
    for name in _NOT_SWEPT:
        parameters.pop(name, None)
    parameters.update(_EVALUATION)
    renamed = {old: (new,) for old, new in RENAMED.items()}
    hints = {
        **_NOT_SWEPT,
        **{old: f"renamed {new} (the environment's name)" for old, new in RENAMED.items()},
    }
    return Schema(
        parameters, check=check, hints=hints, resolve=resolve, renamed=renamed, unkeyed=_UNKEYED
    )


def train_population(
    config: MarlConfig,
    on_batch: Callable[[dict[str, float], Any], None] | None = None,
    logger: Any = None,
) -> tuple[Any, Callable[[], Mapping[str, Policy]], dict[str, Any]]:
    """Train ``config`` with its library; return ``(model, make_population, stats)``.

    ``model``: the SB3 ``PPO`` (``library="sb3"``) or the TorchRL ``(actor, critic)``;
    ``make_population()``: a fresh deterministic policy per agent (``agent_0``, ...); ``stats``:
    :func:`~baselines.rl.marl.train`'s (``frames`` in environment steps, ``train_seconds``,
    ``curve``). ``on_batch`` and ``logger`` as :func:`~baselines.rl.marl.train` takes them
    (``logger`` only for TorchRL: SB3 writes its own logs to ``config.log_dir``).
    """
    if config.library == "sb3":
        model, stats = train_sb3(config, on_batch)
        return model, lambda: sb3_population(model, config), stats
    actor, critic, stats = train(config, on_batch, logger)
    return (actor, critic), lambda: population(actor, config), stats


def train_run(parameters: Mapping[str, Any], seed: int) -> list[dict[str, Any]]:
    """Train one population of ``parameters`` with ``seed``, measure it held out; return its row.

    The row is :data:`TRAINING_ROWS`' (module docstring). Raises ValueError before training for
    parameters :func:`training_schema` refuses.
    """
    import torch

    config, evaluation = _split(parameters, seed)
    seeds = HELD_OUT_SEEDS[: evaluation["held_out"]]
    if config.seed in seeds:  # a key-derived seed is below 2**32: a clash is rare, never silent
        raise ValueError(f"training seed {config.seed} is one of the held-out seeds {seeds}")
    torch.set_num_threads(1)  # the runs are the parallelism
    _, make, stats = train_population(config)
    held_out = measure_over(
        make,
        seeds,
        evaluation["eval_games"],
        evaluation["eval_last"],
        num_agents=config.num_agents,
        num_samples=config.num_samples,
        **held_out_settings(config),
    )
    mean = held_out["mean"]
    curve = stats["curve"]
    row: dict[str, Any] = {
        "frames": int(stats["frames"]),
        "train_seconds": float(stats["train_seconds"]),
        "train_bits": float(curve[-1]["bits_per_game"]) if curve else None,
    }
    for name in ("bits", "ground_truth_success", "judged_success", "distance", "motions"):
        row[name] = float(mean[name])
    row["cv_ratio"] = None if mean["cv_ratio"] is None else float(mean["cv_ratio"])
    for name in ("intent_motions_start", "intent_motions_end", "redrawn"):
        row[name] = stats[name]
    row["skipped_minibatches"] = stats.get("skipped_minibatches")  # TorchRL's trainings only
    return [row]
