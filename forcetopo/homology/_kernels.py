"""Numba kernels for cubical homology of 2D images (closed-pixel convention).

Kernels take C-contiguous arrays and scalars only; :mod:`forcetopo.homology.curves` and
:mod:`forcetopo.homology.persistence` validate, allocate and wrap.

Conventions shared by every kernel:

* An image of shape ``(H, W)`` is handled flattened, pixel ``p = row * W + col``.
* A *level* array ``levels`` holds, for each pixel, the number of thresholds strictly below the
  pixel's value (``np.searchsorted(thresholds, value, side="left")``), so the pixel is
  foreground at threshold index ``k`` exactly when ``levels[p] > k`` and background when
  ``levels[p] <= k``.
* Union-find forests store ``parent[x] >= 0`` for a child and ``parent[root] = -size`` for a
  root (union by size, path halving).  Background forests have one extra node, index
  ``H * W``, standing for the outside of the image (the one-pixel background frame).
"""

from __future__ import annotations

import numpy as np

from .._numba import jit

__all__ = [
    "image_levels",
    "bucket_order",
    "euler_histograms",
    "background_holes_by_level",
    "component_pairs",
    "hole_pairs",
]


@jit
def image_levels(values, thresholds, levels):
    """Write into ``levels`` the number of ``thresholds`` strictly below each value.

    ``values`` is a 1-D array (any real dtype), ``thresholds`` a strictly increasing 1-D
    float64 array with at least one element, ``levels`` a 1-D integer array as long as
    ``values``.  Equal to ``np.searchsorted(thresholds, values, side="left")`` without the
    int64 temporary.
    """
    n_thr = thresholds.shape[0]
    lo_t = thresholds[0]
    hi_t = thresholds[n_thr - 1]
    for i in range(values.shape[0]):
        v = values[i]
        if v <= lo_t:
            levels[i] = 0
        elif v > hi_t:
            levels[i] = n_thr
        else:
            # invariant: thresholds[lo] < v <= thresholds[hi]
            lo = 0
            hi = n_thr - 1
            while hi - lo > 1:
                mid = (lo + hi) >> 1
                if thresholds[mid] < v:
                    lo = mid
                else:
                    hi = mid
            levels[i] = hi


@jit
def bucket_order(levels, n_levels, order, starts):
    """Counting sort of pixel indices by level, stable (raster order inside a level).

    ``order`` (int32, one per pixel) receives the pixel indices sorted by level, ``starts``
    (int64, ``n_levels + 2``) the bucket boundaries: pixels of level ``l`` are
    ``order[starts[l]:starts[l + 1]]``.
    """
    for l in range(n_levels + 2):
        starts[l] = 0
    for i in range(levels.shape[0]):
        starts[levels[i] + 1] += 1
    for l in range(1, n_levels + 2):
        starts[l] += starts[l - 1]
    fill = starts[:-1].copy()
    for i in range(levels.shape[0]):
        l = levels[i]
        order[fill[l]] = i
        fill[l] += 1


@jit
def euler_histograms(levels, height, width, n_levels, hist):
    """Histogram the entry levels of the cells of the closed-pixel cubical complex.

    A cell (vertex, edge, pixel) is present at threshold index ``k`` when the largest level
    of its adjacent pixels exceeds ``k``.  ``hist`` (int64, ``n_levels + 1``) receives
    ``#vertices - #edges + #pixels`` per entry level, so the Euler characteristic at threshold
    index ``k`` is ``hist[k + 1:].sum()``.
    """
    for l in range(n_levels + 1):
        hist[l] = 0
    for i in range(height + 1):
        for j in range(width + 1):
            # the four pixels around vertex (i, j): (i-1, j-1), (i-1, j), (i, j-1), (i, j)
            up_left = 0
            up = 0
            left = 0
            here = 0
            if i > 0:
                if j > 0:
                    up_left = levels[(i - 1) * width + j - 1]
                if j < width:
                    up = levels[(i - 1) * width + j]
            if i < height:
                if j > 0:
                    left = levels[i * width + j - 1]
                if j < width:
                    here = levels[i * width + j]
            vertex = max(max(up_left, up), max(left, here))
            hist[vertex] += 1
            if j < width:  # horizontal edge between (i-1, j) and (i, j)
                hist[max(up, here)] -= 1
            if i < height:  # vertical edge between (i, j-1) and (i, j)
                hist[max(left, here)] -= 1
            if i < height and j < width:
                hist[here] += 1


