"""Forces carried from well-fitted disks to their neighbours (Newton's third law), the loads
they leave free scanned on the blurred model.

Above about one fringe, with blur, a disk's own fit finds its loads only from a start within
about 10 % per contact (``docs/solve.md``): the residual's minimum is that narrow, and a
wrong start slides to a nearly unloaded disk, whose flat model fits blurred fringes better
than fringes in the wrong place. A contact shared with a disk that did fit (its residual at
the noise) is known, with the same ``(fn, ft)`` in either disk's frame. The balanced loads
of a disk with ``z`` contacts form a ``2z - 3``-dimensional family; each known contact fixes
two of them, so a disk with ``known`` such contacts has ``2z - 3 - 2 known`` loads left free.
Where that is 0 or 1 the free load is a line through the family, and an exhaustive scan
along it (every 3 % of the known contacts' mean force, the model blurred like the photo, one
compiled loop) finds the narrow minimum that a search in all ``2z - 3`` could not. Where it
is 3 (three contacts unknown), the loads are balanced functions of the three unknown normal
forces (:func:`free_loads`), and a grid of them around the known contacts' mean force, then
a finer grid around its best point, is scanned the same way (:func:`grid_costs`).
:func:`forcetopo.photo.solve.packing_fit.fit_disks` refines the best point of the line
like any start, keeps it where the disk's residual drops, and counts the disk as known
when its residual is at the well-fitted disks' level, so the knowledge spreads through the
packing from its lightly loaded disks (found by their own fits) outwards.

Where no disk is lightly loaded (every disk's own fit trapped well above the photo's noise,
:func:`photo_noise`), the seed (:func:`forcetopo.photo.solve.packing_fit._seed_pass`) scans
a few disks alone: the load scale along each direction of normal forces that balance the
disk without tangential forces (:func:`normal_directions`, :func:`seed_steps`) with
:func:`line_costs`, the best points refitted, until one disk fits at the noise; the
propagation starts from it.

Units: forces [N], ``fsigma`` [N/m], ``m_per_px`` [m / pixel]; pixel offsets [pixels].
"""

from __future__ import annotations

import math

import numpy as np

from .contact_start import _gaussian_taps, _zone_costs

__all__ = ["LINE_POINTS", "GRID_POINTS", "SEED_STEPS", "STAGES", "free_line", "free_loads",
           "grid_costs", "grid_ratios", "line_costs", "line_steps", "normal_directions",
           "photo_noise", "seed_steps", "staged_grid"]

#: Points of the scan along the free load, over ``+-_SPAN`` times the known contacts' mean
#: normal force (a step of 8 / 240 = 3.3 % of it).
LINE_POINTS = 241
_SPAN = 4.0
#: Points per free normal force of the grid scan of three free loads (:func:`grid_costs`),
#: over ``_GRID_LOW`` to ``_GRID_HIGH`` times the known contacts' mean normal force
#: (geometric: a step of 21 %, so the nearest point is within 10 % of any load there).
GRID_POINTS = 11
_GRID_LOW, _GRID_HIGH = 0.35, 2.5
#: The staged search of three free loads (:func:`staged_grid`): per stage, the grid's ratio
#: step and the pixels scored (those at least this many radii from every contact point).
#: The first stage spans ``_STAGED_LOW`` to ``_STAGED_HIGH`` times the known contacts' mean
#: normal force (25 points a force, 12 % apart); each later stage halves the step around
#: the ``STAGED_KEEP`` best points of the one before, down to 3 % on every scored pixel (the
#: truth's minimum is +-2-4 % wide at centre orders of 2.2-2.5 with blur 1.5 px).
STAGES = ((1.12, 0.5), (1.06, 0.3), (1.03, 0.0))
STAGED_KEEP = 24
_STAGED_LOW, _STAGED_HIGH = 0.3, 4.5
#: Points of the seed's scan of the load scale along each direction of balanced normal
#: forces (:func:`seed_steps`), geometric over ``_SEED_LOW`` to ``_SEED_HIGH`` times ``fsigma
#: R`` for the largest contact (a step of 1.5 %).
SEED_STEPS = 220
_SEED_LOW, _SEED_HIGH = 0.3, 8.0


