"""Percolation: does an above-threshold cluster span the box, and the percolation threshold.

Spanning (per snapshot, per threshold) is computed with the network components
(:func:`forcetopo.measures.network_curve`): a cluster *spans in x* when it contains a disk in
contact with the left wall and a disk in contact with the right wall, *in y* likewise with the
bottom and top walls. The paper's percolation threshold is the ensemble-level F̄(ρ) at which
more than half of the realizations span in x or in y (:func:`percolation_threshold`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError
from .._validation import as_thresholds
from .network import snapshot_network

if TYPE_CHECKING:
    from ..io import Snapshot

__all__ = ["spans", "spanning_fraction", "percolation_threshold"]


def spans(snapshot: Snapshot, thresholds: np.ndarray) -> np.ndarray:
    """Whether some cluster of disks with ``F̄ > t`` spans the box in x or in y.

    Parameters
    ----------
    snapshot : forcetopo.io.Snapshot
    thresholds : (T,) array_like of float
        Force thresholds F̄ [1].

    Returns
    -------
    spanning : (T,) ndarray of bool
        ``spans_x | spans_y`` of :func:`~forcetopo.measures.snapshot_network`.
    """
    curve = snapshot_network(snapshot, thresholds)
    return curve.spans_x | curve.spans_y


def spanning_fraction(spans_x: np.ndarray, spans_y: np.ndarray) -> np.ndarray:
    """Fraction of realizations with a cluster spanning in x or in y.

    Parameters
    ----------
    spans_x, spans_y : (R, T) array_like of bool
        Per realization (rows) and threshold (columns).

    Returns
    -------
    fraction : (T,) ndarray of float64
    """
    sx = np.asarray(spans_x, dtype=bool)
    sy = np.asarray(spans_y, dtype=bool)
    if sx.shape != sy.shape or sx.ndim != 2 or sx.shape[0] == 0:
        raise InputError(f"spans_x and spans_y must be (R, T) arrays of the same shape with "
                         f"R >= 1, got {sx.shape} and {sy.shape}")
    return np.mean(sx | sy, axis=0)


def percolation_threshold(thresholds: np.ndarray, span_fraction: np.ndarray) -> float:
    """The percolation threshold: first F̄ at which the spanning fraction drops to <= 1/2.

    Parameters
    ----------
    thresholds : (T,) array_like of float
        Force thresholds F̄ [1], strictly increasing.
    span_fraction : (T,) array_like of float
        Fraction of realizations with a cluster spanning in x or in y at each threshold
        (:func:`spanning_fraction`), in ``[0, 1]``.

    Returns
    -------
    float
        ``thresholds[k]`` for the first ``k`` with ``span_fraction[k] <= 0.5`` that follows a
        threshold with ``span_fraction > 0.5``: more than half of the realizations span at
        every threshold of the grid below it. NaN when the fraction never exceeds 1/2 (no
        percolation at any F̄ of the grid) or never drops back to 1/2 (spanning up to the
        last threshold).

    Notes
    -----
    Spanning can only be lost as F̄ grows (the above-threshold network shrinks), so for one
    realization ``spans`` is a step function and the fraction is non-increasing; the result
    is on the grid (resolution: the grid step).

    References
    ----------
    L. Kondic et al., EPL 97, 54001 (2012), Fig. 3b: "the F̄(ρ) at which more than half of
    the realizations possess a system-spanning cluster in the x- or y-direction".

    Examples
    --------
    >>> percolation_threshold([0.0, 0.5, 1.0, 1.5], [1.0, 0.75, 0.5, 0.0])
    1.0
    """
    t = as_thresholds(thresholds)
    f = np.asarray(span_fraction, dtype=np.float64)
    if f.shape != t.shape:
        raise InputError(f"span_fraction must have the shape of thresholds {t.shape}, got "
                         f"{f.shape}")
    if t.size > 1 and not np.all(np.diff(t) > 0):
        raise InputError("thresholds must be strictly increasing")
    if not np.all((f >= 0) & (f <= 1)):
        raise InputError("span_fraction must be fractions in [0, 1] (no NaN)")
    above = f > 0.5
    if not above.any():
        return float("nan")
    first_above = int(np.argmax(above))
    after = np.nonzero(~above[first_above:])[0]
    if after.size == 0:
        return float("nan")
    return float(t[first_above + after[0]])
