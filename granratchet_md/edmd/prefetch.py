"""Software prefetch (LLVM ``llvm.prefetch``) for the event loop: overlap memory latency at large N.

Above the L2 size (N >~ 1.4e4 disks) almost every row an event touches is a cache miss, and
an event waits on two chains of them: its disk's rows, then the cell heads, then the
neighbours (data), and the heap's levels in a sift (calendar). The loop prefetches the rows of
the *next* event's disk and its cell heads while the current event runs (the heap's
second-smallest entry is the next event ~99% of the time), and the heap prefetches the
grandchildren of each node it passes. Measured in docs/edmd.md: either alone gains nothing,
both together ~20-30% at N = 1e5 (the event costs the longer of the two chains). A prefetch
never faults and never changes a value, so it cannot change a trajectory.
"""

from __future__ import annotations

from llvmlite import ir
from numba import njit
from numba.core import cgutils, types
from numba.extending import intrinsic

from granratchet_md.edmd.layout import CX, CY, NCX


@intrinsic
def prefetch_row(typingctx, arr, i):
    """Hint the CPU to fetch row ``i`` of array ``arr`` into the cache (out of range is harmless)."""
    if not isinstance(arr, types.Array) or not isinstance(i, types.Integer):
        return None

    def codegen(context, builder, signature, args):
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        stride = cgutils.unpack_tuple(builder, ary.strides)[0]
        idx = context.cast(builder, args[1], signature.args[1], types.intp)
        addr = builder.add(builder.ptrtoint(ary.data, stride.type), builder.mul(idx, stride))
        ptr_t = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        fnty = ir.FunctionType(ir.VoidType(), [ptr_t, i32, i32, i32])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.prefetch.p0")
        # read access, high temporal locality, data cache
        builder.call(fn, [builder.inttoptr(addr, ptr_t), ir.Constant(i32, 0), ir.Constant(i32, 3),
                          ir.Constant(i32, 1)])
        return context.get_dummy_value()

    return types.void(arr, i), codegen


@njit(cache=True, _nrt=False, inline="always")
def prefetch_next_event(P, Q, R, head, hkey, hid, ipar):
    """Prefetch the rows and the 3 x 3 cell heads of the disk of the heap's second-smallest key."""
    if hkey.shape[0] < 5:
        return
    a = 1 if hkey[1] <= hkey[2] else 2
    b = 3 if hkey[3] <= hkey[4] else 4
    j = hid[a] if hkey[a] <= hkey[b] else hid[b]
    if j >= P.shape[0]:   # the object's region update
        return
    prefetch_row(P, j)
    prefetch_row(Q, j)
    prefetch_row(R, j)
    ncx = ipar[NCX]
    c = Q[j, CX] + ncx * Q[j, CY]
    for row in (c - ncx, c, c + ncx):   # rows of the neighbourhood (a periodic wrap just misses)
        prefetch_row(head, row - 1)
        prefetch_row(head, row + 1)
