"""The fit of one photoelastic disk: balanced loads by construction, per-pixel residuals,
several starts (the method is described in :mod:`forcetopo.photo.solve.packing_fit` and
``docs/solve.md``).

Units: forces [N], ``fsigma`` [N/m], ``m_per_px`` [m / pixel]; pixel coordinates ``(row,
col)``, 0-based, pixel centres at integers; contact angles [rad] in image coordinates (x =
column, y = row, y down).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike

from ... import defaults
from ...errors import InputError
from ..render.fringe import fringe_base, fringe_slope

__all__ = [
    "DEFAULT_MASK",
    "DEFAULT_STARTS",
    "DEFAULT_CANDIDATES",
    "DEFAULT_MAX_DISK_PIXELS",
    "MAX_GAIN",
    "ContactList",
    "DiskFit",
    "contact_list",
    "balanced_basis",
    "fit_disk",
]

#: Pixels within this fraction of the radius are fitted (the rim and the contact points,
#: where fringes are denser than the pixels, are left out).
DEFAULT_MASK = defaults.FIT_MASK
#: Best-scoring candidate loads refined by least squares per disk.
DEFAULT_STARTS = defaults.FIT_STARTS
#: Number of balanced candidate loads scored per disk before fitting.
DEFAULT_CANDIDATES = defaults.FIT_CANDIDATES
#: Stiffness of the Coulomb cap's penalty rows, per unit of ``fsigma * R`` force and square
#: root of the pixels.
_CAP_WEIGHT = 1e3
#: Largest exclusion around a contact point, as a fraction of the radius.
_MAX_EXCLUSION = 0.5
#: Largest fitted ``gain`` (``fit_gain``): the photo's intensities are in [0, 1], so a
#: fringe cannot be brighter than white. Without it small forces under a huge gain
#: (``gain * sin^2(c F)`` ~ ``gain c^2 F^2`` at small ``F``) are a way out of the joint
#: fit's balance rows that loses the force scale (measured on test.jpg, docs/solve.md).
MAX_GAIN = 1.0
#: Pixels of the coarse grid on which candidate loads are scored and first fitted.
_COARSE_PIXELS = 600
#: Fraction of the radius within which the photo's and the model's ``G^2`` are matched
#: (the disk's inner part, where the fringes are wider than the pixels and the blur).
_G2_MASK = 0.7
#: Start scale [``fsigma * R``] from which the per-contact start is added: below about
#: half a fringe the candidates find the load on their own (docs/solve.md).
_CONTACT_SCAN_LOAD = 0.5
#: Above this many interior pixels a disk is sampled on every ``s``-th row and column.
DEFAULT_MAX_DISK_PIXELS = defaults.FIT_MAX_DISK_PIXELS

_FLAG_Z0 = "z0"
_FLAG_Z1 = "z1"


# ----------------------------------------------------------------------------- contacts


@dataclass(frozen=True)
class ContactList:
    """Contacts of a packing.

    Attributes
    ----------
    i, j : (M,) ndarray of int64
        Disk indices (rows of the disks table); ``j = -1`` is a boundary contact of disk ``i``.
    angle : (M,) ndarray of float64
        Direction [rad] from the centre of ``i`` to the contact point, image coordinates
        (x = column, y = row, y down).
    """

    i: np.ndarray
    j: np.ndarray
    angle: np.ndarray

    @property
    def m(self) -> int:
        """Number of contacts."""
        return int(self.i.size)

    def of_disk(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Contacts of disk ``k``: their indices and their angles seen from ``k`` [rad]."""
        first = np.flatnonzero(self.i == k)
        second = np.flatnonzero(self.j == k)
        idx = np.concatenate([first, second])
        ang = np.concatenate([self.angle[first], self.angle[second] + math.pi])
        return idx, np.mod(ang + math.pi, 2 * math.pi) - math.pi


def contact_list(centers: ArrayLike, radii: ArrayLike, *,
                 tolerance: float = defaults.SOLVE_CONTACT_TOLERANCE,
                 pairs: ArrayLike | None = None, boundary: ArrayLike | None = None
                 ) -> ContactList:
    """Contacts from disk geometry (or given pairs), plus boundary contacts.

    Parameters
    ----------
    centers : (N, 2) array_like
        ``(row, col)`` [pixels].
    radii : (N,) array_like
        [pixels]
    tolerance : float
        Without ``pairs``: disks whose edges are closer than ``tolerance`` times the mean
        radius touch (as ``solve --contact-tolerance``).
    pairs : (M, 2) array_like of int, optional
        Disk pairs in contact (0-based); their angle is the direction from ``i`` to ``j``.
    boundary : (B, 2) array_like, optional
        Rows ``(i, angle)``: a contact of disk ``i`` with a wall at direction ``angle`` [rad].
    """
    from ...raster import contact_pairs

    centers = np.asarray(centers, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).ravel()
    if pairs is None:
        pairs = contact_pairs(centers, radii, tolerance=float(tolerance) * float(radii.mean()))
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    if pairs.size and (pairs.min() < 0 or pairs.max() >= radii.size):
        raise InputError(f"contact pairs must index disks 0..{radii.size - 1}")
    d = centers[pairs[:, 1]] - centers[pairs[:, 0]]
    angle = np.arctan2(d[:, 0], d[:, 1])  # (row, col) -> atan2(y, x)
    i, j = pairs[:, 0], pairs[:, 1]
    if boundary is not None:
        b = np.asarray(boundary, dtype=float).reshape(-1, 2)
        bi = b[:, 0].astype(np.int64)
        if bi.size and (bi.min() < 0 or bi.max() >= radii.size):
            raise InputError(f"boundary contacts must index disks 0..{radii.size - 1}")
        i = np.concatenate([i, bi])
        j = np.concatenate([j, np.full(bi.size, -1, dtype=np.int64)])
        angle = np.concatenate([angle, b[:, 1]])
    return ContactList(np.ascontiguousarray(i), np.ascontiguousarray(j),
                       np.ascontiguousarray(angle, dtype=float))


# ----------------------------------------------------------------------------- balance


def balanced_basis(angles: ArrayLike) -> tuple[np.ndarray, np.ndarray, str]:
    """A linear parametrisation of the balanced loads of one disk.

    Parameters
    ----------
    angles : (z,) array_like
        Contact directions [rad].

    Returns
    -------
    T : (2z, k) ndarray
        Loads ``p = (fn_1..fn_z, ft_1..ft_z) = T q`` are balanced (zero force and torque) for
        every ``q``; ``k = 2z - 3`` for ``z >= 3``, 1 for ``z = 2`` (chord load), 2 for
        ``z = 1`` (its ``fn`` and ``ft``, not balanced) and 0 for ``z = 0``.
    lower : (k,) ndarray
        Lower bounds of ``q`` (0 where ``q`` is a normal force or the chord load, ``-inf``
        for a free tangential force).
    flag : str
        ``""``, ``"z1"`` or ``"z0"``.
    """
    a = np.asarray(angles, dtype=float).ravel()
    z = a.size
    if z == 0:
        return np.zeros((0, 0)), np.zeros(0), _FLAG_Z0
    n = np.stack([np.cos(a), np.sin(a)], axis=1)
    t = np.stack([-n[:, 1], n[:, 0]], axis=1)
    if z == 1:
        return np.eye(2), np.array([0.0, -np.inf]), _FLAG_Z1
    if z == 2:
        chord = n[1] - n[0]  # force on disk at contact 1 along P2 - P1
        length = float(np.hypot(*chord))
        if length < 1e-9:
            raise InputError("two contacts of one disk at the same angle; merge them")
        u = chord / length
        T = np.zeros((4, 1))
        T[0, 0], T[2, 0] = -u @ n[0], u @ t[0]   # F1 = +u
        T[1, 0], T[3, 0] = u @ n[1], -u @ t[1]   # F2 = -u
        return T, np.zeros(1), ""
    # dependent tangential forces: the triple whose tangents span the largest triangle
    best, triple = -1.0, (0, 1, 2)
    for p in range(z):
        for q in range(p + 1, z):
            for r in range(q + 1, z):
                m = np.array([t[[p, q, r], 0], t[[p, q, r], 1], np.ones(3)])
                d = abs(float(np.linalg.det(m)))
                if d > best:
                    best, triple = d, (p, q, r)
    dep = list(triple)
    free_t = [k for k in range(z) if k not in dep]
    M = np.array([t[dep, 0], t[dep, 1], np.ones(3)])
    Minv = np.linalg.inv(M)
    k = 2 * z - 3
    T = np.zeros((2 * z, k))
    # q = (fn_1..fn_z, ft_free...)
    for c in range(z):
        T[c, c] = 1.0
        rhs = np.array([n[c, 0], n[c, 1], 0.0])  # sum_dep ft t = sum fn n - ...
        T[z + np.array(dep), c] = Minv @ rhs
    for c, kf in enumerate(free_t):
        col = z + c
        T[z + kf, col] = 1.0
        rhs = -np.array([t[kf, 0], t[kf, 1], 1.0])
        T[z + np.array(dep), col] = Minv @ rhs
    lower = np.concatenate([np.zeros(z), np.full(z - 3, -np.inf)])
    return T, lower, ""


