"""Numba kernels of the raster package (wrapped by :mod:`forcetopo.raster.disks`; no
validation, no defaults here).

Continuous pixel coordinates: pixel ``(row, col)`` is the closed square
``[col, col + 1] x [row, row + 1]`` in ``(u, v) = (column, row)`` coordinates, so its centre is
``(col + 0.5, row + 0.5)``.
"""

from __future__ import annotations

import math

import numpy as np

from .._numba import jit


@jit
def _put(image, mask, row, col, value):
    """Mark pixel ``(row, col)`` (inside the image) in ``mask`` and raise ``image`` there to
    ``value``: the max rule."""
    mask[row, col] = True
    if value > image[row, col]:
        image[row, col] = value


@jit
def _put_clipped(image, mask, row, col, value):
    """:func:`_put`, ignoring pixels outside the image."""
    if 0 <= row < image.shape[0] and 0 <= col < image.shape[1]:
        _put(image, mask, row, col, value)


@jit
def _disk_rows(cv, reach, height):
    """First and last row whose pixel centre may lie within ``reach`` of height ``cv``."""
    return (max(int(math.floor(cv - reach - 0.5)), 0),
            min(int(math.ceil(cv + reach - 0.5)), height - 1))


@jit
def _disk_cols(cu, cv, reach2, row, width):
    """First and last column of ``row`` whose pixel centre ``(col + 0.5, row + 0.5)`` lies
    within ``sqrt(reach2)`` of ``(cu, cv)``: ``du * du + dv * dv <= reach2``, exactly. The
    chord, one pixel wider on each side against rounding, is trimmed at both ends to the
    first and last pixels that pass (those that pass are consecutive: the test is monotone in
    ``|du|``); an empty range (``c0 > c1``) when none does."""
    rest = reach2 - (row + 0.5 - cv) ** 2
    if rest < 0.0:
        return 0, -1
    half = math.sqrt(rest)
    c0 = max(int(math.ceil(cu - half - 0.5)) - 1, 0)
    c1 = min(int(math.floor(cu + half - 0.5)) + 1, width - 1)
    dv = row + 0.5 - cv
    while c0 <= c1:
        du = c0 + 0.5 - cu
        if du * du + dv * dv <= reach2:
            break
        c0 += 1
    while c1 > c0:
        du = c1 + 0.5 - cu
        if du * du + dv * dv <= reach2:
            break
        c1 -= 1
    return c0, c1


@jit
def _paint_disks(image, mask, u, v, radii, values, shrink):
    """Paint disks ``(u, v, radii)`` [pixels] into ``image`` (max rule) and ``mask``.

    A disk covers the pixels whose centre lies within ``radius - shrink`` of its centre, plus
    the pixel that contains its centre (so no disk is ever lost). Pixels outside the image are
    clipped.
    """
    height, width = image.shape
    for k in range(u.shape[0]):
        cu = u[k]
        cv = v[k]
        reach = radii[k] - shrink
        value = values[k]
        if reach > 0.0:
            reach2 = reach * reach
            r0, r1 = _disk_rows(cv, reach, height)
            for row in range(r0, r1 + 1):
                c0, c1 = _disk_cols(cu, cv, reach2, row, width)
                for col in range(c0, c1 + 1):
                    _put(image, mask, row, col, value)
        _put_clipped(image, mask, int(math.floor(cv)), int(math.floor(cu)), value)


