"""Compiled kernels of disk detection (:mod:`forcetopo.photo.disk_detection`): ray profiles
sampled from an image, the edge point of each ray, and a RANSAC circle fit.

Pixel coordinates are ``(row, col)``, pixel centres at integers; lengths in pixels.
"""

from __future__ import annotations

import math

import numpy as np

from .._numba import jit

__all__ = ["SHOULDER", "ray_profiles", "ray_edges", "ransac_circle", "rim_step",
           "best_rim_circle", "rim_steps_on_grid", "roomy_rim_circle", "rim_share"]

#: A ray's steepest descent is taken for an inner step (bright interior to a dim rim band)
#: when its level above the background exceeds this many times the material's dimmest level.
SHOULDER = 1.25


@jit
def ray_profiles(image, row, col, dr, dc, s):
    """Bilinear samples of ``image`` at ``(row + dr[k] s[m], col + dc[k] s[m])``.

    Points outside the image take the nearest pixel's value (``mode="nearest"``).

    Parameters
    ----------
    image : (H, W) float64
    row, col : float
        Ray origin [pixels].
    dr, dc : (K,) float64
        Unit directions of the rays.
    s : (M,) float64
        Distances along the rays [pixels].

    Returns
    -------
    (K, M) float64
    """
    out = np.empty((dr.size, s.size))
    for k in range(dr.size):
        for m in range(s.size):
            out[k, m] = _bilinear(image, row + dr[k] * s[m], col + dc[k] * s[m])
    return out


@jit
def _gradient_row(p, step, out):
    """``numpy.gradient`` of one profile (central inside, one-sided at the ends)."""
    n = p.size
    if n < 2:
        out[:] = 0.0
        return
    out[0] = (p[1] - p[0]) / step
    out[n - 1] = (p[n - 1] - p[n - 2]) / step
    for i in range(1, n - 1):
        out[i] = (p[i + 1] - p[i - 1]) / (2.0 * step)


@jit
def ray_edges(prof, s, step, start, threshold, contrast, background, reach, rim, floor):
    """The edge point of each ray profile [pixels from the origin], NaN where there is none.

    A ray that leaves the disk into the background (its profile falls below ``threshold`` at
    or after sample ``start``) gives the steepest descent within ``reach`` samples of the
    crossing, to a fraction of a sample (parabola through the derivative's extremum). After
    a dark rim (a trough within ``rim`` samples followed by a rise that stays below the
    threshold: steep and of at least ``0.15 contrast``, or, from a trough more than
    ``0.05 contrast`` below the background, back over half the way to it) the edge moves
    out to where the rise crosses halfway from the trough to the level beyond it.
    When the rise leads above the threshold (into a touching neighbour) from a trough darker
    than ``background - 0.15 contrast`` (the two disks' dark rims), the edge is the middle
    between the descent and the rise: the contact point.
    Otherwise, when the steepest descent lies well above the material's dimmest level
    ``floor`` (its level above ``background`` exceeds :data:`SHOULDER` times that of
    ``floor``: a bright interior falling to a dim rim band, which a blur merges with the
    rim's own, smaller step to the background), the edge is where the profile then crosses
    halfway between ``background`` and ``floor``.

    Parameters
    ----------
    prof : (K, M) float64
        Profiles along the rays [intensity].
    s : (M,) float64
        Distances of the samples [pixels], ``step`` apart.
    step : float
    start : int
        First sample where an edge may be.
    threshold, contrast, background : float
        Foreground threshold, disk-background contrast and background level [intensity].
    reach, rim : int
        Window sizes [samples].
    floor : float
        The material's dimmest level [intensity] (NaN: the rule is off).

    Returns
    -------
    (K,) float64
    """
    n_rays, n = prof.shape
    edges = np.full(n_rays, np.nan)
    deriv = np.empty(n)
    for k in range(n_rays):
        p = prof[k]
        i = -1
        for m in range(start, n):
            if p[m] < threshold:
                i = m
                break
        if i < 0:
            continue
        _gradient_row(p, step, deriv)
        lo = max(1, i - reach)
        hi = min(n - 1, i + reach + 1)
        if hi <= lo:
            continue
        j = lo
        for m in range(lo, hi):
            if deriv[m] < deriv[j]:
                j = m
        drop = -deriv[j]
        if drop <= 0.0:
            continue
        end = min(n - 1, j + rim)
        if end > j + 2:
            t = j
            for m in range(j, end):
                if p[m] < p[t]:
                    t = m
            size = min(n, t + rim) - t
            if size > 2:
                u = t
                for m in range(t, t + size):
                    if deriv[m] > deriv[u]:
                        u = m
                far = min(n - 1, u + reach)
                rise = p[far] - p[t]
                deficit = background - p[t]
                if ((deriv[u] > 0.3 * drop and rise > 0.15 * contrast)
                        or (deficit > 0.05 * contrast and rise > 0.5 * deficit)):
                    if p[far] < threshold:
                        # the rim's outer side: where the rise crosses halfway from the
                        # trough to the level beyond it (the steepest rise lies outside
                        # it when the rim is not much wider than the blur)
                        half = 0.5 * (p[t] + p[far])
                        for m in range(t, far):
                            if p[m] <= half < p[m + 1]:
                                edges[k] = s[m] + step * (half - p[m]) / (p[m + 1] - p[m])
                                break
                        if math.isfinite(edges[k]):
                            continue
                        j = u
                    elif p[t] < background - 0.15 * contrast:
                        # a trough darker than the background, then another disk: the two
                        # disks' dark rims touch, and the contact is the trough's middle
                        edges[k] = 0.5 * (_vertex(deriv, s, step, j) + _vertex(deriv, s, step, u))
                        continue
        if floor > background and p[j] - background > SHOULDER * (floor - background):
            half = 0.5 * (background + floor)
            for m in range(j, n - 1):
                if p[m] >= half > p[m + 1]:
                    edges[k] = s[m] + step * (p[m] - half) / (p[m] - p[m + 1])
                    break
            if math.isfinite(edges[k]):
                continue
        edges[k] = _vertex(deriv, s, step, j)
    return edges


