"""Input checks shared by the measures (one-line messages naming the problem and the fix)."""

from __future__ import annotations

import numpy as np

from ..errors import InputError, InputTypeError

__all__ = ["as_values", "as_pairs", "as_thresholds", "as_bins", "as_friction", "FRICTIONS"]

#: The two friction models of the paper: ``"static"`` (Cundall-Strack spring, ``kt > 0``) and
#: ``"kinetic"`` (viscous tangential damping only, ``kt = 0``).
FRICTIONS = ("static", "kinetic")


def _real_array(value, name: str) -> np.ndarray:
    try:
        arr = np.asarray(value)
    except Exception as exc:  # ragged lists and the like
        raise InputTypeError(f"{name} must be an array of numbers; could not convert it "
                             f"({exc})") from None
    if arr.dtype.kind not in "biuf":
        raise InputTypeError(f"{name} must hold real numbers, got dtype {arr.dtype}; convert "
                             f"it, e.g. with np.asarray(x, dtype=float)")
    return arr


def as_values(value, name: str = "values") -> np.ndarray:
    """A C-contiguous 1-D float64 array of finite numbers."""
    arr = _real_array(value, name)
    if arr.ndim != 1:
        raise InputError(f"{name} must be 1-D, got shape {arr.shape}")
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be finite; found NaN or infinity")
    return arr


def as_pairs(pairs, n: int, name: str = "pairs", *, walls: bool = False) -> np.ndarray:
    """A C-contiguous ``(M, 2)`` int64 array of particle indices in ``0..n-1`` (and, with
    ``walls``, wall ids -1..-4)."""
    arr = _real_array(pairs, name)
    if arr.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    if arr.dtype.kind not in "iu":
        raise InputTypeError(f"{name} must be an integer array, got dtype {arr.dtype}")
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise InputError(f"{name} must have shape (M, 2), got {arr.shape}")
    arr = np.ascontiguousarray(arr, dtype=np.int64)
    low = -4 if walls else 0
    if arr.min() < low or arr.max() >= n:
        what = f"particles 0..{n - 1}" + (" or walls -1..-4" if walls else "")
        raise InputError(f"{name} must index {what}, got values in "
                         f"[{arr.min()}, {arr.max()}]")
    return arr


def as_thresholds(thresholds, name: str = "thresholds") -> np.ndarray:
    """A 1-D, non-empty float64 array of finite thresholds (any order)."""
    arr = _real_array(thresholds, name)
    arr = np.ascontiguousarray(np.atleast_1d(arr), dtype=np.float64)
    if arr.ndim != 1 or arr.size == 0:
        raise InputError(f"{name} must be a non-empty 1-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be finite; found NaN or infinity")
    return arr


def as_bins(bins, name: str) -> np.ndarray:
    """Strictly increasing, finite bin edges (at least two)."""
    arr = as_thresholds(bins, name)
    if arr.size < 2 or not np.all(np.diff(arr) > 0):
        raise InputError(f"{name} must be at least two strictly increasing bin edges")
    return arr


def as_friction(friction) -> str:
    if friction not in FRICTIONS:
        raise InputError(f"friction must be 'static' or 'kinetic', got {friction!r}; use "
                         f"friction_of(config) to read it from a run's parameters")
    return friction
