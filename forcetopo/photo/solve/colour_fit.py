"""The loads of a packing refined on the three channels of a white-light colour photo at once.

A white-light photo's three camera channels see three bands of wavelengths, and the
stress-optic coefficient grows with the wavelength (``fσ = λ / C``): the same stress
difference is ``N_c = Δσ / fσ_c`` fringe orders in channel ``c``, in a fixed ratio between
the channels. A load at the wrong fringe order can match one channel's fringes (an order
more or less, the same dark bands) but not all three, and the fit has three times the
pixels. Each channel has its own gain, offset and background per disk (the colours of the
material, of the light and of the camera differ), regressed at every evaluation (variable
projection), so the loads are the only nonlinear unknowns.

Steps (:func:`refine_colour`, after the monochrome solve on the photoelastic channel):

1. **The ratios** ``fσ_c / fσ`` of every channel to the photoelastic one are measured on
   the photo (:func:`channel_fsigma_ratios`): at the loads of the disks the monochrome fit
   explains best, each other channel's residual (gain, offset and background regressed) as
   a function of its ratio, summed over those disks, has its minimum there.
2. **Per disk**, the balanced loads are refitted on the three channels, from the monochrome
   loads scaled by a few factors (the fringe order is the ambiguity colour breaks), the best
   of the refined starts kept.
3. **Jointly**, all contacts at once with each disk's balance rows (as the monochrome joint
   fit, :func:`forcetopo.photo.solve.packing_fit.solve_packing`), from the merged per-disk
   loads.

The reported ``R²``, gain, offset and background of each disk are those of the photoelastic
channel (comparable with a monochrome solve); the colour fit's own per-channel ``R²`` is in
``ForceSolution.params["colour"]``.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ...errors import InputError
from .disk_fit import (_disk_pixels, _exclusion, _model, _stride,
                       balanced_basis)
from .fringe_signal import _as_float

__all__ = ["RATIO_GRID", "SCALE_STARTS", "channel_fsigma_ratios", "colour_image",
           "refine_colour"]

#: Ratios ``fσ_c / fσ`` scanned by :func:`channel_fsigma_ratios` (a camera's red, green and
#: blue bands are centred near 600, 530 and 460 nm: about 1.13 and 0.87 of the green's, if
#: ``fσ ∝ λ``), refined by a parabola through the smallest sum and its neighbours.
RATIO_GRID = np.round(np.arange(0.55, 1.81, 0.025), 4)

#: Factors on the monochrome loads from which each disk's colour fit starts.
SCALE_STARTS = (1.0, 0.5, 0.7, 0.85, 1.2, 1.45, 2.0)

#: Disks (at most) whose monochrome fit is the best that measure the ratios, and the ``R²``
#: they need on the photoelastic channel.
RATIO_DISKS = 12
RATIO_MIN_R2 = 0.5


def colour_image(image: np.ndarray) -> np.ndarray:
    """An RGB photo as float64 ``(H, W, 3)`` in ``[0, 1]``; InputError if not three channels."""
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3:
        raise InputError(f"the colour fit needs an RGB photo (H, W, 3), got shape "
                         f"{image.shape}: give a colour photo or solve one channel")
    return _as_float(image)


class _Block:
    """One disk's pixels in every channel: the stress basis (shared), the observed values
    per channel, and the linear design's fixed columns (offset and background)."""

    def __init__(self, k, idx, px, obs, center, radius, fit_background):
        self.k, self.idx, self.px = k, idx, px
        self.obs = obs                                  # (C, P)
        u = (px.cols - float(center[1])) / float(radius)
        v = (px.rows - float(center[0])) / float(radius)
        cols = [np.ones(u.size)]
        if fit_background:
            cols += [u, v, u * u + v * v - 0.5]
        self.fixed = np.column_stack(cols)              # (P, 1 or 4)
        self.ss_tot = np.array([float(np.sum((o - o.mean()) ** 2)) for o in obs])

    def project(self, p, fsigmas, field, jac):
        """Residuals (model − photo) per channel with the gain, offset and background
        regressed at loads ``p`` [N], their Jacobian in ``p`` (Kaufman's variable
        projection) and the linear coefficients ``(offset, gain, bx, by, c)``."""
        res, jacs, coefs = [], [], []
        for c, fs in enumerate(fsigmas):
            base, dbase, _ = _model(self.px, p, fs, field, 1.0, 0.0, jac=jac)
            design = np.column_stack([self.fixed[:, :1], base, self.fixed[:, 1:]])
            q, rr = np.linalg.qr(design)
            y = self.obs[c]
            qty = q.T @ y
            try:
                coef = np.linalg.solve(rr, qty)
            except np.linalg.LinAlgError:
                coef = np.linalg.lstsq(design, y, rcond=None)[0]
            fitted = q @ qty
            res.append(fitted - y)
            coefs.append(coef)
            if jac:
                g = coef[1] * dbase
                jacs.append(g - q @ (q.T @ g))
        return res, jacs, coefs


