"""A per-contact start for one disk's fit: each contact's force from the fringes near it.

Near a contact point the photo is dominated by that contact's own Flamant field, whose
fringe order falls like ``2 F / (pi fsigma d)`` with the distance ``d``: the fringe spacing
there fixes the force. Each contact in turn is given the force (magnitude and direction)
that best matches the pixels closer to it than to any other contact and within half a
radius, the other contacts held (a few Gauss-Seidel sweeps). The model on those pixels is
the full stress of all contacts (:func:`forcetopo.photo.render.stress.stress_basis` columns of the
disk); the optics' blur is taken into account by the contrast it leaves to fringes of the
local spacing (a Gaussian blur of width ``sigma`` multiplies ``cos(2 pi N)`` by
``exp(-2 pi^2 sigma^2 |grad N|^2)`` where ``N`` is locally linear), with ``|grad N|``
from the contact's own field, ``N / d``. Pixels where a candidate's own fringes are closer
than the sampling are not scored for that candidate (their mean squared residual is).

The result is a set of unbalanced loads ``(fn, ft)``; :func:`forcetopo.photo.solve.disk_fit.fit_disk`
projects it on the balanced loads and refines it like its other starts (``docs/solve.md``).

Units: forces [N], ``fsigma`` [N/m], ``m_per_px`` [m / pixel]; distances [pixels].
"""

from __future__ import annotations

import math

import numpy as np

from ..._numba import jit, jit_inline
from ._fit_kernels import _sin2, pass_spans, vertical_row

__all__ = ["contact_start", "contact_zones", "zone_costs", "zone_cost_function"]

#: Pixels within this fraction of the radius from a contact point are its own.
_REACH = 0.5
#: Force magnitudes scanned per contact, from ``_LOW`` to ``_HIGH`` times the scale.
_MAGNITUDES = 31
_LOW, _HIGH = 0.15, 5.0
#: Directions of the force from the contact normal [rad] (``atan(ft / fn)``).
_DIRECTIONS = np.linspace(-0.5, 0.5, 5)
#: Gauss-Seidel sweeps over the contacts.
_SWEEPS = 2
#: Fewest scored pixels for a candidate to count.
_MIN_PIXELS = 12
_FLOOR = 2.0


