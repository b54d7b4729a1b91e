"""Radial distribution function g(r) of the bulk disk centres, corrected for the finite box.

Edge correction: the pair counts are divided by those expected for the same number of
*uniformly random* points in the same rectangle, not in an infinite plane. For points
uniform in an ``a x b`` rectangle ``W`` the density of pair distances at ``r`` is
``2 pi r gamma(r) / (a b)**2`` with the isotropized set covariogram of the rectangle

    gamma(r) = a b - 2 r (a + b) / pi + r**2 / pi,   0 <= r <= min(a, b)

(the mean area of ``W`` intersected with ``W`` shifted by a vector of length ``r``). So an
ideal gas gives ``g = 1`` at every ``r`` up to ``min(a, b)``, with no bias from the walls,
and bins reaching beyond ``min(a, b)`` are NaN.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError
from .._validation import as_bins

if TYPE_CHECKING:
    from ..io import Snapshot

__all__ = ["radial_distribution", "snapshot_rdf", "snapshot_box"]


def _pair_cdf(r: np.ndarray, a: float, b: float) -> np.ndarray:
    """``integral_0^r 2 pi s gamma(s) ds`` for the ``a x b`` rectangle (r <= min(a, b))."""
    return math.pi * a * b * r**2 - 4.0 * (a + b) * r**3 / 3.0 + r**4 / 2.0


def radial_distribution(positions: np.ndarray, *, box: tuple[float, float, float, float],
                        r_bins: np.ndarray, periodic: bool = False) -> np.ndarray:
    """g(r) of points in a rectangle, edge-corrected by the rectangle's set covariogram.

    Parameters
    ----------
    positions : (N, 2) array_like of float
        Disk centres ``(x, y)`` [d_ave].
    box : (xmin, xmax, ymin, ymax)
        The rectangle the centres can occupy [d_ave].
    r_bins : (B + 1,) array_like of float
        Strictly increasing bin edges in ``r >= 0`` [d_ave].
    periodic : bool, optional
        ``box`` is a periodic cell (a torus): distances between nearest images, no edge
        correction (two uniform points are ``r`` apart with density ``2 pi r / (a b)``),
        bins up to ``min(a, b) / 2``.

    Returns
    -------
    g : (B,) ndarray of float64
        Pairs at distance in ``[lo, hi)`` divided by ``N (N - 1) / 2`` times the probability
        that two uniform points of the box are that far apart (module docstring). NaN for
        bins beyond ``min(a, b)`` and for ``N < 2``.

    References
    ----------
    The isotropized set covariogram of a rectangle is a standard result of stochastic
    geometry (e.g. Ohser and Stoyan's edge corrections for the pair correlation function);
    ``tests/test_measures_rdf.py`` checks it against Monte Carlo pairs.

    Examples
    --------
    >>> g = radial_distribution([[0, 0], [1, 0]], box=(-1, 2, -1, 1), r_bins=[0.5, 1.5])
    >>> round(float(g[0]), 3)
    1.943
    """
    pos = np.asarray(positions, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != 2 or not np.all(np.isfinite(pos)):
        raise InputError(f"positions must be a finite (N, 2) array [d_ave], got shape "
                         f"{pos.shape}")
    try:
        xmin, xmax, ymin, ymax = (float(v) for v in box)
    except (TypeError, ValueError):
        raise InputError(f"box must be (xmin, xmax, ymin, ymax) [d_ave], got {box!r}") from None
    a, b = xmax - xmin, ymax - ymin
    if not (a > 0 and b > 0 and math.isfinite(a) and math.isfinite(b)):
        raise InputError(f"box must have xmax > xmin and ymax > ymin, got {box!r}")
    edges = as_bins(r_bins, "r_bins")
    if edges[0] < 0:
        raise InputError(f"r_bins must be >= 0, got first edge {edges[0]}")
    n = pos.shape[0]
    g = np.full(edges.size - 1, np.nan)
    if n < 2:
        return g
    from scipy.spatial import cKDTree

    rmax = float(edges[-1])
    if periodic:
        size = np.array([a, b])
        local = np.mod(pos - [xmin, ymin], size)
        local[local >= size] = 0.0
        rmax = min(rmax, 0.5 * min(a, b))
        pairs = cKDTree(local, boxsize=size).query_pairs(rmax, output_type="ndarray")
        if pairs.size:
            sep = local[pairs[:, 0]] - local[pairs[:, 1]]
            sep -= size * np.round(sep / size)
            d = np.hypot(*sep.T)
        else:
            d = np.zeros(0)
        counts, _ = np.histogram(d[d < rmax], bins=edges)
        valid = edges[1:] <= 0.5 * min(a, b)
        lo = edges[:-1][valid]
        hi = edges[1:][valid]
        expected = 0.5 * n * (n - 1) * math.pi * (hi**2 - lo**2) / (a * b)
        with np.errstate(divide="ignore", invalid="ignore"):
            g[valid] = counts[valid] / expected
        return g
    pairs = cKDTree(pos).query_pairs(rmax, output_type="ndarray")
    d = np.hypot(*(pos[pairs[:, 0]] - pos[pairs[:, 1]]).T) if pairs.size else np.zeros(0)
    counts, _ = np.histogram(d[d < rmax], bins=edges)  # [lo, hi) for every bin
    valid = edges[1:] <= min(a, b)
    lo = edges[:-1][valid]
    hi = edges[1:][valid]
    expected = 0.5 * n * (n - 1) * (_pair_cdf(hi, a, b) - _pair_cdf(lo, a, b)) / (a * b) ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        g[valid] = counts[valid] / expected
    return g


def snapshot_box(snapshot: Snapshot) -> tuple[float, float, float, float]:
    """The rectangle the bulk disks fill [d_ave]: between the walls' inner tangent lines.

    The wall-disk centre lines inset by a wall-disk radius (0.5 d_ave): the area
    ``L_in**2`` the packing fraction is defined with, so the number density is ``N / L_in**2``.
    Without walls (NaN ``wall_positions``), the bounding box of the centres; in a periodic
    box, its cell ``snapshot.box``.

    Parameters
    ----------
    snapshot : forcetopo.io.Snapshot

    Returns
    -------
    (xmin, xmax, ymin, ymax) : tuple of float

    Notes
    -----
    Centres cannot come closer to a wall than about their radius, so no choice of rectangle
    makes a packing exactly "uniform in the box". Measured on a poly-kinetic N = 2000 run
    (``docs/measures.md``), the mean of g over 10-20 d_ave is 0.94-1.00 with this rectangle,
    0.92-0.98 with the bounding box of the centres and 0.91-0.97 with the rectangle inset by
    a further mean radius; this one is closest to 1.
    """
    if getattr(snapshot, "is_periodic", False):
        return tuple(float(v) for v in snapshot.box)
    walls = np.asarray(snapshot.wall_positions, dtype=np.float64)
    if walls.shape == (4,) and np.all(np.isfinite(walls)):
        xl, xr, yb, yt = walls
        if xr - xl > 1.0 and yt - yb > 1.0:
            return (float(xl + 0.5), float(xr - 0.5), float(yb + 0.5), float(yt - 0.5))
    pos = np.asarray(snapshot.positions, dtype=np.float64)
    if pos.shape[0] < 2:
        return (0.0, 1.0, 0.0, 1.0)
    lo = pos.min(axis=0)
    hi = pos.max(axis=0)
    span = np.maximum(hi - lo, 1e-9)
    return (float(lo[0]), float(lo[0] + span[0]), float(lo[1]), float(lo[1] + span[1]))


def snapshot_rdf(snapshot: Snapshot, r_bins: np.ndarray) -> np.ndarray:
    """g(r) of a snapshot's bulk disks in :func:`snapshot_box` (walls excluded).

    Parameters
    ----------
    snapshot : forcetopo.io.Snapshot
    r_bins : (B + 1,) array_like of float
        Bin edges [d_ave].

    Returns
    -------
    g : (B,) ndarray of float64

    References
    ----------
    L. Kondic et al., EPL 97, 54001 (2012), Fig. 6d.
    """
    periodic = getattr(snapshot, "is_periodic", False)
    if periodic and tuple(snapshot.periodic) != (True, True):
        raise InputError("g(r) of a box periodic in one direction only is not supported")
    return radial_distribution(snapshot.positions, box=snapshot_box(snapshot), r_bins=r_bins,
                               periodic=periodic)
