"""Per-disk ``G^2`` force proxy of photoelastic photos (``docs/photoelastic.md``).

For each disk, ``G^2`` is the squared intensity gradient from neighbour differences
(:func:`forcetopo.photo.gradient_squared`) averaged over the disk interior, after three steps
that remove what is not force:

1. a Gaussian blur of the intensity before differencing (``blur``), which takes out the pixel
   noise and JPEG block texture whose gradient would otherwise add to every disk;
2. clipping on the unloaded side (``clip``): stress moves the photoelastic intensity away from
   its unloaded level, darker in a light-field photo (``I = I_0 cos^2(delta/2)``, background
   bright) and brighter in a dark-field one (``I = I_0 sin^2(delta/2)``, background dark).
   Intensity on the other side of the unloaded level is surface texture and uneven lighting,
   so it is clipped at the level, estimated as a quantile (default the median) of all
   disk-interior pixels;
3. a rim mask (``interior``): only the pixels within ``interior * r`` of the centre count, as
   the disk's edge against the background has a gradient that says nothing about force; and
   never closer to the edge than ``3 * blur`` (:func:`averaging_radii`), so that the blur
   does not carry the edge's gradient into the averaged interior.

Disk coordinates are pixels, centres continuous ``(row, col)``, pixel centres at integers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .. import defaults
from ..errors import InputError
from .._validation import check_choice, check_fraction, check_pixels, image_2d
from .gradient import DEFAULT_INTERIOR, _validate_pixel_disks, disk_means, gradient_squared

__all__ = [
    "FIELDS",
    "DEFAULT_G2_BLUR",
    "DEFAULT_G2_CLIP",
    "RIM_BLUR_REACH",
    "averaging_radii",
    "disk_interior_mask",
    "photo_field",
    "field_evidence",
    "FieldEvidence",
    "FIELD_MARGIN",
    "clip_unloaded",
    "disk_g2",
]

#: Illumination of a photo: ``dark`` field (crossed polarizers: background and unloaded disks
#: dark, fringes bright; PeGS), ``light`` field (parallel polarizers: background bright,
#: fringes dark; Gsq_Method), or ``auto`` (:func:`photo_field` decides).
FIELDS = defaults.FIELDS

#: Standard deviation of the Gaussian blur of the intensity before differencing [pixels].
DEFAULT_G2_BLUR = defaults.G2_BLUR

#: Quantile of the disk-interior intensity taken as the unloaded level (``1`` for no
#: clipping): light field clips above the ``clip`` quantile, dark field below the
#: ``1 - clip`` quantile.
DEFAULT_G2_CLIP = defaults.G2_CLIP

#: The averaged interior stays this many blur standard deviations inside the disk edge (the
#: blurred edge's gradient has decayed to ``exp(-9/2) = 1 %`` there).
RIM_BLUR_REACH = 3.0

#: The background ring of :func:`photo_field` reaches out to this multiple of each radius.
_RING = 1.3


def _disks(centers, radii):
    return _validate_pixel_disks(centers, radii)


def _fill_disks(mask, centers, radii, value):
    """Set the pixels whose centre lies within ``radii`` of ``centers`` to ``value``."""
    height, width = mask.shape
    for (cr, cc), r in zip(centers, radii):
        r0, r1 = max(int(math.ceil(cr - r)), 0), min(int(math.floor(cr + r)), height - 1)
        c0, c1 = max(int(math.ceil(cc - r)), 0), min(int(math.floor(cc + r)), width - 1)
        if r0 > r1 or c0 > c1:
            continue
        rows = np.arange(r0, r1 + 1)[:, None] - cr
        cols = np.arange(c0, c1 + 1)[None, :] - cc
        inside = rows * rows + cols * cols <= r * r
        mask[r0:r1 + 1, c0:c1 + 1][inside] = value
    return mask


def averaging_radii(radii: ArrayLike, *, interior: float = DEFAULT_INTERIOR,
                    blur: float = DEFAULT_G2_BLUR) -> np.ndarray:
    """Radii over which :func:`disk_g2` averages: ``min(interior * r, r - 3 blur)``, but at
    least ``interior * r / 2`` (a blur too wide for the disks cannot empty them).

    Parameters
    ----------
    radii : (N,) array_like of float
        [pixels]
    interior : float, optional
        In ``(0, 1]``.
    blur : float, optional
        Gaussian blur before differencing [pixels].

    Returns
    -------
    (N,) ndarray of float64
        [pixels]
    """
    check_fraction("interior", interior)
    radii = np.asarray(radii, dtype=np.float64)
    inner = np.minimum(interior * radii, radii - RIM_BLUR_REACH * blur)
    return np.maximum(inner, 0.5 * interior * radii)


def disk_interior_mask(shape: tuple[int, int], centers: ArrayLike, radii: ArrayLike, *,
                       interior: float = DEFAULT_INTERIOR) -> np.ndarray:
    """Pixels whose centre lies within ``interior * r`` of some disk's centre.

    Parameters
    ----------
    shape : (H, W)
    centers : (N, 2) array_like of float
        ``(row, col)`` [pixels].
    radii : (N,) array_like of float
        [pixels]
    interior : float, optional
        In ``(0, 1]``.

    Returns
    -------
    (H, W) ndarray of bool
    """
    check_fraction("interior", interior)
    centers, radii = _disks(centers, radii)
    return _fill_disks(np.zeros(shape, dtype=bool), centers, radii * interior, True)


@dataclass(frozen=True)
class FieldEvidence:
    """Why :func:`photo_field` chose its field.

    Attributes
    ----------
    field : {"dark", "light"}
    background : float
        Median intensity of the background next to the disks (NaN if there is none).
    disks : float
        Median intensity of the disk interiors.
    brighter, darker : float
        Fractions of the disk-interior pixels brighter / darker than the background by more
        than :data:`FIELD_MARGIN`.
    reason : str
        ``"disks brighter"``, ``"disks darker"``, ``"background level"`` (disks and
        background alike: unloaded) or ``"no background"``.
    """

    field: str
    background: float
    disks: float
    brighter: float
    darker: float
    reason: str

    def describe(self) -> str:
        """``light (auto: background 0.83 > disks 0.41)`` and the like, for a summary line."""
        if self.reason == "no background":
            return f"{self.field} (auto: no background beside the disks)"
        if self.reason == "background level":
            side = ">" if self.field == "light" else "<"
            return (f"{self.field} (auto: disks like the background {self.background:.2f}, "
                    f"{side} 0.5)")
        side = ">" if self.background > self.disks else "<"
        if self.background == self.disks:
            side = "="
        return (f"{self.field} (auto: background {self.background:.2f} {side} disks "
                f"{self.disks:.2f}; {100 * self.brighter:.0f} % of disk pixels brighter, "
                f"{100 * self.darker:.0f} % darker)")


#: Disk pixels count as brighter or darker than the background beyond this [intensity, 0-1].
FIELD_MARGIN = 0.05


def field_evidence(intensity: ArrayLike, centers: ArrayLike, radii: ArrayLike
                   ) -> FieldEvidence:
    """The field of a photo and the numbers it was decided on (:func:`photo_field`).

    Between polarizers the background shows what unloaded material shows: bright in a light
    field, black in a dark one. Stress moves the disks' intensity away from that level, up
    (dark field) or down (light field), whatever the load. So the disk-interior pixels
    (``0.9 r``) are compared with the median of the background next to the disks (rings from
    ``1.05 r + 1`` to ``1.3 r`` pixels that lie in no disk): if clearly more are brighter than
    darker (by :data:`FIELD_MARGIN`), dark field; if more are darker, light field. When the
    two fractions are within 5 % of each other (unloaded disks, or disks that match the
    background), the background's own level decides: light above 0.5. With no background
    pixels (disks filling the frame): dark.

    Parameters
    ----------
    intensity : (H, W) array_like of float
        [intensity, 0-1]
    centers : (N, 2) array_like of float
        ``(row, col)`` [pixels].
    radii : (N,) array_like of float
        [pixels]

    Returns
    -------
    FieldEvidence
    """
    image = image_2d("intensity", intensity)
    centers, radii = _disks(centers, radii)
    ring = _fill_disks(np.zeros(image.shape, dtype=bool), centers, radii * _RING, True)
    ring = _fill_disks(ring, centers, radii * 1.05 + 1.0, False)
    inside = disk_interior_mask(image.shape, centers, radii)
    if not inside.any():
        return FieldEvidence("dark", float("nan"), float("nan"), 0.0, 0.0, "no background")
    disks = image[inside]
    disk_median = float(np.median(disks))
    if ring.sum() < 20:
        return FieldEvidence("dark", float("nan"), disk_median, 0.0, 0.0, "no background")
    background = float(np.median(image[ring]))
    brighter = float(np.mean(disks > background + FIELD_MARGIN))
    darker = float(np.mean(disks < background - FIELD_MARGIN))
    if abs(brighter - darker) > 0.05:
        field = "dark" if brighter > darker else "light"
        reason = "disks brighter" if brighter > darker else "disks darker"
    else:
        field = "light" if background > 0.5 else "dark"
        reason = "background level"
    return FieldEvidence(field, background, disk_median, brighter, darker, reason)


def photo_field(intensity: ArrayLike, centers: ArrayLike, radii: ArrayLike) -> str:
    """``"light"`` or ``"dark"``: the illumination of a photo, from its disks and the
    background next to them (:func:`field_evidence`, which also says why).

    Parameters
    ----------
    intensity : (H, W) array_like of float
    centers : (N, 2) array_like of float
        ``(row, col)`` [pixels].
    radii : (N,) array_like of float
        [pixels]

    Returns
    -------
    {"dark", "light"}
    """
    return field_evidence(intensity, centers, radii).field


def clip_unloaded(intensity: ArrayLike, mask: ArrayLike, *, field: str,
                  clip: float = DEFAULT_G2_CLIP) -> tuple[np.ndarray, float]:
    """Clip the intensity at its unloaded level, on the side stress never reaches.

    Parameters
    ----------
    intensity : (H, W) array_like of float
        [intensity]
    mask : (H, W) array_like of bool
        Pixels whose intensity distribution gives the level (the disk interiors).
    field : {"dark", "light"}
        Light field clips from above at the ``clip`` quantile; dark field from below at the
        ``1 - clip`` quantile.
    clip : float, optional
        In ``(0, 1]``; 1 leaves the image as it is.

    Returns
    -------
    clipped : (H, W) ndarray of float64
    level : float
        The intensity clipped at (NaN when nothing is clipped).
    """
    check_choice("field", field, ("dark", "light"))
    check_fraction("clip", clip, what="a quantile ")
    image = np.asarray(intensity, dtype=np.float64)
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != image.shape:
        raise InputError(f"mask shape {mask.shape} differs from the image's {image.shape}")
    out = image.copy()
    return out, _clip_in_place(out, mask, field, clip)


def _clip_in_place(image, mask, field, clip):
    """The body of :func:`clip_unloaded`, overwriting ``image``; returns the level."""
    if clip == 1 or not mask.any():
        return float("nan")
    if field == "light":
        level = float(np.quantile(image[mask], clip))
        np.minimum(image, level, out=image)
    else:
        level = float(np.quantile(image[mask], 1.0 - clip))
        np.maximum(image, level, out=image)
    return level


def disk_g2(intensity: ArrayLike, centers: ArrayLike, radii: ArrayLike, *,
            interior: float = DEFAULT_INTERIOR, blur: float = DEFAULT_G2_BLUR,
            clip: float = DEFAULT_G2_CLIP, field: str = defaults.FIELD,
            statistic: str = defaults.STATISTIC) -> np.ndarray:
    """Per-disk ``G^2`` force proxy.

    Parameters
    ----------
    intensity : (H, W) array_like of float
        Photoelastic channel (:func:`forcetopo.photo.select_channel`) [intensity, 0-1].
    centers : (N, 2) array_like of float
        ``(row, col)`` [pixels].
    radii : (N,) array_like of float
        [pixels]
    interior : float, optional
        Average over the pixels within ``interior * r`` of each centre (rim masked), and at
        least ``3 blur`` inside the edge (:func:`averaging_radii`).
    blur : float, optional
        Gaussian blur of the intensity before differencing [pixels]; 0 for none.
    clip : float, optional
        Quantile of the disk-interior intensity taken as the unloaded level
        (:func:`clip_unloaded`); 1 for no clipping.
    field : {"auto", "dark", "light"}, optional
        Which side is unloaded; ``auto`` asks :func:`photo_field`.
    statistic : {"mean", "sum"}, optional
        ``mean`` (default): ``G^2`` per unit area [intensity**2 / pixel**2], a fringe density
        independent of disk size. ``sum``: the total over the interior [intensity**2], like
        PeGS's ``particle.g2``.

    Returns
    -------
    (N,) ndarray of float64
        Not normalized; NaN for a disk with no pixel inside the image.

    Notes
    -----
    ``G^2`` per pixel is :func:`forcetopo.photo.gradient_squared` with ``smooth=0``: the
    squared centred differences along both axes and both diagonals, each orthogonal pair an
    estimate of ``|grad I|^2``, averaged (Howell, Behringer and Veje, PRL 82, 5241 (1999);
    Daniels, Kollmer and Puckett, Rev. Sci. Instrum. 88, 051808 (2017)). For a linear or
    quadratic intensity it equals ``|grad I|^2`` exactly.
    """
    from scipy import ndimage

    check_choice("field", field, FIELDS)
    check_pixels("blur", blur)
    check_fraction("clip", clip, what="a quantile ")
    image = image_2d("intensity", intensity)
    centers, radii = _disks(centers, radii)
    inner = averaging_radii(radii, interior=interior, blur=blur)
    if field == "auto" and clip < 1:
        field = photo_field(image, centers, radii)
    if blur > 0:
        image = ndimage.gaussian_filter(image, blur, mode="nearest")  # a new array
    if clip < 1:
        mask = disk_interior_mask(image.shape, centers, inner, interior=1.0)
        if blur == 0:
            image = image.copy()  # the caller's array is not ours to clip
        _clip_in_place(image, mask, field, clip)
        del mask
    return _crop_means(image, centers, inner, statistic)


def _crop_means(image, centers, inner, statistic):
    """:func:`disk_means` of ``gradient_squared(image, smooth=0)`` over ``inner``, computed
    disk by disk on a crop with a one-pixel margin (the same numbers as on the whole image,
    whose edge pixels are the crops' edges too, without a full-size G^2 and its scratch
    arrays: about 500 MB less on a 21-megapixel photo)."""
    check_choice("statistic", statistic, defaults.STATISTICS)
    height, width = image.shape
    out = np.full(inner.shape[0], np.nan)
    for k in range(inner.shape[0]):
        (cr, cc), a = centers[k], inner[k]
        r0, r1 = max(int(math.floor(cr - a)) - 1, 0), min(int(math.ceil(cr + a)) + 2, height)
        c0, c1 = max(int(math.floor(cc - a)) - 1, 0), min(int(math.ceil(cc + a)) + 2, width)
        if r0 >= r1 or c0 >= c1:
            continue  # no pixel in the image: NaN
        g2 = gradient_squared(image[r0:r1, c0:c1], smooth=0.0)
        out[k] = disk_means(g2, [[cr - r0, cc - c0]], [a], interior=1.0,
                            statistic=statistic)[0]
    return out
