"""A simulated snapshot as a scene to photograph: run lengths to pixels, model forces to newtons.

Mapping (``docs/render.md``):

- Lengths: the run's unit is the mean diameter ``d_ave``; ``px_per_diameter`` pixels per
  ``d_ave`` and ``diameter_m`` metres per ``d_ave`` give the photo's scale ``m_per_px =
  diameter_m / px_per_diameter``. The simulation's ``y`` points up and the image's down: pixel
  ``(row, col) = ((y_max - y) P + m, (x - x_min) P + m)``, ``P = px_per_diameter``, ``m`` the
  margin [pixels], over the bulk disks' bounding box. Wall disks are not drawn.
- Forces: model unit [average-disk mass * d_ave / tau_c^2] times ``force_unit`` [N per model
  unit]. :func:`auto_force_unit` picks it so that the mean positive contact normal force puts
  ``mean_order`` fringe orders at the centre of a mean disk under that force diametrally
  (``8 F / (pi D fsigma)``).
- Normal forces: ``contact_normal_force`` (positive = repulsive); negative values (damping of
  separating contacts) become 0 (counted in :class:`SnapshotScene`).
- Disk-disk contacts act along the line of centres. Wall contacts (ids -1..-4) become boundary
  contacts (``j = -1``) along the line from the wall disk's centre, the wall disks placed as the
  engine places them (:func:`wall_disk_centres`, from the run's initial wall positions and its
  ``wall_rows``); a disk's contacts with one wall go to its nearest wall disks, the largest
  normal force to the nearest. Without that information (or if no wall disk is within reach),
  the contact is taken at the rim point facing the wall, normal to its centre line.
- Tangential forces: the file stores ``|F_t|`` only. ``tangential="balanced"`` (default) chooses
  each sign to minimise the disks' summed squared net force and torque (over radius) by a local
  search (flips of one contact, then the best flip of any subset of one disk's contacts, until
  neither helps; deterministic, a local minimum); ``"none"`` drops them (normal
  forces only); ``"positive"`` keeps ``+|F_t|``.
- ``balance=True`` then replaces the forces by nearby ones in exact force and torque balance on
  every disk with ``fn >= 0`` (:func:`balance_forces`): the truth a solver that imposes balance
  can recover exactly. Disks with one contact (rattlers) then carry no force.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ... import defaults
from ..._numba import jit
from ...errors import InputError
from ...io.snapshot import WALL_IDS, Snapshot
from .scene import ContactForces, Scene, contact_angles

__all__ = [
    "DEFAULT_PX_PER_DIAMETER",
    "DEFAULT_DIAMETER_M",
    "DEFAULT_MEAN_ORDER",
    "TANGENTIAL_MODES",
    "SnapshotScene",
    "snapshot_scene",
    "auto_force_unit",
    "disk_imbalance",
    "balance_forces",
    "wall_disk_centres",
]

#: Pixels per mean diameter.
DEFAULT_PX_PER_DIAMETER = defaults.RENDER_PX_PER_DIAMETER
#: Physical mean diameter [m] (1 cm, the size of common photoelastic disks).
DEFAULT_DIAMETER_M = defaults.RENDER_DIAMETER_M
#: Fringe order at the centre of a mean disk under the mean contact force, diametrally.
DEFAULT_MEAN_ORDER = defaults.RENDER_MEAN_ORDER
#: How the unsigned tangential forces of a run file get their signs.
TANGENTIAL_MODES = defaults.TANGENTIAL_MODES

#: Direction (image coordinates, y down) from a disk's centre to the wall it touches.
#: Disks with more contacts than this skip the subset moves of the sign search (2^z subsets).
_MAX_SUBSET_CONTACTS = 12

_WALL_ANGLE = {WALL_IDS["left"]: math.pi, WALL_IDS["right"]: 0.0,
               WALL_IDS["bottom"]: math.pi / 2, WALL_IDS["top"]: -math.pi / 2}


def wall_disk_centres(initial_walls, walls, rows: str = "rigid") -> list[np.ndarray]:
    """Centres ``(x, y)`` [d_ave] of the wall disks of rows left, right, bottom, top (ids -1..-4),
    as the engine places them (``docs/model.md``): row ``w`` of ``2m + 1`` unit disks along the
    side between the perpendicular walls' initial centre lines ``lo, hi``, ``m = ceil((hi -
    lo) / 2) + 1``, disk ``k`` at ``(lo + hi) / 2 - m + k`` ("rigid") or at ``(lo + hi) / 2 +
    (k - m) L / L0`` ("affine", ``L / L0`` the current over the initial span of the
    perpendicular walls), on the wall's current centre line."""
    wall0 = np.asarray(initial_walls, dtype=float).reshape(4)
    lines = np.asarray(walls, dtype=float).reshape(4)
    out = []
    for w in range(4):
        lo, hi = (wall0[2], wall0[3]) if w < 2 else (wall0[0], wall0[1])
        m = math.ceil((hi - lo) / 2.0) + 1
        k = np.arange(2 * m + 1, dtype=float)
        centre = 0.5 * (lo + hi)
        if rows == "affine":
            span = (lines[3] - lines[2]) if w < 2 else (lines[1] - lines[0])
            along = centre + (k - m) * span / (hi - lo)
        else:
            along = centre - m + k
        line = np.full(k.size, lines[w])
        out.append(np.column_stack([line, along] if w < 2 else [along, line]))
    return out