def _imbalance(angles, fn, ft) -> tuple[float, float]:
    """(|sum F|, |sum ft|) of one disk's contact forces [N]."""
    a = np.asarray(angles, dtype=float)
    fx = -fn * np.cos(a) - ft * np.sin(a)
    fy = -fn * np.sin(a) + ft * np.cos(a)
    return float(np.hypot(fx.sum(), fy.sum())), float(abs(np.sum(ft)))


# ----------------------------------------------------------------------------- one disk's pixels


@dataclass
class _DiskPixels:
    """The fitted pixels of one disk and its stress basis."""

    rows: np.ndarray          # (P,) pixel rows in the image
    cols: np.ndarray          # (P,)
    obs: np.ndarray           # (P,) observed intensity
    D: np.ndarray             # (P, 2z) sxx - syy per unit load (fn..., ft...) [1/m]
    S: np.ndarray             # (P, 2z) sxy per unit load [1/m]
    grid: tuple | None        # blur: (shape, flat index of the fitted pixels, sigma, Dfull, Sfull)
    stride: int
    decay: float = 0.0        # white-light fading of the fringe contrast (photo.render.fringe)


def _stride(radius, mask, max_pixels):
    """Sampling step [pixels] that leaves about ``max_pixels`` of a disk's interior."""
    interior = math.pi * (mask * float(radius)) ** 2
    return max(1, int(math.ceil(math.sqrt(interior / max_pixels))))


def _resolvable_load(radius, stride):
    """The largest load [units of ``fsigma * radius * m_per_px``] whose Flamant fringes at
    half a radius from the contact are at least two sampling steps apart (period
    ``pi d**2 / (2 F)``, ``d = radius / 2``, step ``stride`` pixels): ``pi R / (16 stride)``,
    ``R`` in pixels. Larger loads alias on the fitted pixels (docs/solve.md)."""
    return math.pi * float(radius) / (16.0 * max(int(stride), 1))


def _exclusion(loads_px, stride, blur, radius):
    """Radius [pixels] around each contact point inside which fringes of a load of
    ``loads_px`` (force / (fsigma * m_per_px), i.e. pixels) are closer than two sampling
    steps: the Flamant fringe period at distance ``d`` is ``pi d**2 / (2 F)``; at most
    half the disk radius."""
    h = max(float(stride), 1.5, 1.5 * float(blur))
    d = np.sqrt(4.0 * h * np.abs(np.asarray(loads_px, dtype=float)) / math.pi)
    return np.minimum(d, _MAX_EXCLUSION * float(radius))


@dataclass
class _DiskCrop:
    """A disk's sampled pixels and stress basis before the exclusions near its contacts
    (which only select rows): computed once per disk and sampling step, reused by every
    exclusion, start and refit."""

    rows: np.ndarray          # (G,) grid pixel rows (all of the crop's grid)
    cols: np.ndarray          # (G,)
    dx: np.ndarray            # (G,) column offset from the centre [pixels]
    dy: np.ndarray            # (G,) row offset
    fitted: np.ndarray        # (G,) bool: within the mask and the image
    D: np.ndarray             # (G,) or (F,) rows: sxx - syy per unit load (see ``rows_of``)
    S: np.ndarray
    shape: tuple
    stride: int
    blur: float

    def rows_of(self, sel):
        """Basis rows of grid pixels ``sel`` (the basis of an unblurred crop is stored for
        the fitted pixels only)."""
        if self.blur > 0:
            return self.D[sel], self.S[sel]
        where = np.cumsum(self.fitted) - 1
        return self.D[where[sel]], self.S[where[sel]]


#: Most recently used crops kept (:func:`_disk_crop`), up to this many bytes of their arrays:
#: a disk's refits, the comparison of their residuals, the scans that follow and the
#: packing-scan rounds and propagation, which visit the disks again and again, use the same
#: crops again (a budget smaller than a packing's crops would keep none of them from one
#: visit to the next, the visits being in the same order).
_CROP_CACHE_BYTES = 192 * 2 ** 20
_CROP_CACHE: "OrderedDict[tuple, _DiskCrop]" = OrderedDict()
_CROP_CACHE_USED = [0]


def _crop_bytes(crop) -> int:
    """Bytes of a crop's arrays (its share of :data:`_CROP_CACHE_BYTES`)."""
    return sum(a.nbytes for a in (crop.rows, crop.cols, crop.dx, crop.dy, crop.fitted,
                                  crop.D, crop.S))


def _disk_crop(center, radius, angles, shape, *, m_per_px, mask, blur, stride,
               contact_width=0.0):
    """The :class:`_DiskCrop` of a disk: its grid every ``stride`` pixels and the stress
    basis on the fitted pixels (on the whole disk with ``blur``, which mixes them). A crop
    depends on the geometry alone (not on the photo's values) and is not modified by its
    users: the most recently used, up to ``_CROP_CACHE_BYTES``, are kept and returned again
    for the same arguments."""
    key = (float(center[0]), float(center[1]), float(radius),
           np.asarray(angles, dtype=float).tobytes(), tuple(shape), float(m_per_px),
           float(mask), float(blur), int(stride), float(contact_width))
    crop = _CROP_CACHE.get(key)
    if crop is not None:
        _CROP_CACHE.move_to_end(key)
        return crop
    crop = _build_crop(center, radius, angles, shape, m_per_px=m_per_px, mask=mask,
                       blur=blur, stride=stride, contact_width=contact_width)
    for a in (crop.rows, crop.cols, crop.dx, crop.dy, crop.fitted, crop.D, crop.S):
        a.flags.writeable = False  # shared by every user of the cache
    _CROP_CACHE[key] = crop
    _CROP_CACHE_USED[0] += _crop_bytes(crop)
    while _CROP_CACHE_USED[0] > _CROP_CACHE_BYTES and len(_CROP_CACHE) > 1:
        _CROP_CACHE_USED[0] -= _crop_bytes(_CROP_CACHE.popitem(last=False)[1])
    return crop


