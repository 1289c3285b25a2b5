"""Borrowed arrays: compiled code's views of an array that skip its reference count.

Numba keeps every array it hands around alive with a reference count, the array's *meminfo*: each
view taken (``a[i]``, ``a[lo:hi]``) and each array passed to another kernel costs an atomic
increment and a decrement. In a loop over many copies of the game those atomic operations cost
more than the work between them (``benchmarks/bench_vector.py``). A *borrowed* array is the same
array (data, shape, strides) with no meminfo: its views and calls are not counted.

The price is that a borrowed array does not keep its memory alive. So borrow only the arguments of
a kernel (the caller holds them for the whole call) and never return a borrowed array, nor keep
one past the call.
"""

from __future__ import annotations

from typing import Any

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["borrowed"]


@intrinsic
def borrowed(typingctx, values):
    """Kernel: ``values`` (an array, or a tuple of arrays, numbers and tuples of numbers) with
    every array borrowed: the same data, shape, strides and type, not reference-counted (the
    module docstring says when that is safe); the other values as they are."""
    if isinstance(values, types.Array):
        return values(values), lambda context, builder, signature, args: _borrow(
            context, builder, values, args[0]
        )
    if not isinstance(values, types.UniTuple | types.Tuple) or not all(
        isinstance(t, types.Array) or _uncounted(t) for t in values.types
    ):
        return None

    def codegen(context, builder, signature, args):
        members = [builder.extract_value(args[0], k) for k in range(len(values))]
        return context.make_tuple(
            builder,
            values,
            [
                _borrow(context, builder, t, v) if isinstance(t, types.Array) else v
                for t, v in zip(values.types, members, strict=True)
            ],
        )

    return values(values), codegen


def _uncounted(value_type: Any) -> bool:
    # Values numba does not reference-count, which a tuple may pass through unchanged.
    if isinstance(value_type, types.UniTuple | types.Tuple):
        return all(_uncounted(t) for t in value_type.types)
    return isinstance(value_type, types.Number | types.Boolean)


def _borrow(context, builder, array_type, value):
    # The array's struct with a null meminfo: numba skips the count of a null one. _getvalue is
    # cgutils' documented way to read a struct proxy back as a value.
    view = context.make_array(array_type)(context, builder, value=value)
    view.meminfo = cgutils.get_null_value(view.meminfo.type)
    return view._getvalue()
