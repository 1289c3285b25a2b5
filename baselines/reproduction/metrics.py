"""The paper's measures (section 4): imitative success, number of categories, CD, CV and ECV.

* *Imitative success* over a block of games: the fraction of games whose verdict was success.
* *Number of categories*: the mean repertoire size over the population's agents.
* *Category Distance* between two agents' category sets A and B (equation 1, Belpaeme's weighted
  sum of minimum distances)::

      CD(A, B) = (sum_{a in A} min_{b in B} d(a, b) + sum_{b in B} min_{a in A} d(a, b)) / (|A| + |B|)

* *Category Variance* of a population A_1..A_N (equation 2): the mean CD over the N (N - 1) / 2
  unordered pairs of agents.
* *ECV*: the CV of a population of agents with random categories, in the same numbers as the real
  agents' (:func:`baselines.agents.random_policy.random_category_sets`): the chance level the CV must beat.

The category distance d(a, b)
-----------------------------
The paper leaves d open. The default, :class:`TrajectoryDistance`, is the DTW distance
(:func:`imitation_env.dtw`, metres) between the *noise-free world-frame trajectories* of the two
categories' actions, ``Arm().trajectory(start, end, T)``. Why: a category is an action together
with what it looks like, and the agents compare categories by DTW of trajectories, so d should too;
but observation prototypes live in each agent's own camera frame (and are noisy), so comparing them
across agents would measure the cameras, not the categories. The world frame is every agent's action
frame (identical arms), so the noise-free trajectory of an action is frame-independent and it is
the same for two commanded actions the arm executes identically (targets projected onto the same
reachable points). :class:`ActionDistance`, the Euclidean distance between the 6-D actions, is the
cheap alternative.

Each min in equation 1 is a nearest-prototype search, so CD is two calls of a distance's
``nearest`` (for the default, :func:`imitation_env.dtw.nearest_many`, which can prune); a
:class:`Distance` first ``prepare``-s every agent's set once (the trajectories), so a CV over N
agents computes N sets of trajectories, not N (N - 1).

A CD between an empty set and anything is undefined (a min over nothing): ``ValueError``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from baselines.agents.random_policy import random_category_sets
from imitation_env import dtw
from imitation_env.body import ACTION_SIZE
from imitation_env.robot import Arm

__all__ = [
    "ActionDistance",
    "Distance",
    "TrajectoryDistance",
    "category_distance",
    "category_variance",
    "expected_category_variance",
    "imitative_success",
    "number_of_categories",
]


@runtime_checkable
class Distance(Protocol):
    """A category distance d(a, b), in two steps so that each set is prepared only once."""

    def prepare(self, categories: np.ndarray) -> np.ndarray:
        """Return the representation of a category set ``(K, ...)`` that :meth:`nearest` takes."""

    def nearest(self, queries: np.ndarray, prototypes: np.ndarray) -> np.ndarray:
        """Return ``(Q,)`` float64: for each prepared query, d to its nearest prepared prototype."""


class TrajectoryDistance:
    """d(a, b) = DTW (m) between the noise-free world-frame trajectories of actions a and b.

    ``cache_size > 0`` memoises up to that many trajectories by the exact bytes of their action
    (the trajectory is a deterministic function of the action), which pays when the same
    repertoires are measured every 100 games and most of their categories have not moved; the
    cache is emptied when full. Results are identical with and without it.
    """

    def __init__(self, arm: Arm | None = None, num_samples: int = 50, cache_size: int = 0) -> None:
        """Trajectories of ``num_samples`` points of ``arm`` (default: the environment's arm)."""
        if isinstance(num_samples, bool) or not isinstance(num_samples, int) or num_samples < 2:
            raise ValueError(f"num_samples must be an integer >= 2, got {num_samples!r}")
        if isinstance(cache_size, bool) or not isinstance(cache_size, int) or cache_size < 0:
            raise ValueError(f"cache_size must be an integer >= 0, got {cache_size!r}")
        self.arm = Arm() if arm is None else arm
        self.num_samples = num_samples
        self.cache_size = cache_size
        self._cache: dict[bytes, np.ndarray] = {}

    @property
    def cached(self) -> int:
        """The number of trajectories memoised now (at most ``cache_size``)."""
        return len(self._cache)

    def prepare(self, categories: np.ndarray) -> np.ndarray:
        """Return the trajectories ``(K, T, 3)`` float64, world frame, m, of actions ``(K, 6)``."""
        actions = _as_actions(categories)
        out = np.empty((actions.shape[0], self.num_samples, 3))
        cache = self._cache if self.cache_size else None
        for k, action in enumerate(actions):
            key = action.tobytes() if cache is not None else b""
            trajectory = cache.get(key) if cache is not None else None
            if trajectory is None:
                trajectory = self.arm.trajectory(action[:3], action[3:], self.num_samples)
                if cache is not None:
                    if len(cache) >= self.cache_size:
                        cache.clear()
                    cache[key] = trajectory
            out[k] = trajectory
        return out

    def nearest(self, queries: np.ndarray, prototypes: np.ndarray) -> np.ndarray:
        """Return the DTW distance (m) of each query trajectory to its nearest prototype."""
        return dtw.nearest_many(queries, prototypes)[1]


class ActionDistance:
    """d(a, b) = Euclidean distance (m) between the actions as points of the 6-D action space."""

    def prepare(self, categories: np.ndarray) -> np.ndarray:
        """Return the category set as ``(K, D)`` float64 points (any ``(K, ...)`` set is flattened)."""
        points = np.asarray(categories, dtype=np.float64)
        if points.ndim < 1:
            raise ValueError(f"a category set must have shape (K, ...), got {points.shape}")
        points = points.reshape(points.shape[0], int(np.prod(points.shape[1:])))
        if not np.isfinite(points).all():
            raise ValueError("a category set contains NaN or infinite values")
        return points

    def nearest(self, queries: np.ndarray, prototypes: np.ndarray) -> np.ndarray:
        """Return the Euclidean distance of each query point to its nearest prototype point."""
        difference = queries[:, None, :] - prototypes[None, :, :]
        return np.sqrt(np.einsum("qpd,qpd->qp", difference, difference)).min(axis=1)


def _as_actions(categories: ArrayLike) -> np.ndarray:
    actions = np.asarray(categories, dtype=np.float64)
    if actions.ndim != 2 or actions.shape[1] != ACTION_SIZE:
        raise ValueError(f"a category set must be actions of shape (K, 6), got {actions.shape}")
    if not np.isfinite(actions).all():
        raise ValueError("a category set contains NaN or infinite actions")
    return actions


def _default(distance: Distance | None) -> Distance:
    if distance is None:
        return TrajectoryDistance()
    if not isinstance(distance, Distance):
        raise ValueError(
            f"distance must provide prepare() and nearest() (a metrics.Distance), got {distance!r}"
        )
    return distance


def _cd_prepared(a: np.ndarray, b: np.ndarray, distance: Distance) -> float:
    if len(a) == 0 or len(b) == 0:
        raise ValueError(
            f"category distance needs two non-empty category sets, got sizes {len(a)} and {len(b)}"
        )
    total = float(np.sum(distance.nearest(a, b))) + float(np.sum(distance.nearest(b, a)))
    return total / (len(a) + len(b))


def category_distance(a: ArrayLike, b: ArrayLike, distance: Distance | None = None) -> float:
    """Return CD(A, B) (equation 1) in the units of d (m for the defaults).

    ``a`` and ``b`` are category sets (for the default distance: actions ``(K, 6)``, world frame).
    """
    d = _default(distance)
    return _cd_prepared(d.prepare(np.asarray(a)), d.prepare(np.asarray(b)), d)


def category_variance(population: Sequence[ArrayLike], distance: Distance | None = None) -> float:
    """Return CV (equation 2): the mean CD over all unordered pairs of the agents' category sets.

    ``population`` holds N >= 2 non-empty category sets (default distance: actions ``(K_i, 6)``).
    """
    d = _default(distance)
    if len(population) < 2:
        raise ValueError(f"category variance needs at least 2 agents, got {len(population)}")
    prepared = [d.prepare(np.asarray(categories)) for categories in population]
    n = len(prepared)
    total = 0.0
    for i in range(n - 1):
        for j in range(i + 1, n):
            total += _cd_prepared(prepared[i], prepared[j], d)
    return 2.0 * total / (n * (n - 1))


def expected_category_variance(
    sizes: Sequence[int],
    rng: np.random.Generator,
    arm: Arm | None = None,
    distance: Distance | None = None,
) -> float:
    """Return the ECV: the CV of random category sets of the given ``sizes`` (drawn from ``rng``)."""
    arm = Arm() if arm is None else arm
    return category_variance(random_category_sets(sizes, rng, arm), distance)


def imitative_success(verdicts: ArrayLike) -> float:
    """Return the fraction of successful games among ``verdicts`` (bools), in [0, 1]."""
    verdicts = np.asarray(verdicts)
    if verdicts.ndim != 1 or verdicts.size == 0:
        raise ValueError(f"verdicts must be a non-empty 1-D sequence, got shape {verdicts.shape}")
    return float(np.mean(verdicts.astype(bool)))


def number_of_categories(category_sets: Sequence[np.ndarray | None]) -> float:
    """Return the mean number of categories over the agents' category sets (None counts as 0)."""
    if len(category_sets) == 0:
        raise ValueError("number_of_categories needs at least one agent")
    return float(np.mean([0 if c is None else len(c) for c in category_sets]))
