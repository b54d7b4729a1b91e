"""Persistence pairs of the superlevel filtration of a grey image (closed-pixel convention)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from . import _kernels
from ._validation import as_image, as_thresholds
from .curves import _check_size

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
        birth [image units].
    """

    components: np.ndarray
    holes: np.ndarray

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
    pairs = np.column_stack([births[:n], deaths[:n]])
    order = np.lexsort((-pairs[:, 1], -pairs[:, 0]))
    return pairs[order]


def persistence_pairs(image: ArrayLike) -> PersistencePairs:
    """Persistence pairs (dimensions 0 and 1) of the superlevel filtration of an image.

    Parameters
    ----------
    image : (H, W) array_like of float, int or bool
        Grey image [image units].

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
    Components come from a union-find over pixels in decreasing value, holes from one over
    background pixels in increasing value with a node for the outside (Alexander duality).
    Time O(HW log HW) (a full sort of the pixel values).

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
    _check_size(img.shape, "image")
    height, width = img.shape
    values = img.ravel().astype(np.float64)
    n = values.size
    increasing = np.argsort(values, kind="stable").astype(np.int32)
    births = np.empty(n + 1, dtype=np.float64)
    deaths = np.empty(n + 1, dtype=np.float64)
    n_holes = _kernels.hole_pairs(values, height, width, increasing, births, deaths)
    holes = _sorted_pairs(births, deaths, n_holes)
    decreasing = increasing[::-1].copy()
    n_comp = _kernels.component_pairs(values, height, width, decreasing, births, deaths)
    components = _sorted_pairs(births, deaths, n_comp)
    return PersistencePairs(components=components, holes=holes)
