"""Persistence pairs of the superlevel filtration of a grey image (closed-pixel convention)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from . import _kernels
from .._validation import as_image, as_thresholds, check_homology_size
from .curves import _keys
from .torus import torus_persistence, torus_values

__all__ = ["PersistencePairs", "persistence_pairs"]


def _count_alive(pairs: np.ndarray, thresholds: np.ndarray) -> np.ndarray:
    """Number of pairs with ``death <= t < birth`` for each threshold ``t``."""
    births = np.sort(pairs[:, 0])
    deaths = np.sort(pairs[:, 1])
    born = births.size - np.searchsorted(births, thresholds, side="right")  # birth > t
    dead_too = deaths.size - np.searchsorted(deaths, thresholds, side="right")  # death > t
    return (born - dead_too).astype(np.int64)


class PersistencePairs(NamedTuple):
    """Birth and death levels of the components and holes of the superlevel filtration.

    The filtration is the family of foreground sets ``image >= s`` as ``s`` decreases; a
    class born at level ``birth`` and dying at level ``death`` (``birth > death``) exists in
    ``image > t`` exactly for ``death <= t < birth``.

    Attributes
    ----------
    components : (N0, 2) ndarray of float64
        ``(birth, death)`` of each 8-connected foreground component, sorted by decreasing
        birth. A component is born at its highest pixel and dies when it merges into one born
        earlier (elder rule); the one essential component has death ``-inf`` [image units].
    holes : (N1, 2) ndarray of float64
        ``(birth, death)`` of each hole: born when a loop of foreground pixels closes around
        it, dead when its last (lowest) pixel becomes foreground, sorted by decreasing
        birth [image units]. On a torus (``periodic=True``) the network loops: loops that
        bound a region of the torus.
    wraps : (N2, 2) ndarray of float64
        Periodic images only (empty otherwise): the torus's own loops, the two independent
        loops winding around the torus, ``(birth, -inf)``, born where the foreground first
        winds around it in one direction and in a second one [image units].
    """

    components: np.ndarray
    holes: np.ndarray
    wraps: np.ndarray = np.zeros((0, 2))

    def betti(self, thresholds: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Betti numbers ``(b0, b1)`` of ``image > t`` for each threshold, from the pairs.

        Parameters
        ----------
        thresholds : (T,) array_like of float
            Thresholds [image units].

        Returns
        -------
        b0, b1 : (T,) ndarray of int64
            Numbers of components and of all holes (no ``min_hole_area``).
        """
        thr = as_thresholds(thresholds)
        return _count_alive(self.components, thr), _count_alive(self.holes, thr)


def _sorted_pairs(births: np.ndarray, deaths: np.ndarray, n: int) -> np.ndarray:
    """The first ``n`` ``(birth, death)`` pairs, by decreasing birth, then death."""
    pairs = np.column_stack([births[:n], deaths[:n]])
    order = np.lexsort((-pairs[:, 1], -pairs[:, 0]))
    return pairs[order]


def _pairs_of_ranks(rank_values: np.ndarray, births: np.ndarray, deaths: np.ndarray,
                    n: int) -> np.ndarray:
    """:func:`_sorted_pairs` of pairs given as ranks into ``rank_values`` (rank -1:
    ``-inf``)."""
    levels = np.concatenate([[-np.inf], rank_values])
    return _sorted_pairs(levels[births[:n] + 1], levels[deaths[:n] + 1], n)


def persistence_pairs(image: ArrayLike, *, periodic: bool = False) -> PersistencePairs:
    """Persistence pairs (dimensions 0 and 1) of the superlevel filtration of an image.

    Parameters
    ----------
    image : (H, W) array_like of float, int or bool
        Grey image [image units].
    periodic : bool, optional
        The image is a torus (its last row touches its first, its last column its first):
        GUDHI's ``PeriodicCubicalComplex``; ``holes`` are the network loops and ``wraps``
        the torus's own loops (:mod:`forcetopo.homology.torus`).

    Returns
    -------
    PersistencePairs
        ``components`` and ``holes``, each an ``(N, 2)`` array of ``(birth, death)``
        levels; pairs with ``birth == death`` are left out.

    Raises
    ------
    InputError
        If ``image`` is not 2-D, is empty or holds NaN/inf.

    Notes
    -----
    Pixels are closed unit squares (8-connected foreground, 4-connected holes), the
    convention of :func:`~forcetopo.homology.betti_curve`, whose ``b0`` and ``b1_raw`` are
    the numbers of pairs with ``death <= t < birth``. The diagram equals GUDHI's
    ``CubicalComplex(top_dimensional_cells=-image)`` persistence with signs flipped.
    The image is first cut into plateaus (4-connected regions of equal value), and the same
    walk over pairs of rows records which runs touch; components come from a union-find over
    8-adjacent plateaus in decreasing value, holes from one over 4-adjacent plateaus in
    increasing value with a node for the outside (Alexander duality), both over edge lists
    counting-sorted by the rank of their value, with the repeats of a pair (one per row
    along a shared boundary) mostly dropped. Time O(HW + R + G log G) for R runs and G
    plateaus (0.06 s of CPU for a 2048² force image, about 30x Cubical Ripser, see
    ``docs/benchmarks.md``); memory beyond the image about 45 bytes per run (27 MiB at
    2048², 0.8x a float64 image). Images with few plateaus (runs of equal value shorter
    than two pixels on average, e.g. noise) are done pixel by pixel instead, after a full
    sort: O(HW log HW).

    Examples
    --------
    >>> import numpy as np
    >>> from forcetopo.homology import persistence_pairs
    >>> pairs = persistence_pairs(np.array([[3, 0, 2]], dtype=float))
    >>> pairs.components.tolist()
    [[3.0, -inf], [2.0, 0.0]]
    >>> pairs.holes.shape
    (0, 2)
    """
    img = as_image(image)
    check_homology_size(img.shape, "image")
    if periodic:
        return _torus_pairs(img)
    return _persistence_pairs(img, method="auto")


