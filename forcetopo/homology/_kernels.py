"""Numba kernels for cubical homology of 2D images (closed-pixel convention).

Kernels take C-contiguous arrays and scalars only; :mod:`forcetopo.homology.curves` and
:mod:`forcetopo.homology.persistence` validate, allocate and wrap (the persistence kernels
allocate their union-find scratch, and :func:`plateau_edges` its edge lists, whose sizes
only they know).

Conventions shared by every kernel:

* An image of shape ``(H, W)`` is handled flattened, pixel ``p = row * W + col``.
* The *level* of a value is the number of thresholds strictly below it
  (``np.searchsorted(thresholds, value, side="left")``), so a pixel is foreground at
  threshold index ``k`` exactly when its level is ``> k`` and background when ``<= k``.
* Betti curves work on *runs*, maximal horizontal segments of pixels of equal level, and on
  *regions*, 4-connected unions of runs of equal level (plateaus): force images carry one
  value per disk, so there are several times fewer runs than pixels and far fewer regions.
* Union-find forests over the background store ``parent[x] >= 0`` for a child and
  ``parent[root] = -size`` for a root (union by size, path halving), with one extra node, the
  last, standing for the outside of the image (the one-pixel background frame).
"""

from __future__ import annotations

import numpy as np

from .._numba import jit, jit_inline

__all__ = [
    "find_runs",
    "sweep_lines",
    "label_regions",
    "fill_edges",
    "bucket_order",
    "holes_by_level",
    "value_runs",
    "value_plateaus",
    "plateau_edges",
    "component_pairs",
    "hole_pairs",
    "pixel_component_pairs",
    "pixel_hole_pairs",
]


@jit
def _level_of(value, thresholds, lut, cells_per_unit):
    """Number of ``thresholds`` (sorted, strictly increasing) strictly below ``value``.

    ``lut[c]`` is that number for the start of cell ``c`` of a uniform grid of
    ``lut.shape[0] - 1`` cells from ``thresholds[0]`` (``cells_per_unit`` cells per unit of
    value; ``lut[-1]`` is the number of thresholds), so the answer for a value in cell ``c``
    lies in ``lut[c]..lut[c + 1]`` and a binary search there finds it, in O(log T) however
    the thresholds cluster.  If rounding put the value in a neighbouring cell, or with
    ``cells_per_unit == 0`` (no usable grid), the search covers all thresholds: the result
    is exact either way.
    """
    n_thr = thresholds.shape[0]
    if value <= thresholds[0]:
        return 0
    if value > thresholds[n_thr - 1]:
        return n_thr
    lo = 0
    hi = n_thr
    if cells_per_unit != 0.0:
        x = (value - thresholds[0]) * cells_per_unit
        n_cells = lut.shape[0] - 1
        cell = int(x) if x < n_cells else n_cells - 1
        lo = lut[cell]
        hi = lut[cell + 1]
        if (lo > 0 and thresholds[lo - 1] >= value) or (hi < n_thr and thresholds[hi] < value):
            lo = 0
            hi = n_thr
    while lo < hi:  # first index in lo..hi whose threshold is >= value
        mid = (lo + hi) >> 1
        if thresholds[mid] < value:
            lo = mid + 1
        else:
            hi = mid
    return lo


@jit
def find_runs(keys, values, thresholds, lut, cells_per_unit, height, width, run_start,
              run_level, row_first):
    """Split every image row into runs: maximal segments of pixels of equal level.

    ``values`` (any real dtype, ``height * width``) are compared with the strictly increasing
    float64 ``thresholds`` (level: number of thresholds strictly below, see
    :func:`_level_of` for ``lut``/``cells_per_unit``); ``keys`` are integers equal wherever
    consecutive values are equal (the bits of the values: integer compares keep the first
    loop branch-free). Run ``u`` covers pixels ``run_start[u]:run_start[u + 1]`` and has
    level ``run_level[u]``; the runs of row ``i`` are ``row_first[i]:row_first[i + 1]``.
    ``run_start`` and ``run_level`` must hold ``height * width + 1`` elements (the worst
    case); returns the number of runs ``R``, after which ``run_start[R] == height * width``.
    """
    # pass 1: candidate run starts, wherever the value changes or a row begins
    n_cand = value_runs(keys, height, width, run_start, row_first)
    # pass 2: keep the candidates whose level differs from the previous run's in the row
    u = 0
    row = 0
    next_row = 0
    current = -1
    for c in range(n_cand):
        p = run_start[c]
        level = _level_of(values[p], thresholds, lut, cells_per_unit)
        if p == next_row:
            row_first[row] = u
            row += 1
            next_row += width
            current = -1
        run_start[u] = p
        run_level[u] = level
        u += 1 if level != current else 0
        current = level
    row_first[height] = u
    run_start[u] = height * width
    return u


