"""Borrowed arrays are the same arrays: the same values, and writes through them land."""

from __future__ import annotations

import numba
import numpy as np
import pytest
from numba.core.errors import TypingError

from imitation_env.borrow import borrowed


@numba.njit
def _sum_and_mark(values):
    a, b, scale, pair = borrowed(values)
    a[0, 1] = -1.0  # through a borrowed array
    row = b[1]  # a view of a borrowed array
    row[0] = 7
    return a.sum() * scale + row.sum() + pair[0] + pair[1]


@numba.njit
def _one(a):
    view = borrowed(a)[1:]
    view[:] = 3.0
    return view.shape[0]


def test_borrowed_arrays_read_and_write_the_arrays_they_borrow():
    a = np.arange(6.0).reshape(2, 3)
    b = np.zeros((2, 2), dtype=np.int64)
    total = _sum_and_mark((a, b, 2.0, (1, 0.5)))
    assert a[0, 1] == -1.0
    assert b[1, 0] == 7
    assert total == (0 - 1 + 2 + 3 + 4 + 5) * 2.0 + 7 + 1.5
    c = np.zeros(4)
    assert _one(c) == 3
    assert c.tolist() == [0.0, 3.0, 3.0, 3.0]


@pytest.mark.parametrize(
    "value",
    [1.0, (np.zeros(2), [1.0]), ([np.zeros(2)],)],
    ids=["a number", "a tuple with a list", "a list of arrays"],
)
def test_only_arrays_numbers_and_tuples_of_numbers_can_be_borrowed(value):
    # A value numba counts (a list) passed through unborrowed would lose its count: refused.
    @numba.njit
    def borrow(v):
        return borrowed(v)

    with pytest.raises(TypingError):
        borrow(value)
