"""Damaged files of a realization: found before they are used, and redone.

Every file is written under a temporary name and renamed, so a kill never leaves half a file;
what remains is damage from outside: a disk or network filesystem that lost data, a copy cut
short, an edit. Before a run file is resumed it is read back (its attributes, its checkpoint
and its snapshots' table); if that fails, the realization resumes from the *previous good
checkpoint*, a hard link ``.rNNNN.good.h5`` to the version of the run file that the last
attempt started from or ended with (a hard link costs no space until the run file is replaced;
it is removed once the realization is measured), or, without one, starts afresh. Either way
the result is bit for bit that of an undisturbed run (runs are deterministic), and one line
says what happened.

A measures file that does not read back is measured again from the run file
(:func:`measures_problem`).
"""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import FormatError

__all__ = ["run_file_problem", "measures_problem", "good_path", "keep_good", "drop_good",
           "repair_run_file"]

_DAMAGE = (FormatError, OSError, KeyError, ValueError, TypeError, IndexError)


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return (text[:200] + "...") if len(text) > 200 else text or type(exc).__name__


def _newer_format(path: Path) -> bool:
    """A forcetopo run file of a newer major format version: not damage (upgrade instead)."""
    import h5py

    from ..io.hdf5 import FORMAT_NAME, FORMAT_VERSION

    try:
        with h5py.File(path, "r") as f:
            name, version = f.attrs.get("format"), f.attrs.get("format_version")
    except OSError:
        return False
    name = name.decode() if isinstance(name, bytes) else name
    version = version.decode() if isinstance(version, bytes) else str(version)
    try:
        return name == FORMAT_NAME and int(version.split(".")[0]) > FORMAT_VERSION[0]
    except ValueError:
        return False


def run_file_problem(path: str | Path) -> str:
    """"" if the run file reads back, else one line saying why not."""
    from ..io.hdf5 import read_checkpoint, read_run_attrs, snapshot_table

    path = Path(path)
    try:
        read_run_attrs(path)
        read_checkpoint(path)
        snapshot_table(path)
    except _DAMAGE as exc:
        if _newer_format(path):
            raise
        return _one_line(exc)
    return ""


def measures_problem(path: str | Path, read) -> str:
    """"" if the measures file at ``path`` reads back with ``read``, else why not."""
    try:
        read(path)
    except _DAMAGE as exc:
        return _one_line(exc)
    return ""


def good_path(run_path: str | Path) -> Path:
    """``.rNNNN.good.h5`` next to ``rNNNN.h5``."""
    run_path = Path(run_path)
    return run_path.with_name(f".{run_path.stem}.good{run_path.suffix}")


def keep_good(run_path: str | Path) -> None:
    """Remember the run file as it is now as the previous good one (a hard link; best
    effort: without hard links there is no fallback but a fresh start)."""
    from .._atomic import atomic_path

    run_path = Path(run_path)
    try:
        with atomic_path(good_path(run_path)) as tmp:
            tmp.unlink(missing_ok=True)
            os.link(run_path, tmp)
    except OSError:
        pass


def drop_good(run_path: str | Path) -> None:
    try:
        good_path(run_path).unlink()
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