def _wall_contact_angles(pos, radii, pairs, fn, rows_of_wall) -> np.ndarray:
    """Image-coordinate direction from each bulk disk to the wall disk of each of its wall
    contacts (NaN where no wall disk is within reach)."""
    angle = np.full(pairs.shape[0], np.nan)
    wall = np.flatnonzero(pairs[:, 1] < 0)
    groups: dict[tuple[int, int], list[int]] = {}
    for k in wall:
        groups.setdefault((int(pairs[k, 0]), int(pairs[k, 1])), []).append(int(k))
    for (i, wid), members in groups.items():
        centres = rows_of_wall[-wid - 1]
        d = centres - pos[i]
        dist = np.hypot(d[:, 0], d[:, 1])
        near = np.argsort(dist, kind="stable")[:len(members)]
        by_force = sorted(members, key=lambda k: -fn[k])
        for k, q in zip(by_force, near):
            reach = radii[i] + 0.5
            if 0.5 * reach < dist[q] <= reach + 0.05:
                angle[k] = math.atan2(-d[q, 1], d[q, 0])  # y up -> image y down
    return angle


@dataclass(frozen=True)
class SnapshotScene:
    """A snapshot mapped to pixels and newtons.

    Attributes
    ----------
    scene : Scene
    m_per_px : float
        Scale of the photo [m per pixel].
    force_unit : float
        Newtons per model force unit.
    clipped_normal : int
        Contacts whose negative normal force was set to 0.
    imbalance : float
        Median over disks with contacts of ``|net force| / sum |F|`` (with ``|net torque| /
        R`` added in quadrature), after the sign choice (and the balancing, if asked).
    balance_change : float
        With ``balance``: RMS change of the contact forces relative to their RMS (else 0).
    """

    scene: Scene
    m_per_px: float
    force_unit: float
    clipped_normal: int
    imbalance: float
    balance_change: float = 0.0

    def provenance(self) -> dict:
        return {"m_per_px": self.m_per_px, "force_unit_N": self.force_unit,
                "clipped_normal_forces": self.clipped_normal,
                "median_disk_imbalance": self.imbalance,
                "balance_change": self.balance_change}


