"""Photoelastic photos: read them, pick a channel, and compute force proxies.

Force proxies (``docs/raster.md``):

- ``intensity`` — the chosen channel itself, in ``[0, 1]`` (dark field: brighter = more force).
- ``g2`` — the squared intensity gradient ``G^2`` [intensity**2 / pixel**2], from neighbour
  differences in four directions, smoothed with a Gaussian. It grows with the local fringe
  density, hence with the force on a disk, in light field as in dark field.
- ``g2-disks`` — the per-disk ``G^2`` of :func:`forcetopo.raster.disk_g2` (blurred, clipped at
  the unloaded level, averaged over the disk interior; ``docs/photoelastic.md``), disks from a
  centres CSV or from :func:`forcetopo.raster.detect_disks`, then painted like a simulated
  snapshot (:func:`forcetopo.raster.paint_disks`).

All are normalized by their mean over the particle pixels (over the disks for ``g2-disks``),
as ``F / <F>`` is for simulations, so that a threshold means the same thing for both.
"""

from __future__ import annotations

import contextlib
import math
import os
import struct
import sys
import tempfile
import threading
import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..errors import FormatError, InputError
from . import _kernels
from .disks import (
    DEFAULT_MAX_PIXELS,
    _normalize,
    _validate_disks,
    contact_pairs,
    paint_disks,
)

__all__ = [
    "CHANNELS",
    "PROXIES",
    "DEFAULT_INTERIOR",
    "DEFAULT_SMOOTH",
    "DEFAULT_CONTACT_TOLERANCE",
    "PhotoForceImage",
    "image_header",
    "read_image",
    "select_channel",
    "gradient_squared",
    "disk_means",
    "photo_force_image",
]

#: Channels :func:`select_channel` knows. ``luminance`` is Rec. 601 luma
#: ``0.299 R + 0.587 G + 0.114 B`` (what OpenCV and MATLAB's rgb2gray use).
CHANNELS = ("luminance", "red", "green", "blue")

#: Force proxies of :func:`photo_force_image`.
PROXIES = ("intensity", "g2", "g2-disks")

#: Fraction of the radius over which ``G^2`` is averaged for a disk: the rim of a disk against
#: the background has a large gradient that says nothing about force, so it is left out.
DEFAULT_INTERIOR = 0.9

#: Standard deviation of the Gaussian that smooths ``G^2`` [pixels].
DEFAULT_SMOOTH = 1.0

#: Detected disks whose edges are closer than this fraction of the mean radius are taken to
#: be in contact (Hough radii of touching photoelastic disks come out a few per cent short;
#: on PeGS2 Step09-0001 the 52 reference contacts have gaps of 2-9 pixels at r = 50-74).
DEFAULT_CONTACT_TOLERANCE = 0.15

_SIGNATURES = {
    b"\x89PNG\r\n\x1a\n": "png",
    b"\xff\xd8\xff": "jpeg",
    b"II*\x00": "tiff",
    b"MM\x00*": "tiff",
}


def _format_of(head: bytes):
    for sig, fmt in _SIGNATURES.items():
        if head.startswith(sig):
            return fmt
    return None


def _png_shape(f):
    f.seek(8)
    length, kind = struct.unpack(">I4s", f.read(8))
    if kind != b"IHDR" or length < 8:
        raise ValueError("no IHDR chunk")
    width, height = struct.unpack(">II", f.read(8))
    return height, width


def _jpeg_shape(f):
    f.seek(2)
    while True:
        byte = f.read(1)
        if not byte:
            raise ValueError("no SOF marker")
        if byte != b"\xff":
            continue
        marker = f.read(1)
        while marker == b"\xff":
            marker = f.read(1)
        if not marker:
            raise ValueError("truncated")
        m = marker[0]
        if m in (0x01, 0xD8) or 0xD0 <= m <= 0xD7:
            continue
        seg = f.read(2)
        if len(seg) < 2:
            raise ValueError("truncated")
        (length,) = struct.unpack(">H", seg)
        if 0xC0 <= m <= 0xCF and m not in (0xC4, 0xC8, 0xCC):
            data = f.read(5)
            if len(data) < 5:
                raise ValueError("truncated SOF")
            _, height, width = struct.unpack(">BHH", data)
            return height, width
        f.seek(length - 2, os.SEEK_CUR)


