"""The format check of every forcetopo file: its ``format`` name and ``format_version``.

Each forcetopo file (HDF5 run files, ensemble summaries and measures, the JSON manifests)
records a ``format`` name and a ``"major.minor"`` ``format_version``. The policy, one for all
of them (``docs/file-format.md``): a reader accepts its own format name at its own major
version and any minor version (minor versions only add fields, which readers ignore); another
format name, another major version or an unreadable version is refused with
:class:`~forcetopo.errors.FormatVersionError` (a :class:`~forcetopo.errors.FormatError`)
naming the file and the version this forcetopo reads.
"""

from __future__ import annotations

import os
from typing import Any

from ..errors import FormatError, FormatVersionError

__all__ = ["check_format", "open_hdf5_checked", "parse_version", "text"]


def text(value: Any) -> Any:
    """A string attribute as ``str`` (h5py may return bytes); other values unchanged."""
    return value.decode() if isinstance(value, bytes) else value


def parse_version(version: Any) -> tuple[int, int] | None:
    """``"1.2"`` (str or bytes) -> ``(1, 2)``; None if it is not ``"major.minor"``."""
    try:
        major, minor = str(text(version)).split(".")
        return int(major), int(minor)
    except ValueError:
        return None


def check_format(path: str | os.PathLike, found_format: Any, found_version: Any, *,
                 format_name: str, version: tuple[int, int], what: str) -> tuple[int, int]:
    """Check a file's recorded ``format`` and ``format_version`` against what is read.

    Parameters
    ----------
    path : str or path-like
        The file, named in messages.
    found_format, found_version : str, bytes or None
        The ``format`` and ``format_version`` the file records.
    format_name : str
        The format name the reader reads.
    version : (int, int)
        The ``(major, minor)`` version the reader writes; every minor version of ``major`` is
        read.
    what : str
        What such a file is, for messages (e.g. ``"forcetopo simulation file"``).

    Returns
    -------
    (int, int)
        The file's version.

    Raises
    ------
    FormatVersionError
        Another format name, an unreadable version or another major version.
    """
    path = os.fspath(path)
    supported = f"{format_name!r} version {version[0]}.x"
    name = text(found_format)
    if name != format_name:
        raise FormatVersionError(f"{path!r} is not a {what} (format {name!r}); this forcetopo "
                                 f"reads {supported}")
    found = text(found_version)
    parsed = parse_version(found)
    if parsed is None:
        raise FormatVersionError(f"{path!r} has an unreadable format version {found!r}; this "
                                 f"forcetopo reads {supported}")
    if parsed[0] != version[0]:
        raise FormatVersionError(
            f"{path!r} has format version {found}, which this forcetopo does not read (it "
            f"reads {supported}); "
            + ("upgrade forcetopo" if parsed[0] > version[0] else "migrate the file"))
    return parsed


def open_hdf5_checked(path: str | os.PathLike, *, format_name: str, version: tuple[int, int],
                      what: str):
    """Open an HDF5 file read-only and :func:`check_format` its root attributes.

    Returns the open ``h5py.File`` (use it as a context manager).

    Raises
    ------
    FormatError
        Not a readable HDF5 file.
    FormatVersionError
        As :func:`check_format`.
    """
    import h5py

    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise FormatError(f"{os.fspath(path)!r} is not a readable HDF5 file ({exc})") from None
    try:
        check_format(path, f.attrs.get("format"), f.attrs.get("format_version"),
                     format_name=format_name, version=version, what=what)
    except BaseException:
        f.close()
        raise
    return f