@jit
def _vertex(deriv, s, step, j):
    """Position of the derivative's extremum at sample ``j`` to a fraction of a sample (the
    vertex of the parabola through it and its neighbours)."""
    n = s.size
    if 0 < j < n - 1:
        a = deriv[j - 1]
        b = deriv[j]
        c = deriv[j + 1]
        den = a - 2.0 * b + c
        off = 0.5 * (a - c) / den if den != 0.0 else 0.0
        return s[j] + step * min(max(off, -1.0), 1.0)
    return s[j]


@jit
def _kasa(y, x, use):
    """Algebraic least-squares circle ``(row, col, r)`` through the points with ``use``;
    NaNs when degenerate."""
    n = 0
    my = 0.0
    mx = 0.0
    for i in range(y.size):
        if use[i]:
            n += 1
            my += y[i]
            mx += x[i]
    if n < 3:
        return np.nan, np.nan, np.nan
    my /= n
    mx /= n
    suu = suv = svv = suuu = svvv = suvv = svuu = 0.0
    for i in range(y.size):
        if use[i]:
            u = x[i] - mx
            v = y[i] - my
            suu += u * u
            suv += u * v
            svv += v * v
            suuu += u * u * u
            svvv += v * v * v
            suvv += u * v * v
            svuu += v * u * u
    det = suu * svv - suv * suv
    if abs(det) < 1e-12 * max(1.0, (suu + svv) ** 2):
        return np.nan, np.nan, np.nan
    b1 = 0.5 * (suuu + suvv)
    b2 = 0.5 * (svvv + svuu)
    uc = (b1 * svv - b2 * suv) / det
    vc = (suu * b2 - suv * b1) / det
    r = math.sqrt(uc * uc + vc * vc + (suu + svv) / n)
    return my + vc, mx + uc, r


@jit
def _circumcircle(y, x, a, b, c):
    ax, ay, bx, by, cx, cy = x[a], y[a], x[b], y[b], x[c], y[c]
    d = 2.0 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by))
    if d == 0.0:
        return np.nan, np.nan, np.nan
    a2 = ax * ax + ay * ay
    b2 = bx * bx + by * by
    c2 = cx * cx + cy * cy
    ux = (a2 * (by - cy) + b2 * (cy - ay) + c2 * (ay - by)) / d
    uy = (a2 * (cx - bx) + b2 * (ax - cx) + c2 * (bx - ax)) / d
    return uy, ux, math.hypot(ax - ux, ay - uy)


