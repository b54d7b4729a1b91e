"""Numba kernels for the cubical homology of periodic images (the flat torus).

An ``(H, W)`` image is the torus made of ``H x W`` closed unit squares, row ``H - 1`` glued
to row 0 and column ``W - 1`` to column 0 (GUDHI's ``PeriodicCubicalComplex`` with both
dimensions periodic). Kernels take C-contiguous arrays and scalars only;
:mod:`forcetopo.homology.torus` validates, allocates and wraps. Pixel ``p = row * W + col``.

* Foreground (8-connected through the seams) is joined in decreasing value by a union-find
  that also keeps each pixel's *lift*: which copy of the image it lies in when the component
  is unrolled onto the plane, in whole periods ``(rows, cols)``. A join between two pixels
  of one component whose lifts disagree closes a loop that winds around the torus by the
  difference; the span of these winding vectors (rank 0, 1 or 2) is the image of the
  foreground's H1 in the torus's H1.
* Background (4-connected through the seams) is joined in increasing value by a plain
  union-find: its components give the loops that bound on the torus (Lefschetz duality:
  ``k`` background components, ``k - 1`` such loops); their persistence pairs are the
  plane's (:func:`forcetopo.homology._kernels.pixel_hole_pairs`) with the neighbours across
  the seams and no outside.

Union-find forests store ``parent[x] >= 0`` for a child and ``parent[root] = -size``.
"""

from __future__ import annotations

import numpy as np

from .._numba import jit, jit_inline
from ._kernels import _background_neighbour, _background_pairs, _find

__all__ = ["torus_component_pairs", "torus_hole_pairs", "torus_background_counts"]


@jit_inline
def _across_seam(x, size):
    """A row or column ``x`` in ``-1..size`` taken into ``0..size - 1`` across the seam, and
    the whole periods crossed (-1, 0 or 1)."""
    if x < 0:
        return x + size, -1
    if x >= size:
        return x - size, 1
    return x, 0


@jit
def _find_lift(parent, lift_r, lift_c, stack, x):
    """Root of ``x`` and the lift of ``x`` relative to it; compresses the path (each node
    on it then points at the root with its lift relative to the root)."""
    depth = 0
    while parent[x] >= 0:
        stack[depth] = x
        depth += 1
        x = parent[x]
    root = x
    # walk back from the node nearest the root: accumulate lifts to the root
    acc_r = 0
    acc_c = 0
    for k in range(depth - 1, -1, -1):
        y = stack[k]
        acc_r += lift_r[y]
        acc_c += lift_c[y]
        lift_r[y] = acc_r
        lift_c[y] = acc_c
        parent[y] = root
    if depth == 0:
        return root, 0, 0
    y = stack[0]
    return root, lift_r[y], lift_c[y]


