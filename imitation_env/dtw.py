"""Dynamic Time Warping between gripper trajectories: how an agent categorises an observation.

## Description

Section 3 of the paper: "The category of an observation O is defined as the action category in the
agent's memory with an observation closest to the observation O. We use Dynamic Time Warping (DTW)
as distance metric on observations of actions." This module is that metric and that search, and the
only DTW in the project: the game's categorisation (``nearest``), the ground-truth distance between a
demonstration and its imitation (``distance``), and the category distance / category variance between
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
* Bad input raises ``ValueError`` naming the argument: wrong number of dimensions, last axis not 3,
  no points, non-real dtype, NaN or infinite values, ragged sets (a set of trajectories must be one
  regular array: all prototypes of a repertoire have the same length).

## How ``nearest`` is fast, and why it is exact

``nearest`` is the hot path of every experiment (two searches per game, repertoires of hundreds of
categories). It is stateless (nothing is cached between calls) and prunes with lower bounds ``LB <=
D^2`` that hold *in floating point*, not only in exact arithmetic, so pruning never changes a result:

1. LB_Kim (first/last points), for all K prototypes: every path contains ``(0, 0)`` and
   ``(T-1, U-1)``, so ``D^2 >= c(0, 0) + c(T-1, U-1)`` (only ``c(0, 0)`` when both lengths are 1).
   The prototype with the smallest LB_Kim (lowest index among equal ones) gets a full DTW: the first
   best-so-far ``best``.
2. The others whose LB_Kim can still beat or tie ``best`` are visited in increasing LB_Kim order
   (stable, so equal bounds go by index); the visit stops at the first bound that cannot.
3. LB_Box (an LB_Keogh envelope for an unconstrained window): the envelope of the query over the whole
   path is its bounding box ``[lo, hi]``. Every path visits every column ``j`` (prototype point
   ``p_j``) at least once, in distinct cells, and for any query point ``q_i`` inside the box
   ``|q_i - p_j|^2 >= e_j = sum over axes of (distance of p_j to [lo, hi] along that axis)^2``. Hence
   ``D^2 >= c(0, 0) + e_1 + ... + e_{T-2} + c(U-1, T-1)`` (columns 0 and T-1 are known to contain the
   end cells, which cost at least their ``e``). This direction (prototype points against the query's
   box) is the stateless one: the box is computed once per search, then O(T) per prototype.
4. DTW with early abandoning: cells are computed anti-diagonal by anti-diagonal (``i + j = k``; no
   dependency inside a diagonal, so the compiler vectorises it). A step increases ``i + j`` by 1 or 2,
   so every path has a cell on diagonal ``k`` or ``k + 1``; when no cell of two consecutive
   diagonals can beat or tie ``best``, the prototype cannot win and is abandoned.

A bound prunes prototype ``k`` only when it is larger than ``best``, or equal to it and ``k`` is above
the index of the best so far (that tie is lost anyway): equal distances are always resolved by index.

Why the bounds hold in floating point: IEEE addition, subtraction and multiplication are correctly
rounded, hence monotone (``x <= x'`` implies ``fl(x + y) <= fl(x' + y)``), and adding a non-negative
term never decreases a sum. The computed ``acc(T-1, U-1)`` is the left-to-right sum along one path
(the one the computed minima pick), so inserting that path's other cells into a bound's sum, or
replacing a term by a larger one, can only increase it. Each bound is summed in path order from
exactly the same cell costs (same formula, same operand order), and every ``e_j`` is computed from
``|p_j - lo|`` or ``|p_j - hi|``, which are never larger than ``|p_j - q_i|`` for ``q_i`` in the box.
The kernels are compiled without fast-math, so nothing is reassociated or fused into FMAs.

The set operations run in parallel over both cores (numba ``prange``): ``nearest_many`` over the
queries, ``pairwise`` over the rows (over the pairs of the upper triangle when both arguments are the
same object, since ``D`` is exactly symmetric). Kernels are compiled on first use and cached on disk
(numba ``cache=True``), so only the first process after an install pays the compile time; see
``docs/PERFORMANCE.md`` for the measured costs.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import ArrayLike

__all__ = ["distance", "nearest", "nearest_many", "pairwise"]

_NOT_FINITE = -2  # index returned by the kernels when an input holds NaN or inf


# ----------------------------------------------------------------------------------------------------
# Kernels. Every cell cost is written as ((dx*dx + dy*dy) + dz*dz) with d = (query - prototype), the
# same expression everywhere, so that a bound's terms are bit-for-bit the costs DTW adds.


@numba.njit(cache=True, fastmath={"reassoc"})
def _all_finite(x):
    # x * 0 is 0 for a finite x and NaN for NaN or inf; a sum of zeros and NaNs is NaN iff any NaN is
    # present, whatever the order, so reassociation (which vectorises the loop) cannot change it.
    flat = x.reshape(-1)
    s = 0.0
    for i in range(flat.size):
        s += np.float64(flat[i]) * 0.0
    return s == 0.0


@numba.njit(cache=True)
def _soa(a, out):
    # (n, 3) points -> out[0:3, 0:n], one contiguous row per axis (what the diagonal loop reads).
    for i in range(a.shape[0]):
        out[0, i] = np.float64(a[i, 0])
        out[1, i] = np.float64(a[i, 1])
        out[2, i] = np.float64(a[i, 2])


@numba.njit(cache=True)
def _reversed_padded(b, n, out):
    # Cell (i, j) of diagonal k = i + j reads prototype point j at out[:, n + m - 1 - k + i], which is
    # contiguous and increasing in i. Columns outside [n, n + m - 1] stay +inf: cells off the grid then
    # cost inf and never win a minimum. out has shape (3, 2 n + m - 1) and is filled with inf once.
    m = b.shape[0]
    base = n + m - 1
    for j in range(m):
        out[0, base - j] = np.float64(b[j, 0])
        out[1, base - j] = np.float64(b[j, 1])
        out[2, base - j] = np.float64(b[j, 2])


@numba.njit(cache=True)
def _new_padded(n, m):
    return np.full((3, 2 * n + m - 1), np.inf)


_U = numba.uint64


@numba.njit(cache=True)
def _dtw_diag(qs, n_, rb, m_, limit, allow_equal, d0, d1, d2):
    """Accumulated squared cost acc(n-1, m-1), or inf once it provably cannot beat ``limit``.

    ``qs`` (3, >=n) is the query by axis, ``rb`` the reversed padded prototype, ``d0..d2`` scratch
    diagonals of length >= n + 1 (index p holds row p - 1; index 0 is row -1 and stays inf).
    ``allow_equal``: a result equal to ``limit`` still counts (the candidate would win the tie).
    """
    # Unsigned indices: numba emits negative-index wrap-around code for signed ones, which keeps
    # LLVM from vectorising the diagonal loop (5x slower). Every index below is provably >= 0, and
    # no literal enters the index arithmetic (int64 with uint64 would give float64 in numba).
    n = _U(n_)
    m = _U(m_)
    one = _U(1)
    zero = _U(0)
    # "cell can still win" is v < thr, with thr the next float above limit when a tie would win.
    thr = np.nextafter(limit, np.inf) if allow_equal else limit
    d0[: n_ + 1] = np.inf
    d1[: n_ + 1] = np.inf
    d2[: n_ + 1] = np.inf
    qx = qs[0]
    qy = qs[1]
    qz = qs[2]
    bx = rb[0]
    by = rb[1]
    bz = rb[2]
    base = n + m - one
    dx = qx[zero] - bx[base]
    dy = qy[zero] - by[base]
    dz = qz[zero] - bz[base]
    c = dx * dx + dy * dy + dz * dz
    # acc(0, 0) = c(0, 0) + 0: stored as diagonal 0 in d1 (the "previous" diagonal of k = 1).
    d1[one] = c
    prev_alive = 1 if c < thr else 0
    cur = d0
    p1 = d1
    p2 = d2
    for k in range(one, n + m - one):
        lo = k + one - m if k + one >= m else zero
        hi = k if k < n - one else n - one
        off = base - k
        alive = 0
        for i in range(lo, hi + one):
            dx = qx[i] - bx[off + i]
            dy = qy[i] - by[off + i]
            dz = qz[i] - bz[off + i]
            c = dx * dx + dy * dy + dz * dz
            up = p1[i]  # acc(i-1, j)
            left = p1[i + one]  # acc(i, j-1)
            diag = p2[i]  # acc(i-1, j-1)
            mn = up if up < left else left
            mn = diag if diag < mn else mn
            v = c + mn
            cur[i + one] = v
            alive += 1 if v < thr else 0
        if alive == 0 and prev_alive == 0:
            return np.inf
        prev_alive = alive
        tmp = p2
        p2 = p1
        p1 = cur
        cur = tmp
    return p1[n]


@numba.njit(cache=True)
def _dtw_sq(a, b):
    """Full (never abandoned) accumulated squared cost between (n, 3) and (m, 3)."""
    n = a.shape[0]
    m = b.shape[0]
    qs = np.empty((3, n))
    _soa(a, qs)
    rb = _new_padded(n, m)
    _reversed_padded(b, n, rb)
    d0 = np.empty(n + 1)
    d1 = np.empty(n + 1)
    d2 = np.empty(n + 1)
    return _dtw_diag(qs, n, rb, m, np.inf, True, d0, d1, d2)


@numba.njit(cache=True)
def _cost(a, i, b, j):
    dx = np.float64(a[i, 0]) - np.float64(b[j, 0])
    dy = np.float64(a[i, 1]) - np.float64(b[j, 1])
    dz = np.float64(a[i, 2]) - np.float64(b[j, 2])
    return dx * dx + dy * dy + dz * dz


@numba.njit(cache=True)
def _box_excess(v, lo, hi):
    # Distance of v to [lo, hi] along one axis, as |v - lo| or |v - hi| (see the module docstring).
    if v < lo:
        return lo - v
    if v > hi:
        return v - hi
    return 0.0


@numba.njit(cache=True)
def _box_term(pts, j, lo, hi):
    # Squared distance of point j of pts to the box [lo, hi]: never above |pts_j - x|^2, x in box.
    ex = _box_excess(np.float64(pts[j, 0]), lo[0], hi[0])
    ey = _box_excess(np.float64(pts[j, 1]), lo[1], hi[1])
    ez = _box_excess(np.float64(pts[j, 2]), lo[2], hi[2])
    return ex * ex + ey * ey + ez * ez


@numba.njit(cache=True)
def _bounding_box(pts, lo, hi):
    for d in range(3):
        lo[d] = np.float64(pts[0, d])
        hi[d] = lo[d]
    for i in range(1, pts.shape[0]):
        for d in range(3):
            v = np.float64(pts[i, d])
            if v < lo[d]:
                lo[d] = v
            if v > hi[d]:
                hi[d] = v


@numba.njit(cache=True)
def _corner_layers(q, p, r, out):
    # Minimum cost on each of the first r and last r "layers" of the cost matrix. Layer l from the
    # start is {(i, j): max(i, j) = l}; max(i, j) grows by at most 1 per step, so every path has a
    # cell on every layer; likewise from the end with max(n-1-i, m-1-j). With 2 r <= min(n, m) the
    # 2 r layers are disjoint. out[0:r] front layers in path order, out[r:2r] back layers in path
    # order (l = r-1 down to 0).
    n = q.shape[0]
    m = p.shape[0]
    for layer in range(r):
        best = _cost(q, layer, p, 0)
        for j in range(1, layer + 1):
            c = _cost(q, layer, p, j)
            best = c if c < best else best
        for i in range(layer):
            c = _cost(q, i, p, layer)
            best = c if c < best else best
        out[layer] = best
        a = n - 1 - layer
        b = m - 1 - layer
        best = _cost(q, a, p, m - 1)
        for j in range(b, m - 1):
            c = _cost(q, a, p, j)
            best = c if c < best else best
        for i in range(a + 1, n):
            c = _cost(q, i, p, b)
            best = c if c < best else best
        out[2 * r - 1 - layer] = best


@numba.njit(cache=True)
def _cannot_win(bound, best, k, best_k):
    # A prototype whose lower bound exceeds the best so far, or equals it while the best so far has
    # a lower index (the tie would go to the best so far), cannot become the nearest.
    return bound > best or (bound == best and k > best_k)


@numba.njit(cache=True)
def _nearest_sq(q, protos):
    """(index, squared distance) of the nearest prototype; inputs already checked finite, K >= 1."""
    n = q.shape[0]
    num = protos.shape[0]
    m = protos.shape[1]
    single = n == 1 and m == 1
    # Corner layers used by the second stage (the middle rows/columns get the box terms).
    r = min(3, n // 2, m // 2)

    qs = np.empty((3, n))
    _soa(q, qs)
    q_lo = np.empty(3)
    q_hi = np.empty(3)
    _bounding_box(q, q_lo, q_hi)
    p_lo = np.empty(3)
    p_hi = np.empty(3)
    layers = np.empty(2 * r)

    # Stage 1: LB_Kim for everyone; its minimum (lowest index) seeds the best so far.
    lb_kim = np.empty(num)
    first = 0
    for k in range(num):
        lb = _cost(q, 0, protos[k], 0)
        if not single:
            lb = lb + _cost(q, n - 1, protos[k], m - 1)
        lb_kim[k] = lb
        if lb < lb_kim[first]:
            first = k

    rb = _new_padded(n, m)
    d0 = np.empty(n + 1)
    d1 = np.empty(n + 1)
    d2 = np.empty(n + 1)
    _reversed_padded(protos[first], n, rb)
    best = _dtw_diag(qs, n, rb, m, np.inf, True, d0, d1, d2)
    best_k = first

    # The others that might beat or tie the seed, visited in increasing LB_Kim. The sort need not be
    # stable: the loop stops only at a bound strictly above the best, and each tie is decided by
    # _cannot_win on the indices themselves.
    cand = np.empty(num, dtype=np.int64)
    count = 0
    for k in range(num):
        if k != first and not _cannot_win(lb_kim[k], best, k, first):
            cand[count] = k
            count += 1
    if count == 0:
        return best_k, best
    cand = cand[:count]
    order = np.argsort(lb_kim[cand])

    for t in range(count):
        k = cand[order[t]]
        if lb_kim[k] > best:
            break
        if _cannot_win(lb_kim[k], best, k, best_k):
            continue
        p = protos[k]
        # Stage 2: corner layers + LB_Box (prototype points against the query's box), in path order.
        _corner_layers(q, p, r, layers)
        front = 0.0
        for layer in range(r):
            front = front + layers[layer]
        lb = front
        for j in range(r, m - r):
            lb = lb + _box_term(p, j, q_lo, q_hi)
        for layer in range(r, 2 * r):
            lb = lb + layers[layer]
        if _cannot_win(lb, best, k, best_k):
            continue
        # Stage 3: the same with the roles swapped (query points against the prototype's box).
        _bounding_box(p, p_lo, p_hi)
        lb = front
        for i in range(r, n - r):
            lb = lb + _box_term(q, i, p_lo, p_hi)
        for layer in range(r, 2 * r):
            lb = lb + layers[layer]
        if _cannot_win(lb, best, k, best_k):
            continue
        # Stage 4: DTW, abandoned as soon as it cannot win.
        _reversed_padded(p, n, rb)
        d = _dtw_diag(qs, n, rb, m, best, k < best_k, d0, d1, d2)
        if d < best or (d == best and k < best_k):
            best = d
            best_k = k
    return best_k, best


@numba.njit(cache=True)
def _nearest_checked(q, protos):
    if not (_all_finite(q) and _all_finite(protos)):
        return _NOT_FINITE, np.nan
    k, d = _nearest_sq(q, protos)
    return k, math.sqrt(d)


@numba.njit(cache=True, parallel=True)
def _nearest_many(qs, protos, out_idx, out_dist):
    if not (_all_finite(qs) and _all_finite(protos)):
        return False
    for i in numba.prange(qs.shape[0]):
        k, d = _nearest_sq(qs[i], protos)
        out_idx[i] = k
        out_dist[i] = math.sqrt(d)
    return True


@numba.njit(cache=True)
def _row_distances(a, b_padded, m, out_row, start):
    # DTW of one trajectory a against every prepared prototype b_padded[start:], into out_row[start:].
    n = a.shape[0]
    qs = np.empty((3, n))
    _soa(a, qs)
    d0 = np.empty(n + 1)
    d1 = np.empty(n + 1)
    d2 = np.empty(n + 1)
    for j in range(start, b_padded.shape[0]):
        out_row[j] = math.sqrt(_dtw_diag(qs, n, b_padded[j], m, np.inf, True, d0, d1, d2))


@numba.njit(cache=True)
def _prepare_set(b_set, n):
    # Every trajectory of b_set reversed and padded for queries of length n.
    num = b_set.shape[0]
    m = b_set.shape[1]
    out = np.full((num, 3, 2 * n + m - 1), np.inf)
    for j in range(num):
        _reversed_padded(b_set[j], n, out[j])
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


def _as_array(x: ArrayLike, name: str, ndim: int, keep_float32: bool) -> np.ndarray:
    if (
        type(x) is np.ndarray
        and x.ndim == ndim
        and (x.dtype == np.float64 or (keep_float32 and x.dtype == np.float32))
        and x.shape[-1] == 3
        and x.shape[-2] >= 1
        and x.flags.c_contiguous
    ):
        return x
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
    if not (_all_finite(a_arr) and _all_finite(b_arr)):
        _raise_not_finite(a=a_arr, b=b_arr)
    return math.sqrt(_dtw_sq(a_arr, b_arr))


def nearest(query: ArrayLike, prototypes: ArrayLike) -> tuple[int, float]:
    """The prototype nearest to ``query`` under DTW: ``(index, distance)``.

    ``query`` is (U, 3), ``prototypes`` (K, T, 3) (a repertoire's observations, same frame as the
    query). Returns the index into ``prototypes`` (lowest index among equal distances) and its
    distance in the units of the input; ``(-1, inf)`` when ``K == 0``.
    """
    q = _as_array(query, "query", 2, keep_float32=False)
    p = _as_array(prototypes, "prototypes", 3, keep_float32=True)
    if p.shape[0] == 0:
        if not _all_finite(q):
            _raise_not_finite(query=q)
        return -1, math.inf
    k, d = _nearest_checked(q, p)
    if k == _NOT_FINITE:
        _raise_not_finite(query=q, prototypes=p)
    return int(k), float(d)


def nearest_many(queries: ArrayLike, prototypes: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """``nearest`` for each of ``queries`` (Q, U, 3) against ``prototypes`` (K, T, 3), in parallel.

    Returns ``(indices, distances)``: int64 (Q,) and float64 (Q,), each as ``nearest`` would return
    it (-1 and inf when ``K == 0``).
    """
    qs = _as_array(queries, "queries", 3, keep_float32=False)
    p = _as_array(prototypes, "prototypes", 3, keep_float32=True)
    num_q = qs.shape[0]
    idx = np.full(num_q, -1, dtype=np.int64)
    dist = np.full(num_q, np.inf)
    if p.shape[0] == 0 or num_q == 0:
        if not (_all_finite(qs) and _all_finite(p)):
            _raise_not_finite(queries=qs, prototypes=p)
        return idx, dist
    if not _nearest_many(qs, p, idx, dist):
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
    if not (_all_finite(a_arr) and _all_finite(b_arr)):
        _raise_not_finite(a_set=a_arr, b_set=b_arr)
    out = np.empty((a_arr.shape[0], b_arr.shape[0]))
    if out.size == 0:
        return out
    if same:
        _pairwise_symmetric(a_arr, out)
    else:
        _pairwise(a_arr, b_arr, out)
    return out
