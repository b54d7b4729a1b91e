"""Centres files: disks of a photo as text rows ``x, y, r`` [pixels] (PeGS, MATLAB, NumPy).

Disks are returned in pixel units with centres as continuous ``(row, col)``, pixel centres at
integers (0-based, as in NumPy, OpenCV and scikit-image).
"""

from __future__ import annotations

import math
import os

import numpy as np

from .. import defaults
from ..errors import InputError

__all__ = ["read_centers"]


def _split_fields(line: str) -> list[str]:
    """Fields of one row: separated by commas, else semicolons, else white space."""
    for sep in (",", ";"):
        if sep in line:
            return [field.strip().strip("\"'") for field in line.split(sep)]
    return [field.strip("\"'") for field in line.split()]


def read_centers(path: str | os.PathLike, *,
                 index_base: int = defaults.CENTERS_INDEX_BASE,
                 shape: tuple[int, int] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Read disks from a CSV of ``x, y, r`` [pixels] (more columns are ignored).

    Parameters
    ----------
    path : str or path-like
        Text rows of numbers separated by commas (CSV), semicolons or white space (as
        ``numpy.savetxt`` writes them); an optional header row naming ``x``, ``y`` and ``r``
        (in any order) is used to find the columns, otherwise they are the first three.
    index_base : {1, 0}, optional
        1 (default) for MATLAB/PeGS files, where the first pixel's centre is ``(1, 1)``; 0 when
        it is ``(0, 0)`` (OpenCV, NumPy). ``x`` is the column and ``y`` the row.
    shape : (H, W), optional
        If given, a centre outside the image is an error.

    Returns
    -------
    centers : (N, 2) ndarray of float64
        0-based ``(row, col)`` [pixels].
    radii : (N,) ndarray of float64
        [pixels]

    Raises
    ------
    InputError
        Missing file, missing columns, non-numbers, radius <= 0 or centre outside the image;
        the message names the file and the row (1-based line number).
    """
    path = os.fspath(path)
    if index_base not in (0, 1):
        raise InputError(f"index_base must be 0 or 1, got {index_base}")
    try:
        with open(path, newline="") as f:
            text = f.read()
    except FileNotFoundError:
        raise InputError(f"{path}: no such centres file") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a directory, not a centres file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read centres file ({exc}); expected text rows "
                         "x,y,r [pixels]") from None
    columns = (0, 1, 2)
    start = 0
    lines = [(n, _split_fields(line)) for n, line in enumerate(text.splitlines(), 1)
             if line.strip()]
    if lines:
        first = [c.lower() for c in lines[0][1]]
        try:
            float(first[0])
        except (ValueError, IndexError):
            missing = [name for name in ("x", "y", "r") if name not in first]
            if len(missing) == 3:
                raise InputError(
                    f"{path}: line {lines[0][0]}: expected numbers x,y,r [pixels] (separated "
                    f"by commas, semicolons or spaces) or a header naming x, y, r; got "
                    f"{text.splitlines()[lines[0][0] - 1].strip()[:60]!r}"
                ) from None
            if missing:
                raise InputError(
                    f"{path}: line {lines[0][0]}: header lacks column(s) "
                    f"{', '.join(missing)}; expected x,y,r [pixels]"
                ) from None
            columns = tuple(first.index(name) for name in ("x", "y", "r"))
            start = 1
    data = []
    for lineno, row in lines[start:]:
        try:
            x, y, r = (float(row[c]) for c in columns)
        except IndexError:
            raise InputError(f"{path}: line {lineno}: expected columns x,y,r, got "
                             f"{len(row)} value(s)") from None
        except ValueError:
            raise InputError(f"{path}: line {lineno}: x, y, r must be numbers, got "
                             f"{','.join(row)!r}") from None
        if not all(math.isfinite(v) for v in (x, y, r)):
            raise InputError(f"{path}: line {lineno}: x, y, r must be finite")
        if r <= 0:
            raise InputError(f"{path}: line {lineno}: radius must be > 0, got {r}")
        row0, col0 = y - index_base, x - index_base
        if shape is not None:
            height, width = shape
            if not (-0.5 <= row0 <= height - 0.5 and -0.5 <= col0 <= width - 0.5):
                raise InputError(
                    f"{path}: line {lineno}: centre x={x}, y={y} is outside the "
                    f"{width} x {height} image (index base {index_base})"
                )
        data.append((row0, col0, r))
    if not data:
        raise InputError(f"{path}: no disks (expected rows x,y,r [pixels])")
    arr = np.array(data, dtype=np.float64)
    return np.ascontiguousarray(arr[:, :2]), np.ascontiguousarray(arr[:, 2])