@jit
def _find(parent, x):
    while parent[x] >= 0:
        up = parent[x]
        if parent[up] >= 0:
            parent[x] = parent[up]
        x = parent[x]
    return x


@jit
def _merge_background(parent, a, b, outside, min_area):
    """Union of the background components of ``a`` and ``b``.

    Returns ``(enclosed_lost, counted_lost)``: how many enclosed components (holes) and how
    many holes of at least ``min_area`` pixels disappear (each 0, 1 or -1 for a gain).
    """
    ra = _find(parent, a)
    rb = _find(parent, b)
    if ra == rb:
        return 0, 0
    if rb == outside:
        ra, rb = rb, ra
    if ra == outside:
        # rb leaks to the outside: it stops being a hole
        size_b = -parent[rb]
        parent[rb] = outside
        return 1, 1 if size_b >= min_area else 0
    size_a = -parent[ra]
    size_b = -parent[rb]
    size = size_a + size_b
    counted = (1 if size_a >= min_area else 0) + (1 if size_b >= min_area else 0)
    counted -= 1 if size >= min_area else 0
    if size_a < size_b:
        ra, rb = rb, ra
    parent[rb] = ra
    parent[ra] = -size
    return 1, counted


@jit
def background_holes_by_level(levels, height, width, n_levels, order, starts, min_area,
                              parent, holes_raw, holes_counted):
    """Holes at every threshold index by union-find over background pixels.

    Background pixels are added in increasing level (threshold index ``k`` from 0 up, raster
    order inside a level) and joined to their already-added 4-neighbours; border pixels are
    joined to the outside node.  After level ``k``: ``holes_raw[k]`` is the number of
    background components not joined to the outside, ``holes_counted[k]`` those with at least
    ``min_area`` pixels.  ``parent`` is int32 scratch of length ``height * width + 1``.
    """
    outside = height * width
    parent[outside] = -1
    n_holes = 0
    n_counted = 0
    for k in range(n_levels):
        for s in range(starts[k], starts[k + 1]):
            p = order[s]
            row = p // width
            col = p - row * width
            parent[p] = -1
            n_holes += 1
            if min_area <= 1:
                n_counted += 1
            if row == 0 or col == 0 or row == height - 1 or col == width - 1:
                lost, lost_counted = _merge_background(parent, p, outside, outside, min_area)
                n_holes -= lost
                n_counted -= lost_counted
            # neighbours before p in raster order are already added when their level <= k;
            # neighbours after p only when their level < k
            if row > 0 and levels[p - width] <= k:
                lost, lost_counted = _merge_background(parent, p, p - width, outside, min_area)
                n_holes -= lost
                n_counted -= lost_counted
            if col > 0 and levels[p - 1] <= k:
                lost, lost_counted = _merge_background(parent, p, p - 1, outside, min_area)
                n_holes -= lost
                n_counted -= lost_counted
            if col < width - 1 and levels[p + 1] < k:
                lost, lost_counted = _merge_background(parent, p, p + 1, outside, min_area)
                n_holes -= lost
                n_counted -= lost_counted
            if row < height - 1 and levels[p + width] < k:
                lost, lost_counted = _merge_background(parent, p, p + width, outside, min_area)
                n_holes -= lost
                n_counted -= lost_counted
        holes_raw[k] = n_holes
        holes_counted[k] = n_counted


