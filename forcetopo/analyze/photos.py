"""One photo into its disks, its field and its force proxy: the path ``analyze`` and
``compare`` share.

The disks are given (a centres CSV or arrays) or found in the photo. Found, by default, by
:func:`forcetopo.photo.find_disks`, the detector of ``forcetopo detect`` and ``forcetopo
solve`` (``radius_range`` bounds its search; without it the range is estimated from the
photo); ``detector="hough"`` keeps the older OpenCV Hough transform
(:func:`forcetopo.photo.detect_disks`, ``radius_range`` required). How the disks were had is
kept as a :class:`Detection` (count, radii, range searched, and the warning when the photo
plainly holds more disks than were found). With ``field="auto"`` the field is chosen once,
by :func:`forcetopo.photo.field_evidence`, and its reason kept. The proxy is then
:func:`forcetopo.photo.photo_force_image`, as :func:`forcetopo.photo.photo_proxy` makes it;
a ``g2-disks`` photo whose disks all have ``G^2 = 0`` is refused alike.

See ``docs/analyze.md`` and ``docs/compare.md``.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..photo import PhotoOptions

__all__ = ["DETECTORS", "DEFAULT_DETECTOR", "Detection", "PhotoRead", "read_photo",
           "photo_summary"]

#: Disk detectors: ``find`` (:func:`forcetopo.photo.find_disks`, radii at the disk's edge,
#: missed disks warned) and ``hough`` (the older :func:`forcetopo.photo.detect_disks`).
DETECTORS = ("find", "hough")
#: The detector used when the disks are not given.
DEFAULT_DETECTOR = "find"


@dataclass(frozen=True)
class Detection:
    """How a photo's disks were had.

    Attributes
    ----------
    method : {"centers", "disks", "find_disks", "hough"}
        A centres CSV, arrays, or a detector.
    n : int
        Number of disks.
    channel : str or None
        Channel the disks were detected in (None when given).
    radius_range : (float, float) or None
        Radii searched [pixels] (None when given).
    radius_estimated : bool
        Whether ``find_disks`` estimated the range from the photo.
    radius_median, radius_min, radius_max : float
        Of the disks [pixels].
    polarity : str or None
        ``find_disks``: disks ``bright`` or ``dark`` against the background.
    missed_regions : int or None
        ``find_disks``: disk-sized regions of foreground no disk covers.
    warning : str or None
        One line when the photo plainly holds more disks than were found.
    source : str or None
        The centres CSV.
    """

    method: str
    n: int
    radius_median: float
    radius_min: float
    radius_max: float
    channel: str | None = None
    radius_range: tuple | None = None
    radius_estimated: bool = False
    polarity: str | None = None
    missed_regions: int | None = None
    warning: str | None = None
    source: str | None = None

    def as_dict(self) -> dict:
        """The record written to ``analyze.json`` and ``compare.json``."""
        record = dataclasses.asdict(self)
        if self.radius_range is not None:
            record["radius_range"] = [float(r) for r in self.radius_range]
        return record

    @classmethod
    def from_dict(cls, record: dict) -> "Detection":
        """The :class:`Detection` of :meth:`as_dict`'s record."""
        fields = dict(record)
        if fields.get("radius_range") is not None:
            fields["radius_range"] = tuple(fields["radius_range"])
        return cls(**fields)

    def describe(self) -> str:
        """One line for a summary, e.g. ``29 disks found by find_disks in the red channel
        (radii 45.6-116.8 px searched, estimated; median radius 60.3 px)``."""
        radii = f"median radius {self.radius_median:.1f} px"
        if self.method in ("centers", "disks"):
            where = f" from {self.source}" if self.source else " given"
            return f"{self.n} disks{where} ({radii})"
        lo, hi = self.radius_range
        searched = f"radii {lo:.1f}-{hi:.1f} px searched"
        if self.radius_estimated:
            searched += ", estimated"
        return (f"{self.n} disks found by {self.method} in the {self.channel} channel "
                f"({searched}; {radii})")


@dataclass(frozen=True)
class PhotoRead:
    """A photo's force proxy, how its disks were had and why its field was chosen.

    Attributes
    ----------
    force : forcetopo.photo.PhotoForceImage
    detection : Detection or None
        None for a photo analysed without disks.
    field_reason : str or None
        ``g2-disks``: :meth:`forcetopo.photo.FieldEvidence.describe` when ``field="auto"``
        chose, ``"given"`` otherwise; None for the pixel proxies.
    """

    force: object
    detection: Detection | None
    field_reason: str | None

    @property
    def field(self) -> str | None:
        """``"dark"`` or ``"light"`` (``g2-disks``), else None."""
        return self.force.field

    @property
    def warnings(self) -> tuple:
        """The detection's warning, if any."""
        w = None if self.detection is None else self.detection.warning
        return (w,) if w else ()


def _record(method, radii, **fields) -> Detection:
    radii = np.asarray(radii, dtype=np.float64)
    return Detection(method=method, n=int(radii.size), radius_median=float(np.median(radii)),
                     radius_min=float(radii.min()), radius_max=float(radii.max()), **fields)


