"""Numba kernels of the contact-network measures.

Kernels take C-contiguous arrays and scalars only; :mod:`forcetopo.measures.network`
validates, sorts, allocates and wraps.
"""

from __future__ import annotations

import numpy as np

from .._numba import jit

__all__ = ["kruskal_descending"]


@jit
def _find(parent, x):
    while parent[x] != x:
        parent[x] = parent[parent[x]]  # path halving
        x = parent[x]
    return x


@jit
def kruskal_descending(n, ei, ej, ew, values, walls, union_w):
    """Union the edges in the given (descending weight) order.

    ``n`` nodes with ``values`` (the node's own level) and wall bits ``walls`` (1 left,
    2 right, 4 bottom, 8 top); edges ``(ei[k], ej[k])`` of weight ``ew[k]``, sorted by
    descending weight. Writes the weight of each successful union into ``union_w[:count]``
    and returns ``(count, crit_x, crit_y)``: the largest level at which a component holds
    both a left- and a right-wall (bottom- and top-wall) particle, ``-inf`` if none does.
    """
    parent = np.arange(n)
    size = np.ones(n, dtype=np.int64)
    bits = walls.copy()
    crit_x = -np.inf
    crit_y = -np.inf
    for i in range(n):  # a lone particle touching two opposite walls
        if (bits[i] & 3) == 3 and values[i] > crit_x:
            crit_x = values[i]
        if (bits[i] & 12) == 12 and values[i] > crit_y:
            crit_y = values[i]
    count = 0
    for k in range(ei.shape[0]):
        a = _find(parent, ei[k])
        b = _find(parent, ej[k])
        if a == b:
            continue
        if size[a] < size[b]:
            a, b = b, a
        parent[b] = a
        size[a] += size[b]
        bits[a] |= bits[b]
        union_w[count] = ew[k]
        count += 1
        if (bits[a] & 3) == 3 and ew[k] > crit_x:
            crit_x = ew[k]
        if (bits[a] & 12) == 12 and ew[k] > crit_y:
            crit_y = ew[k]
    return count, crit_x, crit_y
