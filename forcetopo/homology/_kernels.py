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
  root (union by size, path halving).  Background forests have one extra node, after the
  pixels or runs, standing for the outside of the image (the one-pixel background frame).
* Betti curves work on *runs*, maximal horizontal segments of pixels of equal level: force
  images are made of plateaus (one value per disk), so there are several times fewer runs
  than pixels.
"""

from __future__ import annotations

import numpy as np

from .._numba import jit

__all__ = [
    "scan_levels",
    "build_runs",
    "bucket_order",
    "background_holes_by_level",
    "component_pairs",
    "hole_pairs",
]


@jit
def _level_of(value, thresholds):
    """Number of ``thresholds`` (sorted, strictly increasing) strictly below ``value``."""
    n_thr = thresholds.shape[0]
    if value <= thresholds[0]:
        return 0
    if value > thresholds[n_thr - 1]:
        return n_thr
    # invariant: thresholds[lo] < value <= thresholds[hi]
    lo = 0
    hi = n_thr - 1
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if thresholds[mid] < value:
            lo = mid
        else:
            hi = mid
    return hi


@jit
def _euler_row(row, width, hist_e, hist_f):
    """Vertical edges and pixels of one image row (``row`` holds its levels)."""
    hist_e[row[0]] += 1
    for j in range(1, width):
        hist_e[max(row[j - 1], row[j])] += 1
    hist_e[row[width - 1]] += 1
    for j in range(width):
        hist_f[row[j]] += 1


@jit
def _euler_boundary(up, down, width, hist_v, hist_e):
    """Vertices and horizontal edges on the line between two rows of levels (a row of
    zeros stands for the outside)."""
    prev = max(up[0], down[0])
    hist_e[prev] += 1
    hist_v[prev] += 1
    for j in range(1, width):
        col = max(up[j], down[j])
        hist_e[col] += 1
        hist_v[max(prev, col)] += 1
        prev = col
    hist_v[prev] += 1


@jit
def scan_levels(values, thresholds, height, width, levels, hist_v, hist_e, hist_f):
    """Levels of every pixel, cell histograms of the closed-pixel complex, number of runs.

    ``values`` (any real dtype, ``height * width``) are compared with the strictly
    increasing float64 ``thresholds``; ``levels`` receives, per pixel, the number of
    thresholds strictly below its value (``np.searchsorted(..., side="left")``).  A cell
    (vertex, edge, pixel) is present at threshold index ``k`` when the largest level of its
    adjacent pixels exceeds ``k``; ``hist_v``, ``hist_e``, ``hist_f`` (int64,
    ``len(thresholds) + 1``) receive the numbers of vertices, edges and pixels per entry
    level, so the Euler characteristic at threshold index ``k`` is
    ``(hist_v - hist_e + hist_f)[k + 1:].sum()``.  Returns the number of runs (maximal
    horizontal segments of equal level).
    """
    for l in range(hist_v.shape[0]):
        hist_v[l] = 0
        hist_e[l] = 0
        hist_f[l] = 0
    outside = np.zeros(width, dtype=levels.dtype)
    last_value = values[0]
    last_level = _level_of(last_value, thresholds)
    n_runs = 0
    for i in range(height):
        base = i * width
        for j in range(width):
            v = values[base + j]
            if v != last_value:  # plateaus: most pixels repeat their neighbour's value
                last_value = v
                last_level = _level_of(v, thresholds)
            levels[base + j] = last_level
        row = levels[base:base + width]
        n_runs += 1
        for j in range(1, width):
            if row[j] != row[j - 1]:
                n_runs += 1
        _euler_row(row, width, hist_e, hist_f)
        if i == 0:
            _euler_boundary(outside, row, width, hist_v, hist_e)
        else:
            _euler_boundary(levels[base - width:base], row, width, hist_v, hist_e)
    _euler_boundary(levels[(height - 1) * width:height * width], outside, width, hist_v,
                    hist_e)
    return n_runs


@jit
def build_runs(levels, height, width, run_start, run_level, row_first, up_first, down_first):
    """Split every row into runs (maximal segments of equal level) and link adjacent rows.

    Run ``u`` covers pixels ``run_start[u]:run_start[u + 1]`` (``run_start`` has one extra
    element, ``height * width``) and has level ``run_level[u]``; the runs of row ``i`` are
    ``row_first[i]:row_first[i + 1]``.  ``up_first[u]`` (``down_first[u]``) is the first run
    of the row above (below) that ends at or after the column where ``u`` starts, -1 on the
    first (last) row; the runs 4-adjacent to ``u`` in that row follow it while they start at
    or before the column where ``u`` ends.
    """
    u = 0
    for i in range(height):
        base = i * width
        row_first[i] = u
        run_start[u] = base
        run_level[u] = levels[base]
        u += 1
        for j in range(1, width):
            if levels[base + j] != levels[base + j - 1]:
                run_start[u] = base + j
                run_level[u] = levels[base + j]
                u += 1
    row_first[height] = u
    run_start[u] = height * width
    for u in range(row_first[1] if height > 0 else 0):
        up_first[u] = -1
    for u in range(row_first[height - 1], row_first[height]):
        down_first[u] = -1
    for i in range(1, height):
        above = (i - 1) * width
        here = i * width
        # runs of row i against row i - 1
        v = row_first[i - 1]
        for u in range(row_first[i], row_first[i + 1]):
            start_col = run_start[u] - here
            while run_start[v + 1] - 1 - above < start_col:
                v += 1
            up_first[u] = v
        # runs of row i - 1 against row i
        u = row_first[i]
        for v in range(row_first[i - 1], row_first[i]):
            start_col = run_start[v] - above
            while run_start[u + 1] - 1 - here < start_col:
                u += 1
            down_first[v] = u


@jit
def bucket_order(levels, n_levels, order, starts):
    """Counting sort of indices by level, stable (increasing index inside a level).

    ``order`` (int32, as long as ``levels``) receives the indices sorted by level, ``starts``
    (int64, ``n_levels + 2``) the bucket boundaries: indices of level ``l`` are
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
def background_holes_by_level(height, width, n_levels, run_start, run_level, row_first,
                              up_first, down_first, order, starts, min_area, parent,
                              holes_raw, holes_counted):
    """Holes at every threshold index by union-find over background runs.

    Runs (see :func:`build_runs`) enter the background in increasing level (threshold index
    ``k`` from 0 up, raster order inside a level, ``order``/``starts`` from
    :func:`bucket_order` on ``run_level``) and are joined to the already-added runs they are
    4-adjacent to; runs on the border are joined to the outside node.  After level ``k``:
    ``holes_raw[k]`` is the number of background components not joined to the outside,
    ``holes_counted[k]`` those with at least ``min_area`` pixels.  ``parent`` is int32
    scratch with one element per run plus one for the outside.
    """
    n_runs = run_level.shape[0]
    outside = n_runs
    parent[outside] = -1
    n_holes = 0
    n_counted = 0
    for k in range(n_levels):
        for s in range(starts[k], starts[k + 1]):
            u = order[s]
            first = run_start[u]
            length = run_start[u + 1] - first
            row = first // width
            base = row * width
            first_col = first - base
            last_col = first_col + length - 1
            parent[u] = -length
            n_holes += 1
            if length >= min_area:
                n_counted += 1
            if row == 0 or row == height - 1 or first_col == 0 or last_col == width - 1:
                lost, lost_counted = _merge_background(parent, u, outside, outside, min_area)
                n_holes -= lost
                n_counted -= lost_counted
            # runs next to u in its row have another level (runs are maximal)
            if first_col > 0 and run_level[u - 1] < k:
                lost, lost_counted = _merge_background(parent, u, u - 1, outside, min_area)
                n_holes -= lost
                n_counted -= lost_counted
            if last_col < width - 1 and run_level[u + 1] < k:
                lost, lost_counted = _merge_background(parent, u, u + 1, outside, min_area)
                n_holes -= lost
                n_counted -= lost_counted
            # runs of the row above come earlier: added when their level is <= k
            if row > 0:
                above = base - width
                v = up_first[u]
                while v < row_first[row] and run_start[v] - above <= last_col:
                    if run_level[v] <= k:
                        lost, lost_counted = _merge_background(parent, u, v, outside,
                                                               min_area)
                        n_holes -= lost
                        n_counted -= lost_counted
                    v += 1
            # runs of the row below come later: added when their level is < k
            if row < height - 1:
                below = base + width
                v = down_first[u]
                while v < row_first[row + 2] and run_start[v] - below <= last_col:
                    if run_level[v] < k:
                        lost, lost_counted = _merge_background(parent, u, v, outside,
                                                               min_area)
                        n_holes -= lost
                        n_counted -= lost_counted
                    v += 1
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
