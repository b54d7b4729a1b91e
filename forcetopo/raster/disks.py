"""Paint disk packings into force images: each disk carries its (normalized) force.

Conventions (see ``docs/raster.md``):

- Images are indexed ``(row, col)``. For snapshots, ``x`` grows with ``col`` and ``y`` grows
  *up*, so ``row`` grows as ``y`` decreases: the image looks like the packing seen from above
  with ``y`` up, as in the paper's Fig. 1. Pixel ``(row, col)`` is the closed square
  ``[x0 + col h, x0 + (col + 1) h] x [y0 - (row + 1) h, y0 - row h]`` with ``h = 1 / resolution``
  [d_ave] and ``(x0, y0)`` = :attr:`ForceImage.origin`, the top-left corner of the image.
- In pixel units (photos), a pixel's centre is at integer ``(row, col)``, as in OpenCV and
  scikit-image.
- A disk covers the pixels whose centre lies within ``r - DISK_SHRINK`` pixels of its centre,
  plus the pixel containing its centre. Every contact (centre distance <= ``r_i + r_j``), and
  every pair whose gap is at most :data:`JOIN_GAP` (one pixel, which the image cannot resolve),
  gets a one-pixel-wide 8-connected line between the two centres and a filled neck around the
  contact point (:data:`CONTACT_NECK`), both carrying ``min(F_i, F_j)``.
- Overlaps: a pixel covered by several disks or lines takes the **largest** value. Hence the
  foreground ``image > t`` is exactly the painting of the disks with ``F > t`` and the
  contacts between them: touching disks above the threshold are always 8-connected, at any
  resolution, and disks whose gap is wider than one pixel never are (for disk radii of at
  least one pixel): two disks are connected exactly when their gap is at most one pixel.
  Background is 0.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .. import defaults
from .._validation import as_disks, as_float_array
from ..errors import InputError, InputTypeError
from . import _kernels

if TYPE_CHECKING:
    from ..io import Snapshot

__all__ = [
    "DEFAULT_RESOLUTION",
    "DEFAULT_MAX_PIXELS",
    "DISK_SHRINK",
    "CONTACT_NECK",
    "JOIN_GAP",
    "ForceImage",
    "contact_pairs",
    "periodic_contact_pairs",
    "paint_disks",
    "force_image",
    "snapshot_image",
    "wall_disks",
]

#: Default resolution of force images [pixels per d_ave]: a mean disk is 10 pixels across.
DEFAULT_RESOLUTION = defaults.RESOLUTION

#: Largest image (in pixels) built or read without being asked. ``forcetopo analyze`` peaks at
#: about 45 bytes per pixel (measured: 0.88 GB for the 21-megapixel PeGS2 ``test.jpg`` in
#: g2-disks mode), so this bound is about 2.3 GB. Raise it with ``max_pixels=``
#: (``--max-pixels`` on the command line).
DEFAULT_MAX_PIXELS = defaults.MAX_PIXELS

#: Disks are shrunk by this many pixels before their pixels are chosen, so that two disks with
#: a gap wider than one pixel are never 8-connected: pixel centres of 8-neighbours are at most
#: sqrt(2) pixels apart, and sqrt(2) - 2 * 0.21 < 1.
DISK_SHRINK = 0.21

#: Width of the neck filled around each contact [pixels]: pixels whose centre is within a
#: combined distance of ``CONTACT_NECK`` of the two touching disks (for a pair joined across a
#: gap ``g``: ``CONTACT_NECK + g + min(g, JOIN_GAP)``) are painted with the contact's value, so
#: the narrow cusps beside a contact do not trap pockets of background.
CONTACT_NECK = 1.5

#: Pairs whose gap is at most this many pixels are joined like contacts (line and neck). Such a
#: gap is below the image's resolution: painted without a join, the two disks would touch
#: diagonally or not depending on where the pixel grid falls, and when they touch they can
#: trap a one-pixel pocket of background, a spurious hole.
JOIN_GAP = 1.0


@dataclass(frozen=True)
class ForceImage:
    """A painted force image and the geometry needed to map it back to the packing.

    Attributes
    ----------
    image : (H, W) ndarray of float64
        Painted values (``F / <F>`` by default); 0 on the background.
    mask : (H, W) ndarray of bool
        Pixels covered by a disk or a contact line (the "particle pixels").
    resolution : float
        Pixels per unit length [pixels / d_ave] (1 for images in pixel units).
    origin : tuple of float
        ``(x0, y0)``: the top-left corner of pixel ``(0, 0)`` [d_ave].
    normalization : float
        The value the forces were divided by (``<F>``, or 1 for ``normalize="none"``).
    values : (N,) ndarray of float64
        The painted per-disk values, in input order.
    contacts : (M, 2) ndarray of int64
        The disk pairs joined by a contact line and neck (contacts, and pairs closer than
        :data:`JOIN_GAP` pixels).
    periodic : (bool, bool)
        Whether the image wraps around in x (columns) and y (rows): the image of a periodic
        box is its cell, painted with wrap-around, a torus for
        :func:`forcetopo.homology.betti_curve` (``periodic=all(fi.periodic)``).
    """

    image: np.ndarray
    mask: np.ndarray
    resolution: float
    origin: tuple
    normalization: float
    values: np.ndarray
    contacts: np.ndarray
    periodic: tuple = (False, False)

    @property
    def pixel_size(self) -> float:
        """Side of one pixel [d_ave]."""
        return 1.0 / self.resolution

    def to_pixel(self, x, y):
        """Continuous ``(row, col)`` of points ``(x, y)`` [d_ave]; pixel centres are integers."""
        h = self.pixel_size
        x0, y0 = self.origin
        return (y0 - np.asarray(y, float)) / h - 0.5, (np.asarray(x, float) - x0) / h - 0.5

    def to_xy(self, row, col):
        """Position ``(x, y)`` [d_ave] of the centre of pixel ``(row, col)``."""
        h = self.pixel_size
        x0, y0 = self.origin
        return x0 + (np.asarray(col, float) + 0.5) * h, y0 - (np.asarray(row, float) + 0.5) * h

    @property
    def extent(self) -> tuple:
        """``(left, right, bottom, top)`` [d_ave], for ``matplotlib.pyplot.imshow``."""
        h = self.pixel_size
        x0, y0 = self.origin
        height, width = self.image.shape
        return (x0, x0 + width * h, y0 - height * h, y0)


def pixel_disk_means(values: np.ndarray, u: np.ndarray, v: np.ndarray,
                     radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean of an image over the pixels whose centre lies within ``radii`` of each centre.

    Parameters
    ----------
    values : (H, W) ndarray of float64
        The image, C-contiguous.
    u, v, radii : (N,) ndarrays of float64
        Centres in continuous ``(u, v) = (column, row)`` coordinates (a pixel's centre at
        ``(col + 0.5, row + 0.5)``) and radii, C-contiguous [pixels].

    Returns
    -------
    means : (N,) ndarray of float64
        NaN for a disk with no pixel inside the image.
    counts : (N,) ndarray of int64
        The pixels averaged over.
    """
    out = np.empty(u.shape[0])
    counts = np.empty(u.shape[0], dtype=np.int64)
    _kernels._disk_means(values, u, v, radii, out, counts)
    return out, counts


