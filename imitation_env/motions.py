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
    Single-linkage clustering cut at ``theta``: two trajectories share a cluster when a chain of
    trajectories, each within ``theta`` (``<=``) of the next, joins them: the connected components
    of the same-motion relation, which is what scipy's ``fcluster(linkage(..., "single"), theta,
    criterion="distance")`` gives (a merge at a height ``<= theta`` joins). Labels are numbered in
    order of first appearance.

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

The verdict is one compiled call per game (numba): the DTWs from d to the window, the window's
same-motion relation kept from game to game (a row of bits per member: which others are within
``theta``), the clusters (the same components kernel as :func:`cluster_motions`, a depth-first
search over those bits), whether m's nearest member is in d's cluster, and the counts. Only
whether a distance is within ``theta`` decides a cluster, so d's distances are decided, not
measured (:func:`imitation_env.dtw.within_bound`: a DTW only when no bound settles it). And only
the side of m's nearest member counts, not which member it is: the verdict measures ``D(d, m)``
(the game's distance, which it returns), then asks the members outside d's cluster whether one is
nearer (:func:`imitation_env.dtw.nearer_squared`, which stops at the first it finds), and if one
is, asks the cluster the same of it, and so on, until the side asked has none. No pruning changes
a result: the verdicts are exactly those of one full DTW per pair. The window lives in
preallocated arrays: a ring of ``window + 1`` slots, so that d always has a free slot beside the
members.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import ArrayLike

from imitation_env import borrow, dtw, prefetch
from imitation_env.borrow import borrowed
from imitation_env.checks import integer, number
from imitation_env.kernel_cache import source_digest
from imitation_env.noise import Noise, NoiseAnchor
from imitation_env.robot import Arm

__all__ = [
    "DISCRIMINATION_WINDOW",
    "Discrimination",
    "RecentDemonstrations",
    "cluster_motions",
    "discrimination_bits",
    "judge_kernel",
    "same_motion_threshold",
    "warm_kernel",
    "window_arrays",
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
    return _threshold(
        noise,
        integer("num_samples", num_samples, 2),
        number("quantile", quantile, 0.0, 1.0, low_open=True),
        integer("samples", samples, 1),
    )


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


# Index of the lowest set bit of a nonzero int64 word (de Bruijn: x & -x is a power of two,
# whose product with the sequence has a distinct top 6 bits). numba compiles no int.bit_length,
# and its bit-counting intrinsics are not public API.
_DE_BRUIJN = np.int64(0x03F79D71B4CB0A89)
_DE_BRUIJN_INDEX = np.zeros(64, dtype=np.int64)
for _bit in range(64):
    _DE_BRUIJN_INDEX[(((1 << _bit) * int(_DE_BRUIJN)) % (1 << 64)) >> 58] = _bit
del _bit


@numba.njit(cache=True, inline="always")
def _lowest_bit(x):
    return _DE_BRUIJN_INDEX[((x & -x) * _DE_BRUIJN >> 58) & 63]


@numba.njit(cache=True, inline="always")
def _set_bit(rows, row, node, on):
    # Bit `node` of row `row` of int64 words, to `on`. By index, not through a view of the row:
    # numba counts a view's references, which in the verdict's loop over the members cost more
    # than the bit.
    w = node >> 6
    bit = np.int64(1) << (node & 63)
    rows[row, w] = (rows[row, w] | bit) if on else (rows[row, w] & ~bit)


# Rows of the int64 scratch of _components and the verdict (window_arrays: (5, window + 1)).
_ORDER, _LABELS, _STACK, _SIZES, _UNVISITED = range(5)


@numba.njit(cache=True)
def _components(adjacency, n, scratch):
    # Connected components of the nodes scratch[_ORDER, 0..n-1] under `adjacency` (a node's row
    # of int64 words: bit b set when node b is within theta of it), into scratch[_LABELS, node],
    # numbered by first appearance in the order (a new component's first node is the earliest
    # unlabelled one); returns their number. Depth-first over bit sets: a node's unvisited
    # neighbours are one AND per word, so the work grows with the edges, not with n^2 reads of
    # a matrix. The scratch's rows are read by index, not through views: numba counts a view's
    # references.
    words = adjacency.shape[1]
    for w in range(words):
        scratch[_UNVISITED, w] = 0
    for a in range(n):
        _set_bit(scratch, _UNVISITED, scratch[_ORDER, a], True)
    count = 0
    for a in range(n):
        first = scratch[_ORDER, a]
        if (scratch[_UNVISITED, first >> 6] >> (first & 63)) & 1 == 0:
            continue
        _set_bit(scratch, _UNVISITED, first, False)
        scratch[_LABELS, first] = count
        scratch[_STACK, 0] = first
        top = 1
        while top > 0:
            top -= 1
            node = scratch[_STACK, top]
            for w in range(words):
                fresh = adjacency[node, w] & scratch[_UNVISITED, w]
                scratch[_UNVISITED, w] &= ~fresh
                while fresh != 0:
                    b = w * 64 + _lowest_bit(fresh)
                    fresh &= fresh - 1
                    scratch[_LABELS, b] = count
                    scratch[_STACK, top] = b
                    top += 1
        count += 1
    return count


@numba.njit(cache=True)
def _adjacency_of(distances, threshold, out):
    # The same-motion relation of a distance matrix as bit rows (_components' adjacency).
    n = distances.shape[0]
    out[:, :] = 0
    for a in range(n):
        for b in range(n):
            if a != b and distances[a, b] <= threshold:
                _set_bit(out, a, b, True)


def _words(nodes: int) -> int:
    # int64 words of a row of bits over `nodes` nodes
    return (nodes + 63) // 64


def cluster_motions(distances: ArrayLike, threshold: float) -> np.ndarray:
    """Return the distinct-motion labels ``(n,)`` int64 of ``n`` trajectories, numbered from 0.

    ``distances``: their symmetric ``(n, n)`` DTW matrix (m); single linkage cut at
    ``threshold`` (m), so two trajectories share a label when a chain of members, each within
    ``threshold`` (``<=``) of the next, joins them. Labels are numbered in order of first
    appearance.
    """
    matrix = np.asarray(distances, dtype=np.float64)
    if matrix.ndim != 2 or matrix.shape[0] != matrix.shape[1]:
        raise ValueError(f"distances must be a square (n, n) matrix, got shape {matrix.shape}")
    if not np.isfinite(matrix).all() or (matrix < 0).any():
        raise ValueError("distances must be finite and non-negative")
    if not np.allclose(matrix, matrix.T):
        raise ValueError("distances must be symmetric")
    threshold = number("threshold", threshold, 0.0)
    n = matrix.shape[0]
    if n == 0:
        return np.empty(0, dtype=np.int64)
    # Within allclose's tolerance a matrix may be asymmetric: both halves count alike.
    symmetric = np.ascontiguousarray((matrix + matrix.T) / 2.0)
    adjacency = np.empty((n, _words(n)), dtype=np.int64)
    _adjacency_of(symmetric, float(threshold), adjacency)
    scratch = np.empty((5, max(n, _words(n))), dtype=np.int64)
    scratch[_ORDER, :n] = np.arange(n)
    _components(adjacency, n, scratch)
    return scratch[_LABELS, :n].copy()


@dataclass(frozen=True)
class Discrimination:
    """One game's ground-truth verdict (see the module docstring).

    ``success``: the imitation is nearest to the demonstrated motion; ``repeated``: the
    demonstration repeats a motion of the window; ``categories``: ``k``, the repeated motions;
    ``bits``: ``log2(k)`` if success and repeated, else 0; ``distance``: the DTW distance of the
    demonstration and the imitation (m), exactly :func:`imitation_env.dtw.distance`'s.
    """

    success: bool
    repeated: bool
    categories: int
    bits: float
    distance: float


# The verdict's kernels inline dtw's kernels and the intrinsics of borrow and prefetch: they close
# over their digest (the rule of imitation_env.kernel_cache), or numba's cache would keep them
# through a change of those files.
_DTW_SOURCE = source_digest(borrow, dtw, prefetch)

# Codes the kernel returns instead of a verdict: the input it refused, before changing anything.
_BAD_DEMONSTRATION = -1
_BAD_IMITATION = -2


def _verdict_kernels(source: str):
    """The verdict's kernel (module docstring) and its window's warm-up; ``source`` only keys
    numba's cache.

    The kernel calls the module's other kernels through its globals, not through this
    function's scope: a closure holding a function would change the cache key in every process.
    """

    @numba.njit(cache=True)
    def judge(trajectories, lengths, adjacency, state, scratch, held, d, m, threshold):
        # One game -> (code, success, repeated, categories, D(d, m)^2); a _BAD_* code changes
        # nothing.
        # The window is a ring of slots = window + 1 slots (state: the oldest member's slot, the
        # number of members), so that d has a free slot. Each trajectory is stored twice, at
        # slot s and s + slots, so that the members and d, oldest first, are one contiguous
        # block for dtw.within_bound and dtw.nearer_squared; lengths and adjacency (the
        # same-motion relation, a row of bits per slot) are indexed by slot.
        if source == "":  # never true: it puts dtw's digest into the cache key
            return _BAD_DEMONSTRATION, False, False, 0, np.nan
        # Borrowed (imitation_env.borrow): the views of the window below are not counted.
        trajectories, lengths, adjacency, state, scratch, d, m = borrowed(
            (trajectories, lengths, adjacency, state, scratch, d, m)
        )
        held = borrowed(held)  # the DTWs' buffers (dtw.buffers): no DTW below makes an array
        if not dtw.all_finite(d):
            return _BAD_DEMONSTRATION, False, False, 0, np.nan
        if not dtw.all_finite(m):
            return _BAD_IMITATION, False, False, 0, np.nan
        slots = lengths.shape[0]
        start = state[0]
        h = state[1]
        new = (start + h) % slots
        # The scratch's rows by index, not through views (numba counts a view's references).
        length = d.shape[0]
        uniform = length == trajectories.shape[1]  # every trajectory as long: one block
        for a in range(h):
            scratch[_ORDER, a] = (start + a) % slots
            uniform = uniform and lengths[scratch[_ORDER, a]] == length
        # Only whether a distance is <= theta matters (the clusters): decided, not measured.
        to_d = np.empty(h, dtype=np.bool_)
        if uniform:  # the members, oldest first, are one contiguous block
            dtw.within_bound_in(d, trajectories[start : start + h], threshold, to_d, held)
        else:
            for a in range(h):
                slot = scratch[_ORDER, a]
                to_d[a] = (
                    math.sqrt(
                        dtw.squared_distance_within(
                            d, trajectories[slot, : lengths[slot]], threshold
                        )
                    )
                    <= threshold
                )
        for w in range(adjacency.shape[1]):
            adjacency[new, w] = 0
        for a in range(h):
            slot = scratch[_ORDER, a]
            same = to_d[a]
            _set_bit(adjacency, new, slot, same)
            _set_bit(adjacency, slot, new, same)
        scratch[_ORDER, h] = new
        for t in range(length):
            for k in range(3):
                trajectories[new, t, k] = d[t, k]
                trajectories[new + slots, t, k] = d[t, k]
        lengths[new] = length
        # The game's D(d, m)^2: also d's in the search from m, DTW being exactly symmetric.
        squared = dtw.squared_distance_in(d, m, held)
        count = _components(adjacency, h + 1, scratch)
        for c in range(count):
            scratch[_SIZES, c] = 0
        for a in range(h + 1):
            scratch[_SIZES, scratch[_LABELS, scratch[_ORDER, a]]] += 1
        categories = 0
        for c in range(count):
            if scratch[_SIZES, c] >= 2:
                categories += 1
        label = scratch[_LABELS, new]
        repeated = scratch[_SIZES, label] >= 2
        # m's nearest member (lowest index among equal distances, d last) is in d's cluster
        # when no member outside it is nearer than the nearest inside. Decided from D(d, m) by
        # asking each side in turn whether one of its members is nearer than the best so far
        # (dtw.nearer_squared, which stops at the first it finds): when the side that is asked
        # has none, the best's side holds the nearest. The best only ever gets nearer, so this
        # ends; usually after one or two questions (a learned imitation nearest to its
        # demonstration, or a random one nearer to some other motion).
        if uniform:
            # After the clusters, rows _STACK and _UNVISITED are free: the members (block
            # positions) inside d's cluster and outside it.
            block = trajectories[start : start + h + 1]
            inside = 0
            outside = 0
            for a in range(h):
                if scratch[_LABELS, scratch[_ORDER, a]] == label:
                    scratch[_STACK, inside] = a
                    inside += 1
                else:
                    scratch[_UNVISITED, outside] = a
                    outside += 1
            # best: the best's squared distance, or (not exact) an upper bound of it. A side
            # with no member nearer than the bound has none nearer than the best; a member
            # nearer than the bound is checked against the best's measured distance.
            best_k = h
            best = squared
            exact = True
            success = True  # the best's side
            while (outside if success else inside) > 0:
                row = _UNVISITED if success else _STACK
                k, bound = dtw.nearer_squared_in(
                    m, block, scratch[row], outside if success else inside, best, best_k, True,
                    held,
                )  # fmt: skip
                if k == best_k:
                    break
                if not exact:  # measured, and the same side asked again
                    best = dtw.squared_distance_in(m, block[best_k], held)
                    exact = True
                    continue
                success = not success
                best_k = k
                best = bound
                exact = False
        else:  # trajectories of several lengths: one full DTW per member, first minimum kept
            nearest = 0
            best = np.inf
            for a in range(h + 1):
                slot = scratch[_ORDER, a]
                dist = math.sqrt(
                    squared  # d, last: measured above
                    if a == h
                    else dtw.squared_distance(m, trajectories[slot, : lengths[slot]])
                )
                if a == 0 or dist < best:
                    nearest = a
                    best = dist
            success = scratch[_LABELS, scratch[_ORDER, nearest]] == label
        # d joins the window; the oldest leaves when it is full.
        if h == slots - 1:
            state[0] = (start + 1) % slots
        else:
            state[1] = h + 1
        return 0, success, repeated, categories, squared

    @numba.njit(cache=True, inline="always")
    def lines(array, first, count):
        # Prefetch every cache line of elements first..first + count - 1 of a float64 or int64
        # array: 8 to a 64-byte line, wherever the block starts, and its last element's line.
        if source == "":  # never true: the cache key (judge says why)
            return
        for k in range(first, first + count, 8):
            prefetch.prefetch(array, k)
        prefetch.prefetch(array, first + count - 1)

    @numba.njit(cache=True)
    def warm(trajectories, lengths, adjacency, state):
        # Prefetch what judge reads and writes first: each member's first and last points (LB_Kim
        # in dtw.within_bound and dtw.nearer_squared), d's two slots, the lengths, the relation.
        if source == "":  # never true: the cache key (judge says why)
            return
        trajectories, lengths, adjacency, state = borrowed(
            (trajectories, lengths, adjacency, state)
        )
        slots = lengths.shape[0]
        row = trajectories.shape[1] * 3  # a slot's float64s
        start = state[0]
        h = state[1]
        for a in range(h):
            slot = (start + a) * row
            _lines(trajectories, slot, 3)  # a point, 24 bytes, may straddle two lines
            _lines(trajectories, slot + row - 3, 3)
        new = (start + h) % slots
        _lines(trajectories, new * row, row)
        _lines(trajectories, (new + slots) * row, row)
        _lines(lengths, 0, slots)
        _lines(adjacency, 0, adjacency.size)

    return judge, lines, warm


_judge, _lines, _warm = _verdict_kernels(_DTW_SOURCE)

judge_kernel = _judge
"""The verdict's kernel, for compiled code that keeps many windows (the vector env):
``judge_kernel(trajectories, lengths, adjacency, state, scratch, held, d, m, threshold)`` judges
imitation ``m`` of demonstration ``d`` (float64 (T, 3), world frame) against one initiator's window
and adds ``d`` to it, returning ``(code, success, repeated, categories, squared)`` (``code`` 0, or
negative for a non-finite input, which changes nothing; ``squared`` is ``D(d, m)^2``, exactly
:func:`imitation_env.dtw.squared_distance`'s). The window's arrays are those of
:class:`RecentDemonstrations` (a ring of ``window + 1`` slots): ``trajectories`` (2 (window + 1),
T, 3) float64, ``lengths`` (window + 1,) int64, ``adjacency`` (window + 1, words) int64 (the
same-motion relation of the slots, a row of bits per slot), ``state`` (2,) int64 (zeros: an empty
window), ``scratch`` (5, window + 1) int64, as :func:`window_arrays` makes them; ``held``: the
DTWs' buffers, :func:`imitation_env.dtw.buffers` ``(T, T)`` (buffers of other lengths are
replaced, call by call); ``scratch`` and ``held`` are shared by every window of one caller;
:func:`discrimination_bits` turns the verdict into the game's bits."""


warm_kernel = _warm
"""Kernel for compiled code that judges many windows in turn (the vector env):
``warm_kernel(trajectories, lengths, adjacency, state)`` asks the CPU to bring into its caches what
:data:`judge_kernel`'s next call on this window (its arrays) reads first, so that the wait for
memory overlaps the caller's other work (:mod:`imitation_env.prefetch`); it changes nothing and
returns None."""


def window_arrays(
    window: int, length: int, batch: tuple[int, ...] = ()
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Return the arrays of empty windows for :data:`judge_kernel`:
    ``(trajectories, lengths, adjacency, state, scratch)``.

    One window of ``window`` demonstrations of ``length`` points per index of ``batch`` (the leading
    axes of the first four arrays; the vector env's copies and agents); ``scratch`` is one, shared
    by every call. All zeros: every window empty.
    """
    slots = window + 1  # the members and this game's demonstration
    return (
        np.zeros((*batch, 2 * slots, length, 3)),  # each slot twice (the kernel's comment)
        np.zeros((*batch, slots), dtype=np.int64),
        np.zeros((*batch, slots, _words(slots)), dtype=np.int64),
        np.zeros((*batch, 2), dtype=np.int64),  # oldest member's slot, number of members
        np.zeros((5, slots), dtype=np.int64),
    )


@numba.njit(cache=True)
def discrimination_bits(success, repeated, categories):
    """Kernel: the game's bits of a verdict, ``log2(categories)`` if it succeeds and repeats a
    motion of more than one category, else 0 (the module docstring)."""
    if success and repeated and categories > 1:
        return math.log2(categories)
    return 0.0


def _trajectory(x: ArrayLike, name: str) -> np.ndarray:
    arr = np.ascontiguousarray(x, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] < 1:
        raise ValueError(f"{name} must be a (T, 3) trajectory with T >= 1, got shape {arr.shape}")
    return arr


class RecentDemonstrations:
    """An initiator's last ``window`` executed demonstrations (world frame) and which are the same motion."""

    def __init__(self, threshold: float, window: int = DISCRIMINATION_WINDOW) -> None:
        """``threshold``: ``theta`` in metres (:func:`same_motion_threshold`)."""
        self.threshold = number("threshold", threshold, 0.0)
        self.window = integer("window", window, 1)
        # The trajectories grow to the longest demonstration.
        (self._trajectories, self._lengths, self._adjacency, self._state, self._scratch) = (
            window_arrays(self.window, 0)
        )
        self._held = dtw.buffers(1, 1)  # the DTWs' buffers, made again for another length

    def __len__(self) -> int:
        return int(self._state[1])

    def judge(self, demonstration: ArrayLike, imitation: ArrayLike) -> Discrimination:
        """Return the verdict on ``imitation`` of ``demonstration`` (both ``(T, 3)``, world, m).

        Then ``demonstration`` joins the window. Raises ValueError for a trajectory of another
        shape or with NaN or infinite values (the window is then unchanged).
        """
        d = _trajectory(demonstration, "demonstration")
        m = _trajectory(imitation, "imitation")
        if d.shape[0] > self._trajectories.shape[1]:
            grown = np.empty((2 * (self.window + 1), d.shape[0], 3))
            grown[:, : self._trajectories.shape[1]] = self._trajectories
            self._trajectories = grown
        if self._held[0].shape[1] != d.shape[0]:
            self._held = dtw.buffers(d.shape[0], d.shape[0])
        code, success, repeated, categories, squared = _judge(
            self._trajectories,
            self._lengths,
            self._adjacency,
            self._state,
            self._scratch,
            self._held,
            d,
            m,
            self.threshold,
        )
        if code == _BAD_DEMONSTRATION:
            raise ValueError("demonstration contains NaN or infinite values")
        if code == _BAD_IMITATION:
            raise ValueError("imitation contains NaN or infinite values")
        bits = discrimination_bits(bool(success), bool(repeated), int(categories))
        return Discrimination(
            bool(success), bool(repeated), int(categories), float(bits), math.sqrt(squared)
        )
