"""Disks in photos: detect them with OpenCV's Hough transform, and match detected disks
against reference ones (centres files: :mod:`forcetopo.photo.centers`).

All disks here are in pixel units with centres as continuous ``(row, col)``, pixel centres at
integers (0-based, as in NumPy, OpenCV and scikit-image).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .. import defaults
from ..errors import InputError
from .._validation import image_2d

__all__ = [
    "DEFAULT_SENSITIVITY",
    "DEFAULT_EDGE_THRESHOLD",
    "DEFAULT_DETECT_BLUR",
    "DiskMatch",
    "detect_disks",
    "match_disks",
]

#: Hough sensitivity in ``(0, 1)``: higher finds more (and weaker) circles. The accumulator
#: threshold given to OpenCV is ``100 * (1 - sensitivity)`` votes.
DEFAULT_SENSITIVITY = defaults.SENSITIVITY

#: Upper Canny threshold of the Hough edge detector [grey levels of an 8-bit image].
DEFAULT_EDGE_THRESHOLD = defaults.EDGE_THRESHOLD

#: Standard deviation of the Gaussian blur applied before detection [pixels].
DEFAULT_DETECT_BLUR = defaults.DETECT_BLUR


def detect_disks(intensity: ArrayLike, *, radius_range: tuple[float, float],
                 sensitivity: float = DEFAULT_SENSITIVITY,
                 edge_threshold: float = DEFAULT_EDGE_THRESHOLD,
                 blur: float = DEFAULT_DETECT_BLUR,
                 min_distance: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Find disks with OpenCV's Hough gradient transform (``cv2.HoughCircles``).

    Parameters
    ----------
    intensity : (H, W) array_like of float
        Detection image in ``[0, 1]`` (e.g. the red channel of a PeGS photo), where disks
        stand out from the background [intensity].
    radius_range : (float, float)
        Smallest and largest radius searched [pixels].
    sensitivity : float, optional
        In ``(0, 1)``; higher finds more circles (see :data:`DEFAULT_SENSITIVITY`).
    edge_threshold : float, optional
        Upper Canny threshold [8-bit grey levels].
    blur : float, optional
        Gaussian blur before detection [pixels]; 0 for none.
    min_distance : float, optional
        Smallest distance between two centres [pixels]; default the smallest radius.

    Returns
    -------
    centers : (N, 2) ndarray of float64
        ``(row, col)``, 0-based [pixels].
    radii : (N,) ndarray of float64
        [pixels]
    """
    import cv2

    image = image_2d("intensity", intensity)
    try:
        rmin, rmax = (float(v) for v in radius_range)
    except (TypeError, ValueError):
        raise InputError(f"radius_range must be (min, max) [pixels], got {radius_range!r}")
    if not (0 < rmin <= rmax and math.isfinite(rmax)):
        raise InputError(f"radius_range must satisfy 0 < min <= max, got {radius_range!r}")
    if not (0 < sensitivity < 1):
        raise InputError(f"sensitivity must be in (0, 1), got {sensitivity}")
    gray = np.clip(np.rint(image * 255.0), 0, 255).astype(np.uint8)
    if blur > 0:
        gray = cv2.GaussianBlur(gray, (0, 0), blur)
    found = cv2.HoughCircles(
        gray, cv2.HOUGH_GRADIENT, 1, float(min_distance or rmin),
        param1=float(edge_threshold), param2=max(1.0, 100.0 * (1.0 - sensitivity)),
        minRadius=int(math.floor(rmin)), maxRadius=int(math.ceil(rmax)),
    )
    if found is None:
        return np.zeros((0, 2)), np.zeros(0)
    found = found.reshape(-1, 3).astype(np.float64)
    return np.ascontiguousarray(found[:, [1, 0]]), np.ascontiguousarray(found[:, 2])


@dataclass(frozen=True)
class DiskMatch:
    """One-to-one matching of found disks to reference disks.

    Attributes
    ----------
    pairs : (M, 2) ndarray of int64
        ``(found index, reference index)`` of each match.
    n_found, n_reference : int
    tolerance : float
        Largest centre distance of a match, as a fraction of the reference radius.
    """

    pairs: np.ndarray
    n_found: int
    n_reference: int
    tolerance: float

    @property
    def n_matched(self) -> int:
        return int(self.pairs.shape[0])

    @property
    def recall(self) -> float:
        """Matched / reference disks."""
        return self.n_matched / self.n_reference if self.n_reference else float("nan")

    @property
    def precision(self) -> float:
        """Matched / found disks."""
        return self.n_matched / self.n_found if self.n_found else float("nan")


def match_disks(found_centers: ArrayLike, reference_centers: ArrayLike,
                reference_radii: ArrayLike, *,
                tolerance: float = 0.2) -> DiskMatch:
    """Match found disks to reference disks, one to one, minimizing total centre distance.

    Parameters
    ----------
    found_centers : (N, 2) array_like of float
        ``(row, col)`` of the found disks [pixels].
    reference_centers : (M, 2) array_like of float
        ``(row, col)`` of the reference disks [pixels].
    reference_radii : (M,) array_like of float
        [pixels]
    tolerance : float, optional
        A found disk matches a reference disk if their centres are within
        ``tolerance * r_reference`` (a fraction of the reference radius).

    Returns
    -------
    DiskMatch
        The matched pairs (minimum total distance, ``scipy.optimize.linear_sum_assignment``),
        counts, recall and precision.
    """
    from scipy.optimize import linear_sum_assignment

    found = np.asarray(found_centers, dtype=float).reshape(-1, 2)
    ref = np.asarray(reference_centers, dtype=float).reshape(-1, 2)
    rad = np.asarray(reference_radii, dtype=float).reshape(-1)
    if rad.shape[0] != ref.shape[0]:
        raise InputError("reference_centers and reference_radii differ in length")
    if found.shape[0] == 0 or ref.shape[0] == 0:
        return DiskMatch(np.zeros((0, 2), np.int64), found.shape[0], ref.shape[0], tolerance)
    d = np.hypot(found[:, None, 0] - ref[None, :, 0], found[:, None, 1] - ref[None, :, 1])
    ok = d <= tolerance * rad[None, :]
    big = 1e6 * (1.0 + d.max())
    i, j = linear_sum_assignment(np.where(ok, d, big))
    keep = ok[i, j]
    pairs = np.column_stack([i[keep], j[keep]]).astype(np.int64)
    return DiskMatch(pairs, found.shape[0], ref.shape[0], tolerance)