def contact_pairs(positions: ArrayLike, radii: ArrayLike, *,
                  tolerance: float = 0.0) -> np.ndarray:
    """Pairs of disks in contact: centre distance <= ``r_i + r_j + tolerance``.

    Parameters
    ----------
    positions : (N, 2) array_like of float
        Disk centres [any length unit].
    radii : (N,) array_like of float
        Disk radii [same unit].
    tolerance : float, optional
        Extra distance allowed between the disk edges [same unit]; 0 means touching or
        overlapping only.

    Returns
    -------
    pairs : (M, 2) ndarray of int64
        ``i < j``, sorted.

    Examples
    --------
    >>> contact_pairs([[0, 0], [1, 0], [3, 0]], [0.5, 0.5, 0.5]).tolist()
    [[0, 1]]
    """
    from scipy.spatial import cKDTree

    positions = as_float_array("positions", positions, "(N, 2)", 2, 2)
    radii = as_float_array("radii", radii, "(N,)", 1)
    if radii.shape[0] != positions.shape[0]:
        raise InputError(
            f"positions and radii must have the same length, got {positions.shape[0]} "
            f"and {radii.shape[0]}"
        )
    if not (math.isfinite(tolerance) and tolerance >= 0):
        raise InputError(f"tolerance must be a finite number >= 0, got {tolerance}")
    if positions.shape[0] < 2:
        return np.zeros((0, 2), dtype=np.int64)
    reach = 2.0 * float(radii.max()) + tolerance
    pairs = cKDTree(positions).query_pairs(reach, output_type="ndarray").astype(np.int64)
    if pairs.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    return _touching(pairs, positions[pairs[:, 0]] - positions[pairs[:, 1]], radii,
                     tolerance)


