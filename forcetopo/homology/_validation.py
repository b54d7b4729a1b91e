"""Input checks shared by the homology wrappers (one-line messages naming problem and fix)."""

from __future__ import annotations

import numbers

import numpy as np

from ..errors import InputError, InputTypeError

__all__ = ["InputTypeError", "as_image", "as_binary", "as_thresholds", "as_min_hole_area"]

#: dtypes the kernels take as they are; other integer dtypes are widened to int64 (uint64 to
#: float64), other floats to float64, bool is viewed as uint8.
_NATIVE_DTYPES = (np.float64, np.float32, np.uint8, np.uint16, np.int32, np.int64)


def _as_2d_array(image, name: str) -> np.ndarray:
    try:
        arr = np.asarray(image)
    except Exception as exc:  # ragged lists and the like
        raise InputTypeError(f"{name} must be a 2-D array of numbers; could not convert "
                             f"it ({exc})") from None
    if arr.dtype.kind not in "biuf":
        raise InputTypeError(f"{name} must hold real numbers or booleans, got dtype "
                             f"{arr.dtype}; convert it, e.g. with np.asarray(x, dtype=float)")
    if arr.ndim != 2:
        raise InputError(f"{name} must be 2-D (rows, cols), got {arr.ndim}-D with shape "
                         f"{arr.shape}; pass one grey channel, e.g. img[..., 0]")
    if arr.size == 0:
        raise InputError(f"{name} is empty (shape {arr.shape}); homology needs at least one "
                         f"pixel")
    return arr


def as_image(image, name: str = "image") -> np.ndarray:
    """A C-contiguous 2-D real array without NaN or infinities, in a dtype the kernels take."""
    arr = _as_2d_array(image, name)
    if not arr.dtype.isnative:  # big-endian data (FITS, some TIFF/HDF5): compare as native
        arr = arr.astype(arr.dtype.newbyteorder("="))
    if arr.dtype == np.bool_:
        arr = arr.view(np.uint8)
    elif arr.dtype.kind == "f" and arr.dtype not in (np.float32, np.float64):
        arr = arr.astype(np.float64)
    elif arr.dtype == np.uint64:
        arr = arr.astype(np.float64)  # int64 would wrap values >= 2**63; order is kept
    elif arr.dtype.kind in "iu" and arr.dtype not in _NATIVE_DTYPES:
        arr = arr.astype(np.int64)
    if arr.dtype.kind == "f":
        finite = np.isfinite(arr)
        if not finite.all():
            bad = arr[~finite]
            what = "NaN" if np.isnan(bad).any() else "infinite values"
            raise InputError(f"{name} contains {what} ({bad.size} pixels); replace them "
                             f"first, e.g. np.nan_to_num({name}, nan=0.0)")
    return np.ascontiguousarray(arr)


def as_binary(binary, name: str = "binary") -> np.ndarray:
    """A C-contiguous 2-D uint8 array of 0/1 from a boolean (or 0/1-valued numeric) array."""
    arr = _as_2d_array(binary, name)
    if arr.dtype != np.bool_:
        ok = (arr == 0) | (arr == 1)
        if not ok.all():
            bad = arr[~ok].ravel()[0]
            raise InputError(f"{name} must contain only 0/1 or True/False, found {bad!r}; "
                             f"threshold it first (e.g. {name} > t) or use betti_curve")
        arr = arr.astype(np.bool_)
    return np.ascontiguousarray(arr).view(np.uint8)


def as_thresholds(thresholds) -> np.ndarray:
    """A 1-D float64 array of finite thresholds, at least one (any order, repeats allowed)."""
    try:
        arr = np.asarray(thresholds)
    except Exception as exc:
        raise InputTypeError(f"thresholds must be a 1-D array of numbers; could not convert "
                             f"them ({exc})") from None
    if arr.dtype.kind not in "biuf":
        raise InputTypeError(f"thresholds must be real numbers, got dtype {arr.dtype}; pass "
                             f"floats, e.g. np.linspace(0, 3, 61)")
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        raise InputError(f"thresholds must be 1-D, got shape {arr.shape}; pass e.g. "
                         f"np.linspace(0, 3, 61)")
    if arr.size == 0:
        raise InputError("thresholds is empty; pass at least one threshold, e.g. "
                         "np.linspace(0, 3, 61)")
    arr = arr.astype(np.float64)
    if not np.isfinite(arr).all():
        raise InputError("thresholds must be finite (no NaN or inf); to include every pixel "
                         "use a threshold below the image minimum")
    return arr


def as_min_hole_area(min_hole_area) -> int:
    """A non-negative int number of pixels."""
    if isinstance(min_hole_area, (bool, np.bool_)) or not isinstance(min_hole_area,
                                                                      numbers.Integral):
        raise InputTypeError(f"min_hole_area must be an integer number of pixels, got "
                             f"{min_hole_area!r}; pass an int, e.g. min_hole_area=5")
    value = int(min_hole_area)
    if value < 0:
        raise InputError(f"min_hole_area must be >= 0 pixels, got {value}; use 0 to count "
                         f"every hole")
    return value
