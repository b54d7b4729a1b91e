"""Atomic, durable file writes: every output of forcetopo is written this way.

A file is written under a temporary name in its own directory (``.NAME.tmp-PID-RANDOM``: the
process id and 64 random bits), created with ``O_CREAT | O_EXCL | O_NOFOLLOW`` so that a file
or symbolic link planted under that name is never opened or followed, flushed,
``fsync``-ed, renamed over the target with :func:`os.replace` (atomic on POSIX and Windows),
and then the directory is ``fsync``-ed so that the rename itself survives a power loss. A
reader, a crash or ``SIGKILL`` at any moment sees the old file or the new one, never a part of
one; at worst a stale temporary file remains (:func:`remove_stale_temp_files` deletes those of
processes no longer running). On any error the temporary file is removed and the target is
untouched.

Forms:

- :func:`write_text_atomically`, :func:`write_bytes_atomically`: the whole content at once;
- :func:`atomic_file`: a context manager yielding an open file (``csv``, PNG encoders);
- :func:`atomic_path`: a context manager yielding the temporary path (unpredictable, not yet
  existing), for writers that open the file themselves (``h5py.File``, ``Figure.savefig``);
- :func:`copy_atomically`: a real copy of a file (not a link), atomically;
- :func:`replace_atomically`: the last step alone, for a temporary file made by
  :func:`temp_path`; :func:`move_durably` renames a finished file or directory into place;
- :func:`staged_outputs`: the files of one command as a set (below).

The outputs of one command land as a set: :func:`staged_outputs` yields a new, private staging
directory ``OUT/.NAME.stage-PID-RANDOM/`` into which the command writes all its files (each
atomically, as above). Nothing in ``OUT`` changes while they are written: if any write fails
(a full disk, a signal), the staging directory is removed and ``OUT`` holds exactly the set of
the previous run. When all are written the set is committed: the staging directory is renamed
``OUT/.NAME.commit-PID-RANDOM/`` (the mark that the set is complete), each file is renamed into
its place, the files of the previous set of the same command that the new set lacks (listed
in ``OUT/.NAME.set``) are removed, the new list replaces the old and the marked directory is
removed. Renames need no space and cannot be torn; should the process be killed among them, the
next :func:`staged_outputs` on ``OUT`` (under the same output lock) finds the marked
directory and finishes the commit before anything else, so that ``OUT`` again holds one whole
set, the newest. Stale staging directories of processes no longer running are removed then
too.

The temporary name holds the process id, so stale files can be told from live ones, and random
bits, so that it cannot be guessed. An :class:`OSError` of a write (a full disk, a file-size
limit, a read-only directory) is raised with ``filename`` set to the target, so that the
command line names the file that failed (``forcetopo.cli``).
"""

from __future__ import annotations

import contextlib
import errno as _errno
import os
import re
import secrets
import shutil
from pathlib import Path
from typing import IO, Iterator

__all__ = [
    "atomic_file",
    "atomic_path",
    "copy_atomically",
    "open_exclusive",
    "fsync_directory",
    "move_durably",
    "remove_stale_temp_files",
    "replace_atomically",
    "staged_outputs",
    "temp_path",
    "write_bytes_atomically",
    "write_text_atomically",
]


def temp_path(path: str | os.PathLike) -> Path:
    """A new temporary name ``.NAME.tmp-PID-RANDOM`` next to ``path`` (not created; create it
    with :func:`open_exclusive` or an exclusive mode such as h5py's ``"x"``)."""
    path = Path(path)
    return path.with_name(f".{path.name}.tmp-{os.getpid()}-{secrets.token_hex(8)}")


#: ``.NAME.tmp-PID`` (older) or ``.NAME.tmp-PID-RANDOM``: the pid of the writer.
_TEMP_PID = re.compile(r"\.tmp-(\d+)(?:-[0-9a-f]+)?$")

_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)


def open_exclusive(tmp: str | os.PathLike, mode: str = "wb", **open_args) -> IO:
    """Create ``tmp`` and open it for writing: it must not exist (``O_EXCL``), and a symbolic
    link there is not followed (``O_NOFOLLOW``); mode ``"w"`` or ``"wb"``."""
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW | _CLOEXEC, 0o666)
    try:
        return open(fd, mode, **open_args)
    except BaseException:
        os.close(fd)
        raise


