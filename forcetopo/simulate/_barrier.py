"""A spin barrier for Numba kernels running on several Python threads at once.

Numba has no atomic operations for CPU code; the two used here are emitted as LLVM atomics
(a sequentially consistent fetch-and-add and an acquire load), so the barrier is also a
memory fence: what one thread wrote before it is visible to every thread after it. A waiting
thread yields its core (``sched_yield``) after a short spin, so an over-subscribed machine does
not stall on a waiting thread that holds the core.
"""

from __future__ import annotations

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from .._numba import jit

__all__ = ["barrier"]

_sched_yield = types.ExternalFunction("sched_yield", types.int32())

#: Spins between two yields of a waiting thread.
SPINS = 2000


def _item_pointer(context, builder, aryty, ary, idx):
    arr = context.make_array(aryty)(context, builder, ary)
    return cgutils.get_item_pointer(context, builder, aryty, arr, [idx])


@intrinsic
def _fetch_add(typingctx, ary, idx, val):
    """``ary[idx] += val`` as one atomic operation (int64); returns the old value."""
    sig = types.int64(ary, types.intp, types.int64)

    def codegen(context, builder, signature, args):
        ptr = _item_pointer(context, builder, signature.args[0], args[0], args[1])
        return builder.atomic_rmw("add", ptr, args[2], "seq_cst")

    return sig, codegen


@intrinsic
def _load_acquire(typingctx, ary, idx):
    """``ary[idx]`` (int64) as an atomic load with acquire ordering."""
    sig = types.int64(ary, types.intp)

    def codegen(context, builder, signature, args):
        ptr = _item_pointer(context, builder, signature.args[0], args[0], args[1])
        return builder.load_atomic(ptr, "acquire", 8)

    return sig, codegen


@jit
def barrier(sync, target):
    """Arrive at a barrier and wait until ``sync[0]`` has reached ``target``.

    ``sync`` is an int64 array shared by ``K`` threads, zero at the start; the ``b``-th
    barrier (``b`` = 1, 2, ...) of every thread passes ``target = K * b``.
    """
    _fetch_add(sync, 0, 1)
    spins = 0
    while _load_acquire(sync, 0) < target:
        spins += 1
        if spins == SPINS:
            _sched_yield()
            spins = 0