def _blocks(rgb, centers, radii, contacts, fn, ft, *, fsigma, m_per_px, mask, max_pixels,
            contact_width, fit_background, disks):
    """The :class:`_Block` of every disk in ``disks`` with contacts and pixels (the pixels
    the photoelastic fit uses: within ``mask`` of the radius, shown in every channel, and
    clear of each contact by the exclusion of the given loads)."""
    shown = np.all(np.isfinite(rgb), axis=2)
    probe = np.where(shown, 0.0, np.nan)
    blocks = []
    to_px = 1.0 / (fsigma * m_per_px)
    for k in disks:
        idx, ang = contacts.of_disk(int(k))
        if idx.size < 2:
            continue
        stride = _stride(radii[k], mask, max_pixels)
        loads = 1.25 * np.hypot(fn[idx], ft[idx]) * to_px
        px = _disk_pixels(probe, centers[k], radii[k], ang, m_per_px=m_per_px, mask=mask,
                          blur=0.0, max_pixels=max_pixels, contact_width=contact_width,
                          exclude=_exclusion(loads, stride, 0.0, radii[k]))
        if px.obs.size < 20:
            continue
        obs = np.stack([rgb[px.rows, px.cols, c] for c in range(rgb.shape[2])])
        blocks.append(_Block(int(k), idx, px, obs, centers[k], radii[k], fit_background))
    return blocks


def _disk_loads(contacts, k, fn, ft):
    """Disk ``k``'s loads ``(fn..., ft...)`` [N] as the disk feels them."""
    idx, _ = contacts.of_disk(k)
    return np.concatenate([fn[idx], ft[idx]])


def channel_fsigma_ratios(rgb: np.ndarray, centers: np.ndarray, radii: np.ndarray, contacts,
                          fn: np.ndarray, ft: np.ndarray, r2: np.ndarray, *, fsigma: float,
                          m_per_px: float, field: str, reference: int, mask: float = 0.9,
                          max_pixels: int = 4000, contact_width: float = 0.0,
                          fit_background: bool = True, grid=RATIO_GRID):
    """The ratio ``fσ_c / fσ`` of each channel of a colour photo, measured on its fringes.

    Parameters
    ----------
    rgb : (H, W, 3) float ndarray
        The photo in ``[0, 1]`` (NaN: pixels not shown).
    centers, radii, contacts
        The packing (``(row, col)`` and radii [pixels]).
    fn, ft : (M,) ndarray
        The loads [N] fitted on the photoelastic channel with ``fsigma`` [N/m].
    r2 : (N,) ndarray
        Each disk's ``R²`` of that fit: the :data:`RATIO_DISKS` best with at least
        :data:`RATIO_MIN_R2` (and two contacts) measure the ratios.
    reference : int
        The photoelastic channel (its ratio is 1 by definition).

    Returns
    -------
    ratios : (3,) ndarray
        ``fσ_c / fσ`` per channel (NaN where no disk qualifies).
    disks : list of int
        The disks used.
    """
    order = [int(k) for k in np.argsort(-np.nan_to_num(r2, nan=-np.inf))
             if np.isfinite(r2[k]) and r2[k] >= RATIO_MIN_R2
             and contacts.of_disk(int(k))[0].size >= 2][:RATIO_DISKS]
    ratios = np.full(rgb.shape[2], np.nan)
    ratios[reference] = 1.0
    blocks = _blocks(rgb, centers, radii, contacts, fn, ft, fsigma=fsigma, m_per_px=m_per_px,
                     mask=mask, max_pixels=max_pixels, contact_width=contact_width,
                     fit_background=fit_background, disks=order)
    if not blocks:
        return ratios, []
    grid = np.asarray(grid, dtype=float)
    for c in range(rgb.shape[2]):
        if c == reference:
            continue
        total = np.zeros(grid.size)
        for b in blocks:
            p = _disk_loads(contacts, b.k, fn, ft)
            if b.ss_tot[c] <= 0:
                continue
            for i, q in enumerate(grid):
                base = _model(b.px, p, fsigma * q, field, 1.0, 0.0)[0]
                design = np.column_stack([b.fixed[:, :1], base, b.fixed[:, 1:]])
                coef = np.linalg.lstsq(design, b.obs[c], rcond=None)[0]
                r = design @ coef - b.obs[c]
                total[i] += float(r @ r) / b.ss_tot[c]
        ratios[c] = _parabola_min(grid, total)
    return ratios, [b.k for b in blocks]


