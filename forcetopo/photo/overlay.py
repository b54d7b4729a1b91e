"""A photo with its disks, contacts and walls drawn on it, to judge a detection by eye.

Drawn with OpenCV (anti-aliased, sub-pixel positions). Coordinates are pixels, centres
``(row, col)`` 0-based with pixel centres at integers; angles in radians in image
coordinates (``x`` = column, ``y`` = row, pointing down), as the contact CSVs use them.
"""

from __future__ import annotations

import math
import os

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError

__all__ = ["OVERLAY_COLORS", "draw_overlay", "write_overlay_png"]

#: RGB colours: disks, their centres, disk-disk contacts, boundary (wall) contacts, walls,
#: and the inner edges of a box's frame (pixels beyond them are not fitted).
OVERLAY_COLORS = {
    "disk": (0, 220, 255),
    "center": (255, 80, 80),
    "contact": (255, 200, 0),
    "boundary": (255, 0, 255),
    "wall": (60, 255, 60),
    "frame": (255, 140, 0),
}

_SHIFT = 4  # OpenCV fixed-point bits: positions to 1/16 pixel
_ONE = 1 << _SHIFT


def _pt(row: float, col: float) -> tuple[int, int]:
    """OpenCV point ``(x, y)`` in fixed point from ``(row, col)``; pixel centres at integers."""
    return int(round(col * _ONE)), int(round(row * _ONE))


def _rgb8(image: np.ndarray) -> np.ndarray:
    """The photo as 8-bit RGB, grey levels stretched between the 0.5 and 99.5 percentiles."""
    img = np.asarray(image)
    if not (img.ndim == 2 or (img.ndim == 3 and img.shape[2] == 3)):
        raise InputError(f"image must have shape (H, W) or (H, W, 3), got {img.shape}")
    if img.dtype != np.uint8:        # stretched on the grey levels, then made RGB in 8 bits
        img = img.astype(np.float64, copy=False)
        lo, hi = np.percentile(img, [0.5, 99.5])
        if hi <= lo:
            hi = lo + 1.0
        img = np.clip(np.rint((img - lo) / (hi - lo) * 255), 0, 255).astype(np.uint8)
    if img.ndim == 2:
        img = np.repeat(img[:, :, None], 3, axis=2)
    return np.ascontiguousarray(img)