def _found_disks(path, detect, o: PhotoOptions, channel):
    """The disks ``find_disks`` finds in ``detect``, and their :class:`Detection`."""
    from ..photo.disk_detection import find_photo_disks

    found = find_photo_disks(path, detect, o.radius_range, o.sensitivity, channel)
    record = _record("find_disks", found.radii, channel=channel,
                     radius_range=tuple(float(r) for r in found.radius_range),
                     radius_estimated=o.radius_range is None, polarity=found.polarity,
                     missed_regions=int(found.missed_regions), warning=found.warning)
    return found.centers, found.radii, record


def read_photo(path: str | os.PathLike, options: PhotoOptions | None = None, *,
               detector: str = DEFAULT_DETECTOR) -> PhotoRead:
    """A photo's force proxy, its disks given or found, its field given or chosen.

    Parameters
    ----------
    path : str or path-like
        PNG, JPEG or TIFF photo.
    options : forcetopo.photo.PhotoOptions, optional
        The proxy, channel and disks. Without ``centers`` or ``disks`` the disks are found
        in ``detect_channel`` (default ``channel``) for ``mode="g2-disks"`` always, for the
        pixel proxies only when ``radius_range`` is given (they use disks only to mask the
        background). ``radius_range`` [pixels] bounds the detector's search.
    detector : {"find", "hough"}
        ``find`` (default): :func:`forcetopo.photo.find_disks`, the range estimated when not
        given; ``hough``: :func:`forcetopo.photo.detect_disks`, ``radius_range`` needed.

    Returns
    -------
    PhotoRead

    Raises
    ------
    InputError
        An unreadable photo or centres file, bad options, no disk found, ``hough`` without
        ``radius_range``, or every disk with ``G^2 = 0`` under ``mode="g2-disks"`` and
        ``normalize="mean"``.
    """
    from ..photo import field_evidence, photo_force_image, read_image, select_channel
    from ..photo.pipeline import centers_file_for, read_photo_disks

    o = PhotoOptions() if options is None else options
    if detector not in DETECTORS:
        raise InputError(f"detector= must be one of {', '.join(DETECTORS)}; got {detector!r}")
    path = os.fspath(path)
    given = o.centers is not None or o.disks is not None
    if detector == "hough" and not given and o.mode == "g2-disks" and o.radius_range is None:
        raise InputError(f"{path}: detector='hough' needs radius_range= (MIN, MAX) [pixels]; "
                         "or use the default detector, which estimates it")
    channel = o.detect_channel or o.channel
    detection = None
    if given or detector == "hough":
        centers_path = None if o.centers is None else centers_file_for(o.centers, path)
        intensity, centers, radii = read_photo_disks(
            path, channel=o.channel, centers=centers_path,
            centers_index_base=o.centers_index_base, disks=o.disks,
            radius_range=o.radius_range, detect_channel=o.detect_channel,
            sensitivity=o.sensitivity, max_pixels=o.max_pixels)
        if radii is not None:
            if given:
                detection = _record("centers" if centers_path else "disks", radii,
                                    source=centers_path)
            else:
                detection = _record("hough", radii, channel=channel,
                                    radius_range=tuple(float(r) for r in o.radius_range))
    else:
        raw = read_image(path, max_pixels=int(o.max_pixels))
        intensity = select_channel(raw, o.channel)
        centers = radii = None
        if o.mode == "g2-disks" or o.radius_range is not None:
            detect = select_channel(raw, o.detect_channel) if o.detect_channel else intensity
            del raw
            centers, radii, detection = _found_disks(path, detect, o, channel)
            del detect
        else:
            del raw
    field, reason = o.field, None
    if o.mode == "g2-disks":
        reason = "given"
        if o.field == "auto":
            evidence = field_evidence(intensity, centers, radii)
            field, reason = evidence.field, evidence.describe()
    pfi = photo_force_image(intensity, mode=o.mode, centers=centers, radii=radii,
                            normalize=o.normalize, contact_tolerance=o.contact_tolerance,
                            statistic=o.statistic, blur=o.g2_blur, clip=o.g2_clip,
                            field=field)
    if o.mode == "g2-disks" and o.normalize == "mean" and not pfi.normalization > 0:
        raise InputError(f"{path}: every disk has G^2 = 0, so G^2/<G^2> is undefined; check "
                         "channel= (the one with the fringes) or use g2_clip=1")
    return PhotoRead(force=pfi, detection=detection, field_reason=reason)


def photo_summary(path: str, detection: dict | None, field: str | None,
                  field_reason: str | None) -> str:
    """The line ``analyze`` and ``compare`` print for a photo: how its disks were had and
    which field was used, e.g. ``p.jpg: 29 disks found by find_disks in the red channel
    (...); field dark (auto: ...)``."""
    parts = []
    if detection is not None:
        parts.append(Detection.from_dict(detection).describe())
    if field is not None:
        parts.append(f"field {field} (given)" if field_reason in (None, "given")
                     else f"field {field_reason}")
    return f"{path}: " + "; ".join(parts) if parts else path
