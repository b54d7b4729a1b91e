"""Pixels of a disk the photo does not show: those beyond a wall line, outside the container.

A disk drawn partly beyond a wall (a wall given at the inner edge of the box's frame, which
hides the rim of the disks against it, or a radius a little large) has there the frame or
the background, not disk material: fitted as disk, they pull its loads towards whatever
paints them. :func:`mark_hidden` sets them to NaN in the intensity the fits read, and the
per-disk fits leave NaN pixels out (``docs/solve.md``, *Pixels the photo does not show*).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np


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
    """The intensity with the pixels of :func:`hidden_pixels` set to NaN (a copy when any
    is hidden, else ``intensity`` itself) and their count."""
    rows, cols = hidden_pixels(intensity.shape, centers, radii, walls)
    if rows.size == 0:
        return intensity, 0
    marked = np.array(intensity, dtype=float, copy=True)
    marked[rows, cols] = np.nan
    return marked, int(rows.size)
