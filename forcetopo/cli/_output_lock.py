"""One writer per output: the lock a command holds on what it writes (``forcetopo.cli.main``).

Commands that write a directory (``--out DIR``) hold that directory's lock
(:class:`forcetopo.ensemble.lock.DirectoryLock`, the lock ``ensemble`` and ``reproduce`` hold):
a second command on the same directory is refused at once with one ``Error:`` line naming the
holder, exit code 2, and writes nothing. ``import`` writes one file ``--out F`` and locks
``.F.lock`` beside it. A directory the lock had to create and that stays empty (the command
refused its input) is removed again.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import Any, Iterator

__all__ = ["DIRECTORY_COMMANDS", "FILE_COMMANDS", "output_lock"]

#: Commands whose ``--out`` is a directory they write.
DIRECTORY_COMMANDS = frozenset({"analyze", "render", "solve", "detect", "compare", "figures"})
#: Commands whose ``--out`` is one file they write.
FILE_COMMANDS = frozenset({"import"})


@contextlib.contextmanager
def output_lock(args: Any) -> Iterator[None]:
    """Hold the lock of ``args.out`` for the command ``args.command`` (nothing for others)."""
    command = getattr(args, "command", None)
    out = getattr(args, "out", None)
    if command not in DIRECTORY_COMMANDS | FILE_COMMANDS or not out:
        yield
        return
    from ..ensemble.lock import DirectoryLock

    out = Path(out)
    if command in FILE_COMMANDS:
        root, name, what = out.parent, f".{out.name}.lock", "output file's directory"
    else:
        root, name, what = out, None, "output directory"
    created = not root.exists()
    lock = DirectoryLock(root, what=what, **({"name": name} if name else {}))
    lock.acquire()
    try:
        yield
    finally:
        lock.release()
        if created and root != Path("."):
            try:
                os.rmdir(root)  # only if empty: the command wrote nothing
            except OSError:
                pass
