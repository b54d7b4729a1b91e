"""Atomic, durable file writes: every output of forcetopo is written this way.

A file is written under a temporary name in its own directory (``.NAME.tmp-PID``), flushed,
``fsync``-ed, renamed over the target with :func:`os.replace` (atomic on POSIX and Windows),
and then the directory is ``fsync``-ed so that the rename itself survives a power loss. A
reader, a crash or ``SIGKILL`` at any moment sees the old file or the new one, never a part of
one; at worst a stale temporary file remains (:func:`remove_stale_temp_files` deletes those of
processes no longer running). On any error the temporary file is removed and the target is
untouched.

Forms:

- :func:`write_text_atomically`, :func:`write_bytes_atomically`: the whole content at once;
- :func:`atomic_file`: a context manager yielding an open file (``csv``, PNG encoders);
- :func:`atomic_path`: a context manager yielding the temporary path, for writers that open
  the file themselves (``h5py.File``, ``Figure.savefig``);
- :func:`replace_atomically`: the last step alone, for a temporary file made by
  :func:`temp_path`; :func:`move_durably` renames a finished file or directory into place.

One writer per target per process at a time: the temporary name holds the process id, so two
processes never collide, and stale files can be told from live ones.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import IO, Iterator

__all__ = [
    "atomic_file",
    "atomic_path",
    "fsync_directory",
    "move_durably",
    "remove_stale_temp_files",
    "replace_atomically",
    "temp_path",
    "write_bytes_atomically",
    "write_text_atomically",
]


def temp_path(path: str | os.PathLike) -> Path:
    """The temporary name ``.NAME.tmp-PID`` next to ``path`` that this process writes."""
    path = Path(path)
    return path.with_name(f".{path.name}.tmp-{os.getpid()}")


def _fsync_path(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def fsync_directory(directory: str | os.PathLike) -> None:
    """``fsync`` a directory, making the renames and creations in it durable.

    Platforms or filesystems that cannot open or sync a directory (Windows, some network
    filesystems) are skipped silently: there the rename is still atomic.
    """
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _discard(tmp: Path) -> None:
    try:
        tmp.unlink(missing_ok=True)
    except OSError:  # e.g. a read-only directory: the original error is the one to see
        pass


def replace_atomically(tmp: str | os.PathLike, path: str | os.PathLike) -> None:
    """``fsync`` the finished file ``tmp``, rename it over ``path``, ``fsync`` the directory."""
    tmp, path = Path(tmp), Path(path)
    _fsync_path(tmp)
    os.replace(tmp, path)
    fsync_directory(path.parent)


def move_durably(src: str | os.PathLike, dst: str | os.PathLike) -> None:
    """Rename ``src`` (a finished file or directory) to ``dst`` with :func:`os.replace` and
    ``fsync`` the directories involved."""
    src, dst = Path(src), Path(dst)
    os.replace(src, dst)
    fsync_directory(dst.parent)
    if src.parent.resolve() != dst.parent.resolve():
        fsync_directory(src.parent)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield the temporary path to write; on success it replaces ``path`` atomically.

    Examples
    --------
    >>> import h5py                                           # doctest: +SKIP
    >>> with atomic_path("out.h5") as tmp:                    # doctest: +SKIP
    ...     with h5py.File(tmp, "w") as f:
    ...         f["x"] = [1, 2, 3]
    """
    path = Path(path)
    tmp = temp_path(path)
    try:
        yield tmp
        replace_atomically(tmp, path)
    except BaseException:
        _discard(tmp)
        raise


@contextlib.contextmanager
def atomic_file(path: str | os.PathLike, mode: str = "wb", **open_args) -> Iterator[IO]:
    """Yield a file open for writing (``mode`` ``"wb"`` or ``"w"``; ``open_args`` such as
    ``encoding``, ``newline`` go to :func:`open`); on success it replaces ``path``
    atomically, on error ``path`` is untouched."""
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_file writes a new file: mode must be 'w' or 'wb', got {mode!r}")
    path = Path(path)
    tmp = temp_path(path)
    try:
        with open(tmp, mode, **open_args) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        fsync_directory(path.parent)
    except BaseException:
        _discard(tmp)
        raise


def write_bytes_atomically(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically and durably; returns the path."""
    with atomic_file(path, "wb") as fh:
        fh.write(data)
    return Path(path)


def write_text_atomically(path: str | os.PathLike, text: str, *, encoding: str = "utf-8",
                          newline: str = "") -> Path:
    """Write ``text`` to ``path`` atomically and durably; returns the path.

    ``newline=""`` (default) writes line endings as given; ``None`` translates ``"\\n"`` to the
    platform's.
    """
    with atomic_file(path, "w", encoding=encoding, newline=newline) as fh:
        fh.write(text)
    return Path(path)


def remove_stale_temp_files(path: str | os.PathLike) -> list[Path]:
    """Delete ``.NAME.tmp-PID`` files next to ``path`` left by processes no longer running.

    Returns the paths deleted. Temporary files of live processes are kept.
    """
    path = Path(path)
    removed = []
    for tmp in path.parent.glob(f".{path.name}.tmp-*"):
        pid_text = tmp.name.rsplit("-", 1)[-1]
        if not pid_text.isdigit():
            continue
        pid = int(pid_text)
        if pid != os.getpid():
            try:
                os.kill(pid, 0)
                continue  # alive (or not ours to signal): leave it
            except ProcessLookupError:
                pass
            except PermissionError:
                continue
        tmp.unlink(missing_ok=True)
        removed.append(tmp)
    return removed