def free_line(T: np.ndarray, known: np.ndarray, values: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray] | None:
    """The balanced loads of one disk that give its known contacts their known forces.

    Parameters
    ----------
    T : (2z, k) ndarray
        The disk's balanced parametrisation (:func:`forcetopo.photo.solve.disk_fit.
        balanced_basis`): loads ``p = (fn_1..fn_z, ft_1..ft_z) = T q``.
    known : (z,) ndarray of bool
        The contacts whose forces are known.
    values : (2, z) ndarray
        ``(fn, ft)`` of the known contacts (any unit; the others ignored).

    Returns
    -------
    (p0, v) or None
        ``p0`` (2z,): the balanced loads nearest the known forces (least squares: exact when
        they are compatible with balance); ``v`` (2z,) the free direction (its largest
        component 1) or zeros when no load is left free. None when more than one load is
        left free.
    """
    z = T.shape[0] // 2
    rows = np.concatenate([np.flatnonzero(known), z + np.flatnonzero(known)])
    A = T[rows]
    b = np.concatenate([values[0, known], values[1, known]])
    q0 = np.linalg.lstsq(A, b, rcond=None)[0]
    _, sv, vt = np.linalg.svd(A)
    rank = int(np.sum(sv > 1e-9 * sv[0])) if sv.size else 0
    free = vt[rank:]
    if free.shape[0] > 1:
        return None
    p0 = T @ q0
    if free.shape[0] == 0:
        return p0, np.zeros_like(p0)
    v = T @ free[0]
    return p0, v / max(float(np.max(np.abs(v))), 1e-300)


def line_costs(D: np.ndarray, S: np.ndarray, shape: tuple, sel: np.ndarray, obs: np.ndarray,
               p0: np.ndarray, v: np.ndarray, steps: np.ndarray, *, fsigma: float,
               field: str, gain: float, offset: float, blur: float,
               minimum_only: bool = False) -> np.ndarray:
    """Sum of squared residuals of the loads ``p0 + t v`` [N] for each ``t`` in ``steps``,
    the model blurred by ``blur`` (grid steps) on the disk's grid.

    Parameters
    ----------
    D, S : (G, 2z) ndarray
        ``sxx - syy`` and ``sxy`` per unit load [1/m] on every pixel of the disk's grid
        (rows of the ``shape`` grid flattened; zero outside the disk).
    shape : (rows, cols)
        The grid.
    sel : (P,) ndarray of int
        Grid pixels scored.
    obs : (P,) ndarray
        The photo there [intensity].
    p0, v : (2z,) ndarray
        Loads [N] and the direction [N per unit of ``t``].
    steps : (C,) ndarray
        Values of ``t``.
    fsigma : float
        [N/m]
    field : {"dark", "light"}
    gain, offset : float
        Intensity model ``offset + gain * sin^2``.
    blur : float
        Gaussian blur [grid steps] (0: none).
    minimum_only : bool
        Only the smallest sum is sought: every fourth step first, then the rest, each
        stopping (``inf``) once its partial sum exceeds the smallest complete sum so far
        (:func:`forcetopo.photo.solve.contact_start._zone_bounded`); the sums not ``inf``,
        the minimum among them, are the same to the last bit as without.

    Returns
    -------
    (C,) ndarray

    Notes
    -----
    The compiled loop of the packing scan's zone costs
    (:func:`forcetopo.photo.solve.contact_start.zone_costs`) on the whole grid: ``O(G C
    taps)``, the blur separable, boundaries as ``mode="nearest"``.
    """
    k_opt = math.pi / fsigma
    zeros = np.zeros(D.shape[0])
    cols = np.column_stack([D @ p0, S @ p0, D @ v, zeros, S @ v, zeros]) * k_opt
    sel = np.ascontiguousarray(sel, dtype=np.int64)
    args = (np.ascontiguousarray(cols), int(shape[0]), int(shape[1]), sel,
            np.ascontiguousarray(obs, dtype=float), np.ascontiguousarray(steps, dtype=float),
            np.zeros(steps.size), _gaussian_taps(float(blur)), float(gain), float(offset),
            field == "dark")
    if not minimum_only or not (sel.size < 2 or bool(np.all(np.diff(sel) >= 0))):
        return _zone_costs(*args)
    from .contact_start import _zone_bounded

    first = np.zeros(steps.size, dtype=bool)
    first[::4] = True
    out = _zone_bounded(*args, np.where(first, 0.0, np.inf), 1.0, math.inf, True)
    rest = _zone_bounded(*args, np.where(first, np.inf, 0.0), 1.0, float(out.min()), True)
    return np.where(first, out, rest)


