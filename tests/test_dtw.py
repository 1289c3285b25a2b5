"""Tests of imitation_env.dtw against a plain reference DTW written here.

The reference is the textbook recurrence on a full (T+1) x (U+1) table with an infinite border, in
pure Python. It evaluates every cell cost with the same expression as the module, so on the same
inputs the two agree bit for bit (the assertions still use rtol 1e-9 for distances); on the dyadic
grid used for ties every cost and sum is exact, so equal distances are truly equal.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from imitation_env import dtw

SETTINGS = settings(max_examples=60, deadline=None)
RTOL = 1e-9


def reference_sq(a: np.ndarray, b: np.ndarray) -> float:
    """Accumulated squared-Euclidean cost of the best warping path (steps (1,0), (0,1), (1,1))."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    n, m = len(a), len(b)
    acc = [[math.inf] * (m + 1) for _ in range(n + 1)]
    acc[0][0] = 0.0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            dx = float(a[i - 1, 0]) - float(b[j - 1, 0])
            dy = float(a[i - 1, 1]) - float(b[j - 1, 1])
            dz = float(a[i - 1, 2]) - float(b[j - 1, 2])
            cost = dx * dx + dy * dy + dz * dz
            acc[i][j] = cost + min(acc[i - 1][j], acc[i][j - 1], acc[i - 1][j - 1])
    return acc[n][m]


def reference(a: np.ndarray, b: np.ndarray) -> float:
    return math.sqrt(reference_sq(a, b))


def brute_force_nearest(query: np.ndarray, prototypes: np.ndarray) -> tuple[int, float]:
    """First index of the smallest reference distance: the documented tie rule."""
    best_k, best = -1, math.inf
    for k in range(len(prototypes)):
        d = reference(query, prototypes[k])
        if d < best:
            best_k, best = k, d
    return best_k, best


# ----------------------------------------------------------------------------------------------------
# Strategies

coords = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False, width=64)
# Multiples of 1/4 in [-1, 1]: every cost and partial sum is exact, so ties are exact.
dyadic = st.sampled_from([-1.0, -0.75, -0.5, -0.25, 0.0, 0.25, 0.5, 0.75, 1.0])
dtypes = st.sampled_from([np.float64, np.float32])


def trajectory(max_length: int = 12, elements=coords):
    return st.integers(1, max_length).flatmap(
        lambda t: arrays(np.float64, (t, 3), elements=elements)
    )


@st.composite
def trajectory_set(draw, max_num=12, max_length=10, elements=coords, min_num=0):
    k = draw(st.integers(min_num, max_num))
    t = draw(st.integers(1, max_length))
    return draw(arrays(np.float64, (k, t, 3), elements=elements))


@st.composite
def adversarial_set(draw):
    """Prototypes built to stress pruning: duplicates, near-duplicates, all-equal sets, the query."""
    t = draw(st.integers(1, 8))
    query = draw(arrays(np.float64, (t, 3), elements=coords))
    base = draw(arrays(np.float64, (draw(st.integers(1, 6)), t, 3), elements=coords))
    pieces = [base]
    kind = draw(st.sampled_from(["dup", "near", "query", "const", "mixed"]))
    if kind in ("dup", "mixed"):
        pieces.append(base[draw(st.permutations(range(len(base))))])
    if kind in ("near", "mixed"):
        eps = draw(st.sampled_from([1e-15, 1e-12, 1e-9, 1e-6]))
        pieces.append(base + eps * draw(st.sampled_from([-1.0, 1.0])))
    if kind in ("query", "mixed"):
        pieces.append(np.repeat(query[None], 2, axis=0))
    if kind == "const":
        pieces = [np.full((draw(st.integers(1, 6)), t, 3), draw(coords))]
    protos = np.concatenate(pieces)
    order = draw(st.permutations(range(len(protos))))
    return query, protos[list(order)]


# ----------------------------------------------------------------------------------------------------
# distance


@SETTINGS
@given(a=trajectory(), b=trajectory(), dtype=dtypes)
def test_distance_equals_reference(a, b, dtype):
    a, b = a.astype(dtype), b.astype(dtype)
    assert dtw.distance(a, b) == pytest.approx(reference(a, b), rel=RTOL, abs=0.0)


