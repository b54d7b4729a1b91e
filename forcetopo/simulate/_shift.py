"""Arrays seen from an offset along their last axis, so that a kernel written for disks
``0 .. n-1`` runs on the disks ``lo .. lo+n-1`` unchanged.

The threaded sweep (:func:`._kernels.thread_steps`) gives each thread a contiguous range of
disks. Its Gear pass calls the serial kernels themselves (one definition of each pass, the
same bits) on :func:`shifted` arrays: for a C-contiguous array ``a`` of shape
``(..., m)``, ``shifted(a, lo)[..., i]`` is ``a[..., i + lo]``. The result keeps the type
(C layout: the kernels run as compiled for the whole arrays, with their vector loops; a
sliced view ``a[..., lo:]`` is not contiguous, and Numba compiles them again for it with
strided indexing) and the shape of ``a``: only its elements with ``i < m - lo`` exist, and
a kernel given ``n <= m - lo`` reads and writes no others.
"""

from __future__ import annotations

from numba import types
from numba.core.imputils import impl_ret_borrowed
from numba.extending import intrinsic

__all__ = ["shifted"]


@intrinsic
def shifted(typingctx, ary, lo):
    """``ary`` (C-contiguous) seen from element ``lo`` of its last axis on: the same shape,
    its data pointer moved by ``lo`` elements (module docstring). Nopython code only."""
    if not (isinstance(ary, types.Array) and ary.layout == "C" and ary.ndim >= 1
            and isinstance(lo, types.Integer)):
        return None
    sig = ary(ary, lo)

    def codegen(context, builder, signature, args):
        aryty = signature.args[0]
        src = context.make_array(aryty)(context, builder, args[0])
        out = context.make_array(aryty)(context, builder)
        out.meminfo = src.meminfo
        out.parent = src.parent
        out.nitems = src.nitems
        out.itemsize = src.itemsize
        out.shape = src.shape
        out.strides = src.strides
        off = context.cast(builder, args[1], signature.args[1], types.intp)
        out.data = builder.gep(src.data, [off])
        return impl_ret_borrowed(context, builder, signature.return_type, out._getvalue())

    return sig, codegen
