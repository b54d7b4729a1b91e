"""Reading photos: the format from the file's signature, the size from its header, and the
pixels (PNG, JPEG, TIFF; 8- or 16-bit or float; grey or colour) with OpenCV.

Decoding is guarded: the pixel count is checked from the header before anything is decoded,
truncated JPEGs are refused (libjpeg would fill the missing rows with grey), and what the C
decoders print on standard error is collected into one warning.
"""

from __future__ import annotations

import contextlib
import os
import struct
import sys
import tempfile
import threading
import warnings

import numpy as np

from .. import defaults
from ..errors import FormatError, InputError

__all__ = ["PHOTO_FORMATS", "image_format", "image_header", "read_image"]

#: Largest image read without being asked [pixels] (``max_pixels=``).
DEFAULT_MAX_PIXELS = defaults.MAX_PIXELS

class _CorruptHeader(Exception):
    """A header that cannot be parsed (turned into a FormatError naming the file)."""


#: Formats :func:`read_image` decodes.
PHOTO_FORMATS = ("png", "jpeg", "tiff")

_SIGNATURES = {
    b"\x89PNG\r\n\x1a\n": "png",
    b"\xff\xd8\xff": "jpeg",
    b"II*\x00": "tiff",
    b"MM\x00*": "tiff",
}


def image_format(head: bytes) -> str | None:
    """``"png"``, ``"jpeg"`` or ``"tiff"`` from the first bytes of a file (its signature), or
    None for anything else (16 bytes are enough)."""
    for sig, fmt in _SIGNATURES.items():
        if head.startswith(sig):
            return fmt
    return None


def _png_shape(f):
    f.seek(8)
    length, kind = struct.unpack(">I4s", f.read(8))
    if kind != b"IHDR" or length < 8:
        raise _CorruptHeader("no IHDR chunk")
    width, height = struct.unpack(">II", f.read(8))
    return height, width


def _jpeg_shape(f):
    f.seek(2)
    while True:
        byte = f.read(1)
        if not byte:
            raise _CorruptHeader("no SOF marker")
        if byte != b"\xff":
            continue
        marker = f.read(1)
        while marker == b"\xff":
            marker = f.read(1)
        if not marker:
            raise _CorruptHeader("truncated")
        m = marker[0]
        if m in (0x01, 0xD8) or 0xD0 <= m <= 0xD7:
            continue
        seg = f.read(2)
        if len(seg) < 2:
            raise _CorruptHeader("truncated")
        (length,) = struct.unpack(">H", seg)
        if 0xC0 <= m <= 0xCF and m not in (0xC4, 0xC8, 0xCC):
            data = f.read(5)
            if len(data) < 5:
                raise _CorruptHeader("truncated SOF")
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
            raise _CorruptHeader("truncated IFD")
        tag, kind = struct.unpack(order + "HH", entry[:4])
        if tag in (256, 257):
            if kind == 3:
                value = struct.unpack(order + "H", entry[8:10])[0]
            else:
                value = struct.unpack(order + "I", entry[8:12])[0]
            dims[tag] = value
    if 256 not in dims or 257 not in dims:
        raise _CorruptHeader("no ImageWidth/ImageLength")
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
            fmt = image_format(head)
            if fmt is None:
                raise FormatError(f"{path}: not a PNG, JPEG or TIFF image")
            try:
                shape = {"png": _png_shape, "jpeg": _jpeg_shape, "tiff": _tiff_shape}[fmt](f)
            except (_CorruptHeader, struct.error) as exc:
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
        :data:`forcetopo.defaults.MAX_PIXELS`.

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
            f"{max_pixels}; raise it with max_pixels= if memory allows "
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