@jit
def _row_cells(run_start, run_level, first, stop, hist_e, hist_f):
    """Pixels and vertical edges of one row of runs ``first:stop``."""
    hist_e[run_level[first]] += 1  # left edge of the row
    for u in range(first, stop):
        length = run_start[u + 1] - run_start[u]
        level = run_level[u]
        hist_f[level] += length
        hist_e[level] += length - 1
        if u > first:
            hist_e[max(level, run_level[u - 1])] += 1
    hist_e[run_level[stop - 1]] += 1  # right edge of the row


@jit
def _outer_line(run_start, run_level, first, stop, hist_v, hist_e):
    """Vertices and horizontal edges on the top or bottom line of the image (the other
    side is outside, level 0)."""
    prev = 0
    for u in range(first, stop):
        length = run_start[u + 1] - run_start[u]
        level = run_level[u]
        hist_e[level] += length
        hist_v[level] += length - 1
        hist_v[max(prev, level) if u > first else level] += 1
        prev = level
    hist_v[prev] += 1


@jit
def _find_label(label, x):
    while label[x] != x:
        label[x] = label[label[x]]
        x = label[x]
    return x


@jit
def sweep_lines(height, width, run_start, run_level, row_first, n_levels, label, hist_v,
                hist_e, hist_f, edge_count):
    """One pass over the rows of runs: Euler histograms, plateaus, counts of region edges.

    * Cells of the closed-pixel complex: a vertex, edge or pixel is present at threshold
      index ``k`` when the largest level of its adjacent pixels exceeds ``k``; ``hist_v``,
      ``hist_e``, ``hist_f`` (int64, ``n_levels + 1``) receive the numbers of vertices,
      edges and pixels per entry level.
    * Plateaus: ``label`` (int32, one per run) becomes a union-find forest joining runs of
      equal level that overlap in consecutive rows (4-adjacent), every parent index below
      its child's.
    * ``edge_count[w]`` (int64, ``n_levels``) counts the adjacencies between runs of
      different levels whose larger level is ``w`` (those with ``w == n_levels`` never
      join background and are left out).
    """
    n_runs = run_level.shape[0]
    for l in range(n_levels + 1):
        hist_v[l] = 0
        hist_e[l] = 0
        hist_f[l] = 0
    for l in range(n_levels):
        edge_count[l] = 0
    for u in range(n_runs):
        label[u] = u
    for i in range(height):
        first = row_first[i]
        stop = row_first[i + 1]
        _row_cells(run_start, run_level, first, stop, hist_e, hist_f)
        for u in range(first + 1, stop):  # neighbours in the row: always different levels
            w = max(run_level[u - 1], run_level[u])
            if w < n_levels:
                edge_count[w] += 1
    _outer_line(run_start, run_level, row_first[0], row_first[1], hist_v, hist_e)
    _outer_line(run_start, run_level, row_first[height - 1], row_first[height], hist_v,
                hist_e)
    for i in range(1, height):
        above = (i - 1) * width
        here = i * width
        v = row_first[i - 1]
        u = row_first[i]
        x0 = 0
        prev = 0
        while True:
            end_v = run_start[v + 1] - above
            end_u = run_start[u + 1] - here
            x1 = min(end_v, end_u)
            lv = run_level[v]
            lu = run_level[u]
            level = max(lv, lu)
            hist_e[level] += x1 - x0
            hist_v[level] += x1 - x0 - 1
            hist_v[max(prev, level) if x0 > 0 else level] += 1
            prev = level
            if lv == lu:
                ra = _find_label(label, u)
                rb = _find_label(label, v)
                if ra < rb:
                    label[rb] = ra
                elif rb < ra:
                    label[ra] = rb
            elif level < n_levels:
                edge_count[level] += 1
            if x1 == width:
                break
            if end_v == x1:
                v += 1
            if end_u == x1:
                u += 1
            x0 = x1
        hist_v[prev] += 1


