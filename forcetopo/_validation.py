"""The checks of arguments, written once for every package: arrays, images, thresholds, bins,
contact lists and snapshots, photo parameters. Each raises
:class:`~forcetopo.errors.InputError` (or :class:`~forcetopo.errors.InputTypeError` for a wrong
kind) with a one-line message naming the parameter, the problem and the fix."""

from __future__ import annotations

import math
import numbers

from typing import Any

import numpy as np

from . import defaults
from .errors import InputError, InputTypeError

__all__ = ["InputTypeError", "HOMOLOGY_MAX_PIXELS", "check_homology_size", "as_float_array",
           "as_disks", "as_image", "as_binary", "as_thresholds", "as_min_hole_area", "as_values",
           "as_increasing", "as_count", "as_pairs", "as_bins", "as_friction", "FRICTIONS",
           "contact_pairs_and_forces", "snapshot_contact_rows", "check_snapshot_arrays",
           "check_choice", "check_fraction", "check_pixels", "image_2d", "check_disks_in_photo"]

#: The two friction models of the paper: ``"static"`` (Cundall-Strack spring, ``kt > 0``) and
#: ``"kinetic"`` (viscous tangential damping only, ``kt = 0``).
FRICTIONS = defaults.FRICTIONS

# ----------------------------------------------------------------------------- images

#: dtypes the kernels take as they are; other integer dtypes are widened to int64 (uint64 to
#: float64), other floats to float64, bool is viewed as uint8.
_NATIVE_DTYPES = (np.float64, np.float32, np.uint8, np.uint16, np.int32, np.int64)


def _real_array(value, name: str, *, what: str = "an array",
                kinds: str = "real numbers") -> np.ndarray:
    """``np.asarray(value)`` of a real (or boolean) dtype; ``what`` and ``kinds`` say what was
    expected in the messages."""
    try:
        arr = np.asarray(value)
    except Exception as exc:  # ragged lists and the like
        raise InputTypeError(f"{name} must be {what} of numbers; could not convert it "
                             f"({exc})") from None
    if arr.dtype.kind not in "biuf":
        raise InputTypeError(f"{name} must hold {kinds}, got dtype {arr.dtype}; convert "
                             f"it, e.g. with np.asarray(x, dtype=float)")
    return arr


def _as_2d_array(image, name: str) -> np.ndarray:
    arr = _real_array(image, name, what="a 2-D array", kinds="real numbers or booleans")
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


#: Largest image the homology kernels take [pixels]: int32 union-find indices, plus the
#: outside node.
HOMOLOGY_MAX_PIXELS = 2**31 - 2


def check_homology_size(shape: tuple[int, int], name: str) -> None:
    """An image of ``shape`` fits the homology kernels' int32 indices (InputError if not)."""
    if shape[0] * shape[1] > HOMOLOGY_MAX_PIXELS:
        raise InputError(f"{name} has {shape[0] * shape[1]} pixels, more than the "
                         f"{HOMOLOGY_MAX_PIXELS} supported; split it into tiles")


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


def as_thresholds(thresholds, name: str = "thresholds") -> np.ndarray:
    """A C-contiguous 1-D float64 array of finite thresholds, at least one (a scalar is one;
    any order, repeats allowed). The one rule of the homology and the measures."""
    try:
        arr = np.asarray(thresholds)
    except Exception as exc:
        raise InputTypeError(f"{name} must be a 1-D array of numbers; could not convert "
                             f"them ({exc})") from None
    if arr.dtype.kind not in "biuf":
        raise InputTypeError(f"{name} must be real numbers, got dtype {arr.dtype}; pass "
                             f"floats, e.g. np.linspace(0, 3, 61)")
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        raise InputError(f"{name} must be 1-D, got shape {arr.shape}; pass a non-empty 1-D "
                         f"array, e.g. np.linspace(0, 3, 61)")
    if arr.size == 0:
        raise InputError(f"{name} is empty; pass a non-empty 1-D array of at least one "
                         f"value, e.g. np.linspace(0, 3, 61)")
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    if not np.isfinite(arr).all():
        raise InputError(f"{name} must be finite; found NaN or infinity")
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


# ----------------------------------------------------------------------------- arrays, contacts


def as_float_array(name: str, value, shape_desc: str, ndim: int,
                   last: int | None = None) -> np.ndarray:
    """A C-contiguous float64 array of ``ndim`` dimensions (the last of length ``last`` if
    given) without NaN or infinities; ``shape_desc`` (``"(N, 2)"``) is named in the message."""
    arr = np.asarray(value)
    if arr.dtype.kind not in "biuf":
        raise InputTypeError(f"{name} must be a real numeric array, got dtype {arr.dtype}")
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    if arr.ndim != ndim or (last is not None and arr.shape[-1] != last):
        raise InputError(f"{name} must have shape {shape_desc}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be finite; found NaN or infinity")
    return arr


