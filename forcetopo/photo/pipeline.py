"""One photo and its options into disks and force-proxy values: the path every command takes.

:func:`photo_proxy` reads the photo (:func:`~forcetopo.photo.read_image`), picks the channel
(:func:`~forcetopo.photo.select_channel`), finds the disks (a centres CSV,
:func:`~forcetopo.photo.read_centers`; arrays; or the Hough transform,
:func:`~forcetopo.photo.detect_disks`) and computes the proxy
(:func:`~forcetopo.photo.photo_force_image`). ``forcetopo analyze`` and ``forcetopo compare``
(:func:`forcetopo.compare.photo_disks`) both call it, so one photo gives the same disks and
values in both. ``forcetopo solve`` (:func:`forcetopo.photo.solve.from_photo.solve_photo`) finds its
disks with the same :func:`read_photo_disks`.

A photo whose per-disk ``G^2`` is 0 on every disk (``mode="g2-disks"``, ``normalize="mean"``)
has no mean to normalize by: it is refused with an :class:`~forcetopo.errors.InputError`
naming the photo and what to try, rather than giving an all-zero image.

Error messages name the parameters as ``name=`` (the fields of :class:`PhotoOptions`); the
command line shows its flags instead (:func:`forcetopo.errors.flag_message`).
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass

import numpy as np

from .. import defaults
from ..errors import InputError
from .centers import read_centers
from .channels import select_channel
from .detect import detect_disks
from .proxy import PhotoForceImage, photo_force_image
from .read import read_image

__all__ = ["PhotoOptions", "photo_proxy"]


@dataclass(frozen=True)
class PhotoOptions:
    """How to turn a photo into a force proxy (defaults: :mod:`forcetopo.defaults`).

    Give the disks at most one way: ``centers``, ``disks`` or ``radius_range`` (``g2-disks``
    needs one of them; the pixel proxies use them to mask the background).

    Attributes
    ----------
    mode : {"intensity", "g2", "g2-disks"}
        The proxy (:func:`~forcetopo.photo.photo_force_image`).
    normalize : {"mean", "none"}
        Divide by the mean over particle pixels or disks, or not.
    channel : {"luminance", "red", "green", "blue"}
        Channel with the photoelastic signal (PeGS photos: green).
    centers : str, optional
        Centres CSV ``x, y, r`` [pixels]; ``{stem}`` in it is replaced by the photo's file
        name without extension.
    centers_index_base : {1, 0}
        Of the centres CSV (1: MATLAB/PeGS, the first pixel's centre is ``(1, 1)``).
    disks : (centers, radii), optional
        Disks as arrays: ``(N, 2)`` ``(row, col)`` 0-based and ``(N,)`` [pixels].
    radius_range : (float, float), optional
        Detect disks with the Hough transform, radii in this range [pixels].
    detect_channel : str, optional
        Channel for detection (default ``channel``; PeGS photos: red).
    sensitivity : float
        Hough sensitivity in ``(0, 1)``.
    contact_tolerance : float
        Disks whose edges are within this fraction of the mean radius touch.
    statistic : {"mean", "sum"}
        Per-disk mean or sum of ``G^2``.
    field : {"auto", "dark", "light"}
        Illumination (:func:`~forcetopo.photo.photo_field` for ``auto``).
    g2_blur : float
        Gaussian blur before the per-disk gradient [pixels].
    g2_clip : float
        Quantile of the disk interiors taken as the unloaded level; 1 for no clipping.
    max_pixels : int
        Refuse larger photos [pixels].
    """

    mode: str = defaults.ANALYZE_MODE
    normalize: str = defaults.NORMALIZE
    channel: str = defaults.CHANNEL
    centers: str | os.PathLike | None = None
    centers_index_base: int = defaults.CENTERS_INDEX_BASE
    disks: tuple | None = None
    radius_range: tuple[float, float] | None = None
    detect_channel: str | None = None
    sensitivity: float = defaults.SENSITIVITY
    contact_tolerance: float = defaults.CONTACT_TOLERANCE
    statistic: str = defaults.STATISTIC
    field: str = defaults.FIELD
    g2_blur: float = defaults.G2_BLUR
    g2_clip: float = defaults.G2_CLIP
    max_pixels: int = defaults.MAX_PIXELS

    def __post_init__(self) -> None:
        _check_options(self)


def _choice(name, value, allowed):
    if value not in allowed:
        raise InputError(f"{name}= must be one of {', '.join(map(str, allowed))}; got "
                         f"{value!r}")


def _check_options(o: PhotoOptions) -> None:
    """InputError naming the field (``name=``) of a bad :class:`PhotoOptions` value."""
    _choice("mode", o.mode, defaults.PHOTO_MODES)
    _choice("normalize", o.normalize, defaults.NORMALIZATIONS)
    _choice("statistic", o.statistic, defaults.STATISTICS)
    if not (math.isfinite(o.g2_blur) and o.g2_blur >= 0):
        raise InputError(f"g2_blur= must be >= 0 pixels, got {o.g2_blur}")
    if not (0 < o.g2_clip <= 1):
        raise InputError(f"g2_clip= must be a quantile in (0, 1] (1: no clipping), got "
                         f"{o.g2_clip}")
    check_disk_options(o)


def check_disk_options(o) -> None:
    """InputError naming the field (``name=``) of a bad photo, channel or disk option of
    ``o`` (:class:`PhotoOptions` or :class:`~forcetopo.photo.solve.from_photo.SolveOptions`):
    ``channel``, ``detect_channel``, ``field``, ``centers_index_base``, ``sensitivity``,
    ``contact_tolerance``, ``max_pixels``, ``radius_range``, and the disks given more than
    one way."""
    _choice("channel", o.channel, defaults.CHANNELS)
    if o.detect_channel is not None:
        _choice("detect_channel", o.detect_channel, defaults.CHANNELS)
    _choice("field", o.field, defaults.FIELDS)
    _choice("centers_index_base", o.centers_index_base, (0, 1))
    if not (0 < o.sensitivity < 1):
        raise InputError(f"sensitivity= must be in (0, 1), got {o.sensitivity}")
    tolerance = o.contact_tolerance
    if tolerance is not None and not (math.isfinite(tolerance) and tolerance >= 0):
        raise InputError(f"contact_tolerance= must be >= 0, got {tolerance}")
    if not (o.max_pixels >= 1):
        raise InputError(f"max_pixels= must be >= 1, got {o.max_pixels}")
    if o.radius_range is not None:
        lo, hi = o.radius_range
        if not (0 < lo <= hi and math.isfinite(hi)):
            raise InputError(f"radius_range= {o.radius_range!r}: need 0 < MIN <= MAX [pixels]")
    if sum(x is not None for x in (o.centers, o.disks, o.radius_range)) > 1:
        raise InputError("give the disks one way, not both: centers= (disks from a CSV), "
                         "disks= (arrays) or radius_range= (Hough detection)")


def centers_file_for(template: str | os.PathLike, path: str | os.PathLike) -> str:
    """The centres file of photo ``path``: ``template`` with ``{stem}`` replaced by the photo's
    file name without its extension (``--centers DIR/{stem}.csv``)."""
    stem = os.path.splitext(os.path.basename(path))[0]
    return os.fspath(template).replace("{stem}", stem)


def read_photo_disks(path: str, *, channel: str, centers: str | os.PathLike | None = None,
                     centers_index_base: int = defaults.CENTERS_INDEX_BASE,
                     disks: tuple | None = None,
                     radius_range: tuple[float, float] | None = None,
                     detect_channel: str | None = None,
                     sensitivity: float = defaults.SENSITIVITY,
                     max_pixels: int = defaults.MAX_PIXELS):
    """A photo's ``channel`` as intensity in ``[0, 1]`` and its disks, found one way.

    The disks come from the centres CSV ``centers``, the arrays ``disks`` or the Hough
    transform with ``radius_range`` (on ``detect_channel``, default ``channel``), tried in
    that order; the options are those of :class:`PhotoOptions`, already checked.

    Returns
    -------
    intensity : (H, W) float ndarray
    centers : (N, 2) float ndarray or None
        ``(row, col)`` 0-based [pixels]; None when no way was given.
    radii : (N,) float ndarray or None
        [pixels].

    Raises
    ------
    InputError
        An unreadable photo or centres file, empty ``disks`` or no disk detected.
    """
    raw = read_image(path, max_pixels=int(max_pixels))
    intensity = select_channel(raw, channel)
    detect = (select_channel(raw, detect_channel)
              if radius_range is not None and detect_channel else intensity)
    del raw  # the decoded photo is not needed any more (memory: see docs/analyze.md)
    found = None, None
    if centers is not None:
        found = read_centers(centers, index_base=centers_index_base, shape=intensity.shape)
    elif disks is not None:
        found = (np.asarray(disks[0], dtype=np.float64).reshape(-1, 2),
                 np.asarray(disks[1], dtype=np.float64).reshape(-1))
        if found[1].size == 0:
            raise InputError(f"{path}: no disks given; check disks=")
    elif radius_range is not None:
        found = detect_disks(detect, radius_range=tuple(radius_range), sensitivity=sensitivity)
        if found[1].size == 0:
            raise InputError(f"{path}: no disks detected; widen radius_range=, raise "
                             "sensitivity= or give centers=")
    if centers is not None or disks is not None:  # given: checked before any allocation
        from .._validation import check_disks_in_photo

        check_disks_in_photo(found[0], found[1], intensity.shape, path)
    return intensity, found[0], found[1]


def photo_proxy(path: str | os.PathLike, options: PhotoOptions | None = None,
                **changes) -> PhotoForceImage:
    """The force-proxy image of one photo, with its disks and per-disk values.

    Parameters
    ----------
    path : str or path-like
        PNG, JPEG or TIFF photo.
    options : PhotoOptions, optional
        Default ``PhotoOptions()``.
    **changes
        Fields of :class:`PhotoOptions` to change, e.g. ``mode="g2-disks"``.

    Returns
    -------
    PhotoForceImage
        Its ``image.shape`` is the photo's ``(H, W)``.

    Raises
    ------
    InputError
        A photo that cannot be read (:class:`~forcetopo.errors.FormatError`), the disks given
        more than one way, a bad centres file, no disk given or detected, ``g2-disks``
        without disks, or every disk with ``G^2 = 0`` under ``normalize="mean"``.

    Examples
    --------
    >>> pfi = photo_proxy("Step09-0001.jpg", mode="g2-disks", channel="green",
    ...                   centers="Step09-0001_centers.txt")          # doctest: +SKIP
    >>> pfi.disk_values.mean()                                        # doctest: +SKIP
    1.0
    """
    o = PhotoOptions() if options is None else options
    if changes:
        o = dataclasses.replace(o, **changes)
    path = os.fspath(path)
    intensity, centers, radii = read_photo_disks(
        path, channel=o.channel,
        centers=None if o.centers is None else centers_file_for(o.centers, path),
        centers_index_base=o.centers_index_base, disks=o.disks, radius_range=o.radius_range,
        detect_channel=o.detect_channel, sensitivity=o.sensitivity, max_pixels=o.max_pixels)
    if radii is None and o.mode == "g2-disks":
        raise InputError(f"{path}: mode='g2-disks' needs disks: give centers= (a centres "
                         "CSV) or radius_range= (Hough detection)")
    pfi = photo_force_image(intensity, mode=o.mode, centers=centers, radii=radii,
                            normalize=o.normalize, contact_tolerance=o.contact_tolerance,
                            statistic=o.statistic, blur=o.g2_blur, clip=o.g2_clip,
                            field=o.field)
    if o.mode == "g2-disks" and o.normalize == "mean" and not pfi.normalization > 0:
        raise InputError(f"{path}: every disk has G^2 = 0, so G^2/<G^2> is undefined; check "
                         "channel= (the one with the fringes) or use g2_clip=1")
    return pfi
