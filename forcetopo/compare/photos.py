"""Betti curves of a photoelastic photo, on the simulation's ``F̄`` axis and raster.

Two steps, both through the public raster and homology API:

1. :func:`photo_disks` — the disks of a photo (a centres CSV, given arrays, or found in the
   photo: ``find_disks`` by default, the older Hough transform with ``detector="hough"``)
   and their force proxy ``f̄ = G²/<G²>`` (``g2-disks``, the mean over the disks), plus the
   contact pairs, exactly as ``forcetopo analyze --mode g2-disks`` makes them: both read
   photos through :func:`forcetopo.analyze.photos.read_photo`.
2. :func:`disk_betti_curves` — paint those disks with ``f̄`` and count ``B0`` and ``B1`` at
   every threshold. By default the disks are repainted at the simulation's resolution
   (pixels per mean diameter ``d_ave = 2 <r>``) with the same painting kernel
   (:func:`forcetopo.raster.paint_disks`) and the same ``min_hole_area``, so both sides of a
   comparison are imaged by one rule; ``resolution=None`` keeps the photo's own pixels
   (the image ``forcetopo analyze`` thresholds).

See ``docs/compare.md``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from .. import defaults
from ..errors import InputError
from ..photo import PhotoOptions

__all__ = ["PhotoDisks", "PhotoCurves", "photo_options", "photo_disks", "disk_betti_curves",
           "photo_curves"]

#: Background pixels around the repainted disks [pixels].
_MARGIN = 2


@dataclass(frozen=True)
class PhotoDisks:
    """The disks of one photo and their normalized force proxy.

    Attributes
    ----------
    path : str
        The photo.
    shape : tuple of int
        ``(H, W)`` of the photo [pixels].
    centers : (N, 2) ndarray of float64
        ``(row, col)``, 0-based [pixels].
    radii : (N,) ndarray of float64
        [pixels]
    g2 : (N,) ndarray of float64
        Per-disk ``G²`` before normalization (``forcetopo.photo.disk_g2``)
        [intensity² / pixel² for ``statistic="mean"``].
    f_bar : (N,) ndarray of float64
        ``g2 / <g2>`` over the disks: the normalized force proxy [1].
    contacts : (M, 2) ndarray of int64
        Disk pairs that touch (edges within the contact tolerance).
    field : str
        ``"dark"`` or ``"light"``: the illumination used.
    field_reason : str
        ``"given"``, or what ``field="auto"`` chose it on
        (:meth:`forcetopo.photo.FieldEvidence.describe`).
    detection : dict or None
        How the disks were had (:meth:`forcetopo.analyze.photos.Detection.as_dict`: method,
        count, radii, range searched, the warning when disks were plainly missed).
    """

    path: str
    shape: tuple
    centers: np.ndarray
    radii: np.ndarray
    g2: np.ndarray
    f_bar: np.ndarray
    contacts: np.ndarray
    field: str
    field_reason: str = "given"
    detection: dict | None = None

    @property
    def warnings(self) -> tuple:
        """The detection's warning, if any."""
        w = None if self.detection is None else self.detection.get("warning")
        return (w,) if w else ()

    @property
    def n(self) -> int:
        """Number of disks N."""
        return int(self.radii.shape[0])

    @property
    def pixels_per_diameter(self) -> float:
        """Mean disk diameter ``2 <r>`` [pixels]: the photo's pixels per d_ave."""
        return 2.0 * float(np.mean(self.radii))


@dataclass(frozen=True)
class PhotoCurves:
    """Betti numbers of a photo's force image at every threshold.

    Attributes
    ----------
    path : str
    thresholds : (T,) ndarray of float64
        ``F̄ = G²/<G²>`` thresholds; the foreground is ``f̄ > t`` [1].
    b0, b1 : (T,) ndarray of int64
        Components; holes of at least ``min_hole_area`` pixels.
    b1_raw : (T,) ndarray of int64
        All holes.
    n_disks : int
        N, the number of disks the curves are divided by.
    resolution : float
        Pixels per d_ave of the image thresholded (the photo's own ``2 <r>`` when it was not
        repainted).
    repainted : bool
        Whether the disks were repainted at ``resolution`` (else the photo's own pixels).
    min_hole_area : int
        [pixels of that image]
    """

    path: str
    thresholds: np.ndarray
    b0: np.ndarray
    b1: np.ndarray
    b1_raw: np.ndarray
    n_disks: int
    resolution: float
    repainted: bool
    min_hole_area: int

    def per_disk(self, quantity: str) -> np.ndarray:
        """``B0/N`` (``"b0"``) or ``B1/N`` (``"b1"``) [1]."""
        if quantity not in ("b0", "b1"):
            raise InputError(f"quantity must be 'b0' or 'b1', got {quantity!r}")
        return getattr(self, quantity) / float(self.n_disks)


