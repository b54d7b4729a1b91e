"""The optics' blur of a photo, measured on its disks' edges (``SolveOptions.blur="auto"``).

A disk's rim is a step in intensity (the disk against the dark or bright background); the
optics and the focus spread it into an error function whose width is the Gaussian blur the
forward model needs (``docs/solve.md``, *Blur from the disks' edges*). For every disk, the
radial profile across its rim is averaged (median) over the rays whose rim point and the
stretch just outside are away from every other disk, and a step ``Φ((r0 − ρ) / σ)`` between
two straight stretches (fringes reach the rim, so the inside need not be flat) is fitted to
it, the edge ``r0`` free (a detected radius a pixel or two off does not matter). The photo's
blur is the median ``σ`` over the disks.
"""

from __future__ import annotations

import numpy as np

__all__ = ["edge_blur", "MAX_EDGE_DISKS"]

#: At most this many disks (evenly spread over the list) are measured.
MAX_EDGE_DISKS = 80


def _disk_edge_sigma(image, centers, radii, k, rng_rows, rng_cols):
    """The fitted edge width ``σ`` [pixels] of disk ``k``, or nan (too little free rim, no
    contrast, or no fit)."""
    from scipy import ndimage as ndi
    from scipy.optimize import minimize

    c, r = centers[k], float(radii[k])
    span = max(6.0, 0.2 * r)
    rho = np.arange(r - span, r + span, 0.5)
    theta = np.linspace(0.0, 2 * np.pi, max(int(2 * np.pi * r), 32), endpoint=False)
    s, co = np.sin(theta), np.cos(theta)
    others = np.delete(np.arange(radii.size), k)
    ok = np.ones(theta.size, bool)
    for reach in (r, r + 1.5 * span):               # the rim point and beyond the profile
        pr, pc = c[0] + s * reach, c[1] + co * reach
        if others.size:
            gap = (np.hypot(centers[others, 0][None, :] - pr[:, None],
                            centers[others, 1][None, :] - pc[:, None])
                   - radii[others][None, :])
            ok &= gap.min(axis=1) > span
        ok &= (pr >= 0) & (pr <= rng_rows) & (pc >= 0) & (pc <= rng_cols)
    inner_r, inner_c = c[0] + s * rho[0], c[1] + co * rho[0]
    ok &= (inner_r >= 0) & (inner_r <= rng_rows) & (inner_c >= 0) & (inner_c <= rng_cols)
    if ok.sum() < max(16, 0.1 * theta.size):
        return np.nan
    rows = c[0] + s[ok, None] * rho[None, :]
    cols = c[1] + co[ok, None] * rho[None, :]
    profile = np.median(ndi.map_coordinates(image, [rows.ravel(), cols.ravel()], order=1)
                        .reshape(rows.shape), axis=0)
    contrast = profile[: rho.size // 4].mean() - profile[-rho.size // 4:].mean()
    if abs(contrast) < 1e-3:
        return np.nan

    def cost(q):
        return _edge_fit(q, rho, r, profile)[0]

    best = min((minimize(cost, [r + dr, s0], method="Nelder-Mead",
                         options={"xatol": 0.01, "fatol": 1e-12, "maxiter": 400})
                for dr in (-1.0, 1.0) for s0 in (1.0, 3.0)), key=lambda res: res.fun)
    r0, sigma = best.x[0], abs(best.x[1])
    if not (np.isfinite(sigma) and abs(r0 - r) < span / 2 and 0.05 < sigma < span / 2):
        return np.nan
    return float(sigma)


def _edge_fit(q, rho, r, profile):
    """Residual sum of squares and coefficients of the edge model at ``q = (r0, sigma)``:
    ``profile ≈ a + c (ρ − r) + (b + d (ρ − r)) Φ((r0 − ρ) / σ)``, a step of the width
    ``σ`` between two straight stretches (the disk's inside need not be flat: fringes
    reach the rim), linear in ``a, b, c, d``."""
    from scipy.special import ndtr

    r0, sigma = q
    step = ndtr((r0 - rho) / max(abs(sigma), 1e-3))
    t = rho - r
    design = np.column_stack([np.ones_like(rho), t, step, t * step, t * t * step])
    coef, *_ = np.linalg.lstsq(design, profile, rcond=None)
    return float(np.sum((design @ coef - profile) ** 2)), coef


def edge_blur(image: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> float:
    """The Gaussian blur [pixels] of a photo, from the widths of its disks' edges.

    Parameters
    ----------
    image : (H, W) ndarray of float
        The photo's channel [intensity].
    centers : (N, 2) ndarray of float
        ``(row, col)`` 0-based [pixels].
    radii : (N,) ndarray of float
        [pixels], at the disks' edges.

    Returns
    -------
    float
        The median edge width ``σ`` [pixels] over the disks that have a free stretch of rim
        (at least a tenth of it away from every other disk and the photo's border), or nan
        when none has.

    Notes
    -----
    Cost: one ray profile and a 4-parameter least-squares fit per disk (at most
    :data:`MAX_EDGE_DISKS` disks), milliseconds each.
    """
    image = np.asarray(image, dtype=float)
    centers = np.asarray(centers, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).ravel()
    if radii.size == 0:
        return float("nan")
    picks = np.unique(np.linspace(0, radii.size - 1, min(radii.size, MAX_EDGE_DISKS))
                      .round().astype(int))
    h, w = image.shape
    sigmas = np.array([_disk_edge_sigma(image, centers, radii, int(k), h - 1.0, w - 1.0)
                       for k in picks])
    sigmas = sigmas[np.isfinite(sigmas)]
    return float(np.median(sigmas)) if sigmas.size else float("nan")