def _tiff_shape(f):
    f.seek(0)
    order = "<" if f.read(2) == b"II" else ">"
    f.seek(4)
    (offset,) = struct.unpack(order + "I", f.read(4))
    f.seek(offset)
    (count,) = struct.unpack(order + "H", f.read(2))
    dims = {}
    for _ in range(count):
        entry = f.read(12)
        if len(entry) < 12:
            raise ValueError("truncated IFD")
        tag, kind = struct.unpack(order + "HH", entry[:4])
        if tag in (256, 257):
            if kind == 3:
                value = struct.unpack(order + "H", entry[8:10])[0]
            else:
                value = struct.unpack(order + "I", entry[8:12])[0]
            dims[tag] = value
    if 256 not in dims or 257 not in dims:
        raise ValueError("no ImageWidth/ImageLength")
    return dims[257], dims[256]


def _jpeg_scan_start(data: bytes) -> int:
    """Offset of the first scan (SOS) of the main image, walking the segments from the start
    (so a thumbnail inside an APP1/Exif segment is skipped); -1 if there is none."""
    pos = 2
    while pos + 4 <= len(data):
        if data[pos] != 0xFF:
            return -1
        marker = data[pos + 1]
        if marker == 0xFF:  # fill byte
            pos += 1
            continue
        if marker in (0x01, 0xD8) or 0xD0 <= marker <= 0xD7:
            pos += 2
            continue
        if marker == 0xDA:
            return pos
        pos += 2 + struct.unpack(">H", data[pos + 2:pos + 4])[0]
    return -1


def _jpeg_truncated(data: bytes) -> bool:
    """True unless the end-of-image marker follows the main image's first scan.

    libjpeg decodes a truncated file without failing (it fills the missing rows with grey
    and prints a warning), so truncation is checked here. Entropy-coded data stuffs every
    0xFF byte, so ``FF D9`` after the scan start is the real end marker.
    """
    start = _jpeg_scan_start(data)
    return start < 0 or data.rfind(b"\xff\xd9") < start


#: File descriptor 2 is process-wide: decodes that redirect it take turns.
_DECODE_LOCK = threading.Lock()


@contextlib.contextmanager
def _decoder_output():
    """Silence OpenCV's log and collect what the C decoders (libjpeg, libpng, libtiff) print
    on file descriptor 2 while decoding; yields a list that receives the text afterwards.
    One thread at a time (:data:`_DECODE_LOCK`), so that concurrent reads cannot leave fd 2
    pointing at another read's temporary file."""
    with _DECODE_LOCK:
        with _captured_fd2() as collected:
            yield collected


@contextlib.contextmanager
def _captured_fd2():
    """The body of :func:`_decoder_output` (call that, which holds the lock)."""
    import cv2

    collected: list[str] = []
    level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError, AttributeError):  # no fd 2 or no sys.stderr: just decode
        saved = None
    try:
        if saved is None:
            yield collected
            return
        with tempfile.TemporaryFile() as sink:
            os.dup2(sink.fileno(), 2)
            try:
                yield collected
            finally:
                os.dup2(saved, 2)
                os.close(saved)
                sink.seek(0)
                text = sink.read().decode("utf-8", "replace")
                collected.extend(line.strip() for line in text.splitlines() if line.strip())
    finally:
        cv2.utils.logging.setLogLevel(level)


def image_header(path: str | os.PathLike) -> tuple[str, tuple[int, int]]:
    """Format and ``(height, width)`` of a PNG, JPEG or TIFF file, from its header only.

    Raises
    ------
    FormatError
        Empty, unreadable, not one of those formats, or a corrupt header.
    """
    path = os.fspath(path)
    try:
        with open(path, "rb") as f:
            head = f.read(16)
            if not head:
                raise FormatError(f"{path}: empty file (0 bytes); copy it again")
            fmt = _format_of(head)
            if fmt is None:
                raise FormatError(f"{path}: not a PNG, JPEG or TIFF image")
            try:
                shape = {"png": _png_shape, "jpeg": _jpeg_shape, "tiff": _tiff_shape}[fmt](f)
            except (ValueError, struct.error) as exc:
                raise FormatError(f"{path}: corrupt or truncated {fmt.upper()} header "
                                  f"({exc}); the file is damaged, copy it again") from None
    except FileNotFoundError:
        raise InputError(f"{path}: no such file; check the path") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a directory, not an image; give the images in it "
                         "(e.g. DIR/*.png)") from None
    except PermissionError:
        raise InputError(f"{path}: permission denied") from None
    return fmt, shape


