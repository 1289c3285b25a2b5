"""Category Distance (eq. 1), Category Variance (eq. 2), ECV and the simple measures, by hand."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.agents.random_policy import random_category_sets
from baselines.reproduction.metrics import (
    ActionDistance,
    CategoryVariance,
    TrajectoryDistance,
    category_distance,
    category_variance,
    expected_category_variance,
    imitative_success,
    number_of_categories,
)
from imitation_env import dtw
from imitation_env.robot import Arm

EUCLID = ActionDistance()
ARM = Arm()


class Injected:
    """An injected d: absolute difference of the first coordinate, counting its calls."""

    def __init__(self) -> None:
        self.prepared = 0

    def prepare(self, categories):
        self.prepared += 1
        return np.asarray(categories, dtype=float)[:, :1]

    def nearest(self, queries, prototypes):
        return np.abs(queries - prototypes.T).min(axis=1)


def points(*values: float) -> np.ndarray:
    return np.array(values, dtype=float)[:, None]


def test_category_distance_by_hand():
    # A = {0, 1}, B = {0.5}: sum_a min_b = 0.5 + 0.5, sum_b min_a = 0.5, over |A| + |B| = 3
    assert category_distance(points(0, 1), points(0.5), EUCLID) == pytest.approx(0.5)
    # A = {0, 4}, B = {1, 2, 3}: (1 + 1) + (1 + 2 + 1) = 6, over 5
    assert category_distance(points(0, 4), points(1, 2, 3), EUCLID) == pytest.approx(1.2)
    assert category_distance(points(1, 2), points(2, 1), EUCLID) == 0.0


def test_category_distance_is_symmetric_and_uses_the_injected_distance():
    d = Injected()
    a = np.array([[0.0, 9.0], [3.0, -9.0]])  # the injected d ignores the second column
    b = np.array([[1.0, 0.0]])
    assert category_distance(a, b, d) == pytest.approx((1 + 2 + 1) / 3)
    assert category_distance(b, a, d) == category_distance(a, b, d)


def test_category_variance_by_hand_and_prepares_each_set_once():
    population = [points(0), points(1), points(3)]
    # CD({0},{1}) = 1, CD({0},{3}) = 3, CD({1},{3}) = 2: mean over 3 pairs = 2
    assert category_variance(population, EUCLID) == pytest.approx(2.0)
    d = Injected()
    five = [points(k) for k in range(5)]
    # pairs (i, j) have CD |i - j|: sum over pairs 20, over 10 pairs
    assert category_variance(five, d) == pytest.approx(2.0)
    assert d.prepared == 5
    assert category_variance([points(0, 1), points(0.5)], EUCLID) == pytest.approx(0.5)


def test_empty_sets_and_small_populations_are_refused():
    with pytest.raises(ValueError, match="non-empty"):
        category_distance(points(), points(1), EUCLID)
    with pytest.raises(ValueError, match="at least 2 agents"):
        category_variance([points(1)], EUCLID)
    with pytest.raises(ValueError, match="prepare"):
        category_distance(points(1), points(1), distance=lambda a, b: 0)
    with pytest.raises(ValueError, match=r"\(K, 6\)"):
        category_distance(np.zeros((2, 5)), np.zeros((2, 5)))


def test_trajectory_distance_is_dtw_of_noise_free_world_trajectories():
    a, b = random_category_sets([3, 4], np.random.default_rng(0), ARM)
    d = TrajectoryDistance(ARM, 20)
    ta, tb = d.prepare(a), d.prepare(b)
    np.testing.assert_allclose(ta[1], ARM.trajectory(a[1, :3], a[1, 3:], 20))
    by_hand = np.array([[dtw.distance(x, y) for y in tb] for x in ta])
    expected = (by_hand.min(axis=1).sum() + by_hand.min(axis=0).sum()) / 7
    assert category_distance(a, b, d) == pytest.approx(expected, rel=1e-12)
    assert category_distance(a, a, d) == 0.0


def test_ecv_is_the_cv_of_random_sets_of_the_same_sizes():
    sizes = [4, 6, 5]
    d = TrajectoryDistance(ARM, 15)
    ecv = expected_category_variance(sizes, np.random.default_rng(3), ARM, d)
    again = category_variance(random_category_sets(sizes, np.random.default_rng(3), ARM), d)
    assert ecv == again > 0


def test_cv_of_shared_categories_is_far_below_ecv():
    # two agents holding nearly the same categories vs random sets of the same sizes
    rng = np.random.default_rng(7)
    (shared,) = random_category_sets([30], rng, ARM)
    other = shared + rng.uniform(-0.005, 0.005, shared.shape)
    d = TrajectoryDistance(ARM, 20)
    assert category_variance([shared, other], d) < 0.1 * expected_category_variance(
        [30, 30], rng, ARM, d
    )


def test_success_and_number_of_categories():
    assert imitative_success([True, False, True, True]) == 0.75
    assert number_of_categories([np.zeros((3, 6)), np.zeros((0, 6)), None]) == 1.0
    with pytest.raises(ValueError, match="non-empty"):
        imitative_success([])


def test_trajectory_cache_changes_nothing():
    a, b = random_category_sets([6, 5], np.random.default_rng(4), ARM)
    plain = TrajectoryDistance(ARM, 15)
    cached = TrajectoryDistance(ARM, 15, cache_size=8)
    for _ in range(3):  # fills, hits, and overflows (11 actions > 8) the cache
        np.testing.assert_array_equal(cached.prepare(a), plain.prepare(a))
        assert category_distance(a, b, cached) == category_distance(a, b, plain)
    assert 0 < cached.cached <= 8
    assert plain.cached == 0
    partly = np.concatenate([b, a[:2]])
    np.testing.assert_array_equal(cached.prepare(a), plain.prepare(a))
    np.testing.assert_array_equal(cached.prepare(partly), plain.prepare(partly))  # 2 hits, full
    both = np.concatenate([a, b, a[:2]])  # one set larger than the cache, with a repeat
    np.testing.assert_array_equal(cached.prepare(both), plain.prepare(both))
    np.testing.assert_array_equal(cached.prepare(a[:0]), plain.prepare(a[:0]))
    assert cached.prepare(a[:0]).shape == (0, 15, 3)


def _evolve(sets: list[np.ndarray], rng: np.random.Generator) -> list[np.ndarray]:
    # What a block does to repertoires: some categories shift, some go, some come, or stay put.
    out = []
    for s in sets:
        s = s.copy()
        if len(s) and rng.random() < 0.5:
            moved = rng.random(len(s)) < 0.3
            s[moved] += rng.uniform(-0.01, 0.01, (int(moved.sum()), 6))
        if len(s) > 1 and rng.random() < 0.4:
            s = np.delete(s, rng.integers(len(s)), axis=0)
        if rng.random() < 0.4:
            (new,) = random_category_sets([int(rng.integers(1, 4))], rng, ARM)
            s = np.concatenate([s, new])
        if rng.random() < 0.2:
            s = s[rng.permutation(len(s))]
        out.append(s)
    return out


@pytest.mark.parametrize("seed", range(4))
def test_tracked_category_variance_equals_the_plain_one_bit_for_bit(seed):
    rng = np.random.default_rng(seed)
    d = TrajectoryDistance(ARM, 12)
    tracker = CategoryVariance(d)
    sets = random_category_sets([int(k) for k in rng.integers(1, 12, 4)], rng, ARM)
    sets[1] = np.concatenate([sets[1], sets[0][:2]])  # categories two agents share exactly
    sets[2] = np.concatenate([sets[2][:1], sets[2]])  # and one agent holds twice
    given = 0
    for step in range(12):
        population = sets[: 2 + step % 3]  # the population changes size too
        if step == 7:
            population = population[::-1]  # and order: positions only decide what is reused
        assert tracker(population) == category_variance(population, d)
        if step % 4 == 0:  # the same sets again: every search is reused
            assert tracker(population) == category_variance(population, d)
        given += _check_searches(tracker, population, d)
        sets = _evolve(sets, rng)
    assert given > 0


def _check_searches(tracker: CategoryVariance, population: list, d: TrajectoryDistance) -> int:
    # What the tracker gives of its searches is what fresh searches give, indices included;
    # returns how many pairs it gives.
    searches = tracker.searches(population)
    prepared = [d.prepare(s) for s in population]
    for (i, j), (indices, distances) in searches.items():
        expected = dtw.nearest_many(prepared[i], prepared[j])
        np.testing.assert_array_equal(indices, expected[0])
        np.testing.assert_array_equal(distances, expected[1])
    assert tracker.searches(population[::-1]) == {}  # not the last call's population
    return len(searches)


def test_tracked_searches_are_exact_where_equal_distances_meet_and_order_changes():
    # Two categories with the same trajectory (the second a copy of the first): every query is at
    # equal distances from both, and the lowest index must win as in a fresh search.
    rng = np.random.default_rng(11)
    d = TrajectoryDistance(ARM, 12)
    tracker = CategoryVariance(d)
    a, b = random_category_sets([5, 4], rng, ARM)
    population = [a, b]
    tracker(population)
    assert _check_searches(tracker, population, d) == 2
    moved_b = np.concatenate([b[:1], b[:1] + 1e-3, b[1:]])  # a new category at a low position
    population = [a, moved_b]
    tracker(population)
    assert _check_searches(tracker, population, d) == 2
    population = [a, np.concatenate([moved_b[:1], moved_b])]  # a repeat in front: a tie
    assert tracker(population) == category_variance(population, d)
    assert _check_searches(tracker, population, d) == 2
    population = [a, population[1][::-1].copy()]  # order changed: its pairs are searched again
    assert tracker(population) == category_variance(population, d)
    _check_searches(tracker, population, d)
    population = [a + 1e-3, population[1]]  # new queries: searched afresh, exact again
    assert tracker(population) == category_variance(population, d)
    assert _check_searches(tracker, population, d) == 2


@pytest.mark.parametrize("shared", [False, True])
def test_tracked_searches_leave_out_a_tie_with_an_added_category(shared):
    # b's first action with a coordinate 0.0, and the same action with -0.0: other bytes (a new
    # category), the same trajectory. Added in front, it ties with the one a's categories found.
    # shared: a holds b's first category too, at distance 0 from both: the twin's own nearest
    # distance, the bound below which an added category need not be searched, is that 0.
    rng = np.random.default_rng(11)
    d = TrajectoryDistance(ARM, 12)
    tracker = CategoryVariance(d)
    a, b = random_category_sets([5, 4], rng, ARM)
    b[0, 1] = 0.0
    if shared:  # and none of a's others is nearest to it: that is the only tie
        (pool,) = random_category_sets([40], rng, ARM)
        others = pool[dtw.nearest_many(d.prepare(pool), d.prepare(b))[0] != 0]
        a = np.concatenate([others[:2], b[:1], others[2:4]])
    twin = b[:1].copy()
    twin[0, 1] = -0.0
    assert twin.tobytes() != b[:1].tobytes()
    tracker([a, b])
    population = [a, np.concatenate([twin, b])]
    assert tracker(population) == category_variance(population, d)
    prepared = [d.prepare(s) for s in population]
    assert 0 in dtw.nearest_many(prepared[0], prepared[1])[0]  # the twin wins those ties
    assert _check_searches(tracker, population, d) == 1  # (0, 1) is left out
    population = [a + 1e-3, population[1]]  # searched afresh: the twin (position 0) wins
    tracker(population)
    assert _check_searches(tracker, population, d) == 2
    swapped = population[1][[1, 0, 2, 3, 4]]  # the tied two swap places
    population = [population[0], swapped]
    assert tracker(population) == category_variance(population, d)
    assert _check_searches(tracker, population, d) == 1  # (0, 1) is left out again


def test_tracked_category_variance_checks_its_input():
    with pytest.raises(TypeError, match="TrajectoryDistance"):
        CategoryVariance(EUCLID)  # type: ignore[arg-type]
    tracker = CategoryVariance(TrajectoryDistance(ARM, 10))
    a, b = random_category_sets([3, 2], np.random.default_rng(1), ARM)
    with pytest.raises(ValueError, match="at least 2 agents"):
        tracker([a])
    with pytest.raises(ValueError, match="non-empty"):
        tracker([a, b[:0]])
    with pytest.raises(ValueError, match=r"shape \(K, 6\)"):
        tracker([a, b[:, :3]])
    assert tracker([a, b]) == category_variance([a, b], TrajectoryDistance(ARM, 10))
