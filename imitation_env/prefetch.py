"""Prefetches: compiled code asks the CPU for memory it will read soon, before it reads it.

The vector env keeps a discrimination window per copy and agent, far more than the caches hold, and
the verdict reads a scattered few lines of one (each member's first and last points) per game: each
read would wait for main memory. A prefetch starts that wait early, while the loop works on another
copy, and is only a hint: it reads nothing into a variable and changes no value, and an address
outside the array is not an error (the CPU drops it). ``benchmarks/bench_vector.py`` measures what
it saves.
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["prefetch"]


@intrinsic
def prefetch(typingctx, array, index):
    """Kernel: ask for the cache line of element ``index`` of ``array``, counted in elements from
    its first (its data as one C-ordered block); returns None."""
    if not isinstance(array, types.Array) or not isinstance(index, types.Integer):
        return None

    def codegen(context, builder, signature, args):
        data = context.make_array(array)(context, builder, value=args[0]).data
        offset = context.cast(builder, args[1], signature.args[1], types.intp)
        address = builder.bitcast(builder.gep(data, [offset]), ir.IntType(8).as_pointer())
        int32 = ir.IntType(32)
        function = cgutils.get_or_insert_function(
            builder.module,
            ir.FunctionType(ir.VoidType(), [address.type, int32, int32, int32]),
            "llvm.prefetch.p0i8",
        )
        # read (0), keep in every level (3), data (1): LLVM's llvm.prefetch arguments
        builder.call(function, [address, int32(0), int32(3), int32(1)])
        return context.get_dummy_value()

    return types.none(array, index), codegen
