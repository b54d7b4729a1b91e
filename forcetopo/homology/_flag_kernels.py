"""Numba kernels for the flag (clique) complex of a weighted graph and its persistence.

Kernels take C-contiguous arrays and scalars only; :mod:`forcetopo.homology.interaction`
validates, allocates and wraps.

Conventions shared by every kernel:

* Edges are ``(a, b)`` with ``a < b``, numbered ``0..E-1``; ``rank[e]`` is the edge's position
  in the filtration (decreasing value, ties by number), so a *later* edge has a larger rank
  and a lower (or equal) value.
* Adjacency is CSR: the neighbours of vertex ``v`` are ``nbr[start[v]:start[v + 1]]``, sorted
  increasingly, with the connecting edge in ``nbr_edge`` at the same positions.
* A triangle enters with its latest edge; its boundary column holds the ranks of its edges,
  sorted decreasingly, so the column's pivot (its latest edge) is entry 0.
"""

from __future__ import annotations

import numpy as np

from .._numba import jit
from ._kernels import _find_label as _root

__all__ = ["triangles", "vertex_pairs", "loop_pairs"]


@jit
def _find_in(nbr, lo, hi, x):
    """Position of ``x`` in the sorted ``nbr[lo:hi]``, or -1."""
    end = hi
    while lo < hi:
        mid = (lo + hi) // 2
        if nbr[mid] < x:
            lo = mid + 1
        else:
            hi = mid
    if lo < end and nbr[lo] == x:
        return lo
    return -1


@jit
def triangles(edge_a, edge_b, start, nbr, nbr_edge, fill, tri_vertices, tri_edges):
    """Number of triangles (3-cliques), each counted once; with ``fill`` also their vertices
    ``(a, b, c)``, ``a < b < c``, and edges ``(ab, ac, bc)`` (call once without ``fill`` to
    size the outputs)."""
    k = 0
    for e in range(edge_a.size):
        a = edge_a[e]
        b = edge_b[e]
        for p in range(start[a], start[a + 1]):
            c = nbr[p]
            if c <= b:
                continue
            q = _find_in(nbr, start[b], start[b + 1], c)
            if q >= 0:
                if fill:
                    tri_vertices[k, 0] = a
                    tri_vertices[k, 1] = b
                    tri_vertices[k, 2] = c
                    tri_edges[k, 0] = e
                    tri_edges[k, 1] = nbr_edge[p]
                    tri_edges[k, 2] = nbr_edge[q]
                k += 1
    return k


@jit
def vertex_pairs(n_vertices, edge_a, edge_b, edge_value, order, vertex_value, positive,
                 births, deaths, essential):
    """0-dimensional pairs of the superlevel filtration (union-find, elder rule).

    Edges are taken in ``order`` (decreasing value). A component is born at its largest
    vertex value; when two merge at edge value ``f`` the one born lower dies at ``f``.
    ``positive[e]`` is set for the edges that close a cycle. ``essential[v]`` is set for the
    vertex whose birth is that of a component still alive at the end (one per connected
    component of the whole graph, counting only vertices that have an edge).

    Returns the number of finite pairs written to ``births`` / ``deaths`` (zero
    persistence included; the wrapper drops them).
    """
    parent = np.arange(n_vertices)
    top = np.empty(n_vertices, dtype=np.int64)  # vertex holding the component's birth
    for v in range(n_vertices):
        top[v] = v
    k = 0
    for idx in range(order.size):
        e = order[idx]
        ra = _root(parent, edge_a[e])
        rb = _root(parent, edge_b[e])
        if ra == rb:
            positive[e] = True
            continue
        ta = top[ra]
        tb = top[rb]
        # elder rule: the higher birth survives (ties: the lower vertex number)
        if vertex_value[ta] > vertex_value[tb] or (vertex_value[ta] == vertex_value[tb]
                                                   and ta < tb):
            young = tb
            old = ta
        else:
            young = ta
            old = tb
        births[k] = vertex_value[young]
        deaths[k] = edge_value[e]
        k += 1
        parent[rb] = ra
        top[ra] = old
    for v in range(n_vertices):
        if parent[v] == v:
            essential[top[v]] = True
    return k


@jit
def _symmetric_difference(x, nx, y, ny, out):
    """``x[:nx] XOR y[:ny]`` of two decreasingly sorted arrays into ``out``; its length."""
    i = 0
    j = 0
    k = 0
    while i < nx and j < ny:
        if x[i] > y[j]:
            out[k] = x[i]
            i += 1
            k += 1
        elif x[i] < y[j]:
            out[k] = y[j]
            j += 1
            k += 1
        else:
            i += 1
            j += 1
    while i < nx:
        out[k] = x[i]
        i += 1
        k += 1
    while j < ny:
        out[k] = y[j]
        j += 1
        k += 1
    return k


@jit
def loop_pairs(columns, column_length, order, triangle_value, rank_value, n_ranks, births,
               deaths, paired):
    """1-dimensional pairs: reduce the triangles' boundary columns in filtration order.

    ``columns[t, :column_length[t]]`` are triangle ``t``'s edge ranks, decreasing, with the
    edges that do not close a cycle already removed (rows of edges that kill a component are
    never pivots and can be dropped without changing the pairs: Chen & Kerber's compression).
    ``order`` is the triangles' filtration order, ``triangle_value[t]`` the value at which
    triangle ``t`` enters (its lowest edge) and ``rank_value[r]`` the value of the edge of
    rank ``r``. A column whose pivot is already taken is added to the column owning it until
    its pivot is free (then edge ``pivot`` and the triangle are paired: born at the edge's
    value, dead at the triangle's) or it is empty. ``paired[r]`` is set for paired edges.

    Returns the number of pairs (zero persistence included).
    """
    n_tri = order.size
    owner = np.full(n_ranks, -1, dtype=np.int64)   # reduced column owning each pivot rank
    store_start = np.empty(n_tri + 1, dtype=np.int64)
    store_len = np.zeros(n_tri, dtype=np.int64)
    capacity = 4 * n_tri + 16
    store = np.empty(capacity, dtype=np.int64)
    used = 0
    work = np.empty(16, dtype=np.int64)
    scratch = np.empty(16, dtype=np.int64)
    k = 0
    for idx in range(n_tri):
        t = order[idx]
        n = column_length[t]
        if n == 0:
            continue
        if work.size < n:
            work = np.empty(2 * n, dtype=np.int64)
        for m in range(n):
            work[m] = columns[t, m]
        death = triangle_value[t]
        while n > 0 and owner[work[0]] >= 0:
            c = owner[work[0]]
            s = store_start[c]
            ln = store_len[c]
            if scratch.size < n + ln:
                scratch = np.empty(2 * (n + ln), dtype=np.int64)
            n = _symmetric_difference(work, n, store[s:s + ln], ln, scratch)
            work, scratch = scratch, work
        if n == 0:
            continue
        pivot = work[0]
        owner[pivot] = idx
        if used + n > capacity:
            capacity = 2 * (used + n)
            bigger = np.empty(capacity, dtype=np.int64)
            bigger[:used] = store[:used]
            store = bigger
        store_start[idx] = used
        store_len[idx] = n
        store[used:used + n] = work[:n]
        used += n
        paired[pivot] = True
        births[k] = rank_value[pivot]
        deaths[k] = death
        k += 1
    return k