def _touching(pairs, d, radii, tolerance):
    """The candidate ``pairs`` (M, 2) whose centres, ``d`` (M, 2) apart, are within
    ``r_i + r_j + tolerance``: ``i < j``, sorted, contiguous int64."""
    keep = np.hypot(*d.T) <= radii[pairs[:, 0]] + radii[pairs[:, 1]] + tolerance
    pairs = np.sort(pairs[keep], axis=1)
    order = np.lexsort((pairs[:, 1], pairs[:, 0]))
    return np.ascontiguousarray(pairs[order])


def _check_pairs(pairs, n):
    pairs = np.asarray(pairs)
    if pairs.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    if pairs.dtype.kind not in "iu":
        raise InputTypeError(f"contacts must be an integer array, got dtype {pairs.dtype}")
    pairs = np.ascontiguousarray(pairs, dtype=np.int64)
    if pairs.ndim != 2 or pairs.shape[1] != 2:
        raise InputError(f"contacts must have shape (M, 2), got {pairs.shape}")
    if pairs.min() < 0 or pairs.max() >= n:
        raise InputError(f"contacts must index disks 0..{n - 1}")
    return pairs


def paint_disks(shape: tuple[int, int], centers: ArrayLike, radii: ArrayLike,
                values: ArrayLike, *, contacts: ArrayLike | None = None,
                shrink: float = DISK_SHRINK,
                neck: float = CONTACT_NECK) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Paint disks given in pixel units into a new image (the kernel behind every force image).

    Parameters
    ----------
    shape : tuple of int
        ``(H, W)`` of the image [pixels].
    centers : (N, 2) array_like of float
        Disk centres as continuous ``(row, col)``; pixel centres are at integers [pixels].
    radii : (N,) array_like of float
        Disk radii [pixels].
    values : (N,) array_like of float
        Value painted on each disk (use values >= 0: the background is 0).
    contacts : (M, 2) array_like of int, optional
        Disk pairs joined by a line and a neck of value ``min(v_i, v_j)``. Default: every pair
        whose gap is at most :data:`JOIN_GAP` pixels (:func:`contact_pairs`), which includes
        every contact.
    shrink : float, optional
        A disk covers the pixels whose centre is within ``r - shrink`` of its centre (and the
        pixel containing its centre) [pixels]; default :data:`DISK_SHRINK`.
    neck : float, optional
        Around each contact, the pixels whose centre has a summed distance to the two disks
        of at most ``neck`` also get ``min(v_i, v_j)`` [pixels]; default :data:`CONTACT_NECK`.
        A pair joined across a gap ``g > 0`` gets ``neck + g + min(g, JOIN_GAP)``.

    Returns
    -------
    image : (H, W) ndarray of float64
        Largest value covering each pixel; 0 where no disk or line does.
    mask : (H, W) ndarray of bool
        Pixels covered by some disk or line.
    contacts : (M, 2) ndarray of int64
        The pairs that were joined.

    Notes
    -----
    Disks partly outside the image are clipped. Thresholding ``image > t`` gives the painting of
    the disks with ``v > t`` and of the contacts between two of them.

    Examples
    --------
    >>> image, mask, pairs = paint_disks((5, 9), [[2, 2], [2, 6]], [2, 2], [1.0, 2.0])
    >>> pairs.tolist(), float(image[2, 4]), float(image[2, 5])
    ([[0, 1]], 1.0, 2.0)
    """
    try:
        height, width = (int(s) for s in shape)
    except (TypeError, ValueError):
        raise InputError(f"shape must be (H, W), got {shape!r}") from None
    if height < 1 or width < 1:
        raise InputError(f"shape must be positive, got {(height, width)}")
    centers, radii, values = as_disks(centers, radii, values)
    if contacts is None:
        contacts = contact_pairs(centers, radii, tolerance=JOIN_GAP)
    contacts = _check_pairs(contacts, centers.shape[0])
    image = np.zeros((height, width), dtype=np.float64)
    mask = np.zeros((height, width), dtype=np.bool_)
    u = np.ascontiguousarray(centers[:, 1] + 0.5)
    v = np.ascontiguousarray(centers[:, 0] + 0.5)
    _kernels._paint_disks(image, mask, u, v, radii, values, float(shrink))
    _kernels._paint_bridges(image, mask, u, v, contacts, values)
    _kernels._paint_necks(image, mask, u, v, radii, contacts, values, float(neck),
                          JOIN_GAP)
    return image, mask, contacts


def normalized(values: np.ndarray, normalize: str, *, over: np.ndarray | None = None,
               name: str = "force") -> tuple[np.ndarray, float]:
    """``(values / mean, mean)`` for ``normalize="mean"`` (the mean over the entries selected
    by the boolean array ``over``, default all; all zeros and 0 if that mean is 0), or
    ``(copy, 1.0)`` for ``"none"``. The one normalization rule of simulations and photos.

    ``values`` must be >= 0 (forces and force proxies are; the background is 0)."""
    if normalize not in ("mean", "none"):
        raise InputError(f"normalize must be 'mean' or 'none', got {normalize!r}")
    if values.size and not float(values.min()) >= 0.0:
        raise InputError(f"{name} must be finite and >= 0, got minimum {values.min()}")
    if normalize == "mean":
        selected = values if over is None else values[over]
        mean = float(np.mean(selected)) if selected.size else 0.0
        if not mean > 0.0:
            return np.zeros_like(values), 0.0
        return values / mean, mean
    return values.copy(), 1.0


def force_image(positions: ArrayLike, radii: ArrayLike, force: ArrayLike, *,
                resolution: float = DEFAULT_RESOLUTION, normalize: str = "mean",
                bounds: tuple[float, float, float, float] | None = None,
                contacts: ArrayLike | None = None,
                max_pixels: int = DEFAULT_MAX_PIXELS,
                period: tuple[float, float, float, float] | None = None) -> ForceImage:
    """Paint each disk with ``F / <F>``: the force image of one snapshot.

    Parameters
    ----------
    positions : (N, 2) array_like of float
        Disk centres ``(x, y)`` [d_ave].
    radii : (N,) array_like of float
        Disk radii [d_ave].
    force : (N,) array_like of float
        Per-particle force (>= 0) [average-disk mass * d_ave / tau_c**2].
    resolution : float, optional
        Pixels per d_ave (default :data:`DEFAULT_RESOLUTION` = 10). Supported: every disk at
        least one pixel in radius (``resolution >= 1 / min(radii)``; 2.2 for ``rp = 0.2``);
        below that a warning is issued (contacts still connect, but the one-pixel gap
        guarantee no longer holds).
    normalize : {"mean", "none"}, optional
        ``"mean"`` divides by the mean force over the N disks (all zeros if that mean is 0),
        ``"none"`` paints ``F`` itself.
    bounds : (xmin, xmax, ymin, ymax), optional
        Region to image [d_ave]; default: the disks' bounding box plus one pixel of background.
    contacts : (M, 2) array_like of int, optional
        Pairs to join; default: every pair with centre distance <= ``r_i + r_j`` plus
        :data:`JOIN_GAP` pixels (contacts, and gaps the image cannot resolve).
    max_pixels : int, optional
        Refuse (:class:`~forcetopo.errors.InputError`) images larger than this.
    period : (x0, x1, y0, y1), optional
        A periodic cell [d_ave]: the image is the cell, ``round((x1 - x0) resolution)``
        columns by ``round((y1 - y0) resolution)`` rows, painted with wrap-around (a disk or
        join crossing an edge comes back in at the opposite one; contacts join the nearest
        images), so that it is a torus. Not with ``bounds``.

    Returns
    -------
    ForceImage

    Notes
    -----
    Row 0 is the top of the packing (largest ``y``); see the module docstring for the mapping,
    the overlap rule (largest value) and the connectivity guarantees. With ``period`` the
    cell is stretched by less than half a pixel so that it spans whole pixels: x by
    ``W / ((x1 - x0) resolution)`` and y by ``H / ((y1 - y0) resolution)``, disks unchanged.

    References
    ----------
    L. Kondic et al., EPL 97, 54001 (2012), Fig. 1.

    Examples
    --------
    >>> fi = force_image([[0, 0], [1, 0]], [0.5, 0.5], [1.0, 3.0])
    >>> fi.image.shape, fi.normalization, fi.values.tolist()
    ((12, 22), 2.0, [0.5, 1.5])
    """
    positions, radii, force = as_disks(positions, radii, force)
    if not (isinstance(resolution, (int, float, np.number)) and math.isfinite(resolution)
            and resolution > 0):
        raise InputError(f"resolution must be a finite number > 0 [pixels per d_ave], "
                         f"got {resolution!r}")
    resolution = float(resolution)
    values, norm = normalized(force, normalize)
    if period is not None:
        if bounds is not None:
            raise InputError("give bounds= or period= (a periodic cell is the image), not both")
        return _periodic_image(positions, radii, values, norm, resolution, period, contacts,
                               max_pixels)
    h = 1.0 / resolution
    if bounds is None:
        if positions.shape[0] == 0:
            raise InputError("no disks to paint and no bounds given")
        xmin = float(np.min(positions[:, 0] - radii)) - h
        xmax = float(np.max(positions[:, 0] + radii)) + h
        ymin = float(np.min(positions[:, 1] - radii)) - h
        ymax = float(np.max(positions[:, 1] + radii)) + h
    else:
        xmin, xmax, ymin, ymax = (float(b) for b in bounds)
        if not (xmax > xmin and ymax > ymin):
            raise InputError(f"bounds must be (xmin, xmax, ymin, ymax) with xmax > xmin and "
                             f"ymax > ymin, got {bounds}")
    width = max(int(math.ceil((xmax - xmin) * resolution - 1e-9)), 1)
    height = max(int(math.ceil((ymax - ymin) * resolution - 1e-9)), 1)
    _check_size(height, width, max_pixels, radii, resolution, stacklevel=2)
    rows = (ymax - positions[:, 1]) * resolution - 0.5
    cols = (positions[:, 0] - xmin) * resolution - 0.5
    if contacts is None:
        contacts = contact_pairs(positions, radii, tolerance=JOIN_GAP / resolution)
    image, mask, contacts = paint_disks(
        (height, width), np.column_stack([rows, cols]), radii * resolution, values,
        contacts=contacts,
    )
    return ForceImage(image=image, mask=mask, resolution=resolution, origin=(xmin, ymax),
                      normalization=norm, values=values, contacts=contacts)


def _check_period(period) -> tuple[float, float, float, float]:
    try:
        x0, x1, y0, y1 = (float(v) for v in period)
    except (TypeError, ValueError):
        raise InputError(f"period must be (x0, x1, y0, y1), got {period!r}") from None
    if not all(math.isfinite(v) for v in (x0, x1, y0, y1)) or not (x1 > x0 and y1 > y0):
        raise InputError(f"period must be a finite cell (x0, x1, y0, y1) with x1 > x0 and "
                         f"y1 > y0, got {period!r}")
    return x0, x1, y0, y1


def periodic_contact_pairs(positions: ArrayLike, radii: ArrayLike,
                           period: tuple[float, float, float, float], *,
                           tolerance: float = 0.0) -> np.ndarray:
    """:func:`contact_pairs` in a periodic cell: nearest images within
    ``r_i + r_j + tolerance``.

    Parameters
    ----------
    positions : (N, 2) array_like of float
        Disk centres [any length unit], anywhere (wrapped into the cell first).
    radii : (N,) array_like of float
    period : (x0, x1, y0, y1)
        The periodic cell [same unit]; each side must exceed twice the largest reach
        ``2 max(r) + tolerance`` (so that a pair touches through one image only).
    tolerance : float, optional

    Returns
    -------
    pairs : (M, 2) ndarray of int64
        ``i < j``, sorted; a pair once, whichever image of ``j`` is nearest ``i``.

    Examples
    --------
    >>> periodic_contact_pairs([[0.4, 1], [9.6, 1], [5, 1]], [0.5] * 3, (0, 10, 0, 4)).tolist()
    [[0, 1]]
    """
    from scipy.spatial import cKDTree

    positions = as_float_array("positions", positions, "(N, 2)", 2, 2)
    radii = as_float_array("radii", radii, "(N,)", 1)
    x0, x1, y0, y1 = _check_period(period)
    if positions.shape[0] < 2:
        return np.zeros((0, 2), dtype=np.int64)
    size = np.array([x1 - x0, y1 - y0])
    reach = 2.0 * float(radii.max()) + tolerance
    if np.any(size <= 2.0 * reach):
        raise InputError(f"the periodic cell {size.tolist()} is not larger than twice the "
                         f"contact reach {reach:g} in both directions; a pair could touch "
                         "through two images")
    local = np.mod(positions - [x0, y0], size)
    local[local >= size] = 0.0  # np.mod may round up to the period itself
    pairs = cKDTree(local, boxsize=size).query_pairs(reach, output_type="ndarray")
    pairs = pairs.astype(np.int64).reshape(-1, 2)
    if pairs.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    d = local[pairs[:, 0]] - local[pairs[:, 1]]
    d -= size * np.round(d / size)
    return _touching(pairs, d, radii, tolerance)


def _check_size(height, width, max_pixels, radii, resolution, stacklevel):
    """Refuse a force image of more than ``max_pixels`` pixels; warn (at ``stacklevel`` of
    the caller) when the smallest disk is under a pixel in radius."""
    if height * width > max_pixels:
        raise InputError(
            f"a force image of {height} x {width} pixels is above the limit of {max_pixels} "
            f"pixels; lower resolution= or raise max_pixels="
        )
    if radii.size and float(radii.min()) * resolution < 1.0:
        warnings.warn(
            f"the smallest disk is {radii.min() * resolution:.2f} pixels in radius (below 1): "
            "contacts stay connected, but disks up to ~1.5 pixels apart may merge; use a "
            f"resolution of at least {1.0 / radii.min():.3g} pixels per d_ave",
            stacklevel=stacklevel + 1,
        )


def _periodic_image(positions, radii, values, norm, resolution, period, contacts,
                    max_pixels) -> ForceImage:
    """:func:`force_image` of a periodic cell: the disks and their joins painted with every
    image (shifts of whole periods) that reaches the cell."""
    x0, x1, y0, y1 = _check_period(period)
    width = max(int(round((x1 - x0) * resolution)), 1)
    height = max(int(round((y1 - y0) * resolution)), 1)
    _check_size(height, width, max_pixels, radii, resolution, stacklevel=3)
    n = positions.shape[0]
    size = np.array([x1 - x0, y1 - y0])
    if contacts is None:
        contacts = periodic_contact_pairs(positions, radii, period,
                                          tolerance=JOIN_GAP / resolution)
    contacts = _check_pairs(contacts, n)
    local = np.mod(positions - [x0, y0], size)
    local[local >= size] = 0.0
    # pixel coordinates in the cell, stretched to whole pixels
    cols = local[:, 0] * (width / size[0]) - 0.5
    rows = (size[1] - local[:, 1]) * (height / size[1]) - 0.5
    rad = radii * resolution
    # the images of every disk that can reach the cell (a join reaches at most a disk's
    # reach beyond it), shifts of -2..2 periods
    reach = 2.0 * float(rad.max() if rad.size else 0.0) + CONTACT_NECK + 2 * JOIN_GAP + 2.0
    shifts = np.arange(-2, 3)
    sx, sy = np.meshgrid(shifts, shifts, indexing="ij")
    sx, sy = sx.ravel(), sy.ravel()  # a shift of +1 in y is -H in rows
    gc = cols[:, None] + sx[None, :] * width
    gr = rows[:, None] - sy[None, :] * height
    near = (gc > -reach) & (gc < width + reach) & (gr > -reach) & (gr < height + reach)
    index = np.full(near.shape, -1, dtype=np.int64)
    index[near] = np.arange(int(near.sum()))
    disk_of = np.nonzero(near)[0]
    centres = np.column_stack([gr[near], gc[near]])
    # each join: i's image at every shift s with j's nearest image to it, at s - m
    pairs = np.zeros((0, 2), dtype=np.int64)
    if contacts.shape[0]:
        i, j = contacts[:, 0], contacts[:, 1]
        d = local[j] - local[i]
        m = np.round(d / size).astype(np.int64)  # j's nearest image to i is j - m periods
        k_i = (sx[None, :] + 2) * 5 + (sy[None, :] + 2)
        tx = sx[None, :] - m[:, [0]]
        ty = sy[None, :] - m[:, [1]]
        ok = (np.abs(tx) <= 2) & (np.abs(ty) <= 2)
        k_j = (np.clip(tx, -2, 2) + 2) * 5 + (np.clip(ty, -2, 2) + 2)
        gi = index[i[:, None], np.broadcast_to(k_i, ok.shape)]
        gj = np.where(ok, index[j[:, None], k_j], -1)
        both = (gi >= 0) & (gj >= 0)
        pairs = np.column_stack([gi[both], gj[both]])
    image, mask, _ = paint_disks((height, width), centres, rad[disk_of], values[disk_of],
                                 contacts=pairs)
    return ForceImage(image=image, mask=mask, resolution=resolution, origin=(x0, y1),
                      normalization=norm, values=values, contacts=contacts,
                      periodic=(True, True))


def wall_disks(wall_positions: ArrayLike, *,
               diameter: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Centres and radii of the four rough walls' disks (touching rows of unit disks).

    Parameters
    ----------
    wall_positions : (4,) array_like of float
        Centre lines ``x_left, x_right, y_bottom, y_top`` [d_ave].
    diameter : float, optional
        Wall-disk diameter and spacing [d_ave].

    Returns
    -------
    positions : (K, 2) ndarray of float64
        Wall-disk centres ``(x, y)`` [d_ave]: bottom row, top row, left row, right row.
    radii : (K,) ndarray of float64
        ``diameter / 2`` each [d_ave].

    Notes
    -----
    Each row runs between the other two walls' centre lines, starting at a corner. The
    snapshot does not record the walls' phase along their length, so this is the envelope the
    bulk sees up to a shift of less than one wall disk.
    """
    xl, xr, yb, yt = (float(w) for w in np.asarray(wall_positions, dtype=float))
    if not all(math.isfinite(w) for w in (xl, xr, yb, yt)):
        raise InputError("wall_positions must be finite (this run has no walls?)")
    nx = int(math.floor((xr - xl) / diameter)) + 1
    ny = int(math.floor((yt - yb) / diameter)) + 1
    xs = xl + diameter * np.arange(nx)
    ys = yb + diameter * np.arange(ny)
    pos = np.concatenate([
        np.column_stack([xs, np.full(nx, yb)]),
        np.column_stack([xs, np.full(nx, yt)]),
        np.column_stack([np.full(ny, xl), ys]),
        np.column_stack([np.full(ny, xr), ys]),
    ])
    return pos, np.full(pos.shape[0], diameter / 2.0)