def line_steps(mean: float) -> np.ndarray:
    """The scan's values of ``t`` for a known mean normal force ``mean`` [N]."""
    return np.linspace(-_SPAN * mean, _SPAN * mean, LINE_POINTS)


def free_loads(T: np.ndarray, known: np.ndarray, values: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray] | None:
    """The balanced loads of one disk with three contacts unknown and the others known,
    parametrised by the unknown contacts' normal forces.

    Parameters
    ----------
    T, known, values
        As :func:`free_line`; exactly three contacts unknown.

    Returns
    -------
    (b, M) or None
        Loads ``p = b + M fn_u`` (2z,) for the unknown normal forces ``fn_u`` (3,) [the unit
        of ``values``]: balanced, with the known contacts' forces (least squares when they
        are incompatible with balance) and the unknown contacts' tangential forces given by
        balance. None unless three loads are left free and the unknown normal forces fix
        them.
    """
    z = T.shape[0] // 2
    unknown = np.flatnonzero(~np.asarray(known, dtype=bool))
    if unknown.size != 3:
        return None
    rows = np.concatenate([np.flatnonzero(known), z + np.flatnonzero(known)])
    A = T[rows]
    b_known = np.concatenate([values[0, known], values[1, known]])
    q0 = np.linalg.lstsq(A, b_known, rcond=None)[0]
    _, sv, vt = np.linalg.svd(A, full_matrices=True)
    rank = int(np.sum(sv > 1e-9 * sv[0])) if sv.size else 0
    free = vt[rank:]
    if free.shape[0] != 3:
        return None
    V = T @ free.T                                   # (2z, 3)
    Vu = V[unknown]                                  # the unknown normal forces
    if np.linalg.cond(Vu) > 1e8:
        return None
    p0 = T @ q0
    M = V @ np.linalg.inv(Vu)
    return p0 - M @ p0[unknown], M


def grid_ratios() -> np.ndarray:
    """The grid scan's values of each free normal force, in units of the known contacts'
    mean normal force."""
    return np.geomspace(_GRID_LOW, _GRID_HIGH, GRID_POINTS)


def grid_costs(D: np.ndarray, S: np.ndarray, shape: tuple, sel: np.ndarray, obs: np.ndarray,
               b: np.ndarray, M: np.ndarray, values: np.ndarray, *, fsigma: float,
               field: str, gain: float, offset: float, blur: float,
               valid: np.ndarray | None = None, minimum_only: bool = False) -> np.ndarray:
    """Sum of squared residuals of the loads ``b + M (f1, f2, f3)`` [N] for every point of
    the grid ``values`` (G,) in each of the three free normal forces, the model blurred by
    ``blur`` (grid steps) on the disk's grid (the arguments as :func:`line_costs`).

    valid : (G, G, G) or (G**3,) ndarray of bool, optional
        The points to score (``inf`` elsewhere); all by default.
    minimum_only : bool
        Only the smallest sum is sought: a point stops (``inf``) once its partial sum, formed
        row by row of the grid, exceeds the smallest complete sum so far
        (:func:`forcetopo.photo.solve.contact_start._zone_bounded`); the points not ``inf``,
        the minimum among them, are the same to the last bit as without.

    Returns
    -------
    (G, G, G) ndarray, indexed ``[i1, i2, i3]``.

    Notes
    -----
    The compiled loop of :func:`line_costs` with two directions at once, once per value of
    the third: ``O(G_pixels G^3 taps)``.
    """
    from .contact_start import _zone_bounded

    k_opt = math.pi / fsigma
    g = np.asarray(values, dtype=float)
    f1 = np.repeat(g, g.size)
    f2 = np.tile(g, g.size)
    taps = _gaussian_taps(float(blur))
    sel = np.ascontiguousarray(sel, dtype=np.int64)
    obs = np.ascontiguousarray(obs, dtype=float)
    d1, s1, d2, s2, d3, s3 = D @ M[:, 0], S @ M[:, 0], D @ M[:, 1], S @ M[:, 1], \
        D @ M[:, 2], S @ M[:, 2]
    db, sb = D @ b, S @ b
    out = np.empty((g.size, g.size, g.size))
    ok = (np.ones(out.shape, dtype=bool) if valid is None
          else np.asarray(valid, dtype=bool).reshape(out.shape))
    bounded = minimum_only and (sel.size < 2 or bool(np.all(np.diff(sel) >= 0)))
    def slice_args(f3):
        cols = np.ascontiguousarray(np.column_stack([db + f3 * d3, sb + f3 * s3, d1, d2, s1,
                                                     s2]) * k_opt)
        return (cols, int(shape[0]), int(shape[1]), sel, obs, f1, f2, taps, float(gain),
                float(offset), field == "dark")

    if not bounded:
        for i3, f3 in enumerate(g):
            out[:, :, i3] = _zone_costs(*slice_args(f3)).reshape(g.size, g.size)
        if valid is not None:
            out[~ok] = np.inf
        return out
    # every other point of the grid first: its best bounds the rest, most of which then stop
    # after a few rows (each point's sum is the same whichever points came before it)
    sub = np.zeros(out.shape, dtype=bool)
    sub[::2, ::2, ::2] = True
    best = math.inf
    out[:] = np.inf
    for first in (True, False):
        for i3, f3 in enumerate(g):
            todo = ok[:, :, i3] & (sub[:, :, i3] if first else ~sub[:, :, i3])
            if not todo.any():
                continue
            prior = np.where(todo.ravel(), 0.0, np.inf)
            costs = _zone_bounded(*slice_args(f3), prior, 1.0, best, True).reshape(
                g.size, g.size)
            out[:, :, i3] = np.where(todo, costs, out[:, :, i3])
            best = min(best, float(costs.min()))
    return out


