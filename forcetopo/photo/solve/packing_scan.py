"""A scan of every contact's force over the whole packing, each contact seen from both of its
disks (Newton's third law), the rest of the packing held.

Near a contact point the photo is dominated by that contact's own Flamant field, and a
contact between two disks shows it twice: the same force ``(fn, ft)`` (seen from either disk,
with that disk's normal and tangent) makes the fringes on both sides of the contact point.
Each contact in turn gets the force, among candidate magnitudes and directions, whose model
best matches the pixels of its zones on both disks (:func:`~forcetopo.photo.solve.contact_start.
contact_zones`: closer to it than to any other contact of the disk, within half a radius),
with every other contact of the two disks at its current force (Gauss-Seidel sweeps over
the packing). Started from the per-disk fits merged per contact, a contact wrong on one
disk (a disk caught at a wrong fringe order) is put right by the fringes on the other side
and by the neighbours' contacts, which were right: the per-disk fits, each alone, cannot
use either. The result is not balanced; :func:`forcetopo.photo.solve.packing_fit.fit_disks` refits each
disk from it and keeps the refit where it lowers the disk's residual (``docs/solve.md``).

Units: forces [N], ``fsigma`` [N/m], ``m_per_px`` [m / pixel]; pixel coordinates ``(row,
col)``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from .contact_start import contact_zones, zone_cost_function

__all__ = ["scan_packing"]

#: Candidate forces per contact: ``_MAGNITUDES`` magnitudes from ``_LOW`` to ``_HIGH`` times
#: the packing's mean force at the ``_DIRECTIONS`` from the contact normal [rad]
#: (``atan(ft / fn)``), plus ``_LOCAL`` magnitudes within ``_LOCAL_SPAN`` of the contact's
#: current one at ``_LOCAL_DIRECTIONS`` about its current direction, and the current force.
_MAGNITUDES = 25
_LOW, _HIGH = 0.1, 5.0
_DIRECTIONS = np.linspace(-0.4, 0.4, 3)
_LOCAL = 9
_LOCAL_SPAN = 0.25
_LOCAL_DIRECTIONS = np.linspace(-0.2, 0.2, 5)
#: Gauss-Seidel sweeps over the packing.
DEFAULT_SWEEPS = 3


def _disk_zones(img, center, radius, angles, *, m_per_px, mask, blur, max_pixels,
                contact_width):
    """(D, S, obs, zones) of one disk's grid (:func:`contact_zones`)."""
    from .disk_fit import _crop_samples, _disk_crop, _stride

    stride = _stride(radius, mask, max_pixels)
    crop = _disk_crop(center, radius, angles, img.shape, m_per_px=m_per_px, mask=mask,
                      blur=blur, stride=stride, contact_width=contact_width)
    dx, dy, fitted, obs = _crop_samples(crop, img)
    zones = contact_zones(dx, dy, fitted, radius, angles, blur=crop.blur,
                          stride=crop.stride, grid=crop.shape)
    return crop.D, crop.S, obs, zones