@jit
def _paint_bridges(image, mask, u, v, pairs, values):
    """Paint a one-pixel-wide 8-connected digital line along the segment between the centres
    of each pair ``(i, j)``, with value ``min(values[i], values[j])`` (max rule).

    The line steps one pixel at a time along its dominant axis; at each step it takes the pixel
    whose centre is nearest the line along the other axis (within half a pixel), so consecutive
    pixels are 8-neighbours and the end pixels are 4-neighbours of (or equal to) the pixels that
    contain the two centres. Pixels outside the image are clipped.
    """
    for k in range(pairs.shape[0]):
        i = pairs[k, 0]
        j = pairs[k, 1]
        value = min(values[i], values[j])
        du = u[j] - u[i]
        dv = v[j] - v[i]
        if abs(du) >= abs(dv):
            a0 = int(math.floor(u[i]))
            a1 = int(math.floor(u[j]))
            slope = dv / du if du != 0.0 else 0.0
            step = 1 if a1 >= a0 else -1
            for a in range(a0, a1 + step, step):
                _put_clipped(image, mask, int(math.floor(v[i] + (a + 0.5 - u[i]) * slope)), a,
                             value)
        else:
            a0 = int(math.floor(v[i]))
            a1 = int(math.floor(v[j]))
            slope = du / dv
            step = 1 if a1 >= a0 else -1
            for a in range(a0, a1 + step, step):
                _put_clipped(image, mask, a, int(math.floor(u[i] + (a + 0.5 - v[i]) * slope)),
                             value)


@jit
def _disk_means(values, u, v, radii, out, counts):
    """Mean of ``values`` over the pixels whose centre lies within ``radii`` of each centre
    ``(u, v)`` [pixels], clipped to the image. Disks without any pixel get NaN."""
    height, width = values.shape
    for k in range(u.shape[0]):
        cu = u[k]
        cv = v[k]
        reach = radii[k]
        reach2 = reach * reach
        total = 0.0
        count = 0
        r0, r1 = _disk_rows(cv, reach, height)
        for row in range(r0, r1 + 1):
            c0, c1 = _disk_cols(cu, cv, reach2, row, width)
            for col in range(c0, c1 + 1):
                total += values[row, col]
                count += 1
        counts[k] = count
        out[k] = total / count if count > 0 else np.nan


@jit
def _paint_necks(image, mask, u, v, radii, pairs, values, width, join_gap):
    """Fill the neck of each contact ``(i, j)`` with value ``min(values[i], values[j])`` (max
    rule): the pixels whose centre ``q`` has ``dist(q, disk i) + dist(q, disk j) <= width +
    g + min(g, join_gap)`` [pixels], ``g = max(gap, 0)`` and ``gap`` the distance between the
    two disks' edges. This convex region holds the lens of the overlap and the narrow cusps on both
    sides of the contact, which would otherwise trap one-pixel pockets of background."""
    height, width_px = image.shape
    for k in range(pairs.shape[0]):
        i = pairs[k, 0]
        j = pairs[k, 1]
        value = min(values[i], values[j])
        # A pair joined across a gap g > 0 gets a neck of width + g + min(g, join_gap): the
        # gap itself plus a margin over it that grows like a touching pair's cusp, capped for
        # the wide contact tolerances of photos.
        gap = max(math.sqrt((u[i] - u[j]) ** 2 + (v[i] - v[j]) ** 2) - radii[i] - radii[j],
                  0.0)
        reach = width + gap + min(gap, join_gap)
        ri = radii[i] + reach
        rj = radii[j] + reach
        c0 = max(int(math.floor(max(u[i] - ri, u[j] - rj) - 0.5)), 0)
        c1 = min(int(math.ceil(min(u[i] + ri, u[j] + rj) - 0.5)), width_px - 1)
        r0 = max(int(math.floor(max(v[i] - ri, v[j] - rj) - 0.5)), 0)
        r1 = min(int(math.ceil(min(v[i] + ri, v[j] + rj) - 0.5)), height - 1)
        for row in range(r0, r1 + 1):
            for col in range(c0, c1 + 1):
                qu = col + 0.5
                qv = row + 0.5
                di = max(math.sqrt((qu - u[i]) ** 2 + (qv - v[i]) ** 2) - radii[i], 0.0)
                dj = max(math.sqrt((qu - u[j]) ** 2 + (qv - v[j]) ** 2) - radii[j], 0.0)
                if di + dj <= reach:
                    _put(image, mask, row, col, value)
