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
