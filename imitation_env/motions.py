"""Ground truth about motions: when two are the same, how to group them, and the discrimination verdict.

The paper's agents judge an imitation by their own categories (section 3); those categories are
hidden inside a policy, and a learned judge can simply say "success". This module judges from what
happened in the world instead, so that any population (the paper's agents, random play, learned
policies) is judged the same way. Everything here is in the world frame, metres.

*Same motion* (:func:`same_motion_threshold`)
    Two trajectories are the same motion when their DTW distance (:func:`imitation_env.dtw.distance`)
    is at most the threshold ``theta``: the ``quantile`` (default 0.95) of the DTW distance between
    two independent noisy executions of one action, over ``samples`` random actions (two reachable
    gripper points each) of the default arm, drawn from a fixed seed. So ``theta`` is tied to the
    execution noise: the noise cannot tell motions apart that are closer than it, and with no noise
    ``theta = 0``. Deterministic: the same arguments give the same float in every process.

*Distinct motions* (:func:`cluster_motions`)
    Single-linkage clustering (:func:`scipy.cluster.hierarchy.linkage`) cut at ``theta``: two
    trajectories share a cluster when a chain of trajectories, each within ``theta`` of the next,
    joins them (the connected components of the same-motion relation). Labels are numbered in
    order of first appearance, so they do not depend on scipy's internal order.

*Discrimination* (:class:`RecentDemonstrations`)
    An initiator's repertoire, seen from outside, is what it has recently demonstrated. Of the
    initiator's last ``window`` executed demonstrations H and this game's demonstration d:

    1. cluster H + [d] into distinct motions; a *category* is a cluster of two or more members,
       a motion the initiator repeated ("every consistently repeatable and observable motion of
       the robot arm will constitute a different action category", section 3); ``k`` is their
       number;
    2. the imitation m *succeeds by ground truth* when the member of H + [d] nearest to m (DTW,
       lowest index among ties, d last) is in d's cluster: the imitation is recognisable as the
       motion demonstrated, among everything the initiator has recently shown;
    3. the game's *bits* are ``log2(k)`` when m succeeds and d is in a category, else 0: how much
       the imitation told apart. A population that repeats one motion gets 0 bits however well it
       copies it (log2(1) = 0); one that never repeats a motion (random play) gets 0 bits; an
       imitator that ignores O1 succeeds about once in ``k``. A population sharing ``K`` repeated
       motions gets up to ``log2(min(K, (window + 1) // 2))`` (4 bits for the default window).

    Then d joins the window (the oldest demonstration leaves when it is full).
"""

from __future__ import annotations

import functools
import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.cluster.hierarchy import fcluster, linkage
from scipy.spatial.distance import squareform

from imitation_env import dtw
from imitation_env.noise import Noise, NoiseAnchor
from imitation_env.robot import Arm

__all__ = [
    "DISCRIMINATION_WINDOW",
    "Discrimination",
    "RecentDemonstrations",
    "cluster_motions",
    "same_motion_threshold",
]

DISCRIMINATION_WINDOW = 32
"""How many of an initiator's past demonstrations the discrimination verdict looks back on."""

_THRESHOLD_SEED = 20030101  # fixed: the threshold is a property of the noise, not of a run


def same_motion_threshold(
    noise: Noise, num_samples: int = 50, quantile: float = 0.95, samples: int = 256
) -> float:
    """Return ``theta`` (m): the DTW distance up to which two world-frame trajectories are one motion.

    The ``quantile`` of the DTW distance between two executions of the same random action under
    execution ``noise`` (see the module docstring), with trajectories of ``num_samples`` points.
    """
    if not isinstance(noise, Noise):
        raise TypeError(f"noise must be an imitation_env.noise.Noise, got {type(noise).__name__}")
    if isinstance(num_samples, bool) or not isinstance(num_samples, int | np.integer):
        raise TypeError(f"num_samples must be an integer, got {num_samples!r}")
    if num_samples < 2:
        raise ValueError(f"num_samples must be at least 2, got {num_samples}")
    if not (isinstance(quantile, float | int) and 0.0 < quantile <= 1.0):
        raise ValueError(f"quantile must be a number in (0, 1], got {quantile!r}")
    if isinstance(samples, bool) or not isinstance(samples, int | np.integer) or samples < 1:
        raise ValueError(f"samples must be a positive integer, got {samples!r}")
    return _threshold(noise, int(num_samples), float(quantile), int(samples))


@functools.lru_cache(maxsize=64)
def _threshold(noise: Noise, num_samples: int, quantile: float, samples: int) -> float:
    arm = Arm()
    rng = np.random.default_rng(_THRESHOLD_SEED)
    anchor = NoiseAnchor.of_arm(arm)  # execution noise acts in the world frame, as in a Body
    points = arm.sample_reachable(rng, 2 * samples).reshape(samples, 2, 3)  # start, end
    distances = np.empty(samples)
    for i, action in enumerate(points):
        executed = [noise.perturb(action, anchor, rng, role="execution") for _ in range(2)]
        first, second = (arm.trajectory(start, end, num_samples) for start, end in executed)
        distances[i] = dtw.distance(first, second)
    return float(np.quantile(distances, quantile))


