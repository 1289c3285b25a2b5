"""The compiled discrimination verdict and clustering against a scipy oracle: exactly equal.

The oracle is the verdict as first written: one ``dtw.distance`` call per pair from Python, the
window in a deque and its distance matrix rebuilt each game, and scipy's single linkage
(``fcluster(..., criterion="distance")``) for the clusters. Every float and every count must be
the same, over random sequences of games made to hit the edges: ties (exact copies, a threshold
equal to a distance), ``theta = 0``, a window of 1, a full window wrapping around, trajectories of
different lengths, float32 and non-contiguous inputs.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pytest
from scipy.cluster.hierarchy import fcluster, linkage
from scipy.spatial.distance import squareform

from imitation_env import dtw
from imitation_env.motions import Discrimination, RecentDemonstrations, cluster_motions


def oracle_labels(matrix: np.ndarray, threshold: float) -> np.ndarray:
    """Single linkage cut at ``threshold`` by scipy, labels by first appearance."""
    n = matrix.shape[0]
    if n <= 1:
        return np.zeros(n, dtype=np.int64)
    condensed = squareform((matrix + matrix.T) / 2.0, checks=False)
    raw = fcluster(linkage(condensed, method="single"), t=threshold, criterion="distance")
    _, first, inverse = np.unique(raw, return_index=True, return_inverse=True)
    order = np.argsort(np.argsort(first))
    return order[inverse].astype(np.int64)


class OracleWindow:
    """The reference verdict, one Python/scipy step at a time."""

    def __init__(self, threshold: float, window: int) -> None:
        self.threshold = threshold
        self.trajectories: deque[np.ndarray] = deque(maxlen=window)
        self.distances = np.zeros((0, 0))

    def judge(self, demonstration, imitation) -> Discrimination:
        d = np.asarray(demonstration, dtype=np.float64)
        m = np.asarray(imitation, dtype=np.float64)
        h = len(self.trajectories)
        to_past = np.array(
            [[dtw.distance(x, past) for past in self.trajectories] for x in (d, m)]
        ).reshape(2, h)
        full = np.empty((h + 1, h + 1))
        full[:h, :h] = self.distances
        full[h, :h] = full[:h, h] = to_past[0]
        full[h, h] = 0.0
        labels = oracle_labels(full, self.threshold)
        sizes = np.bincount(labels)
        nearest = int(np.argmin(np.append(to_past[1], dtw.distance(m, d))))
        success = bool(labels[nearest] == labels[h])
        repeated = bool(sizes[labels[h]] >= 2)
        categories = int(np.count_nonzero(sizes >= 2))
        bits = math.log2(categories) if success and repeated and categories > 1 else 0.0
        self.trajectories.append(d)
        start = full.shape[0] - len(self.trajectories)
        self.distances = full[start:, start:].copy()
        return Discrimination(success, repeated, categories, bits, dtw.distance(d, m))


def _motions(rng: np.random.Generator, count: int, length: int) -> list[np.ndarray]:
    """``count`` base motions: straight segments between random points, ``length`` samples."""
    t = np.linspace(0.0, 1.0, length)[:, None]
    ends = rng.uniform(-0.3, 0.3, size=(count, 2, 3))
    return [a + t * (b - a) for a, b in ends]


def _games(rng: np.random.Generator, num_games: int, noise: float, lengths: list[int]):
    """(demonstration, imitation) pairs drawn from a few repeated motions, with edge cases."""
    bases = {length: _motions(rng, int(rng.integers(1, 6)), length) for length in lengths}
    previous: list[np.ndarray] = []
    for _ in range(num_games):
        length = lengths[int(rng.integers(len(lengths)))]
        pool = bases[length]
        d = pool[int(rng.integers(len(pool)))] + noise * rng.standard_normal((length, 3))
        kind = rng.integers(6)
        if kind == 0 and previous:  # an exact copy of an earlier demonstration: distance 0 ties
            d = previous[int(rng.integers(len(previous)))].copy()
        if kind == 1:  # the imitation copies d exactly
            m = d.copy()
        elif kind == 2 and previous:  # it copies an earlier demonstration exactly
            m = previous[int(rng.integers(len(previous)))].copy()
        elif kind == 3:  # another motion, maybe of another length
            other = lengths[int(rng.integers(len(lengths)))]
            m = bases[other][int(rng.integers(len(bases[other])))].copy()
        else:
            m = d + noise * rng.standard_normal(d.shape)
        previous.append(d)
        yield d, m


def _threshold(rng: np.random.Generator, games: list, kind: str) -> float:
    if kind == "zero":
        return 0.0
    # A distance between two demonstrations: theta sits exactly on a merge height.
    i, j = rng.integers(len(games), size=2)
    at = dtw.distance(games[i][0], games[j][0])
    return {"at": at, "twice": 2.0 * at + 0.01, "huge": 1e3}[kind]


@pytest.mark.parametrize("window", [1, 2, 3, 7, 32])
@pytest.mark.parametrize("noise", [0.0, 0.002, 0.05])
@pytest.mark.parametrize("theta_kind", ["zero", "at", "twice", "huge"])
def test_verdicts_equal_the_oracle(window, noise, theta_kind):
    for seed in range(4):
        rng = np.random.default_rng([window, int(noise * 1000), seed])
        lengths = [10] if seed % 2 == 0 else [4, 10, 13]  # odd seeds: lengths vary and grow
        games = list(_games(rng, 3 * window + 12, noise, lengths))
        theta = _threshold(rng, games, theta_kind)
        ours, oracle = RecentDemonstrations(theta, window), OracleWindow(theta, window)
        for k, (d, m) in enumerate(games):
            if k % 5 == 1:
                d = d.astype(np.float32)  # converted exactly, as before
            if k % 7 == 2:
                m = np.asfortranarray(m)[::-1][::-1]  # not C-contiguous
            if k % 6 == 5:
                m = m[::2]  # an imitation shorter than the demonstrations
            expected = oracle.judge(d, m)
            assert ours.judge(d, m) == expected, (seed, k)
            assert len(ours) == len(oracle.trajectories)


def test_verdicts_equal_the_oracle_with_many_categories():
    # Many repeated motions in the default window: several bits per game.
    rng = np.random.default_rng(11)
    bases = _motions(rng, 16, 20)
    ours, oracle = RecentDemonstrations(0.01), OracleWindow(0.01, 32)
    bits = []
    for k in range(200):
        d = bases[k % 16] + 0.001 * rng.standard_normal((20, 3))
        m = bases[(k if k % 3 else k + 1) % 16] + 0.001 * rng.standard_normal((20, 3))
        expected = oracle.judge(d, m)
        assert ours.judge(d, m) == expected
        bits.append(expected.bits)
    assert max(bits) > 2.0


@pytest.mark.parametrize("window", [63, 64, 65, 130])
def test_verdicts_equal_the_oracle_across_words_of_the_relation(window):
    # The same-motion relation is kept as bits, 64 slots to a word: windows whose W + 1 slots
    # end just below, on and past a word's edge, and span three words. Eight repeated motions,
    # imitated well or by another one, so that clusters join slots of different words.
    rng = np.random.default_rng(window)
    bases = _motions(rng, 8, 6)
    ours, oracle = RecentDemonstrations(0.01, window), OracleWindow(0.01, window)
    verdicts = []
    for _ in range(window + 40):
        d = bases[int(rng.integers(8))] + 0.001 * rng.standard_normal((6, 3))
        m = d + 0.001 * rng.standard_normal((6, 3))
        if rng.random() < 0.3:
            m = bases[int(rng.integers(8))].copy()
        expected = oracle.judge(d, m)
        assert ours.judge(d, m) == expected
        verdicts.append(expected)
    assert max(v.categories for v in verdicts) == 8
    assert any(v.bits > 0 for v in verdicts)
    assert any(not v.success for v in verdicts)


def test_a_refused_game_leaves_the_window_unchanged():
    rng = np.random.default_rng(4)
    games = list(_games(rng, 30, 0.01, [8]))
    ours, oracle = RecentDemonstrations(0.05, 5), OracleWindow(0.05, 5)
    bad = np.full((8, 3), np.nan)
    for k, (d, m) in enumerate(games):
        if k % 4 == 3:
            with pytest.raises(ValueError, match="demonstration"):
                ours.judge(bad, m)
            with pytest.raises(ValueError, match="imitation"):
                ours.judge(d, np.where(np.arange(8)[:, None] == 2, np.inf, m))
            with pytest.raises(ValueError, match="demonstration"):
                ours.judge(d[:, :2], m)
            with pytest.raises(ValueError, match="imitation"):
                ours.judge(d, np.zeros((0, 3)))
        assert ours.judge(d, m) == oracle.judge(d, m)


def test_recent_demonstrations_checks_its_arguments_by_the_common_rule():
    with pytest.raises(TypeError, match="threshold"):
        RecentDemonstrations(threshold=True)
    with pytest.raises(ValueError, match="threshold"):
        RecentDemonstrations(threshold=math.inf)
    with pytest.raises(TypeError, match="window"):
        RecentDemonstrations(threshold=0.1, window=2.0)
    assert RecentDemonstrations(np.float32(0.5), np.int64(3)).window == 3


@pytest.mark.parametrize("n", [0, 1, 2, 5, 17, 40, 64, 65, 150])
def test_cluster_motions_equals_scipy(n):
    rng = np.random.default_rng(n)
    for trial in range(30):
        # A coarse grid makes many equal distances; the threshold is one of them or zero.
        points = rng.integers(0, 6, size=(n, 2)) * 0.5
        matrix = np.abs(points[:, None, :] - points[None, :, :]).sum(axis=2)
        if trial % 3 == 0 and n:  # asymmetric within allclose's tolerance
            matrix = matrix + 1e-12 * np.triu(rng.random((n, n)), 1)
        values = np.unique(matrix) if n else np.zeros(1)
        threshold = float(values[trial % len(values)]) if trial % 4 else 0.0
        assert (
            cluster_motions(matrix, threshold).tolist() == oracle_labels(matrix, threshold).tolist()
        )


def test_a_verdict_that_takes_four_questions():
    # Trajectories on the x axis, the imitation m at the origin: each distance from m is the sum
    # of a trajectory's squared points, and LB_Kim sees only its ends. Asked in LB_Kim order,
    # the members outside d's cluster first offer o1 (nearer than d), d's cluster then c1
    # (nearer than o1), the outside o2 (nearer still), and the cluster nothing: m's nearest,
    # o2, is outside, and the imitation fails. A verdict that stopped asking after two
    # questions would call it a success.
    def on_x(*xs: float) -> np.ndarray:
        points = np.zeros((len(xs), 3))
        points[:, 0] = xs
        return points

    o1, c1, o2 = on_x(0.1, 1.35, 1.35, 0.1), on_x(0.8, 0.8, 0.8, 0.8), on_x(0.5, 0.5, 0.5, 0.5)
    d, m = on_x(1.0, 1.0, 1.0, 1.0), on_x(0.0, 0.0, 0.0, 0.0)
    assert dtw.distance(m, o2) < dtw.distance(m, c1) < dtw.distance(m, o1) < dtw.distance(m, d)
    ours, oracle = RecentDemonstrations(0.45, 8), OracleWindow(0.45, 8)  # only c1 and d the same
    for member in (o1, c1, o2):
        assert ours.judge(member, member) == oracle.judge(member, member)
    verdict = ours.judge(d, m)
    assert verdict == oracle.judge(d, m)
    assert (verdict.success, verdict.repeated, verdict.categories) == (False, True, 1)