def auto_force_unit(snapshots, *, diameter_m: float, fsigma: float,
                    mean_order: float = DEFAULT_MEAN_ORDER) -> float:
    """Newtons per model force unit such that the mean positive contact normal force over
    ``snapshots`` gives ``mean_order`` fringe orders at the centre of a diametrally loaded
    disk of diameter ``diameter_m`` (``N0 = 8 F / (pi D fsigma)``). 1.0 if no force is
    positive."""
    forces = np.concatenate([np.asarray(s.contact_normal_force, float) for s in snapshots])
    forces = forces[forces > 0]
    if not forces.size:
        return 1.0
    if not (mean_order > 0 and math.isfinite(mean_order)):
        raise InputError(f"mean fringe order must be > 0, got {mean_order}")
    return mean_order * math.pi * diameter_m * fsigma / 8.0 / float(forces.mean())


@jit
def _flip_delta(k, i, j, mag, tx, ty, fx, fy, torque, sign):
    """Change of the summed squared imbalance if the sign of contact ``k`` flips."""
    d = -2.0 * sign[k] * mag[k]  # change of s mag
    a = i[k]
    delta = ((fx[a] + d * tx[k]) ** 2 - fx[a] ** 2 + (fy[a] + d * ty[k]) ** 2 - fy[a] ** 2
             + (torque[a] + d) ** 2 - torque[a] ** 2)
    b = j[k]
    if b >= 0:
        delta += ((fx[b] - d * tx[k]) ** 2 - fx[b] ** 2 + (fy[b] - d * ty[k]) ** 2
                  - fy[b] ** 2 + (torque[b] + d) ** 2 - torque[b] ** 2)
    return delta


@jit
def _flip(k, i, j, mag, tx, ty, fx, fy, torque, sign):
    """Flip the sign of contact ``k`` and update the disks' net force and torque."""
    d = -2.0 * sign[k] * mag[k]
    sign[k] = -sign[k]
    a = i[k]
    fx[a] += d * tx[k]
    fy[a] += d * ty[k]
    torque[a] += d
    b = j[k]
    if b >= 0:
        fx[b] -= d * tx[k]
        fy[b] -= d * ty[k]
        torque[b] += d


@jit
def _choose_signs(i, j, mag, tx, ty, fx, fy, torque, sign, start, members, tol):
    """Local search over the signs of the tangential magnitudes ``mag`` (contact k adds
    ``s mag t`` to disk i's net force (fx, fy) and ``-s mag t`` to j's, and ``s mag`` to both
    torques over radius): single flips until none lowers the summed squared imbalance by more
    than ``tol``, then, disk by disk, the best flip of any subset of its contacts
    (``members[start[d]:start[d+1]]``, up to ``_MAX_SUBSET_CONTACTS`` of them), repeated until
    neither helps (at most 100 rounds; every accepted move lowers the sum)."""
    for _ in range(100):
        improved = False
        for _ in range(200):
            changed = False
            for k in range(i.size):
                if mag[k] > 0.0 and _flip_delta(k, i, j, mag, tx, ty, fx, fy, torque,
                                                sign) < -tol:
                    _flip(k, i, j, mag, tx, ty, fx, fy, torque, sign)
                    changed = True
            if not changed:
                break
            improved = True
        for d in range(start.size - 1):
            z = start[d + 1] - start[d]
            if z < 2 or z > _MAX_SUBSET_CONTACTS:
                continue
            best = -tol
            best_mask = 0
            for mask in range(1, 1 << z):
                total = 0.0
                for bit in range(z):
                    if (mask >> bit) & 1:
                        k = members[start[d] + bit]
                        total += _flip_delta(k, i, j, mag, tx, ty, fx, fy, torque, sign)
                        _flip(k, i, j, mag, tx, ty, fx, fy, torque, sign)
                for bit in range(z):
                    if (mask >> bit) & 1:
                        _flip(members[start[d] + bit], i, j, mag, tx, ty, fx, fy, torque, sign)
                if total < best:
                    best = total
                    best_mask = mask
            if best_mask:
                for bit in range(z):
                    if (best_mask >> bit) & 1:
                        _flip(members[start[d] + bit], i, j, mag, tx, ty, fx, fy, torque, sign)
                improved = True
        if not improved:
            break


