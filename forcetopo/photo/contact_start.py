"""A per-contact start for one disk's fit: each contact's force from the fringes near it.

Near a contact point the photo is dominated by that contact's own Flamant field, whose
fringe order falls like ``2 F / (pi fsigma d)`` with the distance ``d``: the fringe spacing
there fixes the force. Each contact in turn is given the force (magnitude and direction)
that best matches the pixels closer to it than to any other contact and within half a
radius, the other contacts held (a few Gauss-Seidel sweeps). The model on those pixels is
the full stress of all contacts (:func:`forcetopo.photo.stress.stress_basis` columns of the
disk); the optics' blur is taken into account by the contrast it leaves to fringes of the
local spacing (a Gaussian blur of width ``sigma`` multiplies ``cos(2 pi N)`` by
``exp(-2 pi^2 sigma^2 |grad N|^2)`` where ``N`` is locally linear), with ``|grad N|``
from the contact's own field, ``N / d``. Pixels where a candidate's own fringes are closer
than the sampling are not scored for that candidate (their mean squared residual is).

The result is a set of unbalanced loads ``(fn, ft)``; :func:`forcetopo.photo.disk_fit.fit_disk`
projects it on the balanced loads and refines it like its other starts (``docs/solve.md``).

Units: forces [N], ``fsigma`` [N/m], ``m_per_px`` [m / pixel]; distances [pixels].
"""

from __future__ import annotations

import math

import numpy as np
from scipy.ndimage import gaussian_filter1d

__all__ = ["contact_start"]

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
    r = float(radius)
    blur = float(blur)
    cx, cy = r * np.cos(angles), r * np.sin(angles)
    dist = np.hypot(dx[:, None] - cx[None, :], dy[:, None] - cy[None, :])  # (P, z)
    owner = np.argmin(dist, axis=1)
    mags = float(scale) * np.geomspace(_LOW, _HIGH, _MAGNITUDES)
    mags = mags[mags <= upper] if np.any(mags <= upper) else mags[:1]
    fn_c = (mags[:, None] * np.cos(_DIRECTIONS)[None, :]).ravel()
    ft_c = (mags[:, None] * np.sin(_DIRECTIONS)[None, :]).ravel()
    fn32, ft32 = fn_c.astype(np.float32), ft_c.astype(np.float32)
    h = max(float(stride), 1.5, 1.5 * blur)
    k_opt = math.pi / fsigma
    p = np.concatenate([np.full(z, float(scale)), np.zeros(z)])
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
    for _ in range(int(sweeps)):
        for k in range(z):
            if zones[k] is None:
                continue
            sel, sup, w = zones[k]
            Dk, Sk = D[sup], S[sup]
            rest = p.copy()
            rest[k] = rest[z + k] = 0.0
            # phases in single precision (a score, not a fit: twice as fast)
            d0, s0 = (k_opt * (Dk @ rest)).astype(np.float32), (k_opt * (Sk @ rest)).astype(
                np.float32)
            dn, dt = (k_opt * Dk[:, k]).astype(np.float32), (k_opt * Dk[:, z + k]).astype(
                np.float32)
            sn, st = (k_opt * Sk[:, k]).astype(np.float32), (k_opt * Sk[:, z + k]).astype(
                np.float32)
            d = d0[:, None] + dn[:, None] * fn32[None, :] + dt[:, None] * ft32[None, :]
            s = s0[:, None] + sn[:, None] * fn32[None, :] + st[:, None] * ft32[None, :]
            sin2 = np.sin(np.hypot(d, 2.0 * s)) ** 2
            if w is not None:
                cube = sin2.reshape(w[0] + (-1,))
                cube = gaussian_filter1d(cube, w[2], axis=0, mode="nearest")
                sin2 = gaussian_filter1d(cube, w[2], axis=1, mode="nearest").reshape(
                    -1, cube.shape[2])[w[1]]
            model = offset + gain * (sin2 if field == "dark" else 1.0 - sin2)
            cost = np.sum((model - obs[sel, None].astype(np.float32)) ** 2, axis=0)
            best = int(np.argmin(cost))
            p[k], p[z + k] = fn_c[best], ft_c[best]
    return np.vstack([p[:z], p[z:]])
