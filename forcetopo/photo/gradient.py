"""The squared intensity gradient ``G^2`` of a photo, and means of an image over disks.

Disk coordinates are pixels, centres continuous ``(row, col)``, pixel centres at integers.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .. import defaults
from ..raster.disks import pixel_disk_means
from .._validation import as_disks, check_choice, check_fraction, check_pixels, image_2d

__all__ = ["DEFAULT_INTERIOR", "DEFAULT_SMOOTH", "gradient_squared", "disk_means"]

#: Fraction of the radius over which ``G^2`` is averaged for a disk: the rim of a disk against
#: the background has a large gradient that says nothing about force, so it is left out.
DEFAULT_INTERIOR = defaults.INTERIOR

#: Standard deviation of the Gaussian that smooths ``G^2`` [pixels].
DEFAULT_SMOOTH = defaults.SMOOTH


def gradient_squared(intensity: ArrayLike, *, smooth: float = DEFAULT_SMOOTH) -> np.ndarray:
    """``G^2``: the squared intensity gradient from neighbour differences, smoothed.

    Parameters
    ----------
    intensity : (H, W) array_like of float
        Grey image [intensity].
    smooth : float, optional
        Standard deviation of the Gaussian applied to ``G^2`` [pixels]; 0 for none.

    Returns
    -------
    (H, W) ndarray of float64
        [intensity**2 / pixel**2]

    Notes
    -----
    With centred differences along the axes and the diagonals,
    ``G^2 = [((I_E - I_W) / 2)^2 + ((I_N - I_S) / 2)^2
    + ((I_NE - I_SW) / (2 sqrt 2))^2 + ((I_NW - I_SE) / (2 sqrt 2))^2] / 2``:
    each orthogonal pair of directions estimates ``|grad I|^2`` and the two estimates are
    averaged, which makes ``G^2`` nearly isotropic (Howell, Behringer and Veje, PRL 82, 5241
    (1999); Daniels, Kollmer and Puckett, Rev. Sci. Instrum. 88, 051808 (2017)). Edge pixels
    use the nearest pixel in place of the missing neighbour.
    """
    from scipy import ndimage

    image = image_2d("intensity", intensity)
    check_pixels("smooth", smooth)
    p = np.pad(image, 1, mode="edge")
    # Accumulate the four squared differences with one scratch array (memory: see docs).
    g2 = np.zeros(image.shape)
    tmp = np.empty(image.shape)
    for (a, b), weight in (
        (((slice(1, -1), slice(2, None)), (slice(1, -1), slice(None, -2))), 0.125),  # E - W
        (((slice(2, None), slice(1, -1)), (slice(None, -2), slice(1, -1))), 0.125),  # S - N
        (((slice(2, None), slice(2, None)), (slice(None, -2), slice(None, -2))), 0.0625),
        (((slice(2, None), slice(None, -2)), (slice(None, -2), slice(2, None))), 0.0625),
    ):
        np.subtract(p[a], p[b], out=tmp)
        np.multiply(tmp, tmp, out=tmp)
        tmp *= weight
        g2 += tmp
    del p, tmp
    if smooth > 0:
        ndimage.gaussian_filter(g2, smooth, mode="nearest", output=g2)
    return g2


def _validate_pixel_disks(centers, radii):
    centers, radii, _ = as_disks(centers, radii, names=("centers (row, col)", ""))
    return centers, radii


def disk_means(values: ArrayLike, centers: ArrayLike, radii: ArrayLike, *,
               interior: float = DEFAULT_INTERIOR,
               statistic: str = "mean") -> np.ndarray:
    """Mean (or sum) of an image over the interior of each disk.

    Parameters
    ----------
    values : (H, W) array_like of float
        Image averaged [any unit; the result has the same].
    centers : (N, 2) array_like of float
        ``(row, col)``; pixel centres are at integers [pixels].
    radii : (N,) array_like of float
        [pixels]
    interior : float, optional
        Average over the pixels whose centre is within ``interior * r`` of the centre.
    statistic : {"mean", "sum"}, optional
        ``sum`` multiplies the mean by the number of pixels averaged over.

    Returns
    -------
    (N,) ndarray of float64
        NaN for a disk with no pixel inside the image.
    """
    check_choice("statistic", statistic, defaults.STATISTICS)
    values = np.ascontiguousarray(image_2d("values", values))
    check_fraction("interior", interior)
    centers, radii = _validate_pixel_disks(centers, radii)
    out, counts = pixel_disk_means(values, np.ascontiguousarray(centers[:, 1] + 0.5),
                                   np.ascontiguousarray(centers[:, 0] + 0.5),
                                   np.ascontiguousarray(radii * interior))
    if statistic == "sum":
        out = np.where(counts > 0, out * counts, np.nan)
    return out

