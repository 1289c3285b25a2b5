"""Dynamic Time Warping between gripper trajectories: how an agent categorises an observation.

## Description

Section 3 of the paper: "The category of an observation O is defined as the action category in the
agent's memory with an observation closest to the observation O. We use Dynamic Time Warping (DTW)
as distance metric on observations of actions." This module is that metric and that search, and the
only DTW in the project: the game's categorisation (``nearest``), the ground-truth distance between a
demonstration and its imitation (``distance``; the environment calls the same kernel without the
input checks, on its own finite trajectories), and the category distance / category variance between
repertoires (``pairwise``, ``nearest_many``) all call it.

## Definition

For trajectories ``a`` of shape ``(T, 3)`` and ``b`` of shape ``(U, 3)`` (3-D points, any length >= 1,
``T`` and ``U`` may differ):

* local cost ``c(i, j) = |a_i - b_j|^2``, the *squared* Euclidean distance between 3-D points;
* a warping path runs from ``(0, 0)`` to ``(T-1, U-1)`` with steps ``(1, 0)``, ``(0, 1)``, ``(1, 1)``;
  no window (every monotone path is allowed) and no step weights;
* ``D(a, b)^2`` is the smallest sum of ``c`` over the cells of a path, computed by the recurrence
  ``acc(i, j) = c(i, j) + min(acc(i-1, j), acc(i, j-1), acc(i-1, j-1))``;
* the distance is ``D(a, b) = sqrt(acc(T-1, U-1))``, in the units of the input (metres).

This is exactly dtaidistance's ``dtw_ndim.distance`` and tslearn's ``dtw`` without window. ``D`` is
symmetric, ``D(a, a) = 0``, and not a metric (no triangle inequality). Inputs may be float32 or
float64 (any real dtype); all arithmetic is float64.

## API

| function                              | shapes                         | returns                        |
|---------------------------------------|--------------------------------|--------------------------------|
| ``distance(a, b)``                    | (T, 3), (U, 3)                 | ``float``                      |
| ``nearest(query, prototypes)``        | (U, 3), (K, T, 3)              | ``(index, distance)``          |
| ``nearest_many(queries, prototypes)`` | (Q, U, 3), (K, T, 3)           | int64 (Q,), float64 (Q,)       |
| ``pairwise(a_set, b_set)``            | (A, T, 3), (B, U, 3)           | float64 (A, B)                 |

* Ties: the nearest prototype is the one with the smallest distance and, among equal distances, the
  *lowest index*. ``K == 0`` gives ``(-1, inf)``.
* ``nearest`` and ``nearest_many`` take ``bound=`` (a distance, per query for ``nearest_many``): only
  prototypes at a distance ``<= bound`` count, ``(-1, inf)`` when none does; otherwise the result
  is exactly the unbounded one.
* Bad input raises ``ValueError`` naming the argument: wrong number of dimensions, last axis not 3,
  no points, non-real dtype, NaN or infinite values, ragged sets (a set of trajectories must be one
  regular array: all prototypes of a repertoire have the same length).

## How ``nearest`` is fast, and why it is exact

``nearest`` is the hot path of every experiment (two searches per game, repertoires of hundreds of
categories). It is stateless (nothing is cached between calls) and prunes with lower bounds
``LB <= D^2`` that hold *in floating point*, not only in exact arithmetic, so pruning never changes a
result. Write ``q`` for the query (n points), ``p`` for a prototype (m points), ``c(i, j)`` for the
cost of query point i against prototype point j.

1. LB_Kim, for all K prototypes: every path contains ``(0, 0)`` and ``(n-1, m-1)``, so
   ``D^2 >= c(0, 0) + c(n-1, m-1)`` (only ``c(0, 0)`` when n = m = 1). The prototype with the
   smallest LB_Kim (lowest index among equal ones) gets a full DTW: the first best-so-far ``best``.
   With a finite ``bound`` (the caller knows a distance the result cannot exceed, e.g. from an
   earlier search) ``best`` starts instead at the largest squared distance whose square root is
   ``<= bound``, held by no prototype yet, and every candidate, that one included, goes to step 2.
2. The others whose LB_Kim can still beat or tie ``best`` are visited in increasing LB_Kim order
   (a binary heap); the visit stops at the first bound that cannot tie ``best``.
3. Corner layers: layer ``l`` is the set of cells with ``max(i, j) = l``. A step raises ``max(i, j)``
   by at most 1, so every path has a cell on every layer, and likewise on the layers
   ``max(n-1-i, m-1-j) = l`` counted from the end. The first and last ``r = min(3, n // 2, m // 2)``
   layers are disjoint, so the sum of their minimum costs bounds ``D^2`` (tried with 2, then 3
   layers at each end).
4. LB_Box, an LB_Keogh envelope for an unconstrained window. With no window, the envelope of the
   query over all the cells a prototype point can be matched with is the query's whole bounding box
   ``[lo, hi]``. Every path visits every column ``j`` at least once, and for any query point ``q_i`` in
   the box ``|q_i - p_j|^2 >= e_j``, the squared distance of ``p_j`` to the box. The path's cells in
   columns ``r .. m-1-r`` are distinct from its corner-layer cells (those have ``j < r`` or
   ``j > m-1-r``), hence ``D^2 >= front layers + e_r + ... + e_{m-1-r} + back layers``. The same
   holds with the roles swapped (rows ``i`` of the query against the prototype's box); the first
   direction needs only the query's box (computed once per search), the second the prototype's
   (one extra O(m) pass), so it comes second. Both are tried: on arm trajectories each prunes
   candidates the other lets through.
5. DTW with early abandoning: cells are computed anti-diagonal by anti-diagonal (``i + j = k``; no
   dependency inside a diagonal, so the compiler vectorises it). A step increases ``i + j`` by 1 or 2,
   so every path has a cell on diagonal ``k`` or ``k + 1``; when no cell of two consecutive
   diagonals can beat or tie ``best``, the prototype cannot win and is abandoned.

Ties are on the distance ``D``, not on ``D^2``: ``sqrt`` maps two or three consecutive floats to one, so
two prototypes with distinct ``D^2`` can be at the same distance, and the lower index wins. A bound
prunes prototype ``k`` only when it is above a ceiling a few ulps above ``best`` that no tie of ``best``
exceeds, or, if ``k`` is above the best so far's index (that tie is lost anyway), when it is
``>= best`` (a higher index must be nearer, and ``sqrt`` is monotone). A prototype whose DTW is not
pruned wins on its distance (the ``sqrt``), then on its index. Equal distances are always resolved by
index, whatever the order of the visit.

Why the bounds hold in floating point: IEEE addition, subtraction and multiplication are correctly
rounded, hence monotone (``x <= x'`` implies ``fl(x + y) <= fl(x' + y)``), and adding a non-negative
term never decreases a sum. The computed ``acc(n-1, m-1)`` is the left-to-right sum along one path
(the one the computed minima pick), so inserting that path's other cells into a bound's sum, or
replacing a term by a larger one, can only increase it. Each bound is therefore summed in path order
(front layers, then the middle columns or rows in order, then the back layers from the inside out)
from exactly the same cell costs (same expression, same operand order), and every ``e_j`` is built
from ``fl(lo - v)`` or ``fl(v - hi)``, never larger than ``|fl(v - x)|`` for ``x`` in the box. The
kernels are compiled without fast-math, so nothing is reassociated or fused into FMAs.

The same argument gives an *upper* bound: the computed ``acc(i, j)`` is ``fl(c(i, j) + min(...))``,
and each of the minimum's operands is, by induction, at most the left-to-right sum along any path to
it, so the computed ``D^2`` never exceeds the left-to-right sum of the same cell costs along any one
path. For trajectories of equal length the diagonal path ``(i, i)`` is one, and its cost, O(T) to
sum, decides some questions without a DTW: whether a distance is within a bound, and whether some
candidate is nearer than a known best (a question, not a search: see ``nearer_squared`` below).

The only O(K T) pass left in a search is the NaN/inf check of the prototypes; ``check_finite=False``
skips it (see :func:`nearest`).

Every search runs one kernel, ``nearest_squared`` (numba; the index and the *squared* distance,
nothing checked; ``nearer_squared`` is the same search over some candidates from a known best, and
can stop at the first candidate that beats it), and every distance one kernel, ``squared_distance``
(numba; the squared distance, nothing checked; ``squared_distance_within`` abandons it past a bound,
and ``within_bound`` decides it from one trajectory to many in one call). They are public
for numba code that composes many small searches or distances over data it knows to be finite
into one compiled call (the discrimination verdict of :mod:`imitation_env.motions`); everything
else calls the checked functions above. ``all_finite`` is the check those kernels skip, for such
code to run on its own inputs. A caller that runs many keeps the DTW's buffers
(``buffers(n, m)``) and passes them to ``squared_distance_in``, ``nearer_squared_in`` and
``within_bound_in``, the same kernels with no array made per call (the vector env's loop).

The set operations run in parallel over both cores (numba ``prange``): ``nearest_many`` over the
queries, ``pairwise`` over the rows (over the pairs of the upper triangle when both arguments are the
same object, since ``D`` is exactly symmetric). Kernels are compiled on first use and cached on disk
(numba ``cache=True``), so only the first process after an install pays the compile time; see
``docs/PERFORMANCE.md`` for the measured costs. Next to PyTorch: numba's OpenMP thread pool shares
``libgomp`` with it, and the pool's launch (a process's first parallel call, or first
``numba.get_num_threads()``) can set PyTorch's thread count to numba's; launch it first (call
``numba.get_num_threads()``), then ``torch.set_num_threads(n)``. The project's runs and measures do
this for you (``baselines.reproduction.metrics.single_threaded``).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import ArrayLike

from imitation_env import checks

__all__ = ["distance", "distance_kernel", "nearest", "nearest_many", "pairwise"]

_NOT_FINITE = -2  # index returned by the kernels when an input holds NaN or inf


# ----------------------------------------------------------------------------------------------------
# Kernels. Every cell cost is written as ((dx*dx + dy*dy) + dz*dz) with d = (query - prototype), the
# same expression everywhere, so that a bound's terms are bit-for-bit the costs DTW adds.


@numba.njit(cache=True, fastmath={"reassoc"})
def all_finite(x):
    """The finiteness kernel: True when no value of the float array ``x`` (any shape) is NaN or
    infinite. The check the checked functions run and the unchecked kernels skip, for numba code
    that checks its own inputs (the discrimination verdict of :mod:`imitation_env.motions`)."""
    # x * 0 is 0 for a finite x and NaN for NaN or inf; a sum of zeros and NaNs is NaN iff any NaN is
    # present, whatever the order, so reassociation (which vectorises the loop) cannot change it.
    # In the array's own precision: float32 prototypes are checked 16 lanes at a time, not 8, at
    # the speed of one read of the array (benchmarks/bench_dtw.py measures it).
    flat = x.reshape(-1)
    zero = flat.dtype.type(0)
    s = zero
    for i in range(flat.size):
        s += flat[i] * zero
    return s == zero


@numba.njit(cache=True, inline="always")
def _soa(a, out):
    # (n, 3) points -> out[0:3, 0:n], one contiguous row per axis (what the diagonal loop reads).
    for i in range(a.shape[0]):
        out[0, i] = np.float64(a[i, 0])
        out[1, i] = np.float64(a[i, 1])
        out[2, i] = np.float64(a[i, 2])


@numba.njit(cache=True, inline="always")
def _reversed_padded(bs, k, n, out):
    # Trajectory k of bs (K, m, 3), laid out for queries of n points. Cell (i, j) of diagonal
    # k = i + j reads prototype point j at out[:, n + m - 1 - k + i], which is contiguous and
    # increasing in i. Columns outside [n, n + m - 1] stay +inf: cells off the grid then cost inf
    # and never win a minimum. out has shape (3, 2 n + m - 1) and is filled with inf once. By
    # index, not by a view bs[k]: numba counts a view's references (two atomic operations each),
    # which in the many small DTWs of a search cost more than the copy.
    m = bs.shape[1]
    base = n + m - 1
    for j in range(m):
        out[0, base - j] = np.float64(bs[k, j, 0])
        out[1, base - j] = np.float64(bs[k, j, 1])
        out[2, base - j] = np.float64(bs[k, j, 2])


@numba.njit(cache=True, inline="always")
def _new_padded(n, m):
    return np.full((3, 2 * n + m - 1), np.inf)


_U = numba.uint64


@numba.njit(cache=True)
def _dtw_diag(qs, n_, rb, m_, limit, allow_equal, diagonals):
    """Accumulated squared cost acc(n-1, m-1), or inf once it provably cannot beat ``limit``.

    ``qs`` (3, >=n) is the query by axis, ``rb`` the reversed padded prototype, ``diagonals``
    (3, >= n + 1) scratch: three diagonals (index p holds row p - 1; index 0 is row -1 and stays
    inf). ``allow_equal``: a result equal to ``limit`` still counts (the candidate would win the
    tie).
    """
    # Unsigned indices: numba emits negative-index wrap-around code for signed ones, which keeps
    # LLVM from vectorising the diagonal loop. Every index below is provably >= 0, and
    # no literal enters the index arithmetic (int64 with uint64 would give float64 in numba).
    # The three diagonals rotate as row numbers, not as array views: numba counts the references
    # of every array variable it reassigns, two atomic operations per view and diagonal.
    n = _U(n_)
    m = _U(m_)
    one = _U(1)
    zero = _U(0)
    # "cell can still win" is v < thr, with thr the next float above limit when a tie would win.
    thr = np.nextafter(limit, np.inf) if allow_equal else limit
    for r in range(3):  # loops, not a slice: a slice is a view, its references counted
        for i in range(n_ + 1):
            diagonals[r, i] = np.inf
    base = n + m - one
    dx = qs[0, zero] - rb[0, base]
    dy = qs[1, zero] - rb[1, base]
    dz = qs[2, zero] - rb[2, base]
    c = dx * dx + dy * dy + dz * dz
    # acc(0, 0) = c(0, 0) + 0: stored as diagonal 0 in row 1 (the "previous" diagonal of k = 1).
    diagonals[1, one] = c
    prev_alive = 1 if c < thr else 0
    cur = 0
    p1 = 1
    p2 = 2
    for k in range(one, n + m - one):
        lo = k + one - m if k + one >= m else zero
        hi = k if k < n - one else n - one
        off = base - k
        alive = 0
        for i in range(lo, hi + one):
            dx = qs[0, i] - rb[0, off + i]
            dy = qs[1, i] - rb[1, off + i]
            dz = qs[2, i] - rb[2, off + i]
            c = dx * dx + dy * dy + dz * dz
            up = diagonals[p1, i]  # acc(i-1, j)
            left = diagonals[p1, i + one]  # acc(i, j-1)
            diag = diagonals[p2, i]  # acc(i-1, j-1)
            mn = up if up < left else left
            mn = diag if diag < mn else mn
            v = c + mn
            diagonals[cur, i + one] = v
            alive += 1 if v < thr else 0
        if alive == 0 and prev_alive == 0:
            return np.inf
        prev_alive = alive
        p2, p1, cur = p1, cur, p2
    return diagonals[p1, n]


@numba.njit(cache=True)
def buffers(n, m):
    """Kernel: new buffers for the DTWs of ``n``-point queries and ``m``-point trajectories, for
    compiled code that runs many (:func:`squared_distance_in`, :func:`nearer_squared_in`,
    :func:`within_bound_in`): a tuple of float64 arrays, the query by axis (3, n), the padded
    trajectory (3, 2 n + m - 1, +inf outside the trajectory's columns) and the diagonals (3, n + 1).

    Held by the caller from call to call, so that a DTW makes no array (at T = 50 two of the three
    are too large for the allocator's fast path). Nothing but these kernels may write them.
    """
    return np.empty((3, n)), _new_padded(n, m), np.empty((3, n + 1))


@numba.njit(cache=True, inline="always")
def _unfitted():
    # Buffers that fit no query (n >= 1): the kernels below make their own when one is needed.
    return np.empty((3, 0)), np.empty((3, 0)), np.empty((3, 0))


@numba.njit(cache=True, inline="always")
def _fitting(held, n, m):
    # `held` (buffers()) if they are those of n-point queries and m-point trajectories (the
    # shapes fix both), else new ones: a caller's buffers of other lengths are never overrun.
    qs, rb, diagonals = held
    if qs.shape[1] == n and rb.shape[1] == 2 * n + m - 1 and diagonals.shape[1] == n + 1:
        return held
    return buffers(n, m)


@numba.njit(cache=True)
def squared_distance_in(a, b, held):
    """The distance kernel with the caller's buffers: :func:`squared_distance`, the same value,
    with ``held`` from :func:`buffers` (``a``'s and ``b``'s lengths; others are replaced)."""
    n = a.shape[0]
    m = b.shape[0]
    qs, rb, diagonals = _fitting(held, n, m)
    _soa(a, qs)
    _reversed_padded(b[np.newaxis], 0, n, rb)
    return _dtw_diag(qs, n, rb, m, np.inf, True, diagonals)


@numba.njit(cache=True)
def _dtw_sq(a, b):
    """Full (never abandoned) accumulated squared cost between (n, 3) and (m, 3)."""
    return squared_distance_in(a, b, buffers(a.shape[0], b.shape[0]))


# squared_distance and distance_kernel are inlined into compiled callers: thin wrappers whose
# call would count their arrays' references.
@numba.njit(cache=True, inline="always")
def squared_distance(a, b):
    """The distance kernel: ``D(a, b)^2`` of ``a`` (T, 3) and ``b`` (U, 3), unchecked.

    For numba code that composes many small DTWs over data it knows to be finite (module
    docstring); :func:`distance` is its square root, checked. ``a`` and ``b`` are float64 or
    float32 arrays of at least one point; returns a float in the squared units of the input.
    """
    return _dtw_sq(a, b)


@numba.njit(cache=True, inline="always")
def _lb_kim(a, bs, k):
    # LB_Kim of a (n, 3) and trajectory k of bs (K, m, 3): the first and the last cells' costs
    # (one cell if n = m = 1).
    n = a.shape[0]
    m = bs.shape[1]
    lb = _pcost(a, 0, bs, k, 0)
    if not (n == 1 and m == 1):
        lb = lb + _pcost(a, n - 1, bs, k, m - 1)
    return lb


@numba.njit(cache=True, inline="always")
def _dtw_within(qs, n, bs, k, limit, rb, diagonals):
    # D^2 of the query qs (a by axis, _soa, n points) and trajectory k of bs if acc <= limit,
    # else inf: the DTW abandoned past limit. rb: a padded buffer of n and bs's length
    # (_new_padded); diagonals (3, >= n + 1).
    m = bs.shape[1]
    _reversed_padded(bs, k, n, rb)
    d = _dtw_diag(qs, n, rb, m, limit, True, diagonals)
    return d if d <= limit else np.inf


@numba.njit(cache=True)
def squared_distance_within(a, b, bound):
    """``D(a, b)^2`` if ``D(a, b) <= bound`` (a distance >= 0, or inf), else inf; unchecked.

    As :func:`squared_distance`, but the DTW is abandoned as soon as it provably exceeds the bound
    (LB_Kim first, then the early abandoning of the search), so a far pair costs little; a pair
    within the bound gets exactly :func:`squared_distance`'s value.
    """
    limit = np.inf if bound == np.inf else _limit_sq(bound)
    bs = b[np.newaxis]
    if _lb_kim(a, bs, 0) > limit:  # before any buffer is made: a far pair costs two cells
        return np.inf
    n = a.shape[0]
    qs = np.empty((3, n))
    _soa(a, qs)
    return _dtw_within(qs, n, bs, 0, limit, _new_padded(n, b.shape[0]), np.empty((3, n + 1)))


@numba.njit(cache=True)
def within_bound(a, protos, bound, out):
    """Whether ``D(a, protos[k]) <= bound``, for each of ``protos`` (K, U, 3), into ``out`` (K,)
    bool, unchecked (inputs as in :func:`squared_distance_within`).

    Each pair is decided by the cheapest test that can: LB_Kim above the bound (no), the
    diagonal path's cost within it when the lengths are equal (yes, module docstring), else the
    DTW abandoned past the bound. For compiled code that only needs the answer (the
    discrimination verdict's same-motion relation).
    """
    within_bound_in(a, protos, bound, out, _unfitted())


@numba.njit(cache=True)
def within_bound_in(a, protos, bound, out, held):
    """:func:`within_bound` with the caller's buffers ``held`` (:func:`buffers` of ``a``'s and
    the trajectories' lengths; others are replaced): the same answers."""
    limit = np.inf if bound == np.inf else _limit_sq(bound)
    # LB_Kim for every pair first, in a loop that calls nothing and names no buffer: numba
    # counts the references of a loop's arrays at every iteration, branch taken or not (six
    # atomic operations per pair), and most pairs stop at LB_Kim. The others are marked True
    # for _within_marked, which decides them.
    marked = 0
    for k in range(protos.shape[0]):
        out[k] = _lb_kim(a, protos, k) <= limit
        marked += 1 if out[k] else 0
    if marked > 0:
        _within_marked(a, protos, limit, marked, out, held)


@numba.njit(cache=True)
def _within_marked(a, protos, limit, marked, out, held):
    # The `marked` pairs whose out[k] is True: kept True when the diagonal path (equal lengths)
    # or the DTW abandoned past limit is within it. The DTW's buffers are `held`'s, or made only
    # when a pair needs one.
    n = a.shape[0]
    m = protos.shape[1]
    which = np.empty(marked, dtype=np.int64)
    left = 0
    for k in range(protos.shape[0]):
        if out[k] and not (n == m and _diagonal_cost(a, protos, k) <= limit):
            which[left] = k
            left += 1
    if left == 0:
        return
    qs, rb, diagonals = _fitting(held, n, m)
    _soa(a, qs)
    for j in range(left):
        out[which[j]] = _dtw_within(qs, n, protos, which[j], limit, rb, diagonals) <= limit


@numba.njit(cache=True, inline="always")
def distance_kernel(a, b):
    """Kernel: :func:`distance`, the square root of :func:`squared_distance`, unchecked.

    For numba code over trajectories it knows to be finite.
    """
    return math.sqrt(squared_distance(a, b))


@numba.njit(cache=True)
def _distance_checked(a, b):
    # One dispatch for the whole of distance(): NaN signals a non-finite input.
    if not (all_finite(a) and all_finite(b)):
        return np.nan
    return distance_kernel(a, b)


@numba.njit(cache=True, inline="always")
def _pcost(q, i, protos, k, j):
    # c(i, j) between query point i and point j of prototype k; same expression as in _dtw_diag.
    dx = np.float64(q[i, 0]) - np.float64(protos[k, j, 0])
    dy = np.float64(q[i, 1]) - np.float64(protos[k, j, 1])
    dz = np.float64(q[i, 2]) - np.float64(protos[k, j, 2])
    return dx * dx + dy * dy + dz * dz


@numba.njit(cache=True, inline="always")
def _excess(v, lo, hi):
    # Distance of v to [lo, hi] along one axis, computed as fl(lo - v) or fl(v - hi) (at most one is
    # positive since lo <= hi), never above |v - x| for x in [lo, hi] (see the module docstring).
    # Written with selects, not branches: which side a point falls on is unpredictable.
    e = lo - v
    f = v - hi
    e = f if f > e else e
    return e if e > 0.0 else 0.0


@numba.njit(cache=True, inline="always")
def _box_sum(pts, k, start, stop, lo, hi, acc):
    # acc + sum over points start..stop-1 of trajectory k of pts (N, T, 3) of their squared
    # distance to the box [lo, hi], added one at a time in point order (the path order).
    for j in range(start, stop):
        ex = _excess(np.float64(pts[k, j, 0]), lo[0], hi[0])
        ey = _excess(np.float64(pts[k, j, 1]), lo[1], hi[1])
        ez = _excess(np.float64(pts[k, j, 2]), lo[2], hi[2])
        acc = acc + (ex * ex + ey * ey + ez * ez)
    return acc


@numba.njit(cache=True, inline="always")
def _bounding_box(pts, k, lo, hi):
    # Per-axis min and max of trajectory k of pts (N, T, 3).
    for d in range(3):
        lo[d] = np.float64(pts[k, 0, d])
        hi[d] = lo[d]
    for i in range(1, pts.shape[1]):
        for d in range(3):
            v = np.float64(pts[k, i, d])
            a = lo[d]
            b = hi[d]
            lo[d] = v if v < a else a
            hi[d] = v if v > b else b


@numba.njit(cache=True, inline="always")
def _front_layer(q, protos, k, layer):
    # Minimum cost on layer l = {(i, j): max(i, j) = l} of the cost matrix of q and prototype k.
    # max(i, j) grows by at most 1 per step of a path, so every path has a cell on every layer.
    best = _pcost(q, layer, protos, k, 0)
    for j in range(1, layer + 1):
        c = _pcost(q, layer, protos, k, j)
        best = c if c < best else best
    for i in range(layer):
        c = _pcost(q, i, protos, k, layer)
        best = c if c < best else best
    return best


@numba.njit(cache=True, inline="always")
def _back_layer(q, protos, k, layer):
    # The same from the end: layer l = {(i, j): max(n-1-i, m-1-j) = l}.
    n = q.shape[0]
    m = protos.shape[1]
    a = n - 1 - layer
    b = m - 1 - layer
    best = _pcost(q, a, protos, k, m - 1)
    for j in range(b, m - 1):
        c = _pcost(q, a, protos, k, j)
        best = c if c < best else best
    for i in range(a + 1, n):
        c = _pcost(q, i, protos, k, b)
        best = c if c < best else best
    return best


@numba.njit(cache=True, inline="always")
def _tie_ceiling(best):
    # A squared distance above which no prototype ties best: ties are on the distance, not on its
    # square, and sqrt maps a few consecutive floats to one. If fl(sqrt(x)) = fl(sqrt(best)) = r
    # then x - best < 2 r ulp(r) + ulp(r)^2 / 4 <= best 2^-51 (1 + 2^-50) for a normal best; the
    # absolute term covers subnormal squares. Loose by a few ulps, so pruning keeps a few more.
    return best * (1.0 + 2.0**-50) + 1e-320


@numba.njit(cache=True, inline="always")
def _sift_down(heap, keys, pos, size):
    # Binary min-heap of indices ordered by keys[index] (np.argsort would compile for seconds).
    item = heap[pos]
    key = keys[item]
    while True:
        child = 2 * pos + 1
        if child >= size:
            break
        if child + 1 < size and keys[heap[child + 1]] < keys[heap[child]]:
            child += 1
        if keys[heap[child]] < key:
            heap[pos] = heap[child]
            pos = child
        else:
            break
    heap[pos] = item


@numba.njit(cache=True, inline="always")
def _limit_sq(bound):
    # The largest squared distance whose square root (correctly rounded, as math.sqrt) is <= bound,
    # for a finite bound >= 0: fl(bound * bound) is within an ulp of it, and sqrt is monotone, so a
    # few steps find the exact edge. acc <= limit is then the same test as sqrt(acc) <= bound.
    limit = bound * bound
    while limit > 0.0 and math.sqrt(limit) > bound:
        limit = np.nextafter(limit, -np.inf)
    while math.sqrt(np.nextafter(limit, np.inf)) <= bound:
        limit = np.nextafter(limit, np.inf)
    return limit


@numba.njit(cache=True, inline="always")
def _diagonal_cost(q, protos, k):
    # The cost of the diagonal path (i, i) of q and prototype k, of the same length: summed in
    # path order from the DTW's own cell costs, so never below the computed D^2 (module
    # docstring, "upper bound").
    total = _pcost(q, 0, protos, k, 0)
    for i in range(1, q.shape[0]):
        total = total + _pcost(q, i, protos, k, i)
    return total


@numba.njit(cache=True, inline="always")
def _beats(squared, k, root, best_k):
    # Whether prototype k at squared distance `squared` beats the best (its distance `root`,
    # index best_k): a smaller distance, or the same and a lower index. On the distance, not
    # its square (see _tie_ceiling).
    d_root = math.sqrt(squared)
    return d_root < root or (d_root == root and k < best_k)


@numba.njit(cache=True)
def _nearer(q, qs, protos, lb_kim, heap, size, best, best_k, first, probed, rb, diagonals, small):
    # Stages 2-5 of the search (module docstring) over the candidates heap[:size] (indices into
    # protos, heap[c]'s LB_Kim at lb_kim[heap[c]]), from the best so far (best, best_k): returns
    # the least of it and the candidates, (index, squared distance), by distance then index.
    # heap is permuted. first: return the first candidate found to beat the best, with an upper
    # bound of its squared distance (when its diagonal path already beats the best, its DTW is
    # not run); probed: a candidate whose diagonal path is known not to beat this best (-1 for
    # none), not measured again. small (6, 4): rows 0 and 1 the query's bounding box, the others
    # scratch.
    n = q.shape[0]
    m = protos.shape[1]
    # Corner layers (front and back, disjoint when 2 r <= min(n, m)) used by stages 3 and 4.
    r = min(3, n // 2, m // 2)
    q3 = q.reshape((1, n, 3))
    q_lo = small[0]
    q_hi = small[1]
    p_lo = small[2]
    p_hi = small[3]
    front = small[4]
    back = small[5]
    # The cuts: a prototype of index below best_k may tie best (up to hi); one above must beat it.
    root = math.sqrt(best)
    hi = _tie_ceiling(best)
    below = np.nextafter(best, -np.inf)

    # The candidates that might beat or tie the best, visited in increasing LB_Kim (a heap: the
    # visit usually stops long before the last candidate). The order of equal bounds does not
    # matter: the loop stops only at a bound above every tie of the best, and ties are decided
    # by the cuts.
    # Swaps, not overwrites: heap stays a permutation of the candidates, for a caller that asks
    # again.
    kept = 0
    for c in range(size):
        k = heap[c]
        if lb_kim[k] <= (hi if k < best_k else below):
            heap[c] = heap[kept]
            heap[kept] = k
            kept += 1
    size = kept
    for pos in range(size // 2 - 1, -1, -1):
        _sift_down(heap, lb_kim, pos, size)

    while size > 0:
        k = heap[0]
        size -= 1
        heap[0] = heap[size]
        heap[size] = k
        _sift_down(heap, lb_kim, 0, size)
        if lb_kim[k] > hi:
            break
        # Every bound prunes k when above cut; the exact decision, on distances, follows the DTW.
        cut = hi if k < best_k else below
        if lb_kim[k] > cut:
            continue
        # An upper bound that beats the best is an answer, without a DTW. With first the best
        # does not change before the answer, so a probed candidate's path still does not beat it.
        if first and n == m and k != probed:
            ub = _diagonal_cost(q, protos, k)
            if _beats(ub, k, root, best_k):
                return k, ub
        # Stage 3: corner layers, one pair at a time. Each bound sums cell costs in path order:
        # front layers 0..l, then back layers l..0.
        if r >= 1:
            front[0] = _pcost(q, 0, protos, k, 0)
            back[0] = _pcost(q, n - 1, protos, k, m - 1)
            head = front[0]
            pruned = False
            for layer in range(1, r):
                front[layer] = _front_layer(q, protos, k, layer)
                back[layer] = _back_layer(q, protos, k, layer)
                head = head + front[layer]
                lb = head
                for b in range(layer, -1, -1):
                    lb = lb + back[b]
                if lb > cut:
                    pruned = True
                    break
            if pruned:
                continue
        else:
            head = 0.0
        # Stage 4: LB_Box both ways on the middle columns / rows, corner layers at the ends.
        lb = _box_sum(protos, k, r, m - r, q_lo, q_hi, head)
        for b in range(r - 1, -1, -1):
            lb = lb + back[b]
        if lb > cut:
            continue
        _bounding_box(protos, k, p_lo, p_hi)
        lb = _box_sum(q3, 0, r, n - r, p_lo, p_hi, head)
        for b in range(r - 1, -1, -1):
            lb = lb + back[b]
        if lb > cut:
            continue
        # Stage 5: DTW, abandoned as soon as it cannot win.
        _reversed_padded(protos, k, n, rb)
        d = _dtw_diag(qs, n, rb, m, cut, True, diagonals)
        if d <= cut and _beats(d, k, root, best_k):
            if first:
                return k, d
            best = d
            best_k = k
            root = math.sqrt(d)
            hi = _tie_ceiling(best)
            below = np.nextafter(best, -np.inf)
    return best_k, best


@numba.njit(cache=True, inline="always")
def _query_into(q, qs):
    # The search's query: q by axis into qs (_soa), and small (_nearer), its rows 0 and 1 q's
    # bounding box.
    _soa(q, qs)
    small = np.empty((6, 4))
    _bounding_box(q.reshape((1, q.shape[0], 3)), 0, small[0], small[1])
    return small


@numba.njit(cache=True, inline="always")
def _query_buffers(q, m):
    # The search's buffers for query q against prototypes of m points (buffers, _query_into).
    qs, rb, diagonals = buffers(q.shape[0], m)
    return qs, rb, diagonals, _query_into(q, qs)


@numba.njit(cache=True)
def nearest_squared(q, protos, bound):
    """The search kernel: ``(index, squared distance)`` of ``q``'s nearest prototype, unchecked.

    For numba code that composes searches (module docstring); every checked search calls it.
    ``q`` (U, 3) float64, ``protos`` (K, T, 3) float32 or float64, K >= 1, all finite (nothing
    here checks it: NaN or inf give an unspecified result); the squared distance is in the
    squared units of the input. ``bound`` (a distance, >= 0 or inf): only prototypes at a distance
    <= bound count; (-1, inf) when none does. An infinite bound seeds the search with the DTW of
    the smallest LB_Kim; a finite one seeds it with the bound itself (no prototype yet), which
    prunes from the start.
    """
    n = q.shape[0]
    num = protos.shape[0]
    m = protos.shape[1]
    qs, rb, diagonals, small = _query_buffers(q, m)

    # Stage 1: LB_Kim for everyone; its minimum (lowest index) seeds the best so far.
    heap = np.arange(num)
    lb_kim = np.empty(num)
    first = _lb_kims(q, protos, heap, num, lb_kim)
    if bound == np.inf:
        _reversed_padded(protos, first, n, rb)
        best = _dtw_diag(qs, n, rb, m, np.inf, True, diagonals)
        best_k = first
    else:
        # No prototype yet: index num loses every tie, so a prototype exactly at the limit counts.
        best = _limit_sq(bound)
        best_k = num
    size = 0
    for k in range(num):
        if k != best_k:
            heap[size] = k
            size += 1
    best_k, best = _nearer(
        q, qs, protos, lb_kim, heap, size, best, best_k, False, -1, rb, diagonals, small
    )
    if best_k == num:
        return -1, np.inf
    return best_k, best


@numba.njit(cache=True)
def nearer_squared(q, protos, candidates, count, best, best_k, first):
    """The search kernel from a known best: ``(index, squared distance)``, unchecked.

    The least, by distance and then by index, of ``(best, best_k)`` (a squared distance >= 0 or
    inf, and an index; it need not be a prototype's) and ``(D(q, protos[k])^2, k)`` for ``k`` in
    ``candidates[:count]`` (int64 indices into ``protos``; permuted in place: they become the
    search's heap, and the same candidates can be asked again). ``first``: return the first
    candidate found to beat ``(best, best_k)``, with an upper bound of its squared distance, and
    not necessarily the least: the answer to "is any candidate nearer?" (the index is
    ``best_k`` when none is). Inputs as in
    :func:`nearest_squared`. For numba code that already knows one distance (the discrimination
    verdict of :mod:`imitation_env.motions` knows the demonstration's).
    """
    return nearer_squared_in(q, protos, candidates, count, best, best_k, first, _unfitted())


@numba.njit(cache=True)
def nearer_squared_in(q, protos, candidates, count, best, best_k, first, held):
    """:func:`nearer_squared` with the caller's buffers ``held`` (:func:`buffers` of ``q``'s and
    the prototypes' lengths; others are replaced): the same answer."""
    lb_kim = np.empty(protos.shape[0])
    c = _lb_kims(q, protos, candidates, count, lb_kim)
    probed = -1
    if first and count > 0 and q.shape[0] == protos.shape[1]:
        # The candidate of the smallest LB_Kim is usually the nearest, and its diagonal path
        # often beats the best already: then it is the answer, before the search's buffers.
        probed = candidates[c]
        ub = _diagonal_cost(q, protos, probed)
        if _beats(ub, probed, math.sqrt(best), best_k):
            return probed, ub
    qs, rb, diagonals = _fitting(held, q.shape[0], protos.shape[1])
    small = _query_into(q, qs)
    return _nearer(
        q, qs, protos, lb_kim, candidates, count, best, best_k, first, probed, rb, diagonals,
        small,
    )  # fmt: skip


@numba.njit(cache=True)
def _lb_kims(q, protos, candidates, count, out):
    # LB_Kim of q and each of protos[candidates[:count]], into out[candidates[c]]; returns the
    # c of the smallest (0 when count is 0). A kernel of its own: in a function that also calls
    # kernels with these arrays, numba counts their references at every pass of the loop (six
    # atomic operations per candidate).
    least = 0
    for c in range(count):
        out[candidates[c]] = _lb_kim(q, protos, candidates[c])
        if out[candidates[c]] < out[candidates[least]]:
            least = c
    return least


@numba.njit(cache=True)
def _nearest_checked(q, protos, check_protos, bound):
    if not (all_finite(q) and (not check_protos or all_finite(protos))):
        return _NOT_FINITE, np.nan
    k, d = nearest_squared(q, protos, bound)
    return k, math.sqrt(d)


@numba.njit(cache=True, parallel=True)
def _nearest_many(qs, protos, check_protos, bounds, out_idx, out_dist):
    if not (all_finite(qs) and (not check_protos or all_finite(protos))):
        return False
    for i in numba.prange(qs.shape[0]):
        k, d = nearest_squared(qs[i], protos, bounds[i])
        out_idx[i] = k
        out_dist[i] = math.sqrt(d)
    return True


@numba.njit(cache=True)
def _row_distances(a, b_padded, m, out_row, start):
    # DTW of one trajectory a against every prepared prototype b_padded[start:], into out_row[start:].
    n = a.shape[0]
    qs = np.empty((3, n))
    _soa(a, qs)
    diagonals = np.empty((3, n + 1))
    for j in range(start, b_padded.shape[0]):
        out_row[j] = math.sqrt(_dtw_diag(qs, n, b_padded[j], m, np.inf, True, diagonals))


@numba.njit(cache=True)
def _prepare_set(b_set, n):
    # Every trajectory of b_set reversed and padded for queries of length n.
    num = b_set.shape[0]
    m = b_set.shape[1]
    out = np.full((num, 3, 2 * n + m - 1), np.inf)
    for j in range(num):
        _reversed_padded(b_set, j, n, out[j])
    return out


@numba.njit(cache=True, parallel=True)
def _pairwise(a_set, b_set, out):
    b_padded = _prepare_set(b_set, a_set.shape[1])
    m = b_set.shape[1]
    for i in numba.prange(a_set.shape[0]):
        _row_distances(a_set[i], b_padded, m, out[i], 0)


@numba.njit(cache=True, parallel=True)
def _pairwise_symmetric(a_set, out):
    num = a_set.shape[0]
    n = a_set.shape[1]
    b_padded = _prepare_set(a_set, n)
    # Rows i and num - 1 - i together hold num + 1 pairs of the upper triangle: balanced chunks.
    half = (num + 1) // 2
    for r in numba.prange(half):
        _row_distances(a_set[r], b_padded, n, out[r], r + 1)
        other = num - 1 - r
        if other != r:
            _row_distances(a_set[other], b_padded, n, out[other], other + 1)
    for i in range(num):
        out[i, i] = 0.0
        for j in range(i + 1, num):
            out[j, i] = out[i, j]


# ----------------------------------------------------------------------------------------------------
# Validation: cheap on the fast path (float32/float64 C-contiguous arrays of the right shape); the
# finiteness check runs inside the kernels and only a failure comes back here for the message.


def _describe_shape(ndim: int) -> str:
    return "(T, 3)" if ndim == 2 else "(N, T, 3)"


_FLOAT64 = np.dtype(np.float64)
_FLOAT32 = np.dtype(np.float32)


def _as_array(x: ArrayLike, name: str, ndim: int, keep_float32: bool) -> np.ndarray:
    if type(x) is np.ndarray and x.ndim == ndim:
        # What the checks below return, without them: the array itself, or its float64 copy.
        # (Identity with numpy's dtype singletons is the cheap test; an equal dtype object that is
        # not the singleton takes the copy.)
        shape = x.shape
        dtype = x.dtype
        if shape[-1] == 3 and shape[-2] >= 1:
            if (dtype is _FLOAT64 or (keep_float32 and dtype is _FLOAT32)) and x.flags.c_contiguous:
                return x
            if dtype in (_FLOAT64, _FLOAT32):  # e.g. a float32 query: its float64 copy
                return np.ascontiguousarray(x, dtype=np.float64)
    try:
        arr = np.asarray(x)
    except ValueError as exc:  # ragged nested sequences
        raise ValueError(
            f"{name}: not a regular array of shape {_describe_shape(ndim)} "
            f"(trajectories of a set must all have the same length): {exc}"
        ) from None
    if arr.dtype == object:
        raise ValueError(
            f"{name}: not a regular array of shape {_describe_shape(ndim)} "
            "(trajectories of a set must all have the same length)"
        )
    if arr.ndim != ndim:
        raise ValueError(
            f"{name}: expected {ndim} dimensions {_describe_shape(ndim)}, got shape {arr.shape}"
        )
    if arr.shape[-1] != 3:
        raise ValueError(f"{name}: last axis must have length 3 (x, y, z), got shape {arr.shape}")
    if arr.shape[-2] < 1:
        raise ValueError(f"{name}: trajectories need at least one point, got shape {arr.shape}")
    if arr.dtype.kind not in "biuf":
        raise ValueError(f"{name}: expected real numbers, got dtype {arr.dtype}")
    if keep_float32 and arr.dtype == np.float32:
        return np.ascontiguousarray(arr)
    return np.ascontiguousarray(arr, dtype=np.float64)


def _raise_not_finite(**arrays: np.ndarray) -> None:
    for name, arr in arrays.items():
        if not np.isfinite(arr).all():
            raise ValueError(f"{name}: contains NaN or infinite values")
    raise AssertionError("a kernel reported a non-finite input that is finite")  # pragma: no cover


def distance(a: ArrayLike, b: ArrayLike) -> float:
    """DTW distance ``D(a, b)`` between trajectories ``a`` (T, 3) and ``b`` (U, 3).

    Returns a float in the units of the input (metres for trajectories); 0 for identical inputs.
    """
    a_arr = _as_array(a, "a", 2, keep_float32=False)
    b_arr = _as_array(b, "b", 2, keep_float32=False)
    d = _distance_checked(a_arr, b_arr)
    if d != d:
        _raise_not_finite(a=a_arr, b=b_arr)
    return float(d)


def _as_bounds(bound: ArrayLike, count: int) -> np.ndarray:
    # bound: one distance for every query, or one per query; each >= 0 (inf: no bound).
    if checks.is_number(bound):  # one for every query
        return np.full(count, checks.number("bound", bound, 0.0, finite=False))
    if not (isinstance(bound, list | tuple | np.ndarray) and np.asarray(bound).dtype.kind in "iuf"):
        raise TypeError(f"bound must be a number or an array of numbers, got {bound!r}")
    arr = np.asarray(bound, dtype=np.float64)
    if arr.shape != (count,):
        raise ValueError(f"bound: expected a number or shape ({count},), got shape {arr.shape}")
    if not (arr >= 0.0).all():  # also refuses NaN
        raise ValueError("bound: every bound must be a distance >= 0 (inf for none), not NaN")
    return arr


def nearest(
    query: ArrayLike,
    prototypes: ArrayLike,
    *,
    check_finite: bool = True,
    bound: float = math.inf,
) -> tuple[int, float]:
    """The prototype nearest to ``query`` under DTW: ``(index, distance)``.

    ``query`` is (U, 3), ``prototypes`` (K, T, 3) (a repertoire's observations, same frame as the
    query). Returns the index into ``prototypes`` (lowest index among equal distances) and its
    distance in the units of the input; ``(-1, inf)`` when ``K == 0``.

    ``check_finite=False`` skips the NaN/inf check of ``prototypes`` (as in scipy), a pass over all
    K T points that costs about as much as the search itself at K = 1000; use it only for
    repertoires known to be finite (the result is unspecified otherwise). The query is always checked.

    ``bound`` (a distance >= 0, units of the input; default inf: none): only prototypes at a distance
    ``<= bound`` count, ``(-1, inf)`` when none does. When the nearest prototype is within the bound
    the result is exactly the unbounded one; a known upper bound (e.g. the distance to a prototype
    found earlier) lets the search prune from its first candidate on.
    """
    q = _as_array(query, "query", 2, keep_float32=False)
    p = _as_array(prototypes, "prototypes", 3, keep_float32=True)
    # the default skips the check (the game's hot path)
    limit = math.inf if bound is math.inf else checks.number("bound", bound, 0.0, finite=False)
    if p.shape[0] == 0:
        if not all_finite(q):
            _raise_not_finite(query=q)
        return -1, math.inf
    k, d = _nearest_checked(q, p, bool(check_finite), limit)
    if k == _NOT_FINITE:
        _raise_not_finite(query=q, prototypes=p)
    return int(k), float(d)


def nearest_many(
    queries: ArrayLike,
    prototypes: ArrayLike,
    *,
    check_finite: bool = True,
    bound: ArrayLike = math.inf,
) -> tuple[np.ndarray, np.ndarray]:
    """``nearest`` for each of ``queries`` (Q, U, 3) against ``prototypes`` (K, T, 3), in parallel.

    Returns ``(indices, distances)``: int64 (Q,) and float64 (Q,), each as ``nearest`` would return
    it (-1 and inf when ``K == 0``). ``check_finite`` as in :func:`nearest`; ``bound`` as there,
    one number for every query or one per query (shape (Q,)).
    """
    qs = _as_array(queries, "queries", 3, keep_float32=False)
    p = _as_array(prototypes, "prototypes", 3, keep_float32=True)
    num_q = qs.shape[0]
    # The default (no bound) is one fill, without _as_bounds' checks: the category variance makes
    # about a thousand calls per block in a population of 20, most with a few queries.
    bounds = np.full(num_q, math.inf) if bound is math.inf else _as_bounds(bound, num_q)
    if p.shape[0] == 0 or num_q == 0:
        if not (all_finite(qs) and (not check_finite or all_finite(p))):
            _raise_not_finite(queries=qs, prototypes=p)
        return np.full(num_q, -1, dtype=np.int64), np.full(num_q, np.inf)
    idx = np.empty(num_q, dtype=np.int64)  # the kernel writes every entry
    dist = np.empty(num_q)
    if not _nearest_many(qs, p, bool(check_finite), bounds, idx, dist):
        _raise_not_finite(queries=qs, prototypes=p)
    return idx, dist


def pairwise(a_set: ArrayLike, b_set: ArrayLike) -> np.ndarray:
    """All-pairs DTW distances between ``a_set`` (A, T, 3) and ``b_set`` (B, U, 3).

    Returns a float64 (A, B) matrix, ``out[i, j] = D(a_set[i], b_set[j])`` in the units of the input.
    Passing the same object twice computes the upper triangle only and mirrors it (exactly equal).
    """
    same = a_set is b_set
    a_arr = _as_array(a_set, "a_set", 3, keep_float32=False)
    b_arr = a_arr if same else _as_array(b_set, "b_set", 3, keep_float32=False)
    if not (all_finite(a_arr) and all_finite(b_arr)):
        _raise_not_finite(a_set=a_arr, b_set=b_arr)
    out = np.empty((a_arr.shape[0], b_arr.shape[0]))
    if out.size == 0:
        return out
    if same:
        _pairwise_symmetric(a_arr, out)
    else:
        _pairwise(a_arr, b_arr, out)
    return out