def disk_imbalance(scene: Scene) -> np.ndarray:
    """Per disk: ``sqrt(|sum F|^2 + (sum ft)^2) / sum |F|`` (net force and torque over radius
    relative to the summed contact force magnitudes); NaN for disks without contacts or whose
    forces are all below 1e-12 of the largest disk's."""
    c = scene.contacts
    n = scene.radii.size
    angle = contact_angles(scene.centers, c)
    nx, ny = np.cos(angle), np.sin(angle)
    fx, fy = -c.fn * nx - c.ft * ny, -c.fn * ny + c.ft * nx
    pair = c.j >= 0
    net_x = np.bincount(c.i, fx, n) - np.bincount(c.j[pair], fx[pair], n)
    net_y = np.bincount(c.i, fy, n) - np.bincount(c.j[pair], fy[pair], n)
    net_t = np.bincount(c.i, c.ft, n) + np.bincount(c.j[pair], c.ft[pair], n)
    mag = np.hypot(c.fn, c.ft)
    total = np.bincount(c.i, mag, n) + np.bincount(c.j[pair], mag[pair], n)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.sqrt(net_x ** 2 + net_y ** 2 + net_t ** 2) / total
    out[total <= 1e-12 * (float(total.max()) if total.size else 0.0)] = np.nan
    return out


def balance_matrix(scene: Scene):
    """Sparse ``(3 N, 2 M)`` matrix of the disks' net force (x, y) and torque over radius as a
    function of ``(fn_1..fn_M, ft_1..ft_M)``."""
    from scipy.sparse import coo_matrix

    c = scene.contacts
    n, m = scene.radii.size, len(c)
    angle = contact_angles(scene.centers, c)
    nx, ny = np.cos(angle), np.sin(angle)
    k = np.arange(m)
    rows, cols, vals = [], [], []

    def add(disk, col, fx, fy, torque):
        for comp, v in ((0, fx), (1, fy), (2, torque)):
            rows.append(3 * disk + comp)
            cols.append(col)
            vals.append(v)

    add(c.i, k, -nx, -ny, np.zeros(m))          # fn on i
    add(c.i, m + k, -ny, nx, np.ones(m))        # ft on i: t = (-n_y, n_x)
    pair = c.j >= 0
    kp = k[pair]
    add(c.j[pair], kp, nx[pair], ny[pair], np.zeros(kp.size))       # opposite on j
    add(c.j[pair], m + kp, ny[pair], -nx[pair], np.ones(kp.size))   # same torque sign
    return coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(3 * n, 2 * m)).tocsr()


def balance_forces(scene: Scene, *, max_iter: int = 500) -> tuple[ContactForces, dict]:
    """Forces near the scene's in exact balance on every disk and with ``fn >= 0``.

    Alternating projections between the balanced forces (the null space of
    :func:`balance_matrix`, by a minimum-norm correction through one sparse LU factorisation of
    ``A A^T``) and ``fn >= 0``,
    ending with a projection, so that balance is exact to round-off; the tiny negative ``fn``
    left (if any) is set to 0.

    Returns
    -------
    ContactForces, dict
        The forces, and ``{"iterations", "converged", "change"}``: the iterations, whether
        ``fn >= 0`` was met after the last projection (if not, after ``max_iter``, the final
        clipping leaves a residual imbalance), and the RMS change of the contact forces
        relative to their RMS.
    """
    from scipy.sparse import identity
    from scipy.sparse.linalg import splu

    c = scene.contacts
    m = len(c)
    if m == 0:
        return c, {"iterations": 0, "converged": True, "change": 0.0}
    a = balance_matrix(scene)
    # minimum-norm correction A^T (A A^T + eps)^-1 A f, one sparse factorisation; eps only
    # lifts the rank deficiency of disks with fewer than two contacts
    normal = (a @ a.T).tocsc()
    eps = 1e-12 * max(float(normal.diagonal().max()), 1e-300)
    solve = splu((normal + eps * identity(normal.shape[0], format="csc")).tocsc()).solve

    def project(f):
        for _ in range(3):  # iterative refinement to round-off
            f = f - a.T @ solve(a @ f)
        return f

    f0 = np.concatenate([c.fn, c.ft])
    scale = float(np.sqrt(np.mean(f0 ** 2))) or 1.0
    f = f0.copy()
    iterations, converged = 0, False
    for iterations in range(1, max_iter + 1):
        f = project(f)
        if f[:m].min() >= -1e-9 * scale:
            converged = True
            break
        f[:m] = np.maximum(f[:m], 0.0)
    f[:m] = np.maximum(f[:m], 0.0)
    change = float(np.sqrt(np.mean((f - f0) ** 2))) / scale
    return (ContactForces.from_arrays(c.i, c.j, f[:m], f[m:], c.angle),
            {"iterations": iterations, "converged": converged, "change": change})