def as_disks(positions, radii, values=None, *, names=("positions", "force")):
    """C-contiguous float64 ``(N, 2)`` centres, ``(N,)`` radii > 0 and ``(N,)`` values (or
    None), all finite; ``names`` are those of the centres and values in the messages."""
    where, what = names
    positions = as_float_array(where, positions, "(N, 2)", 2, 2)
    n = positions.shape[0]
    radii = as_float_array("radii", radii, "(N,)", 1)
    if values is not None:
        values = as_float_array(what, values, "(N,)", 1)
    if radii.shape[0] != n or (values is not None and values.shape[0] != n):
        given = [n, radii.shape[0]] + ([] if values is None else [values.shape[0]])
        names = f"{where} and radii" if values is None else f"{where}, radii and {what}"
        raise InputError(f"{names} must have the same length N, got "
                         f"{', '.join(map(str, given))}")
    if np.any(radii <= 0):
        raise InputError(f"radii must be > 0, got minimum {radii.min()}")
    return positions, radii, values


def as_increasing(name: str, values: Any, *, min_len: int) -> list[float]:
    """At least ``min_len`` finite, strictly increasing numbers as a list of floats (the
    thresholds and bins stored in an ensemble's manifest)."""
    arr = np.asarray(values, dtype=np.float64) if values is not None else None
    if arr is None or arr.ndim != 1 or len(arr) < min_len or not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be a 1-D list of at least {min_len} finite numbers")
    if np.any(np.diff(arr) <= 0):
        raise InputError(f"{name} must be strictly increasing")
    return [float(v) for v in arr]


def as_count(name: str, value: Any, *, minimum: int, fix: str) -> int:
    """A whole number ``>= minimum`` (not a bool) as an int; ``fix`` ends the message."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InputError(f"{name}={value!r} is invalid: {fix}")
    return int(value)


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


def contact_pairs_and_forces(snapshot) -> tuple[np.ndarray, np.ndarray]:
    """``snapshot.contacts`` as (M, 2) int64 and ``snapshot.contact_normal_force`` as (M,)
    float64, checked: indices in range (walls -1..-4), one finite force per row. Cost O(M)."""
    pairs = as_pairs(snapshot.contacts, snapshot.n, "snapshot.contacts", walls=True)
    fn = _real_array(snapshot.contact_normal_force, "snapshot.contact_normal_force")
    fn = np.asarray(fn, dtype=np.float64).reshape(-1)
    if fn.shape[0] != pairs.shape[0]:
        raise InputError(f"snapshot.contact_normal_force has {fn.shape[0]} entries but "
                         f"snapshot.contacts has {pairs.shape[0]} rows; they must match")
    if not np.all(np.isfinite(fn)):
        raise InputError("snapshot.contact_normal_force must be finite; found NaN or "
                         "infinity (a corrupted or diverged snapshot)")
    return pairs, fn


def snapshot_contact_rows(snapshot) -> tuple[np.ndarray, np.ndarray]:
    """``snapshot.contacts`` as (M, 2) int64 and ``snapshot.contact_normal_force`` as (M,)
    float64, checked: indices in range, finite forces, no disk in contact with itself, no
    row between two walls, no disk-disk pair listed twice (a disk-wall row may repeat: a
    disk touching two disks of one rough wall)."""
    pairs, fn = contact_pairs_and_forces(snapshot)
    if pairs.shape[0]:
        if np.any(pairs[:, 0] == pairs[:, 1]):
            k = int(np.argmax(pairs[:, 0] == pairs[:, 1]))
            raise InputError(f"snapshot.contacts row {k} pairs {pairs[k, 0]} with itself; "
                             f"each row must name two different disks (or a disk and a wall)")
        if np.any((pairs < 0).all(axis=1)):
            k = int(np.argmax((pairs < 0).all(axis=1)))
            raise InputError(f"snapshot.contacts row {k} is between two walls "
                             f"({pairs[k, 0]}, {pairs[k, 1]}); walls do not touch each other")
        bulk = np.sort(pairs[(pairs >= 0).all(axis=1)], axis=1)
        if bulk.shape[0] != np.unique(bulk, axis=0).shape[0]:
            raise InputError("snapshot.contacts lists a disk-disk pair twice (in either "
                             "order); each contact must appear once")
    return pairs, fn


def check_snapshot_arrays(snapshot, fields=("positions", "radii", "force")) -> None:
    """Positions (N, 2) finite, radii (N,) finite and > 0, force (N,) finite and >= 0 (the
    ``fields`` named)."""
    n = snapshot.n
    shapes = {"positions": (n, 2), "radii": (n,), "force": (n,)}
    for name in fields:
        shape = shapes[name]
        arr = _real_array(getattr(snapshot, name), f"snapshot.{name}")
        if arr.shape != shape:
            raise InputError(f"snapshot.{name} must have shape {shape}, got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise InputError(f"snapshot.{name} must be finite; found NaN or infinity (a "
                             f"corrupted or diverged snapshot)")
    if n and "radii" in fields and not np.all(np.asarray(snapshot.radii) > 0):
        raise InputError(f"snapshot.radii must be > 0 [d_ave], got minimum "
                         f"{np.min(snapshot.radii)}")
    if n and "force" in fields and not np.all(np.asarray(snapshot.force) >= 0):
        raise InputError(f"snapshot.force must be >= 0 (a sum of |F_n|), got minimum "
                         f"{np.min(snapshot.force)}")


# ----------------------------------------------------------------------------- photos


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