def _parabola_min(x, y):
    """The minimum of a parabola through the smallest of ``y`` and its neighbours."""
    i = int(np.argmin(y))
    if i == 0 or i == len(x) - 1:
        return float(x[i])
    (x0, x1, x2), (y0, y1, y2) = x[i - 1:i + 2], y[i - 1:i + 2]
    den = (x0 - x1) * (x0 - x2) * (x1 - x2)
    a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / den
    b = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / den
    if a <= 0:
        return float(x1)
    return float(np.clip(-b / (2 * a), x0, x2))


def _fit_block(block, angles, p0, fsigmas, field, unit, limit):
    """One disk's balanced loads refitted on every channel from ``p0`` [N]: ``(p, cost)``."""
    from scipy.optimize import least_squares

    T, lower, _ = balanced_basis(angles)
    q0 = np.linalg.lstsq(T, p0, rcond=None)[0] / unit
    lo = np.where(np.isfinite(lower), lower, -limit / unit)
    hi = np.full(q0.size, limit / unit)
    q0 = np.clip(q0, lo + 1e-12, hi - 1e-12)

    def fun(q):
        return np.concatenate(block.project(T @ q * unit, fsigmas, field, False)[0])

    def jac(q):
        _, jacs, _ = block.project(T @ q * unit, fsigmas, field, True)
        return np.vstack(jacs) @ T * unit

    sol = least_squares(fun, q0, jac=jac, bounds=(lo, hi), method="trf", x_scale="jac",
                        max_nfev=60, ftol=1e-8, xtol=1e-8)
    return T @ sol.x * unit, 2.0 * float(sol.cost)


def _cost(block, p, fsigmas, field):
    return float(sum(float(r @ r) for r in block.project(p, fsigmas, field, False)[0]))


