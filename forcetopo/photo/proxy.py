"""Force-proxy images of photoelastic photos.

Force proxies (``docs/raster.md``):

- ``intensity`` — the chosen channel itself, in ``[0, 1]`` (dark field: brighter = more force).
- ``g2`` — the squared intensity gradient ``G^2`` [intensity**2 / pixel**2], from neighbour
  differences in four directions, smoothed with a Gaussian. It grows with the local fringe
  density, hence with the force on a disk, in light field as in dark field.
- ``g2-disks`` — the per-disk ``G^2`` of :func:`forcetopo.photo.disk_g2` (blurred, clipped at
  the unloaded level, averaged over the disk interior; ``docs/photoelastic.md``), disks from a
  centres CSV or from :func:`forcetopo.photo.detect_disks`, then painted like a simulated
  snapshot (:func:`forcetopo.raster.paint_disks`).

All are normalized by their mean over the particle pixels (over the disks for ``g2-disks``),
as ``F / <F>`` is for simulations, so that a threshold means the same thing for both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .. import defaults
from ..errors import InputError
from .._validation import check_choice, image_2d
from ..raster.disks import contact_pairs, normalized, paint_disks
from .g2 import FIELDS, DEFAULT_G2_BLUR, DEFAULT_G2_CLIP, disk_g2, photo_field
from .gradient import (
    DEFAULT_INTERIOR,
    DEFAULT_SMOOTH,
    _validate_pixel_disks,
    disk_means,
    gradient_squared,
)

__all__ = ["PROXIES", "DEFAULT_CONTACT_TOLERANCE", "PhotoForceImage", "photo_force_image"]

#: Force proxies of :func:`photo_force_image`.
PROXIES = defaults.PHOTO_MODES

#: Detected disks whose edges are closer than this fraction of the mean radius are taken to
#: be in contact (Hough radii of touching photoelastic disks come out a few per cent short;
#: on PeGS2 Step09-0001 the 52 reference contacts have gaps of 2-9 pixels at r = 50-74).
DEFAULT_CONTACT_TOLERANCE = defaults.CONTACT_TOLERANCE


@dataclass(frozen=True)
class PhotoForceImage:
    """A force-proxy image of a photo.

    Attributes
    ----------
    image : (H, W) ndarray of float64
        The proxy divided by ``normalization``; 0 off the disks when disks are known (always
        for ``g2-disks``).
    mask : (H, W) ndarray of bool
        Particle pixels: the painted disks if disks are known, else every pixel.
    mode : str
        One of :data:`PROXIES`.
    normalization : float
        What the proxy was divided by (its mean over particle pixels or disks, or 1).
    centers, radii : ndarray or None
        Disks used, ``(row, col)`` and radius [pixels].
    disk_values : (N,) ndarray of float64 or None
        Normalized per-disk value (``g2-disks``: ``f_bar``, the value painted) or mean of the
        proxy over each disk.
    contacts : (M, 2) ndarray of int64 or None
        Disk pairs joined in a ``g2-disks`` image.
    raw_disk_values : (N,) ndarray of float64 or None
        ``g2-disks``: the per-disk ``G^2`` before normalization (:func:`disk_g2`: mean
        [intensity**2 / pixel**2] or sum [intensity**2]; 0 for a disk with no pixel in the
        image), so ``disk_values = raw_disk_values / normalization``.
    field : str or None
        ``g2-disks``: ``"dark"`` or ``"light"``, the illumination used for clipping.
    """

    image: np.ndarray
    mask: np.ndarray
    mode: str
    normalization: float
    centers: np.ndarray | None = None
    radii: np.ndarray | None = None
    disk_values: np.ndarray | None = None
    contacts: np.ndarray | None = None
    raw_disk_values: np.ndarray | None = None
    field: str | None = None


def photo_force_image(intensity: ArrayLike, *, mode: str = defaults.ANALYZE_MODE,
                      centers: ArrayLike | None = None, radii: ArrayLike | None = None,
                      normalize: str = "mean", smooth: float = DEFAULT_SMOOTH,
                      interior: float = DEFAULT_INTERIOR,
                      contact_tolerance: float = DEFAULT_CONTACT_TOLERANCE,
                      statistic: str = "mean", blur: float | None = None,
                      clip: float | None = None, field: str = "auto") -> PhotoForceImage:
    """Force-proxy image of a photoelastic photo.

    Parameters
    ----------
    intensity : (H, W) array_like of float
        The photoelastic channel (:func:`select_channel`) [intensity].
    mode : {"intensity", "g2", "g2-disks"}
        Proxy; ``g2-disks`` needs ``centers`` and ``radii``.
    centers : (N, 2) array_like of float, optional
        Disk centres ``(row, col)`` [pixels] (:func:`read_centers`, :func:`detect_disks`).
    radii : (N,) array_like of float, optional
        [pixels]
    normalize : {"mean", "none"}
        ``mean`` divides by the mean over particle pixels (the painted disks if given, else
        the whole image), or for ``g2-disks`` by the mean over the disks. With disks given,
        the pixels off the particles are set to 0 (background) in every mode.
    smooth : float
        ``g2``: see :func:`gradient_squared` (not used by ``g2-disks``, whose per-disk mean
        needs no smoothing after differencing).
    interior : float
        See :func:`disk_means`.
    contact_tolerance : float
        ``g2-disks``: disks whose edges are within ``contact_tolerance * mean radius`` touch.
    statistic : {"mean", "sum"}
        ``g2-disks``: per-disk mean or sum of ``G^2`` (:func:`disk_g2`).
    blur, clip : float, optional
        ``g2-disks``: see :func:`disk_g2` (defaults :data:`DEFAULT_G2_BLUR`,
        :data:`DEFAULT_G2_CLIP`).
    field : {"auto", "dark", "light"}
        ``g2-disks``: the photo's illumination (:func:`photo_field` for ``auto``).

    Returns
    -------
    PhotoForceImage
    """
    check_choice("mode", mode, PROXIES)
    intensity = image_2d("intensity", intensity)
    if (centers is None) != (radii is None):
        raise InputError("give both centers and radii, or neither")
    shape = intensity.shape
    disk_mask = None
    pairs = None
    if centers is not None:
        centers, radii = _validate_pixel_disks(centers, radii)
        if not (math.isfinite(contact_tolerance) and contact_tolerance >= 0):
            raise InputError(f"contact_tolerance must be >= 0, got {contact_tolerance}")
        tol = contact_tolerance * float(radii.mean()) if radii.size else 0.0
        pairs = contact_pairs(centers, radii, tolerance=tol)
        if mode != "g2-disks":
            _, disk_mask, _ = paint_disks(shape, centers, radii, np.ones(radii.shape[0]),
                                          contacts=pairs)
    if mode == "g2-disks":
        if centers is None:
            raise InputError("mode 'g2-disks' needs disks: give centers and radii")
        check_choice("field", field, FIELDS)
        blur = DEFAULT_G2_BLUR if blur is None else blur
        clip = DEFAULT_G2_CLIP if clip is None else clip
        if field == "auto":
            field = photo_field(intensity, centers, radii)
        raw = disk_g2(intensity, centers, radii, interior=interior, blur=blur, clip=clip,
                      field=field, statistic=statistic)
        raw = np.where(np.isfinite(raw), raw, 0.0)
        values, norm = normalized(raw, normalize, name="per-disk G^2")
        image, mask, pairs = paint_disks(shape, centers, radii, values, contacts=pairs)
        return PhotoForceImage(image=image, mask=mask, mode=mode, normalization=norm,
                               centers=centers, radii=radii, disk_values=values,
                               contacts=pairs, raw_disk_values=raw, field=field)
    proxy = intensity.copy() if mode == "intensity" else gradient_squared(intensity,
                                                                          smooth=smooth)
    mask = disk_mask if disk_mask is not None else np.ones(shape, dtype=bool)
    if disk_mask is not None:
        proxy[~disk_mask] = 0.0  # off the particles is background, as in a painted image
    image, norm = normalized(proxy, normalize, over=mask, name=f"the {mode} proxy")
    per_disk = None
    if centers is not None:
        per_disk = disk_means(image, centers, radii, interior=interior)
    return PhotoForceImage(image=image, mask=mask, mode=mode, normalization=norm,
                           centers=centers, radii=radii, disk_values=per_disk,
                           contacts=pairs)

