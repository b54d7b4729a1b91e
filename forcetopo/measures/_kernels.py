"""Numba kernels of the contact-network measures.

Kernels take C-contiguous arrays and scalars only; :mod:`forcetopo.measures.network`
validates, sorts, allocates and wraps.
"""

from __future__ import annotations

import numpy as np

from .._numba import jit

__all__ = ["kruskal_descending", "kruskal_wrapping"]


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


@jit
def _find_lift(parent, lift_x, lift_y, x):
    """Root of ``x`` and the lift of ``x`` relative to it (whole periods), compressing the
    path so that each node on it points at the root."""
    root = x
    lx = 0
    ly = 0
    while parent[root] != root:
        lx += lift_x[root]
        ly += lift_y[root]
        root = parent[root]
    # second pass: point every node at the root with its total lift
    y = x
    ax = lx
    ay = ly
    while parent[y] != y:
        up = parent[y]
        nx = ax - lift_x[y]
        ny = ay - lift_y[y]
        parent[y] = root
        lift_x[y] = ax
        lift_y[y] = ay
        ax = nx
        ay = ny
        y = up
    return root, lx, ly


@jit
def kruskal_wrapping(n, ei, ej, ew, sx, sy):
    """Union the edges in the given (descending weight) order on a torus.

    Edge ``k`` joins ``ei[k]`` to the image of ``ej[k]`` shifted by ``(sx[k], sy[k])`` whole
    periods (the nearest image). Returns ``(crit_x, crit_y)``: the largest weight at which a
    cycle of edges winds around the torus with a nonzero x (y) winding, ``-inf`` if none
    does: a component *wraps* in x at thresholds below ``crit_x``.
    """
    parent = np.arange(n)
    size = np.ones(n, dtype=np.int64)
    lift_x = np.zeros(n, dtype=np.int64)
    lift_y = np.zeros(n, dtype=np.int64)
    crit_x = -np.inf
    crit_y = -np.inf
    for k in range(ei.shape[0]):
        a, ax, ay = _find_lift(parent, lift_x, lift_y, ei[k])
        b, bx, by = _find_lift(parent, lift_x, lift_y, ej[k])
        # lift ej must have, seen from a's root
        wx = ax + sx[k]
        wy = ay + sy[k]
        if a == b:
            if wx != bx and ew[k] > crit_x:
                crit_x = ew[k]
            if wy != by and ew[k] > crit_y:
                crit_y = ew[k]
            continue
        ox = wx - bx  # b's root relative to a's root
        oy = wy - by
        if size[a] < size[b]:
            parent[a] = b
            lift_x[a] = -ox
            lift_y[a] = -oy
            size[b] += size[a]
        else:
            parent[b] = a
            lift_x[b] = ox
            lift_y[b] = oy
            size[a] += size[b]
    return crit_x, crit_y