def cluster_motions(distances: ArrayLike, threshold: float) -> np.ndarray:
    """Return the distinct-motion labels ``(n,)`` int64 of ``n`` trajectories, numbered from 0.

    ``distances``: their symmetric ``(n, n)`` DTW matrix (m); single linkage cut at
    ``threshold`` (m), so two trajectories share a label when a chain of members, each within
    ``threshold`` of the next, joins them. Labels are numbered in order of first appearance.
    """
    matrix = np.asarray(distances, dtype=np.float64)
    if matrix.ndim != 2 or matrix.shape[0] != matrix.shape[1]:
        raise ValueError(f"distances must be a square (n, n) matrix, got shape {matrix.shape}")
    if not np.isfinite(matrix).all() or (matrix < 0).any():
        raise ValueError("distances must be finite and non-negative")
    if not np.allclose(matrix, matrix.T):
        raise ValueError("distances must be symmetric")
    if not (isinstance(threshold, float | int) and math.isfinite(threshold) and threshold >= 0):
        raise ValueError(f"threshold must be a finite number >= 0, got {threshold!r}")
    n = matrix.shape[0]
    if n <= 1:
        return np.zeros(n, dtype=np.int64)
    condensed = squareform((matrix + matrix.T) / 2.0, checks=False)
    raw = fcluster(linkage(condensed, method="single"), t=threshold, criterion="distance")
    _, first, inverse = np.unique(raw, return_index=True, return_inverse=True)
    order = np.argsort(np.argsort(first))  # rank of each raw label by first appearance
    return order[inverse].astype(np.int64)


@dataclass(frozen=True)
class Discrimination:
    """One game's ground-truth verdict (see the module docstring).

    ``success``: the imitation is nearest to the demonstrated motion; ``repeated``: the
    demonstration repeats a motion of the window; ``categories``: ``k``, the repeated motions;
    ``bits``: ``log2(k)`` if success and repeated, else 0.
    """

    success: bool
    repeated: bool
    categories: int
    bits: float


class RecentDemonstrations:
    """An initiator's last ``window`` executed demonstrations (world frame) and their distances."""

    def __init__(self, threshold: float, window: int = DISCRIMINATION_WINDOW) -> None:
        """``threshold``: ``theta`` in metres (:func:`same_motion_threshold`)."""
        if not (isinstance(threshold, float | int) and math.isfinite(threshold) and threshold >= 0):
            raise ValueError(f"threshold must be a finite number >= 0, got {threshold!r}")
        if isinstance(window, bool) or not isinstance(window, int | np.integer) or window < 1:
            raise ValueError(f"window must be a positive integer, got {window!r}")
        self.threshold = float(threshold)
        self.window = int(window)
        self._trajectories: deque[np.ndarray] = deque(maxlen=self.window)
        self._distances = np.zeros((0, 0))  # DTW between the window's members, in window order

    def __len__(self) -> int:
        return len(self._trajectories)

    def judge(self, demonstration: ArrayLike, imitation: ArrayLike) -> Discrimination:
        """Return the verdict on ``imitation`` of ``demonstration`` (both ``(T, 3)``, world, m).

        Then ``demonstration`` joins the window.
        """
        d = np.asarray(demonstration, dtype=np.float64)
        m = np.asarray(imitation, dtype=np.float64)
        h = len(self._trajectories)
        # One distance at a time: at most 2 x 32 small DTWs per game, for which the threads of
        # dtw.pairwise cost far more than they save.
        to_past = np.array(
            [[dtw.distance(x, past) for past in self._trajectories] for x in (d, m)]
        ).reshape(2, h)
        m_to_d = dtw.distance(m, d)
        full = np.empty((h + 1, h + 1))
        full[:h, :h] = self._distances
        full[h, :h] = full[:h, h] = to_past[0]
        full[h, h] = 0.0
        labels = cluster_motions(full, self.threshold)
        sizes = np.bincount(labels)
        m_to_all = np.append(to_past[1], m_to_d)
        nearest = int(np.argmin(m_to_all))  # lowest index among ties; d is last
        success = bool(labels[nearest] == labels[h])
        repeated = bool(sizes[labels[h]] >= 2)
        categories = int(np.count_nonzero(sizes >= 2))
        bits = math.log2(categories) if success and repeated and categories > 1 else 0.0
        self._add(d, full)
        return Discrimination(success, repeated, categories, bits)

    def _add(self, d: np.ndarray, full: np.ndarray) -> None:
        self._trajectories.append(d)
        start = full.shape[0] - len(self._trajectories)  # 1 when the oldest fell out
        self._distances = full[start:, start:].copy()
