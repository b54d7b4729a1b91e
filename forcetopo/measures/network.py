"""The contact network above a force threshold: components (B0) and wall-to-wall spanning.

At threshold ``t`` the network is the graph whose nodes are the disks with ``F̄ > t`` and
whose edges are their contacts (positive normal force) with each other. Its number of
connected components is the *network B0*; an isolated above-threshold disk is a component.
It is the twin of the image B0 (:func:`forcetopo.homology.betti_curve` of
:func:`forcetopo.raster.snapshot_image`): the image joins two disks when their gap is at most
one pixel, so the two agree once the pixels are finer than the smallest gap between
non-touching disks (``docs/measures.md``). The comparison ``F̄ > t`` is the image's.

All thresholds are done in one pass: edges are taken in descending order of
``min(F̄_i, F̄_j)`` (the level below which both ends are present) and merged by union-find;
``B0(t) = #{disks with F̄ > t} - #{merges at a level > t}``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ..errors import InputError
from .._validation import as_pairs, as_thresholds, as_values, check_snapshot_arrays
from .contacts import bulk_contacts, wall_contacts

if TYPE_CHECKING:
    from ..io import Snapshot

__all__ = [
    "NetworkCurve",
    "ClusterRatios",
    "network_curve",
    "network_components",
    "snapshot_network",
    "cluster_ratios",
    "contact_shifts",
]


class NetworkCurve(NamedTuple):
    """Contact-network measures of one packing at each threshold.

    Attributes
    ----------
    thresholds : (T,) ndarray of float64
        In the order given [1].
    b0 : (T,) ndarray of int64
        Connected components of the above-threshold contact network.
    n_above : (T,) ndarray of int64
        Disks with ``F̄ > t`` (``Np``).
    spans_x, spans_y : (T,) ndarray of bool
        Some component holds a disk touching the left wall and one touching the right wall
        (``spans_x``), or the bottom and the top wall (``spans_y``).
    """

    thresholds: np.ndarray
    b0: np.ndarray
    n_above: np.ndarray
    spans_x: np.ndarray
    spans_y: np.ndarray


def network_curve(values: np.ndarray, pairs: np.ndarray, thresholds: np.ndarray, *,
                  walls: np.ndarray | None = None,
                  shifts: np.ndarray | None = None) -> NetworkCurve:
    """Components and spanning of the above-threshold contact network, every threshold.

    Parameters
    ----------
    values : (N,) array_like of float
        Per-disk value, normally ``F̄ = F / <F>`` [1].
    pairs : (M, 2) array_like of int
        Disk-disk contacts (indices ``0..N-1``; wall rows are not allowed here).
    thresholds : (T,) array_like of float
        Thresholds, any order [1].
    walls : (N,) array_like of int, optional
        Wall bit mask of each disk (1 left, 2 right, 4 bottom, 8 top;
        :func:`~forcetopo.measures.wall_contacts`); default none, so nothing spans.
    shifts : (M, 2) array_like of int, optional
        A periodic box: contact ``k`` joins disk ``pairs[k, 0]`` to the image of
        ``pairs[k, 1]`` shifted by ``shifts[k]`` whole periods in x and y (the nearest
        image, :func:`contact_shifts`). A component then *spans in x* when it wraps around
        the box in x: a cycle of its contacts winds around the torus in x (likewise in y);
        ``walls`` must be None.

    Returns
    -------
    NetworkCurve

    Notes
    -----
    A disk is in the network at ``t`` when ``F̄ > t`` (strictly, as in the images). A
    component *spans in x* when it contains a disk in contact with the left wall and a disk
    in contact with the right wall (possibly the same disk); likewise in y.

    Examples
    --------
    A chain 0-1-2 whose middle disk is weak, and a lone disk 3:

    >>> c = network_curve([2.0, 0.5, 2.0, 1.0], [[0, 1], [1, 2]], [0.0, 0.8, 1.5])
    >>> c.b0.tolist(), c.n_above.tolist()
    ([2, 3, 2], [4, 3, 2])
    """
    values = as_values(values, "values")
    n = values.size
    pairs = as_pairs(pairs, n)
    t = as_thresholds(thresholds)
    if walls is None:
        bits = np.zeros(n, dtype=np.int64)
    else:
        bits = np.asarray(walls)
        if bits.shape != (n,) or bits.dtype.kind not in "iu":
            raise InputError(f"walls must be an (N,) integer bit mask with N = {n}, got "
                             f"shape {bits.shape} and dtype {bits.dtype}")
        bits = np.ascontiguousarray(bits, dtype=np.int64)
    ew = np.minimum(values[pairs[:, 0]], values[pairs[:, 1]])
    order = np.argsort(-ew, kind="stable")
    ei = np.ascontiguousarray(pairs[order, 0])
    ej = np.ascontiguousarray(pairs[order, 1])
    ew = np.ascontiguousarray(ew[order])
    from . import _kernels  # Numba is loaded on first use, not on import

    union_w = np.empty(ew.size, dtype=np.float64)
    count, crit_x, crit_y = _kernels.kruskal_descending(n, ei, ej, ew, values, bits, union_w)
    if shifts is not None:
        if walls is not None:
            raise InputError("a periodic box has no walls: give walls= or shifts=, not both")
        sh = np.asarray(shifts)
        if sh.shape != (pairs.shape[0], 2) or sh.dtype.kind not in "iu":
            raise InputError(f"shifts must be an (M, 2) integer array with M = "
                             f"{pairs.shape[0]}, got shape {sh.shape} and dtype {sh.dtype}")
        sh = sh.astype(np.int64)
        crit_x, crit_y = _kernels.kruskal_wrapping(
            n, ei, ej, ew, np.ascontiguousarray(sh[order, 0]),
            np.ascontiguousarray(sh[order, 1]))
    merged = np.sort(union_w[:count])
    above = np.sort(values)
    n_above = above.size - np.searchsorted(above, t, side="right")
    n_merged = merged.size - np.searchsorted(merged, t, side="right")
    return NetworkCurve(thresholds=t, b0=(n_above - n_merged).astype(np.int64),
                        n_above=n_above.astype(np.int64), spans_x=t < crit_x,
                        spans_y=t < crit_y)


def network_components(values: np.ndarray, pairs: np.ndarray,
                       thresholds: np.ndarray) -> np.ndarray:
    """Network B0: components of the contact network of disks with ``F̄ > t``.

    Parameters
    ----------
    values : (N,) array_like of float
        Per-disk value, normally ``F̄`` [1].
    pairs : (M, 2) array_like of int
        Disk-disk contacts.
    thresholds : (T,) array_like of float
        Any order [1].

    Returns
    -------
    b0 : (T,) ndarray of int64

    Examples
    --------
    Two separated pairs:

    >>> network_components([1, 1, 1, 1], [[0, 1], [2, 3]], [0.5]).tolist()
    [2]
    """
    return network_curve(values, pairs, thresholds).b0


def snapshot_network(snapshot: Snapshot, thresholds: np.ndarray, *,
                     repulsive_only: bool = True) -> NetworkCurve:
    """:func:`network_curve` of a snapshot: ``F̄ = snapshot.normalized_force``, contacts with
    a positive normal force, walls from the wall contacts.

    Parameters
    ----------
    snapshot : forcetopo.io.Snapshot
    thresholds : (T,) array_like of float
        Force thresholds F̄ [1].
    repulsive_only : bool, optional
        False: use every recorded (overlapping) pair, also those whose dashpot pulls at the
        snapshot step: the geometric contacts the force image joins.

    Returns
    -------
    NetworkCurve
    """
    check_snapshot_arrays(snapshot, fields=("force",))
    pairs = bulk_contacts(snapshot, repulsive_only=repulsive_only)
    if getattr(snapshot, "is_periodic", False):
        return network_curve(snapshot.normalized_force, pairs, thresholds,
                             shifts=contact_shifts(snapshot, pairs))
    return network_curve(snapshot.normalized_force, pairs, thresholds,
                         walls=wall_contacts(snapshot, repulsive_only=repulsive_only))


def contact_shifts(snapshot: Snapshot, pairs: np.ndarray) -> np.ndarray:
    """Whole periods ``(kx, ky)`` by which the second disk of each pair is shifted to its
    nearest image to the first, in a periodic box (zeros along a non-periodic direction).

    Parameters
    ----------
    snapshot : forcetopo.io.Snapshot
        Uses ``positions``, ``periodic`` and ``box`` [d_ave].
    pairs : (M, 2) array_like of int
        Disk indices.

    Returns
    -------
    (M, 2) ndarray of int64
        ``round((p_i - p_j) / L)`` per periodic direction: the image ``p_j + k L`` is the
        one nearest to ``p_i``.
    """
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    pos = np.asarray(snapshot.positions, dtype=np.float64)
    box = np.asarray(snapshot.box, dtype=np.float64)
    out = np.zeros(pairs.shape, dtype=np.int64)
    for axis in range(2):
        if snapshot.periodic[axis]:
            length = box[2 * axis + 1] - box[2 * axis]
            if not (np.isfinite(length) and length > 0):
                raise InputError(f"the snapshot is periodic but its box {box.tolist()} is not "
                                 "a cell; check the run file")
            d = pos[pairs[:, 0], axis] - pos[pairs[:, 1], axis]
            out[:, axis] = np.round(d / length).astype(np.int64)
    return out


class ClusterRatios(NamedTuple):
    """The paper's normalized cluster counts at each threshold (NaN where undefined).

    Attributes
    ----------
    b0_over_n : (T,) ndarray of float64
        ``B0 / N`` (Figs. 2, 4).
    b0_over_np : (T,) ndarray of float64
        ``B0 / Np``, the inverse mean cluster size (Figs. 3d, 5); NaN where ``Np = 0``.
    mean_cluster_size : (T,) ndarray of float64
        ``Np / B0``, disks per cluster (Fig. 3b); NaN where ``B0 = 0``.
    """

    b0_over_n: np.ndarray
    b0_over_np: np.ndarray
    mean_cluster_size: np.ndarray


def cluster_ratios(b0: np.ndarray, n_above: np.ndarray, n: float) -> ClusterRatios:
    """``B0/N``, ``B0/Np`` and ``Np/B0`` from B0 and Np curves (single or ensemble-mean).

    Parameters
    ----------
    b0 : (T,) array_like of float
        Number of clusters (network or image B0).
    n_above : (T,) array_like of float
        ``Np``, the number of disks with ``F̄ > t``.
    n : float
        Number of bulk disks ``N``.

    Returns
    -------
    ClusterRatios

    Examples
    --------
    >>> r = cluster_ratios([4, 2, 0], [8, 2, 0], 10)
    >>> r.b0_over_n.tolist(), r.mean_cluster_size.tolist()[:2]
    ([0.4, 0.2, 0.0], [2.0, 1.0])
    """
    b0 = np.asarray(b0, dtype=np.float64)
    npa = np.asarray(n_above, dtype=np.float64)
    if b0.shape != npa.shape:
        raise InputError(f"b0 and n_above must have the same shape, got {b0.shape} and "
                         f"{npa.shape}")
    n = float(n)
    if not n > 0:
        raise InputError(f"n must be > 0 (the number of disks), got {n}")
    with np.errstate(divide="ignore", invalid="ignore"):
        over_np = np.where(npa > 0, b0 / np.where(npa > 0, npa, 1.0), np.nan)
        size = np.where(b0 > 0, npa / np.where(b0 > 0, b0, 1.0), np.nan)
    return ClusterRatios(b0_over_n=b0 / n, b0_over_np=over_np, mean_cluster_size=size)
