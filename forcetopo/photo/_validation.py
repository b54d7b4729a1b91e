"""The checks of the photo functions' arguments, written once: each raises
:class:`~forcetopo.errors.InputError` naming the parameter."""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError


def check_choice(name: str, value, allowed) -> None:
    """``value`` is one of ``allowed``."""
    if value not in allowed:
        raise InputError(f"{name} must be one of {', '.join(map(str, allowed))}; got "
                         f"{value!r}")


def check_fraction(name: str, value: float, *, what: str = "") -> None:
    """``0 < value <= 1`` (``what`` says what kind of number, e.g. ``"a quantile "``)."""
    if not (0 < value <= 1):
        raise InputError(f"{name} must be {what}in (0, 1], got {value}")


def check_pixels(name: str, value: float) -> None:
    """A finite length ``>= 0`` [pixels]."""
    if not (math.isfinite(value) and value >= 0):
        raise InputError(f"{name} must be a finite number >= 0 [pixels], got {value}")


def image_2d(name: str, value) -> np.ndarray:
    """``value`` as a float64 ``(H, W)`` array."""
    image = np.asarray(value, dtype=np.float64)
    if image.ndim != 2:
        raise InputError(f"{name} must have shape (H, W), got {image.shape}")
    return image


def check_disks_in_photo(centers: np.ndarray, radii: np.ndarray, shape: tuple[int, int],
                         where: str) -> None:
    """Given disks fit the photo, checked before anything is allocated for them: finite
    centres ``(row, col)`` inside the ``(H, W)`` photo and radii ``0 < r <= max(H, W) / 2``
    [pixels] (a disk wider than the photo cannot be one of its disks, and its pixels would
    be allocated for nothing)."""
    centers = np.asarray(centers, dtype=np.float64).reshape(-1, 2)
    radii = np.asarray(radii, dtype=np.float64).reshape(-1)
    height, width = shape
    if centers.shape[0] != radii.size:
        raise InputError(f"{where}: {centers.shape[0]} centres but {radii.size} radii; give "
                         "one radius per disk")
    bad = ~np.isfinite(radii) | (radii <= 0) | (radii > max(height, width) / 2)
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        raise InputError(f"{where}: disk {k} has radius {radii[k]:g} px, which does not fit the "
                         f"{width} x {height} photo; give radii in (0, {max(height, width) / 2:g}] "
                         "[pixels]")
    rows, cols = centers[:, 0], centers[:, 1]
    outside = ~(np.isfinite(rows) & np.isfinite(cols) & (rows >= -0.5) & (rows <= height - 0.5)
                & (cols >= -0.5) & (cols <= width - 0.5))
    if np.any(outside):
        k = int(np.flatnonzero(outside)[0])
        raise InputError(f"{where}: disk {k}'s centre (row {rows[k]:g}, column {cols[k]:g}) is "
                         f"outside the {width} x {height} photo; give centres inside it [pixels]")
