"""Pixels of a disk the photo does not show: beyond a wall line, or behind the box's frame.

A box whose front plate has a frame (a lip) along its walls hides the rims of the disks
against them: there the photo shows the frame, not disk material, and fitted as disk those
pixels pull the disk's loads towards whatever paints them. :func:`frame_edges` finds the
frame's inner edge along each wall (a straight step in the photo, parallel to the wall within
a few degrees, inside the disks against it, along the whole wall: a disk's curved rim or
fringes cross such a line only over short stretches); :func:`mark_hidden` sets the pixels of
the disks beyond the walls and the frame edges to NaN in the intensity the fits read, and the
per-disk fits leave NaN pixels out (``docs/solve.md``, *Pixels the photo does not show*).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

#: Search of a frame edge: tilts from the wall [degrees], offsets inward as a fraction of the
#: median radius, half the width of the step measured across the line [pixels], and the
#: step's median along the wall, as a fraction of the photo's intensity range over the disks
#: (1st to 99th percentile), above which the line is a frame edge.
_FRAME_TILTS = np.array(sorted(np.arange(-4.0, 4.01, 0.5), key=abs))  # least first
_FRAME_REACH = 0.7
_FRAME_HALF = 1.5
_FRAME_STEP = 0.25


def hidden_pixels(shape: tuple[int, int], centers: np.ndarray, radii: np.ndarray,
                  walls: Sequence) -> tuple[np.ndarray, np.ndarray]:
    """Pixels within a disk's circle that lie on the outer side of a wall line.

    Parameters
    ----------
    shape : (H, W)
        Image size [pixels].
    centers : (n, 2) array
        Disk centres ``(row, col)`` [pixels].
    radii : (n,) array
        Disk radii [pixels].
    walls : sequence of Wall
        Container walls (``p0``, ``p1`` end points ``(row, col)`` [pixels], unit inward
        ``normal``); a pixel counts as beyond a wall when its projection falls within the
        wall's segment, extended by the disk's radius at each end, and its signed distance
        along the inward normal is negative.

    Returns
    -------
    rows, cols : int arrays
        The hidden pixels (unique), empty when no disk crosses a wall line.
    """
    height, width = int(shape[0]), int(shape[1])
    centers = np.asarray(centers, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).ravel()
    out = []
    for (cr, cc), r in zip(centers, radii):
        r0, r1 = max(int(np.ceil(cr - r)), 0), min(int(np.floor(cr + r)), height - 1)
        c0, c1 = max(int(np.ceil(cc - r)), 0), min(int(np.floor(cc + r)), width - 1)
        if r1 < r0 or c1 < c0:
            continue
        R, C = np.mgrid[r0:r1 + 1, c0:c1 + 1]
        inside = (R - cr) ** 2 + (C - cc) ** 2 <= r * r
        hidden = np.zeros_like(inside)
        for w in walls:
            p0, p1 = np.asarray(w.p0, dtype=float), np.asarray(w.p1, dtype=float)
            n = np.asarray(w.normal, dtype=float)
            seg = p1 - p0
            length = float(np.hypot(*seg))
            if length == 0:
                continue
            u = seg / length
            # skip walls the disk does not reach (centre beyond one radius inside)
            if (cr - p0[0]) * n[0] + (cc - p0[1]) * n[1] >= r:
                continue
            along = (R - p0[0]) * u[0] + (C - p0[1]) * u[1]
            depth = (R - p0[0]) * n[0] + (C - p0[1]) * n[1]
            hidden |= (depth < 0) & (along >= -r) & (along <= length + r)
        hidden &= inside
        if hidden.any():
            out.append(np.ravel_multi_index((R[hidden], C[hidden]), (height, width)))
    if not out:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    flat = np.unique(np.concatenate(out))
    rows, cols = np.unravel_index(flat, (height, width))
    return rows.astype(np.int64), cols.astype(np.int64)


def mark_hidden(intensity: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                walls: Sequence) -> tuple[np.ndarray, int]:
    """The intensity with the disks' pixels beyond the walls set to NaN.

    Parameters
    ----------
    intensity : (H, W) array
        The photoelastic channel [intensity].
    centers : (n, 2) array
        Disk centres ``(row, col)`` [pixels].
    radii : (n,) array
        Disk radii [pixels].
    walls : sequence of Wall
        Walls and frame edges (:func:`frame_edges`); see :func:`hidden_pixels`.

    Returns
    -------
    marked : (H, W) array
        A float copy with the hidden pixels NaN, or ``intensity`` itself when none is
        hidden. The per-disk fits leave NaN pixels out.
    count : int
        The number of hidden pixels.
    """
    rows, cols = hidden_pixels(intensity.shape, centers, radii, walls)
    if rows.size == 0:
        return intensity, 0
    marked = np.array(intensity, dtype=float, copy=True)
    marked[rows, cols] = np.nan
    return marked, int(rows.size)


def frame_edges(intensity: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                walls: Sequence) -> list:
    """The inner edges of the box's frame along the walls, where the photo shows one.

    Parameters
    ----------
    intensity : (H, W) array
        The photoelastic channel [intensity, any scale].
    centers : (n, 2) array
        Disk centres ``(row, col)`` [pixels].
    radii : (n,) array
        Disk radii [pixels].
    walls : sequence of Wall
        The container's walls (found or given).

    Returns
    -------
    list of Wall
        For each wall with a frame edge, the edge as a ``Wall`` (source ``"frame"``, the
        wall's inward normal turned with it): the line, tilted up to 4° from the wall and
        up to 0.7 median radii inside it, across which the photo steps most along the wall's
        whole length (the median over the wall of the difference 1.5 px either side; of
        equal steps the least tilted), moved 2.5 px further in past the step's own width,
        when that step is at least a quarter of the photo's intensity range over the disks.
    """
    from scipy import ndimage as ndi

    img = np.asarray(intensity, dtype=float)
    radii = np.asarray(radii, dtype=float).ravel()
    if not radii.size or not len(walls):
        return []
    rm = float(np.median(radii))
    lo, hi = _disk_range(img, centers, radii)
    if not hi > lo:
        return []
    out = []
    for w in walls:
        p0, p1 = np.asarray(w.p0, dtype=float), np.asarray(w.p1, dtype=float)
        n = np.asarray(w.normal, dtype=float)
        length = float(np.hypot(*(p1 - p0)))
        if length < 2 * rm:
            continue
        u, mid = (p1 - p0) / length, (p0 + p1) / 2
        t = np.arange(-length / 2, length / 2, max(1.0, length / 1000.0))
        best = (0.0, 0.0, 0.0)
        for tilt in np.deg2rad(_FRAME_TILTS):
            c, s_ = np.cos(tilt), np.sin(tilt)
            uu = np.array([u[0] * c - u[1] * s_, u[0] * s_ + u[1] * c])
            nn = np.array([n[0] * c - n[1] * s_, n[0] * s_ + n[1] * c])
            for d in np.arange(1.0, _FRAME_REACH * rm, 1.0):
                line = mid[:, None] + np.outer(uu, t) + (d * n)[:, None]
                a = ndi.map_coordinates(img, line - _FRAME_HALF * nn[:, None], order=1,
                                        mode="nearest")
                b = ndi.map_coordinates(img, line + _FRAME_HALF * nn[:, None], order=1,
                                        mode="nearest")
                step = float(np.median(np.abs(b - a)))
                if step > best[0]:
                    best = (step, float(tilt), float(d))
        step, tilt, d = best
        if step < _FRAME_STEP * (hi - lo):
            continue
        c, s_ = np.cos(tilt), np.sin(tilt)
        uu = np.array([u[0] * c - u[1] * s_, u[0] * s_ + u[1] * c])
        nn = np.array([n[0] * c - n[1] * s_, n[0] * s_ + n[1] * c])
        d += _FRAME_HALF + 1.0  # past the step's own width (measured 1.5 px either side)
        q0, q1 = mid + d * n - length / 2 * uu, mid + d * n + length / 2 * uu
        out.append(type(w)(p0=(float(q0[0]), float(q0[1])), p1=(float(q1[0]), float(q1[1])),
                           normal=(float(nn[0]), float(nn[1])), source="frame"))
    return out


def _disk_range(img, centers, radii):
    """The 1st and 99th percentiles of the photo over the disks (within 0.9 of each radius,
    every few pixels)."""
    vals = []
    for (cr, cc), r in zip(np.asarray(centers, dtype=float).reshape(-1, 2), radii):
        step = max(1, int(r // 20))
        R, C = np.mgrid[int(cr - r):int(cr + r) + 1:step, int(cc - r):int(cc + r) + 1:step]
        keep = ((R - cr) ** 2 + (C - cc) ** 2 <= (0.9 * r) ** 2) & (R >= 0) & \
            (R < img.shape[0]) & (C >= 0) & (C < img.shape[1])
        vals.append(img[R[keep], C[keep]])
    v = np.concatenate(vals) if vals else np.zeros(0)
    v = v[np.isfinite(v)]
    if not v.size:
        return 0.0, 0.0
    lo, hi = np.percentile(v, [1, 99])
    return float(lo), float(hi)