@jit
def torus_component_pairs(values, height, width, order, births, deaths, wrap_births):
    """Persistence pairs of the foreground components and the winding levels of a torus.

    ``order`` lists the pixels by decreasing value. Each pixel is added and joined to its
    eight neighbours across the seams (each direction separately: in a torus 1 or 2 pixels
    high two directions may reach the same pixel through different seams). Components merge
    by the elder rule (the younger, lower-born one dies at the value of the joining pixel;
    zero-length pairs are skipped). ``wrap_births`` (2,) receives the values at which the
    span of the winding vectors reaches rank 1 and rank 2 (every image reaches rank 2 when
    its last pixel is added). Returns the number of pairs written to ``births``/``deaths``.
    """
    n = height * width
    parent = np.empty(n, dtype=np.int32)  # (at most 2**31 - 2 pixels)
    lift_r = np.zeros(n, dtype=np.int32)
    lift_c = np.zeros(n, dtype=np.int32)
    highest = np.empty(n, dtype=np.float64)
    stack = np.empty(n, dtype=np.int32)
    added = np.zeros(n, dtype=np.bool_)
    rank = 0
    base_r = 0
    base_c = 0
    n_pairs = 0
    for s in range(n):
        p = order[s]
        v = values[p]
        row = p // width
        col = p - row * width
        parent[p] = -1
        lift_r[p] = 0
        lift_c[p] = 0
        highest[p] = v
        added[p] = True
        # p's root and lift, kept up to date across the joins below
        ra = p
        pr = 0
        pc = 0
        for dr in range(-1, 2):
            for dc in range(-1, 2):
                if dr == 0 and dc == 0:
                    continue
                rr, shift_r = _across_seam(row + dr, height)
                cc, shift_c = _across_seam(col + dc, width)
                q = rr * width + cc
                if not added[q]:
                    continue
                rb, qr, qc = _find_lift(parent, lift_r, lift_c, stack, q)
                # the lift q must have, seen from p's root: lift(p) + shift
                want_r = pr + shift_r
                want_c = pc + shift_c
                if ra == rb:
                    wr = want_r - qr
                    wc = want_c - qc
                    if (wr != 0 or wc != 0) and rank < 2:
                        if rank == 0:
                            base_r = wr
                            base_c = wc
                            rank = 1
                            wrap_births[0] = v
                        elif base_r * wc - base_c * wr != 0:
                            rank = 2
                            wrap_births[1] = v
                    continue
                # rb's lift relative to ra so that q lands on want
                off_r = want_r - qr
                off_c = want_c - qc
                if highest[ra] >= highest[rb]:
                    young = rb
                    old = ra
                else:
                    young = ra
                    old = rb
                if highest[young] > v:
                    births[n_pairs] = highest[young]
                    deaths[n_pairs] = v
                    n_pairs += 1
                top = highest[old]
                size = parent[ra] + parent[rb]
                if parent[ra] > parent[rb]:  # ra smaller: hang it under rb
                    parent[ra] = rb
                    lift_r[ra] = -off_r
                    lift_c[ra] = -off_c
                    parent[rb] = size
                    highest[rb] = top
                    # p seen from its new root rb
                    pr -= off_r
                    pc -= off_c
                    ra = rb
                else:
                    parent[rb] = ra
                    lift_r[rb] = off_r
                    lift_c[rb] = off_c
                    parent[ra] = size
                    highest[ra] = top
    return n_pairs


@jit
def torus_hole_pairs(values, height, width, order, births, deaths):
    """Persistence pairs of the loops that bound on the torus, from the background.

    ``order`` lists the pixels by increasing value. Background pixels are added and joined
    to their four neighbours across the seams; there is no outside. When two background
    components meet at the value ``v`` of the joining pixel, the younger one (the higher
    lowest value ``m``) gives the pair ``(v, m)``: the loop around it closes below ``v`` and
    is filled when its last pixel, at ``m``, turns foreground. The oldest component never
    dies and gives no loop. Zero-length pairs are skipped. Returns the number of pairs.
    """
    return _background_pairs(values, height, width, order, births, deaths, True)


@jit
def torus_background_counts(values, height, width, order, thresholds, min_area, n_all,
                            n_large):
    """Background components of a torus at each threshold, all and those of at least
    ``min_area`` pixels.

    ``order`` lists the pixels by increasing value, ``thresholds`` is strictly increasing.
    At threshold index ``k`` the background is the pixels with value ``<= thresholds[k]``,
    4-connected across the seams. ``n_all[k]`` and ``n_large[k]`` receive the numbers of
    components and of components with at least ``min_area`` pixels.
    """
    n = height * width
    parent = np.empty(n, dtype=np.int32)
    added = np.zeros(n, dtype=np.bool_)
    count = 0
    large = 0
    s = 0
    for k in range(thresholds.shape[0]):
        t = thresholds[k]
        while s < n and values[order[s]] <= t:
            p = order[s]
            s += 1
            row = p // width
            col = p - row * width
            parent[p] = -1
            added[p] = True
            count += 1
            if min_area <= 1:
                large += 1
            for d in range(4):
                q = _background_neighbour(p, row, col, d + 1, height, width, True)
                if not added[q]:
                    continue
                ra = _find(parent, p)
                rb = _find(parent, q)
                if ra == rb:
                    continue
                sa = -parent[ra]
                sb = -parent[rb]
                if sa >= min_area:
                    large -= 1
                if sb >= min_area:
                    large -= 1
                if sa + sb >= min_area:
                    large += 1
                count -= 1
                if sa < sb:
                    parent[ra] = rb
                    parent[rb] = -(sa + sb)
                else:
                    parent[rb] = ra
                    parent[ra] = -(sa + sb)
        n_all[k] = count
        n_large[k] = large
