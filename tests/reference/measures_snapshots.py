"""Hand-built snapshots for the measures tests: lattices, chains, rings, random packings."""

import math

import numpy as np

from forcetopo.io import Snapshot


def make_snapshot(positions, radii=None, force=None, contacts=None, normal_force=None,
                  wall_positions=(np.nan,) * 4, rho=0.8):
    """A Snapshot from the arrays the measures read (velocities zero)."""
    positions = np.asarray(positions, dtype=float).reshape(-1, 2)
    n = positions.shape[0]
    radii = np.full(n, 0.5) if radii is None else np.asarray(radii, dtype=float)
    force = np.ones(n) if force is None else np.asarray(force, dtype=float)
    contacts = np.zeros((0, 2), np.int64) if contacts is None else \
        np.asarray(contacts, dtype=np.int64).reshape(-1, 2)
    if normal_force is None:
        normal_force = np.ones(contacts.shape[0])
    return Snapshot(
        rho=rho, step=0, time=0.0, positions=positions, radii=radii,
        velocities=np.zeros((n, 2)), angular_velocities=np.zeros(n), force=force,
        force_instant=force.copy(), contacts=contacts,
        contact_normal_force=np.asarray(normal_force, dtype=float),
        contact_tangential_force=np.zeros(contacts.shape[0]),
        wall_positions=np.asarray(wall_positions, dtype=float),
    )


def geometric_contacts(positions, radii):
    """All pairs with centre distance <= r_i + r_j, i < j (brute force)."""
    pos = np.asarray(positions, float)
    out = []
    for i in range(len(pos)):
        for j in range(i + 1, len(pos)):
            if math.dist(pos[i], pos[j]) <= radii[i] + radii[j]:
                out.append((i, j))
    return np.asarray(out, dtype=np.int64).reshape(-1, 2)


def square_lattice_snapshot(rows, cols, *, spacing=0.98, force=None):
    """Unit disks on a square lattice, every nearest-neighbour pair overlapping by 0.02."""
    pos = np.array([(c * spacing, r * spacing) for r in range(rows) for c in range(cols)],
                   dtype=float)
    radii = np.full(len(pos), 0.5)
    return make_snapshot(pos, radii, force, geometric_contacts(pos, radii))


def random_cluster_packing(rng, n, *, box=20.0, seeds=6, min_gap=0.3):
    """Random disks in clusters: every pair either overlaps (by 0.005-0.05 d_ave) or is at
    least ``min_gap`` apart, so images finer than ``min_gap`` pixels resolve every gap.

    Returns positions, radii, contacts (all overlapping pairs)."""
    pos, rad = [], []

    def fits(p, r):
        for q, s in zip(pos, rad):
            d = math.dist(p, q)
            if not (d < r + s - 0.004 or d >= r + s + min_gap):
                return False
        return 0 <= p[0] <= box and 0 <= p[1] <= box

    tries = 0
    while len(pos) < n and tries < 200 * n:
        tries += 1
        r = rng.uniform(0.4, 0.6)
        if len(pos) < seeds:
            p = tuple(rng.uniform(0, box, 2))
        else:
            k = rng.integers(len(pos))
            ang = rng.uniform(0, 2 * math.pi)
            d = rad[k] + r - rng.uniform(0.005, 0.05)
            p = (pos[k][0] + d * math.cos(ang), pos[k][1] + d * math.sin(ang))
        if fits(p, r):
            pos.append(p)
            rad.append(r)
    pos = np.asarray(pos)
    rad = np.asarray(rad)
    return pos, rad, geometric_contacts(pos, rad)
