"""The one place that sets Numba's JIT options for forcetopo.

Every kernel is compiled with ``cache=True`` (compiled code is stored next to the source in
``__pycache__``; set ``NUMBA_CACHE_DIR`` to move it) and without ``fastmath``: DEM runs must be
bit-reproducible so that a resumed run equals an uninterrupted one.
"""

from __future__ import annotations

import numba

__all__ = ["jit", "jit_inline", "jit_parallel"]

#: Serial kernel decorator (no fastmath, cached).
jit = numba.njit(cache=True, fastmath=False, nogil=True)

#: A small kernel that Numba inlines into its callers' code (``inline="always"``) before
#: they are typed and optimized, so that flags passed as constants prune its branches and
#: the loops that call it stay vector loops. Inlining changes no result: without fastmath
#: no operation is reordered or fused, inlined or not. Give such functions numbers, not
#: arrays: a call that passes arrays counts their references (atomic operations) even when
#: inlined, which in a per-value function costs more than its work. Numba's cache does not
#: see an edit of an inlined function in the kernels that inline it: delete their cache then.
jit_inline = numba.njit(cache=True, fastmath=False, nogil=True, inline="always")


def jit_parallel(func):
    """Decorate a kernel that may use ``numba.prange`` (only where results do not depend on
    the thread count)."""
    return numba.njit(cache=True, fastmath=False, nogil=True, parallel=True)(func)
