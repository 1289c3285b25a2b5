"""The paper's experiments, and one run of an experiment played through the PettingZoo AEC loop.

Experiments (:data:`EXPERIMENTS`; all with the one :class:`~baselines.agents.parameters.GameParameters`)
-------------------------------------------------------------------------------------------------
========================  ========  ========  ==========  ==================================  ======
name                      agents    feedback  calibrated  learner                             runs
========================  ========  ========  ==========  ==================================  ======
``fig2``                  2         yes       yes         :class:`ImitatorLearner` (sec. 3)   10
``fig3``                  5         yes       yes         :class:`ImitatorLearner`            10
``fig6``                  2         no        no          :class:`InitiatorLearner` (5.2)     100
``fig6_5agents``          5         no        no          :class:`InitiatorLearner`           10
========================  ========  ========  ==========  ==================================  ======

10000 games each. Figures 4 and 5 are the CV and ECV of the runs of ``fig2`` and ``fig3``
(:data:`DERIVED`): they are computed from those runs, never rerun. The paper does not say how many
runs the 5-agent variant had; 10 is used.

One run (:func:`run_once`)
--------------------------
The AEC environment ``imitation_game_v0.raw_env`` (without PettingZoo's order-enforcing wrapper,
which only checks the order of calls, and this loop makes them in order) is built with the
experiment's population and game and the parameters' noise and T, reset with the run's seed, and
every agent gets a fresh policy bound to ``env.unwrapped.body(agent)`` (so the policies' random
streams come from the same seed). Then the public loop ``for agent in env.agent_iter(): obs,
reward, termination, truncation, info = env.last(); ...; env.step(action)`` plays all games. The
info of the step that ends game k (every agent sees it, so it is counted once by its ``"game"``
index) gives the verdict and the ground-truth distance.

Output: one row (a dict) per block of :data:`BLOCK_GAMES` = 100 games (the last block may be
shorter when ``games`` is not a multiple of 100):

* ``experiment``, ``run``, ``seed``: what was played;
* ``block`` (0, 1, ...), ``games`` (games played at the block's end);
* ``success``: imitative success, the mean verdict over the block's games;
* ``categories``: the mean repertoire size over the agents at the block's end;
* ``distance``: the mean ground-truth DTW distance (m, world frame) between demonstration and
  imitation over the block;
* ``cv``: the category variance of the agents' repertoires at the block's end
  (:func:`baselines.reproduction.metrics.category_variance`, default d: DTW of noise-free world
  trajectories of the actions; measured by one
  :class:`~baselines.reproduction.metrics.CategoryVariance` per run, which gives the same values
  and reuses the previous block's searches); ``ecv``: the CV of agents with as many random
  categories (:class:`~baselines.agents.random_policy.RandomPopulation`, resized to the agents'
  repertoire sizes at every block end, from a Generator of the run's own, independent of the
  game). Agents with an empty repertoire are left out of both; fewer than two left (or
  ``category_variance_every_block=False``): both are ``None``;
* with ``instruments=True`` (default; :mod:`baselines.reproduction.instruments`, from a stream of
  the run's own, so the game is the same with or without them): ``adds_empty``, ``adds_random``,
  ``adds_failure``, ``adds_other`` and ``removals`` (categories added by origin and removed in the
  block, summed over the agents; ``None`` for policies without a repertoire), ``aligned`` and
  ``mutual`` (alignment of the repertoires) and ``random_success`` (the random-repertoire
  baseline), the last three every 10 blocks and at the last one (else ``None``), and
  ``instruments``: in the last row the JSON text of the run's success by role and pair and its
  turnover (rows hold scalars only), else ``None``. With ``instruments=False`` these columns
  are all ``None``.

A run is single-threaded: :func:`run_once` limits numba to one thread while it plays (and restores
the previous count; :func:`~baselines.reproduction.metrics.single_threaded` says why); parallelism
belongs across runs (:mod:`baselines.reproduction.runner`).

Seeds: :func:`run_seed` derives a run's seed from (base seed, experiment name, run index) with
``numpy.random.SeedSequence``, so a run's result depends on nothing else (not on ``--jobs``, nor on
the order or the other experiments of an invocation).
"""

from __future__ import annotations

import json
import zlib
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any, get_args

import numpy as np

from baselines.agents.category_learner import Selection
from baselines.agents.initiator_learner import FailureRule, SuccessRule
from baselines.agents.learners import Learner, make_learner
from baselines.agents.parameters import GameParameters
from baselines.agents.policy import Policy
from baselines.agents.random_policy import RandomPopulation
from baselines.agents.rollout import play
from baselines.reproduction.instruments import COLUMNS as INSTRUMENT_COLUMNS
from baselines.reproduction.instruments import RunInstruments, noise_radius
from baselines.reproduction.metrics import (
    CategoryVariance,
    TrajectoryDistance,
    ecv_stream,
    imitative_success,
    number_of_categories,
    single_threaded,
)
from imitation_env import checks, imitation_game_v0
from imitation_env.noise import Noise
from imitation_env.seeding import named_stream

