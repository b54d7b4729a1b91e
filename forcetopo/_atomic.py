"""Atomic text files: written under a temporary name, fsynced, then renamed over the target, so
a reader (or a crash) sees the old file or the new one, never a part."""

from __future__ import annotations

import os
from pathlib import Path


def write_text_atomically(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8, newlines as given) to ``path`` atomically and return the path.

    The temporary file ``.NAME.tmp-PID`` next to ``path`` is removed if anything fails.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:  # e.g. a read-only directory: the original error is the one to see
            pass
        raise
    return path
