"""Each loaded disk's centre refined on its own fringes.

A disk's fringes are fixed to its contact points, and above one fringe order they move by
a fringe spacing when a contact moves by a pixel or two: a centre that a circle detector
(or a hand) put 1–3 px off puts every contact point off by as much, and no load then draws
the photo's fringes (on a phone photo of r ≈ 35 px disks at 1–4 orders, the stored centres'
best loads explain ``R²`` 0.2–0.3 of some disks where the same loads on a centre 2–3 px
away explain 0.6–0.7). The disk's rim does not fix its centre as well: on a loaded disk the
rim is crossed by fringes and touched by the neighbours.

:func:`refine_centres` takes a solved packing (its loads) and, per disk with fringe signal
and two or more contacts, moves the disk (its pixels and its contact points, the contacts'
directions kept) over a grid of offsets up to ``max_shift`` of the radius, the loads scaled
by a few factors and the gain, offset and background regressed at each (as the fit does),
and keeps the offset whose ``R²`` beats the stored centre's by at least ``min_gain``. The
packing is then solved again on the new centres, with the same contacts
(:func:`forcetopo.photo.solve.from_photo.solve_photo` with ``refine_centers``).
"""

from __future__ import annotations

import math

import numpy as np

from .disk_fit import _exclusion, _stride

__all__ = ["CENTRE_SCALES", "refine_centres"]

#: Factors on the solved loads tried at each offset.
CENTRE_SCALES = (0.85, 1.0, 1.15)


def _disk_r2(img, center, radius, angles, fn, ft, *, fsigma, m_per_px, field, mask, stride,
             exclude, contact_width, fit_background, scales):
    """The best ``R²`` over ``scales`` of a disk's loads drawn about ``center``, with the
    gain, offset and background regressed, on the pixels within ``mask`` of its radius (and
    clear of its contacts by ``exclude``); NaN if too few pixels."""
    from ..render.stress import fringe_intensity, principal_difference, stress_basis

    cr, cc = float(center[0]), float(center[1])
    r = float(radius)
    reach = mask * r
    rows = np.arange(int(math.ceil(cr - reach)), int(math.floor(cr + reach)) + 1, stride)
    cols = np.arange(int(math.ceil(cc - reach)), int(math.floor(cc + reach)) + 1, stride)
    R, C = np.meshgrid(rows, cols, indexing="ij")
    R, C = R.ravel(), C.ravel()
    keep = (R >= 0) & (R < img.shape[0]) & (C >= 0) & (C < img.shape[1])
    R, C = R[keep], C[keep]
    dy, dx = R - cr, C - cc
    fitted = dx * dx + dy * dy <= reach * reach
    for a, dmin in zip(np.atleast_1d(angles), np.atleast_1d(exclude)):
        ex, ey = dx - r * math.cos(a), dy - r * math.sin(a)
        fitted &= ex * ex + ey * ey >= dmin * dmin
    R, C, dx, dy = R[fitted], C[fitted], dx[fitted], dy[fitted]
    y = img[R, C]
    shown = np.isfinite(y)
    if shown.sum() < 20:
        return math.nan
    y, dx, dy = y[shown], dx[shown], dy[shown]
    u, v = dx / r, dy / r
    fixed = [np.ones(y.size)] + ([u, v, u * u + v * v - 0.5] if fit_background else [])
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    if ss_tot <= 0:
        return math.nan
    basis = stress_basis(dx * m_per_px, dy * m_per_px, r * m_per_px, angles,
                         contact_width=contact_width)
    ds1 = principal_difference(*np.tensordot(np.stack([fn, ft], axis=1), basis,
                                             axes=([0, 1], [0, 1])))
    best = -np.inf
    for s in scales:
        base = fringe_intensity(s * ds1, fsigma, field)  # Δσ is linear in a common scale
        A = np.column_stack([fixed[0], base] + fixed[1:])
        coef = np.linalg.lstsq(A, y, rcond=None)[0]
        res = A @ coef - y
        best = max(best, 1.0 - float(res @ res) / ss_tot)
    return best