def contact_start(dx: np.ndarray, dy: np.ndarray, obs: np.ndarray, fitted: np.ndarray,
                  D: np.ndarray, S: np.ndarray, radius: float, angles: np.ndarray, *,
                  fsigma: float, m_per_px: float, field: str, gain: float, offset: float,
                  blur: float, stride: int, scale: float, upper: float = math.inf,
                  sweeps: int = _SWEEPS, grid: tuple | None = None) -> np.ndarray:
    """Each contact's force from the fringes near it (module docstring).

    Parameters
    ----------
    dx, dy : (P,) ndarray
        Pixel offsets from the disk's centre [pixels] (column, row): the pixels the model
        is evaluated on (with ``blur``, the whole disk's grid, which the blur mixes).
    obs : (P,) ndarray
        Observed intensity at those pixels (used where ``fitted``).
    fitted : (P,) ndarray of bool
        Pixels that may be scored (inside the fit's mask and the image).
    D, S : (P, 2z) ndarray
        ``sxx - syy`` and ``sxy`` per unit load (normal loads, then tangential) [1/m].
    radius : float
        [pixels]
    angles : (z,) ndarray
        Contact directions [rad].
    fsigma, m_per_px : float
        [N/m], [m / pixel].
    field : {"dark", "light"}
    gain, offset : float
        Intensity model ``offset + gain * sin^2``.
    blur : float
        Gaussian blur of the photo [pixels], applied to the model near each contact.
    stride : int
        Sampling step of the pixels [pixels].
    scale : float
        Typical force per contact [N]; the scan spans ``0.15 ... 5`` times it.
    upper : float
        Largest force magnitude [N] scanned.
    sweeps : int
        Gauss-Seidel sweeps.
    grid : (rows, cols), optional
        With ``blur``: the pixels are this grid, flattened row by row (every ``stride``
        pixels); the model is blurred on the box of the grid around each contact's pixels.

    Returns
    -------
    (2, z) ndarray
        ``(fn, ft)`` [N], not balanced.
    """
    angles = np.asarray(angles, dtype=float).ravel()
    z = angles.size
    mags = float(scale) * np.geomspace(_LOW, _HIGH, _MAGNITUDES)
    mags = mags[mags <= upper] if np.any(mags <= upper) else mags[:1]
    fn_c = (mags[:, None] * np.cos(_DIRECTIONS)[None, :]).ravel()
    ft_c = (mags[:, None] * np.sin(_DIRECTIONS)[None, :]).ravel()
    zones = contact_zones(dx, dy, fitted, radius, angles, blur=blur, stride=stride, grid=grid)
    p = np.concatenate([np.full(z, float(scale)), np.zeros(z)])
    for _ in range(int(sweeps)):
        for k in range(z):
            if zones[k] is None:
                continue
            costs = zone_cost_function(zones[k], D, S, obs, p, k, fsigma=fsigma,
                                       field=field, gain=gain, offset=offset)
            # only the minimum is sought: the candidate nearest the contact's current force
            # first, its cost a bound at which the others stop (the same minimum)
            # first, then the middle direction of every other magnitude, whose best bounds
            # the rest (each candidate's sum is the same whichever came before it)
            lead = int(np.argmin(np.hypot(fn_c - p[k], ft_c - p[z + k])))
            bound = costs(fn_c[lead:lead + 1], ft_c[lead:lead + 1])[0]
            bound = bound if math.isfinite(bound) else math.inf
            first = _first_candidates(fn_c.size)
            cost = costs(fn_c, ft_c, prior=np.where(first, 0.0, np.inf), best=bound)
            bound = min(bound, float(cost.min()))
            cost = np.where(first, cost, costs(fn_c, ft_c, prior=np.where(first, np.inf, 0.0),
                                               best=bound))
            best = int(np.argmin(cost))
            p[k], p[z + k] = fn_c[best], ft_c[best]
    return np.vstack([p[:z], p[z:]])


