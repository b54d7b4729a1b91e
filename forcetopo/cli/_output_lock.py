"""One writer per output: the lock a command holds on what it writes (``forcetopo.cli.main``).

Commands that write a directory (``--out DIR``) hold that directory's lock
(:class:`forcetopo.ensemble.lock.DirectoryLock`, the lock ``ensemble`` and ``reproduce`` hold):
a second command on the same directory is refused at once with one ``Error:`` line naming the
holder, exit code 2, and writes nothing. Commands that write one file ``F`` (``import --out F``,
``simulate --out F`` and ``simulate --resume F``) lock ``.F.lock`` beside it: a second one on
the same file is refused in the same way, the line naming the file, its lock and the holder.
``reproduce --from-data`` locks its ``--figures-out``.
A directory the lock had to create and that stays empty (the command refused its input, or
could not write) is removed again.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import Any, Iterator

__all__ = ["DIRECTORY_COMMANDS", "FILE_COMMANDS", "output_lock", "output_of"]

#: Commands whose ``--out`` is a directory they write.
DIRECTORY_COMMANDS = frozenset({"analyze", "render", "solve", "detect", "compare", "figures"})
#: Commands whose ``--out`` (``simulate``: or ``--resume``) is one file they write.
FILE_COMMANDS = frozenset({"import", "simulate"})


def output_of(args: Any) -> str | None:
    """What the command ``args.command`` writes and locks: ``--out`` (``simulate --resume F``:
    ``F``); None for commands that lock nothing here."""
    command = getattr(args, "command", None)
    if command == "reproduce" and getattr(args, "from_data", None) is not None:
        # redrawing writes only --figures-out (a run takes its own lock on --out)
        figures = getattr(args, "figures_out", None)
        return None if getattr(args, "no_figures", False) or not figures else os.fspath(figures)
    if command not in DIRECTORY_COMMANDS | FILE_COMMANDS:
        return None
    out = getattr(args, "out", None)
    if not out and command == "simulate":
        out = getattr(args, "resume", None)
    return os.fspath(out) if out else None


@contextlib.contextmanager
def output_lock(args: Any) -> Iterator[None]:
    """Hold the lock of what the command ``args.command`` writes (nothing for others)."""
    out = output_of(args)
    if out is None:
        yield
        return
    from ..ensemble.lock import DirectoryLock

    out = Path(out)
    if args.command == "simulate" and not out.parent.is_dir():
        yield  # simulate refuses a missing directory itself: it is not created for the lock
        return
    if args.command in FILE_COMMANDS:
        lock = DirectoryLock(out.parent, name=f".{out.name}.lock",
                             label=f"the output file {str(out)!r} (its lock "
                                   f"{str(out.parent / f'.{out.name}.lock')!r})")
    else:
        lock = DirectoryLock(out, what="output directory")
    root = lock.root
    created = not root.exists()
    try:
        lock.acquire()
        try:
            yield
        finally:
            lock.release()
    finally:
        if created and root != Path("."):
            try:
                os.rmdir(root)  # only if empty: the command wrote nothing
            except OSError:
                pass