def scan_packing(image: ArrayLike, centers: ArrayLike, radii: ArrayLike, contacts, fn: ArrayLike,
                 ft: ArrayLike, *, fsigma: float, m_per_px: float, field: str, blur: float,
                 gains: ArrayLike, offsets: ArrayLike, mask: float, max_pixels: int,
                 contact_width: float = 0.0, weights: ArrayLike | None = None,
                 sweeps: int | None = None, upper: ArrayLike | None = None,
                 active: ArrayLike | None = None, stop=None) -> tuple[np.ndarray, np.ndarray]:
    """Every contact's force from the fringes near it on both its disks (module docstring).

    Parameters
    ----------
    image : (H, W) array_like
        The photoelastic channel, intensity in ``[0, 1]``.
    centers : (N, 2) array_like
        ``(row, col)`` [pixels].
    radii : (N,) array_like
        [pixels]
    contacts : ContactList
    fn, ft : (M,) array_like
        Start forces [N] (the per-disk fits merged per contact).
    fsigma, m_per_px, field, blur, mask, max_pixels, contact_width
        As :func:`forcetopo.photo.solve.disk_fit.fit_disk`.
    gains, offsets : (N,) array_like
        Each disk's intensity model.
    weights : (N,) array_like, optional
        Each disk's weight in the zone costs (its trust, :func:`forcetopo.photo.solve.packing_fit.
        _disk_trust`); default 1.
    sweeps : int, optional
        Gauss-Seidel sweeps over the contacts (default :data:`DEFAULT_SWEEPS`).
    upper : (M,) array_like, optional
        Largest force magnitude of each contact [N].
    active : (M,) array_like of bool, optional
        The contacts scanned (default all); the others are held.
    stop : callable, optional
        Checked before each contact; the scan ends when it returns True.

    Returns
    -------
    fn, ft : (M,) ndarray
        [N], not balanced.

    Notes
    -----
    Cost per sweep: for each contact and side ``O(P_k C)`` with ``P_k`` the zone's pixels
    (the box the blur reaches) and ``C = 25 * 3 + 9 * 5 + 1`` candidates: about a per-contact
    start (:func:`forcetopo.photo.solve.contact_start.contact_start`) per disk.
    """
    img = np.asarray(image, dtype=float)
    centers = np.asarray(centers, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).ravel()
    fn = np.array(fn, dtype=float)
    ft = np.array(ft, dtype=float)
    n, m = radii.size, contacts.m
    weights = np.ones(n) if weights is None else np.asarray(weights, dtype=float)
    gains = np.asarray(gains, dtype=float)
    offsets = np.asarray(offsets, dtype=float)
    upper = np.full(m, np.inf) if upper is None else np.asarray(upper, dtype=float)
    active = np.ones(m, dtype=bool) if active is None else np.asarray(active, dtype=bool)
    needed = np.zeros(n, dtype=bool)
    needed[contacts.i[active]] = True
    needed[contacts.j[active & (contacts.j >= 0)]] = True
    disks = []
    sides = [[] for _ in range(m)]  # (disk, position of the contact among its contacts)
    for k in range(n):
        idx, ang = contacts.of_disk(k)
        if idx.size < 2 or not needed[k]:
            disks.append(None)
            continue
        disks.append((idx, *_disk_zones(img, centers[k], radii[k], ang, m_per_px=m_per_px,
                                        mask=mask, blur=blur, max_pixels=max_pixels,
                                        contact_width=contact_width)))
        for pos, c in enumerate(idx):
            if disks[k][4][pos] is not None:
                sides[c].append((k, pos))
    positive = fn[fn > 0]
    if positive.size == 0 or m == 0:
        return fn, ft
    mean = float(np.mean(np.hypot(fn, ft)[fn > 0]))
    coarse = mean * np.geomspace(_LOW, _HIGH, _MAGNITUDES)
    visit = np.flatnonzero(active)
    for _ in range(DEFAULT_SWEEPS if sweeps is None else int(sweeps)):
        for c in visit:
            if not sides[c] or (stop is not None and stop()):
                continue
            now, phi = math.hypot(fn[c], ft[c]), math.atan2(ft[c], fn[c])
            mags = coarse[coarse <= upper[c]]
            local = now * np.geomspace(1 - _LOCAL_SPAN, 1 + _LOCAL_SPAN, _LOCAL)
            local = local[(local > 0) & (local <= upper[c])]
            dirs = phi + _LOCAL_DIRECTIONS
            fn_c = np.concatenate([(mags[:, None] * np.cos(_DIRECTIONS)).ravel(),
                                   (local[:, None] * np.cos(dirs)).ravel(), [fn[c]]])
            ft_c = np.concatenate([(mags[:, None] * np.sin(_DIRECTIONS)).ravel(),
                                   (local[:, None] * np.sin(dirs)).ravel(), [ft[c]]])
            keep = fn_c >= 0
            fn_c, ft_c = fn_c[keep], ft_c[keep]
            # only the minimum of the sides' summed costs is sought: the last candidate's
            # sum is a bound, and each side's costs stop where they pass it (the same
            # minimum, to the last bit, as the full sums)
            funcs = []
            for k, pos in sides[c]:
                idx, D, S, obs, zones = disks[k]
                p = np.concatenate([fn[idx], ft[idx]])
                funcs.append((zone_cost_function(zones[pos], D, S, obs, p, pos,
                                                 fsigma=fsigma, field=field,
                                                 gain=float(gains[k]),
                                                 offset=float(offsets[k])), weights[k]))
            bound = 0.0
            for f, w in funcs:
                bound += w * f(fn_c[-1:], ft_c[-1:])[0]
            cost = np.zeros(fn_c.size)
            for n_side, (f, w) in enumerate(funcs):
                cost = f(fn_c, ft_c, prior=cost, weight=w,
                         best=bound if math.isfinite(bound) else math.inf,
                         final=n_side == len(funcs) - 1)
            best = int(np.argmin(cost))
            fn[c], ft[c] = fn_c[best], ft_c[best]
    return fn, ft