def snapshot_scene(snapshot: Snapshot, *, force_unit: float,
                   px_per_diameter: float = DEFAULT_PX_PER_DIAMETER,
                   diameter_m: float = DEFAULT_DIAMETER_M, margin: float = 4.0,
                   tangential: str = defaults.TANGENTIAL, balance: bool = False,
                   initial_walls=None, wall_rows: str = "rigid") -> SnapshotScene:
    """Map a snapshot to a :class:`Scene` in pixels and newtons (module docstring).

    Parameters
    ----------
    snapshot : Snapshot
    force_unit : float
        Newtons per model force unit (:func:`auto_force_unit`).
    px_per_diameter : float
        Pixels per mean diameter ``d_ave``.
    diameter_m : float
        Metres per ``d_ave``.
    margin : float
        Background around the disks' bounding box [pixels].
    tangential : {"balanced", "none", "positive"}
        Signs of the stored tangential magnitudes.
    balance : bool
        Replace the forces by nearby exactly balanced ones (:func:`balance_forces`).
    initial_walls : (4,) array_like, optional
        The run's initial wall centre lines (``initial_wall_positions`` of the run file), to
        place the wall disks (:func:`wall_disk_centres`); default: wall contacts normal to
        the walls.
    wall_rows : {"rigid", "affine"}
        The run's ``wall_rows``.

    Returns
    -------
    SnapshotScene
    """
    for name, value in (("px_per_diameter", px_per_diameter), ("diameter_m", diameter_m),
                        ("force_unit", force_unit)):
        if not (math.isfinite(value) and value > 0):
            raise InputError(f"{name} must be a number > 0, got {value}")
    if not (math.isfinite(margin) and margin >= 0):
        raise InputError(f"margin must be >= 0 pixels, got {margin}")
    if tangential not in TANGENTIAL_MODES:
        raise InputError(f"tangential must be one of {', '.join(TANGENTIAL_MODES)}, got "
                         f"{tangential!r}")
    if snapshot.n == 0:
        raise InputError("the snapshot has no disks")
    if getattr(snapshot, "is_periodic", False):
        raise InputError("the snapshot is of a periodic box: a photo shows a walled container, "
                         "and contacts through the box's seams have no place in it; render a "
                         "walled run")
    pos = np.asarray(snapshot.positions, float)
    radii = np.asarray(snapshot.radii, float)
    p = float(px_per_diameter)
    x_min = float(np.min(pos[:, 0] - radii))
    y_max = float(np.max(pos[:, 1] + radii))
    centers = np.column_stack([(y_max - pos[:, 1]) * p + margin, (pos[:, 0] - x_min) * p + margin])
    radii_px = radii * p
    shape = (int(math.ceil(float(np.max(centers[:, 0] + radii_px)) + margin)) + 1,
             int(math.ceil(float(np.max(centers[:, 1] + radii_px)) + margin)) + 1)

    pairs = np.asarray(snapshot.contacts, dtype=np.int64).reshape(-1, 2)
    fn = np.asarray(snapshot.contact_normal_force, float) * force_unit
    ft_mag = np.abs(np.asarray(snapshot.contact_tangential_force, float)) * force_unit
    if pairs.size and pairs[:, 0].min() < 0:
        raise InputError("snapshot contacts must list the bulk disk first")
    unknown = ~np.isin(pairs[:, 1], list(_WALL_ANGLE)) & (pairs[:, 1] < 0)
    if unknown.any():
        raise InputError(f"snapshot contact with unknown wall id {pairs[unknown][0, 1]}")
    clipped = int(np.count_nonzero(fn < 0))
    fn = np.maximum(fn, 0.0)
    wall = pairs[:, 1] < 0
    angle = np.full(pairs.shape[0], np.nan)
    if initial_walls is not None and np.isfinite(np.asarray(initial_walls, float)).all() \
            and np.isfinite(np.asarray(snapshot.wall_positions, float)).all():
        rows_of_wall = wall_disk_centres(initial_walls, snapshot.wall_positions, wall_rows)
        angle = _wall_contact_angles(pos, radii, pairs, fn, rows_of_wall)
    perpendicular = wall & ~np.isfinite(angle)
    angle[perpendicular] = [_WALL_ANGLE[int(w)] for w in pairs[perpendicular, 1]]
    j = np.where(wall, -1, pairs[:, 1])
    contacts = ContactForces.from_arrays(pairs[:, 0], j, fn, np.zeros_like(fn), angle)
    scene = Scene.build(centers, radii_px, contacts, shape)
    if tangential == "none":
        ft = np.zeros_like(fn)
    else:
        ft = ft_mag.copy()
        if tangential == "balanced" and ft.size:
            ft = _balanced_signs(scene, ft_mag)
    contacts = ContactForces.from_arrays(pairs[:, 0], j, fn, ft, angle)
    scene = Scene.build(centers, radii_px, contacts, shape)
    balance_change = 0.0
    if balance:
        contacts, info = balance_forces(scene)
        balance_change = info["change"]
        scene = Scene.build(centers, radii_px, contacts, shape)
    imbalance = disk_imbalance(scene)
    imbalance = float(np.nanmedian(imbalance)) if np.isfinite(imbalance).any() else 0.0
    return SnapshotScene(scene, float(diameter_m) / p, float(force_unit), clipped, imbalance,
                         balance_change)