@jit
def ransac_circle(y, x, tol, trials, seed):
    """RANSAC circle through points: the three-point circle with the most points within
    ``tol`` of it (fewest squared residuals on ties) over ``trials`` random triples, then
    refitted (algebraic least squares) to its inliers twice.

    Parameters
    ----------
    y, x : (n,) float64
        Points (row, col) [pixels].
    tol : float
        Inlier distance [pixels].
    trials : int
    seed : int
        Seed of the triples (reproducible).

    Returns
    -------
    row, col, r : float
        NaN when no circle is found.
    inliers : (n,) bool
    """
    n = y.size
    best = np.zeros(n, dtype=np.bool_)
    inl = np.zeros(n, dtype=np.bool_)
    if n < 3:
        return np.nan, np.nan, np.nan, best
    np.random.seed(seed)
    best_count = -1
    best_cost = np.inf
    for _ in range(trials):
        a = np.random.randint(n)
        b = np.random.randint(n - 1)
        if b >= a:
            b += 1
        c = np.random.randint(n)
        if c == a or c == b:
            continue
        cy, cx, r = _circumcircle(y, x, a, b, c)
        if not math.isfinite(r):
            continue
        count = 0
        cost = 0.0
        for i in range(n):
            e = abs(math.hypot(y[i] - cy, x[i] - cx) - r)
            if e < tol:
                count += 1
                cost += e * e
        if count > best_count or (count == best_count and cost < best_cost):
            best_count = count
            best_cost = cost
            for i in range(n):
                best[i] = abs(math.hypot(y[i] - cy, x[i] - cx) - r) < tol
    if best_count < 3:
        return np.nan, np.nan, np.nan, best
    cy, cx, r = np.nan, np.nan, np.nan
    for _ in range(2):
        cy, cx, r = _kasa(y, x, best)
        if not math.isfinite(r):
            return np.nan, np.nan, np.nan, best
        for i in range(n):
            inl[i] = abs(math.hypot(y[i] - cy, x[i] - cx) - r) < tol
        if inl.sum() < 3:
            return np.nan, np.nan, np.nan, inl
        best[:] = inl
    return cy, cx, r, best


@jit
def _bilinear(image, y, x):
    """Bilinear sample of ``image`` at ``(y, x)``, the nearest pixel's value outside it."""
    height, width = image.shape
    y = min(max(y, 0.0), height - 1.0)
    x = min(max(x, 0.0), width - 1.0)
    y0 = min(int(y), height - 2) if height > 1 else 0
    x0 = min(int(x), width - 2) if width > 1 else 0
    fy = y - y0 if height > 1 else 0.0
    fx = x - x0 if width > 1 else 0.0
    y1 = y0 + 1 if height > 1 else 0
    x1 = x0 + 1 if width > 1 else 0
    return ((1.0 - fy) * ((1.0 - fx) * image[y0, x0] + fx * image[y0, x1])
            + fy * ((1.0 - fx) * image[y1, x0] + fx * image[y1, x1]))


@jit
def rim_step(image, row, col, r, h, dr, dc, clip):
    """Mean step of ``image`` across the circle ``(row, col, r)`` [intensity]: over the rays
    ``(dr, dc)``, the level at ``r - h`` minus the level at ``r + h``, each clipped to
    ``[-clip, clip]``. Large where the circle runs along the outer edge of a bright disk;
    near zero where it crosses a touching neighbour (material on both sides) and negative
    where its inside is darker than its outside."""
    total = 0.0
    for k in range(dr.size):
        a = _bilinear(image, row + dr[k] * (r - h), col + dc[k] * (r - h))
        b = _bilinear(image, row + dr[k] * (r + h), col + dc[k] * (r + h))
        total += min(max(a - b, -clip), clip)
    return total / dr.size