def draw_overlay(image: ArrayLike, centers: ArrayLike, radii: ArrayLike, *,
                 contacts: ArrayLike | None = None,
                 boundary_contacts: ArrayLike | None = None,
                 walls: ArrayLike | None = None,
                 frames: ArrayLike | None = None,
                 labels: bool = False,
                 thickness: float | None = None) -> np.ndarray:
    """The photo with circles at the disks' edges and, when given, contacts and walls.

    Parameters
    ----------
    image : (H, W) or (H, W, 3) array_like
        The photo (uint8 kept as is; float stretched between its 0.5 and 99.5 percentiles).
    centers : (N, 2) array_like of float
        ``(row, col)`` [pixels].
    radii : (N,) array_like of float
        [pixels]
    contacts : (M, 2) array_like of int, optional
        Disk index pairs ``(i, j)`` in contact: a line between the centres.
    boundary_contacts : (K, 2) array_like of float, optional
        ``(disk, angle)`` rows: disk ``disk`` touches a wall at the rim point at ``angle``
        [rad] (``x`` = column, ``y`` = row down: the point ``(row + r sin a, col + r cos a)``);
        drawn as a line from the centre to that point and a dot on the rim.
    walls : (W, 2, 2) array_like of float, optional
        Segments ``((row0, col0), (row1, col1))`` [pixels].
    frames : (F, 2, 2) array_like of float, optional
        The inner edges of a box's frame, segments as ``walls`` [pixels]: drawn in orange,
        thinner than the walls.
    labels : bool, optional
        Write each disk's 0-based index at its centre.
    thickness : float, optional
        Line width [pixels]; default scales with the image (1 px per 600 px of its larger side).

    Returns
    -------
    (H, W, 3) ndarray of uint8
        RGB.
    """
    import cv2

    out = _rgb8(image).copy()
    centers = np.asarray(centers, dtype=np.float64).reshape(-1, 2)
    radii = np.asarray(radii, dtype=np.float64).reshape(-1)
    if centers.shape[0] != radii.shape[0]:
        raise InputError(f"{centers.shape[0]} centres but {radii.shape[0]} radii")
    n = radii.shape[0]
    width = max(1, int(round(thickness if thickness else max(out.shape[:2]) / 600)))
    aa = cv2.LINE_AA
    if walls is not None:
        segs = np.asarray(walls, dtype=np.float64).reshape(-1, 2, 2)
        for (r0, c0), (r1, c1) in segs:
            cv2.line(out, _pt(r0, c0), _pt(r1, c1), OVERLAY_COLORS["wall"], width + 1, aa,
                     _SHIFT)
    if frames is not None:
        segs = np.asarray(frames, dtype=np.float64).reshape(-1, 2, 2)
        for (r0, c0), (r1, c1) in segs:
            cv2.line(out, _pt(r0, c0), _pt(r1, c1), OVERLAY_COLORS["frame"], width, aa,
                     _SHIFT)
    for (row, col), r in zip(centers, radii):
        cv2.circle(out, _pt(row, col), int(round(r * _ONE)), OVERLAY_COLORS["disk"], width,
                   aa, _SHIFT)
        cv2.circle(out, _pt(row, col), int(round(max(1.0, width) * _ONE)),
                   OVERLAY_COLORS["center"], -1, aa, _SHIFT)
    if contacts is not None:
        pairs = np.asarray(contacts).reshape(-1, 2)
        if pairs.size and (pairs.min() < 0 or pairs.max() >= n):
            raise InputError(f"contacts name disks outside 0..{n - 1}")
        for i, j in pairs.astype(np.int64):
            cv2.line(out, _pt(*centers[i]), _pt(*centers[j]), OVERLAY_COLORS["contact"],
                     width, aa, _SHIFT)
    if boundary_contacts is not None:
        rows = np.asarray(boundary_contacts, dtype=np.float64).reshape(-1, 2)
        for disk, angle in rows:
            i = int(disk)
            if not (0 <= i < n and disk == i):
                raise InputError(f"boundary contact on disk {disk}: not a disk index "
                                 f"0..{n - 1}")
            row, col = centers[i]
            tip = (row + radii[i] * math.sin(angle), col + radii[i] * math.cos(angle))
            cv2.line(out, _pt(row, col), _pt(*tip), OVERLAY_COLORS["boundary"], width, aa,
                     _SHIFT)
            cv2.circle(out, _pt(*tip), int(round(2.5 * width * _ONE)),
                       OVERLAY_COLORS["boundary"], -1, aa, _SHIFT)
    if labels:
        scale = max(0.3, float(np.median(radii)) / 40.0) if n else 0.5
        for k, (row, col) in enumerate(centers):
            cv2.putText(out, str(k), (int(col + 3), int(row - 3)), cv2.FONT_HERSHEY_SIMPLEX,
                        scale, OVERLAY_COLORS["disk"], max(1, width), aa)
    return out


def packing_overlay(image: ArrayLike, centers: ArrayLike, radii: ArrayLike, *,
                    contacts=None, walls=None, frames=None,
                    labels: bool = False) -> np.ndarray:
    """:func:`draw_overlay` of a packing's :class:`~forcetopo.photo.solve.packing_fit.ContactList`
    (disk pairs and boundary contacts, ``j = -1``) and its walls
    (:class:`~forcetopo.photo.solve.walls.Wall`).

    Parameters
    ----------
    image : (H, W) or (H, W, 3) array_like
        The photo.
    centers : (N, 2) array_like of float
        ``(row, col)`` [pixels].
    radii : (N,) array_like of float
        [pixels]
    contacts : ContactList, optional
    walls : sequence of Wall, optional
    frames : sequence of Wall, optional
        The inner edges of the box's frame
        (:func:`forcetopo.photo.solve.hidden.frame_edges`).
    labels : bool, optional
        Number the disks.

    Returns
    -------
    (H, W, 3) ndarray of uint8
        RGB.
    """
    pairs = boundary = segments = edges = None
    if contacts is not None:
        inner = contacts.j >= 0
        pairs = np.column_stack([contacts.i[inner], contacts.j[inner]])
        boundary = np.column_stack([contacts.i[~inner], contacts.angle[~inner]])
    if walls:
        segments = np.array([[w.p0, w.p1] for w in walls], dtype=np.float64)
    if frames:
        edges = np.array([[w.p0, w.p1] for w in frames], dtype=np.float64)
    return draw_overlay(image, centers, radii, contacts=pairs, boundary_contacts=boundary,
                        walls=segments, frames=edges, labels=labels)


def write_overlay_png(path: str | os.PathLike, overlay: np.ndarray) -> None:
    """Write an RGB uint8 overlay as PNG, atomically (:mod:`forcetopo._atomic`)."""
    import cv2

    from .._atomic import write_bytes_atomically

    ok, data = cv2.imencode(".png", np.ascontiguousarray(overlay[:, :, ::-1]))
    if not ok:
        raise OSError(f"cannot encode {os.fspath(path)} as PNG")
    write_bytes_atomically(path, data.tobytes())
