"""Damaged files of a realization: found before they are used, and redone.

Every file is written under a temporary name and renamed, so a kill never leaves half a file;
what remains is damage from outside: a disk or network filesystem that lost data, a copy cut
short, an edit, a flipped bit. Before a run file is resumed or measured it is read back whole,
every checksum checked (:func:`forcetopo.io.verify_run_file`); if that fails, the realization
resumes from the *previous good checkpoint*, a copy ``.rNNNN.good.h5`` of the version of the
run file that the last attempt started from or ended with (a real copy, so that damage to the
run file in place cannot reach it; it is removed once the realization is measured), or,
without one, starts afresh. Either way the result is bit for bit that of an undisturbed run
(runs are deterministic), and one line says what happened.

A measures file that does not read back, or whose checksums fail, is measured again from the
run file (:func:`measures_problem`); one of a newer major format version is refused
(:class:`~forcetopo.errors.FormatVersionError`), not overwritten.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import FormatError, FormatVersionError

__all__ = ["run_file_problem", "measures_problem", "good_path", "keep_good", "drop_good",
           "repair_run_file"]

# (h5py raises RuntimeError where HDF5 finds a bad metadata checksum while iterating a group)
_DAMAGE = (FormatError, OSError, KeyError, ValueError, TypeError, IndexError, RuntimeError)


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return (text[:200] + "...") if len(text) > 200 else text or type(exc).__name__


def _newer_format(path: Path, format_name: str | None = None,
                  version: tuple[int, int] | None = None) -> bool:
    """A forcetopo file (default: a run file) of a newer major format version: not damage
    (upgrade instead)."""
    import h5py

    from ..io.hdf5 import FORMAT_NAME, FORMAT_VERSION

    format_name = format_name or FORMAT_NAME
    version = version or FORMAT_VERSION
    try:
        with h5py.File(path, "r") as f:
            name, found = f.attrs.get("format"), f.attrs.get("format_version")
    except (OSError, RuntimeError, KeyError, ValueError):
        return False
    name = name.decode() if isinstance(name, bytes) else name
    found = found.decode() if isinstance(found, bytes) else str(found)
    try:
        return name == format_name and int(found.split(".")[0]) > version[0]
    except (ValueError, AttributeError):
        return False


def run_file_problem(path: str | Path) -> str:
    """"" if the run file reads back whole, every checksum checked, else one line saying why
    not (a file of a newer major format version raises FormatVersionError)."""
    from ..io.hdf5 import read_checkpoint, read_run_attrs, snapshot_table, verify_run_file

    path = Path(path)
    try:
        read_run_attrs(path)
        read_checkpoint(path)
        snapshot_table(path)
        verify_run_file(path)
    except _DAMAGE as exc:
        if _newer_format(path):
            raise
        return _one_line(exc)
    return ""


def measures_problem(path: str | Path, read, *, format_name: str | None = None,
                     version: tuple[int, int] | None = None) -> str:
    """"" if the measures file at ``path`` reads back with ``read`` and every checksum of it
    holds, else why not (``format_name`` and ``version``: what ``read`` reads).

    Raises
    ------
    FormatVersionError
        A measures file of a newer major format version (refused, not redone).
    """
    from ..io.integrity import verify_hdf5

    try:
        read(path)
        verify_hdf5(path)
    except FormatVersionError as exc:
        if format_name and version and _newer_format(Path(path), format_name, version):
            raise FormatVersionError(f"{exc}, or move the file away to measure it again") \
                from None
        return _one_line(exc)
    except _DAMAGE as exc:
        return _one_line(exc)
    return ""


def good_path(run_path: str | Path) -> Path:
    """``.rNNNN.good.h5`` next to ``rNNNN.h5``."""
    run_path = Path(run_path)
    return run_path.with_name(f".{run_path.stem}.good{run_path.suffix}")


def keep_good(run_path: str | Path) -> None:
    """Remember the run file as it is now as the previous good one: a copy, atomically (best
    effort: without room for it there is no fallback but a fresh start)."""
    from .._atomic import copy_atomically, remove_stale_temp_files

    run_path = Path(run_path)
    good = good_path(run_path)
    try:
        remove_stale_temp_files(good)  # e.g. left by a version that linked the file
        copy_atomically(run_path, good)
    except OSError:
        pass


def drop_good(run_path: str | Path) -> None:
    """Remove the previous good copy (and any temporary file of it left behind)."""
    from .._atomic import remove_stale_temp_files

    try:
        good_path(run_path).unlink()
    except OSError:
        pass
    try:
        remove_stale_temp_files(good_path(run_path))
    except OSError:
        pass


def repair_run_file(run_path: str | Path) -> str:
    """Check a run file before it is resumed. Returns "" if it is fine; else puts the previous
    good version in its place (or removes it, for a fresh start) and returns the one line
    that says so."""
    run_path = Path(run_path)
    problem = run_file_problem(run_path)
    if not problem:
        keep_good(run_path)
        return ""
    good = good_path(run_path)
    if good.exists() and not run_file_problem(good):
        from .._atomic import move_durably
        from ..io.hdf5 import read_checkpoint

        checkpoint = read_checkpoint(good)
        step = int(checkpoint.attrs.get("step", 0)) if checkpoint else 0
        move_durably(good, run_path)
        keep_good(run_path)
        return (f"{run_path.name} is damaged ({problem}); resumed from its previous good "
                f"checkpoint (step {step:,})")
    run_path.unlink()
    drop_good(run_path)
    return f"{run_path.name} is damaged ({problem}); realization simulated again from the start"
