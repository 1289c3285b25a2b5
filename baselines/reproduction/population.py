"""Ground-truth repertoire measures for any population, learned ones included (no policy internals).

The paper's measures (:mod:`baselines.reproduction.metrics`) read the agents' category memories,
which a learned policy does not have, and its imitative success is the initiator's own verdict,
which a judge that always says "success" fakes. The measures here read only what the population
does in the world: which motions its initiators command (:class:`DemonstrationRecorder` wraps any
:class:`~baselines.agents.policy.Policy` and records the motion of each of its ``DEMONSTRATE``
actions) and the environment's ground-truth verdicts (``reward="discrimination"``,
:mod:`imitation_env.motions`). So the paper's agents and learned ones are measured by one
implementation, on the same games.

For the last ``last`` games of a rollout (the population's current repertoire, not its history):

* ``"motions"``: the number of *distinguishable motions* the population uses: all its commanded
  demonstrations, as noise-free world-frame trajectories
  (:class:`~baselines.reproduction.metrics.TrajectoryDistance`), clustered with
  :func:`imitation_env.motions.cluster_motions` at the same-motion threshold of the game's execution
  noise (:func:`imitation_env.motions.same_motion_threshold`), counting the clusters demonstrated at
  least twice (a motion used once is no category of a repertoire);
* an agent's *clustered repertoire*: the same clustering of its own demonstrations, one category
  per repeated cluster, represented by its medoid action (action frame = world frame, metres);
* ``"cv"``: the category variance (eq. 2, :func:`~baselines.reproduction.metrics.category_variance`,
  metres) of the clustered repertoires, and ``"ecv"`` its random baseline
  (:func:`~baselines.reproduction.metrics.expected_category_variance`, random repertoires of the same
  sizes, drawn from the ECV's own stream of the rollout's seed,
  :func:`~baselines.reproduction.metrics.ecv_stream`, as in every run); both ``None`` when an agent
  has no repeated motion (a CD with an empty set is undefined); ``"cv_ratio"``: CV / ECV (below 1: the
  repertoires are more alike than chance);
* ``"ground_truth_success"``: the fraction of games whose imitation succeeded by ground truth;
  ``"bits"``: the mean reward of ``reward="discrimination"`` (the task's measure);
* ``"judged_success"``: the initiators' own verdicts (the paper's imitative success, as the
  population judges itself); ``"distance"``: the mean ground-truth DTW distance (m) between
  demonstration and imitation.

:func:`measure` plays one seed; :func:`measure_over` several (fresh policies each), with the mean
and standard deviation over seeds of every measure.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces

from baselines.agents.policy import Policy
from baselines.agents.rollout import play
from baselines.reproduction.metrics import (
    TrajectoryDistance,
    category_variance,
    ecv_stream,
    expected_category_variance,
    single_threaded,
)
from imitation_env import checks, dtw, imitation_game_v0
from imitation_env.body import ACTION_SIZE, Body
from imitation_env.imitation_game_v0 import Phase
from imitation_env.motions import cluster_motions, same_motion_threshold

__all__ = [
    "MEASURES",
    "DemonstrationRecorder",
    "clustered_repertoire",
    "distinct_motions",
    "measure",
    "measure_over",
    "motion_labels",
]

MEASURES = (
    "bits",
    "ground_truth_success",
    "judged_success",
    "distance",
    "motions",
    "cv",
    "ecv",
    "cv_ratio",
)


class DemonstrationRecorder(Policy):
    """Any policy, with the motion (6,) of each of its ``DEMONSTRATE`` actions appended to ``log``.

    ``log`` is shared by the population's recorders: one entry ``(agent, motion)`` per game, in the
    order of the games (every game has exactly one demonstration).
    """

    def __init__(self, policy: Policy, log: list[tuple[str, np.ndarray]]) -> None:
        if not isinstance(policy, Policy):
            raise TypeError(f"policy must be a Policy, got {type(policy).__name__}")
        self.policy = policy
        self.log = log

    def bind(self, agent: str, body: Body, action_space: spaces.Box) -> None:
        """Seat the wrapped policy."""
        super().bind(agent, body, action_space)
        self.policy.bind(agent, body, action_space)

    def act(self, observation: Mapping[str, Any]) -> np.ndarray:
        """Return the wrapped policy's action; record it when demonstrating."""
        action = self.policy.act(observation)
        if int(observation["phase"]) == Phase.DEMONSTRATE:
            self.log.append((str(self.agent), np.asarray(action, np.float64)[:ACTION_SIZE].copy()))
        return action

    def categories(self) -> np.ndarray | None:
        """The wrapped policy's categories (``None`` for most learned policies)."""
        return self.policy.categories()