def _build_crop(center, radius, angles, shape, *, m_per_px, mask, blur, stride,
                contact_width=0.0):
    """:func:`_disk_crop` without the cache."""
    from ..render.stress import stress_basis

    height, width = shape
    cr, cc = float(center[0]), float(center[1])
    r = float(radius)
    reach = r if blur > 0 else mask * r
    r0, r1 = int(math.ceil(cr - reach)), int(math.floor(cr + reach))
    c0, c1 = int(math.ceil(cc - reach)), int(math.floor(cc + reach))
    R, C = np.meshgrid(np.arange(r0, r1 + 1, stride), np.arange(c0, c1 + 1, stride),
                       indexing="ij")
    dy, dx = (R - cr).ravel(), (C - cc).ravel()
    dist2 = dx * dx + dy * dy
    R, C, grid = R.ravel(), C.ravel(), R.shape
    fitted = (dist2 <= (mask * r) ** 2) & (R >= 0) & (R < height) & (C >= 0) & (C < width)
    z = np.size(angles)
    pts = np.flatnonzero(dist2 <= r * r) if blur > 0 else np.flatnonzero(fitted)
    basis = stress_basis(dx[pts] * m_per_px, dy[pts] * m_per_px, r * m_per_px, angles,
                         contact_width=contact_width) \
        if z else np.zeros((0, 2, 3, pts.size))
    D, S = _basis_columns(basis, 0, 1), _basis_columns(basis, 2, None)
    if blur > 0:
        Dfull, Sfull = np.zeros((R.size, 2 * z)), np.zeros((R.size, 2 * z))
        Dfull[pts], Sfull[pts] = D, S
        D, S = Dfull, Sfull
    return _DiskCrop(R, C, dx, dy, fitted, D, S, grid, int(stride), float(blur))


def _select_pixels(crop, image, radius, angles, exclude=None, decay=0.0, background=None):
    """The :class:`_DiskPixels` of a crop without the pixels within ``exclude[k]`` [pixels]
    of contact point ``k``; ``background = (bx, by[, c])`` is subtracted from the observed
    intensity (:func:`background_level`)."""
    fitted = crop.fitted.copy()
    r = float(radius)
    if exclude is not None:
        for a, dmin in zip(np.atleast_1d(angles), np.atleast_1d(exclude)):
            ex, ey = crop.dx - r * math.cos(a), crop.dy - r * math.sin(a)
            fitted &= ex * ex + ey * ey >= dmin * dmin
    sel = np.flatnonzero(fitted)
    shown = np.isfinite(image[crop.rows[sel], crop.cols[sel]])
    if not shown.all():  # NaN: pixels the photo does not show (hidden_pixels)
        sel = sel[shown]
    D, S = crop.rows_of(sel)
    grid = (crop.shape, sel, crop.blur / crop.stride, crop.D, crop.S) if crop.blur > 0 \
        else None
    rows, cols = crop.rows[sel], crop.cols[sel]
    obs = image[rows, cols]
    if background is not None and np.any(background):
        obs = obs - background_level(crop.dx[sel], crop.dy[sel], radius, background)
    return _DiskPixels(rows, cols, obs, D, S, grid, crop.stride, float(decay))


#: Alternations of background regression and load refit (``fit_background``), and the change
#: of the gradient [intensity per radius] below which they stop.
_BACKGROUND_PASSES = 4
_BACKGROUND_TOL = 2e-3


def background_level(dx, dy, radius, background) -> np.ndarray:
    """A disk's background ``bx dx / R + by dy / R + c ((dx² + dy²) / R² − 1/2)``
    [intensity] at offsets ``dx`` (columns) and ``dy`` (rows) [pixels] from its centre:
    non-uniform stray light or illumination over the disk (the gradient ``bx, by``) and a
    radial term ``c`` (the rim dimmer or brighter than the middle), zero mean over the disk
    (its mean is the disk's ``offset``). ``background`` is ``(bx, by)`` or ``(bx, by, c)``."""
    dx = np.asarray(dx, dtype=float) / float(radius)
    dy = np.asarray(dy, dtype=float) / float(radius)
    level = background[0] * dx + background[1] * dy
    if len(background) > 2 and background[2]:
        level = level + background[2] * (dx * dx + dy * dy - 0.5)
    return level


def _disk_pixels(image, center, radius, angles, *, m_per_px, mask, blur, max_pixels,
                 stride=None, full=False, exclude=None, contact_width=0.0, fringe_decay=0.0,
                 background=None):
    """The fitted pixels of one disk (every ``stride``-th row and column; by default the
    step that leaves about ``max_pixels``), without ``exclude`` [pixels] around each
    contact point."""
    if stride is None:
        stride = 1 if full else _stride(radius, mask, max_pixels)
    crop = _disk_crop(center, radius, angles, image.shape, m_per_px=m_per_px, mask=mask,
                      blur=blur, stride=stride, contact_width=contact_width)
    return _select_pixels(crop, image, radius, angles, exclude, fringe_decay, background)


def _basis_columns(basis, a, b):
    """(P, 2z) columns ordered (normal of each contact..., tangential of each...):
    component ``a`` minus component ``b`` (or component ``a`` alone)."""
    comp = basis[:, :, a, :] - (basis[:, :, b, :] if b is not None else 0.0)  # (z, 2, P)
    return np.ascontiguousarray(np.concatenate([comp[:, 0, :], comp[:, 1, :]], axis=0).T)


def _blur_columns(values, grid):
    """Gaussian blur of the columns of a (G, c) array on the disk's crop grid, at the fitted
    pixels."""
    from scipy import ndimage

    shape, sel, sigma = grid[0], grid[1], grid[2]
    cube = values.reshape(shape + (values.shape[1],))
    out = ndimage.gaussian_filter(cube, sigma=(sigma, sigma, 0), mode="nearest")
    return out.reshape(-1, values.shape[1])[sel]


def _model(px, p, fsigma, field, gain, offset, jac=False):
    """Intensity at the fitted pixels for loads ``p`` (2z,) and, with ``jac``, its derivatives
    with respect to ``p`` (P, 2z), ``gain`` and ``offset``."""
    if px.grid is None:
        D, S = px.D, px.S
    else:
        D, S = px.grid[3], px.grid[4]
    if p.size:
        d = D @ p
        s = S @ p
    else:
        d = np.zeros(D.shape[0])
        s = d
    delta = np.hypot(d, 2.0 * s)
    phase = (math.pi / fsigma) * delta
    sin2 = fringe_base(phase, px.decay)
    base = sin2 if field == "dark" else 1.0 - sin2
    if not jac:
        if px.grid is not None:
            base = _blur_columns(base[:, None], px.grid)[:, 0]
        return offset + gain * base, None, None
    with np.errstate(invalid="ignore", divide="ignore"):
        factor = fringe_slope(phase, math.pi / fsigma, px.decay) / delta
    factor[~np.isfinite(factor)] = 0.0
    if field == "light":
        factor = -factor
    dfull = gain * factor[:, None] * (d[:, None] * D + 4.0 * s[:, None] * S)
    if px.grid is not None:
        stacked = _blur_columns(np.column_stack([base, dfull]), px.grid)
        base, dfull = stacked[:, 0], stacked[:, 1:]
    return offset + gain * base, dfull, base


def _sq_residuals(px, p, fsigma, field, gain, offset):
    """Sum of squared residuals (model - photo) of loads ``p`` (2z,) [N] over the pixels."""
    if px.grid is None:
        from ._fit_kernels import pixel_cost

        return float(pixel_cost(px.D, px.S, px.obs, np.ascontiguousarray(p, dtype=float),
                                float(gain), float(offset), math.pi / fsigma,
                                field == "dark", px.decay))
    from ._fit_kernels import blurred_normal_equations
    from .contact_start import _gaussian_taps

    shape, sel, sigma, Dfull, Sfull = px.grid
    return float(blurred_normal_equations(
        Dfull, Sfull, int(shape[0]), int(shape[1]), np.ascontiguousarray(sel, dtype=np.int64),
        px.obs, np.ascontiguousarray(p, dtype=float), float(gain), float(offset),
        math.pi / fsigma, field == "dark", False, _gaussian_taps(float(sigma)), px.decay,
        False, np.empty((0, 0)), np.empty(0)))


# ----------------------------------------------------------------------------- per-disk fit