__all__ = [
    "BLOCK_GAMES",
    "DERIVED",
    "EXPERIMENTS",
    "NAMES",
    "PAPER",
    "PAPER_COUNTS",
    "PAPER_PRINTED",
    "PAPER_RUNS",
    "Experiment",
    "resolve",
    "run_once",
    "run_seed",
]

BLOCK_GAMES = 100  # the paper averages per 100 games and computes the CV every 100 games


@dataclass(frozen=True)
class Experiment:
    """One experiment: the population, the game, the learner (and its switches), games and runs.

    ``selection`` (both learners), ``failure_rule``, ``imitator_random_add`` and ``success_rule``
    (initiator learner only) are passed to the learner; the defaults are our reading of the paper's games (see
    :mod:`baselines.agents.initiator_learner`).
    """

    name: str
    num_agents: int
    feedback: bool
    calibrated: bool
    learner: Learner
    num_games: int = 10000
    runs: int = 10
    selection: Selection = "random"
    failure_rule: FailureRule = "high_success_shift"
    imitator_random_add: bool = True
    success_rule: SuccessRule = "none"

    def __post_init__(self) -> None:
        for name, kinds in (
            ("learner", Learner),
            ("selection", Selection),
            ("failure_rule", FailureRule),
            ("success_rule", SuccessRule),
        ):
            checks.choice(f"Experiment.{name}", getattr(self, name), get_args(kinds))
        for name in ("feedback", "calibrated", "imitator_random_add"):
            checks.boolean(f"Experiment.{name}", getattr(self, name))
        for name in ("num_agents", "num_games", "runs"):
            low = 2 if name == "num_agents" else 1
            # A plain int, so that asdict() and the JSON records never hold a numpy integer.
            object.__setattr__(
                self, name, checks.integer(f"Experiment.{name}", getattr(self, name), low)
            )
        # A switch the learner does not read would make a sweep dimension that changes nothing.
        if self.learner != "initiator":
            for name, default in (
                ("failure_rule", "high_success_shift"),
                ("imitator_random_add", True),
                ("success_rule", "none"),
            ):
                if getattr(self, name) != default:
                    raise ValueError(
                        f"Experiment.{name} applies to the initiator learner (section 5.2) only; "
                        f"learner is {self.learner!r}"
                    )

    def as_dict(self) -> dict[str, Any]:
        """Return the experiment as a plain dict (for JSON and run keys)."""
        return asdict(self)

    def make_policy(self, parameters: GameParameters) -> Policy:
        """Return a fresh, unbound policy of this experiment's learner, with its switches."""
        return make_learner(
            self.learner,
            parameters,
            selection=self.selection,
            failure_rule=self.failure_rule,
            imitator_random_add=self.imitator_random_add,
            success_rule=self.success_rule,
        )


EXPERIMENTS: dict[str, Experiment] = {
    "fig2": Experiment("fig2", 2, feedback=True, calibrated=True, learner="imitator"),
    "fig3": Experiment("fig3", 5, feedback=True, calibrated=True, learner="imitator"),
    "fig6": Experiment("fig6", 2, feedback=False, calibrated=False, learner="initiator", runs=100),
    "fig6_5agents": Experiment(
        "fig6_5agents", 5, feedback=False, calibrated=False, learner="initiator"
    ),
}
"""The experiments that are played."""

DERIVED: dict[str, str] = {"fig4": "fig2", "fig5": "fig3"}
"""Figures computed from another experiment's runs (CV and ECV)."""

NAMES: tuple[str, ...] = tuple(sorted([*EXPERIMENTS, *DERIVED]))
"""Every experiment, played or derived, in the order of the paper's figures (fig2 ... fig6_5agents)."""

PAPER_PRINTED: dict[str, dict[str, tuple[str, str | None]]] = {
    "fig2": {"categories": ("345.46", "2.34"), "success": ("0.95", "0.01")},
    "fig3": {"success": ("0.80", None)},
    "fig6": {"categories": ("9.04", "0.89"), "success": ("0.82", "0.01")},
    "fig6_5agents": {"categories": ("1.28", "0.14")},
}
"""The paper's numbers as printed, (mean, +- or None): the digits give each one's rounding interval."""

PAPER: dict[str, dict[str, Any]] = {
    **{
        name: {
            key: (float(mean), None if pm is None else float(pm))
            for key, (mean, pm) in numbers.items()
        }
        for name, numbers in PAPER_PRINTED.items()
    },
    "fig4": {"cv_below_ecv": "always"},
    "fig5": {"cv_below_ecv": "always"},
}
"""The paper's reported numbers: (mean, +- or None) per measure; fig4/5: CV below ECV."""