def photo_options(*, channel: str = defaults.CHANNEL,
                  centers: str | os.PathLike | None = None,
                  disks: tuple[np.ndarray, np.ndarray] | None = None,
                  radius_range: tuple[float, float] | None = None,
                  detect_channel: str | None = None, sensitivity: float | None = None,
                  index_base: int = defaults.CENTERS_INDEX_BASE,
                  contact_tolerance: float | None = None,
                  statistic: str = defaults.STATISTIC, blur: float | None = None,
                  clip: float | None = None, field: str = defaults.FIELD,
                  max_pixels: int | None = None) -> PhotoOptions:
    """The :class:`forcetopo.photo.PhotoOptions` of :func:`photo_disks`'s keywords (None:
    the default)."""
    chosen = {name: value for name, value in (
        ("sensitivity", sensitivity), ("contact_tolerance", contact_tolerance),
        ("g2_blur", blur), ("g2_clip", clip), ("max_pixels", max_pixels))
        if value is not None}
    return PhotoOptions(channel=channel, centers=centers, centers_index_base=index_base,
                        disks=disks, radius_range=radius_range,
                        detect_channel=detect_channel, statistic=statistic, field=field,
                        **chosen)


def photo_disks(path: str | os.PathLike, *, options: PhotoOptions | None = None,
                detector: str = "find", **keywords) -> PhotoDisks:
    """Disks of a photo and their per-disk ``G²`` force proxy, normalized by its mean.

    Parameters
    ----------
    path : str or path-like
        PNG, JPEG or TIFF photo (``forcetopo.photo.read_image``).
    options : forcetopo.photo.PhotoOptions, optional
        All of the keywords below at once (its ``mode`` and ``normalize`` are set to
        ``g2-disks`` and ``mean``); then the keywords are not used.
    detector : {"find", "hough"}
        Without ``centers`` or ``disks``: find the disks with
        :func:`forcetopo.photo.find_disks` (default; in ``radius_range``, or a range
        estimated from the photo) or with the older Hough transform (``radius_range``
        needed).
    **keywords
        Of :func:`photo_options`:
    channel, centers, disks, radius_range, detect_channel
        As in :class:`forcetopo.photo.PhotoOptions` (``{stem}`` in ``centers`` is the
        photo's file name without extension); at most one of ``centers``, ``disks``,
        ``radius_range`` (the range the detector searches [pixels]).
    sensitivity : float, optional
        Detector sensitivity (default ``forcetopo.defaults.SENSITIVITY``).
    index_base : {1, 0}
        Of the centres CSV (1: MATLAB/PeGS).
    contact_tolerance : float, optional
        Disks whose edges are within this fraction of the mean radius touch (default
        ``forcetopo.defaults.CONTACT_TOLERANCE``).
    statistic, blur, clip, field
        Of the per-disk ``G²`` (``forcetopo.photo.disk_g2``; ``docs/photoelastic.md``).
    max_pixels : int, optional
        Refuse larger photos (default ``forcetopo.defaults.MAX_PIXELS``).

    Returns
    -------
    PhotoDisks

    Raises
    ------
    InputError
        The disks given more than one way; a photo that cannot be read (``FormatError``), a
        bad centres file, no disk found, ``detector="hough"`` without ``radius_range``, or
        every disk with ``G² = 0`` (nothing to normalize by).
    """
    import dataclasses

    from ..analyze.photos import read_photo

    path = os.fspath(path)
    if options is None:
        options = photo_options(**keywords)
    options = dataclasses.replace(options, mode="g2-disks", normalize="mean")
    read = read_photo(path, options, detector=detector)
    pfi = read.force
    return PhotoDisks(path=path, shape=tuple(pfi.image.shape),
                      centers=np.asarray(pfi.centers, dtype=np.float64),
                      radii=np.asarray(pfi.radii, dtype=np.float64),
                      g2=np.asarray(pfi.raw_disk_values, dtype=np.float64),
                      f_bar=np.asarray(pfi.disk_values, dtype=np.float64),
                      contacts=np.asarray(pfi.contacts, dtype=np.int64),
                      field=str(pfi.field), field_reason=str(read.field_reason),
                      detection=None if read.detection is None else read.detection.as_dict())