@dataclass
class DiskFit:
    """The fit of one disk.

    Attributes
    ----------
    angles : (z,) ndarray
        Contact directions [rad].
    fn, ft : (z,) ndarray
        Normal (>= 0 compressive) and tangential force of each contact [N]; the force on the
        disk is ``-fn n + ft t``.
    fn_err, ft_err : (z,) ndarray
        Standard errors from the Jacobian at the solution [N] (NaN if undetermined).
    gain, offset : float
        Intensity model ``offset + gain * sin^2`` (fitted or as given).
    r2 : float
        ``1 - SS_res / SS_tot`` over the fitted pixels.
    rms : float
        Root-mean-square residual [intensity].
    pixels : int
        Number of fitted pixels.
    converged : bool
        The bounded least-squares fit met its tolerances (:func:`_box_lm`).
    flag : str
        ``""``, ``"z0"`` (no contacts), ``"z1"`` (one contact: cannot be balanced),
        ``"failed"`` (no fit possible).
    nfev : int
        Model evaluations over all starts.
    background : (3,) tuple
        Fitted background ``(bx, by, c)``: the gradient [intensity per radius, along columns
        and rows] and the radial term [intensity] (:func:`background_level`; zeros unless
        ``fit_background``).
    """

    angles: np.ndarray
    fn: np.ndarray
    ft: np.ndarray
    fn_err: np.ndarray
    ft_err: np.ndarray
    gain: float = 1.0
    offset: float = 0.0
    r2: float = math.nan
    rms: float = math.nan
    pixels: int = 0
    converged: bool = False
    flag: str = ""
    nfev: int = 0
    background: tuple = (0.0, 0.0)

    @property
    def force_sum(self) -> float:
        """Sum of the normal forces [N] (the per-disk force of a simulated snapshot)."""
        return float(np.sum(self.fn))


def _check_params(fsigma, m_per_px, field, blur, mask):
    if not (math.isfinite(fsigma) and fsigma > 0):
        raise InputError(f"fsigma must be a positive number of N/m, got {fsigma}")
    if not (math.isfinite(m_per_px) and m_per_px > 0):
        raise InputError(f"m_per_px must be a positive number of metres per pixel, got "
                         f"{m_per_px}")
    if field not in defaults.POLARISCOPE_FIELDS:
        raise InputError(f"field must be 'dark' or 'light', got {field!r}")
    if not (math.isfinite(blur) and blur >= 0):
        raise InputError(f"blur must be >= 0 pixels, got {blur}")
    if not (0 < mask <= 1):
        raise InputError(f"mask must be a fraction of the radius in (0, 1], got {mask}")


def _grad2(values, px):
    """Mean squared gradient of values at the fitted pixels, on the disk's crop grid (pairs
    of fitted neighbours along rows and columns)."""
    if values.size < 2:
        return 0.0
    rows = (px.rows - px.rows.min()) // px.stride
    cols = (px.cols - px.cols.min()) // px.stride
    grid = np.full((rows.max() + 2, cols.max() + 2), np.nan)
    grid[rows, cols] = values
    gr = np.diff(grid, axis=0)
    gc = np.diff(grid, axis=1)
    g = np.concatenate([gr[np.isfinite(gr)], gc[np.isfinite(gc)]])
    return float(np.mean(g * g)) if g.size else 0.0


def _grad2_pairs(px):
    """Index pairs ``(a, b)`` of the fitted pixels that are neighbours on the disk's crop grid,
    along columns then rows (the pairs of :func:`_grad2`, in its order)."""
    rows = (px.rows - px.rows.min()) // px.stride
    cols = (px.cols - px.cols.min()) // px.stride
    idx = np.full((rows.max() + 2, cols.max() + 2), -1, dtype=np.int64)
    idx[rows, cols] = np.arange(rows.size)
    a = np.concatenate([idx[:-1, :].ravel(), idx[:, :-1].ravel()])
    b = np.concatenate([idx[1:, :].ravel(), idx[:, 1:].ravel()])
    ok = (a >= 0) & (b >= 0)
    return a[ok], b[ok]


def _grad2_rows(values, px):
    """:func:`_grad2` of each row of ``values`` (C, P) [intensity^2 per grid step^2]."""
    if values.shape[1] < 2:
        return np.zeros(values.shape[0])
    a, b = _grad2_pairs(px)
    if a.size == 0:
        return np.zeros(values.shape[0])
    g = values[:, b] - values[:, a]
    return np.mean(g * g, axis=1)


def _g2_models(px, loads, fsigma, field, gain):
    """The model ``gain * base`` (offset 0) at the fitted pixels for each column of
    ``loads`` (2z, C) [N]: as :func:`_model` (to rounding), blurred on the crop's grid by
    the compiled kernel (:func:`._fit_kernels.blurred_bases`). Returns (C, P)."""
    from ._fit_kernels import blurred_bases
    from .contact_start import _gaussian_taps

    loads = np.ascontiguousarray(loads, dtype=float)
    if px.grid is None:
        P = px.obs.size
        base = blurred_bases(np.ascontiguousarray(px.D), np.ascontiguousarray(px.S), 1, P,
                             np.arange(P, dtype=np.int64), loads, math.pi / fsigma,
                             field == "dark", np.ones(1), px.decay)
    else:
        shape, sel, sigma, Dfull, Sfull = px.grid
        base = blurred_bases(np.ascontiguousarray(Dfull), np.ascontiguousarray(Sfull),
                             int(shape[0]), int(shape[1]),
                             np.ascontiguousarray(sel, dtype=np.int64), loads,
                             math.pi / fsigma, field == "dark",
                             _gaussian_taps(float(sigma)), px.decay)
    return gain * base


def _contact_weights(px, center, angles, radius):
    """Relative normal forces from the squared gradient near each contact (the contact
    ``G^2`` of PeGS), for a second start direction."""
    rows = px.rows.astype(float)
    cols = px.cols.astype(float)
    cr, cc = float(center[0]), float(center[1])
    w = np.ones(len(angles))
    if px.obs.size < 4:
        return w
    grid_r = (px.rows - px.rows.min()) // px.stride
    grid_c = (px.cols - px.cols.min()) // px.stride
    grid = np.full((grid_r.max() + 1, grid_c.max() + 1), np.nan)
    grid[grid_r, grid_c] = px.obs
    gy, gx = np.gradient(np.nan_to_num(grid, nan=np.nanmean(grid)))
    g = (gx * gx + gy * gy)[grid_r, grid_c]
    for k, a in enumerate(angles):
        near = np.hypot(rows - (cr + radius * math.sin(a)), cols - (cc + radius * math.cos(a)))
        sel = near < 0.45 * radius
        if sel.any():
            w[k] = math.sqrt(float(np.mean(g[sel])))
    mean = float(np.mean(w))
    return w / mean if mean > 0 else np.ones(len(angles))


