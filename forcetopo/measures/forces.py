"""Distribution of the normalized particle force: P(F̄) and Np(F̄).

``F̄ = F / <F>`` is ``Snapshot.normalized_force``: each disk's exposure-averaged sum of
``|F_n|`` over its contacts (wall contacts included) divided by the mean over the bulk disks.
"""

from __future__ import annotations

import numpy as np

from .._validation import as_bins, as_thresholds, as_values

__all__ = ["force_pdf", "count_above"]


def force_pdf(normalized_force: np.ndarray, bins: np.ndarray) -> np.ndarray:
    """Probability density P(F̄) of the normalized force on bins.

    Parameters
    ----------
    normalized_force : (N,) array_like of float
        ``F / <F>`` of each disk [1].
    bins : (B + 1,) array_like of float
        Strictly increasing bin edges [1]; each bin is ``[lo, hi)``, the last ``[lo, hi]``
        (as ``numpy.histogram``).

    Returns
    -------
    pdf : (B,) ndarray of float64
        ``count / (N * width)`` per bin, with ``N`` **all** disks, so that
        ``sum(pdf * width)`` is the fraction of disks inside the bins (1 when the bins cover
        every value) and ``N * sum over bins above F̄ of pdf * width`` is ``Np(F̄)``, as in
        the paper. Zeros for ``N = 0``.

    References
    ----------
    L. Kondic et al., EPL 97, 54001 (2012), Fig. 3a.

    Examples
    --------
    >>> force_pdf([0.5, 1.5, 1.5, 0.5], [0, 1, 2]).tolist()
    [0.5, 0.5]
    """
    values = as_values(normalized_force, "normalized_force")
    edges = as_bins(bins, "bins")
    counts, _ = np.histogram(values, bins=edges)
    if values.size == 0:
        return np.zeros(edges.size - 1)
    return counts / (values.size * np.diff(edges))


def count_above(normalized_force: np.ndarray, thresholds: np.ndarray) -> np.ndarray:
    """Np(F̄): the number of disks with ``F̄ > t`` at each threshold ``t``.

    Parameters
    ----------
    normalized_force : (N,) array_like of float
        ``F / <F>`` of each disk [1].
    thresholds : (T,) array_like of float
        Force thresholds F̄, any order [1].

    Returns
    -------
    np : (T,) ndarray of int64

    Notes
    -----
    Strictly greater, the comparison of the force images (``image > t``, docs/homology.md),
    so ``Np`` counts exactly the disks present in the thresholded image.

    Examples
    --------
    >>> count_above([0.0, 1.0, 2.0], [0.0, 1.0, 1.5]).tolist()
    [2, 1, 1]
    """
    values = np.sort(as_values(normalized_force, "normalized_force"))
    t = as_thresholds(thresholds)
    return (values.size - np.searchsorted(values, t, side="right")).astype(np.int64)
