"""Opening the ensemble's own HDF5 files (summary, per-realization measures) for reading."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..errors import FormatError, FormatVersionError


def text(value: Any) -> Any:
    """An HDF5 string attribute as ``str`` (h5py may return bytes); other values unchanged."""
    return value.decode() if isinstance(value, bytes) else value


def open_checked(path: Path, *, format_name: str, version: tuple[int, int], what: str):
    """Open ``path`` read-only and check its ``format`` and major ``format_version``.

    Returns the open ``h5py.File`` (use it as a context manager).

    Raises
    ------
    FormatError
        Not a readable HDF5 file, or not a ``format_name`` file (``what`` names it).
    FormatVersionError
        Another major version.
    """
    import h5py

    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise FormatError(f"{str(path)!r} is not a readable HDF5 file ({exc})") from None
    try:
        if text(f.attrs.get("format")) != format_name:
            raise FormatError(f"{str(path)!r} is not a {what}")
        found = str(text(f.attrs.get("format_version", "")))
        if found.split(".")[0] != str(version[0]):
            raise FormatVersionError(
                f"{str(path)!r} has format version {found}; this forcetopo reads "
                f"{format_name} {version[0]}.x"
            )
    except BaseException:
        f.close()
        raise
    return f
