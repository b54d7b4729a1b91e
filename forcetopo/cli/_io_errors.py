"""The one line a command prints for an I/O error (``forcetopo.cli.main``'s boundary)."""

from __future__ import annotations

import errno
import os
import re

__all__ = ["io_error_line"]

#: errno -> what to do about it.
_FIXES = {
    errno.ENOSPC: "free space on its filesystem, or write elsewhere (--out)",
    errno.EDQUOT: "free space within the disk quota, or write elsewhere (--out)",
    errno.EFBIG: "raise the file-size limit (ulimit -f), or write elsewhere (--out)",
    errno.EROFS: "the filesystem is read-only: write elsewhere (--out)",
    errno.EACCES: "check its permissions, or write elsewhere (--out)",
    errno.EPERM: "check its permissions, or write elsewhere (--out)",
    errno.ENOENT: "check the path",
    errno.ENOTDIR: "check the path",
    errno.EISDIR: "give a file, not a directory",
    errno.ELOOP: "a symbolic link is in the way: remove it",
    errno.EEXIST: "a file is in the way: remove it",
}


def _code(exc: OSError) -> int | None:
    if exc.errno is not None:
        return exc.errno
    found = re.search(r"errno = (\d+)", str(exc))  # HDF5 names it only in its message
    return int(found[1]) if found else None


def io_error_line(exc: BaseException) -> str:
    """One line for an :class:`OSError` or :class:`MemoryError`: the file, why, what to do.

    Examples
    --------
    >>> io_error_line(OSError(28, "No space left on device", "out/betti.csv"))
    "'out/betti.csv': No space left on device; free space on its filesystem, or write elsewhere (--out)"
    """
    if isinstance(exc, MemoryError):
        return ("out of memory; use a smaller input (fewer disks, a coarser resolution) or a "
                "machine with more memory")
    code = _code(exc)
    reason = (exc.strerror if isinstance(exc, OSError) and exc.strerror else
              os.strerror(code) if code is not None else " ".join(str(exc).split()))
    if len(reason) > 200:
        reason = reason[:200] + "..."
    name = getattr(exc, "filename", None)
    where = f"{os.fspath(name)!r}: " if isinstance(name, (str, bytes, os.PathLike)) else ""
    fix = _FIXES.get(code, "")
    return f"{where}{reason}" + (f"; {fix}" if fix else "")