def _first_candidates(count: int) -> np.ndarray:
    """The candidates :func:`contact_start` scores first (of ``count``, magnitudes by
    directions flattened): the middle direction of every other magnitude."""
    first = np.zeros(count, dtype=bool)
    first[_DIRECTIONS.size // 2::2 * _DIRECTIONS.size] = True
    return first


def contact_zones(dx: np.ndarray, dy: np.ndarray, fitted: np.ndarray, radius: float,
                  angles: np.ndarray, *, blur: float, stride: int,
                  grid: tuple | None = None) -> list:
    """Each contact's own pixels on a disk's grid: closer to it than to any other contact,
    within ``_REACH`` radii of its point and outside ``_FLOOR`` sampling steps of it.

    Parameters
    ----------
    dx, dy, fitted, radius, angles, blur, stride, grid
        As :func:`contact_start` (``dx``, ``dy`` [pixels], ``blur`` [pixels]).

    Returns
    -------
    list of ``(sel, sup, w)`` or None per contact
        ``sel``: the scored pixels (indices into ``dx``); ``sup``: the pixels the model is
        evaluated on (with blur the box of the grid the blur reaches from ``sel``, else
        ``sel``); ``w``: ``(box shape, positions of sel in the box, blur in grid steps)`` or
        None without blur. None where fewer than ``_MIN_PIXELS`` pixels are left.
    """
    angles = np.asarray(angles, dtype=float).ravel()
    z = angles.size
    r = float(radius)
    blur = float(blur)
    cx, cy = r * np.cos(angles), r * np.sin(angles)
    dist = np.hypot(dx[:, None] - cx[None, :], dy[:, None] - cy[None, :])  # (P, z)
    owner = np.argmin(dist, axis=1)
    h = max(float(stride), 1.5, 1.5 * blur)
    zones = []
    for k in range(z):
        sel = np.flatnonzero(fitted & (owner == k) & (dist[:, k] < _REACH * r)
                             & (dist[:, k] >= _FLOOR * h))
        if sel.size < _MIN_PIXELS:
            zones.append(None)
            continue
        if blur > 0:  # the model on the grid's box the blur reaches from those pixels
            gr, gc = np.divmod(sel, grid[1])
            pad = int(math.ceil(4.0 * blur / stride))
            r0, r1 = max(gr.min() - pad, 0), min(gr.max() + pad + 1, grid[0])
            c0, c1 = max(gc.min() - pad, 0), min(gc.max() + pad + 1, grid[1])
            box = (np.arange(r0, r1)[:, None] * grid[1] + np.arange(c0, c1)[None, :])
            sup = box.ravel()
            w = (box.shape, (gr - r0) * box.shape[1] + (gc - c0), blur / stride)
        else:
            sup, w = sel, None
        zones.append((sel, sup, w))
    return zones


def zone_costs(zone: tuple, D: np.ndarray, S: np.ndarray, obs: np.ndarray, p: np.ndarray,
               k: int, fn_c: np.ndarray, ft_c: np.ndarray, *, fsigma: float, field: str,
               gain: float, offset: float, prior: np.ndarray | None = None,
               weight: float = 1.0, best: float = math.inf,
               final: bool = True) -> np.ndarray:
    """Sum of squared residuals on contact ``k``'s zone (:func:`contact_zones`) of each
    candidate force ``(fn_c, ft_c)`` [N] of contact ``k``, the disk's other contacts held at
    the loads ``p = (fn..., ft...)`` [N] (``D``, ``S``, ``obs`` as :func:`contact_start`).
    Compiled (:func:`_zone_costs`); the blur as :func:`scipy.ndimage.gaussian_filter1d`
    with ``mode="nearest"`` on the zone's box.

    With ``prior`` (C,): ``prior + weight * cost`` per candidate, ``inf`` where it is
    certain to exceed ``best`` or (``final``: the sums are complete) the smallest sum of the
    candidates before it, so that only a minimum is sought and most candidates stop early
    (:func:`_zone_bounded`; the values kept are the same to the last bit)."""
    return zone_cost_function(zone, D, S, obs, p, k, fsigma=fsigma, field=field, gain=gain,
                              offset=offset)(fn_c, ft_c, prior=prior, weight=weight,
                                             best=best, final=final)


def zone_cost_function(zone: tuple, D: np.ndarray, S: np.ndarray, obs: np.ndarray,
                       p: np.ndarray, k: int, *, fsigma: float, field: str, gain: float,
                       offset: float):
    """:func:`zone_costs` of contact ``k``'s zone as a function of the candidates
    ``(fn_c, ft_c, prior=None, weight=1.0, best=inf, final=True)``: the zone's phases are
    formed once for every call."""
    sel, sup, w = zone
    z = p.size // 2
    k_opt = math.pi / fsigma
    Dk, Sk = D[sup], S[sup]
    rest = np.array(p, dtype=float)
    rest[k] = rest[z + k] = 0.0
    cols = np.column_stack([Dk @ rest, Sk @ rest, Dk[:, k], Dk[:, z + k], Sk[:, k],
                            Sk[:, z + k]]) * k_opt
    if w is None:
        shape, where, sigma = (1, sup.size), np.arange(sel.size), 0.0
    else:
        shape, where, sigma = w
    taps = _gaussian_taps(sigma)
    cols = np.ascontiguousarray(cols)
    where = np.ascontiguousarray(where, dtype=np.int64)
    obs_z = np.ascontiguousarray(obs[sel], dtype=float)
    ordered = where.size < 2 or bool(np.all(np.diff(where) >= 0))  # the bound needs it
    rows_n, cols_n, dark = int(shape[0]), int(shape[1]), field == "dark"

    def costs(fn_c, ft_c, prior=None, weight=1.0, best=math.inf, final=True):
        args = (cols, rows_n, cols_n, where, obs_z, np.ascontiguousarray(fn_c, dtype=float),
                np.ascontiguousarray(ft_c, dtype=float), taps, float(gain), float(offset),
                dark)
        if prior is None:
            return _zone_costs(*args)
        if not ordered:
            return np.asarray(prior, dtype=float) + float(weight) * _zone_costs(*args)
        return _zone_bounded(*args, np.ascontiguousarray(prior, dtype=float), float(weight),
                             float(best), bool(final))

    return costs


def _gaussian_taps(sigma: float) -> np.ndarray:
    """Normalised Gaussian weights of ``sigma`` [grid steps] over ``+-ceil(4 sigma)`` (as
    :func:`scipy.ndimage.gaussian_filter1d`); ``[1]`` for no blur."""
    if sigma <= 0:
        return np.ones(1)
    half = int(4.0 * sigma + 0.5)
    x = np.arange(-half, half + 1, dtype=float)
    taps = np.exp(-0.5 * (x / sigma) ** 2)
    return taps / taps.sum()


@jit
def _candidate_sin2(c0, c1, c2, c3, c4, c5, i, f, t):
    """The unblurred ``sin^2`` of pixel ``i`` with the candidate loads ``f``, ``t`` on the
    contact: its phases ``d``, ``s`` from the six phase columns (see :func:`_zone_costs`)."""
    d = c0[i] + c2[i] * f + c3[i] * t
    s = c1[i] + c4[i] * f + c5[i] * t
    return _sin2(math.sqrt(d * d + 4.0 * s * s))


@jit
def _zone_buffers(cols, rows_n, cols_n, where, taps, n_candidates):
    """What :func:`_zone_costs` and :func:`_zone_bounded` work in: the six phase columns of
    ``cols`` contiguous (``c0 .. c5``: the model loops over a row's span are vector loops),
    the blur's half width ``half`` [pixels], the model ``base`` and its vertical pass
    ``vert`` (``rows_n x cols_n`` flattened by rows, not initialised), the costs ``out``
    (``n_candidates``) and the passes' spans ``vlo, vhi, mlo, mhi`` (:func:`pass_spans`)."""
    nb = rows_n * cols_n
    c0, c1, c2 = cols[:, 0].copy(), cols[:, 1].copy(), cols[:, 2].copy()
    c3, c4, c5 = cols[:, 3].copy(), cols[:, 4].copy(), cols[:, 5].copy()
    half = (taps.size - 1) // 2
    base = np.empty(nb)
    vert = np.empty(nb)
    out = np.empty(n_candidates)
    vlo, vhi, mlo, mhi = pass_spans(rows_n, cols_n, where, half)
    return c0, c1, c2, c3, c4, c5, half, base, vert, out, vlo, vhi, mlo, mhi


@jit_inline
def _scored_sum(total, c0, c1, c2, c3, c4, c5, vert, taps, half, cols_n, where, obs, e0, e1,
                f, t, gain, offset, dark):
    """``total`` plus the squared residuals of the scored pixels ``where[e0:e1]`` (of a box
    ``cols_n`` wide, flattened by rows) observed ``obs[e0:e1]`` [intensity], added one by
    one in that order: each pixel's model is ``offset + gain * sin^2`` (dark field;
    ``1 - sin^2`` light) with the candidate loads ``f``, ``t``, where ``sin^2`` is the
    horizontal blur pass (``taps``, boundaries: nearest) of the vertical one ``vert`` when
    ``half > 0``, else :func:`_candidate_sin2` of the phase columns ``c0 .. c5``."""
    for e in range(e0, e1):
        i = where[e]
        if half > 0:
            r, q = i // cols_n, i % cols_n
            acc = 0.0
            for j in range(-half, half + 1):
                qq = min(max(q + j, 0), cols_n - 1)
                acc += taps[j + half] * vert[r * cols_n + qq]
        else:
            acc = _candidate_sin2(c0, c1, c2, c3, c4, c5, i, f, t)
        model = offset + gain * (acc if dark else 1.0 - acc)
        res = model - obs[e]
        total += res * res
    return total


@jit
def _zone_costs(cols, rows_n, cols_n, where, obs, fn_c, ft_c, taps, gain, offset, dark):
    """Kernel of :func:`zone_costs`: ``cols`` (B, 6) the phases per unit force (the rest of
    the disk's ``d``, ``s``; contact's ``d`` per ``fn``, per ``ft``; ``s`` per ``fn``, per
    ``ft``) on a ``rows_n x cols_n`` box flattened by rows; the candidate's ``sin^2`` is
    blurred by ``taps`` along the columns of the box, then along the rows at the scored
    pixels ``where`` only (boundaries: nearest, as ``mode="nearest"``). Each pass is
    evaluated only where the next one reads it: per row of the box, the span of columns
    within the blur's reach of a scored pixel (the vertical pass) and the rows the vertical
    pass reads there (the model), so a zone's corners of its box cost nothing."""
    (c0, c1, c2, c3, c4, c5, half, base, vert, out,
     vlo, vhi, mlo, mhi) = _zone_buffers(cols, rows_n, cols_n, where, taps, fn_c.size)
    for c in range(fn_c.size):
        f, t = fn_c[c], ft_c[c]
        if half > 0:
            for r in range(rows_n):
                for q in range(mlo[r], mhi[r] + 1):
                    i = r * cols_n + q
                    base[i] = _candidate_sin2(c0, c1, c2, c3, c4, c5, i, f, t)
            for r in range(rows_n):
                vertical_row(vert, base, taps, r, rows_n, cols_n, 1, vlo[r], vhi[r], half)
        out[c] = _scored_sum(0.0, c0, c1, c2, c3, c4, c5, vert, taps, half, cols_n, where,
                             obs, 0, where.size, f, t, gain, offset, dark)
    return out


@jit
def _zone_bounded(cols, rows_n, cols_n, where, obs, fn_c, ft_c, taps, gain, offset, dark,
                  prior, weight, best, final):
    """:func:`_zone_costs` with a bound: ``prior[c] + weight * cost_c`` per candidate, or
    ``inf`` where that exceeds ``best`` (then the candidate cannot be the minimum of the
    sum). The scored pixels ``where`` must be in increasing order; the model, its vertical
    pass and the squared residuals are computed row by row of the box and a candidate stops
    as soon as its partial sum exceeds the bound (the partial sums only grow). With
    ``final`` the sums are complete and each finished one tightens the bound; without, they
    are a first part of a total (``best``, e.g. a known candidate's total, is held). The
    values not ``inf`` are the same to the last bit as ``prior + weight * _zone_costs(...)``
    (the same operations in the same order); ``weight >= 0``."""
    (c0, c1, c2, c3, c4, c5, half, base, vert, out,
     vlo, vhi, mlo, mhi) = _zone_buffers(cols, rows_n, cols_n, where, taps, fn_c.size)
    # the scored pixels of each row: where[first[r]:first[r + 1]]
    first = np.zeros(rows_n + 1, dtype=np.int64)
    for e in range(where.size):
        first[where[e] // cols_n + 1] += 1
    for r in range(rows_n):
        first[r + 1] += first[r]
    for c in range(fn_c.size):
        f, t = fn_c[c], ft_c[c]
        if not prior[c] <= best:
            out[c] = np.inf
            continue
        total = 0.0
        done = 0  # model rows computed: 0 .. done - 1
        stopped = False
        for r in range(rows_n):
            if first[r] == first[r + 1]:
                continue
            if half > 0:
                top = min(r + half, rows_n - 1)
                while done <= top:
                    o = done * cols_n
                    for q in range(mlo[done], mhi[done] + 1):
                        i = o + q
                        base[i] = _candidate_sin2(c0, c1, c2, c3, c4, c5, i, f, t)
                    done += 1
                vertical_row(vert, base, taps, r, rows_n, cols_n, 1, vlo[r], vhi[r], half)
            total = _scored_sum(total, c0, c1, c2, c3, c4, c5, vert, taps, half, cols_n,
                                where, obs, first[r], first[r + 1], f, t, gain, offset, dark)
            if prior[c] + weight * total > best:
                stopped = True
                break
        if stopped:
            out[c] = np.inf
            continue
        out[c] = prior[c] + weight * total
        if final and out[c] < best:
            best = out[c]
    return out