@SETTINGS
@given(a=trajectory(), b=trajectory())
def test_distance_symmetric_and_zero_on_identical(a, b):
    assert dtw.distance(a, b) == dtw.distance(b, a)
    assert dtw.distance(a, a) == 0.0
    assert dtw.distance(a, a.copy()) == 0.0


def test_distance_known_values():
    a = np.zeros((3, 3))
    b = np.zeros((5, 3))
    b[:, 0] = [0.0, 0.0, 1.0, 0.0, 0.0]
    # The cell with b_2 costs 1 on every path: D = 1.
    assert dtw.distance(a, b) == 1.0
    # Time-shifted copies are at distance 0: warping absorbs the repetition.
    c = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]])
    d = np.array([[0.0, 0, 0], [0, 0, 0], [1, 0, 0], [2, 0, 0], [2, 0, 0]])
    assert dtw.distance(c, d) == 0.0
    assert dtw.distance([[0, 0, 0]], [[3, 4, 0]]) == 5.0  # lists and ints are accepted


def test_distance_agrees_with_dtaidistance():
    dtw_ndim = pytest.importorskip("dtaidistance.dtw_ndim")
    rng = np.random.default_rng(3)
    for t, u in [(50, 50), (50, 37), (1, 9)]:
        a, b = rng.random((t, 3)), rng.random((u, 3))
        assert dtw.distance(a, b) == pytest.approx(dtw_ndim.distance(a, b), rel=RTOL)


# ----------------------------------------------------------------------------------------------------
# nearest and nearest_many


@SETTINGS
@given(query=trajectory(), protos=trajectory_set(), dtype=dtypes)
def test_nearest_equals_brute_force(query, protos, dtype):
    protos = protos.astype(dtype)
    k, d = dtw.nearest(query, protos)
    bk, bd = brute_force_nearest(query, protos)
    assert k == bk
    assert d == pytest.approx(bd, rel=RTOL, abs=0.0) if bk >= 0 else d == math.inf


@SETTINGS
@given(
    query=trajectory(elements=dyadic),
    protos=trajectory_set(max_num=16, max_length=5, elements=dyadic, min_num=1),
)
def test_nearest_ties_go_to_lowest_index(query, protos):
    # Exact duplicates at random positions force ties; the grid makes many others.
    rng = np.random.default_rng(len(protos))
    dup = protos[rng.integers(len(protos), size=len(protos))]
    protos = np.concatenate([protos, dup])[rng.permutation(2 * len(protos))]
    assert dtw.nearest(query, protos) == brute_force_nearest(query, protos)


def test_nearest_ties_on_the_distance_not_its_square():
    # D(q, p0)^2 and D(q, p2)^2 are one ulp apart but have the same square root: p0 must win,
    # whichever of them the search visits first.
    q = np.full((9, 3), -0.11494443)
    p0 = np.full((4, 3), 0.6875)
    p0[3, 0] = 0.0
    p1 = np.full((4, 3), 0.6875)
    p2 = p1.copy()
    p2[1, 0] = 0.0
    protos = np.stack([p0, p1, p2])
    assert dtw.distance(q, p0) == dtw.distance(q, p2) < dtw.distance(q, p1)
    assert dtw.nearest(q, protos) == (0, dtw.distance(q, p0))
    assert dtw.nearest(q, protos[[2, 0]]) == (0, dtw.distance(q, p0))
    assert dtw.nearest(q, protos[[0, 2]]) == (0, dtw.distance(q, p0))
    assert dtw.nearest(q, protos, bound=dtw.distance(q, p0)) == (0, dtw.distance(q, p0))
    indices, _ = dtw.nearest_many(q[None], protos)
    assert indices.tolist() == [0]


