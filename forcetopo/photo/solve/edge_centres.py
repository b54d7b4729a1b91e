"""Given disks' centres and radii refined on the photo's own disk edges, before any force fit.

A circle detector (or a hand) puts a centre 1–3 px off and rounds a radius to the pixel;
above one fringe order that moves every contact point, and the fringes next to it, by a
fringe spacing, so that no load draws the photo's fringes (``docs/solve.md``, *Centres from
the disks' edges*). Where a disk's rim meets the background (a pore between disks, not a
neighbour, a wall's frame or a blanked part of the photo), the rim is a step in intensity
whose position is measured to a fraction of a pixel: along rays from the given centre, the
strongest step of the right sign within ``±reach`` of the given radius, placed on the
sub-pixel peak of the smoothed profile's derivative. A disk whose rim points surround it
(:data:`EDGE_MAX_GAP`) gets the circle fitted to them (a Tukey-weighted start on the given
radius, then an algebraic least-squares circle, the points more than 2.5 robust sds off
trimmed, three passes); a disk seen on an arc only (:data:`EDGE_MAX_ARC_GAP`) gets the
centre of the circle of its given radius plus the edges' median offset from the given radii
measured on the first kind. A fit is kept only where enough of the rim is seen and the fit
is tight (:data:`EDGE_MIN_POINTS`, :data:`EDGE_MAX_RMS`), and moves the centre by at most
``max_shift`` of the radius.

A disk's outline is the circle of its face only when the camera looks straight at it: seen
off-axis, the outline is the union of the front and back faces' circles (the side wall
shows as a crescent), and its centre lies between theirs (``docs/solve.md``).

The step's sign follows the field: in light field a disk is darker than the bright
background, in dark field brighter. The image read is the photo's channel with the most
contrast between the disks' middles and the pores (:func:`edge_channel`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["EdgeCentres", "edge_centres", "edge_channel", "EDGE_MIN_POINTS", "EDGE_MAX_GAP",
           "EDGE_MAX_ARC_GAP", "EDGE_MAX_RMS", "WALL_MARGIN", "NEIGHBOUR_MARGIN"]

#: Fewest rim points (of :data:`EDGE_RAYS` rays) a circle is fitted to.
EDGE_MIN_POINTS = 30
#: Largest angular gap [rad] between the fitted rim points: the edge seen all round.
EDGE_MAX_GAP = 0.5 * math.pi
#: Largest angular gap [rad] of a disk fitted on the given radius (an arc: stage 2).
EDGE_MAX_ARC_GAP = 1.4 * math.pi
#: Largest rms distance [pixels] of the kept rim points from the fitted circle.
EDGE_MAX_RMS = 0.8
#: Rim points closer than this to a wall or frame line [pixels] are not used.
WALL_MARGIN = 3.0
#: Rim points closer than this to another disk's given circle, or inside it [pixels], are
#: not used (the neighbour's rim, or the contact between the two).
NEIGHBOUR_MARGIN = 2.0
#: Smallest step across a rim point (5 px), as a fraction of the difference between the
#: pores' and the disks' median levels (a light-field disk's unloaded rim is nearly as
#: bright as the background; its step is still there).
STEP_FRACTION = 0.25
#: Rays per disk.
EDGE_RAYS = 180
#: Sampling step along a ray [pixels].
_STEP = 0.25


@dataclass(frozen=True)
class EdgeCentres:
    """Centres and radii measured on the disks' edges.

    Attributes
    ----------
    centers : (N, 2) ndarray
        ``(row, col)`` [pixels]: the measured centre where kept, else the given one.
    radii : (N,) ndarray
        [pixels]: the measured radius where kept, else the given one.
    moved : (N,) bool ndarray
        The disks whose edge fit was kept.
    points : (N,) int ndarray
        Rim points the circle was fitted to (after trimming; 0 where none was).
    rms : (N,) ndarray
        Their rms distance from the circle [pixels] (NaN where no fit).
    parallax : ParallaxFit or None
        With ``parallax=True``: the joint fit of the mid-plane centres and the photo's
        parallax field (:func:`forcetopo.photo.solve.parallax.fit_parallax`).
    """

    centers: np.ndarray
    radii: np.ndarray
    moved: np.ndarray
    points: np.ndarray
    rms: np.ndarray
    parallax: object = None

    def as_dict(self, given_centers: np.ndarray, given_radii: np.ndarray) -> dict:
        """A JSON-ready summary: disks moved, the shifts' median and largest [pixels], the
        radii's median change [pixels]."""
        shift = np.hypot(*(self.centers - given_centers).T)
        dr = self.radii - given_radii
        m = self.moved
        out = {"moved": int(m.sum()), "disks": int(m.size),
               "shift_px_median": float(np.median(shift[m])) if m.any() else 0.0,
               "shift_px_max": float(shift[m].max()) if m.any() else 0.0,
               "radius_change_px_median": float(np.median(dr[m])) if m.any() else 0.0}
        if self.parallax is not None:
            out["parallax"] = self.parallax.as_dict()
        return out