@jit
def component_pairs(values, height, width, order, births, deaths):
    """Persistence pairs of 8-connected foreground components of the superlevel filtration.

    ``order`` lists the pixels by decreasing value.  Components are born at their highest
    pixel and die (elder rule: the one with the lower birth) when merging into another, at the
    value of the merging pixel.  Zero-length pairs are skipped; the last component is
    essential (death ``-inf``).  ``births``/``deaths`` (float64, one per pixel) receive the
    pairs; returns their number.
    """
    n = height * width
    parent = np.empty(n, dtype=np.int32)
    oldest = np.empty(n, dtype=np.int32)  # at a root: pixel with the highest value
    added = np.zeros(n, dtype=np.bool_)
    n_pairs = 0
    for s in range(n):
        p = order[s]
        v = values[p]
        row = p // width
        col = p - row * width
        parent[p] = -1
        oldest[p] = p
        added[p] = True
        for dr in range(-1, 2):
            r = row + dr
            if r < 0 or r >= height:
                continue
            for dc in range(-1, 2):
                c = col + dc
                if c < 0 or c >= width or (dr == 0 and dc == 0):
                    continue
                q = r * width + c
                if not added[q]:
                    continue
                ra = _find(parent, p)
                rb = _find(parent, q)
                if ra == rb:
                    continue
                # the younger component (lower birth value) dies at v
                if values[oldest[ra]] < values[oldest[rb]]:
                    young = ra
                    old = rb
                else:
                    young = rb
                    old = ra
                birth = values[oldest[young]]
                if birth > v:
                    births[n_pairs] = birth
                    deaths[n_pairs] = v
                    n_pairs += 1
                keep = oldest[old]
                size = parent[ra] + parent[rb]
                if parent[ra] > parent[rb]:  # ra smaller
                    ra, rb = rb, ra
                parent[rb] = ra
                parent[ra] = size
                oldest[ra] = keep
    # the single remaining component
    births[n_pairs] = values[order[0]]
    deaths[n_pairs] = -np.inf
    n_pairs += 1
    return n_pairs


@jit
def hole_pairs(values, height, width, order, births, deaths):
    """Persistence pairs of holes of the superlevel filtration, by duality.

    ``order`` lists the pixels by increasing value.  Background pixels (value <= t) are added
    and joined to their 4-neighbours and, on the border, to the outside node, which is older
    than every component.  A background component not reaching the outside is a hole; it is
    born (in the superlevel filtration) at the value of the pixel that joins it to an older
    component and dies at its own lowest value.  Zero-length pairs are skipped.  Returns the
    number of pairs written to ``births``/``deaths``.
    """
    n = height * width
    outside = n
    parent = np.empty(n + 1, dtype=np.int32)
    lowest = np.empty(n + 1, dtype=np.float64)  # at a root: lowest value of the component
    added = np.zeros(n, dtype=np.bool_)
    parent[outside] = -(n + 1)
    lowest[outside] = -np.inf
    n_pairs = 0
    for s in range(n):
        p = order[s]
        v = values[p]
        row = p // width
        col = p - row * width
        parent[p] = -1
        lowest[p] = v
        added[p] = True
        on_border = row == 0 or col == 0 or row == height - 1 or col == width - 1
        for t in range(5):
            if t == 0:
                if not on_border:
                    continue
                q = outside
            elif t == 1:
                if row == 0:
                    continue
                q = p - width
            elif t == 2:
                if col == 0:
                    continue
                q = p - 1
            elif t == 3:
                if col == width - 1:
                    continue
                q = p + 1
            else:
                if row == height - 1:
                    continue
                q = p + width
            if q != outside and not added[q]:
                continue
            ra = _find(parent, p)
            rb = _find(parent, q)
            if ra == rb:
                continue
            if lowest[ra] > lowest[rb]:
                young = ra
                old = rb
            else:
                young = rb
                old = ra
            death = lowest[young]
            if death < v:
                births[n_pairs] = v
                deaths[n_pairs] = death
                n_pairs += 1
            keep = lowest[old]
            size = parent[ra] + parent[rb]
            if old == outside:
                parent[young] = outside
                parent[outside] = size
            else:
                if parent[ra] > parent[rb]:
                    ra, rb = rb, ra
                parent[rb] = ra
                parent[ra] = size
                lowest[ra] = keep
    return n_pairs
