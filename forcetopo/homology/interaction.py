"""The interaction complex of a contact network and its persistence diagrams.

The *interaction complex* (Kramár, Goullet, Kondic and Mischaikow, Physica D 283, 37 (2014)) is
the flag complex of the contact network: a vertex per disk that has a contact, an edge per
disk-disk contact, a triangle per three mutually touching disks. It is filtered by force from
the top down (superlevel filtration): an edge enters at its contact's normal force ``f̄``, a
vertex at the largest force of its contacts (so it enters with its strongest edge), a triangle
with its weakest edge. See ``docs/homology.md`` for the conventions.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from . import _flag_kernels
from .persistence import PersistencePairs, _sorted_pairs

if TYPE_CHECKING:
    from ..io import Snapshot

__all__ = ["InteractionComplex", "interaction_complex", "snapshot_interaction_complex",
           "interaction_pairs"]


class InteractionComplex(NamedTuple):
    """The flag complex of a weighted contact graph, with the value each simplex enters at.

    Attributes
    ----------
    n_vertices : int
        Number of disks (vertices ``0..n_vertices-1``; disks without a contact are not in the
        complex and have value NaN).
    vertex_values : (n_vertices,) ndarray of float64
        Largest value of each vertex's edges (NaN for a vertex without edges) [1].
    edges : (E, 2) ndarray of int64
        ``(a, b)`` with ``a < b``, sorted.
    edge_values : (E,) ndarray of float64
        Normalised contact force ``f̄`` of each edge [1].
    triangles : (K, 3) ndarray of int64
        ``(a, b, c)``, ``a < b < c``, of every three mutually adjacent vertices.
    triangle_edges : (K, 3) ndarray of int64
        Row numbers in ``edges`` of each triangle's ``ab``, ``ac`` and ``bc``.
    triangle_values : (K,) ndarray of float64
        Smallest value of each triangle's edges [1].
    normalization : float
        The force every value was divided by (mean contact force; 1 for ``normalize="none"``)
        [force units].
    """

    n_vertices: int
    vertex_values: np.ndarray
    edges: np.ndarray
    edge_values: np.ndarray
    triangles: np.ndarray
    triangle_edges: np.ndarray
    triangle_values: np.ndarray
    normalization: float


def interaction_complex(pairs: ArrayLike, forces: ArrayLike, n_vertices: int, *,
                        normalize: str = "mean") -> InteractionComplex:
    """Build the interaction (flag) complex of a contact network.

    Parameters
    ----------
    pairs : (M, 2) array_like of int
        The two disks of each contact (``0..n_vertices-1``, any order, each pair once).
    forces : (M,) array_like of float
        Normal force of each contact, ``> 0`` [force units].
    n_vertices : int
        Number of disks.
    normalize : {"mean", "none"}, optional
        ``"mean"`` (default): divide by the mean of ``forces``, so values are ``f̄ = f / <f>``
        over the contacts given; ``"none"``: keep the forces as they are.

    Returns
    -------
    InteractionComplex

    Raises
    ------
    InputError
        Indices out of range, a disk paired with itself, a pair listed twice, a force that
        is not finite or not positive, an unknown ``normalize``.

    Notes
    -----
    Triangles are found by intersecting sorted neighbour lists, O(sum over edges of the
    smaller degree). Contact networks of disks in the plane have at most a few triangles per
    disk, so building the complex costs O(M log M) (the sort).
    """
    if normalize not in ("mean", "none"):
        raise InputError(f"normalize must be 'mean' or 'none', got {normalize!r}")
    n = int(n_vertices)
    if n < 0:
        raise InputError(f"n_vertices must be >= 0, got {n}")
    edges = np.asarray(pairs)
    if edges.size == 0:
        edges = np.zeros((0, 2), dtype=np.int64)
    if edges.ndim != 2 or edges.shape[1] != 2 or edges.dtype.kind not in "iu":
        raise InputError(f"pairs must be an (M, 2) integer array, got shape {edges.shape} "
                         f"and dtype {edges.dtype}")
    values = np.asarray(forces, dtype=np.float64).reshape(-1)
    if values.shape[0] != edges.shape[0]:
        raise InputError(f"forces has {values.shape[0]} entries for {edges.shape[0]} pairs; "
                         "give one force per contact")
    edges = np.sort(edges.astype(np.int64), axis=1)
    if edges.shape[0]:
        if edges.min() < 0 or edges.max() >= n:
            raise InputError(f"pairs must index disks 0..{n - 1}, got values in "
                             f"[{edges.min()}, {edges.max()}] (drop wall contacts first)")
        if np.any(edges[:, 0] == edges[:, 1]):
            raise InputError("pairs pairs a disk with itself; each contact joins two disks")
    if not np.all(np.isfinite(values)) or np.any(values <= 0):
        raise InputError("forces must be finite and > 0 (keep only repulsive contacts, "
                         "normal force > 0)")
    order = np.lexsort((edges[:, 1], edges[:, 0]))
    edges, values = edges[order], values[order]
    if edges.shape[0] > 1 and np.any(np.all(edges[1:] == edges[:-1], axis=1)):
        raise InputError("pairs lists a disk pair twice (in either order); each contact must "
                         "appear once")
    norm = float(values.mean()) if (normalize == "mean" and values.size) else 1.0
    values = values / norm
    vertex_values = np.full(n, -np.inf)
    np.maximum.at(vertex_values, edges[:, 0], values)
    np.maximum.at(vertex_values, edges[:, 1], values)
    vertex_values[np.isneginf(vertex_values)] = np.nan
    # CSR adjacency, neighbours sorted
    ends = np.concatenate([edges[:, 0], edges[:, 1]])
    others = np.concatenate([edges[:, 1], edges[:, 0]])
    ids = np.concatenate([np.arange(edges.shape[0]), np.arange(edges.shape[0])])
    by = np.lexsort((others, ends))
    nbr = np.ascontiguousarray(others[by])
    nbr_edge = np.ascontiguousarray(ids[by])
    start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(ends, minlength=n), out=start[1:])
    a = np.ascontiguousarray(edges[:, 0])
    b = np.ascontiguousarray(edges[:, 1])
    none = np.empty((0, 3), dtype=np.int64)
    k = _flag_kernels.triangles(a, b, start, nbr, nbr_edge, False, none, none)
    tri = np.empty((k, 3), dtype=np.int64)
    tri_edges = np.empty((k, 3), dtype=np.int64)
    _flag_kernels.triangles(a, b, start, nbr, nbr_edge, True, tri, tri_edges)
    tri_values = values[tri_edges].min(axis=1) if k else np.zeros(0)
    return InteractionComplex(n_vertices=n, vertex_values=vertex_values, edges=edges,
                              edge_values=values, triangles=tri, triangle_edges=tri_edges,
                              triangle_values=tri_values, normalization=norm)


def snapshot_interaction_complex(snapshot: Snapshot, *,
                                 normalize: str = "mean") -> InteractionComplex:
    """The interaction complex of a snapshot's contact network at the snapshot step.

    Parameters
    ----------
    snapshot : forcetopo.io.Snapshot
        Uses ``contacts`` and ``contact_normal_force``: the disk-disk rows with a positive
        (repulsive) normal force are the edges; wall contacts are left out.
    normalize : {"mean", "none"}, optional
        As in :func:`interaction_complex` (the mean is over those disk-disk contacts).

    Returns
    -------
    InteractionComplex
    """
    from .._validation import contact_pairs_and_forces

    # checked here rather than by measures' snapshot_contact_rows, whose duplicate check
    # (np.unique over rows) takes 0.65 s at N = 40,000; interaction_complex refuses
    # repeated pairs and self-contacts itself, by one sort
    pairs, fn = contact_pairs_and_forces(snapshot)
    keep = (pairs >= 0).all(axis=1) & (fn > 0)
    return interaction_complex(pairs[keep], fn[keep], snapshot.n, normalize=normalize)


def interaction_pairs(complex_: InteractionComplex, *, lowest: float = 0.0) -> PersistencePairs:
    """Persistence diagrams (PD0, PD1) of the superlevel filtration of an interaction complex.

    Parameters
    ----------
    complex_ : InteractionComplex
        From :func:`interaction_complex` or :func:`snapshot_interaction_complex`.
    lowest : float, optional
        The level at which classes that never die are said to die (default 0, the lowest
        force); must not exceed any value of the complex [1].

    Returns
    -------
    PersistencePairs
        ``components`` (PD0) and ``holes`` (PD1, the loops of the network not filled by
        triangles), ``(birth, death)`` rows with ``birth > death``, sorted by decreasing
        birth. Each connected component of the network has one class dying at ``lowest``
        (born at its strongest contact); each loop that no sequence of triangles fills dies
        at ``lowest`` too. Pairs with ``birth == death`` are left out.

    Notes
    -----
    PD0 by union-find over the edges in decreasing value (elder rule); PD1 by reducing the
    triangles' boundary columns over Z/2 in filtration order, with the rows of the edges that
    merge components removed first (they are never pivots). Time O(M log M) plus the
    reduction, which in disk packings touches a few columns per triangle; memory O(M).
    Equal to GUDHI's ``SimplexTree`` persistence of the same complex filtered by
    ``-value`` (``docs/homology.md``).
    """
    c = complex_
    lowest = float(lowest)
    if not np.isfinite(lowest):
        raise InputError(f"lowest must be finite, got {lowest}")
    values = c.edge_values
    if values.size and lowest > values.min():
        raise InputError(f"lowest={lowest:g} is above the smallest value of the complex "
                         f"({values.min():g}); give a level at or below every value")
    n_edges = values.size
    order = np.argsort(-values, kind="stable").astype(np.int64)
    rank = np.empty(n_edges, dtype=np.int64)
    rank[order] = np.arange(n_edges)
    vertex_values = np.where(np.isnan(c.vertex_values), -np.inf, c.vertex_values)
    positive = np.zeros(n_edges, dtype=np.bool_)
    births = np.empty(n_edges + 1)
    deaths = np.empty(n_edges + 1)
    essential = np.zeros(c.n_vertices, dtype=np.bool_)
    a = np.ascontiguousarray(c.edges[:, 0])
    b = np.ascontiguousarray(c.edges[:, 1])
    k0 = _flag_kernels.vertex_pairs(c.n_vertices, a, b, values, order, vertex_values,
                                    positive, births, deaths, essential)
    essential &= np.isfinite(vertex_values)
    comp_b = np.concatenate([births[:k0], vertex_values[essential]])
    comp_d = np.concatenate([deaths[:k0], np.full(int(essential.sum()), lowest)])
    keep = comp_b > comp_d
    components = _sorted_pairs(comp_b[keep], comp_d[keep], int(keep.sum()))
    # loops: triangle columns over the ranks of their cycle-closing edges
    n_tri = c.triangles.shape[0]
    tri_rank = np.sort(rank[c.triangle_edges], axis=1)[:, ::-1] if n_tri else \
        np.zeros((0, 3), dtype=np.int64)
    tri_order = np.lexsort((tri_rank[:, 2], tri_rank[:, 1], tri_rank[:, 0])).astype(np.int64) \
        if n_tri else np.zeros(0, dtype=np.int64)
    rank_positive = positive[order]
    keep_entry = rank_positive[tri_rank] if n_tri else np.zeros((0, 3), dtype=np.bool_)
    columns = np.full((n_tri, 3), -1, dtype=np.int64)
    length = keep_entry.sum(axis=1).astype(np.int64)
    for j in range(3):  # shift the kept entries left, keeping their decreasing order
        slot = np.cumsum(keep_entry, axis=1)[:, j] - 1
        rows = np.nonzero(keep_entry[:, j])[0]
        columns[rows, slot[rows]] = tri_rank[rows, j]
    rank_value = np.ascontiguousarray(values[order])
    paired = np.zeros(n_edges, dtype=np.bool_)
    lb = np.empty(n_tri + 1)
    ld = np.empty(n_tri + 1)
    k1 = _flag_kernels.loop_pairs(columns, length, tri_order,
                                  np.ascontiguousarray(c.triangle_values), rank_value,
                                  n_edges, lb, ld, paired)
    open_loops = rank_positive & ~paired
    loop_b = np.concatenate([lb[:k1], rank_value[open_loops]])
    loop_d = np.concatenate([ld[:k1], np.full(int(open_loops.sum()), lowest)])
    keep = loop_b > loop_d
    holes = _sorted_pairs(loop_b[keep], loop_d[keep], int(keep.sum()))
    return PersistencePairs(components=components, holes=holes)