def _top_costs(D, S, shape, sel, obs, b, M, values, valid, keep, optics, best):
    """Costs of the grid ``b + M (v1, v2, v3)`` for ``v`` in ``values`` (G,) on each axis,
    ``inf`` where not ``valid`` (G, G, G) and where a point cannot be among the ``keep``
    smallest of these and of ``best`` (a list of costs found before, updated in place):
    every other point first, then the rest, a point stopping once its partial sum passes
    the ``keep``-th smallest cost so far (:func:`forcetopo.photo.solve.contact_start.
    _zone_bounded` without ``final``); the costs not ``inf`` are exact. Returns (G**3,)."""
    from .contact_start import _zone_bounded

    k_opt = math.pi / optics["fsigma"]
    g = np.asarray(values, dtype=float)
    f1, f2 = np.repeat(g, g.size), np.tile(g, g.size)
    taps = _gaussian_taps(float(optics["blur"]))
    sel = np.ascontiguousarray(sel, dtype=np.int64)
    obs = np.ascontiguousarray(obs, dtype=float)
    d1, s1, d2, s2, d3, s3 = (D @ M[:, 0], S @ M[:, 0], D @ M[:, 1], S @ M[:, 1],
                              D @ M[:, 2], S @ M[:, 2])
    db, sb = D @ b, S @ b
    out = np.full((g.size, g.size, g.size), np.inf)
    sub = np.zeros(out.shape, dtype=bool)
    sub[::2, ::2, ::2] = True
    for first in (True, False):
        for i3, f3 in enumerate(g):
            todo = valid[:, :, i3] & (sub[:, :, i3] if first else ~sub[:, :, i3])
            if not todo.any():
                continue
            cols = np.ascontiguousarray(np.column_stack([db + f3 * d3, sb + f3 * s3, d1, d2,
                                                         s1, s2]) * k_opt)
            bound = sorted(best)[keep - 1] if len(best) >= keep else math.inf
            costs = _zone_bounded(cols, int(shape[0]), int(shape[1]), sel, obs, f1, f2, taps,
                                  float(optics["gain"]), float(optics["offset"]),
                                  optics["field"] == "dark",
                                  np.where(todo.ravel(), 0.0, np.inf), 1.0, bound,
                                  False).reshape(g.size, g.size)
            out[:, :, i3] = np.where(todo, costs, out[:, :, i3])
            found = costs[np.isfinite(costs)]
            if found.size:
                best[:] = sorted(best + found.tolist())[:keep]
    return out.ravel()


