"""Analyse one file, a photo or a simulation run, into its Betti curves.

A photo (PNG, JPEG, TIFF) becomes one force-proxy image, its disks given or found and its field
given or chosen (:func:`forcetopo.analyze.photos.read_photo`);
a run file (HDF5) one force image ``F/<F>`` per snapshot
(:func:`forcetopo.raster.snapshot_image`). Each image gets ``B0`` and ``B1`` at every
threshold (:func:`forcetopo.homology.betti_curve`). See ``docs/analyze.md``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import defaults
from ..errors import FormatError, InputError
from ..photo import PhotoOptions
from .images import axis_label, save_force_image

__all__ = ["AnalyzeOptions", "CurveRecord", "DiskValues", "FileAnalysis", "analyze_file",
           "file_kind"]

_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


@dataclass(frozen=True)
class AnalyzeOptions:
    """How :func:`analyze_file` makes and measures force images.

    Attributes
    ----------
    photo : PhotoOptions
        Photos: proxy, channel, disks, per-disk ``G^2`` (:class:`forcetopo.photo.PhotoOptions`).
        Its ``normalize`` and ``max_pixels`` apply to run files too.
    resolution : float
        Run files: pixels per mean diameter ``d_ave``.
    include_walls : bool
        Run files: also paint the wall disks.
    min_hole_area : int, optional
        Holes smaller than this [pixels] are left out of ``b1`` (``b1_raw`` counts all).
        Default for painted images (runs, ``g2-disks``):
        :func:`forcetopo.homology.min_hole_area_for` of the pixels per disk diameter; for the
        pixel proxies :data:`forcetopo.homology.DEFAULT_MIN_HOLE_AREA`.
    detector : {"find", "hough"}
        Photos without given disks: :func:`forcetopo.photo.find_disks` (default; the
        radius range ``photo.radius_range`` or estimated) or the older Hough transform
        (``photo.radius_range`` needed); :func:`forcetopo.analyze.photos.read_photo`.
    """

    photo: PhotoOptions = field(default_factory=PhotoOptions)
    resolution: float = defaults.RESOLUTION
    include_walls: bool = False
    min_hole_area: int | None = None
    detector: str = "find"

    def __post_init__(self) -> None:
        from .photos import DETECTORS

        if self.detector not in DETECTORS:
            raise InputError(f"detector= must be one of {', '.join(DETECTORS)}; got "
                             f"{self.detector!r}")
        if not (math.isfinite(self.resolution) and self.resolution > 0):
            raise InputError(f"resolution= must be > 0 pixels per d_ave, got "
                             f"{self.resolution}")
        if self.min_hole_area is not None and self.min_hole_area < 0:
            raise InputError(f"min_hole_area= must be >= 0 pixels, got {self.min_hole_area}")

    def hole_area(self, pixels_per_diameter: float | None) -> int:
        """``min_hole_area``, or its default for an image with this many pixels per disk
        diameter (None: not a painted image)."""
        from ..homology import DEFAULT_MIN_HOLE_AREA, min_hole_area_for

        if self.min_hole_area is not None:
            return int(self.min_hole_area)
        if pixels_per_diameter is None:
            return int(DEFAULT_MIN_HOLE_AREA)
        return int(min_hole_area_for(pixels_per_diameter))


@dataclass(frozen=True)
class CurveRecord:
    """The Betti curve of one image of a file.

    Attributes
    ----------
    curve : forcetopo.homology.BettiCurve
    snapshot : int or None
        Index of the snapshot in a run file; None for a photo.
    rho : float or None
        Packing fraction of the snapshot; None for a photo.
    n_disks : int or None
        Disks in the image (None for a photo analysed without disks).
    normalization : float
        What the image was divided by (``<F>``, the proxy's mean, or 1).
    resolution : float or None
        Pixels per d_ave (run files).
    """

    curve: Any
    snapshot: int | None
    rho: float | None
    n_disks: int | None
    normalization: float
    resolution: float | None


@dataclass(frozen=True)
class DiskValues:
    """Per-disk values of a ``g2-disks`` photo.

    Attributes
    ----------
    centers : (N, 2) ndarray of float64
        ``(row, col)``, 0-based [pixels].
    radii : (N,) ndarray of float64
        [pixels]
    g2 : (N,) ndarray of float64
        Per-disk ``G^2`` before normalization.
    f_bar : (N,) ndarray of float64
        The value painted (``g2`` divided as the image is).
    """

    centers: np.ndarray
    radii: np.ndarray
    g2: np.ndarray
    f_bar: np.ndarray


@dataclass(frozen=True)
class FileAnalysis:
    """What :func:`analyze_file` found for one file.

    Attributes
    ----------
    path : str
    kind : {"image", "simulation"}
    mode : str
        The photo proxy, or ``"force"`` for a run file.
    normalize : str
    records : tuple of CurveRecord
        One per image: one for a photo, one per snapshot (in file order) for a run.
    disks : DiskValues or None
        ``g2-disks`` photos.
    statistic : str
        Photos: the per-disk statistic of ``G^2`` (labels the plots).
    field : str or None
        ``g2-disks`` photos: ``"dark"`` or ``"light"``, the field used (given or chosen).
    field_reason : str or None
        Why: ``"given"``, or what ``field="auto"`` chose it on
        (:meth:`forcetopo.photo.FieldEvidence.describe`).
    detection : dict or None
        Photos with disks: how they were had (:meth:`.photos.Detection.as_dict`: method,
        count, radii, range searched, warning).
    warnings : tuple of str
        Photos: the detection's warning, when the photo plainly holds more disks than were
        found.
    """

    path: str
    kind: str
    mode: str
    normalize: str
    records: tuple
    disks: DiskValues | None = None
    statistic: str = defaults.STATISTIC
    field: str | None = None
    field_reason: str | None = None
    detection: dict | None = None
    warnings: tuple = ()


def file_kind(path: str | os.PathLike) -> str:
    """``"hdf5"`` or ``"image"`` from the file's signature.

    Raises
    ------
    InputError
        A directory or a missing file.
    FormatError
        An empty file or one of another kind.
    """
    from ..photo import image_format

    path = os.fspath(path)
    if os.path.isdir(path):
        raise InputError(f"{path}: is a directory, not a file; give the files in it "
                         "(e.g. DIR/*.png)")
    if not os.path.exists(path):
        raise InputError(f"{path}: no such file; check the path")
    with open(path, "rb") as f:
        head = f.read(16)
    if not head:
        raise FormatError(f"{path}: empty file (0 bytes); copy it again")
    if head.startswith(_HDF5_SIGNATURE):
        return "hdf5"
    if image_format(head) is not None:
        return "image"
    raise FormatError(f"{path}: unsupported file (expected a PNG, JPEG or TIFF photo or a "
                      "forcetopo HDF5 run file)")


def analyze_file(path: str | os.PathLike, thresholds, options: AnalyzeOptions | None = None,
                 *, images: tuple[str, str] | None = None) -> FileAnalysis:
    """Betti curves of one photo or run file at every threshold.

    Parameters
    ----------
    path : str or path-like
        A photo (PNG, JPEG, TIFF) or a forcetopo HDF5 run file (every snapshot).
    thresholds : (T,) array_like of float
        Foreground = value > threshold, in units of the normalized image (``F/<F>``).
    options : AnalyzeOptions, optional
    images : (directory, name), optional
        Also write each force image there (:func:`~forcetopo.analyze.save_force_image`):
        ``NAME.png`` and ``NAME-color.png`` for a photo, ``NAME-sIIIII...`` per snapshot.

    Returns
    -------
    FileAnalysis

    Raises
    ------
    InputError
        A missing, empty, unreadable or unsupported file, bad disks, no disk found, a photo
        whose disks all have ``G^2 = 0``, a run file with no snapshots, or an image above
        ``max_pixels``.

    Warns
    -----
    UserWarning
        A photo that plainly holds more disks than were found (also in the result's
        ``warnings``).
    """
    o = AnalyzeOptions() if options is None else options
    path = os.fspath(path)
    thresholds = np.asarray(thresholds, dtype=np.float64)
    if file_kind(path) == "hdf5":
        return _analyze_run(path, thresholds, o, images)
    return _analyze_photo(path, thresholds, o, images)


def _analyze_photo(path, thresholds, o, images):
    import warnings

    from ..homology import betti_curve
    from .photos import read_photo

    p = o.photo
    read = read_photo(path, p, detector=o.detector)
    for message in read.warnings:
        warnings.warn(message, UserWarning, stacklevel=3)
    pfi = read.force
    diameter = 2.0 * float(np.mean(pfi.radii)) if p.mode == "g2-disks" else None
    curve = betti_curve(pfi.image, thresholds, min_hole_area=o.hole_area(diameter))
    n_disks = int(pfi.radii.size) if pfi.radii is not None else None
    if images is not None:
        directory, name = images
        save_force_image(directory, name, pfi.image, pfi.mask,
                         {"source": path, "mode": p.mode, "channel": p.channel,
                          "normalize": p.normalize, "normalization": pfi.normalization,
                          "units": "pixels"},
                         title=os.path.basename(path),
                         label=axis_label("image", p.mode, p.normalize, p.statistic),
                         robust=p.mode != "g2-disks")
    disks = None
    if p.mode == "g2-disks":
        disks = DiskValues(pfi.centers, pfi.radii, pfi.raw_disk_values, pfi.disk_values)
    record = CurveRecord(curve=curve, snapshot=None, rho=None, n_disks=n_disks,
                         normalization=pfi.normalization, resolution=None)
    return FileAnalysis(path=path, kind="image", mode=p.mode, normalize=p.normalize,
                        records=(record,), disks=disks, statistic=p.statistic,
                        field=read.field, field_reason=read.field_reason,
                        detection=None if read.detection is None else read.detection.as_dict(),
                        warnings=read.warnings)


def _analyze_run(path, thresholds, o, images):
    from ..homology import betti_curve
    from ..io import iter_snapshots
    from ..raster import snapshot_image

    p = o.photo
    records = []
    min_hole_area = o.hole_area(o.resolution)
    for index, snap in enumerate(iter_snapshots(path)):
        fi = snapshot_image(snap, resolution=o.resolution, normalize=p.normalize,
                            include_walls=o.include_walls, max_pixels=int(p.max_pixels))
        curve = betti_curve(fi.image, thresholds, min_hole_area=min_hole_area,
                            periodic=all(fi.periodic))
        if images is not None:
            directory, name = images
            save_force_image(directory, f"{name}-s{index:05d}", fi.image, fi.mask,
                             {"source": path, "snapshot": index, "rho": float(snap.rho),
                              "resolution": fi.resolution, "origin": list(fi.origin),
                              "normalize": p.normalize, "normalization": fi.normalization,
                              "units": "d_ave; row 0 is the largest y"},
                             extent=fi.extent,
                             title=fr"{os.path.basename(path)}, $\rho$ = {snap.rho:.4f}",
                             label=axis_label("simulation", "force", p.normalize))
        records.append(CurveRecord(curve=curve, snapshot=index, rho=float(snap.rho),
                                   n_disks=int(snap.n), normalization=fi.normalization,
                                   resolution=o.resolution))
    if not records:
        raise FormatError(f"{path}: the run file holds no snapshots")
    return FileAnalysis(path=path, kind="simulation", mode="force", normalize=p.normalize,
                        records=tuple(records))