def read_image(path: str | os.PathLike, *, max_pixels: int = DEFAULT_MAX_PIXELS) -> np.ndarray:
    """Read a PNG, TIFF or JPEG photo, 8- or 16-bit (or float TIFF), grey or colour.

    Parameters
    ----------
    path : str or path-like
    max_pixels : int, optional
        Refuse images with more pixels than this before decoding them (a 16-bit RGB image takes
        6 bytes per pixel, and the analysis a few float64 copies); default
        :data:`~forcetopo.raster.DEFAULT_MAX_PIXELS`.

    Returns
    -------
    image : (H, W) or (H, W, C) ndarray
        As stored (uint8, uint16 or float32); colour channels in **RGB** order (OpenCV's BGR
        is reversed), alpha dropped.

    Raises
    ------
    InputError
        Missing file, or more pixels than ``max_pixels``.
    FormatError
        Empty, truncated, corrupt or unsupported file.

    Warns
    -----
    UserWarning
        When the decoder reports a problem but still returns an image (e.g. libjpeg's
        "Corrupt JPEG data"); its messages, which the C libraries would print on stderr, are
        collected into the warning.
    """
    import cv2

    path = os.fspath(path)
    fmt, (height, width) = image_header(path)
    if height * width > max_pixels:
        raise InputError(
            f"{path}: {height} x {width} = {height * width} pixels is above the limit of "
            f"{max_pixels}; raise it with max_pixels (--max-pixels) if memory allows "
            f"(analysis peaks at about 45 bytes per pixel)"
        )
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror})") from None
    if fmt == "jpeg" and _jpeg_truncated(data):
        raise FormatError(f"{path}: truncated JPEG file (no end-of-image marker after the "
                          "image data); copy it again")
    with _decoder_output() as messages:
        image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    del data
    if image is None or image.size == 0:
        reason = f" ({messages[0]})" if messages else ""
        raise FormatError(f"{path}: could not decode this {fmt.upper()} file{reason}; "
                          "the file is corrupt or truncated, copy it again")
    if messages:
        warnings.warn(f"the {fmt.upper()} decoder reports: {'; '.join(messages)}",
                      stacklevel=2)
    if image.ndim == 3:
        if image.shape[2] == 4:
            image = image[:, :, :3]
        if image.shape[2] == 3:
            image = image[:, :, ::-1]
        elif image.shape[2] == 1:
            image = image[:, :, 0]
        else:
            raise FormatError(f"{path}: {image.shape[2]} channels are not supported")
    if image.dtype not in (np.uint8, np.uint16, np.float32, np.float64):
        raise FormatError(f"{path}: pixel type {image.dtype} is not supported "
                          "(8- or 16-bit integers, or float)")
    if image.dtype.kind == "f":
        bad = int(np.count_nonzero(~np.isfinite(image)))
        if bad:
            raise FormatError(f"{path}: {bad} pixel(s) are NaN or infinite; replace them "
                              "(e.g. by 0) before analysing")
        if float(image.min()) < 0:
            raise FormatError(f"{path}: float pixels must be >= 0 (intensity), got minimum "
                              f"{float(image.min()):.4g}")
    return np.ascontiguousarray(image)


