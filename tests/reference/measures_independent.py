"""Independent re-implementations of the per-snapshot measures, written from the paper and
docs/measures.md without reading forcetopo.measures' algorithms: plain Python loops and
numpy, one threshold at a time, breadth-first search instead of union-find, a worklist
instead of sweeps for rattlers, quadrature of the rectangle's covariogram instead of its
closed form. Slow on purpose; used by tests/test_measures_fuzz.py.
"""

import math
from collections import deque

import numpy as np

WALL_IDS = (-1, -2, -3, -4)  # left, right, bottom, top


def contacts_of(snapshot):
    """Rows of the snapshot's contact list with a positive normal force, as Python tuples."""
    return [(int(a), int(b)) for (a, b), f in
            zip(np.asarray(snapshot.contacts).reshape(-1, 2), snapshot.contact_normal_force)
            if f > 0]


def z_reference(n, rows, min_contacts):
    """(z, z_no_rattlers, n_rattlers).

    Z counts each bulk-bulk contact for both disks and each disk-wall contact once for its
    disk, over the N bulk disks. Rattlers: a worklist of disks below ``min_contacts``; each
    one removed lowers its bulk neighbours' counts, which may join the worklist."""
    degree = [0] * n
    neighbours = [[] for _ in range(n)]
    for a, b in rows:
        for p, q in ((a, b), (b, a)):
            if p >= 0:
                degree[p] += 1
                if q >= 0:
                    neighbours[p].append(q)
    z = sum(degree) / n if n else math.nan
    removed = [False] * n
    work = deque(i for i in range(n) if degree[i] < min_contacts)
    queued = set(work)
    while work:
        i = work.popleft()
        removed[i] = True
        for j in neighbours[i]:
            if not removed[j]:
                degree[j] -= 1
                if degree[j] < min_contacts and j not in queued:
                    queued.add(j)
                    work.append(j)
    # contacts of disk i with kept disks and walls (only counts of kept disks matter)
    kept = [i for i in range(n) if not removed[i]]
    total = 0
    for a, b in rows:
        a_ok = a < 0 or not removed[a]
        b_ok = b < 0 or not removed[b]
        if a_ok and b_ok:
            total += (a >= 0) + (b >= 0)
    z_nr = total / len(kept) if kept else math.nan
    return z, z_nr, n - len(kept)


def network_reference(fbar, rows, threshold):
    """(b0, spans_x, spans_y) of the disks with F̄ > threshold, joined by their positive
    contacts; a component spans in x when some member touches the left wall and some
    member the right wall (likewise y: bottom and top). Breadth-first search."""
    n = len(fbar)
    on = [fbar[i] > threshold for i in range(n)]
    adj = [[] for _ in range(n)]
    walls = [set() for _ in range(n)]
    for a, b in rows:
        if a >= 0 and b >= 0:
            adj[a].append(b)
            adj[b].append(a)
        elif a >= 0:
            walls[a].add(b)
        elif b >= 0:
            walls[b].add(a)
    seen = [False] * n
    b0, sx, sy = 0, False, False
    for s in range(n):
        if not on[s] or seen[s]:
            continue
        b0 += 1
        seen[s] = True
        queue = deque([s])
        touched = set()
        while queue:
            i = queue.popleft()
            touched |= walls[i]
            for j in adj[i]:
                if on[j] and not seen[j]:
                    seen[j] = True
                    queue.append(j)
        sx |= {-1, -2} <= touched
        sy |= {-3, -4} <= touched
    return b0, sx, sy


def pdf_reference(fbar, edges):
    """count / (N width) per bin, bins [lo, hi) with the last one closed."""
    n = len(fbar)
    out = []
    last = len(edges) - 2
    for k in range(len(edges) - 1):
        lo, hi = edges[k], edges[k + 1]
        c = sum(1 for v in fbar if lo <= v < hi or (k == last and v == hi))
        out.append(c / (n * (hi - lo)) if n else 0.0)
    return np.array(out)