def fit_disk(image: ArrayLike, center: Sequence[float], radius: float, angles: ArrayLike, *,
             fsigma: float, m_per_px: float, field: str = defaults.POLARISCOPE_FIELD,
             blur: float = defaults.OPTICS_BLUR,
             mask: float = DEFAULT_MASK, mu: float | None = None,
             starts: int = DEFAULT_STARTS, candidates: int = DEFAULT_CANDIDATES,
             scale: float | None = None, fit_gain: bool = False, gain: float = 1.0,
             offset: float = 0.0, max_pixels: int = DEFAULT_MAX_DISK_PIXELS,
             max_nfev: int = 100, seed: int = 0, start: ArrayLike | None = None,
             contact_width: float = 0.0, fringe_decay: float = 0.0,
             fit_background: bool = False, background: Sequence[float] | None = None,
             contact_scan: bool = True, start_scan: bool = True) -> DiskFit:
    """Fit the contact forces of one disk to its fringes, balanced by construction.

    Parameters
    ----------
    image : (H, W) array_like of float
        The photoelastic channel, intensity in ``[0, 1]``.
    center : (row, col)
        Disk centre [pixels].
    radius : float
        [pixels]
    angles : (z,) array_like
        Contact directions seen from the centre [rad], image coordinates (``atan2(dy, dx)``
        with y down).
    fsigma : float
        Stress-optic coefficient [N/m].
    m_per_px : float
        Image scale [m / pixel].
    field : {"dark", "light"}
        Polariscope field (``sin^2`` or ``cos^2``).
    blur : float
        Gaussian blur of the photo's optics [pixels], applied to the model; 0 for none.
    mask : float
        Fit the pixels within ``mask * radius`` of the centre.
    mu : float, optional
        Coulomb cap ``|ft| <= mu fn`` (stiff penalty); None for no cap.
    starts : int
        Number of the best-scoring candidate loads refined by least squares; the fit with
        the lowest residual is kept. 0 with ``start``: refine ``start`` only.
    candidates : int
        Balanced trial loads scored on a coarse pixel grid before fitting
        (``docs/solve.md``): total loads from a quarter to four times the ``G^2``-matched
        load (or ``scale``), with equal, contact-``G^2``-weighted and random normal forces.
    scale : float, optional
        Typical load per contact [N] around which candidates are drawn; default from
        matching the mean squared gradient ``G^2`` of model and photo.
    fit_gain : bool
        Fit ``gain`` (in ``[0, MAX_GAIN]``) and ``offset`` of the intensity model too (real
        photos), else hold them.
    gain, offset : float
        Intensity model ``offset + gain * sin^2`` (start values when ``fit_gain``).
    max_pixels : int
        Sample disks with more interior pixels on a coarser grid (every ``s``-th row and
        column) to about this many.
    max_nfev : int
        Model evaluations per refined start.
    seed : int
        Seed of the random candidate loads (results are reproducible).
    start : (2, z) array_like, optional
        Loads ``(fn, ft)`` [N] to start from as well (e.g. the neighbours' estimates of the
        shared contacts), projected on the balanced loads; it also sets the scale (no
        ``G^2`` matching).
    contact_width : float
        Half-width of every contact as a fraction of the radius (0: point loads; a
        Hertz-like elliptical pressure over the rim arc otherwise,
        :func:`forcetopo.photo.render.stress.stress_basis`).
    fringe_decay : float
        White-light fading of the fringe contrast with the order, ``>= 0`` (0: monochrome;
        :mod:`forcetopo.photo.render.fringe`).
    fit_background : bool
        Also fit a background over the disk (a linear gradient, non-uniform stray light or
        illumination, and a radial term, a dimmer or brighter rim,
        :func:`background_level`): after the fit, the three are regressed from the
        residual (with the gain and offset) and the loads refitted on the photo minus them,
        alternating up to 4 times while the residual drops.
    background : (2,) or (3,) sequence, optional
        A background ``(bx, by[, c])`` to subtract (and report) as given; with
        ``fit_background``, the background the alternation starts from (e.g. the one a
        previous fit of the disk found).
    contact_scan : bool
        Without ``start`` and from a start scale of half a fringe per ``fsigma R``: also
        start from each contact's force matched to the fringes near it
        (:func:`forcetopo.photo.solve.contact_start.contact_start`).

    start_scan : bool
        Improve each start by coordinate scans of its loads on the coarse grid before it is
        refined (False: refine ``start`` as given, e.g. a start already found by a scan).

    Returns
    -------
    DiskFit

    Notes
    -----
    Cost: the stress basis ``O(P z)`` once, candidates ``O(P_c z C)`` in one matrix product
    (``P_c <= 600`` coarse pixels, ``C`` candidates), then ``starts`` least-squares runs of
    ``O(P z)`` per evaluation.
    """
    _check_params(fsigma, m_per_px, field, blur, mask)
    if not (math.isfinite(fringe_decay) and fringe_decay >= 0):
        raise InputError(f"fringe_decay must be a finite number >= 0, got {fringe_decay}")
    angles = np.asarray(angles, dtype=float).ravel()
    z = angles.size
    img = np.asarray(image, dtype=float)
    if img.ndim != 2:
        raise InputError(f"image must have shape (H, W), got {img.shape}")
    crops = {}

    def pixels(loads_px, blur_, max_px, mask=mask):
        stride = _stride(radius, mask, max_px)
        if (stride, blur_, mask) not in crops:
            crops[stride, blur_, mask] = _disk_crop(center, radius, angles, img.shape,
                                                    m_per_px=m_per_px, mask=mask,
                                                    blur=blur_, stride=stride,
                                                    contact_width=contact_width)
        ex = None if loads_px is None else _exclusion(loads_px, stride, blur_, radius)
        return _select_pixels(crops[stride, blur_, mask], img, radius, angles, ex,
                              fringe_decay, background)

    px = pixels(None, blur, max_pixels)
    nanz = np.full(z, np.nan)
    if px.obs.size < max(8, 2 * z + 2):
        return DiskFit(angles, np.zeros(z), np.zeros(z), nanz, nanz.copy(), gain, offset,
                       pixels=int(px.obs.size), flag="failed")
    T, lower, flag = balanced_basis(angles)
    unit = fsigma * radius * m_per_px  # a load of about one fringe [N]
    to_px = 1.0 / (fsigma * m_per_px)  # N -> the load's length scale [pixels]
    s_max = _resolvable_load(radius, _stride(radius, mask, max_pixels))  # [unit]
    upper = np.where(np.isfinite(lower), 2.0 * s_max, np.inf)
    problem = lambda p: _DiskProblem(p, T, lower, unit, fsigma, field, mu, fit_gain, gain,
                                     offset, upper)  # noqa: E731
    if T.shape[1] == 0:
        prob = problem(px)
        theta, converged, nfev = prob.fit(np.array([gain, offset]) if fit_gain else
                                          np.zeros(0), max_nfev)
        return prob.result(theta, angles, flag, converged, nfev)
    picks = []
    if start is not None:
        p0 = np.asarray(start, dtype=float).reshape(2, z).ravel() / unit
        q0 = np.clip(np.linalg.lstsq(T, np.nan_to_num(p0), rcond=None)[0], lower, upper)
        picks.append(q0)
        s0 = max(float(np.mean(np.abs(p0[:z]))), 1e-6)
    elif scale is not None:
        s0 = scale / unit
    else:
        s0 = _g2_scale(pixels(np.full(z, 0.5 * radius), blur, max_pixels,
                              mask=min(mask, _G2_MASK)), T, fsigma, field, gain, unit)
    guess = np.full(z, 2.0 * s0 * unit * to_px)
    cprob = problem(pixels(guess, 0.0, _COARSE_PIXELS))
    prob = problem(pixels(guess, blur, max_pixels))
    s0 = min(s0, s_max / 2.0)
    if starts > 0 or not picks:
        trial = _candidates(T, lower, cprob.px, center, angles, radius, s0, candidates, seed,
                            s_max)
        order = cprob.score(trial, keep=max(1, int(starts)))
        picks += [trial[:, j] for j in order[:max(1, int(starts))]]
    if contact_scan and start is None and z >= 2 and s0 >= _CONTACT_SCAN_LOAD:
        picks.insert(0, _contact_pick(crops[_stride(radius, mask, max_pixels), blur, mask],
                                      img, radius, angles, T, lower, upper, unit, s0, s_max,
                                      fsigma, m_per_px, field, gain, offset))
    nfev = 0
    best = None
    # a start whose contacts' fringes the blur leaves grey over much of the disk: the coarse
    # (unblurred) model draws sharp fringes there and its scans and fit leave the start's
    # narrow minimum, so the start is refined on the blurred model alone
    sharp = start is None or not _blurred_out(np.max(np.abs(p0)), radius, blur)
    for q0 in picks:  # coarse fits from the best few
        if start_scan and sharp:
            q0 = cprob.scan(q0, s0, sweeps=1)
        theta0 = np.concatenate([q0, cprob.best_optics(q0)]) if fit_gain else q0
        fine = cprob if sharp else prob
        theta1, conv1, n1 = fine.fit(theta0, max_nfev)
        nfev += n1
        cost = fine.cost(theta1)
        if best is None or cost < best[0]:
            best = (cost, theta1, conv1)
    if sharp:
        theta, converged, n2 = prob.fit(best[1], max_nfev)  # the best one on all pixels
        nfev += n2
    else:
        theta, converged = best[1], best[2]
    # fitted loads larger than guessed: leave out the fringes they make too dense, refit
    p = prob.loads(theta)
    fitted = 1.25 * np.hypot(p[:z], p[z:]) * to_px
    if np.any(fitted > 1.2 * guess):
        prob = problem(pixels(np.maximum(fitted, guess), blur, max_pixels))
        if prob.px.obs.size >= max(8, 2 * z + 2):
            theta, converged, n3 = prob.fit(theta, max_nfev)
            nfev += n3
    result = prob.result(theta, angles, flag, converged, nfev)
    if background is not None:
        result = replace(result, background=tuple(float(b) for b in background))
    if not fit_background:
        return result
    # the gradient of the residual at the fitted loads, the loads refitted on the photo less
    # it, and again (alternating) until the gradient settles; each refit starts from the
    # loads before it, already fitted, so without the coarse scans of a new start
    # (from ``background`` when given: a refit of a disk whose background is already known
    # starts from it, and the alternation mostly stops after one pass)
    u = v = None
    best = result
    bg = np.zeros(3)  # (bx, by, c); a given (bx, by) has no radial term
    if background is not None:
        bg[:len(background)] = background
    for _ in range(_BACKGROUND_PASSES):
        px = pixels(None, blur, max_pixels) if u is None else px
        if u is None:
            u = (px.cols - center[1]) / float(radius)
            v = (px.rows - center[0]) / float(radius)
            raw = img[px.rows, px.cols]  # px.obs is less the given background
        base = _model(px, np.concatenate([best.fn, best.ft]), fsigma, field, 1.0, 0.0)[0]
        q = u * u + v * v - 0.5
        obs = raw - bg[0] * u - bg[1] * v - bg[2] * q
        coef = np.linalg.lstsq(np.column_stack([base, np.ones_like(base), u, v, q]), obs,
                               rcond=None)[0]
        bg = bg + coef[2:]
        refit = fit_disk(img, center, radius, angles, fsigma=fsigma, m_per_px=m_per_px,
                         field=field, blur=blur, mask=mask, mu=mu, starts=0,
                         candidates=candidates, fit_gain=fit_gain, gain=best.gain,
                         offset=best.offset, max_pixels=max_pixels, max_nfev=max_nfev,
                         seed=seed, start=np.stack([best.fn, best.ft]),
                         contact_width=contact_width, fringe_decay=fringe_decay,
                         background=tuple(bg), start_scan=False)
        if refit.rms >= best.rms:
            break
        best = refit
        if np.max(np.abs(coef[2:])) < _BACKGROUND_TOL:
            break
    return best