def refine_colour(rgb: np.ndarray, centers: np.ndarray, radii: np.ndarray, solution, *,
                  reference: int, photo: np.ndarray, ratios=None, balance_weight: float = 30.0,
                  scales=SCALE_STARTS, max_nfev: int = 100):
    """A monochrome :class:`~forcetopo.photo.solve.packing_fit.ForceSolution` refitted on the
    three channels of a white-light colour photo (module docstring).

    Parameters
    ----------
    rgb : (H, W, 3) float ndarray
        The photo in ``[0, 1]``, NaN on the pixels not shown (behind the frame, beyond a wall).
    centers, radii : ndarray
        ``(row, col)`` and radii [pixels].
    solution : ForceSolution
        The solve on the photoelastic channel (its ``params`` give the optics: ``fsigma``
        [N/m], ``m_per_px`` [m], ``field``, ``mask``, ``max_pixels``, ``contact_width``).
    reference : int
        The photoelastic channel (0 red, 1 green, 2 blue) whose ``R²`` is reported.
    photo : (H, W) float ndarray
        That channel as the monochrome solve fitted it (NaN not shown).
    ratios : (3,) array_like, optional
        ``fσ_c / fσ`` per channel; measured (:func:`channel_fsigma_ratios`) if not given.
    balance_weight : float
        As :func:`~forcetopo.photo.solve.packing_fit.solve_packing`.
    scales : sequence of float
        Factors on the monochrome loads each disk's fit starts from.
    max_nfev : int
        Evaluations of the joint fit at most.

    Returns
    -------
    ForceSolution
        The same contacts with the colour fit's forces; ``r2``, ``gain``, ``offset`` and
        ``background`` of the reference channel; ``params["colour"]``: the ratios, the disks
        that measured them, the per-channel median ``R²``. Disks without a colour fit (fewer
        than two contacts, unloaded for want of fringe signal) keep their monochrome fit.
    """
    from scipy import sparse
    from scipy.optimize import least_squares

    from .packing_fit import _balance_rows, _load_limits, _solution

    rgb = np.asarray(rgb, dtype=float)
    params = dict(solution.params)
    fsigma, m_per_px, field = params["fsigma"], params["m_per_px"], params["field"]
    mask, max_pixels = params["mask"], params["max_pixels"]
    width = float(params.get("contact_width", 0.0) or 0.0)
    fit_background = bool(params.get("fit_background", False)) or (
        solution.background is not None and np.any(solution.background))
    if float(params.get("blur", 0.0) or 0.0) > 0 or float(params.get("fringe_decay", 0.0)):
        raise InputError("the colour fit models neither a blur nor a fringe decay: solve "
                         "with blur 0 and fringe_decay 0, or without colour")
    contacts = solution.contacts
    n, m = radii.size, contacts.m
    fn0, ft0 = np.asarray(solution.fn, float), np.asarray(solution.ft, float)
    unloaded = (np.zeros(n, bool) if solution.no_signal is None
                else np.asarray(solution.no_signal, bool))
    if ratios is None:
        ratios, ratio_disks = channel_fsigma_ratios(
            rgb, centers, radii, contacts, fn0, ft0, solution.r2, fsigma=fsigma,
            m_per_px=m_per_px, field=field, reference=reference, mask=mask,
            max_pixels=max_pixels, contact_width=width, fit_background=fit_background)
    else:
        ratio_disks = []
    ratios = np.asarray(ratios, dtype=float)
    use = np.flatnonzero(np.isfinite(ratios))
    fsigmas = [fsigma * ratios[c] for c in use]
    rgb_used = rgb[:, :, use]
    ref = int(np.flatnonzero(use == reference)[0])
    # contacts free in the colour fit: those of loaded disks only (as the monochrome solve)
    j = contacts.j
    free_contact = ~unloaded[contacts.i] & ~((j >= 0) & unloaded[np.maximum(j, 0)])
    loaded = [k for k in range(n) if not unloaded[k]]
    blocks = _blocks(rgb_used, centers, radii, contacts, fn0, ft0, fsigma=fsigma,
                     m_per_px=m_per_px, mask=mask, max_pixels=max_pixels, contact_width=width,
                     fit_background=fit_background, disks=loaded)
    unit = fsigma * float(np.mean(radii)) * m_per_px
    limit = _load_limits(contacts, radii, fsigma, m_per_px, mask, max_pixels)
    # 2. per disk, from scaled starts
    side = {}  # contact -> list of (fn, ft) as disk i feels them
    for b in blocks:
        idx, ang = contacts.of_disk(b.k)
        p0 = _disk_loads(contacts, b.k, fn0, ft0)
        lim = float(np.min(limit[idx])) if np.isfinite(limit[idx]).all() else 1e3 * unit
        costs = sorted((_cost(b, np.clip(s * p0, -lim, lim), fsigmas, field), s)
                       for s in scales)
        best_p, best_c = p0, _cost(b, p0, fsigmas, field)
        for _, s in costs[:3]:
            p, c = _fit_block(b, ang, np.clip(s * p0, -lim, lim), fsigmas, field, unit, lim)
            if c < best_c:
                best_p, best_c = p, c
        z = idx.size
        for a, c_ in enumerate(idx):  # (fn, ft) of a contact are the same from either side
            side.setdefault(int(c_), []).append((best_p[a], best_p[z + a]))
    fn1, ft1 = fn0.copy(), ft0.copy()
    for c_, vals in side.items():
        if free_contact[c_]:
            fn1[c_] = max(float(np.mean([v[0] for v in vals])), 0.0)
            ft1[c_] = float(np.mean([v[1] for v in vals]))
    # 3. jointly, with the balance rows
    free = np.flatnonzero(np.concatenate([free_contact, free_contact]))
    x_all = np.concatenate([fn1, ft1]) / unit
    gains_ref = [b.project(_disk_loads(contacts, b.k, fn1, ft1), fsigmas, field, False)[2][ref][1]
                 for b in blocks]
    contrast = float(np.clip(np.median(np.abs(gains_ref)), 1e-3, 1.0)) if blocks else 1.0
    balance_full = _balance_rows(contacts, n, m)[0].tocsc() * (
        balance_weight * contrast * math.sqrt(len(use)))
    balance = balance_full[:, free].tocsr()
    held = x_all.copy()
    held[free] = 0.0
    bal_fixed = balance_full @ held

    def full(xf):
        x = x_all.copy()
        x[free] = xf
        return x

    col_of = -np.ones(2 * m, dtype=np.int64)
    col_of[free] = np.arange(free.size)

    def fun(xf):
        x = full(xf)
        out = []
        for b in blocks:
            p = np.concatenate([x[b.idx], x[m + b.idx]]) * unit
            out += b.project(p, fsigmas, field, False)[0]
        out.append(balance @ xf + bal_fixed)
        return np.concatenate(out)

    def jac(xf):
        x = full(xf)
        rows, cols, vals = [], [], []
        row = 0
        for b in blocks:
            p = np.concatenate([x[b.idx], x[m + b.idx]]) * unit
            _, jacs, _ = b.project(p, fsigmas, field, True)
            cidx = col_of[np.concatenate([b.idx, m + b.idx])]
            keep = cidx >= 0
            for J in jacs:
                J = J[:, keep] * unit
                P = J.shape[0]
                rows.append(np.repeat(np.arange(row, row + P), keep.sum()))
                cols.append(np.tile(cidx[keep], P))
                vals.append(J.ravel())
                row += P
        top = sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows),
                                                        np.concatenate(cols))),
                                shape=(row, free.size))
        return sparse.vstack([top, balance]).tocsr()

    converged = True
    if free.size and blocks:
        lo = np.concatenate([np.zeros(m), -limit / unit])[free]
        hi = np.concatenate([limit, limit])[free] / unit
        x0 = np.clip(x_all[free], lo, hi)
        x0 = np.where(x0 <= lo, lo + 1e-12 * np.maximum(1.0, np.abs(hi)), x0)
        sol = least_squares(fun, x0, jac=jac, bounds=(lo, hi), method="trf", x_scale="jac",
                            tr_solver="lsmr", max_nfev=max_nfev, ftol=1e-8, xtol=1e-8)
        x_all = full(sol.x)
        converged = bool(sol.status > 0)
    fn, ft = x_all[:m] * unit, x_all[m:] * unit
    fn[~free_contact], ft[~free_contact] = fn0[~free_contact], ft0[~free_contact]
    # the photoelastic channel's optics per disk, and the per-channel R²
    fits = list(solution.disk_fits)
    gains, offsets = solution.gain.copy(), solution.offset.copy()
    r2_channels = np.full((n, len(use)), np.nan)
    for b in blocks:
        p = _disk_loads(contacts, b.k, fn, ft)
        res, _, coefs = b.project(p, fsigmas, field, False)
        for c, r in enumerate(res):
            if b.ss_tot[c] > 0:
                r2_channels[b.k, c] = 1.0 - float(r @ r) / b.ss_tot[c]
        coef = coefs[ref]
        gains[b.k], offsets[b.k] = float(coef[1]), float(coef[0])
        bg = tuple(float(v) for v in coef[2:5]) if fit_background else (0.0, 0.0, 0.0)
        if b.k < len(fits):
            fits[b.k] = replace(fits[b.k], gain=gains[b.k], offset=offsets[b.k], background=bg)
    out = _solution(photo, centers, radii, contacts, fn, ft, solution.fn_err, solution.ft_err,
                    fits, gains, offsets, converged and solution.converged, **params)
    refitted = np.zeros(n, bool)
    refitted[[b.k for b in blocks]] = True
    out.r2[~refitted] = solution.r2[~refitted]
    out.rms[~refitted] = solution.rms[~refitted]
    out.flags = list(solution.flags)
    out.no_signal = solution.no_signal
    out.params["colour"] = {
        "ratios": [float(r) for r in ratios],
        "ratio_disks": [int(k) for k in ratio_disks],
        "channels": [int(c) for c in use],
        "r2_median_per_channel": [float(np.nanmedian(r2_channels[refitted, c]))
                                  if refitted.any() else math.nan for c in range(len(use))],
        "disks": int(refitted.sum()),
    }
    return out