def edge_channel(rgb: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """The channel of ``rgb`` with the largest contrast between the disks' middles (within
    0.7 of the radius) and the pores (pixels beyond 1.15 radii of every disk, inside the
    disks' bounding box), relative to its sd; a grey image is returned as it is.

    Parameters
    ----------
    rgb : (H, W) or (H, W, C) ndarray
    centers : (N, 2) ndarray
        ``(row, col)`` [pixels].
    radii : (N,) ndarray
        [pixels].

    Returns
    -------
    (H, W) float ndarray
    """
    img = np.asarray(rgb, dtype=float)
    if img.ndim == 2:
        return img
    inside, pore = _regions(img.shape[:2], centers, radii)
    if not inside.any() or not pore.any():
        return img.mean(axis=2)
    best, pick = -1.0, 0
    for ch in range(img.shape[2]):
        v = img[..., ch]
        sd = float(v[inside | pore].std()) or 1.0
        score = abs(float(np.median(v[inside]) - np.median(v[pore]))) / sd
        if score > best:
            best, pick = score, ch
    return img[..., pick]


def _regions(shape, centers, radii, step=2):
    """Boolean masks (on a grid of every ``step`` pixels, full size) of the disks' middles
    and of the pores within the disks' bounding box."""
    h, w = shape
    rows = np.arange(0, h, step)
    cols = np.arange(0, w, step)
    R, C = np.meshgrid(rows, cols, indexing="ij")
    inside = np.zeros(R.shape, bool)
    near = np.zeros(R.shape, bool)
    for (cr, cc), r in zip(centers, radii):
        d2 = (R - cr) ** 2 + (C - cc) ** 2
        inside |= d2 < (0.7 * r) ** 2
        near |= d2 < (1.15 * r) ** 2
    lo_r, hi_r = np.min(centers[:, 0] - radii), np.max(centers[:, 0] + radii)
    lo_c, hi_c = np.min(centers[:, 1] - radii), np.max(centers[:, 1] + radii)
    box = (R >= lo_r) & (R <= hi_r) & (C >= lo_c) & (C <= hi_c)
    full_in = np.zeros(shape, bool)
    full_pore = np.zeros(shape, bool)
    full_in[np.ix_(rows, cols)] = inside
    full_pore[np.ix_(rows, cols)] = ~near & box
    return full_in, full_pore


def _circle(rows, cols):
    """Algebraic (Kåsa) least-squares circle ``(row, col, r)`` through the points."""
    A = np.column_stack([rows, cols, np.ones_like(rows)])
    b = rows * rows + cols * cols
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    r0, c0 = 0.5 * sol[0], 0.5 * sol[1]
    rad2 = sol[2] + r0 * r0 + c0 * c0
    return r0, c0, math.sqrt(rad2) if rad2 > 0 else math.nan


def _rim_points(img, center, r, sign, reach, threshold, step_min=0.0):
    """Sub-pixel rim distances [pixels] along :data:`EDGE_RAYS` rays from ``center`` (NaN
    where the ray does not step into the background within ``±reach`` of ``r``: beyond the
    ``threshold`` outside, by at least ``step_min`` across 5 px) and the rays' angles."""
    from scipy import ndimage as ndi

    theta = np.linspace(0.0, 2 * math.pi, EDGE_RAYS, endpoint=False)
    s = np.arange(r - reach - 3.0, r + reach + 3.0 + _STEP / 2, _STEP)
    rows = center[0] + np.sin(theta)[:, None] * s[None, :]
    cols = center[1] + np.cos(theta)[:, None] * s[None, :]
    h, w = img.shape
    ok_ray = ((rows.min(axis=1) >= 0) & (rows.max(axis=1) <= h - 1)
              & (cols.min(axis=1) >= 0) & (cols.max(axis=1) <= w - 1))
    prof = ndi.map_coordinates(img, [rows.ravel(), cols.ravel()], order=1,
                               mode="nearest").reshape(rows.shape) * sign
    prof = ndi.gaussian_filter1d(prof, 0.75 / _STEP, axis=1)
    grad = np.gradient(prof, _STEP, axis=1)
    band = (s >= r - reach) & (s <= r + reach)
    idx = np.flatnonzero(band)
    g = grad[:, idx]
    k = np.argmax(g, axis=1)
    peak = g[np.arange(theta.size), k]
    j = idx[k]
    # the outside must be background (beyond the threshold), the inside disk
    out_at = np.minimum(j + int(round(2.5 / _STEP)), s.size - 1)
    in_at = np.maximum(j - int(round(2.5 / _STEP)), 0)
    rays = np.arange(theta.size)
    ok = (ok_ray & (peak > 0) & (prof[rays, out_at] > threshold)
          & (prof[rays, out_at] - prof[rays, in_at] >= step_min)
          & (j > idx[0]) & (j < idx[-1]))
    # parabola through the derivative's peak and its neighbours
    jm, jp = np.clip(j - 1, 0, s.size - 1), np.clip(j + 1, 0, s.size - 1)
    gm, g0, gp = (grad[np.arange(theta.size), jm], grad[np.arange(theta.size), j],
                  grad[np.arange(theta.size), jp])
    den = gm - 2 * g0 + gp
    frac = np.where(np.abs(den) > 1e-12, 0.5 * (gm - gp) / np.where(den == 0, 1, den), 0.0)
    dist = s[j] + np.clip(frac, -0.5, 0.5) * _STEP
    return np.where(ok, dist, np.nan), theta


def _largest_gap(angles):
    """Largest angular gap [rad] between the angles (``2π`` for fewer than two)."""
    if angles.size < 2:
        return 2 * math.pi
    a = np.sort(angles)
    return float(np.max(np.diff(np.concatenate([a, a[:1] + 2 * math.pi]))))


def _fixed_circle(rows, cols, radius, start):
    """Least-squares centre ``(row, col)`` of a circle of the given radius through the
    points (Gauss–Newton from ``start``)."""
    c = np.array(start, dtype=float)
    for _ in range(20):
        d = np.column_stack([rows - c[0], cols - c[1]])
        dist = np.hypot(d[:, 0], d[:, 1])
        dist = np.where(dist > 0, dist, 1e-9)
        res = dist - radius
        J = -d / dist[:, None]
        step, *_ = np.linalg.lstsq(J, -res, rcond=None)
        c += step
        if float(step @ step) < 1e-8:
            break
    return float(c[0]), float(c[1])


def _tukey_start(rows, cols, radius, start, scale=1.5):
    """The rim points within ``scale`` pixels of a circle of ``radius`` whose centre is
    fitted from ``start`` with Tukey's biweight (iteratively reweighted, scale ``2 scale``
    then ``scale``): a start that the points of a fringe or a neighbour do not pull."""
    c = np.array(start, dtype=float)
    for width in (4 * scale, 2 * scale, scale, scale):
        for _ in range(5):
            d = np.column_stack([rows - c[0], cols - c[1]])
            dist = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-9)
            res = dist - radius
            w = np.where(np.abs(res) < width, (1 - (res / width) ** 2) ** 2, 0.0)
            if np.count_nonzero(w) < 3:
                return np.abs(res) <= scale
            J = -d / dist[:, None]
            sw = np.sqrt(w)
            step, *_ = np.linalg.lstsq(J * sw[:, None], -res * sw, rcond=None)
            c += step
    d = np.hypot(rows - c[0], cols - c[1]) - radius
    return np.abs(d) <= scale