#: The Gaussian blur ``sigma`` halves the contrast of fringes of period
#: ``_HALF_CONTRAST_PERIOD * sigma`` (``exp(-2 pi^2 sigma^2 / period^2) = 1/2``).
_HALF_CONTRAST_PERIOD = math.pi * math.sqrt(2.0 / math.log(2.0))


def _blurred_out(load, radius, blur) -> bool:
    """Whether a contact load ``load`` [units of ``fsigma * radius * m_per_px``] has its
    Flamant fringes at half a radius from the contact (period ``pi R / (8 load)`` pixels)
    below half contrast under the blur ``blur`` [pixels]: the fitted pixels then begin
    where the unblurred model is wrong (the exclusion stops at half a radius)."""
    if blur <= 0 or load <= 0:
        return False
    return math.pi * float(radius) / (8.0 * float(load)) < _HALF_CONTRAST_PERIOD * blur


def _crop_samples(crop, img):
    """``(dx, dy, fitted, obs)`` of the pixels a crop's basis is stored on: every pixel of a
    blurred crop, the fitted ones of an unblurred crop; ``obs`` the photo's values there."""
    if crop.blur > 0:
        rows, cols, dx, dy, fitted = crop.rows, crop.cols, crop.dx, crop.dy, crop.fitted
    else:  # the basis of an unblurred crop is stored on its fitted pixels only
        sel = np.flatnonzero(crop.fitted)
        rows, cols, dx, dy = crop.rows[sel], crop.cols[sel], crop.dx[sel], crop.dy[sel]
        fitted = np.ones(sel.size, dtype=bool)
    obs = img[np.clip(rows, 0, img.shape[0] - 1), np.clip(cols, 0, img.shape[1] - 1)]
    shown = np.isfinite(obs)
    if not shown.all():  # NaN: pixels the photo does not show, not fitted
        fitted, obs = fitted & shown, np.where(shown, obs, 0.0)
    return dx, dy, fitted, obs


def _contact_pick(crop, img, radius, angles, T, lower, upper, unit, s0, s_max, fsigma,
                  m_per_px, field, gain, offset):
    """The balanced start ``q`` nearest to each contact's force matched to the fringes near
    it (:func:`forcetopo.photo.solve.contact_start.contact_start`) on a disk's crop."""
    from .contact_start import contact_start

    dx, dy, fitted, obs = _crop_samples(crop, img)
    loads = contact_start(dx, dy, obs, fitted, crop.D, crop.S, radius, angles,
                          fsigma=fsigma, m_per_px=m_per_px, field=field, gain=gain,
                          offset=offset, blur=crop.blur, stride=crop.stride,
                          scale=s0 * unit, upper=2.0 * s_max * unit, grid=crop.shape)
    p0 = loads.ravel() / unit
    return np.clip(np.linalg.lstsq(T, p0, rcond=None)[0], lower, upper)


def _box_lm(normal, sq_cost, theta0, lower, upper, max_nfev, *, ftol=1e-8, xtol=1e-8):
    """Projected Levenberg-Marquardt for a small dense least-squares problem with box bounds.

    Parameters
    ----------
    normal : callable
        ``normal(theta) -> (sum r^2, J^T J, J^T r)``.
    sq_cost : callable
        ``sq_cost(theta) -> sum r^2``.
    theta0 : (k,) ndarray
        Start (moved inside the bounds).
    lower, upper : (k,) ndarray
        Bounds (``-inf``/``inf`` for none).
    max_nfev : int
        Most evaluations (``normal`` and ``sq_cost`` calls together).
    ftol, xtol : float
        Converged when an accepted step lowers the cost by less than ``ftol`` of it, or
        moves no unknown by more than ``xtol`` of the largest.

    Returns
    -------
    theta, converged, nfev

    Notes
    -----
    Each iteration solves the damped normal equations ``(A + lam diag A) step = -g`` on the
    unknowns not held at a bound by their gradient, projects the trial on the box and keeps
    it if the cost fell (``lam / 3``), else raises ``lam`` (times 4). The same scheme as the
    joint fit's :func:`forcetopo.photo.solve.packing_fit._joint_lm`, dense: ``k <= 2 z - 1`` unknowns.
    It replaced :func:`scipy.optimize.least_squares` (``trf``) here after measuring it: the
    SVD of the ``(P, k)`` Jacobian and the Python overhead of each ``trf`` iteration were
    most of a disk's time, and the normal equations are accumulated by a compiled kernel
    without forming the Jacobian (``benchmarks/solve.py``, ``docs/benchmarks.md``).
    """
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    span = np.where(np.isfinite(upper - lower), upper - lower, 1.0)
    theta = np.clip(np.asarray(theta0, dtype=float), lower + 1e-9 * span * np.isfinite(lower),
                    upper - 1e-9 * span * np.isfinite(upper))
    cost, A, grad = normal(theta)
    nfev = 1
    lam = 1e-3
    converged = False
    while nfev < max_nfev:
        held = ((theta <= lower) & (grad > 0)) | ((theta >= upper) & (grad < 0))
        free = np.flatnonzero(~held)
        if free.size == 0 or not np.isfinite(cost):
            converged = bool(free.size == 0)
            break
        Af, gf = A[np.ix_(free, free)], grad[free]
        diag = np.diag(Af).copy()
        diag = np.maximum(diag, 1e-12 * max(float(diag.max()), 1e-300))
        accepted = False
        while nfev < max_nfev and lam < 1e12:
            try:
                step = -np.linalg.solve(Af + np.diag(lam * diag), gf)
            except np.linalg.LinAlgError:
                lam *= 4.0
                continue
            trial = theta.copy()
            trial[free] += step
            trial = np.clip(trial, lower, upper)
            new_cost = sq_cost(trial)
            nfev += 1
            if new_cost < cost:
                accepted = True
                break
            lam *= 4.0
        if not accepted:
            converged = lam >= 1e12  # no descent at any damping: a minimum to rounding
            break
        moved = float(np.max(np.abs(trial - theta)))
        change = (cost - new_cost) / max(cost, 1e-300)
        theta, lam = trial, max(lam / 3.0, 1e-9)
        if change < ftol or moved <= xtol * max(float(np.max(np.abs(theta))), 1e-12):
            converged = True
            break
        cost, A, grad = normal(theta)
        nfev += 1
    return theta, converged, nfev