def paint_photo_disks(disks: PhotoDisks, resolution: float | None
                      ) -> tuple[np.ndarray, float]:
    """The image of a photo's disks painted with ``f̄`` and its pixels per mean diameter.

    ``resolution`` [pixels per ``2 <r>``]: repaint at that scale, centres and radii scaled
    about the disks' bounding box with a margin of 2 pixels; ``None``: the photo's own pixels.
    The photo's contact pairs (``disks.contacts``) are the pairs joined, at either scale.
    """
    from ..raster import paint_disks

    native = 2.0 * float(np.mean(disks.radii))
    if resolution is None:
        res, shape, centers, radii = native, disks.shape, disks.centers, disks.radii
    else:
        res = float(resolution)
        if not (math.isfinite(res) and res > 0):
            raise InputError(f"resolution must be > 0 pixels per d_ave, got {resolution}")
        scale = res / native
        low = np.min(disks.centers - disks.radii[:, None], axis=0)
        high = np.max(disks.centers + disks.radii[:, None], axis=0)
        centers = (disks.centers - low) * scale + _MARGIN
        radii = disks.radii * scale
        shape = tuple(int(math.ceil(v)) + 2 * _MARGIN + 1 for v in (high - low) * scale)
    image, _, _ = paint_disks(shape, centers, radii, disks.f_bar, contacts=disks.contacts)
    return image, res


def disk_betti_curves(disks: PhotoDisks, thresholds: np.ndarray, *,
                      resolution: float | None = defaults.RESOLUTION,
                      min_hole_area: int | None = None) -> PhotoCurves:
    """``B0`` and ``B1`` of a photo's disks painted with ``f̄``, at every threshold.

    Parameters
    ----------
    disks : PhotoDisks
    thresholds : (T,) array_like of float
        ``F̄`` thresholds; the foreground is ``f̄ > t`` [1].
    resolution : float or None, optional
        Repaint the disks at this many pixels per mean diameter ``2 <r>`` (the simulation's
        pixels per d_ave; default 10). ``None``: the photo's own pixels, as
        ``forcetopo analyze`` paints it.
    min_hole_area : int, optional
        [pixels of the painted image]; default ``forcetopo.homology.min_hole_area_for`` of
        the image's pixels per d_ave, i.e. 0.05 d_ave² on both sides.

    Returns
    -------
    PhotoCurves

    Notes
    -----
    The photo's contact pairs (``disks.contacts``, found at its own resolution with the
    contact tolerance) are the pairs joined in the painting, at either resolution. A disk's
    centre and radius are scaled by ``resolution / (2 <r>)`` about the disks' bounding box.
    """
    from ..homology import betti_curve, min_hole_area_for

    t = np.asarray(thresholds, dtype=np.float64)
    image, res = paint_photo_disks(disks, resolution)
    hole = int(min_hole_area_for(res)) if min_hole_area is None else int(min_hole_area)
    curve = betti_curve(image, t, min_hole_area=hole)
    return PhotoCurves(path=disks.path, thresholds=t, b0=curve.b0.astype(np.int64),
                       b1=curve.b1.astype(np.int64), b1_raw=curve.b1_raw.astype(np.int64),
                       n_disks=disks.n, resolution=res, repainted=resolution is not None,
                       min_hole_area=hole)


def photo_curves(path: str | os.PathLike, thresholds: np.ndarray, *,
                 resolution: float | None = defaults.RESOLUTION, min_hole_area: int | None = None,
                 **disk_options) -> tuple[PhotoDisks, PhotoCurves]:
    """:func:`photo_disks` then :func:`disk_betti_curves`: a photo's Betti curves.

    Parameters
    ----------
    path : str or path-like
    thresholds : (T,) array_like of float
        [1]
    resolution, min_hole_area
        See :func:`disk_betti_curves`.
    **disk_options
        Keywords of :func:`photo_disks` (``channel``, ``centers``, ``radius_range``, ...).

    Returns
    -------
    (PhotoDisks, PhotoCurves)
    """
    disks = photo_disks(path, **disk_options)
    return disks, disk_betti_curves(disks, thresholds, resolution=resolution,
                                    min_hole_area=min_hole_area)