def staged_grid(D: np.ndarray, S: np.ndarray, shape: tuple, sel: np.ndarray, obs: np.ndarray,
                b: np.ndarray, M: np.ndarray, mean: float, near: np.ndarray, *, upper: float,
                fsigma: float, field: str, gain: float, offset: float, blur: float,
                stages: tuple = STAGES, keep: int = STAGED_KEEP) -> np.ndarray | None:
    """The three free normal forces [N] of the loads ``b + M fn_u`` (:func:`free_loads`)
    that fit the photo best, by a search in stages: a grid over ``_STAGED_LOW`` to
    ``_STAGED_HIGH`` times ``mean`` scored on the pixels far from the contacts, then finer
    grids around the ``keep`` best points of each stage on pixels nearer them
    (``stages``, :data:`STAGES`).

    Parameters
    ----------
    D, S, shape, sel, obs
        As :func:`line_costs` (``sel`` in increasing order).
    b, M : (2z,), (2z, 3) ndarray
        :func:`free_loads` [N, N per N].
    mean : float
        The known contacts' mean normal force [N].
    near : (P,) ndarray
        Each scored pixel's distance to the nearest contact point [radii].
    upper : float
        Largest contact load [N] (points above it, or with a normal force below 0, are not
        scored).
    fsigma, field, gain, offset, blur
        As :func:`line_costs` (``blur`` in grid steps).
    stages : tuple of (ratio step, distance [radii])
    keep : int

    Returns
    -------
    (3,) ndarray or None
        The best point of the last stage, None where no point is admissible.

    Notes
    -----
    Above two fringes at a disk's centre the residual's minimum around the true loads is
    +-2-4 % wide in each free force: a grid coarse enough to span the loads in three
    forces does not see it (on a fully loaded packing at a centre order of 2.4 with blur
    1.5 px, the grid point nearest the truth ranked 33rd and 269th of 1331), and one fine
    enough is too dear. A grid of 12 % steps keeps a point near the truth among its 24
    best (measured: 23 of 24 disks), and each later stage halves the step around the best
    points of the one before. The stages' pixels are those at least ``distance`` radii
    from every contact point; at the loads where the search matters the contacts'
    exclusions (fringes denser than the sampling) already leave only pixels about half a
    radius or more away, so there every stage scores the same pixels. The comparisons are
    within a stage (its pixels), never across.
    """
    optics = dict(fsigma=fsigma, field=field, gain=gain, offset=offset, blur=blur)
    z = b.size // 2
    near = np.asarray(near, dtype=float)
    sel = np.asarray(sel)
    obs = np.asarray(obs, dtype=float)

    def admissible(loads):
        return (np.all(loads[:z] >= 0, axis=0)
                & np.all(np.hypot(loads[:z], loads[z:]) <= upper, axis=0))

    step, dmin = stages[0]
    n = int(math.ceil(math.log(_STAGED_HIGH / _STAGED_LOW) / math.log(step))) + 1
    values = np.geomspace(_STAGED_LOW, _STAGED_HIGH, n) * mean
    pts = np.stack(np.meshgrid(values, values, values, indexing="ij")).reshape(3, -1)
    ok = admissible(b[:, None] + M @ pts)
    m = near >= dmin
    if not ok.any() or m.sum() < 10:
        return None
    cost = _top_costs(D, S, shape, sel[m], obs[m], b, M, values, ok.reshape(n, n, n), keep,
                      optics, [])
    for step_k, dmin_k in stages[1:]:
        order = np.argsort(cost, kind="stable")[:keep]
        order = order[np.isfinite(cost[order])]
        if not order.size:
            return None
        half = max(int(round(math.log(step) / math.log(step_k))), 1)
        r = step_k ** np.arange(-half, half + 1.0)
        local = np.stack(np.meshgrid(r, r, r, indexing="ij")).reshape(3, -1)
        m = near >= dmin_k
        best: list = []
        new_pts, new_cost = [], []
        for i in order:
            Mi = M * pts[:, i][None, :]
            ok = admissible(b[:, None] + Mi @ local)
            new_pts.append(local * pts[:, i][:, None])
            if not ok.any():
                new_cost.append(np.full(local.shape[1], np.inf))
                continue
            new_cost.append(_top_costs(D, S, shape, sel[m], obs[m], b, Mi, r,
                                       ok.reshape(r.size, r.size, r.size), keep, optics,
                                       best))
        pts, cost = np.concatenate(new_pts, axis=1), np.concatenate(new_cost)
        step = step_k
    if not np.isfinite(cost).any():
        return None
    return pts[:, int(np.argmin(cost))]