def motion_labels(
    actions: np.ndarray, threshold: float, distance: TrajectoryDistance
) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(labels (n,) int64, DTW matrix (n, n) m)`` of actions ``(n, 6)`` (m, world frame).

    Their noise-free trajectories (``distance``), clustered by single linkage at ``threshold`` (m,
    :func:`imitation_env.motions.cluster_motions`): one label per distinct motion.
    """
    trajectories = distance.prepare(actions)
    matrix = dtw.pairwise(trajectories, trajectories)
    return cluster_motions(matrix, threshold), matrix


def distinct_motions(
    actions: np.ndarray, threshold: float, distance: TrajectoryDistance | None = None
) -> int:
    """Return how many distinct motions among ``actions`` ``(n, 6)`` (m) were used at least twice."""
    actions = np.asarray(actions, dtype=np.float64).reshape(-1, ACTION_SIZE)
    if len(actions) == 0:
        return 0
    labels, _ = motion_labels(actions, threshold, distance or TrajectoryDistance())
    return int(np.count_nonzero(np.bincount(labels) >= 2))


def clustered_repertoire(
    actions: np.ndarray, threshold: float, distance: TrajectoryDistance | None = None
) -> np.ndarray:
    """Return the clustered repertoire ``(K, 6)`` (m) of demonstrated ``actions`` ``(n, 6)``.

    One category per motion demonstrated at least twice: the medoid of its cluster (the member
    with the least summed DTW distance to the others), in order of first appearance.
    """
    actions = np.asarray(actions, dtype=np.float64).reshape(-1, ACTION_SIZE)
    if len(actions) == 0:
        return np.zeros((0, ACTION_SIZE))
    labels, matrix = motion_labels(actions, threshold, distance or TrajectoryDistance())
    out = []
    for label in range(int(labels.max()) + 1):
        members = np.flatnonzero(labels == label)
        if len(members) >= 2:
            within = matrix[np.ix_(members, members)].sum(axis=1)
            out.append(actions[members[int(np.argmin(within))]])
    return np.asarray(out, dtype=np.float64).reshape(-1, ACTION_SIZE)


def measure(
    policies: Mapping[str, Policy],
    seed: int,
    num_games: int,
    last: int | None = None,
    **env_kwargs: Any,
) -> dict[str, Any]:
    """Play ``policies`` for ``num_games`` games on ``seed``; return the measures above.

    ``last``: how many final games are measured (default: all). ``env_kwargs`` go to
    ``imitation_game_v0.env`` (``reward`` is always ``"discrimination"``: the policies here do not
    learn from rewards, and the ground truth comes from it). Also returns ``"sizes"``, each agent's
    clustered repertoire size, and ``"threshold"`` (m). Single-threaded, as every run
    (:func:`~baselines.reproduction.metrics.single_threaded`): a training next to it keeps its
    PyTorch thread count.
    """
    if "reward" in env_kwargs and env_kwargs["reward"] != "discrimination":
        raise ValueError("measure plays reward='discrimination' (its ground truth); drop reward=")
    num_games = checks.integer("num_games", num_games, 1)
    last = checks.integer(
        "last (at most num_games)", num_games if last is None else last, 1, num_games
    )
    env_kwargs = {"num_agents": len(policies), **env_kwargs, "reward": "discrimination"}
    with single_threaded():
        return _measure(policies, seed, num_games, last, env_kwargs)


def _measure(
    policies: Mapping[str, Policy],
    seed: int,
    num_games: int,
    last: int,
    env_kwargs: dict[str, Any],
) -> dict[str, Any]:
    env = imitation_game_v0.env(num_games=num_games, **env_kwargs)
    log: list[tuple[str, np.ndarray]] = []
    recorders = {agent: DemonstrationRecorder(policy, log) for agent, policy in policies.items()}
    infos: list[dict[str, Any]] = []
    play(env, recorders, seed, infos.append)
    game = env.unwrapped
    threshold = same_motion_threshold(game.execution_noise, game.num_samples)
    infos, log = infos[-last:], log[-last:]
    distance = TrajectoryDistance(num_samples=game.num_samples)
    demonstrations = np.stack([motion for _, motion in log])
    repertoires = [
        clustered_repertoire(
            np.array([m for a, m in log if a == agent]).reshape(-1, ACTION_SIZE),
            threshold,
            distance,
        )
        for agent in env.possible_agents
    ]
    sizes = [len(r) for r in repertoires]
    cv = ecv = ratio = None
    if min(sizes) > 0:
        cv = category_variance(repertoires, distance)
        ecv = expected_category_variance(sizes, ecv_stream(seed), distance=distance)
        ratio = cv / ecv if ecv > 0 else None
    return {
        "bits": float(np.mean([info["bits"] for info in infos])),
        "ground_truth_success": float(np.mean([info["ground_truth"] for info in infos])),
        "judged_success": float(np.mean([info["success"] for info in infos])),
        "distance": float(np.mean([info["distance"] for info in infos])),
        "motions": distinct_motions(demonstrations, threshold, distance),
        "cv": cv,
        "ecv": ecv,
        "cv_ratio": ratio,
        "sizes": sizes,
        "threshold": threshold,
    }


def measure_over(
    make_policies: Callable[[], Mapping[str, Policy]],
    seeds: Sequence[int],
    num_games: int,
    last: int | None = None,
    **env_kwargs: Any,
) -> dict[str, Any]:
    """Return :func:`measure` on each of ``seeds`` (fresh ``make_policies()`` each) and a summary.

    ``{"seeds", "per_seed": [...], "mean": {measure: ...}, "std": {measure: ...}}``: mean and
    population standard deviation over the seeds; for ``cv``, ``ecv`` and ``cv_ratio`` over the
    seeds where they are defined (``None`` when on none), and ``"cv_defined"`` counts those seeds.
    """
    seeds = [int(seed) for seed in seeds]
    if not seeds:
        raise ValueError("measure_over needs at least one seed")
    per_seed = [measure(make_policies(), seed, num_games, last, **env_kwargs) for seed in seeds]
    mean: dict[str, Any] = {}
    std: dict[str, Any] = {}
    for key in MEASURES:
        values = [r[key] for r in per_seed if r[key] is not None]
        mean[key] = float(np.mean(values)) if values else None
        std[key] = float(np.std(values)) if values else None
    mean["cv_defined"] = sum(r["cv"] is not None for r in per_seed)
    return {"seeds": seeds, "per_seed": per_seed, "mean": mean, "std": std}
