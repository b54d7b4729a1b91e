"""Cubical homology of periodic images: Betti numbers and persistence on the flat torus.

A force image of a periodic box is a torus: its last row touches its first and its last
column its first. Its loops are of two kinds (``docs/homology.md``, "Periodic images"):

- **network loops** (``b1``, ``b1_raw``, ``holes``): loops of the foreground that bound a
  region of the torus — the holes of the force network, as in a walled image. There are
  ``k - 1`` of them for ``k`` background components (4-connected across the seams), any
  one of which may be taken as the "outside"; ``min_hole_area`` leaves out the components
  smaller than it, not counting the largest.
- **torus loops** (``b1_wrap``, ``wraps``): loops that wind around the torus and bound
  nothing, 0, 1 or 2 independent ones (the rank of the image of the foreground's H1 in the
  torus's H1 = Z²). A force chain that percolates across the box and joins itself through
  the seam is one; the whole image (every pixel foreground) has two.

The first Betti number of the foreground, what GUDHI's ``PeriodicCubicalComplex`` reports,
is ``b1_raw + b1_wrap``; ``b2`` is 1 only when every pixel is foreground.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from . import _torus_kernels
from .._validation import as_binary, as_min_hole_area, check_homology_size

__all__ = ["TorusBetti", "torus_betti", "torus_betti_arrays", "torus_persistence",
           "torus_values"]



class TorusBetti(NamedTuple):
    """Betti numbers of a binary image on the torus.

    Attributes
    ----------
    b0 : int
        Foreground components (8-connected across the seams).
    b1 : int
        Network loops: loops that bound a region of the torus (background components minus
        one, those smaller than ``min_hole_area`` pixels left out).
    b1_wrap : int
        Torus loops: independent loops winding around the torus (0, 1 or 2).
    b2 : int
        1 if every pixel is foreground (the closed torus), else 0.
    """

    b0: int
    b1: int
    b1_wrap: int
    b2: int


def torus_values(img: np.ndarray, name: str = "image") -> np.ndarray:
    """A validated image (:func:`forcetopo._validation.as_image`) as flat float64, the values the
    torus kernels compare (``image > np.float64(t)``, as the walled ones do)."""
    check_homology_size(img.shape, name)
    return np.ascontiguousarray(img.ravel(), dtype=np.float64)


def _pairs(births, deaths, n):
    pairs = np.column_stack([births[:n], deaths[:n]])
    order = np.lexsort((-pairs[:, 1], -pairs[:, 0]))
    return pairs[order]


def torus_persistence(values: np.ndarray, shape: tuple[int, int], *,
                      increasing: np.ndarray | None = None, holes: bool = True):
    """``(components, holes, wraps)`` of the superlevel filtration of a validated float64
    image (flattened) on the torus; see :func:`forcetopo.homology.persistence_pairs`.
    ``increasing``: the pixels by increasing value, if already sorted; ``holes=False``
    skips the network loops (None in their place)."""
    height, width = shape
    n = height * width
    if increasing is None:
        increasing = np.argsort(values, kind="stable")
    decreasing = np.ascontiguousarray(increasing[::-1])
    births = np.empty(n + 1, dtype=np.float64)
    deaths = np.empty(n + 1, dtype=np.float64)
    wrap_births = np.full(2, np.nan)
    n_comp = _torus_kernels.torus_component_pairs(values, height, width, decreasing, births,
                                                  deaths, wrap_births)
    components = _pairs(births, deaths, n_comp)
    # the essential component: born at the highest pixel, never dies
    components = np.concatenate([[[float(values[decreasing[0]]), -np.inf]], components])
    components = components[np.lexsort((-components[:, 1], -components[:, 0]))]
    wraps = np.column_stack([wrap_births, np.full(2, -np.inf)])
    if not holes:
        return components, None, wraps
    n_holes = _torus_kernels.torus_hole_pairs(values, height, width, increasing, births,
                                              deaths)
    return components, _pairs(births, deaths, n_holes), wraps


def torus_betti_arrays(values: np.ndarray, shape: tuple[int, int], thresholds: np.ndarray,
                       min_hole_area: int):
    """``(b0, b1, b1_raw, b1_wrap, foreground)`` at each strictly increasing threshold, for a
    validated float64 image (flattened) on the torus."""
    height, width = shape
    n = height * width
    increasing = np.argsort(values, kind="stable")
    components, _, wraps = torus_persistence(values, shape, increasing=increasing, holes=False)
    births = np.sort(components[:, 0])
    deaths = np.sort(components[:, 1])
    t = thresholds
    b0 = (births.size - np.searchsorted(births, t, side="right")) \
        - (deaths.size - np.searchsorted(deaths, t, side="right"))
    b1_wrap = (wraps[0, 0] > t).astype(np.int64) + (wraps[1, 0] > t).astype(np.int64)
    n_all = np.empty(t.size, dtype=np.int64)
    n_large = np.empty(t.size, dtype=np.int64)
    _torus_kernels.torus_background_counts(values, height, width, increasing, t,
                                           int(min(min_hole_area, n + 1)), n_all, n_large)
    b1_raw = np.maximum(n_all - 1, 0)
    b1 = np.maximum(n_large - 1, 0)
    sorted_values = values[increasing]
    foreground = n - np.searchsorted(sorted_values, t, side="right")
    return (b0.astype(np.int64), b1.astype(np.int64), b1_raw.astype(np.int64),
            b1_wrap.astype(np.int64), foreground.astype(np.int64))


def torus_betti(binary: ArrayLike, *, min_hole_area: int = 0) -> TorusBetti:
    """Betti numbers of a binary image on the torus (both directions periodic).

    Parameters
    ----------
    binary : (H, W) array_like of bool
        Foreground mask; row ``H - 1`` touches row 0 and column ``W - 1`` column 0.
    min_hole_area : int, optional
        Network loops around fewer background pixels than this are not counted [pixels].

    Returns
    -------
    TorusBetti
        ``b0``, ``b1`` (network loops), ``b1_wrap`` (torus loops), ``b2``.

    Examples
    --------
    >>> import numpy as np
    >>> from forcetopo.homology import torus_betti
    >>> stripe = np.zeros((4, 5), dtype=bool); stripe[1] = True  # wraps around once
    >>> tuple(torus_betti(stripe))
    (1, 0, 1, 0)
    """
    mask = as_binary(binary)
    area = as_min_hole_area(min_hole_area)
    check_homology_size(mask.shape, "binary")
    values = np.ascontiguousarray(mask.ravel(), dtype=np.float64)
    b0, b1, _, wrap, fg = torus_betti_arrays(values, mask.shape, np.array([0.5]), area)
    return TorusBetti(int(b0[0]), int(b1[0]), int(wrap[0]), int(fg[0] == values.size))