@jit
def label_regions(height, width, run_start, run_level, label, region_size, region_level,
                  region_border):
    """Number the plateau regions and measure them.

    Turns the forest ``label`` of :func:`sweep_lines` into region numbers ``0..G-1`` in
    place (in raster order of their first run) and fills ``region_size`` [pixels],
    ``region_level`` and ``region_border`` (touches the image border) for each region.
    ``region_level`` is the ``run_level`` of the region's first run, whatever the per-run
    array is (:mod:`forcetopo.homology.persistence` passes the runs' first pixels). The
    region arrays need one element per run; returns ``G``.
    """
    n_regions = 0
    last_row = (height - 1) * width
    for u in range(run_level.shape[0]):
        parent = label[u]
        if parent == u:
            g = n_regions
            n_regions += 1
            region_size[g] = 0
            region_level[g] = run_level[u]
            region_border[g] = False
        else:
            g = label[parent]  # parent < u already holds its region number
        label[u] = g
        first = run_start[u]
        stop = run_start[u + 1]
        region_size[g] += stop - first
        row_base = (first // width) * width
        if (first < width or first >= last_row or first == row_base
                or stop == row_base + width):
            region_border[g] = True
    return n_regions


@jit
def fill_edges(height, width, run_start, run_level, row_first, n_levels, region, edge_next,
               edge_a, edge_b):
    """Write the region adjacencies counted by :func:`sweep_lines`, bucketed by weight.

    ``edge_next[w]`` (int64, ``n_levels``) is the first free slot of bucket ``w`` (the
    exclusive prefix sum of ``edge_count``) and is advanced; ``edge_a``/``edge_b`` (int32)
    receive the two region numbers of each adjacency.
    """
    for i in range(height):
        for u in range(row_first[i] + 1, row_first[i + 1]):
            w = max(run_level[u - 1], run_level[u])
            if w < n_levels:
                slot = edge_next[w]
                edge_a[slot] = region[u - 1]
                edge_b[slot] = region[u]
                edge_next[w] = slot + 1
    for i in range(1, height):
        above = (i - 1) * width
        here = i * width
        v = row_first[i - 1]
        u = row_first[i]
        while True:
            end_v = run_start[v + 1] - above
            end_u = run_start[u + 1] - here
            x1 = min(end_v, end_u)
            lv = run_level[v]
            lu = run_level[u]
            if lv != lu:
                w = max(lv, lu)
                if w < n_levels:
                    slot = edge_next[w]
                    edge_a[slot] = region[v]
                    edge_b[slot] = region[u]
                    edge_next[w] = slot + 1
            if x1 == width:
                break
            if end_v == x1:
                v += 1
            if end_u == x1:
                u += 1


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
        starts[int(levels[i]) + 1] += 1  # int(): uint8 255 + 1 wraps without the JIT
    for l in range(1, n_levels + 2):
        starts[l] += starts[l - 1]
    fill = starts[:-1].copy()
    for i in range(levels.shape[0]):
        l = levels[i]
        order[fill[l]] = i
        fill[l] += 1


@jit
def _find(parent, x):
    """Root of ``x`` in a forest with ``parent[root] = -size`` (path halving)."""
    while parent[x] >= 0:
        up = parent[x]
        if parent[up] >= 0:
            parent[x] = parent[up]
        x = parent[x]
    return x


@jit
def _union(parent, ra, rb):
    """Join the trees of the distinct roots ``ra`` and ``rb`` by size; returns the new
    root."""
    size = parent[ra] + parent[rb]
    if parent[ra] > parent[rb]:  # ra is the smaller tree
        ra, rb = rb, ra
    parent[rb] = ra
    parent[ra] = size
    return ra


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
def holes_by_level(n_levels, region_size, region_border, region_order, region_starts,
                   edge_a, edge_b, edge_starts, min_area, parent, holes_raw, holes_counted):
    """Holes at every threshold index by union-find over background plateau regions.

    For threshold index ``k`` from 0 up, the regions of level ``k`` join the background
    (``region_order[region_starts[k]:region_starts[k + 1]]``; those on the border are joined
    to the outside node), then the adjacencies of weight ``k`` are merged
    (``edge_starts[k]:edge_starts[k + 1]`` of ``edge_a``/``edge_b``): Kruskal's algorithm
    with the levels as weights.  After level ``k``: ``holes_raw[k]`` is the number of
    background components not joined to the outside, ``holes_counted[k]`` those with at
    least ``min_area`` pixels.  ``parent`` is int32 scratch with one element per region plus
    one for the outside.
    """
    outside = parent.shape[0] - 1
    parent[outside] = -1
    n_holes = 0
    n_counted = 0
    for k in range(n_levels):
        for s in range(region_starts[k], region_starts[k + 1]):
            g = region_order[s]
            size = region_size[g]
            parent[g] = -size
            n_holes += 1
            if size >= min_area:
                n_counted += 1
            if region_border[g]:
                lost, lost_counted = _merge_background(parent, g, outside, outside, min_area)
                n_holes -= lost
                n_counted -= lost_counted
        for e in range(edge_starts[k], edge_starts[k + 1]):
            lost, lost_counted = _merge_background(parent, edge_a[e], edge_b[e], outside,
                                                   min_area)
            n_holes -= lost
            n_counted -= lost_counted
        holes_raw[k] = n_holes
        holes_counted[k] = n_counted


@jit
def value_runs(keys, height, width, run_start, row_first):
    """Runs of equal value: ``run_start`` (``height * width + 1`` elements, the worst case)
    receives the first pixel of every maximal segment of equal ``keys`` in a row, and
    ``run_start[R] = height * width``; ``row_first`` as in :func:`find_runs`. Returns R."""
    n_runs = 0
    for i in range(height):
        base = i * width
        row_first[i] = n_runs
        run_start[n_runs] = base
        n_runs += 1
        prev = keys[base]
        for j in range(1, width):
            key = keys[base + j]
            run_start[n_runs] = base + j
            n_runs += 1 if key != prev else 0
            prev = key
    row_first[height] = n_runs
    run_start[n_runs] = height * width
    return n_runs


@jit
def value_plateaus(height, width, keys, run_start, row_first, label, adjacent_a,
                   adjacent_b, corner_a, corner_b):
    """Plateaus of the image and the pairs of runs that touch, in one walk over the runs.

    ``keys`` are the pixel keys of :func:`value_runs` and ``run_start``/``row_first`` its
    runs. ``label`` (int32, one per run) becomes a union-find forest (every parent index below
    its child's) joining runs of equal key that overlap in consecutive rows (4-adjacent): the
    plateaus. ``adjacent_a``/``adjacent_b`` (int32, at least ``3 R`` for R runs) receive the
    4-adjacent pairs of runs of different keys, neighbours in a row and overlapping runs of
    consecutive rows (the run above first); ``corner_a``/``corner_b`` (int32, at least R)
    receive the places where both rows change run at the same column: runs ``v`` (above)
    and ``u`` (below) end there, so ``v`` touches ``u + 1`` and ``v + 1`` touches ``u`` at a
    corner (8- but maybe not 4-adjacent). A corner where ``v`` and ``u`` (or ``v + 1`` and
    ``u + 1``) have the same key is left out: those two are one plateau, so both corner
    pairs are pairs of plateaus already touching in a row (a straight boundary crossing the
    rows, the common case). Returns the numbers of adjacent pairs and of corners. Time O(R).
    """
    for u in range(label.shape[0]):
        label[u] = u
    n_adjacent = 0
    n_corners = 0
    for i in range(height):
        for u in range(row_first[i] + 1, row_first[i + 1]):  # runs in a row differ in key
            adjacent_a[n_adjacent] = u - 1
            adjacent_b[n_adjacent] = u
            n_adjacent += 1
        if i == 0:
            continue
        above = (i - 1) * width
        here = i * width
        v = row_first[i - 1]
        u = row_first[i]
        while True:
            end_v = run_start[v + 1] - above
            end_u = run_start[u + 1] - here
            x1 = min(end_v, end_u)
            same = keys[run_start[v]] == keys[run_start[u]]
            if same:
                ra = _find_label(label, u)
                rb = _find_label(label, v)
                if ra < rb:
                    label[rb] = ra
                elif rb < ra:
                    label[ra] = rb
            else:
                adjacent_a[n_adjacent] = v
                adjacent_b[n_adjacent] = u
                n_adjacent += 1
            if x1 == width:
                break
            if (end_v == x1 and end_u == x1 and not same
                    and keys[run_start[v + 1]] != keys[run_start[u + 1]]):
                corner_a[n_corners] = v
                corner_b[n_corners] = u
                n_corners += 1
            if end_v == x1:
                v += 1
            if end_u == x1:
                u += 1
    return n_adjacent, n_corners


#: Slots of the table of recent region pairs in :func:`plateau_edges` (a power of two; 128
#: KiB of int64, which stays in cache and holds the pairs of a band of rows).
_SEEN_BITS = 14


@jit
def plateau_edges(region, rank, n_ranks, region_border, adjacent_a, adjacent_b, corner_a,
                  corner_b):
    """The edges of both union-finds over plateau regions, each list bucketed by weight.

    ``region`` (int32, one per run) is the region of each run, ``rank`` (int32, one per
    region) the rank ``0..K-1`` of the region's value among the ``K = n_ranks`` distinct
    region values, ``region_border`` whether the region touches the image border; the pairs
    of runs are those of :func:`value_plateaus` (exactly as many as it returned).

    * *Hole edges* (:func:`hole_pairs`): every 4-adjacent pair of regions at the larger rank,
      and every border region with the outside node (number G, the number of regions) at its
      own rank, by increasing rank.
    * *Component edges* (:func:`component_pairs`): every 8-adjacent pair of different
      regions (the 4-adjacent ones and the corners) at the smaller rank, by decreasing rank.

    Two regions sharing a boundary touch once per row along it, so most pairs repeat; a
    direct-mapped table of recent pairs (``2**_SEEN_BITS`` slots, slot
    ``(40503 * low + high) mod 2**_SEEN_BITS``: regions are numbered in raster order, so the
    pairs of a band of rows land in different slots) drops a pair already in it, which
    leaves about one edge per distinct pair on force images (5x fewer than pairs of runs).
    A dropped pair is always a repeat; a repeat that was evicted from the table is kept,
    which costs the union-finds one more edge, never a different result.

    Returns ``hole_a, hole_b, hole_starts, comp_a, comp_b, comp_starts``: the int32 end
    nodes of each list and the int64 bounds of its buckets (``K + 1`` each; bucket ``j`` is
    ``starts[j]:starts[j + 1]`` and holds rank ``j`` for holes, ``K - 1 - j`` for
    components): a counting sort, one pass counting, one writing. Time O(P + G + K) for P
    pairs of runs.
    """
    n_regions = rank.shape[0]
    outside = n_regions
    top = n_ranks - 1
    n_adjacent = adjacent_a.shape[0]
    n_pairs = n_adjacent + 2 * corner_a.shape[0]
    pair_a = np.empty(n_pairs, dtype=np.int32)
    pair_b = np.empty(n_pairs, dtype=np.int32)
    hole_next = np.zeros(n_ranks, dtype=np.int64)  # counts, then next free slots
    comp_next = np.zeros(n_ranks, dtype=np.int64)
    # recent pairs of regions, key (low << 32) | high
    seen = np.full(1 << _SEEN_BITS, -1, dtype=np.int64)
    mask = (1 << _SEEN_BITS) - 1
    n_kept = 0
    n_four = 0  # pairs 0..n_four - 1 are 4-adjacent, the rest corners
    for e in range(n_pairs):
        if e < n_adjacent:
            a = region[adjacent_a[e]]
            b = region[adjacent_b[e]]
        else:  # corner c: its run above touches the one after its run below, and back
            c = (e - n_adjacent) >> 1
            t = (e - n_adjacent) & 1
            a = region[corner_a[c] + t]
            b = region[corner_b[c] + 1 - t]
            if a == b:
                continue
        low = np.int64(min(a, b))
        high = np.int64(max(a, b))
        key = (low << 32) | high
        slot = (40503 * low + high) & mask  # < 2**47: no overflow, also in plain Python
        if seen[slot] == key:  # corners come after every 4-adjacent pair: a corner
            continue  # found in the table is an edge already kept, of either kind
        seen[slot] = key
        pair_a[n_kept] = a
        pair_b[n_kept] = b
        n_kept += 1
        ra = rank[a]
        rb = rank[b]
        if e < n_adjacent:
            hole_next[max(ra, rb)] += 1
            n_four = n_kept
        comp_next[top - min(ra, rb)] += 1
    for g in range(n_regions):
        if region_border[g]:
            hole_next[rank[g]] += 1
    hole_starts = np.zeros(n_ranks + 1, dtype=np.int64)
    comp_starts = np.zeros(n_ranks + 1, dtype=np.int64)
    for k in range(n_ranks):
        hole_starts[k + 1] = hole_starts[k] + hole_next[k]
        comp_starts[k + 1] = comp_starts[k] + comp_next[k]
        hole_next[k] = hole_starts[k]
        comp_next[k] = comp_starts[k]
    hole_a = np.empty(hole_starts[n_ranks], dtype=np.int32)
    hole_b = np.empty(hole_starts[n_ranks], dtype=np.int32)
    comp_a = np.empty(comp_starts[n_ranks], dtype=np.int32)
    comp_b = np.empty(comp_starts[n_ranks], dtype=np.int32)
    for e in range(n_kept):
        a = pair_a[e]
        b = pair_b[e]
        ra = rank[a]
        rb = rank[b]
        if e < n_four:
            h = max(ra, rb)
            s = hole_next[h]
            hole_a[s] = a
            hole_b[s] = b
            hole_next[h] = s + 1
        c = top - min(ra, rb)
        s = comp_next[c]
        comp_a[s] = a
        comp_b[s] = b
        comp_next[c] = s + 1
    for g in range(n_regions):
        if region_border[g]:
            h = rank[g]
            s = hole_next[h]
            hole_a[s] = g
            hole_b[s] = outside
            hole_next[h] = s + 1
    return hole_a, hole_b, hole_starts, comp_a, comp_b, comp_starts


@jit
def component_pairs(rank, comp_a, comp_b, comp_starts, births, deaths):
    """Persistence pairs of 8-connected foreground components, over plateau regions.

    ``comp_a``/``comp_b`` are the component edges of :func:`plateau_edges` in its bucket
    order (by decreasing weight; bucket ``j`` is ``comp_starts[j]:comp_starts[j + 1]`` and
    weighs rank ``K - 1 - j``), ``rank`` the rank of each region's value. Edges are merged
    in that order; of two merging components the one with the lower birth (its highest
    rank) dies at the edge's rank (elder rule). Zero-length pairs are skipped; the last
    component is essential (death rank -1). ``births``/``deaths`` (int32, one per region at
    least) receive the pairs as ranks; returns their number. Time O(E α(G)) for E edges.
    """
    n_regions = rank.shape[0]
    top = comp_starts.shape[0] - 2
    parent = np.full(n_regions, -1, dtype=np.int32)
    best = rank.copy()  # at a root: the component's birth
    n_pairs = 0
    for j in range(top + 1):
        weight = top - j
        for e in range(comp_starts[j], comp_starts[j + 1]):
            ra = _find(parent, comp_a[e])
            rb = _find(parent, comp_b[e])
            if ra == rb:
                continue
            young = ra
            keep = best[rb]
            if keep < best[ra]:
                young = rb
                keep = best[ra]
            if best[young] > weight:
                births[n_pairs] = best[young]
                deaths[n_pairs] = weight
                n_pairs += 1
            best[_union(parent, ra, rb)] = keep
    births[n_pairs] = top
    deaths[n_pairs] = -1
    return n_pairs + 1


@jit
def hole_pairs(rank, hole_a, hole_b, hole_starts, births, deaths):
    """Persistence pairs of holes, over plateau regions, by duality.

    ``hole_a``/``hole_b`` are the hole edges of :func:`plateau_edges` in its bucket order (by
    increasing weight; bucket ``k`` is ``hole_starts[k]:hole_starts[k + 1]`` and weighs rank
    ``k``), node ``G = len(rank)`` the outside. Edges are merged in that order: the
    background grows; the outside is older than every component. When two background
    components join at rank ``k``, the younger one (the higher lowest rank ``m``) is a hole
    born at ``k`` and dying at ``m``. Zero-length pairs are skipped. ``births``/``deaths``
    (int32, one per region at least) receive the pairs as ranks; returns their number.
    Time O(E α(G)) for E edges.
    """
    n_regions = rank.shape[0]
    outside = n_regions
    parent = np.full(n_regions + 1, -1, dtype=np.int32)
    lowest = np.empty(n_regions + 1, dtype=np.int32)  # at a root: its lowest rank
    lowest[:n_regions] = rank
    lowest[outside] = -1
    n_pairs = 0
    for weight in range(hole_starts.shape[0] - 1):
        for e in range(hole_starts[weight], hole_starts[weight + 1]):
            ra = _find(parent, hole_a[e])
            rb = _find(parent, hole_b[e])
            if ra == rb:
                continue
            young = ra
            keep = lowest[rb]
            if keep > lowest[ra]:
                young = rb
                keep = lowest[ra]
            if lowest[young] < weight:
                births[n_pairs] = weight
                deaths[n_pairs] = lowest[young]
                n_pairs += 1
            lowest[_union(parent, ra, rb)] = keep
    return n_pairs


@jit
def pixel_component_pairs(values, height, width, order, births, deaths):
    """Persistence pairs of 8-connected foreground components, pixel by pixel (for images
    with few plateaus, e.g. noise, where :func:`component_pairs` over regions is slower).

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
                oldest[_union(parent, ra, rb)] = keep
    # the single remaining component
    births[n_pairs] = values[order[0]]
    deaths[n_pairs] = -np.inf
    n_pairs += 1
    return n_pairs


@jit_inline
def _background_neighbour(p, row, col, t, height, width, periodic):
    """Node ``t`` (0..4) joined to the background pixel ``p = (row, col)`` of an ``(H, W)``
    image by :func:`pixel_hole_pairs`, -1 for none.

    In the plane: 0 the outside node (number ``H * W``, for a border pixel only), then the
    pixels above, left, right and below, those inside the image. On the torus
    (``periodic``): no outside node (0 gives -1), then the pixels above, below, left and
    right across the seams.
    """
    if periodic:
        if t == 1:
            return (row - 1 + height) % height * width + col
        if t == 2:
            return (row + 1) % height * width + col
        if t == 3:
            return row * width + (col - 1 + width) % width
        if t == 4:
            return row * width + (col + 1) % width
        return -1
    if t == 0:
        on_border = row == 0 or col == 0 or row == height - 1 or col == width - 1
        return height * width if on_border else -1
    if t == 1:
        return p - width if row > 0 else -1
    if t == 2:
        return p - 1 if col > 0 else -1
    if t == 3:
        return p + 1 if col < width - 1 else -1
    return p + width if row < height - 1 else -1


@jit
def pixel_hole_pairs(values, height, width, order, births, deaths):
    """Persistence pairs of holes, pixel by pixel (see :func:`pixel_component_pairs`).

    ``order`` lists the pixels by increasing value.  Background pixels (value <= t) are added
    and joined to their 4-neighbours and, on the border, to the outside node, which is older
    than every component.  A background component not reaching the outside is a hole; it is
    born (in the superlevel filtration) at the value of the pixel that joins it to an older
    component and dies at its own lowest value.  Zero-length pairs are skipped.  Returns the
    number of pairs written to ``births``/``deaths``.
    """
    return _background_pairs(values, height, width, order, births, deaths, False)


@jit_inline
def _background_pairs(values, height, width, order, births, deaths, periodic):
    """:func:`pixel_hole_pairs` in the plane or, with ``periodic`` (a constant, so that the
    other case's branches are pruned), on the torus
    (:func:`forcetopo.homology._torus_kernels.torus_hole_pairs`): there the 4-neighbours
    are taken across the seams and there is no outside."""
    n = height * width
    outside = n
    parent = np.empty(n + 1, dtype=np.int32)
    lowest = np.empty(n + 1, dtype=np.float64)  # at a root: lowest value of the component
    added = np.zeros(n, dtype=np.bool_)
    parent[outside] = -1  # a node like the others (a larger weight overflowed int32 sizes)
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
        for t in range(5):
            q = _background_neighbour(p, row, col, t, height, width, periodic)
            if q < 0 or (q != outside and not added[q]):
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
            lowest[_union(parent, ra, rb)] = keep
    return n_pairs
