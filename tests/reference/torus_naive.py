"""Slow, obvious twins of forcetopo.homology on the torus (periodic images).

Foreground components: breadth-first search over the 8 neighbours across the seams, keeping
each pixel's lift (the copy of the image it is reached in, in whole periods); every edge of
the search that joins two reached pixels whose lifts disagree is a loop winding around the
torus by the difference, and the torus loops are the rank of those winding vectors
(``numpy.linalg.matrix_rank``). Network loops: background components (4 neighbours across
the seams, a breadth-first search too) minus one, those smaller than ``min_hole_area`` left
out without counting the largest.
"""

from __future__ import annotations

from collections import deque

import numpy as np

_EIGHT = [(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if (dr, dc) != (0, 0)]
_FOUR = [(-1, 0), (1, 0), (0, -1), (0, 1)]


def _components(mask, steps, track_lifts):
    h, w = mask.shape
    seen = {}
    sizes = []
    windings = []
    for start in zip(*np.nonzero(mask)):
        start = (int(start[0]), int(start[1]))
        if start in seen:
            continue
        seen[start] = (len(sizes), (0, 0))
        queue = deque([start])
        size = 0
        while queue:
            r, c = queue.popleft()
            size += 1
            lift = seen[(r, c)][1]
            for dr, dc in steps:
                rr, cc = r + dr, c + dc
                shift = (rr // h, cc // w)
                q = (rr % h, cc % w)
                if not mask[q]:
                    continue
                want = (lift[0] + shift[0], lift[1] + shift[1])
                if q in seen:
                    if track_lifts:
                        got = seen[q][1]
                        if got != want:
                            windings.append((want[0] - got[0], want[1] - got[1]))
                    continue
                seen[q] = (len(sizes), want)
                queue.append(q)
        sizes.append(size)
    return sizes, windings


def torus_betti_naive(binary, min_hole_area=0):
    """``(b0, b1, b1_wrap, b2)`` of a binary image on the torus."""
    mask = np.asarray(binary, dtype=bool)
    comps, windings = _components(mask, _EIGHT, True)
    wrap = int(np.linalg.matrix_rank(np.array(windings))) if windings else 0
    holes, _ = _components(~mask, _FOUR, False)
    holes = sorted(holes)
    b1 = sum(1 for a in holes[:-1] if a >= min_hole_area) if holes else 0
    if holes and holes[-1] < min_hole_area:
        b1 = 0
    return len(comps), b1, wrap, int(mask.all())


def torus_curve_naive(image, thresholds, min_hole_area=0):
    """``(b0, b1, b1_raw, b1_wrap, foreground)`` arrays: :func:`torus_betti_naive` of
    ``image > t`` for each threshold (compared in float64)."""
    image = np.asarray(image)
    out = np.zeros((5, len(thresholds)), dtype=np.int64)
    for i, t in enumerate(thresholds):
        fg = image > np.float64(t)
        b0, b1, wrap, _ = torus_betti_naive(fg, min_hole_area)
        out[:, i] = b0, b1, torus_betti_naive(fg)[1], wrap, fg.sum()
    return out
