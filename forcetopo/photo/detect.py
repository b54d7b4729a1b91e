"""Disks in photos: read a centres CSV, detect disks with OpenCV's Hough transform, and match
detected disks against reference ones.

All disks here are in pixel units with centres as continuous ``(row, col)``, pixel centres at
integers (0-based, as in NumPy, OpenCV and scikit-image).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .. import defaults
from ..errors import InputError

__all__ = [
    "DEFAULT_SENSITIVITY",
    "DEFAULT_EDGE_THRESHOLD",
    "DEFAULT_DETECT_BLUR",
    "DiskMatch",
    "read_centers",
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


def _split_fields(line: str) -> list[str]:
    """Fields of one row: separated by commas, else semicolons, else white space."""
    for sep in (",", ";"):
        if sep in line:
            return [field.strip().strip("\"'") for field in line.split(sep)]
    return [field.strip("\"'") for field in line.split()]


def read_centers(path: str | os.PathLike, *,
                 index_base: int = defaults.CENTERS_INDEX_BASE,
                 shape: tuple[int, int] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Read disks from a CSV of ``x, y, r`` [pixels] (more columns are ignored).

    Parameters
    ----------
    path : str or path-like
        Text rows of numbers separated by commas (CSV), semicolons or white space (as
        ``numpy.savetxt`` writes them); an optional header row naming ``x``, ``y`` and ``r``
        (in any order) is used to find the columns, otherwise they are the first three.
    index_base : {1, 0}, optional
        1 (default) for MATLAB/PeGS files, where the first pixel's centre is ``(1, 1)``; 0 when
        it is ``(0, 0)`` (OpenCV, NumPy). ``x`` is the column and ``y`` the row.
    shape : (H, W), optional
        If given, a centre outside the image is an error.

    Returns
    -------
    centers : (N, 2) ndarray of float64
        0-based ``(row, col)`` [pixels].
    radii : (N,) ndarray of float64
        [pixels]

    Raises
    ------
    InputError
        Missing file, missing columns, non-numbers, radius <= 0 or centre outside the image;
        the message names the file and the row (1-based line number).
    """
    path = os.fspath(path)
    if index_base not in (0, 1):
        raise InputError(f"index_base must be 0 or 1, got {index_base}")
    try:
        with open(path, newline="") as f:
            text = f.read()
    except FileNotFoundError:
        raise InputError(f"{path}: no such centres file") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a directory, not a centres file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read centres file ({exc}); expected text rows "
                         "x,y,r [pixels]") from None
    columns = (0, 1, 2)
    start = 0
    lines = [(n, _split_fields(line)) for n, line in enumerate(text.splitlines(), 1)
             if line.strip()]
    if lines:
        first = [c.lower() for c in lines[0][1]]
        try:
            float(first[0])
        except (ValueError, IndexError):
            missing = [name for name in ("x", "y", "r") if name not in first]
            if len(missing) == 3:
                raise InputError(
                    f"{path}: line {lines[0][0]}: expected numbers x,y,r [pixels] (separated "
                    f"by commas, semicolons or spaces) or a header naming x, y, r; got "
                    f"{text.splitlines()[lines[0][0] - 1].strip()[:60]!r}"
                ) from None
            if missing:
                raise InputError(
                    f"{path}: line {lines[0][0]}: header lacks column(s) "
                    f"{', '.join(missing)}; expected x,y,r [pixels]"
                ) from None
            columns = tuple(first.index(name) for name in ("x", "y", "r"))
            start = 1
    data = []
    for lineno, row in lines[start:]:
        try:
            x, y, r = (float(row[c]) for c in columns)
        except IndexError:
            raise InputError(f"{path}: line {lineno}: expected columns x,y,r, got "
                             f"{len(row)} value(s)") from None
        except ValueError:
            raise InputError(f"{path}: line {lineno}: x, y, r must be numbers, got "
                             f"{','.join(row)!r}") from None
        if not all(math.isfinite(v) for v in (x, y, r)):
            raise InputError(f"{path}: line {lineno}: x, y, r must be finite")
        if r <= 0:
            raise InputError(f"{path}: line {lineno}: radius must be > 0, got {r}")
        row0, col0 = y - index_base, x - index_base
        if shape is not None:
            height, width = shape
            if not (-0.5 <= row0 <= height - 0.5 and -0.5 <= col0 <= width - 0.5):
                raise InputError(
                    f"{path}: line {lineno}: centre x={x}, y={y} is outside the "
                    f"{width} x {height} image (index base {index_base})"
                )
        data.append((row0, col0, r))
    if not data:
        raise InputError(f"{path}: no disks (expected rows x,y,r [pixels])")
    arr = np.array(data, dtype=np.float64)
    return np.ascontiguousarray(arr[:, :2]), np.ascontiguousarray(arr[:, 2])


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

    image = np.asarray(intensity, dtype=np.float64)
    if image.ndim != 2:
        raise InputError(f"intensity must have shape (H, W), got {image.shape}")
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