#: The grid arguments of the compiled fit's unblurred model (not read).
_NO_SEL = np.zeros(0, dtype=np.int64)
_NO_TAPS = np.ones(1)


class _DiskProblem:
    """Residuals and Jacobian of one disk's pixels in the balanced parameters ``theta =
    (q..., [gain, offset])`` (loads ``T q * unit``)."""

    def __init__(self, px, T, lower, unit, fsigma, field, mu, fit_gain, gain, offset,
                 upper=None):
        self.px, self.T, self.lower, self.unit = px, T, lower, unit
        self.upper = np.full(lower.size, np.inf) if upper is None else upper
        self.fsigma, self.field, self.mu = fsigma, field, mu
        self.fit_gain, self.gain, self.offset = fit_gain, gain, offset
        self.k = T.shape[1]
        self.z = T.shape[0] // 2
        self.Tu = T * unit
        # the basis in the unknowns (P, k); the model is the compiled kernels', with the blur
        # on the disk's whole grid (G, k)
        self.DT = np.ascontiguousarray(px.D @ self.Tu)
        self.ST = np.ascontiguousarray(px.S @ self.Tu)
        self.blurred = None
        if px.grid is not None:
            from .contact_start import _gaussian_taps

            shape, sel, sigma, Dfull, Sfull = px.grid
            self.blurred = (np.ascontiguousarray(Dfull @ self.Tu),
                            np.ascontiguousarray(Sfull @ self.Tu), int(shape[0]),
                            int(shape[1]), np.ascontiguousarray(sel, dtype=np.int64),
                            _gaussian_taps(float(sigma)))

    def loads(self, theta):
        return self.T @ theta[: self.k] * self.unit

    def optics(self, theta):
        return (theta[self.k], theta[self.k + 1]) if self.fit_gain else (self.gain,
                                                                          self.offset)

    def _penalty(self, p, with_jac):
        z, mu = self.z, self.mu
        if mu is None or z < 2:
            return np.zeros(0), np.zeros((0, 2 * z))
        fn, ft = p[:z], p[z:]
        over = np.abs(ft) - mu * fn
        act = over > 0
        w = _CAP_WEIGHT * math.sqrt(self.px.obs.size) / self.unit
        res = np.where(act, over, 0.0) * w
        J = np.zeros((z, 2 * z))
        if with_jac:
            idx = np.flatnonzero(act)
            J[idx, idx] = -mu * w
            J[idx, z + idx] = np.sign(ft[idx]) * w
        return res, J

    def fun(self, theta):
        g, o = self.optics(theta)
        p = self.loads(theta)
        model = _model(self.px, p, self.fsigma, self.field, g, o)[0]
        return np.concatenate([model - self.px.obs, self._penalty(p, False)[0]])

    def residual_jac(self, theta):
        """Residuals (pixels, then Coulomb rows) and their Jacobian, from one evaluation of
        the model."""
        g, o = self.optics(theta)
        p = self.loads(theta)
        model, dp, base = _model(self.px, p, self.fsigma, self.field, g, o, jac=True)
        cols = [dp @ self.Tu]
        if self.fit_gain:
            cols += [base[:, None], np.ones((base.size, 1))]
        J = np.hstack(cols)
        pres, pj = self._penalty_terms(theta, True)
        return np.concatenate([model - self.px.obs, pres]), np.vstack([J, pj])

    def jac(self, theta):
        return self.residual_jac(theta)[1]

    def _penalty_terms(self, theta, with_jac):
        """Coulomb-cap rows: (residuals, their Jacobian over theta)."""
        if self.mu is None or self.z < 2:
            return np.zeros(0), np.zeros((0, theta.size))
        pres, pj = self._penalty(self.loads(theta), with_jac)
        J = np.zeros((pres.size, theta.size))
        J[:, : self.k] = pj @ self.Tu
        return pres, J

    def _blurred(self, theta, with_jac, A=None, grad=None):
        """The compiled blurred model's cost (and normal equations into ``A``, ``grad``)."""
        from ._fit_kernels import blurred_normal_equations

        g, o = self.optics(theta)
        DT, ST, rows_n, cols_n, sel, taps = self.blurred
        if A is None:
            A, grad = np.empty((0, 0)), np.empty(0)
        return blurred_normal_equations(
            DT, ST, rows_n, cols_n, sel, self.px.obs, np.ascontiguousarray(theta[: self.k]),
            float(g), float(o), math.pi / self.fsigma, self.field == "dark", self.fit_gain,
            taps, self.px.decay, with_jac, A, grad)

    def sq_cost(self, theta):
        """Sum of squared residuals (pixels and Coulomb rows)."""
        from ._fit_kernels import pixel_cost

        g, o = self.optics(theta)
        if self.blurred is not None:
            cost = self._blurred(theta, False)
        else:
            cost = pixel_cost(self.DT, self.ST, self.px.obs, np.ascontiguousarray(
                theta[: self.k]), float(g), float(o), math.pi / self.fsigma,
                self.field == "dark", self.px.decay)
        if self.mu is None or self.z < 2:
            return float(cost)
        pres = self._penalty(self.loads(theta), False)[0]
        return float(cost + pres @ pres)

    def pixel_normal(self, theta):
        """``(sum r^2, J^T J, J^T r)`` of the pixel residuals alone (no Coulomb rows), by the
        compiled kernels."""
        from ._fit_kernels import pixel_normal_equations

        g, o = self.optics(theta)
        A = np.empty((theta.size, theta.size))
        grad = np.empty(theta.size)
        if self.blurred is not None:
            cost = self._blurred(theta, True, A, grad)
        else:
            cost = pixel_normal_equations(self.DT, self.ST, self.px.obs,
                                          np.ascontiguousarray(theta[: self.k]), float(g),
                                          float(o), math.pi / self.fsigma,
                                          self.field == "dark", self.fit_gain, A, grad,
                                          self.px.decay)
        return cost, A, grad

    def normal(self, theta):
        """``(sum r^2, J^T J, J^T r)`` at ``theta``."""
        cost, A, grad = self.pixel_normal(theta)
        pres, pj = self._penalty_terms(theta, True)
        if pres.size:
            cost += float(pres @ pres)
            A += pj.T @ pj
            grad += pj.T @ pres
        return float(cost), A, grad

    def cost(self, theta):
        return 0.5 * self.sq_cost(theta)

    def bounds(self):
        lo = np.concatenate([self.lower, [0.0, -np.inf] if self.fit_gain else []])
        hi = np.concatenate([self.upper, [MAX_GAIN, np.inf] if self.fit_gain else []])
        return lo, hi

    def fit(self, theta0, max_nfev):
        """Bounded least squares from ``theta0`` (:func:`_box_lm`): ``(theta, converged,
        evaluations)``."""
        if theta0.size == 0:
            return theta0, True, 0
        lo, hi = self.bounds()
        if self.mu is None or self.z < 2:  # no Coulomb rows: the loop compiled
            return self.fit_compiled(theta0, lo, hi, max_nfev)
        return _box_lm(self.normal, self.sq_cost, theta0, lo, hi, max_nfev)

    def fit_compiled(self, theta0, lo, hi, max_nfev, *, ftol=1e-8, xtol=1e-8):
        """:func:`_box_lm` of :meth:`normal` and :meth:`sq_cost` without Coulomb rows, its
        loop in one compiled call (:func:`forcetopo.photo.solve._fit_kernels.box_lm`: the
        same steps to the last bit; a damped system with a value that is not finite, where
        LAPACK's and Numba's checks differ, reruns the loop in Python)."""
        from ._fit_kernels import box_lm

        lo = np.asarray(lo, dtype=float)
        hi = np.asarray(hi, dtype=float)
        span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
        theta = np.clip(np.asarray(theta0, dtype=float), lo + 1e-9 * span * np.isfinite(lo),
                        hi - 1e-9 * span * np.isfinite(hi))
        if self.blurred is not None:
            DT, ST, rows_n, cols_n, sel, taps = self.blurred
        else:
            DT, ST, rows_n, cols_n = self.DT, self.ST, 0, 0
            sel, taps = _NO_SEL, _NO_TAPS
        theta, converged, nfev, status = box_lm(
            self.blurred is not None, DT, ST, rows_n, cols_n, sel,
            np.ascontiguousarray(self.px.obs, dtype=float), taps, theta, self.k,
            float(self.gain), float(self.offset), math.pi / self.fsigma,
            self.field == "dark", bool(self.fit_gain), float(self.px.decay), lo, hi,
            int(max_nfev), float(ftol), float(xtol))
        if status:
            return _box_lm(self.normal, self.sq_cost, theta0, lo, hi, max_nfev, ftol=ftol,
                           xtol=xtol)
        return theta, bool(converged), int(nfev)

    def scan(self, q, s0, sweeps=2, points=25):
        """Coordinate scans from ``q``: each parameter in turn over a grid (normal forces
        from 0.3 to 3 times their value, free tangential forces within half the mean normal
        force), keeping the best; a cheap way across fringe orders."""
        q = np.array(q, dtype=float)
        z = self.z
        nfn = z if z >= 3 else 1
        for _ in range(sweeps):
            for j in range(self.k):
                trial = np.repeat(q[:, None], points, axis=1)
                if j < nfn:
                    base = max(q[j], 0.05 * s0)
                    trial[j] = base * np.geomspace(0.3, 3.0, points)
                else:
                    span = 0.5 * max(float(np.mean(q[:nfn])), 0.05 * s0)
                    trial[j] = q[j] + np.linspace(-span, span, points)
                trial = np.column_stack([q, trial])
                q = trial[:, self.score(trial, keep=1)[0]]
        return q

    def best_optics(self, q):
        """The least-squares ``(gain, offset)`` of loads ``q`` (the values :meth:`score`
        assumes), ``gain`` clipped to ``[0, MAX_GAIN]``: a fit's start. Started at a gain
        far from the photo's contrast, the first steps can drop ``gain`` to 0, where the
        model no longer depends on the loads and the fit stops."""
        d, s = self.DT @ q, self.ST @ q
        sin2 = fringe_base((math.pi / self.fsigma) * np.hypot(d, 2.0 * s), self.px.decay)
        base = sin2 if self.field == "dark" else 1.0 - sin2
        bm, om = base - base.mean(), self.px.obs - self.px.obs.mean()
        g = float(np.clip((bm @ om) / max(float(bm @ bm), 1e-12), 0.0, MAX_GAIN))
        return np.array([g, float(self.px.obs.mean() - g * base.mean())])

    def score(self, trial, keep=0):
        """Order of the candidate loads (columns of ``trial``, in ``q``) by residual on the
        unblurred model (with ``fit_gain``: at each candidate's best gain in ``[0,
        MAX_GAIN]`` and offset; a negative gain would be a bright-for-dark fit). ``keep >
        0``: only the first ``keep`` of the order are needed (and exact); the candidates
        certain to fall behind them stop early (:func:`candidate_costs`)."""
        from ._fit_kernels import candidate_costs

        costs = candidate_costs(self.DT, self.ST, self.px.obs, np.ascontiguousarray(trial),
                                float(self.gain), float(self.offset), math.pi / self.fsigma,
                                self.field == "dark", self.fit_gain, MAX_GAIN,
                                self.px.decay, int(keep))
        return np.argsort(costs, kind="stable")

    def result(self, theta, angles, flag, converged, nfev):
        z, k = self.z, self.k
        px = self.px
        p = self.loads(theta) if k else np.zeros(2 * z)
        g, o = self.optics(theta)
        # the pixels' sum of squares and J^T J (of the loads' columns) from the kernels
        ssr, JtJ, _ = self.pixel_normal(theta)
        ssr = float(ssr)
        nanz = np.full(z, np.nan)
        fn_err, ft_err = nanz, nanz.copy()
        if k:
            dof = max(px.obs.size - theta.size, 1)
            s2 = ssr / dof
            cov = np.linalg.pinv(JtJ[:k, :k]) * s2
            Tu = self.T * self.unit
            err = np.sqrt(np.clip(np.diag(Tu @ cov @ Tu.T), 0, None))
            fn_err, ft_err = err[:z], err[z:]
        ss_tot = float(np.sum((px.obs - px.obs.mean()) ** 2)) or 1.0
        return DiskFit(np.asarray(angles, dtype=float), p[:z].copy(), p[z:].copy(), fn_err,
                       ft_err, float(g), float(o),
                       r2=1.0 - ssr / ss_tot,
                       rms=float(np.sqrt(ssr / max(px.obs.size, 1))), pixels=int(px.obs.size),
                       converged=bool(converged), flag=flag, nfev=int(nfev))


