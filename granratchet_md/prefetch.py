"""Software prefetch for numba kernels: ask the CPU to start loading a row of a 2-D array.

Random row accesses of large state arrays (DSMC pairs at N = 1e5 and up) wait for memory;
issuing the load of the next candidate's rows one candidate early overlaps that wait with
the current candidate's work. A prefetch is only a hint: it never changes a result.
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


@intrinsic
def prefetch_row(typingctx, array, row):
    """Prefetch the start of ``array[row, :]`` (2-D array) or ``array[row]`` (1-D array) into all
    cache levels; an out-of-range row is harmless (a prefetch never faults)."""
    if not (isinstance(array, types.Array) and array.ndim in (1, 2) and isinstance(row, types.Integer)):
        return None

    def codegen(context, builder, sig, args):
        array_type = sig.args[0]
        ary = context.make_array(array_type)(context, builder, args[0])
        index = context.cast(builder, args[1], sig.args[1], types.intp)
        zero = context.get_constant(types.intp, 0)
        indices = [index, zero] if array_type.ndim == 2 else [index]
        ptr = cgutils.get_item_pointer(context, builder, array_type, ary, indices, wraparound=False)
        i8p, i32 = ir.IntType(8).as_pointer(), ir.IntType(32)
        fnty = ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.prefetch.p0")
        builder.call(fn, [builder.bitcast(ptr, i8p), i32(0), i32(3), i32(1)])  # read, high locality, data
        return context.get_dummy_value()

    return types.void(array, row), codegen