def _torus_pairs(img: np.ndarray) -> PersistencePairs:
    """:func:`persistence_pairs` of a validated image on the torus."""
    components, holes, wraps = torus_persistence(torus_values(img), img.shape)
    return PersistencePairs(components=components, holes=holes, wraps=wraps)


def _by_pixels(values: np.ndarray, height: int, width: int) -> PersistencePairs:
    """Union-finds over pixels in sorted order: for images with few plateaus (noise)."""
    n = values.size
    increasing = np.argsort(values, kind="stable").astype(np.int32)
    births = np.empty(n + 1, dtype=np.float64)
    deaths = np.empty(n + 1, dtype=np.float64)
    n_holes = _kernels.pixel_hole_pairs(values, height, width, increasing, births, deaths)
    holes = _sorted_pairs(births, deaths, n_holes)
    decreasing = increasing[::-1].copy()
    n_comp = _kernels.pixel_component_pairs(values, height, width, decreasing, births, deaths)
    components = _sorted_pairs(births, deaths, n_comp)
    return PersistencePairs(components=components, holes=holes)


def _persistence_pairs(img: np.ndarray, *, method: str) -> PersistencePairs:
    """``method``: "regions", "pixels", or "auto" (pixels when runs of equal value average
    under two pixels, where the region graph is as big as the image and slower)."""
    height, width = img.shape
    flat = img.ravel()
    values = np.asarray(flat, dtype=np.float64)
    keys = _keys(flat)
    # plateaus: 4-connected regions of equal value, found run by run
    run_start = np.empty(flat.size + 1, dtype=np.int32)
    row_first = np.empty(height + 1, dtype=np.int32)
    n_runs = _kernels.value_runs(keys, height, width, run_start, row_first)
    if method == "pixels" or (method == "auto" and 2 * n_runs > flat.size):
        del run_start
        return _by_pixels(values, height, width)
    run_start = run_start[:n_runs + 1].copy()
    region = np.empty(n_runs, dtype=np.int32)
    adjacent_a, adjacent_b = (np.empty(3 * n_runs, dtype=np.int32) for _ in range(2))
    corner_a, corner_b = (np.empty(n_runs, dtype=np.int32) for _ in range(2))
    n_adjacent, n_corners = _kernels.value_plateaus(height, width, keys, run_start,
                                                    row_first, region, adjacent_a,
                                                    adjacent_b, corner_a, corner_b)
    region_size = np.empty(n_runs, dtype=np.int32)
    region_first = np.empty(n_runs, dtype=np.int32)  # first pixel (that of its first run)
    region_border = np.empty(n_runs, dtype=np.bool_)
    n_regions = _kernels.label_regions(height, width, run_start, run_start[:-1], region,
                                       region_size, region_first, region_border)
    del run_start
    region_value = values[region_first[:n_regions]]
    rank_values, rank = np.unique(region_value, return_inverse=True)
    rank = rank.ravel().astype(np.int32)
    # the edges of both union-finds, bucketed by the rank of their weight
    hole_a, hole_b, hole_starts, comp_a, comp_b, comp_starts = _kernels.plateau_edges(
        region, rank, rank_values.size, region_border[:n_regions], adjacent_a[:n_adjacent],
        adjacent_b[:n_adjacent], corner_a[:n_corners], corner_b[:n_corners])
    del region, adjacent_a, adjacent_b, corner_a, corner_b
    births = np.empty(n_regions + 1, dtype=np.int32)
    deaths = np.empty(n_regions + 1, dtype=np.int32)
    # holes: background regions merge at the larger value, border regions with the outside
    n_holes = _kernels.hole_pairs(rank, hole_a, hole_b, hole_starts, births, deaths)
    holes = _pairs_of_ranks(rank_values, births, deaths, n_holes)
    del hole_a, hole_b
    # components: foreground regions merge at the smaller value
    n_comp = _kernels.component_pairs(rank, comp_a, comp_b, comp_starts, births, deaths)
    components = _pairs_of_ranks(rank_values, births, deaths, n_comp)
    return PersistencePairs(components=components, holes=holes)
