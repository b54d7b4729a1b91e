"""The tangential forces of the wall contacts the photo does not show: a least-friction prior.

A boundary contact (a wall, or the edge of a blanked region) whose neighbourhood on the disk
lies behind the box's frame or beyond the photo is seen by no pixel: its normal force is held
by the disk's balance, but its tangential force (friction against the wall) is free to trade
with the disk's other forces, and with the forces of the wall across the packing, at no cost
in the residual. Such a contact gets a row ``w * h * ft / (fsigma R)`` in the joint fit
(:func:`forcetopo.photo.solve.packing_fit.solve_packing`, ``hidden_friction=``), with ``h``
the fraction of its neighbourhood the photo does not show (:func:`hidden_fraction`): the
least tangential force the balance allows where the pixels say nothing, and no prior where
they see the contact. See ``docs/solve.md``, *The walls' friction where the photo shows no
fringe*.
"""

from __future__ import annotations

import math

import numpy as np

from .disk_fit import ContactList

__all__ = ["HIDDEN_REACH", "hidden_fraction", "friction_rows"]

#: The neighbourhood of a contact whose pixels tell its tangential force: within this
#: fraction of the disk's radius of the contact point (the fringes of a contact's
#: tangential force lean within about half a radius of it).
HIDDEN_REACH = 0.4


def hidden_fraction(image: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                    contacts: ContactList, *, mask: float, reach: float = HIDDEN_REACH
                    ) -> np.ndarray:
    """The fraction of each boundary contact's neighbourhood the photo does not show.

    Parameters
    ----------
    image : (H, W) array
        Photoelastic channel, NaN where hidden (behind a frame, beyond a wall).
    centers : (N, 2) array
        ``(row, col)`` [pixels].
    radii : (N,) array
        [pixels]
    contacts : ContactList
        Boundary contacts have ``j < 0``.
    mask : float
        Fitted fraction of each radius: the disk's pixels the fit reads.
    reach : float
        The neighbourhood: within ``reach`` radii of the contact point.

    Returns
    -------
    (M,) array
        For each boundary contact, the fraction (0 to 1) of the disk's fitted pixels within
        ``reach`` of its contact point that are NaN or outside the photo (1 if there are
        none); 0 for the contacts between two disks.
    """
    h, w = image.shape
    out = np.zeros(contacts.m)
    for c in np.flatnonzero(np.asarray(contacts.j) < 0):
        k = int(contacts.i[c])
        r, a = float(radii[k]), float(contacts.angle[c])
        py, px = centers[k, 0] + r * math.sin(a), centers[k, 1] + r * math.cos(a)
        span = int(math.ceil(reach * r)) + 1
        ys, xs = np.mgrid[int(py) - span:int(py) + span + 1, int(px) - span:int(px) + span + 1]
        near = (((ys - py) ** 2 + (xs - px) ** 2 <= (reach * r) ** 2)
                & ((ys - centers[k, 0]) ** 2 + (xs - centers[k, 1]) ** 2 <= (mask * r) ** 2))
        if not near.any():
            out[c] = 1.0
            continue
        ys, xs = ys[near], xs[near]
        inside = (ys >= 0) & (ys < h) & (xs >= 0) & (xs < w)
        seen = np.zeros(ys.size, dtype=bool)
        seen[inside] = np.isfinite(image[ys[inside], xs[inside]])
        out[c] = 1.0 - float(seen.mean())
    return out


def friction_rows(hidden: np.ndarray, m: int, weight: float):
    """Sparse ``(B, 2M)`` rows ``weight * h_c * ft_c`` over ``x = (fn..., ft...)`` of the
    contacts with ``h_c = hidden[c] > 0`` (right-hand side zero), in the units of ``x``.

    Parameters
    ----------
    hidden : (M,) array
        :func:`hidden_fraction`.
    m : int
        Number of contacts.
    weight : float
        Against one of a disk's balance rows (``>= 0``).

    Returns
    -------
    scipy.sparse.csr_matrix
    """
    from scipy import sparse

    c = np.flatnonzero(np.asarray(hidden) > 0) if weight > 0 else np.zeros(0, dtype=np.int64)
    return sparse.csr_matrix((weight * np.asarray(hidden, dtype=float)[c],
                              (np.arange(c.size), m + c)), shape=(c.size, 2 * m))
