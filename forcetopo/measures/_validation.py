"""Input checks shared by the measures (one-line messages naming the problem and the fix)."""

from __future__ import annotations

import numpy as np

from .. import defaults
from ..errors import InputError, InputTypeError

__all__ = ["as_values", "as_pairs", "as_thresholds", "as_bins", "as_friction", "FRICTIONS",
           "snapshot_contact_rows", "check_snapshot_arrays"]

#: The two friction models of the paper: ``"static"`` (Cundall-Strack spring, ``kt > 0``) and
#: ``"kinetic"`` (viscous tangential damping only, ``kt = 0``).
FRICTIONS = defaults.FRICTIONS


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