def _robust_fit(rows, cols, radius, start, radius_hint=None):
    """A circle through the rim points, started from those near the circle of ``radius``
    (or ``radius_hint``) fitted robustly about ``start`` (:func:`_tukey_start`), those more
    than 2.5 robust sds off trimmed (three passes): ``(row, col, r, kept, rms)`` or None
    with fewer than :data:`EDGE_MIN_POINTS`. ``radius`` None: the radius free (algebraic
    fit), else fixed."""
    radius_hint = radius if radius is not None else radius_hint
    if rows.size < EDGE_MIN_POINTS:
        return None
    keep = _tukey_start(rows, cols, radius_hint, start)
    fit = None
    for _ in range(3):
        if keep.sum() < EDGE_MIN_POINTS:
            return None
        if radius is None:
            fit = _circle(rows[keep], cols[keep])
        else:
            fit = (*_fixed_circle(rows[keep], cols[keep], radius, start), radius)
        if not np.isfinite(fit[2]):
            return None
        res = np.hypot(rows - fit[0], cols - fit[1]) - fit[2]
        sd = max(1.4826 * float(np.median(np.abs(res[keep]))), 0.25)
        keep = np.abs(res) <= 2.5 * sd
    if keep.sum() < EDGE_MIN_POINTS:
        return None
    res = np.hypot(rows[keep] - fit[0], cols[keep] - fit[1]) - fit[2]
    return fit[0], fit[1], fit[2], keep, float(np.sqrt(np.mean(res * res)))