def normal_directions(angles: np.ndarray, count: int) -> np.ndarray:
    """Directions of compressive normal forces that balance a disk without tangential
    forces, each scaled to a largest force of 1.

    Parameters
    ----------
    angles : (z,) ndarray
        Contact directions seen from the centre [rad].
    count : int
        About how many directions to sample where the balanced normal forces form a cone
        of two or more dimensions (``z >= 4``): evenly on its circle for ``z = 4``, random
        (seeded, reproducible) on its sphere above.

    Returns
    -------
    (n, z) ndarray
        The directions with every normal force ``>= 0`` (none where the contacts leave no
        such balance, e.g. all within a half-plane).

    Notes
    -----
    ``sum_c fn_c n_c = 0`` is two equations: the normal forces alone balance on a ``z - 2``
    dimensional subspace (a single ray for ``z = 3``, the diametral pair for ``z = 2``). The
    true loads of a disk lie near it where the tangential forces are small against the
    normal ones; the seed's scan (:func:`forcetopo.photo.solve.packing_fit._seed_pass`)
    scans the load scale along each direction.
    """
    ang = np.asarray(angles, dtype=float)
    N = np.vstack([np.cos(ang), np.sin(ang)])
    _, sv, vt = np.linalg.svd(N)
    rank = int(np.sum(sv > 1e-9 * sv[0]))
    B = vt[rank:]
    dim = B.shape[0]
    if dim == 0:
        return np.zeros((0, ang.size))
    if dim == 1:
        d = np.vstack([B[0], -B[0]])
    elif dim == 2:
        th = np.linspace(0.0, 2.0 * math.pi, int(count), endpoint=False)
        d = np.cos(th)[:, None] * B[0] + np.sin(th)[:, None] * B[1]
    else:
        # the nonnegative cone is a small part of the sphere: sample more, keep its points
        g = np.random.default_rng(ang.size).normal(size=(int(count) * 4 ** (dim - 2), dim))
        d = (g / np.linalg.norm(g, axis=1, keepdims=True)) @ B
    d = d[np.all(d >= -1e-9 * np.max(np.abs(d), axis=1, keepdims=True), axis=1)]
    d = np.clip(d, 0.0, None)
    if dim > 2 and d.shape[0] > count:
        d = d[:int(count)]
    return d / np.max(d, axis=1, keepdims=True)


def seed_steps(unit: float) -> np.ndarray:
    """The seed's values of the largest normal force [N] for a disk's ``fsigma R`` force
    ``unit`` [N]."""
    return np.geomspace(_SEED_LOW, _SEED_HIGH, SEED_STEPS) * unit


def photo_noise(image: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                mask: float = 0.9) -> float:
    """The photo's pixel noise [intensity, standard deviation] from the disks' interiors.

    Parameters
    ----------
    image : (H, W) ndarray
    centers : (N, 2) ndarray
        ``(row, col)`` [pixels].
    radii : (N,) ndarray
        [pixels].
    mask : float
        Pixels within ``mask * radius`` of each centre.

    Returns
    -------
    float
        The lower quartile over the disks of each disk's noise estimate (NaN without
        pixels).

    Notes
    -----
    The kernel ``[1, -2, 1]^T [1, -2, 1]`` (Immerkaer 1996) takes a second difference along
    both axes: it is 0 on a pattern that varies along one direction, as a fringe does
    locally, and has a gain of 6 on white noise; a disk's estimate is the median of its
    absolute value / (0.6745 * 6). Fringes closer than a few pixels, where the photo is
    sharp, add to it (about 0.07 against a noise of 0.05 at two fringes per ``fsigma R``
    without blur; within 8 % of it with a blur of 1 px or more).
    """
    img = np.asarray(image, dtype=float)
    out = []
    for (r0, c0), radius in zip(np.asarray(centers, dtype=float), np.asarray(radii, float)):
        reach = mask * float(radius)
        lo_r, hi_r = max(int(r0 - reach), 1), min(int(r0 + reach) + 1, img.shape[0] - 1)
        lo_c, hi_c = max(int(c0 - reach), 1), min(int(c0 + reach) + 1, img.shape[1] - 1)
        if hi_r <= lo_r or hi_c <= lo_c:
            continue
        rr, cc = np.mgrid[lo_r:hi_r, lo_c:hi_c]
        inside = (rr - r0) ** 2 + (cc - c0) ** 2 <= reach * reach
        if inside.sum() < 20:
            continue
        crop = img[lo_r - 1:hi_r + 1, lo_c - 1:hi_c + 1]      # the disk's box, 1 px wider
        d2r = crop[:-2, :] - 2.0 * crop[1:-1, :] + crop[2:, :]
        k = d2r[:, :-2] - 2.0 * d2r[:, 1:-1] + d2r[:, 2:]     # centred on crop[1:-1, 1:-1]
        vals = k[inside]
        out.append(float(np.median(np.abs(vals))) / (0.6745 * 6.0))
    return float(np.percentile(out, 25)) if out else math.nan
