"""Slow, obvious twins of the measures: one threshold at a time, one disk at a time."""

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components


def network_naive(values, pairs, threshold, walls=None):
    """(b0, spans_x, spans_y) of the disks with value > threshold and their contacts, by
    scipy's connected components of the induced subgraph."""
    values = np.asarray(values, float)
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    keep = np.nonzero(values > threshold)[0]
    if keep.size == 0:
        return 0, False, False
    index = -np.ones(values.size, dtype=np.int64)
    index[keep] = np.arange(keep.size)
    sel = [(index[i], index[j]) for i, j in pairs if index[i] >= 0 and index[j] >= 0]
    rows = [a for a, _ in sel]
    cols = [b for _, b in sel]
    graph = coo_matrix((np.ones(len(sel)), (rows, cols)), shape=(keep.size, keep.size))
    b0, labels = connected_components(graph, directed=False)
    walls = np.zeros(values.size, dtype=int) if walls is None else np.asarray(walls)
    sx = sy = False
    for c in range(b0):
        bits = np.bitwise_or.reduce(walls[keep[labels == c]])
        sx |= (bits & 3) == 3
        sy |= (bits & 12) == 12
    return b0, bool(sx), bool(sy)


def rattlers_naive(n, pairs, min_contacts):
    """Remove one under-connected disk at a time until none is left (walls stay)."""
    pairs = [tuple(p) for p in np.asarray(pairs, dtype=np.int64).reshape(-1, 2)]
    alive = set(range(n))
    while True:
        counts = {i: 0 for i in alive}
        for a, b in pairs:
            a_ok = a < 0 or a in alive
            b_ok = b < 0 or b in alive
            if a_ok and b_ok:
                for e in (a, b):
                    if e >= 0:
                        counts[e] += 1
        weak = [i for i in sorted(alive) if counts[i] < min_contacts]
        if not weak:
            break
        alive.remove(weak[0])
    out = np.ones(n, dtype=bool)
    out[list(alive)] = False
    return out
