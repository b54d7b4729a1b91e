"""Export force images: 16-bit PNG and float32 TIFF with the scale recorded in the file, and a
colour rendering like the paper's Fig. 1 (``F/<F>`` colour map with a colour bar).

Every file is written atomically: to a temporary name in the same directory, flushed, then
renamed, so an existing file is never left half-written.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import struct
import tempfile
import zlib
from typing import IO, Iterator

import numpy as np
from numpy.typing import ArrayLike

from .. import defaults
from ..errors import FormatError, InputError, InputTypeError

__all__ = [
    "DEFAULT_PNG_SCALE",
    "atomic_write",
    "write_png16",
    "read_png16",
    "write_tiff_float",
    "read_tiff_float",
    "render_force_image",
]

#: Default grey-level step of 16-bit PNGs: grey ``g`` means ``g * 0.001`` (``F/<F>`` up to
#: 65.535); images with larger values get ``max / 65535`` instead.
DEFAULT_PNG_SCALE = defaults.PNG_SCALE


def atomic_write(path: str | os.PathLike,
                 mode: str = "wb") -> contextlib.AbstractContextManager[IO]:
    """A file open for writing (``mode`` ``"wb"`` or ``"w"``) that replaces ``path`` atomically
    when the ``with`` block ends; :func:`forcetopo._atomic.atomic_file`."""
    from .._atomic import atomic_file

    return atomic_file(path, mode)


def _metadata_text(metadata):
    return json.dumps(metadata or {}, sort_keys=True, default=_jsonable)


def _jsonable(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise InputTypeError(f"metadata value {value!r} is not JSON-serializable")


def _check_image(image):
    image = np.asarray(image)
    if image.ndim != 2 or image.size == 0:
        raise InputError(f"image must have shape (H, W) with H, W >= 1, got {image.shape}")
    if image.dtype.kind not in "biuf":
        raise InputTypeError(f"image must be numeric, got dtype {image.dtype}")
    image = image.astype(np.float64)
    if not np.all(np.isfinite(image)):
        raise InputError("image must be finite")
    return image


def _png_chunk(kind: bytes, data: bytes) -> bytes:
    return (struct.pack(">I", len(data)) + kind + data
            + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))


def write_png16(path: str | os.PathLike, image: ArrayLike, *, scale: float | None = None,
                metadata: dict | None = None) -> float:
    """Write a non-negative image as a 16-bit grey PNG; value = grey level * scale.

    Parameters
    ----------
    path : str or path-like
    image : (H, W) array_like of float
        E.g. :attr:`ForceImage.image` (``F/<F>``), >= 0.
    scale : float, optional
        Value of one grey level; default :data:`DEFAULT_PNG_SCALE`, or ``max / 65535`` if
        the image's maximum would not fit.
    metadata : dict, optional
        JSON-serializable; stored with the scale in a ``tEXt`` chunk with keyword
        ``forcetopo`` (read back by :func:`read_png16`).

    Returns
    -------
    float
        The scale used.
    """
    image = _check_image(image)
    if image.min() < 0:
        raise InputError("write_png16 stores values >= 0; the image has negative values")
    vmax = float(image.max())
    if scale is None:
        scale = DEFAULT_PNG_SCALE if vmax <= 65535 * DEFAULT_PNG_SCALE else vmax / 65535
    if not (math.isfinite(scale) and scale > 0):
        raise InputError(f"scale must be a finite number > 0, got {scale}")
    if vmax / scale > 65535.5:
        raise InputError(f"the image maximum {vmax} does not fit 16 bits at scale {scale}")
    grey = np.clip(np.rint(image / scale), 0, 65535).astype(">u2")
    height, width = grey.shape
    raw = b"".join(b"\x00" + grey[row].tobytes() for row in range(height))
    meta = dict(metadata or {})
    meta["scale"] = scale
    text = b"forcetopo\x00" + _metadata_text(meta).encode("latin-1")
    png = (b"\x89PNG\r\n\x1a\n"
           + _png_chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 16, 0, 0, 0, 0))
           + _png_chunk(b"tEXt", text)
           + _png_chunk(b"IDAT", zlib.compress(raw, 6))
           + _png_chunk(b"IEND", b""))
    with atomic_write(path) as f:
        f.write(png)
    return scale


def read_png16(path: str | os.PathLike) -> tuple[np.ndarray, dict]:
    """Read a PNG written by :func:`write_png16`.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    image : (H, W) ndarray of float64
        Grey levels times the recorded scale.
    metadata : dict
        Including ``scale``.
    """
    import cv2

    path = os.fspath(path)
    with open(path, "rb") as f:
        data = f.read()
    if not data.startswith(b"\x89PNG\r\n\x1a\n"):
        raise FormatError(f"{path}: not a PNG file")
    pos, meta = 8, None
    while pos + 8 <= len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        if kind == b"tEXt" and body.startswith(b"forcetopo\x00"):
            meta = json.loads(body[len(b"forcetopo\x00"):].decode("latin-1"))
        if kind == b"IEND":
            break
        pos += 12 + length
    if meta is None or "scale" not in meta:
        raise FormatError(f"{path}: no forcetopo scale recorded (not written by forcetopo?)")
    grey = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if grey is None:
        raise FormatError(f"{path}: could not decode the PNG")
    return grey.astype(np.float64) * float(meta["scale"]), meta


def write_tiff_float(path: str | os.PathLike, image: ArrayLike, *,
                     metadata: dict | None = None) -> None:
    """Write an image as a single-strip float32 grey TIFF (values as they are: scale 1).

    The metadata (JSON, with ``"scale": 1.0``) goes in the ImageDescription tag; OpenCV,
    ImageJ and tifffile read the values directly.
    """
    image = _check_image(image).astype("<f4")
    height, width = image.shape
    meta = dict(metadata or {})
    meta["scale"] = 1.0
    desc = _metadata_text(meta).encode("ascii", "replace") + b"\x00"
    pixels = image.tobytes()
    entries = []
    n_tags = 11
    ifd_offset = 8
    ifd_size = 2 + 12 * n_tags + 4
    desc_offset = ifd_offset + ifd_size
    data_offset = desc_offset + len(desc) + (len(desc) % 2)

    def tag(code, kind, count, value):
        fmt = {3: "<HHIH2x", 4: "<HHII"}[kind]
        entries.append(struct.pack(fmt, code, kind, count, value))

    tag(256, 4, 1, width)            # ImageWidth
    tag(257, 4, 1, height)           # ImageLength
    tag(258, 3, 1, 32)               # BitsPerSample
    tag(259, 3, 1, 1)                # Compression: none
    tag(262, 3, 1, 1)                # Photometric: min-is-black
    entries.append(struct.pack("<HHII", 270, 2, len(desc), desc_offset))  # ImageDescription
    tag(273, 4, 1, data_offset)      # StripOffsets
    tag(277, 3, 1, 1)                # SamplesPerPixel
    tag(278, 4, 1, height)           # RowsPerStrip
    tag(279, 4, 1, len(pixels))      # StripByteCounts
    tag(339, 3, 1, 3)                # SampleFormat: IEEE float
    header = b"II*\x00" + struct.pack("<I", ifd_offset)
    ifd = struct.pack("<H", n_tags) + b"".join(entries) + struct.pack("<I", 0)
    pad = b"\x00" * (len(desc) % 2)
    with atomic_write(path) as f:
        f.write(header + ifd + desc + pad + pixels)


def read_tiff_float(path: str | os.PathLike) -> tuple[np.ndarray, dict]:
    """Read a float TIFF written by :func:`write_tiff_float`: ``(image, metadata)``."""
    import cv2

    path = os.fspath(path)
    image = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if image is None:
        raise FormatError(f"{path}: could not decode the TIFF")
    with open(path, "rb") as f:
        data = f.read()
    meta = {}
    if data[:4] == b"II*\x00":
        (offset,) = struct.unpack("<I", data[4:8])
        (count,) = struct.unpack("<H", data[offset:offset + 2])
        for k in range(count):
            code, kind, n, value = struct.unpack(
                "<HHII", data[offset + 2 + 12 * k:offset + 14 + 12 * k])
            if code == 270 and kind == 2:
                text = data[value:value + n].rstrip(b"\x00").decode("ascii", "replace")
                with contextlib.suppress(ValueError):
                    meta = json.loads(text)
    return image.astype(np.float64), meta


def render_force_image(image: ArrayLike, *, mask: ArrayLike | None = None,
                       extent: tuple[float, float, float, float] | None = None,
                       path: str | os.PathLike | None = None, vmax: float | None = None,
                       cmap: str = "jet", title: str | None = None,
                       label: str = r"$\bar F = F/\langle F\rangle$", dpi: int = 150):
    """Colour rendering of a force image with a colour bar, like the paper's Fig. 1.

    Parameters
    ----------
    image : (H, W) array_like of float
        Force image, e.g. :attr:`ForceImage.image` (``F/<F>``) or a photo proxy.
    mask : (H, W) array_like of bool, optional
        Particle pixels; the others are drawn white. Default: pixels with value > 0.
    extent : (left, right, bottom, top), optional
        Axis limits [d_ave] (:attr:`ForceImage.extent`); default pixel indices.
    path : str or path-like, optional
        Also save the figure there (PNG, atomically).
    vmax : float, optional
        Top of the colour scale; default the image maximum. Larger values take the top
        colour, and the colour bar gets an arrow.
    cmap, title, label, dpi
        Colour map, axes title, colour-bar label, resolution of the saved figure.

    Returns
    -------
    matplotlib.figure.Figure
        Built without pyplot, so no GUI backend is involved.
    """
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    image = _check_image(image)
    mask = image > 0 if mask is None else np.asarray(mask, dtype=bool)
    if mask.shape != image.shape:
        raise InputError(f"mask shape {mask.shape} differs from image shape {image.shape}")
    shown = np.ma.masked_array(image, mask=~mask)
    height, width = image.shape
    aspect = height / width
    fig = Figure(figsize=(6.0, max(2.0, 5.0 * aspect)), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    colours = matplotlib.colormaps[cmap].with_extremes(bad="white")
    top = vmax if vmax is not None else (float(image.max()) if image.max() > 0 else 1.0)
    art = ax.imshow(shown, cmap=colours, vmin=0.0, vmax=top, extent=extent,
                    interpolation="nearest", origin="upper")
    if extent is not None:
        ax.set_xlabel(r"$x$ [$d_{ave}$]")
        ax.set_ylabel(r"$y$ [$d_{ave}$]")
    else:
        ax.set_xlabel("col [pixels]")
        ax.set_ylabel("row [pixels]")
    if title:
        ax.set_title(title)
    fig.colorbar(art, ax=ax, label=label, extend="max" if image.max() > top else "neither")
    if path is not None:
        with atomic_write(path) as f:
            fig.savefig(f, format="png", dpi=dpi)
    return fig