def select_channel(image: ArrayLike, channel: str = "luminance") -> np.ndarray:
    """One channel of a photo as float64 intensity in ``[0, 1]``.

    Parameters
    ----------
    image : (H, W) or (H, W, 3) array_like
        uint8 (divided by 255), uint16 (by 65535) or float (kept as is); colour in RGB order.
    channel : {"luminance", "red", "green", "blue"}
        Grey images have one channel, returned whatever is asked.

    Returns
    -------
    (H, W) ndarray of float64
    """
    if channel not in CHANNELS:
        raise ValueError(f"channel must be one of {', '.join(CHANNELS)}; got {channel!r}")
    image = np.asarray(image)
    if image.dtype == np.uint8:
        scale = 255.0
    elif image.dtype == np.uint16:
        scale = 65535.0
    elif image.dtype.kind == "f":
        scale = 1.0
    else:
        raise TypeError(f"image must be uint8, uint16 or float, got dtype {image.dtype}")
    if image.ndim == 2:
        out = image.astype(np.float64)
    elif image.ndim == 3 and image.shape[2] == 3:
        if channel == "luminance":
            out = image.astype(np.float64) @ np.array([0.299, 0.587, 0.114])
        else:
            out = image[:, :, CHANNELS.index(channel) - 1].astype(np.float64)
    else:
        raise ValueError(f"image must have shape (H, W) or (H, W, 3), got {image.shape}")
    return np.ascontiguousarray(out / scale)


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

    image = np.asarray(intensity, dtype=np.float64)
    if image.ndim != 2:
        raise ValueError(f"intensity must have shape (H, W), got {image.shape}")
    if not (math.isfinite(smooth) and smooth >= 0):
        raise ValueError(f"smooth must be a finite number >= 0 [pixels], got {smooth}")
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
    centers, radii, _ = _validate_disks(centers, radii, names=("centers (row, col)", ""))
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
    if statistic not in ("mean", "sum"):
        raise ValueError(f"statistic must be 'mean' or 'sum', got {statistic!r}")
    values = np.ascontiguousarray(values, dtype=np.float64)
    if values.ndim != 2:
        raise ValueError(f"values must have shape (H, W), got {values.shape}")
    if not (0 < interior <= 1):
        raise ValueError(f"interior must be in (0, 1], got {interior}")
    centers, radii = _validate_pixel_disks(centers, radii)
    out = np.empty(centers.shape[0])
    counts = np.empty(centers.shape[0], dtype=np.int64)
    _kernels._disk_means(values, np.ascontiguousarray(centers[:, 1] + 0.5),
                         np.ascontiguousarray(centers[:, 0] + 0.5),
                         np.ascontiguousarray(radii * interior), out, counts)
    if statistic == "sum":
        out = np.where(counts > 0, out * counts, np.nan)
    return out


@dataclass(frozen=True)
class PhotoForceImage:
    """A force-proxy image of a photo.

    Attributes
    ----------
    image : (H, W) ndarray of float64
        The proxy divided by ``normalization``; 0 off the disks when disks are known (always
        for ``g2-disks``).
    mask : (H, W) ndarray of bool
        Particle pixels: the painted disks if disks are known, else every pixel.
    mode : str
        One of :data:`PROXIES`.
    normalization : float
        What the proxy was divided by (its mean over particle pixels or disks, or 1).
    centers, radii : ndarray or None
        Disks used, ``(row, col)`` and radius [pixels].
    disk_values : (N,) ndarray of float64 or None
        Normalized per-disk value (``g2-disks``: ``f_bar``, the value painted) or mean of the
        proxy over each disk.
    contacts : (M, 2) ndarray of int64 or None
        Disk pairs joined in a ``g2-disks`` image.
    raw_disk_values : (N,) ndarray of float64 or None
        ``g2-disks``: the per-disk ``G^2`` before normalization (:func:`disk_g2`: mean
        [intensity**2 / pixel**2] or sum [intensity**2]; 0 for a disk with no pixel in the
        image), so ``disk_values = raw_disk_values / normalization``.
    field : str or None
        ``g2-disks``: ``"dark"`` or ``"light"``, the illumination used for clipping.
    """

    image: np.ndarray
    mask: np.ndarray
    mode: str
    normalization: float
    centers: np.ndarray | None = None
    radii: np.ndarray | None = None
    disk_values: np.ndarray | None = None
    contacts: np.ndarray | None = None
    raw_disk_values: np.ndarray | None = None
    field: str | None = None