def _candidates(T, lower, px, center, angles, radius, s0, count, seed, s_max=np.inf):
    """Balanced candidate loads ``q`` (columns): scales from ``s0 / 4`` to ``4 s0`` along
    equal, contact-``G^2``-weighted and random normal-force directions (tangential free
    parts zero or random up to 0.3 of the mean normal force)."""
    rng = np.random.default_rng(seed)
    z, k = T.shape[0] // 2, T.shape[1]
    top = min(4.0 * s0, s_max)
    if z == 2:
        return np.geomspace(s0 / 4, top, max(count, 2))[None, :]
    if z == 1:
        f = np.geomspace(s0 / 4, top, max(count // 3, 2))
        return np.hstack([np.vstack([f, a * f]) for a in (0.0, -0.3, 0.3)])
    dirs = [np.ones(z), _contact_weights(px, center, angles, radius)]
    n_rand = max(count // 8 - 2, 0)
    for _ in range(n_rand):
        dirs.append(rng.gamma(2.0, 0.5, z))
    dirs = np.array(dirs)                              # (d, z), mean about 1
    scales = np.geomspace(0.25, top / s0, 8)
    fn = (dirs[:, None, :] * scales[None, :, None]).reshape(-1, z) * s0
    ft = np.zeros((fn.shape[0], k - z))
    if k > z:
        half = fn.shape[0] // 2
        ft[half:] = rng.normal(0, 0.3, (fn.shape[0] - half, k - z)) * fn[half:].mean(
            axis=1, keepdims=True)
    return np.ascontiguousarray(np.hstack([fn, ft]).T)


def _g2_scale(px, T, fsigma, field, gain, unit):
    """The load per contact (in units of ``unit``) at which the model's mean squared gradient
    matches the photo's, with equal normal forces, searched on a log grid (the model's
    ``G^2`` grows with the load until the fringes outgrow the pixels). The grid's models
    in one compiled pass (:func:`_g2_models`)."""
    z = T.shape[0] // 2
    direction = np.linalg.lstsq(T[:z], np.ones(z), rcond=None)[0]
    target = _grad2(px.obs, px)
    grid = np.geomspace(0.05, 20.0, 19)
    loads = np.column_stack([T @ (direction * s) * unit for s in grid])
    g2 = _grad2_rows(_g2_models(px, loads, fsigma, field, gain), px)
    above = np.flatnonzero(g2 >= target)
    if above.size == 0:
        return float(grid[np.argmax(g2)])
    first = int(above[0])
    if first == 0:
        return float(grid[0])
    a, b = math.log(g2[first - 1] + 1e-300), math.log(g2[first] + 1e-300)
    w = (math.log(target + 1e-300) - a) / (b - a) if b > a else 0.5
    return float(math.exp((1 - w) * math.log(grid[first - 1]) + w * math.log(grid[first])))