def named(exc: OSError, path: str | os.PathLike) -> OSError:
    """``exc`` as an :class:`OSError` whose ``filename`` is ``path`` (the target, not the
    temporary name), keeping its errno (HDF5 names it only in the message)."""
    code = getattr(exc, "errno", None)
    if code is None:
        found = re.search(r"errno = (\d+)", str(exc))
        code = int(found[1]) if found else None
    reason = (os.strerror(code) if code is not None else
              getattr(exc, "strerror", None) or " ".join(str(exc).split()) or type(exc).__name__)
    if code is None:
        code = _errno.EIO
    return OSError(code, reason, os.fspath(path))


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
    try:
        _fsync_path(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        raise named(exc, path) from None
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
    >>> import h5py, pathlib, tempfile
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "out.h5"
    >>> with atomic_path(out) as tmp:
    ...     with h5py.File(tmp, "w") as f:
    ...         f["x"] = [1, 2, 3]
    >>> with h5py.File(out) as f:
    ...     f["x"][:].tolist()
    [1, 2, 3]
    """
    path = Path(path)
    tmp = temp_path(path)
    try:
        yield tmp
        replace_atomically(tmp, path)
    except OSError as exc:
        _discard(tmp)
        raise named(exc, path) from None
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
    created = False
    try:
        with open_exclusive(tmp, mode, **open_args) as fh:
            created = True
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        fsync_directory(path.parent)
    except OSError as exc:
        if created or not isinstance(exc, FileExistsError):  # never remove what is not ours
            _discard(tmp)
        raise named(exc, path) from None
    except BaseException:
        # a signal can land between the exclusive create and ``created = True``: the name is
        # this process's own (pid and random), so whatever is there is ours to remove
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


def copy_atomically(src: str | os.PathLike, dst: str | os.PathLike) -> Path:
    """Copy the file ``src`` to ``dst`` (a real copy of its bytes, never a link), atomically;
    returns ``dst``."""
    with open(src, "rb") as source, atomic_file(dst, "wb") as target:
        shutil.copyfileobj(source, target, 1 << 20)
    return Path(dst)


def remove_stale_temp_files(path: str | os.PathLike) -> list[Path]:
    """Delete ``.NAME.tmp-PID[-RANDOM]`` files next to ``path`` left by processes no longer
    running (and this process's own, which no writer of it has open any more).

    Returns the paths deleted. Temporary files of live processes are kept; a symbolic link
    is removed, never followed.
    """
    path = Path(path)
    removed = []
    for tmp in path.parent.glob(f".{glob_escape(path.name)}.tmp-*"):
        found = _TEMP_PID.search(tmp.name)
        if found is None:
            continue
        pid = int(found[1])
        if pid != os.getpid():
            try:
                os.kill(pid, 0)
                continue  # alive (or not ours to signal): leave it
            except ProcessLookupError:
                pass
            except PermissionError:
                continue
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            continue
        removed.append(tmp)
    return removed


def glob_escape(name: str) -> str:
    """``name`` with the glob characters ``*?[`` taken literally."""
    return re.sub(r"([*?\[])", r"[\1]", name)


#: ``.NAME.stage-PID-RANDOM`` (being written) and ``.NAME.commit-PID-RANDOM`` (complete, being
#: renamed into place): the staging directories of :func:`staged_outputs`.
_STAGE = re.compile(r"^\.(?P<name>.+)\.(?P<state>stage|commit)-(?P<pid>\d+)-[0-9a-f]+$")


def _set_name(name: str) -> str:
    return f".{name}.set"


def _files_under(root: Path) -> list[str]:
    """The files under ``root``, as sorted POSIX paths relative to it."""
    return sorted(p.relative_to(root).as_posix() for p in root.rglob("*")
                  if p.is_file() or p.is_symlink())


def _read_set(path: Path) -> list[str]:
    try:
        text = path.read_text(encoding="utf-8")
    except (FileNotFoundError, UnicodeDecodeError):
        return []
    return [line for line in text.splitlines() if line and not line.startswith("/")
            and ".." not in Path(line).parts]


def _finish_commit(commit: Path, out: Path, name: str) -> None:
    """Rename every file still in the marked directory ``commit`` into ``out``, remove the
    previous set's files the new set lacks, replace the set's list, remove ``commit``
    (each step can be redone: a commit cut short is finished by calling this again)."""
    listing = commit / _set_name(name)
    new = _read_set(listing)
    directories = {out}
    for rel in _files_under(commit):
        if rel == _set_name(name):
            continue
        target = out / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        os.replace(commit / rel, target)
        directories.add(target.parent)
    if listing.exists():
        kept = set(new)
        for rel in _read_set(out / _set_name(name)):
            if rel not in kept:
                stale = out / rel
                with contextlib.suppress(FileNotFoundError, IsADirectoryError):
                    stale.unlink()
                directories.add(stale.parent)
        os.replace(listing, out / _set_name(name))
    for directory in directories:
        fsync_directory(directory)
    shutil.rmtree(commit, ignore_errors=True)
    fsync_directory(out)


def finish_staged_outputs(out: str | os.PathLike) -> list[Path]:
    """Finish the commits cut short in ``out`` and remove the staging directories of processes
    no longer running; the caller holds ``out``'s output lock. Returns the directories
    handled."""
    out = Path(out)
    handled = []
    try:
        entries = list(out.iterdir())
    except (FileNotFoundError, NotADirectoryError):
        return handled
    for entry in sorted(entries):
        found = _STAGE.match(entry.name)
        if found is None or entry.is_symlink() or not entry.is_dir():
            continue
        if found["state"] == "commit":
            _finish_commit(entry, out, found["name"])
        else:
            pid = int(found["pid"])
            if pid != os.getpid():
                try:
                    os.kill(pid, 0)
                    continue  # a live writer's
                except ProcessLookupError:
                    pass
                except PermissionError:
                    continue
            shutil.rmtree(entry, ignore_errors=True)
        handled.append(entry)
    return handled


class StagedOutputs:
    """The staging directory of one command's outputs (:func:`staged_outputs`).

    Attributes
    ----------
    out : Path
        The output directory the set lands in.
    path : Path
        Where the command writes its files (a directory inside ``out``).
    """

    def __init__(self, out: Path, path: Path) -> None:
        self.out = out
        self.path = path

    def final(self, text: str | os.PathLike) -> str:
        """``text`` (a path, or a line naming paths) with the staging directory replaced by
        ``out``: what the file is called once the set is committed."""
        return os.fspath(text).replace(os.fspath(self.path), os.fspath(self.out))


@contextlib.contextmanager
def staged_outputs(out: str | os.PathLike, name: str, *,
                   prune: bool = True) -> Iterator[StagedOutputs]:
    """Write one command's outputs as a set (module docstring): yields a
    :class:`StagedOutputs` whose ``path`` the command writes into; on success they all
    replace their namesakes in ``out`` (and the previous set's files the new one lacks are
    removed), on any error none of them do and ``out`` is as it was.

    Parameters
    ----------
    out : path
        The output directory (created if needed). The caller holds its output lock.
    name : str
        The command's name: each command has its own set (``OUT/.NAME.set``).
    prune : bool
        Remove the previous set's files that the new set lacks (True), or keep them (False:
        the files written replace their namesakes, the others stay, as for ``figures
        --only``).

    An :class:`OSError` naming a file in the staging directory is raised naming the file's
    place in ``out`` instead.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    finish_staged_outputs(out)
    stage = out / f".{name}.stage-{os.getpid()}-{secrets.token_hex(8)}"
    try:
        os.mkdir(stage, 0o700)
    except OSError as exc:
        raise named(exc, out) from None
    staged = StagedOutputs(out, stage)
    try:
        yield staged
        if prune:
            files = _files_under(stage)
            write_text_atomically(stage / _set_name(name), "".join(f"{f}\n" for f in files))
        commit = stage.with_name(stage.name.replace(".stage-", ".commit-", 1))
        os.replace(stage, commit)
    except OSError as exc:
        shutil.rmtree(stage, ignore_errors=True)
        if exc.filename is not None:
            exc = named(exc, staged.final(exc.filename))
        raise exc from None
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    try:
        _finish_commit(commit, out, name)
    except BaseException:
        # a signal among the renames: finish them (they are quick and cannot fail for
        # space), so that the set is whole before the interruption is reported
        with contextlib.suppress(OSError):
            _finish_commit(commit, out, name)
        raise