def _clear_of(rows, cols, lines, r):
    """Points farther than :data:`WALL_MARGIN` inside every wall line (those beyond a
    segment's ends by more than ``r`` not counted)."""
    ok = np.ones(rows.shape, bool)
    for p0, p1, n in lines:
        seg = p1 - p0
        length = float(np.hypot(*seg))
        if length == 0:
            continue
        u = seg / length
        dr, dc = np.nan_to_num(rows) - p0[0], np.nan_to_num(cols) - p0[1]
        along = dr * u[0] + dc * u[1]
        depth = dr * n[0] + dc * n[1]
        ok &= ~((depth < WALL_MARGIN) & (along >= -r) & (along <= length + r))
    return ok


def edge_centres(image: np.ndarray, centers: np.ndarray, radii: np.ndarray, *,
                 field: str = "light", max_shift: float = 0.15, reach: float = 0.15,
                 fit_radius: bool = False, walls=(), arcs: bool = True,
                 parallax: bool = False, face: str = "mid") -> EdgeCentres:
    """Each disk's centre (and radius) fitted to its rim where the rim meets the background.

    Parameters
    ----------
    image : (H, W) float ndarray
        The photo's channel to read the edges on (:func:`edge_channel`); NaN not allowed.
    centers : (N, 2) ndarray
        Given ``(row, col)`` [pixels].
    radii : (N,) ndarray
        Given radii [pixels].
    field : {"light", "dark"}
        Light field: the disks darker than the background; dark: brighter.
    max_shift : float
        Largest centre move kept, as a fraction of the radius.
    reach : float
        The rim is looked for within this fraction of the given radius of it.
    fit_radius : bool
        Keep the measured radius (else the given one, the default: on the Gsq photos the
        measured radii, 0.4 px larger in the median, lowered the fit; the centre is
        measured either way).
    arcs : bool
        Also fit the disks whose rim is seen on an arc only (gaps up to
        :data:`EDGE_MAX_ARC_GAP`), on the given radius plus the edge's offset from the given
        radii measured on the disks seen all round; else those are left where given.
    walls : sequence of Wall
        Walls and the box's frame edges (:func:`forcetopo.photo.solve.hidden.frame_edges`):
        a rim point within :data:`WALL_MARGIN` of one, or beyond it, is not used (there the
        step is the wall's or the frame's, not the disk's).
    parallax : bool
        Fit each disk's outline as the union of its front and back faces' circles (the same
        radius), shifted by one affine parallax field over the photo fitted jointly from
        every disk's rim points (:mod:`forcetopo.photo.solve.parallax`: a camera looking
        off-axis), instead of one circle per disk; a disk is moved where it has at least
        20 rim points and the move is within ``max_shift``.
    face : {"mid", "front", "back"}
        With ``parallax``: the centre returned, the mid-plane's (the default: the fringes
        are those of the stress seen through the whole thickness) or a face's.

    Returns
    -------
    EdgeCentres
    """
    from ...errors import InputError

    if field not in ("light", "dark"):
        raise InputError(f"field= must be 'light' or 'dark' for the disks' edges, got {field!r}")
    if face not in ("mid", "front", "back"):
        raise InputError(f"face= must be 'mid', 'front' or 'back', got {face!r}")
    img = np.asarray(image, dtype=float)
    centers = np.asarray(centers, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).ravel()
    lines = [(np.asarray(w.p0, float), np.asarray(w.p1, float), np.asarray(w.normal, float))
             for w in walls]
    n = radii.size
    out_c, out_r = centers.copy(), radii.copy()
    moved = np.zeros(n, bool)
    points = np.zeros(n, int)
    rms = np.full(n, np.nan)
    if n == 0:
        return EdgeCentres(out_c, out_r, moved, points, rms)
    sign = 1.0 if field == "light" else -1.0
    inside, pore = _regions(img.shape, centers, radii)
    if not inside.any() or not pore.any():
        return EdgeCentres(out_c, out_r, moved, points, rms)
    disk_level, pore_level = float(np.median(img[inside])), float(np.median(img[pore]))
    threshold = sign * 0.5 * (disk_level + pore_level)
    step_min = STEP_FRACTION * abs(pore_level - disk_level)
    rims = []
    for k in range(n):
        r = float(radii[k])
        dist, theta = _rim_points(img, centers[k], r, sign, max(2.0, reach * r), threshold,
                                  step_min)
        pr = centers[k, 0] + np.sin(theta) * dist
        pc = centers[k, 1] + np.cos(theta) * dist
        ok = np.isfinite(dist) & _clear_of(pr, pc, lines, r)
        near = np.flatnonzero(np.hypot(*(centers - centers[k]).T) < radii + r + 2 * reach * r)
        for j in near[near != k]:  # a neighbour's own rim, or the contact between them
            ok &= (np.hypot(np.nan_to_num(pr) - centers[j, 0], np.nan_to_num(pc) - centers[j, 1])
                   > radii[j] + NEIGHBOUR_MARGIN)
        rims.append((pr[ok], pc[ok], theta[ok]))
    if parallax:
        two = _parallax_centres(rims, centers, radii, max_shift, fit_radius, face)
        if np.any(two.parallax.coef != 0):
            return two
        fit_two = two.parallax   # no parallax measured: the one-circle fit below
    # stage 1: disks whose rim is seen all round, centre and radius free
    offset = []
    for k in range(n):
        fit = _robust_fit(*rims[k][:2], None, centers[k], float(radii[k]))
        if fit is None:
            continue
        row, col, rad, keep, err = fit
        gap = _largest_gap(rims[k][2][keep])
        points[k], rms[k] = int(keep.sum()), err
        if (gap <= EDGE_MAX_GAP and err <= EDGE_MAX_RMS
                and math.hypot(row - centers[k, 0], col - centers[k, 1]) <= max_shift * radii[k]
                and abs(rad - radii[k]) <= reach * radii[k]):
            out_c[k] = row, col
            if fit_radius:
                out_r[k] = rad
            moved[k] = True
            offset.append(rad - radii[k])
    # stage 2: the others from the arcs they show, on the given radius less the edge's
    # offset from the given radii measured in stage 1 (the centre of an arc is not fixed
    # without its radius)
    bias = float(np.median(offset)) if len(offset) >= 3 else 0.0
    for k in np.flatnonzero(~moved) if arcs else ():
        fit = _robust_fit(*rims[k][:2], float(radii[k]) + bias, centers[k])
        if fit is None:
            continue
        row, col, rad, keep, err = fit
        gap = _largest_gap(rims[k][2][keep])
        points[k], rms[k] = int(keep.sum()), err
        if (gap <= EDGE_MAX_ARC_GAP and err <= EDGE_MAX_RMS
                and math.hypot(row - centers[k, 0], col - centers[k, 1])
                <= max_shift * radii[k]):
            out_c[k] = row, col
            moved[k] = True
    return EdgeCentres(out_c, out_r, moved, points, rms,
                       parallax=fit_two if parallax else None)


def _parallax_centres(rims, centers, radii, max_shift, fit_radius, face) -> EdgeCentres:
    """:func:`edge_centres` with the two faces and the photo's parallax field
    (:func:`forcetopo.photo.solve.parallax.fit_parallax`)."""
    from .parallax import fit_parallax

    fit = fit_parallax([(r[0], r[1]) for r in rims], centers, radii)
    new = fit.face_centres(face)
    shift = np.hypot(*(new - centers).T)
    moved = fit.used & (shift <= max_shift * radii)
    out_c = np.where(moved[:, None], new, centers)
    out_r = np.where(moved & fit_radius, fit.radii, radii)
    points = np.array([r[0].size for r in rims], int)
    rms = np.where(fit.used, fit.rms, np.nan)
    return EdgeCentres(out_c, out_r, moved, points, rms, parallax=fit)