@jit
def best_rim_circle(image, row, col, r0, offsets, dradii, h, dr, dc, clip, neighbours,
                    room, max_shift):
    """The circle of largest :func:`rim_step` among the centres ``(row + offsets[i],
    col + offsets[j])`` within ``max_shift`` of ``(row, col)`` and the radii ``r0 +
    dradii[m]`` [pixels] that leave room for the ``neighbours`` ((M, 3) ``row, col, r``):
    centre distance at least ``room`` times the sum of the radii (``(row, col)`` itself is
    always allowed). Returns ``(row, col, r, step)``."""
    best_row, best_col, best_r, best = row, col, r0, -np.inf
    for i in range(offsets.size):
        for j in range(offsets.size):
            y = row + offsets[i]
            x = col + offsets[j]
            shift = math.hypot(offsets[i], offsets[j])
            if shift > max_shift:
                continue
            for m in range(dradii.size):
                r = r0 + dradii[m]
                if r <= h:
                    continue
                if shift > 0.0:
                    free = True
                    for q in range(neighbours.shape[0]):
                        d = math.hypot(y - neighbours[q, 0], x - neighbours[q, 1])
                        if d < room * (r + neighbours[q, 2]):
                            free = False
                            break
                    if not free:
                        continue
                v = rim_step(image, y, x, r, h, dr, dc, clip)
                if v > best:
                    best_row, best_col, best_r, best = y, x, r, v
    return best_row, best_col, best_r, best


@jit
def rim_steps_on_grid(image, rows, cols, radii, dr, dc, clip):
    """For each point ``(rows[i], cols[i])`` [pixels], the largest :func:`rim_step` over the
    circles of ``radii`` [pixels] about it (``h = 1.5 + 0.02 r``) and that radius. Returns
    ``(step, radius)``, (N,) each."""
    n = rows.size
    best = np.full(n, -np.inf)
    best_r = np.zeros(n)
    for i in range(n):
        for m in range(radii.size):
            r = radii[m]
            v = rim_step(image, rows[i], cols[i], r, 1.5 + 0.02 * r, dr, dc, clip)
            if v > best[i]:
                best[i] = v
                best_r[i] = r
    return best, best_r


@jit
def roomy_rim_circle(image, row, col, r0, offsets, dradii, dr, dc, clip, neighbours, room,
                     max_shift, rmin, rmax):
    """The circle of largest :func:`rim_step` (``h = 1.5 + 0.02 r``) among the centres
    ``(row + offsets[i], col + offsets[j])`` within ``max_shift`` of ``(row, col)`` and the
    radii ``r0 + dradii[m]`` in ``[rmin, rmax]`` [pixels] that leave room for every one of
    the ``neighbours`` ((M, 3) ``row, col, r``): centre distance at least ``room`` times the
    sum of the radii (unlike :func:`best_rim_circle`, the start is held to it too). Returns
    ``(row, col, r, step)``, the step ``-inf`` when no place leaves room."""
    best_row, best_col, best_r, best = row, col, r0, -np.inf
    for i in range(offsets.size):
        for j in range(offsets.size):
            if math.hypot(offsets[i], offsets[j]) > max_shift:
                continue
            y = row + offsets[i]
            x = col + offsets[j]
            for m in range(dradii.size):
                r = r0 + dradii[m]
                if r < rmin or r > rmax:
                    continue
                free = True
                for q in range(neighbours.shape[0]):
                    if math.hypot(y - neighbours[q, 0], x - neighbours[q, 1]) < room * (
                            r + neighbours[q, 2]):
                        free = False
                        break
                if not free:
                    continue
                v = rim_step(image, y, x, r, 1.5 + 0.02 * r, dr, dc, clip)
                if v > best:
                    best_row, best_col, best_r, best = y, x, r, v
    return best_row, best_col, best_r, best


@jit
def rim_share(image, row, col, r, h, dr, dc, level):
    """Fraction of the rays ``(dr, dc)`` on which the level at ``r - h`` exceeds the level at
    ``r + h`` by more than ``level`` [intensity]: the share of the circle ``(row, col, r)``
    [pixels] along which the image steps down from inside to outside, as at a disk's edge."""
    n = 0
    for k in range(dr.size):
        a = _bilinear(image, row + dr[k] * (r - h), col + dc[k] * (r - h))
        b = _bilinear(image, row + dr[k] * (r + h), col + dc[k] * (r + h))
        if a - b > level:
            n += 1
    return n / dr.size
