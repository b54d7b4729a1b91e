"""Betti numbers of binary images and Betti curves of grey images (closed-pixel convention).

See ``docs/homology.md`` for the convention, the algorithm and the ``min_hole_area`` default.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .. import defaults
from ..errors import InputError
from . import _kernels
from .._validation import (as_binary, as_image, as_min_hole_area, as_thresholds,
                           check_homology_size)

__all__ = ["DEFAULT_MIN_HOLE_AREA", "BettiCurve", "betti", "betti_curve", "min_hole_area_for"]

#: Pore-size rule behind :func:`min_hole_area_for`: holes smaller than this fraction of a
#: d_ave**2 are ignored (the pore between three equal touching disks has area 0.040 d_ave**2,
#: the one inside a square of four 0.215 d_ave**2).
PORE_AREA_FRACTION = defaults.PORE_AREA_FRACTION


def min_hole_area_for(resolution: float) -> int:
    """Smallest hole area worth counting at a resolution, ``ceil(0.05 * resolution**2)``.

    Parameters
    ----------
    resolution : float
        Pixels per d_ave [pixels / d_ave].

    Returns
    -------
    int
        A ``min_hole_area`` [pixels] that drops the pores between three touching disks and
        keeps those inside four, as painted by :func:`forcetopo.raster.force_image`
        (measured by ``benchmarks/homology_pores.py``, see ``docs/homology.md``).

    Examples
    --------
    >>> from forcetopo.homology import min_hole_area_for
    >>> min_hole_area_for(10), min_hole_area_for(20)
    (5, 20)
    """
    try:
        res = float(resolution)
    except (TypeError, ValueError):
        raise InputError(f"resolution must be a number of pixels per d_ave, got "
                         f"{resolution!r}") from None
    if not (np.isfinite(res) and res > 0):
        raise InputError(f"resolution must be finite and > 0 pixels per d_ave, got {res}")
    return int(np.ceil(PORE_AREA_FRACTION * res * res - 1e-9))


#: Default ``min_hole_area`` of :func:`betti_curve` [pixels]: holes of fewer background
#: pixels are not counted in ``b1`` (``b1_raw`` counts them).  It is
#: ``min_hole_area_for(10)``, for force images at the default 10 pixels per d_ave: there
#: the pore between three touching disks is at most 1 pixel (2 % of the time a hole at all),
#: the pore inside a square of four at least 10 pixels (docs/homology.md).
DEFAULT_MIN_HOLE_AREA: int = defaults.MIN_HOLE_AREA



class BettiCurve(NamedTuple):
    """Betti numbers of the superlevel sets ``image > t`` of a grey image, one per threshold.

    Attributes
    ----------
    thresholds : (T,) ndarray of float64
        The thresholds, in the order given [image units].
    b0 : (T,) ndarray of int64
        Number of 8-connected foreground components at each threshold.
    b1 : (T,) ndarray of int64
        Number of holes of at least ``min_hole_area`` pixels at each threshold.
    b1_raw : (T,) ndarray of int64
        Number of all holes (4-connected background components not reaching the outside).
    foreground : (T,) ndarray of int64
        Number of foreground pixels (value strictly greater than the threshold) [pixels].
    min_hole_area : int
        Holes with fewer background pixels than this are left out of ``b1`` [pixels].
    b1_wrap : (T,) ndarray of int64 or None
        Periodic images only (None otherwise): the torus's own loops, independent loops of
        the foreground winding around the torus (0, 1 or 2); ``b1`` and ``b1_raw`` then
        count the network loops, those that bound a region of the torus
        (``docs/homology.md``, "Periodic images").
    """

    thresholds: np.ndarray
    b0: np.ndarray
    b1: np.ndarray
    b1_raw: np.ndarray
    foreground: np.ndarray
    min_hole_area: int
    b1_wrap: np.ndarray | None = None


def _level_dtype(n_thresholds: int) -> type:
    if n_thresholds <= np.iinfo(np.uint8).max:
        return np.uint8
    if n_thresholds <= np.iinfo(np.uint16).max:
        return np.uint16
    return np.int32


def _keys(values: np.ndarray) -> np.ndarray:
    """Integers equal where the values are equal (bit patterns of floats; -0.0 and 0.0
    differ, which only costs one extra level lookup)."""
    if values.dtype == np.float64:
        return values.view(np.int64)
    if values.dtype == np.float32:
        return values.view(np.int32)
    return values


def _level_table(thresholds: np.ndarray) -> tuple[np.ndarray, float]:
    """Lookup table of threshold counts on a uniform grid, 16 cells per threshold (see
    ``_kernels._level_of``): ``n_cells + 1`` counts and the cells per unit of value."""
    n_cells = min(16 * thresholds.size, 1 << 20)
    with np.errstate(over="ignore"):
        span = float(thresholds[-1] - thresholds[0])
    cells_per_unit = n_cells / span if span > 0 else 0.0
    if thresholds.size < 2 or not (np.isfinite(span) and 0 < cells_per_unit < np.inf):
        return np.zeros(2, dtype=np.int64), 0.0  # binary search instead
    grid = np.arange(n_cells + 1, dtype=np.float64)
    grid /= cells_per_unit
    grid += thresholds[0]
    lut = np.searchsorted(thresholds, grid, side="left")
    lut[-1] = thresholds.size
    return lut, cells_per_unit


def _betti_by_threshold(values: np.ndarray, shape: tuple[int, int], thresholds: np.ndarray,
                        min_hole_area: int):
    """(b0, b1, b1_raw, foreground) at each of the strictly increasing ``thresholds``."""
    height, width = shape
    n_levels = thresholds.size
    # no hole has more pixels than the image: larger values (even beyond int64) mean the same
    min_hole_area = min(min_hole_area, height * width + 1)
    level_dtype = _level_dtype(n_levels)
    # runs: maximal horizontal segments of equal level (worst case one per pixel)
    run_start = np.empty(height * width + 1, dtype=np.int32)
    run_level = np.empty(height * width + 1, dtype=level_dtype)
    row_first = np.empty(height + 1, dtype=np.int32)
    lut, cells_per_unit = _level_table(thresholds)
    n_runs = _kernels.find_runs(_keys(values), values, thresholds, lut, cells_per_unit, height,
                                width, run_start, run_level, row_first)
    run_start = run_start[:n_runs + 1].copy()
    run_level = run_level[:n_runs].copy()
    # Euler histograms, plateau regions and the adjacencies between them
    hist_v, hist_e, hist_f = (np.empty(n_levels + 1, dtype=np.int64) for _ in range(3))
    edge_count = np.empty(n_levels, dtype=np.int64)
    region = np.empty(n_runs, dtype=np.int32)
    _kernels.sweep_lines(height, width, run_start, run_level, row_first, n_levels, region,
                         hist_v, hist_e, hist_f, edge_count)
    region_size = np.empty(n_runs, dtype=np.int32)
    region_level = np.empty(n_runs, dtype=level_dtype)
    region_border = np.empty(n_runs, dtype=np.bool_)
    n_regions = _kernels.label_regions(height, width, run_start, run_level, region,
                                       region_size, region_level, region_border)
    edge_starts = np.zeros(n_levels + 1, dtype=np.int64)
    np.cumsum(edge_count, out=edge_starts[1:])
    n_edges = int(edge_starts[-1])
    edge_a = np.empty(n_edges, dtype=np.int32)
    edge_b = np.empty(n_edges, dtype=np.int32)
    _kernels.fill_edges(height, width, run_start, run_level, row_first, n_levels, region,
                        edge_starts[:-1].copy(), edge_a, edge_b)
    del run_start, run_level, region
    region_size = region_size[:n_regions]
    region_border = region_border[:n_regions]
    region_order = np.empty(n_regions, dtype=np.int32)
    region_starts = np.empty(n_levels + 2, dtype=np.int64)
    _kernels.bucket_order(region_level[:n_regions], n_levels, region_order, region_starts)
    parent = np.empty(n_regions + 1, dtype=np.int32)
    b1_raw = np.empty(n_levels, dtype=np.int64)
    b1 = np.empty(n_levels, dtype=np.int64)
    _kernels.holes_by_level(n_levels, region_size, region_border, region_order,
                            region_starts, edge_a, edge_b, edge_starts, min_hole_area,
                            parent, b1_raw, b1)
    # Euler characteristic at threshold index k: cells whose entry level exceeds k
    euler = np.cumsum((hist_v - hist_e + hist_f)[::-1])[::-1][1:]
    foreground = np.cumsum(hist_f[::-1])[::-1][1:]
    b0 = euler + b1_raw
    return b0, b1, b1_raw, foreground


_HALF = np.array([0.5])


def betti(binary: ArrayLike, *, min_hole_area: int = 0,
          periodic: bool = False) -> tuple[int, int]:
    """Betti numbers ``(b0, b1)`` of a binary image, pixels being closed unit squares.

    Parameters
    ----------
    binary : (H, W) array_like of bool
        Foreground mask. Numeric arrays are accepted if they hold only 0 and 1.
    min_hole_area : int, optional
        Holes with fewer background pixels than this are not counted [pixels]. Default 0:
        every hole counts.
    periodic : bool, optional
        The image is a torus (last row touching the first, last column the first); ``b1``
        is then the number of network loops, and the torus's own loops are left out
        (:func:`~forcetopo.homology.torus_betti` gives them too).

    Returns
    -------
    b0 : int
        Number of foreground components, 8-connected (pixels touching at a corner connect).
    b1 : int
        Number of holes: 4-connected background components that do not reach the outside of
        the image (the image is padded with background).

    Raises
    ------
    InputError
        If ``binary`` is not 2-D, is empty, or holds values other than 0/1.

    Notes
    -----
    ``b0 - b1`` is the Euler number of the union of the closed foreground pixels, as
    ``skimage.measure.euler_number(binary, connectivity=2)``.

    Examples
    --------
    >>> import numpy as np
    >>> from forcetopo.homology import betti
    >>> betti(np.array([[1, 1, 1], [1, 0, 1], [1, 1, 1]], dtype=bool))
    (1, 1)
    >>> betti(np.eye(2, dtype=bool))  # two pixels touching at a corner
    (1, 0)
    """
    if periodic:
        from .torus import torus_betti

        b = torus_betti(binary, min_hole_area=min_hole_area)
        return b.b0, b.b1
    mask = as_binary(binary)
    min_area = as_min_hole_area(min_hole_area)
    shape = mask.shape
    check_homology_size(shape, "binary")
    b0, b1, _, _ = _betti_by_threshold(mask.ravel(), shape, _HALF, min_area)
    return int(b0[0]), int(b1[0])


def betti_curve(image: ArrayLike, thresholds: ArrayLike, *,
                min_hole_area: int = DEFAULT_MIN_HOLE_AREA,
                periodic: bool = False) -> BettiCurve:
    """Betti numbers of ``image > t`` for every threshold ``t``, in one pass over the image.

    Parameters
    ----------
    image : (H, W) array_like of float, int or bool
        Grey image, e.g. a force image of ``F/<F>`` [image units].
    thresholds : (T,) array_like of float
        Thresholds [image units], finite, any order, repeats allowed; results follow the
        given order.
    min_hole_area : int, optional
        Holes with fewer background pixels than this are left out of ``b1`` (``b1_raw``
        keeps them) [pixels]. Default :data:`DEFAULT_MIN_HOLE_AREA`, chosen for about 10
        pixels per d_ave so that the pores between three touching disks are not counted.
    periodic : bool, optional
        The image is a torus (a periodic box: :attr:`forcetopo.raster.ForceImage.periodic`):
        foreground and background connect across the seams, ``b1``/``b1_raw`` count the
        network loops and ``b1_wrap`` the torus's own loops (``docs/homology.md``,
        "Periodic images"). Pixel by pixel: O(HW log HW).

    Returns
    -------
    BettiCurve
        ``thresholds``, ``b0``, ``b1``, ``b1_raw``, ``foreground`` (each ``(T,)``),
        ``min_hole_area`` and ``b1_wrap`` (periodic images; None otherwise).

    Raises
    ------
    InputError
        If ``image`` is not 2-D, is empty or holds NaN/inf, if ``thresholds`` is empty,
        not 1-D or not finite, or if ``min_hole_area`` is negative (an
        :class:`~forcetopo.homology.InputTypeError`, also a ``TypeError``, for arrays of the
        wrong kind and a non-integer ``min_hole_area``).

    Notes
    -----
    Foreground at threshold ``t`` is the set of pixels with value strictly greater than
    ``t``, compared in float64 (``image > np.float64(t)``, also for float32 images, and
    integers beyond 2**53 after rounding, as NumPy compares them); pixels
    are closed unit squares, so foreground is 8-connected and holes are
    4-connected background components not reaching the outside. ``b1`` comes from a
    union-find over background pixels in increasing threshold order (with a node for the
    outside, which also gives the hole areas), ``b0`` from the Euler characteristic of the
    closed-pixel complex: ``b0 = V - E + F + b1_raw``. The union-find works on runs (maximal
    horizontal segments of equal threshold level), several times fewer than pixels in force
    images. Time O(HW log T). Memory beyond the image: 5 bytes per pixel (6 with more than
    255 thresholds, 8 with more than 65535) plus about 30 bytes per run, so about 0.7x a
    float64 force image and at most ~31 bytes per pixel (noise, one run per pixel), plus a
    threshold lookup table of at most 16 MiB (16 cells per threshold, up to 2**20).

    References
    ----------
    L. Kondic et al., "Topology of force networks in compressed granular media",
    EPL 97, 54001 (2012).

    Examples
    --------
    >>> import numpy as np
    >>> from forcetopo.homology import betti_curve
    >>> img = np.array([[2, 2, 2], [2, 1, 2], [2, 2, 2]], dtype=float)
    >>> curve = betti_curve(img, [0.5, 1.5, 2.5], min_hole_area=0)
    >>> curve.b0.tolist(), curve.b1.tolist()
    ([1, 1, 0], [0, 1, 0])
    """
    img = as_image(image)
    thr = as_thresholds(thresholds)
    min_area = as_min_hole_area(min_hole_area)
    check_homology_size(img.shape, "image")
    unique, inverse = np.unique(thr, return_inverse=True)
    inverse = inverse.ravel()
    if periodic:
        from .torus import torus_betti_arrays, torus_values

        b0, b1, b1_raw, wrap, foreground = torus_betti_arrays(torus_values(img), img.shape,
                                                              unique, min_area)
        return BettiCurve(thresholds=thr, b0=b0[inverse], b1=b1[inverse],
                          b1_raw=b1_raw[inverse], foreground=foreground[inverse],
                          min_hole_area=min_area, b1_wrap=wrap[inverse])
    b0, b1, b1_raw, foreground = _betti_by_threshold(img.ravel(), img.shape, unique, min_area)
    return BettiCurve(thresholds=thr, b0=b0[inverse], b1=b1[inverse], b1_raw=b1_raw[inverse],
                      foreground=foreground[inverse].astype(np.int64), min_hole_area=min_area)