@SETTINGS
@given(case=adversarial_set())
def test_pruning_never_changes_the_result(case):
    query, protos = case
    expected = brute_force_nearest(query, protos)
    k, d = dtw.nearest(query, protos)
    assert k == expected[0]
    assert d == pytest.approx(expected[1], rel=RTOL, abs=0.0)
    # The same search on a copy of the winner's observation: distance 0, first such index.
    target = protos[len(protos) // 2]
    zero = [i for i in range(len(protos)) if reference_sq(target, protos[i]) == 0.0]
    assert dtw.nearest(target, protos) == (zero[0], 0.0)


def test_nearest_realistic_curves_against_brute_force():
    # Smooth curves in a 0.5 m box, the queries noisy copies of some of them (the game's case), plus
    # unrelated queries: what the cascade prunes most and least.
    rng = np.random.default_rng(7)
    t = np.linspace(0.0, 1.0, 20)[:, None]
    start, end, bend = rng.random((3, 60, 1, 3)) * 0.5
    protos = (1 - t) ** 2 * start + 2 * t * (1 - t) * bend + t**2 * end
    for i in range(12):
        query = protos[i * 5] + rng.normal(0.0, 0.01, (20, 3)) if i % 2 else rng.random((20, 3))
        expected = brute_force_nearest(query, protos)
        k, d = dtw.nearest(query, protos)
        assert k == expected[0]
        assert d == pytest.approx(expected[1], rel=RTOL)


def test_nearest_game_sizes_against_unpruned_search():
    # T = 50, K = 400 (the sizes of the game): the pruned search against DTW on every prototype.
    rng = np.random.default_rng(11)
    t = np.linspace(0.0, 1.0, 50)[:, None]
    start, end, bend = rng.random((3, 400, 1, 3)) * 0.5
    protos = (1 - t) ** 2 * start + 2 * t * (1 - t) * bend + t**2 * end
    protos = np.concatenate([protos, protos[::7]])  # exact duplicates at higher indices
    for i in range(20):
        base = protos[rng.integers(len(protos))]
        query = base + rng.uniform(-0.02, 0.02, base.shape) if i % 4 else rng.random((50, 3)) * 0.5
        full = np.array([dtw.distance(query, p) for p in protos])
        expected = int(np.argmin(full))
        assert dtw.nearest(query, protos) == (expected, full[expected])
        assert dtw.nearest(query, protos.astype(np.float32))[0] == int(
            np.argmin([dtw.distance(query, p) for p in protos.astype(np.float32)])
        )


@SETTINGS
@given(query=trajectory(), protos=trajectory_set(min_num=1))
def test_check_finite_false_gives_the_same_result(query, protos):
    assert dtw.nearest(query, protos, check_finite=False) == dtw.nearest(query, protos)
    many = dtw.nearest_many(query[None], protos, check_finite=False)
    assert (many[0][0], many[1][0]) == dtw.nearest(query, protos)


def test_check_finite_false_still_checks_the_query():
    with pytest.raises(ValueError, match=r"^query: .*NaN"):
        dtw.nearest(np.full((3, 3), np.nan), GOOD_SET, check_finite=False)
    k, _ = dtw.nearest(GOOD, _with(GOOD_SET, (1, 0, 0), np.nan), check_finite=False)
    assert k in (0, 1)  # unspecified, but no exception and a valid index


def test_nearest_empty_and_single():
    query = np.ones((4, 3))
    assert dtw.nearest(query, np.empty((0, 4, 3))) == (-1, math.inf)
    proto = np.zeros((1, 6, 3))
    k, d = dtw.nearest(query, proto)
    assert k == 0
    assert d == pytest.approx(reference(query, proto[0]), rel=RTOL)
    assert isinstance(k, int)
    assert isinstance(d, float)
    assert dtw.nearest(query, np.repeat(query[None], 5, axis=0)) == (0, 0.0)


@SETTINGS
@given(queries=trajectory_set(max_num=5), protos=trajectory_set(), dtype=dtypes)
def test_nearest_many_equals_nearest(queries, protos, dtype):
    protos = protos.astype(dtype)
    idx, dist = dtw.nearest_many(queries.astype(dtype), protos)
    assert idx.dtype == np.int64
    assert dist.dtype == np.float64
    assert idx.shape == dist.shape == (len(queries),)
    for i, query in enumerate(queries.astype(dtype)):
        k, d = dtw.nearest(query, protos)
        assert idx[i] == k
        assert dist[i] == d


def _bounded_expected(query: np.ndarray, protos: np.ndarray, bound: float) -> tuple[int, float]:
    # The documented meaning of bound: only prototypes at a distance <= bound count.
    k, d = dtw.nearest(query, protos)
    return (k, d) if d <= bound else (-1, math.inf)


@SETTINGS
@given(
    case=st.one_of(
        adversarial_set(),
        st.tuples(trajectory(8), trajectory_set(min_num=1, max_length=8)),
        st.tuples(trajectory(6, dyadic), trajectory_set(min_num=1, max_length=6, elements=dyadic)),
    ),
    scale=st.sampled_from([0.0, 0.5, 0.999, 1.0, 1.001, 2.0]),
)
def test_bound_gives_the_unbounded_result_or_none(case, scale):
    query, protos = case
    k, d = dtw.nearest(query, protos)
    # The nearest distance itself and the floats next to it are the edges of "<= bound".
    bounds = [d * scale, d, np.nextafter(d, -np.inf) if d > 0 else 0.0, np.nextafter(d, np.inf)]
    for bound in bounds:
        expected = _bounded_expected(query, protos, bound)
        assert dtw.nearest(query, protos, bound=bound) == expected
        idx, dist = dtw.nearest_many(query[None], protos, bound=bound)
        assert (int(idx[0]), float(dist[0])) == expected
    assert dtw.nearest(query, protos, bound=d) == (k, d)
    if d > 0:
        assert dtw.nearest(query, protos, bound=np.nextafter(d, -np.inf)) == (-1, math.inf)


@SETTINGS
@given(
    queries=trajectory_set(max_num=6, min_num=1), protos=trajectory_set(min_num=1), data=st.data()
)
def test_nearest_many_bounds_per_query(queries, protos, data):
    bounds = np.array(
        data.draw(
            st.lists(
                st.floats(0.0, 4.0) | st.just(math.inf),
                min_size=len(queries),
                max_size=len(queries),
            )
        )
    )
    idx, dist = dtw.nearest_many(queries, protos, bound=bounds)
    for i, query in enumerate(queries):
        assert (int(idx[i]), float(dist[i])) == _bounded_expected(query, protos, bounds[i])


def test_bound_at_the_ends_of_the_float_range():
    # Squared distances below the smallest normal float, and bounds whose square overflows.
    query = np.zeros((3, 3))
    for offset in (1e-160, 3e-155, 1e-100, 1.0, 1e100, 1e150):
        protos = np.stack([query + offset, query + 2 * offset])
        k, d = dtw.nearest(query, protos)
        assert k == 0
        assert dtw.nearest(query, protos, bound=d) == (0, d)
        assert dtw.nearest(query, protos, bound=np.nextafter(d, -np.inf)) == (-1, math.inf)
        assert dtw.nearest(query, protos, bound=1e300) == (0, d)
    assert dtw.nearest(query, np.zeros((2, 3, 3)), bound=0.0) == (0, 0.0)


def test_bound_validation():
    for bad in (-1.0, math.nan, -math.inf):
        with pytest.raises(ValueError, match="bound"):
            dtw.nearest(GOOD, GOOD_SET, bound=bad)
        with pytest.raises(ValueError, match="bound"):
            dtw.nearest_many(GOOD_SET, GOOD_SET, bound=bad)
    with pytest.raises(ValueError, match="bound"):
        dtw.nearest_many(GOOD_SET, GOOD_SET, bound=[1.0, math.nan])
    with pytest.raises(ValueError, match=r"bound: expected .*shape \(2,\)"):
        dtw.nearest_many(GOOD_SET, GOOD_SET, bound=[1.0, 2.0, 3.0])
    for bad in (True, "1.0", None):
        with pytest.raises(TypeError, match="bound"):
            dtw.nearest(GOOD, GOOD_SET, bound=bad)
    for bad in (True, "x", None):
        with pytest.raises(TypeError, match="bound"):
            dtw.nearest_many(GOOD_SET, GOOD_SET, bound=bad)


# ----------------------------------------------------------------------------------------------------
# pairwise


@SETTINGS
@given(
    a_set=trajectory_set(max_num=6),
    b_set=trajectory_set(max_num=6),
    dtype=dtypes,
)
def test_pairwise_equals_reference(a_set, b_set, dtype):
    a_set, b_set = a_set.astype(dtype), b_set.astype(dtype)
    out = dtw.pairwise(a_set, b_set)
    assert out.shape == (len(a_set), len(b_set))
    assert out.dtype == np.float64
    for i in range(len(a_set)):
        for j in range(len(b_set)):
            assert out[i, j] == pytest.approx(reference(a_set[i], b_set[j]), rel=RTOL, abs=0.0)


@SETTINGS
@given(a_set=trajectory_set(max_num=9))
def test_pairwise_same_object_is_symmetric_and_exact(a_set):
    out = dtw.pairwise(a_set, a_set)
    assert np.array_equal(out, dtw.pairwise(a_set, a_set.copy()))
    assert np.array_equal(out, out.T)
    assert np.all(np.diag(out) == 0.0)


# ----------------------------------------------------------------------------------------------------
# validation

GOOD = np.zeros((4, 3))
GOOD_SET = np.zeros((2, 4, 3))


def test_validation_errors_name_the_argument():
    cases = [
        (lambda: dtw.distance(GOOD_SET, GOOD), "a", "dimensions"),
        (lambda: dtw.distance(GOOD, GOOD_SET), "b", "dimensions"),
        (lambda: dtw.nearest(GOOD_SET, GOOD_SET), "query", "dimensions"),
        (lambda: dtw.nearest(GOOD, GOOD_SET[None]), "prototypes", "dimensions"),
        (lambda: dtw.pairwise(GOOD, GOOD_SET), "a_set", "dimensions"),
        (lambda: dtw.distance(np.zeros((4, 2)), GOOD), "a", "last axis"),
        (lambda: dtw.distance(GOOD, np.zeros((0, 3))), "b", "at least one point"),
        (lambda: dtw.distance(GOOD, np.zeros(3)), "b", "dimensions"),
        (lambda: dtw.distance(np.full((4, 3), np.nan), GOOD), "a", "NaN"),
        (lambda: dtw.distance(GOOD, np.full((4, 3), np.inf)), "b", "NaN or infinite"),
        (lambda: dtw.distance(GOOD.astype(complex), GOOD), "a", "real"),
        (lambda: dtw.distance([["x", "y", "z"]], GOOD), "a", "real"),
        (lambda: dtw.nearest(np.zeros((4, 4)), GOOD_SET), "query", "last axis"),
        (lambda: dtw.nearest(GOOD, np.zeros((2, 4, 2))), "prototypes", "last axis"),
        (lambda: dtw.nearest(GOOD, np.zeros((4, 3))), "prototypes", "dimensions"),
        (lambda: dtw.nearest(GOOD, [np.zeros((4, 3)), np.zeros((5, 3))]), "prototypes", "same"),
        (lambda: dtw.nearest([[np.nan, 0, 0]], GOOD_SET), "query", "NaN"),
        (lambda: dtw.nearest([[np.nan, 0, 0]], np.zeros((0, 4, 3))), "query", "NaN"),
        (lambda: dtw.nearest(GOOD, _with(GOOD_SET, (1, 3, 2), np.inf)), "prototypes", "infinite"),
        (
            lambda: dtw.nearest(GOOD, _with(GOOD_SET, (1, 2, 0), np.nan).astype(np.float32)),
            "prototypes",
            "NaN",
        ),
        (lambda: dtw.nearest_many(GOOD, GOOD_SET), "queries", "dimensions"),
        (lambda: dtw.nearest_many(_with(GOOD_SET, (0, 0, 0), np.nan), GOOD_SET), "queries", "NaN"),
        (lambda: dtw.nearest_many(GOOD_SET, _with(GOOD_SET, (1, 0, 0), -np.inf)), "prototypes", ""),
        (lambda: dtw.pairwise(GOOD_SET, [np.zeros((4, 3)), np.zeros((2, 3))]), "b_set", "same"),
        (lambda: dtw.pairwise(np.zeros((2, 4, 4)), GOOD_SET), "a_set", "last axis"),
        (lambda: dtw.pairwise(GOOD_SET, _with(GOOD_SET, (0, 1, 1), np.nan)), "b_set", "NaN"),
    ]
    for call, name, problem in cases:
        with pytest.raises(ValueError, match=f"^{name}: .*{problem}"):
            call()


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_the_finiteness_check_finds_every_non_finite_value_and_only_those(dtype):
    # The check runs vectorised in the prototypes' own precision: a NaN or an infinity anywhere
    # (start, lanes, remainder) is found; the largest and the smallest finite values are not.
    rng = np.random.default_rng(8)
    protos = rng.random((37, 13, 3)).astype(dtype)
    query = rng.random((13, 3))
    for index in [(0, 0, 0), (5, 7, 1), (20, 12, 2), (36, 12, 2), (36, 11, 0)]:
        for bad in (np.nan, np.inf, -np.inf):
            with pytest.raises(ValueError, match=r"^prototypes: contains NaN or infinite"):
                dtw.nearest(query, _with(protos, index, bad))
            assert not dtw.all_finite(_with(protos, index, bad))  # the kernel the check runs
        info = np.finfo(dtype)
        for extreme in (info.max, -info.max, info.smallest_subnormal):
            dtw.nearest(query, _with(protos, index, extreme))  # finite: no error
            assert dtw.all_finite(_with(protos, index, extreme))


def _with(arr: np.ndarray, index: tuple[int, ...], value: float) -> np.ndarray:
    out = arr.copy()
    out[index] = value
    return out


def test_accepts_views_ints_and_mixed_dtypes():
    rng = np.random.default_rng(1)
    protos = rng.random((6, 8, 3))
    query = rng.random((3, 8)).T  # a transposed (non-contiguous) view
    expected = brute_force_nearest(query, protos)
    assert dtw.nearest(query, protos[:, ::-1][:, ::-1]) == pytest.approx(expected)
    assert (
        dtw.nearest(query.astype(np.float32), protos)[0]
        == brute_force_nearest(query.astype(np.float32), protos)[0]
    )
    # Read-only float32 views: what baselines.agents.repertoire passes.
    frozen = protos.astype(np.float32)
    frozen.flags.writeable = False
    assert dtw.nearest(query, frozen) == dtw.nearest(query, frozen.copy())
    ints = np.arange(12).reshape(4, 3)
    assert dtw.distance(ints, ints[::-1]) == pytest.approx(reference(ints, ints[::-1]), rel=RTOL)
    # float dtype objects other than numpy's own (here: with metadata) take the general path.
    for base in (np.float64, np.float32):
        tagged = protos.astype(np.dtype(base, metadata={"unit": "m"}))
        assert tagged.dtype is not np.dtype(base)
        assert dtw.nearest(query, tagged) == dtw.nearest(query, protos.astype(base))
        assert dtw.distance(tagged[0], tagged[1]) == dtw.distance(
            protos.astype(base)[0], protos.astype(base)[1]
        )


def test_within_bound_decides_each_pair_as_the_distance_does():
    rng = np.random.default_rng(10)
    for t, u in [(50, 50), (10, 13), (1, 1), (1, 6), (10, 10)]:
        a = rng.random((t, 3))
        protos = rng.random((9, u, 3))
        protos[3] = protos[1]  # a repeat: the buffers reused between members hold no state
        if t == u:  # near copies of a: the diagonal path decides them, and one exactly at
            protos[5] = a + rng.normal(0.0, 0.001, a.shape)  # the bound
            protos[6] = a
        far = [dtw.distance(a, p) for p in protos]
        for bound in (math.inf, float(np.median(far)), 0.0, far[2], far[5], max(far)):
            out = np.zeros(9, dtype=bool)
            dtw.within_bound(a, protos, bound, out)
            assert out.tolist() == [d <= bound for d in far]


def test_squared_distance_within_is_the_squared_distance_or_inf():
    rng = np.random.default_rng(9)
    for t, u in [(50, 50), (10, 13), (1, 1), (1, 6)]:
        a, b = rng.random((t, 3)), rng.random((u, 3))
        full = dtw.squared_distance(a, b)
        at = dtw.distance(a, b)
        assert math.sqrt(full) == at
        assert dtw.squared_distance_within(a, b, math.inf) == full
        assert dtw.squared_distance_within(a, b, at) == full  # the bound counts, as in nearest
        assert dtw.squared_distance_within(a, b, 2.0 * at) == full
        assert dtw.squared_distance_within(a, b, math.nextafter(at, 0.0)) == math.inf
        assert dtw.squared_distance_within(a, b, 0.0) == math.inf
        assert dtw.squared_distance_within(a, a, 0.0) == 0.0


def _lexmin(query, protos, candidates, best, best_k):
    """The least (distance, index) of the seed and the candidates, by one reference DTW each."""
    result = (math.sqrt(best), best_k)
    for k in candidates:
        result = min(result, (reference(query, protos[k]), int(k)))
    return result


@SETTINGS
@given(case=adversarial_set(), data=st.data())
def test_nearer_squared_is_the_least_of_the_seed_and_the_candidates(case, data):
    query, protos = case
    candidates = data.draw(st.lists(st.sampled_from(range(len(protos))), unique=True))
    # Seeds: a prototype's own distance (the discrimination verdict's case), at or past the
    # candidates, and none at all.
    seed_k = data.draw(st.integers(0, len(protos)))
    seed = reference_sq(query, protos[seed_k]) if seed_k < len(protos) else data.draw(coords) ** 2
    for best, best_k in ((seed, seed_k), (math.inf, len(protos))):
        expected = _lexmin(query, protos, candidates, best, best_k)
        buffer = np.array([*candidates, 0], dtype=np.int64)
        k, squared = dtw.nearer_squared(query, protos, buffer, len(candidates), best, best_k, False)
        assert (math.sqrt(squared), k) == pytest.approx(expected, rel=RTOL, abs=0.0)
        assert k == expected[1]
        # first: some candidate that beats the seed, with a bound on its distance; the seed's
        # index exactly when none does.
        buffer = np.array([*candidates, 0], dtype=np.int64)
        k, bound = dtw.nearer_squared(query, protos, buffer, len(candidates), best, best_k, True)
        assert sorted(buffer[: len(candidates)]) == sorted(candidates)  # asked again: the same
        if expected[1] == best_k:
            assert k == best_k
        else:
            assert k in candidates
            assert (reference(query, protos[k]), k) < (math.sqrt(best), best_k)
            assert reference_sq(query, protos[k]) <= bound * (1 + 1e-12)


def test_the_kernels_with_held_buffers_answer_as_without_and_never_overrun_them():
    # The same buffers call after call (their padding stays +inf), and buffers of other lengths
    # replaced, never written.
    rng = np.random.default_rng(11)
    held, other = dtw.buffers(20, 20), dtw.buffers(5, 7)
    before = [b.copy() for b in other]
    for t, u in [(20, 20), (20, 20), (13, 20), (20, 9), (20, 20)]:
        q, protos = rng.random((t, 3)), rng.random((12, u, 3))
        protos[4] = q[np.linspace(0, t - 1, u).astype(int)]  # one near: the bounds' later stages
        for buffers in (held, other):
            assert dtw.squared_distance_in(q, protos[0], buffers) == dtw.squared_distance(
                q, protos[0]
            )
            bound = dtw.distance(q, protos[4]) * 1.5
            given, own = np.zeros(12, dtype=bool), np.zeros(12, dtype=bool)
            dtw.within_bound_in(q, protos, bound, given, buffers)
            dtw.within_bound(q, protos, bound, own)
            assert given.tolist() == own.tolist()
            seed = dtw.squared_distance(q, protos[7])
            for first in (False, True):
                answer = dtw.nearer_squared_in(
                    q, protos, np.arange(12), 12, seed, 7, first, buffers
                )
                assert answer == dtw.nearer_squared(q, protos, np.arange(12), 12, seed, 7, first)
    assert all(np.array_equal(b, a) for b, a in zip(other, before, strict=True))
    padded = held[1]
    assert np.isinf(padded[:, :20]).all()
    assert np.isinf(padded[:, 40:]).all()


def test_nearer_squared_first_answers_from_the_diagonal_path():
    # Equal lengths, a candidate whose diagonal path already beats the seed: found, its bound
    # at least its DTW; far candidates are never nearer.
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 1.0, 30)[:, None]
    protos = rng.random((8, 1, 3)) * (1 - t) + rng.random((8, 1, 3)) * t
    query = protos[5] + rng.normal(0.0, 0.01, protos[5].shape)
    seed = dtw.squared_distance(query, protos[2])
    k, bound = dtw.nearer_squared(query, protos, np.arange(8), 8, seed, 2, True)
    assert (dtw.distance(query, protos[k]), k) < (math.sqrt(seed), 2)
    assert dtw.squared_distance(query, protos[k]) <= bound
    nearest = dtw.nearest(query, protos)[0]
    assert dtw.nearer_squared(query, protos, np.array([nearest]), 1, 0.0, 8, True)[0] == 8