PAPER_COUNTS: dict[str, dict[str, str]] = {
    "fig2": {
        "categories": "4: 'The number of action categories rises steadily and reaches (345.46 "
        "+- 2.34) after 10000 games.'",
    },
    "fig6": {
        "categories": "5.2: 'the agents are capable of developing a repertoire consisting of 9.04 "
        "+- 0.89 action categories': the repertoire developed, read as the one reached at the end, "
        "as the next sentence's 5-agent count is 'after 10000 interactions'.",
        "categories_overall": "The same sentence has no 'after 10000 games' (fig2's has); it "
        "pairs the count with 'the imitative success remains (0.82 +- 0.01)', a run average, and "
        "the caption plots the 'Number of categories developed over 10000 games [...] averaged "
        "per 100 games': read as the run average.",
    },
    "fig6_5agents": {
        "categories": "5.2: 'the average number of categories for a population of 5 agents after "
        "10000 interactions was found to be 1.28 +- 0.14'.",
        "categories_overall": "The same number read as a run average, as for fig6; 'after 10000 "
        "interactions' speaks for the end.",
    },
}
"""Which category counts are compared with the paper's number, each with its textual grounds.

``categories``: the repertoire size at the last block (the end of the run); ``categories_overall``:
its mean over the run's blocks. fig2 is compared at the end only, as its text says.
"""

PAPER_RUNS: dict[str, tuple[int, str]] = {
    "fig2": (10, "the caption of figure 2"),
    "fig3": (10, "the caption of figure 3"),
    "fig6": (100, "the caption of figure 6"),
    "fig6_5agents": (10, "not given; assumed as in the paper's other 5-agent runs"),
}
"""How many runs each of the paper's numbers averages, and where that is said."""


def resolve(names: list[str]) -> tuple[list[str], list[str]]:
    """Return (requested names, the played experiments they need), validated, in order, no repeats."""
    requested: list[str] = []
    played: list[str] = []
    for name in names:
        if name not in EXPERIMENTS and name not in DERIVED:
            raise ValueError(f"unknown experiment {name!r}; known: {list(NAMES)}")
        if name not in requested:
            requested.append(name)
        base = DERIVED.get(name, name)
        if base not in played:
            played.append(base)
    return requested, played


def run_seed(base_seed: int, experiment: str, run: int) -> int:
    """Return the seed (int in [0, 2**63)) of run ``run`` of ``experiment`` for ``base_seed``."""
    checks.integer("seed", base_seed, 0)
    checks.integer("run index", run, 0)
    key = zlib.crc32(experiment.encode("utf-8"))  # stable across processes, unlike hash()
    sequence = np.random.SeedSequence(int(base_seed), spawn_key=(key, int(run)))
    return int(sequence.generate_state(1, np.uint64)[0] >> np.uint64(1))


def _experiment(experiment_or_config: Experiment | str) -> Experiment:
    if isinstance(experiment_or_config, Experiment):
        return experiment_or_config
    if isinstance(experiment_or_config, str):
        if experiment_or_config in DERIVED:
            raise ValueError(
                f"{experiment_or_config} is computed from the runs of "
                f"{DERIVED[experiment_or_config]}; run that experiment"
            )
        if experiment_or_config not in EXPERIMENTS:
            raise ValueError(
                f"unknown experiment {experiment_or_config!r}; known: {sorted(EXPERIMENTS)}"
            )
        return EXPERIMENTS[experiment_or_config]
    raise ValueError(f"expected an Experiment or a name, got {type(experiment_or_config).__name__}")


def run_once(
    experiment_or_config: Experiment | str,
    parameters: GameParameters | None = None,
    seed: int = 0,
    games: int | None = None,
    *,
    run: int = 0,
    category_variance_every_block: bool = True,
    instruments: bool = True,
    policy_factory: Callable[[str], Policy] | None = None,
    on_block: Callable[[int, dict[str, Policy]], None] | None = None,
) -> list[dict[str, Any]]:
    """Play one run and return its rows, one per 100-game block (see the module docstring).

    ``seed`` is this run's seed (the environment's reset seed; see :func:`run_seed` to derive it);
    ``games`` defaults to the experiment's; ``run`` is only copied into the rows.
    ``policy_factory(agent)`` replaces the experiment's learner (e.g. to evaluate learned policies);
    CV and ECV use the policies' :meth:`~baselines.agents.policy.Policy.categories`.
    ``instruments`` adds the columns of :mod:`baselines.reproduction.instruments` to every row
    (module docstring) and the run's ``instruments`` summary to the last row.
    ``on_block(games, policies)`` is called at every block end, after the row is made (e.g. to
    draw the repertoires: :mod:`baselines.reproduction.maps`); it must not change the policies.
    """
    experiment = _experiment(experiment_or_config)
    parameters = GameParameters() if parameters is None else parameters
    if not isinstance(parameters, GameParameters):
        raise ValueError(f"parameters must be a GameParameters, got {type(parameters).__name__}")
    games = experiment.num_games if games is None else games
    games = checks.integer("games", games, 1)
    seed = checks.integer("seed", seed, 0)

    with single_threaded():
        return _play(
            experiment,
            parameters,
            int(seed),
            int(games),
            run,
            category_variance_every_block,
            instruments,
            policy_factory,
            on_block,
        )