def snapshot_image(snapshot: Snapshot, *, resolution: float = DEFAULT_RESOLUTION,
                   normalize: str = "mean", include_walls: bool = False,
                   wall_value: float | None = None,
                   max_pixels: int = DEFAULT_MAX_PIXELS) -> ForceImage:
    """Force image of a :class:`forcetopo.io.Snapshot` (bulk disks, ``F / <F>``).

    Parameters
    ----------
    snapshot : forcetopo.io.Snapshot
        Uses ``positions`` [d_ave], ``radii`` [d_ave], ``force`` (the exposure-averaged
        per-particle normal force [average-disk mass * d_ave / tau_c**2]) and, for walls,
        ``wall_positions`` [d_ave].
    resolution : float, optional
        Pixels per d_ave (default 10).
    normalize : {"mean", "none"}, optional
        As in :func:`force_image`; ``<F>`` is always the mean over the bulk disks.
    include_walls : bool, optional
        Also paint the wall disks (:func:`wall_disks`); default False (the paper's images
        show only bulk disks).
    wall_value : float, optional
        Value painted on wall disks (their force is not recorded); default: the largest bulk
        value, so walls are present at every threshold at which some bulk disk is.
    max_pixels : int, optional
        As in :func:`force_image`.

    Returns
    -------
    ForceImage
        With ``values`` and ``contacts`` referring to the bulk disks first, then wall disks.
        A snapshot of a periodic box (``snapshot.periodic``) gives the image of its cell
        ``snapshot.box``, painted with wrap-around (:func:`force_image`'s ``period``), with
        ``periodic == (True, True)``.
    """
    positions = np.asarray(snapshot.positions, dtype=float)
    radii = np.asarray(snapshot.radii, dtype=float)
    force = np.asarray(snapshot.force, dtype=float)
    periodic = tuple(bool(v) for v in getattr(snapshot, "periodic", (False, False)))
    if any(periodic):
        if periodic != (True, True):
            raise InputError("the snapshot's box is periodic in one direction only; force "
                             "images of periodic boxes need both directions periodic")
        if include_walls:
            raise InputError("a periodic box has no walls; leave out include_walls")
        return force_image(positions, radii, force, resolution=resolution,
                           normalize=normalize, max_pixels=max_pixels,
                           period=tuple(np.asarray(snapshot.box, dtype=float)))
    if not include_walls:
        return force_image(positions, radii, force, resolution=resolution,
                           normalize=normalize, max_pixels=max_pixels)
    positions, radii, force = as_disks(positions, radii, force)
    values, norm = normalized(force, normalize)
    wpos, wrad = wall_disks(snapshot.wall_positions)
    if wall_value is None:
        wall_value = float(values.max()) if values.size else 0.0
    allpos = np.concatenate([positions, wpos])
    allrad = np.concatenate([radii, wrad])
    allval = np.concatenate([values, np.full(wrad.shape[0], float(wall_value))])
    # Neighbouring wall disks touch, so each wall is painted as one connected rigid row.
    fi = force_image(allpos, allrad, allval, resolution=resolution, normalize="none",
                     max_pixels=max_pixels)
    return ForceImage(image=fi.image, mask=fi.mask, resolution=fi.resolution,
                      origin=fi.origin, normalization=norm, values=fi.values,
                      contacts=fi.contacts)
