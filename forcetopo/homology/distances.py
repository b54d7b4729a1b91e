"""Distances between persistence diagrams: bottleneck and Wasserstein W_q, from GUDHI's hera.

The distances are not ours: they call ``gudhi.hera`` (Kerber, Morozov and Nigmetov's Hera,
BSD-licensed, shipped inside GUDHI). GUDHI's other bottleneck module (``gudhi.bottleneck``)
is built on CGAL, GPL-licensed, and is never used here. The ground metric between two points
is the L-infinity distance (hera's default), so a point's distance to the diagonal is half
its lifetime. See ``docs/homology.md`` for why GUDHI is a dependency.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from .diagrams import as_diagram

__all__ = ["METRICS", "DEFAULT_DELTA", "bottleneck_distance", "wasserstein_distance",
           "diagram_distance", "require_hera"]

#: Metrics :func:`diagram_distance` knows: bottleneck, Wasserstein W1 and W2.
METRICS = ("bottleneck", "w1", "w2")

#: Relative error allowed to hera's Wasserstein distance (its own default): the value
#: returned is within a factor ``1 + delta`` of the exact one. The bottleneck distance is
#: exact (``delta = 0``).
DEFAULT_DELTA = 0.01

#: What to do when GUDHI is missing (a one-line message naming the fix).
INSTALL_HINT = ("diagram distances need GUDHI's hera module: pip install 'gudhi>=3.8' (a "
                "forcetopo dependency; reinstall with pip install forcetopo)")


def require_hera():
    """The ``gudhi.hera`` module, or InputError saying how to install it."""
    try:
        from gudhi import hera
    except ImportError:
        raise InputError(INSTALL_HINT) from None
    return hera


def _clean(diagram: ArrayLike, name: str) -> np.ndarray:
    d = as_diagram(diagram, name)
    return np.ascontiguousarray(d[d[:, 0] != d[:, 1]])  # hera refuses points on the diagonal


def bottleneck_distance(a: ArrayLike, b: ArrayLike) -> float:
    """Bottleneck distance between two diagrams (exact).

    Parameters
    ----------
    a, b : (N, 2) array_like of float
        ``(birth, death)`` rows, finite [value units].

    Returns
    -------
    float
        The smallest, over matchings of the points (and the diagonal), of the largest
        L-infinity distance of a matched pair [value units]; 0 for two empty diagrams.
    """
    hera = require_hera()
    return float(hera.bottleneck_distance(_clean(a, "a"), _clean(b, "b"), delta=0.0))


def wasserstein_distance(a: ArrayLike, b: ArrayLike, order: float = 2.0, *,
                         delta: float = DEFAULT_DELTA) -> float:
    """Wasserstein distance W_q between two diagrams.

    Parameters
    ----------
    a, b : (N, 2) array_like of float
        ``(birth, death)`` rows, finite [value units].
    order : float, optional
        ``q`` >= 1 (default 2).
    delta : float, optional
        Relative error allowed (hera's auction stops within ``1 + delta``).

    Returns
    -------
    float
        ``(min over matchings of the sum of ||p - m(p)||_inf ** q) ** (1/q)`` [value units].
    """
    if not order >= 1:
        raise InputError(f"order must be >= 1, got {order}")
    if not delta > 0:
        raise InputError(f"delta must be > 0 (hera's Wasserstein is approximate), got {delta}")
    hera = require_hera()
    return float(hera.wasserstein_distance(_clean(a, "a"), _clean(b, "b"), order=float(order),
                                           delta=float(delta)))


def diagram_distance(a: ArrayLike, b: ArrayLike, metric: str = "w2") -> float:
    """:func:`bottleneck_distance` (``"bottleneck"``) or :func:`wasserstein_distance` of
    order 1 or 2 (``"w1"``, ``"w2"``) [value units]."""
    if metric == "bottleneck":
        return bottleneck_distance(a, b)
    if metric in ("w1", "w2"):
        return wasserstein_distance(a, b, order=float(metric[1]))
    raise InputError(f"metric must be one of {', '.join(METRICS)}, got {metric!r}")
