"""The optics a photo's fringes show: the contacts' half-width and the fringes' blur,
estimated from the photo's own loaded disks (``SolveOptions.contact_width="auto"``,
``blur="auto"``).

Real contacts flatten and spread their load over an arc of the rim; near the contact the
fringes are then those of a distributed load (one broad lobe) rather than the Flamant rings
of a point (``docs/solve.md``, *The model*). How wide the arcs are depends on the material,
the loads and the disks' edges, none of which a photo states; and the fringes, formed
through the disk's thickness, can be smoother than its silhouette's edge, on which the blur
is first measured (:mod:`.edge_blur`). So both are measured on the fringes: the most
strongly fringed disks are fitted once, refitted from those loads at each trial value, and
the residuals summed over them on one fixed set of pixels per disk; the estimate is the
minimum of that profile (a parabola through the smallest value and its neighbours).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["WIDTHS", "BLUR_FACTORS", "MAX_PROFILE_DISKS", "MIN_PROFILE_R2", "OpticsProfile",
           "optics_profile", "contact_width_profile", "fringe_blur_profile"]

#: Trial contact half-widths [fraction of the radius].
WIDTHS = (0.0, 0.05, 0.1, 0.15, 0.2, 0.25)
#: Trial blurs of the fringes [multiples of the blur measured on the disks' edges].
BLUR_FACTORS = (1.0, 1.5, 2.0, 2.5, 3.0)
#: A profile is summed over at most this many disks (the most strongly fringed) ...
MAX_PROFILE_DISKS = 8
#: ... of those whose first fit explains at least this much of their photo (``R²``): where
#: a fit misplaces the fringes (a wrong fringe order, the multi-order disks of the Gsq
#: photos), any smoothing lowers the residual, so such disks would ask for a width and a
#: blur that make the photo's good fits worse (``docs/solve.md``) ...
MIN_PROFILE_R2 = 0.7
#: ... trying at most this many times ``MAX_PROFILE_DISKS`` disks, and with fewer than
#: ``MIN_PROFILE_DISKS`` of them nothing is estimated.
PROFILE_TRIES = 2
MIN_PROFILE_DISKS = 3


@dataclass(frozen=True)
class OpticsProfile:
    """The residual of a photo's most strongly fringed disks against one optics parameter.

    Attributes
    ----------
    values : (T,) ndarray
        The trial values (contact half-width [fraction of the radius] or blur [pixels]).
    ssr : (T,) ndarray
        Sum over the disks of the squared residuals at each value [intensity²], on the
        same pixels for every value.
    disks : (D,) ndarray of int
        The disks used (rows of the disks table).
    best : float
        The estimate: the minimum of a parabola through the smallest ``ssr`` and its
        neighbours, within ``[values[0], values[-1]]`` (nan with fewer than
        :data:`MIN_PROFILE_DISKS` disks).
    """

    values: np.ndarray
    ssr: np.ndarray
    disks: np.ndarray
    best: float


def _fringe_signal(image, center, radius):
    """Variance of the photo within 0.8 of a disk's radius [intensity²] (its fringes'
    strength: an unloaded disk shows little but its mottle)."""
    r = float(radius)
    r0, r1 = max(int(center[0] - r), 0), min(int(center[0] + r) + 1, image.shape[0])
    c0, c1 = max(int(center[1] - r), 0), min(int(center[1] + r) + 1, image.shape[1])
    rows, cols = np.mgrid[r0:r1, c0:c1]
    inside = (rows - center[0]) ** 2 + (cols - center[1]) ** 2 <= (0.8 * r) ** 2
    values = image[r0:r1, c0:c1][inside]
    return float(np.var(values)) if values.size > 8 else 0.0


def _minimum(values, ssr):
    """The minimum of the parabola through the smallest ``ssr`` and its neighbours (the
    smallest sample itself at an end of the range or for a flat or concave triple)."""
    k = int(np.argmin(ssr))
    if k == 0 or k == values.size - 1:
        return float(values[k])
    x, y = values[k - 1:k + 2], ssr[k - 1:k + 2]
    a, b, _ = np.polyfit(x, y, 2)
    if not a > 0:
        return float(values[k])
    return float(np.clip(-b / (2 * a), x[0], x[2]))


def optics_profile(image: np.ndarray, centers: np.ndarray, radii: np.ndarray, contacts,
                   name: str, values, *, max_disks: int = MAX_PROFILE_DISKS,
                   **options) -> OpticsProfile:
    """The residual of the most strongly fringed disks as a function of one fit option.

    Parameters
    ----------
    image : (H, W) ndarray of float
        The photoelastic channel [intensity in ``[0, 1]``].
    centers : (N, 2) ndarray of float
        ``(row, col)`` 0-based [pixels].
    radii : (N,) ndarray of float
        [pixels]
    contacts : ContactList
    name : {"contact_width", "blur", "fringe_decay"}
        The option profiled.
    values : sequence of float
        Its trial values, increasing.
    max_disks : int
        Disks used: of those with two to six contacts, in order of the variance of the
        photo within 0.8 of their radius (the strongest fringes first), the first
        ``max_disks`` whose first fit reaches an ``R²`` of :data:`MIN_PROFILE_R2`
        (at most ``PROFILE_TRIES * max_disks`` tried).
    **options
        The other options of :func:`forcetopo.photo.solve.disk_fit.fit_disk`: ``fsigma``,
        ``m_per_px`` (required), ``field``, ``blur``, ``mask``, ``fit_gain``,
        ``fit_background``, ``max_pixels``, ``contact_width``, ``fringe_decay``, ``mu``.

    Returns
    -------
    OpticsProfile

    Notes
    -----
    Each disk is fitted with the default search at ``values[0]`` and refitted from those
    loads (and background) at every other value, without a new search; its residual is
    taken on the same pixels for all (the exclusions near the contacts of the first fit's
    loads at the largest blur tried). A refit can only stay near the first fit's minimum,
    so a value beats ``values[0]`` only where the photo prefers it. Cost: about
    ``len(values)`` disk fits per disk used.
    """
    from .disk_fit import (
        DEFAULT_MASK,
        DEFAULT_MAX_DISK_PIXELS,
        _disk_pixels,
        _exclusion,
        _sq_residuals,
        _stride,
        fit_disk,
    )

    image = np.asarray(image, dtype=float)
    centers = np.asarray(centers, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).ravel()
    values = np.asarray(values, dtype=float)
    options = dict(dict(blur=0.0, mask=DEFAULT_MASK, max_pixels=DEFAULT_MAX_DISK_PIXELS,
                        contact_width=0.0, fringe_decay=0.0, field="dark"), **options)
    zs = np.array([contacts.of_disk(k)[0].size for k in range(radii.size)], dtype=int)
    usable = np.flatnonzero((zs >= 2) & (zs <= 6))
    signal = np.array([_fringe_signal(image, centers[k], radii[k]) for k in usable])
    disks = usable[np.argsort(-signal, kind="stable")[:PROFILE_TRIES * max_disks]]
    trials = [dict(options, **{name: float(v)}) for v in values]
    mask, max_pixels = options["mask"], options["max_pixels"]
    fsigma, m_per_px = options["fsigma"], options["m_per_px"]
    largest_blur = max(t["blur"] for t in trials)
    ssr = np.zeros(values.size)
    used = []
    for k in disks:
        if len(used) == max_disks:
            break
        c, r = centers[k], float(radii[k])
        angles = contacts.of_disk(int(k))[1]
        first = fit_disk(image, c, r, angles, **trials[0])
        if first.flag or not first.r2 >= MIN_PROFILE_R2:
            continue
        loads = 1.25 * np.hypot(first.fn, first.ft) / (fsigma * m_per_px)
        exclude = _exclusion(loads, _stride(r, mask, max_pixels), largest_blur, r)
        row = []
        for t, o in enumerate(trials):
            fit = first if t == 0 else fit_disk(
                image, c, r, angles, starts=0, start=np.stack([first.fn, first.ft]),
                background=first.background, start_scan=False, **o)
            px = _disk_pixels(image, c, r, angles, m_per_px=m_per_px, mask=mask,
                              blur=o["blur"], max_pixels=max_pixels, exclude=exclude,
                              contact_width=o["contact_width"],
                              fringe_decay=o["fringe_decay"], background=fit.background)
            row.append(_sq_residuals(px, np.concatenate([fit.fn, fit.ft]), fsigma,
                                     o["field"], fit.gain, fit.offset))
        ssr += np.array(row)
        used.append(int(k))
    best = _minimum(values, ssr) if len(used) >= MIN_PROFILE_DISKS else math.nan
    return OpticsProfile(values, ssr, np.array(used, dtype=int), best)


def contact_width_profile(image: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                          contacts, *, widths=WIDTHS, **options) -> OpticsProfile:
    """The photo's contact half-width: the residual profile over trial widths.

    Parameters
    ----------
    image, centers, radii, contacts
        As :func:`optics_profile`.
    widths : sequence of float
        Trial half-widths [fraction of the radius], increasing (default :data:`WIDTHS`).
    **options
        The other fit options (:func:`optics_profile`), e.g. ``fsigma``, ``m_per_px``,
        ``blur``.

    Returns
    -------
    OpticsProfile
        ``best`` is the contact half-width [fraction of the radius].
    """
    return optics_profile(image, centers, radii, contacts, "contact_width", widths,
                          **options)


def fringe_blur_profile(image: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                        contacts, *, edge_blur: float, factors=BLUR_FACTORS,
                        **options) -> OpticsProfile:
    """The blur the photo's fringes show: the residual profile over multiples of the blur
    measured on the disks' edges.

    Parameters
    ----------
    image, centers, radii, contacts
        As :func:`optics_profile`.
    edge_blur : float
        The blur measured on the disks' edges [pixels]
        (:func:`forcetopo.photo.solve.edge_blur.edge_blur`).
    factors : sequence of float
        Trial blurs as multiples of ``edge_blur``, increasing (default
        :data:`BLUR_FACTORS`).
    **options
        The other fit options (:func:`optics_profile`), e.g. ``fsigma``, ``m_per_px``,
        ``contact_width``.

    Returns
    -------
    OpticsProfile
        ``best`` is the fringes' blur [pixels].
    """
    values = float(edge_blur) * np.asarray(factors, dtype=float)
    return optics_profile(image, centers, radii, contacts, "blur", values, **options)