_THETA_NODES = np.polynomial.legendre.leggauss(96)


def _covariogram(r, a, b):
    """Isotropized set covariogram of an a x b rectangle by Gauss-Legendre quadrature over
    the direction: mean over theta of (a - r|cos|)(b - r|sin|), r <= min(a, b)."""
    x, w = _THETA_NODES
    theta = (x + 1) * math.pi / 4  # [0, pi/2]
    wt = w * math.pi / 4
    r = np.asarray(r, float)[..., None]
    vals = (a - r * np.cos(theta)) * (b - r * np.sin(theta))
    return (vals * wt).sum(axis=-1) / (math.pi / 2)


def rdf_reference(positions, box, edges):
    """g(r): pair counts over all i < j, divided by N(N-1)/2 times the probability that two
    uniform points of the box are in the bin, the latter from quadrature of
    2 pi r gamma(r) / (ab)^2. NaN beyond min(a, b) and for N < 2."""
    pos = np.asarray(positions, float)
    n = len(pos)
    xmin, xmax, ymin, ymax = box
    a, b = xmax - xmin, ymax - ymin
    g = np.full(len(edges) - 1, np.nan)
    if n < 2:
        return g
    d = []
    for i in range(n):
        for j in range(i + 1, n):
            d.append(math.hypot(pos[i, 0] - pos[j, 0], pos[i, 1] - pos[j, 1]))
    d = np.array(d)
    xg, wg = np.polynomial.legendre.leggauss(12)
    for k in range(len(edges) - 1):
        lo, hi = edges[k], edges[k + 1]
        if hi > min(a, b):
            continue
        r = lo + (xg + 1) * (hi - lo) / 2
        p = np.sum(wg * (hi - lo) / 2 * 2 * math.pi * r * _covariogram(r, a, b)) / (a * b) ** 2
        count = np.count_nonzero((d >= lo) & (d < hi))
        g[k] = count / (0.5 * n * (n - 1) * p)
    return g


def measures_reference(snapshot, friction, thresholds, force_bins, r_bins):
    """The contact/force part of snapshot_measures, from the definitions."""
    n = snapshot.n
    rows = contacts_of(snapshot)
    force = np.asarray(snapshot.force, float)
    mean = force.mean()
    fbar = force / mean if mean > 0 else np.zeros(n)
    z, z_nr, n_r = z_reference(n, rows, {"kinetic": 3, "static": 2}[friction])
    nets = [network_reference(fbar, rows, t) for t in thresholds]
    b0 = np.array([c[0] for c in nets])
    npar = np.array([int(np.sum(fbar > t)) for t in thresholds])
    xl, xr, yb, yt = snapshot.wall_positions
    box = (xl + 0.5, xr - 0.5, yb + 0.5, yt - 0.5)
    with np.errstate(divide="ignore", invalid="ignore"):
        size = np.where(b0 > 0, npar / np.maximum(b0, 1), np.nan)
    return {
        "rho": snapshot.rho, "n": n, "z": z, "z_no_rattlers": z_nr, "n_rattlers": n_r,
        "mean_force": mean, "b0_network": b0, "np": npar,
        "spans_x": np.array([c[1] for c in nets]), "spans_y": np.array([c[2] for c in nets]),
        "mean_cluster_size": size, "pdf": pdf_reference(fbar, force_bins),
        "gr": rdf_reference(snapshot.positions, box, r_bins),
    }


def percolation_threshold_reference(thresholds, fraction):
    """The first grid threshold with fraction <= 1/2 after one with fraction > 1/2, NaN if
    the fraction is never above 1/2 or never drops back (docs/measures.md)."""
    seen_above = False
    for t, f in zip(thresholds, fraction):
        if f > 0.5:
            seen_above = True
        elif seen_above:
            return float(t)
    return math.nan