def refine_centres(image: np.ndarray, centers: np.ndarray, radii: np.ndarray, solution, *,
                   max_shift: float = 0.1, step: float = 1.0, min_gain: float = 0.03,
                   scales=CENTRE_SCALES, skip=None, below: float | None = None):
    """Centres moved to where each disk's solved loads best draw its fringes.

    Parameters
    ----------
    image : (H, W) float ndarray
        The photoelastic channel the packing was solved on (NaN: pixels not shown).
    centers : (N, 2) ndarray
        ``(row, col)`` [pixels].
    radii : (N,) ndarray
        [pixels].
    solution : ForceSolution
        The solve (its contacts, loads and ``params``: ``fsigma`` [N/m], ``m_per_px`` [m],
        ``field``, ``mask``, ``max_pixels``, ``contact_width``, ``fit_background``).
    max_shift : float
        Largest offset tried, as a fraction of the radius.
    step : float
        Grid step of the offsets [pixels]; the best is refined on a grid of half the step.
    min_gain : float
        ``R²`` the best offset must add to the stored centre's to be kept.
    scales : sequence of float
        Factors on the solved loads tried at each offset.
    skip : (N,) bool array_like, optional
        Disks left where they are (e.g. those without fringe signal).
    below : float, optional
        Only the disks whose solved ``R²`` is below this are tried (the others fit well
        already); None: every disk.

    Returns
    -------
    centers : (N, 2) ndarray
        The refined centres [pixels].
    gain : (N,) ndarray
        ``R²`` at the refined centre less that at the given one (0 where not moved; NaN
        where not tried).
    """
    params = solution.params
    fsigma, m_per_px, field = params["fsigma"], params["m_per_px"], params["field"]
    mask, max_pixels = params["mask"], params["max_pixels"]
    width = float(params.get("contact_width", 0.0) or 0.0)
    fit_background = bool(params.get("fit_background", False))
    img = np.asarray(image, dtype=float)
    centers = np.asarray(centers, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).ravel()
    out = centers.copy()
    gain = np.full(radii.size, np.nan)
    skip = np.zeros(radii.size, bool) if skip is None else np.asarray(skip, bool).copy()
    if below is not None:
        r2 = np.asarray(solution.r2, dtype=float)
        skip |= ~(r2 < below)
    contacts = solution.contacts
    to_px = 1.0 / (fsigma * m_per_px)
    for k in range(radii.size):
        idx, ang = contacts.of_disk(k)
        fn, ft = solution.fn[idx], solution.ft[idx]
        if skip[k] or idx.size < 2 or not np.any(fn > 0):
            continue
        r = float(radii[k])
        stride = _stride(r, mask, max_pixels)
        exclude = _exclusion(1.25 * np.hypot(fn, ft) * to_px, stride, 0.0, r)
        kw = dict(fsigma=fsigma, m_per_px=m_per_px, field=field, mask=mask, stride=stride,
                  exclude=exclude, contact_width=width, fit_background=fit_background,
                  scales=scales)

        def score(offset):
            return _disk_r2(img, centers[k] + offset, r, ang, fn, ft, **kw)

        r0 = score(np.zeros(2))
        if not np.isfinite(r0):
            continue
        reach = max_shift * r
        grid = np.arange(-math.floor(reach / step), math.floor(reach / step) + 1) * step
        best, where = r0, np.zeros(2)
        for sy in grid:
            for sx in grid:
                if sy * sy + sx * sx > reach * reach or (sy == 0 and sx == 0):
                    continue
                s = score(np.array([sy, sx]))
                if s > best:
                    best, where = s, np.array([sy, sx])
        if np.any(where):
            centre = where.copy()
            for sy in (-0.5 * step, 0.0, 0.5 * step):
                for sx in (-0.5 * step, 0.0, 0.5 * step):
                    trial = centre + (sy, sx)
                    if (sy or sx) and float(trial @ trial) <= reach * reach:
                        s = score(trial)
                        if s > best:
                            best, where = s, trial
        gain[k] = 0.0
        if best - r0 >= min_gain:
            out[k] = centers[k] + where
            gain[k] = best - r0
    return out, gain