def _play(
    experiment: Experiment,
    parameters: GameParameters,
    seed: int,
    games: int,
    run: int,
    with_cv: bool,
    with_instruments: bool,
    policy_factory: Callable[[str], Policy] | None,
    on_block: Callable[[int, dict[str, Policy]], None] | None,
) -> list[dict[str, Any]]:
    # The raw AEC environment: play() is the one loop of the project and calls the AEC API in its
    # order, so PettingZoo's order-enforcing wrapper would only add its cost (a third of a step);
    # the tests check that both give the same rows.
    env = imitation_game_v0.raw_env(
        num_agents=experiment.num_agents,
        feedback=experiment.feedback,
        calibrated=experiment.calibrated,
        num_games=int(games),
        **parameters.env_kwargs(),
    )
    policies = {
        agent: experiment.make_policy(parameters)
        if policy_factory is None
        else policy_factory(agent)
        for agent in env.possible_agents
    }
    arm = env.unwrapped.arm
    # Repertoires (learned and random) change little between blocks: memoise their trajectories.
    distance = TrajectoryDistance(arm, parameters.num_samples, cache_size=20_000)
    # CV and ECV are measured every block on sets that change little: reuse last block's searches.
    variances = (CategoryVariance(distance), CategoryVariance(distance))
    random_agents = RandomPopulation(experiment.num_agents, ecv_stream(seed), arm)
    instruments = None
    if with_instruments:
        # The instruments' own stream too: measuring never changes the game.
        instruments_rng = named_stream(seed, 0x1A5)
        noise = Noise(parameters.execution_noise, parameters.noise_mode)
        instruments = RunInstruments(
            env.possible_agents,
            env.unwrapped.body,
            noise_radius(arm, noise, instruments_rng, parameters.num_samples),
            instruments_rng,
        )

    rows: list[dict[str, Any]] = []
    verdicts: list[bool] = []
    distances: list[float] = []

    def record(info: dict[str, Any]) -> None:
        verdicts.append(bool(info["success"]))
        distances.append(float(info["distance"]))
        if instruments is not None:
            instruments.game(info)
        finished = info["game"] + 1
        if finished % BLOCK_GAMES == 0 or finished == games:
            rows.append(
                _block_row(
                    experiment.name, run, seed, len(rows), finished, verdicts, distances,
                    policies, distance, variances, random_agents, with_cv, instruments,
                    finished == games,
                )
            )  # fmt: skip
            verdicts.clear()
            distances.clear()
            if on_block is not None:
                on_block(finished, policies)

    next_game = play(env, policies, seed, record)
    if next_game != games:
        raise RuntimeError(f"the environment reported {next_game} finished games out of {games}")
    return rows


def _block_row(
    name: str,
    run: int,
    seed: int,
    block: int,
    games: int,
    verdicts: list[bool],
    distances: list[float],
    policies: dict[str, Policy],
    distance: TrajectoryDistance,
    variances: tuple[CategoryVariance, CategoryVariance],
    random_agents: RandomPopulation,
    with_cv: bool,
    instruments: RunInstruments | None,
    last: bool,
) -> dict[str, Any]:
    sets = [policy.categories() for policy in policies.values()]
    sizes = [0 if s is None else len(s) for s in sets]
    present = [s for s in sets if s is not None and len(s) > 0]
    cv = ecv = None
    resized = None
    if with_cv and len(present) >= 2:
        cv = variances[0](present)
        resized = random_agents.resize(sizes)
        ecv = variances[1]([s for s in resized if len(s) > 0])
    row = {
        "experiment": name,
        "run": int(run),
        "seed": int(seed),
        "block": block,
        "games": games,
        "success": imitative_success(verdicts),
        "categories": number_of_categories(sets),
        "distance": float(np.mean(distances)),
        "cv": cv,
        "ecv": ecv,
    }
    row.update(dict.fromkeys(INSTRUMENT_COLUMNS))
    if instruments is not None:
        repertoires = [getattr(policy, "repertoire", None) for policy in policies.values()]
        row.update(
            instruments.block(
                games, repertoires, sets if with_cv else [], resized, distance, last, variances[0]
            )
        )
        if last:
            row["instruments"] = json.dumps(instruments.summary())
    return row