def photo_force_image(intensity: ArrayLike, *, mode: str = "g2",
                      centers: ArrayLike | None = None, radii: ArrayLike | None = None,
                      normalize: str = "mean", smooth: float = DEFAULT_SMOOTH,
                      interior: float = DEFAULT_INTERIOR,
                      contact_tolerance: float = DEFAULT_CONTACT_TOLERANCE,
                      statistic: str = "mean", blur: float | None = None,
                      clip: float | None = None, field: str = "auto") -> PhotoForceImage:
    """Force-proxy image of a photoelastic photo.

    Parameters
    ----------
    intensity : (H, W) array_like of float
        The photoelastic channel (:func:`select_channel`) [intensity].
    mode : {"intensity", "g2", "g2-disks"}
        Proxy; ``g2-disks`` needs ``centers`` and ``radii``.
    centers : (N, 2) array_like of float, optional
        Disk centres ``(row, col)`` [pixels] (:func:`read_centers`, :func:`detect_disks`).
    radii : (N,) array_like of float, optional
        [pixels]
    normalize : {"mean", "none"}
        ``mean`` divides by the mean over particle pixels (the painted disks if given, else
        the whole image), or for ``g2-disks`` by the mean over the disks. With disks given,
        the pixels off the particles are set to 0 (background) in every mode.
    smooth : float
        ``g2``: see :func:`gradient_squared` (not used by ``g2-disks``, whose per-disk mean
        needs no smoothing after differencing).
    interior : float
        See :func:`disk_means`.
    contact_tolerance : float
        ``g2-disks``: disks whose edges are within ``contact_tolerance * mean radius`` touch.
    statistic : {"mean", "sum"}
        ``g2-disks``: per-disk mean or sum of ``G^2`` (:func:`disk_g2`).
    blur, clip : float, optional
        ``g2-disks``: see :func:`disk_g2` (defaults :data:`DEFAULT_G2_BLUR`,
        :data:`DEFAULT_G2_CLIP`).
    field : {"auto", "dark", "light"}
        ``g2-disks``: the photo's illumination (:func:`photo_field` for ``auto``).

    Returns
    -------
    PhotoForceImage
    """
    if mode not in PROXIES:
        raise ValueError(f"mode must be one of {', '.join(PROXIES)}; got {mode!r}")
    intensity = np.asarray(intensity, dtype=np.float64)
    if intensity.ndim != 2:
        raise ValueError(f"intensity must have shape (H, W), got {intensity.shape}")
    if (centers is None) != (radii is None):
        raise ValueError("give both centers and radii, or neither")
    shape = intensity.shape
    disk_mask = None
    pairs = None
    if centers is not None:
        centers, radii = _validate_pixel_disks(centers, radii)
        if not (math.isfinite(contact_tolerance) and contact_tolerance >= 0):
            raise ValueError(f"contact_tolerance must be >= 0, got {contact_tolerance}")
        tol = contact_tolerance * float(radii.mean()) if radii.size else 0.0
        pairs = contact_pairs(centers, radii, tolerance=tol)
        if mode != "g2-disks":
            _, disk_mask, _ = paint_disks(shape, centers, radii, np.ones(radii.shape[0]),
                                          contacts=pairs)
    if mode == "g2-disks":
        if centers is None:
            raise ValueError("mode 'g2-disks' needs disks: give centers and radii")
        from .g2 import DEFAULT_G2_BLUR, DEFAULT_G2_CLIP, FIELDS, disk_g2, photo_field

        if field not in FIELDS:
            raise ValueError(f"field must be one of {', '.join(FIELDS)}; got {field!r}")
        blur = DEFAULT_G2_BLUR if blur is None else blur
        clip = DEFAULT_G2_CLIP if clip is None else clip
        if field == "auto":
            field = photo_field(intensity, centers, radii)
        raw = disk_g2(intensity, centers, radii, interior=interior, blur=blur, clip=clip,
                      field=field, statistic=statistic)
        raw = np.where(np.isfinite(raw), raw, 0.0)
        values, norm = _normalize(raw, normalize, name="per-disk G^2")
        image, mask, pairs = paint_disks(shape, centers, radii, values, contacts=pairs)
        return PhotoForceImage(image=image, mask=mask, mode=mode, normalization=norm,
                               centers=centers, radii=radii, disk_values=values,
                               contacts=pairs, raw_disk_values=raw, field=field)
    proxy = intensity.copy() if mode == "intensity" else gradient_squared(intensity,
                                                                          smooth=smooth)
    mask = disk_mask if disk_mask is not None else np.ones(shape, dtype=bool)
    if disk_mask is not None:
        proxy[~disk_mask] = 0.0  # off the particles is background, as in a painted image
    image, norm = _normalize(proxy, normalize, over=mask, name=f"the {mode} proxy")
    per_disk = None
    if centers is not None:
        per_disk = disk_means(image, centers, radii, interior=interior)
    return PhotoForceImage(image=image, mask=mask, mode=mode, normalization=norm,
                           centers=centers, radii=radii, disk_values=per_disk,
                           contacts=pairs)
