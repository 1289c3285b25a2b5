"""Prefetches are hints: compiled code issues them, and they change no value."""

from __future__ import annotations

import numba
import numpy as np
import pytest
from numba.core.errors import TypingError

from imitation_env import dtw
from imitation_env.motions import discrimination_bits, judge_kernel, warm_kernel, window_arrays
from imitation_env.prefetch import prefetch
from imitation_env.robot import Arm


@numba.njit
def _touch(a, indices):
    for i in indices:
        prefetch(a, i)
    return a.sum()


def test_a_prefetch_is_issued_and_changes_nothing_even_outside_the_array():
    a = np.arange(24.0).reshape(2, 3, 4)
    b = np.arange(5, dtype=np.int32)
    before_a, before_b = a.copy(), b.copy()
    # 10**12 elements past the start is far outside: a prefetch there is dropped, not a fault
    indices = np.array([0, 7, 23, 24, -3, 10**12], dtype=np.int64)
    assert _touch(a, indices) == before_a.sum()
    assert _touch(b, indices) == before_b.sum()
    assert np.array_equal(a, before_a)
    assert np.array_equal(b, before_b)
    assembly = _touch.inspect_asm(_touch.signatures[0]).lower()
    assert "prefetch" in assembly


@pytest.mark.parametrize("arguments", [(1.0, 0), (np.zeros(3), 1.5)], ids=["number", "float index"])
def test_prefetch_takes_an_array_and_an_integer_index(arguments):
    @numba.njit
    def call(a, i):
        prefetch(a, i)

    with pytest.raises(TypingError):
        call(*arguments)


@numba.njit
def _play(window, warmed, scratch, held, other, demonstrations, imitations, threshold, out):
    # The same games judged on two copies of a window, one warmed before every judge (and its
    # DTWs given buffers of another length, which the judge replaces).
    trajectories, lengths, adjacency, state = window
    trajectories2, lengths2, adjacency2, state2 = warmed
    for g in range(demonstrations.shape[0]):
        d, m = demonstrations[g], imitations[g]
        _, success, repeated, categories, squared = judge_kernel(
            trajectories, lengths, adjacency, state, scratch, held, d, m, threshold
        )
        warm_kernel(trajectories2, lengths2, adjacency2, state2)
        _, success2, repeated2, categories2, squared2 = judge_kernel(
            trajectories2, lengths2, adjacency2, state2, scratch, other, d, m, threshold
        )
        out[g, 0] = discrimination_bits(success, repeated, categories)
        out[g, 1] = discrimination_bits(success2, repeated2, categories2)
        out[g, 2] = squared
        out[g, 3] = squared2


def test_warming_a_window_changes_neither_the_window_nor_its_verdicts():
    arm, rng = Arm(), np.random.default_rng(5)
    ends = arm.sample_reachable(rng, 2 * 12).reshape(12, 2, 3)
    motions = np.stack([arm.trajectory(start, end, 10) for start, end in ends])
    # 80 games over 12 motions with a little noise: repeats, categories and bits, a full window
    picks = rng.integers(0, 12, (80, 2))
    demonstrations = motions[picks[:, 0]] + rng.normal(0, 1e-3, (80, 10, 3))
    imitations = motions[picks[:, 1]] + rng.normal(0, 1e-3, (80, 10, 3))
    *window, scratch = window_arrays(16, 10)
    warmed = [a.copy() for a in window]
    out = np.empty((80, 4))
    held, other = dtw.buffers(10, 10), dtw.buffers(4, 4)
    _play(tuple(window), tuple(warmed), scratch, held, other, demonstrations, imitations, 0.01, out)
    assert np.array_equal(out[:, 0], out[:, 1])
    assert np.array_equal(out[:, 2], out[:, 3])
    assert (out[:, 0] > 0).any()  # some games told categories apart: the window was exercised
    for a, b in zip(window, warmed, strict=True):
        assert np.array_equal(a, b)
    before = [a.copy() for a in warmed]
    warm_kernel(*warmed)
    assert all(np.array_equal(a, b) for a, b in zip(warmed, before, strict=True))