def _balanced_signs(scene: Scene, magnitude: np.ndarray) -> np.ndarray:
    """Signed tangential forces: :func:`_choose_signs` from all ``+|F_t|``."""
    c = scene.contacts
    n = scene.radii.size
    angle = contact_angles(scene.centers, c)
    nx, ny = np.cos(angle), np.sin(angle)
    tx, ty = -ny, nx
    pair = c.j >= 0
    # net force of the normal parts, and of +|F_t|
    fx0, fy0 = -c.fn * nx + magnitude * tx, -c.fn * ny + magnitude * ty
    fx = np.bincount(c.i, fx0, n) - np.bincount(c.j[pair], fx0[pair], n)
    fy = np.bincount(c.i, fy0, n) - np.bincount(c.j[pair], fy0[pair], n)
    torque = np.bincount(c.i, magnitude, n) + np.bincount(c.j[pair], magnitude[pair], n)
    sign = np.ones_like(magnitude)
    disk = np.concatenate([c.i, c.j[pair]])
    contact = np.concatenate([np.arange(len(c)), np.flatnonzero(pair)])
    order = np.argsort(disk, kind="stable")
    start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(disk, minlength=n), out=start[1:])
    tol = 1e-12 * float(np.max(magnitude)) ** 2 if magnitude.size else 0.0
    _choose_signs(c.i, c.j, magnitude, np.ascontiguousarray(tx), np.ascontiguousarray(ty),
                  fx, fy, torque, sign, start, np.ascontiguousarray(contact[order]), tol)
    return sign * magnitude
