"""A spin barrier for Numba kernels running on several Python threads at once.

Numba has no atomic operations for CPU code; those used here are emitted as LLVM atomics
(a sequentially consistent fetch-and-add, an acquire load and a release store), so the
barrier is also a memory fence: what one thread wrote before it is visible to every thread
after it; a flag (:func:`publish`, :func:`wait_for`) is one between two threads.

A waiting thread spins (the fast case: the other threads arrive within microseconds), then
yields its core (``sched_yield``) a bounded number of times, then sleeps in short naps
(``nanosleep``, :data:`NAP_NS`). On a machine with more runnable processes than cores a thread
that is late was descheduled, and a partner that kept spinning or yielding would hold a core
the late thread needs; the naps hand the core back to the scheduler until it has run.
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from .._numba import jit

__all__ = ["barrier", "cycles", "publish", "wait_for"]

_sched_yield = types.ExternalFunction("sched_yield", types.int32())
_nanosleep = types.ExternalFunction("nanosleep", types.int32(types.intp, types.intp))

#: Spins of a waiting thread before it starts to yield (a few microseconds).
SPINS = 4000
#: Yields of a waiting thread before it starts to nap.
YIELDS = 50
#: Length of one nap [ns].
NAP_NS = 50_000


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


@intrinsic
def cycles(typingctx):
    """The processor's cycle counter (``llvm.readcyclecounter``: a constant-rate clock on
    current x86 processors) as an int64; for the threads' shares of the work."""
    sig = types.int64()

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.IntType(64), [])
        fn = builder.module.declare_intrinsic("llvm.readcyclecounter", fnty=fnty)
        return builder.call(fn, [])

    return sig, codegen


@intrinsic
def _store_release(typingctx, ary, idx, val):
    """``ary[idx] = val`` (int64) as an atomic store with release ordering."""
    sig = types.void(ary, types.intp, types.int64)

    def codegen(context, builder, signature, args):
        ptr = _item_pointer(context, builder, signature.args[0], args[0], args[1])
        builder.store_atomic(args[2], ptr, "release", 8)
        return context.get_dummy_value()

    return sig, codegen


@jit
def _wait(sync, idx, target):
    """Wait until ``sync[idx]`` has reached ``target``: spin, then yield, then nap."""
    if _load_acquire(sync, idx) >= target:
        return
    nap = np.zeros(2, dtype=np.int64)  # struct timespec {tv_sec, tv_nsec}
    nap[1] = NAP_NS
    waits = 0
    while _load_acquire(sync, idx) < target:
        waits += 1
        if waits > SPINS + YIELDS:
            _nanosleep(nap.ctypes.data, 0)
        elif waits > SPINS:
            _sched_yield()


@jit
def publish(sync, idx, value):
    """Set the flag ``sync[idx]`` to ``value`` (which only grows): what this thread wrote
    before is visible to a thread that has seen the flag reach it (:func:`wait_for`)."""
    _store_release(sync, idx, value)


@jit
def wait_for(sync, idx, value):
    """Wait until the flag ``sync[idx]`` (:func:`publish`) has reached ``value``; waits as
    :func:`barrier` does."""
    _wait(sync, idx, value)


@jit
def barrier(sync, target):
    """Arrive at a barrier and wait until ``sync[0]`` has reached ``target``.

    ``sync`` is an int64 array shared by ``K`` threads, zero at the start; the ``b``-th
    barrier (``b`` = 1, 2, ...) of every thread passes ``target = K * b``. Waits by spinning,
    then yielding, then napping (module docstring).
    """
    _fetch_add(sync, 0, 1)
    _wait(sync, 0, target)
