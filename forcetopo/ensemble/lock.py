"""One coordinator per ensemble directory: the lock file ``DIR/.lock``.

``forcetopo ensemble``, ``forcetopo reproduce`` and :func:`~forcetopo.ensemble.run_ensembles`
hold the lock of the directory they write for as long as they run. The lock is a small JSON file
naming its holder (pid, host, start time, command), created with ``O_CREAT | O_EXCL`` so that of
two processes only one can create it, and refreshed (its modification time) every
:data:`REFRESH_SECONDS` while held. A second command on the same directory is refused at once
with :class:`DirectoryLocked` (an :class:`~forcetopo.errors.InputError`: exit status 2) naming
the holder.

A lock whose holder is gone is taken over with a one-line message on stderr:

* same host: the holder's pid no longer runs (or runs a different process: its start time,
  read from ``/proc`` where there is one, does not match);
* another host (a coordinator on another node of a cluster): the lock has not been refreshed
  for :data:`STALE_SECONDS` (its holder would refresh it every :data:`REFRESH_SECONDS`).

What this guarantees depends on the filesystem (``docs/ensemble.md``, "One coordinator per
directory"): exclusive creation is atomic on local filesystems and on NFS v3 and later, Lustre,
GPFS and CephFS; the staleness rule for another host relies on the clocks of the hosts and the
file server agreeing to well within :data:`STALE_SECONDS`.
"""

from __future__ import annotations

import errno
import json
import os
import socket
import sys
import threading
import time
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from ..errors import InputError

__all__ = ["LOCK_NAME", "REFRESH_SECONDS", "STALE_SECONDS", "DirectoryLocked", "LockHolder",
           "DirectoryLock", "read_holder"]

#: Name of the lock file inside the directory (hidden: not part of the ensemble's content).
LOCK_NAME = ".lock"

#: Seconds between refreshes of a held lock's modification time.
REFRESH_SECONDS = 30.0

#: A lock held from another host and not refreshed for this long is taken over [s].
STALE_SECONDS = 600.0


class DirectoryLocked(InputError):
    """The directory is in use by another forcetopo command (it holds the lock)."""


@dataclass(frozen=True)
class LockHolder:
    """Who holds a lock, as written in the lock file."""

    pid: int
    host: str
    started: float          # Unix time the lock was taken [s]
    command: str
    token: str
    proc_start: str = ""    # the pid's start time in /proc (guards against a reused pid)

    def describe(self) -> str:
        when = time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime(self.started))
        return f"pid {self.pid} on host {self.host}, since {when}: {self.command}"


def _proc_start(pid: int) -> str:
    """Start time of process ``pid`` (clock ticks since boot) from /proc; "" where unknown."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return ""
    # the command name (field 2) is in parentheses and may hold spaces
    return stat.rsplit(")", 1)[-1].split()[19]


def pid_runs(pid: int) -> bool:
    """Whether a process ``pid`` runs on this host."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def read_holder(path: str | Path) -> LockHolder | None:
    """The holder named in lock file ``path`` (None: no such file, or not a lock file)."""
    try:
        data = json.loads(Path(path).read_text())
        return LockHolder(pid=int(data["pid"]), host=str(data["host"]),
                          started=float(data["started"]), command=str(data.get("command", "")),
                          token=str(data["token"]), proc_start=str(data.get("proc_start", "")))
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _command_line() -> str:
    argv = list(sys.argv)
    if argv and argv[0].endswith(("__main__.py", "forcetopo")):
        argv[0] = "forcetopo"
    return " ".join(argv)[:300]


#: Locks this process holds: resolved path -> [lock, depth] (re-entrant within a process).
_HELD: dict[str, list] = {}
_HELD_GUARD = threading.Lock()


class DirectoryLock:
    """The lock of one directory, as a context manager (re-entrant within a process).

    Parameters
    ----------
    root : str or Path
        The directory (created if missing).
    what : str
        What the directory is, for messages ("ensemble directory", "reproduction directory").
    say : callable
        Receives the one-line message when a stale lock is taken over (default: stderr).
    stale_seconds : float
        Age without refresh after which a lock held from another host is taken over [s].
    name : str
        The lock file's name in ``root`` (default :data:`LOCK_NAME`; a command writing one
        file ``F`` locks ``.F.lock`` in its directory).
    label : str, optional
        What is locked, as the refusal names it (default: ``the WHAT 'ROOT'``).
    """

    def __init__(self, root: str | Path, *, what: str = "ensemble directory",
                 say: Callable[[str], None] | None = None,
                 stale_seconds: float = STALE_SECONDS, name: str = LOCK_NAME,
                 label: str | None = None) -> None:
        self.root = Path(root)
        self.path = self.root / name
        self.what = what
        self.label = label or f"the {what} {str(self.root)!r}"
        self.say = say or (lambda line: print(line, file=sys.stderr, flush=True))
        self.stale_seconds = float(stale_seconds)
        self.holder: LockHolder | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # -- acquiring

    def __enter__(self) -> "DirectoryLock":
        self.acquire()
        return self

    def __exit__(self, *exc: Any) -> None:
        self.release()

    def _key(self) -> str:
        return str(self.root.resolve() / self.path.name)

    def acquire(self) -> None:
        """Take the lock, or take over a stale one, or raise :class:`DirectoryLocked`.

        If the directory cannot be created or written, nothing is locked and nothing is
        raised here: the command's own checks of the directory report that in their words.
        """
        try:
            self.root.mkdir(parents=True, exist_ok=True)
        except OSError:
            return
        with _HELD_GUARD:
            held = _HELD.get(self._key())
            if held is not None:
                held[1] += 1
                self.holder = held[0].holder
                return
        me = LockHolder(pid=os.getpid(), host=socket.gethostname(), started=time.time(),
                        command=_command_line(), token=uuid.uuid4().hex,
                        proc_start=_proc_start(os.getpid()))
        for _ in range(5):
            if self._create(me):
                break
            other = read_holder(self.path)
            if other is None:  # being written, or removed just now: look again
                if not self._remove_unreadable():
                    time.sleep(0.05)
                continue
            reason = self._gone(other)
            if reason is None:
                raise DirectoryLocked(
                    f"{self.label} is in use by another forcetopo command "
                    f"({other.describe()}); wait for it to finish or stop it, or choose another "
                    "--out"
                )
            if self._take_over(other):
                self.say(f"Warning: {str(self.root)!r} was locked by {other.describe()}, which is "
                         f"gone ({reason}); taking over its lock")
        else:
            holder = read_holder(self.path)
            raise DirectoryLocked(
                f"{self.label} is in use by another forcetopo command"
                + (f" ({holder.describe()})" if holder else "")
                + "; wait for it to finish or stop it, or choose another --out"
            )
        if self.holder is None:
            return
        with _HELD_GUARD:
            _HELD[self._key()] = [self, 1]
        self._thread = threading.Thread(target=self._refresh, name="forcetopo-lock-refresh",
                                        daemon=True)
        self._thread.start()

    def _create(self, me: LockHolder) -> bool:
        text = json.dumps({"pid": me.pid, "host": me.host, "started": me.started,
                           "command": me.command, "token": me.token,
                           "proc_start": me.proc_start}) + "\n"
        try:
            fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            return False
        except OSError:  # unwritable: left to the directory checks (see acquire)
            self.holder = None
            return True
        data = text.encode()
        try:  # not fsynced: after a crash no lock is as good
            if os.write(fd, data) != len(data):  # a file-size limit cuts the write short
                raise OSError(errno.EFBIG, os.strerror(errno.EFBIG), str(self.path))
        except OSError:  # a full disk: no lock; the command's own writes report it
            os.close(fd)
            self.path.unlink(missing_ok=True)
            self.holder = None
            return True
        os.close(fd)
        self.holder = me
        return True

    def _gone(self, other: LockHolder) -> str | None:
        """Why ``other`` no longer holds its lock, or None if it may still."""
        if other.host == socket.gethostname():
            if not pid_runs(other.pid):
                return "its process no longer runs"
            if other.proc_start and _proc_start(other.pid) not in ("", other.proc_start):
                return "its pid now belongs to another process"
            return None
        try:
            age = time.time() - self.path.stat().st_mtime
        except OSError:
            return None
        if age > self.stale_seconds:
            return (f"another host, and the lock was not refreshed for {age / 60:.0f} min "
                    f"(limit {self.stale_seconds / 60:.0f} min)")
        return None

    def _take_over(self, other: LockHolder) -> bool:
        """Move the stale lock aside (atomically: of several processes one succeeds)."""
        aside = self.root / f"{self.path.name}.stale-{uuid.uuid4().hex[:12]}"
        try:
            os.rename(self.path, aside)
        except OSError:
            return False  # someone else moved it first
        moved = read_holder(aside)
        if moved is not None and moved.token != other.token:
            # a fresh lock was taken between our look and our move: put it back
            try:
                os.link(aside, self.path)
            except OSError:
                pass
            aside.unlink(missing_ok=True)
            return False
        aside.unlink(missing_ok=True)
        return True

    def _remove_unreadable(self) -> bool:
        """Remove a lock file that stays unreadable (an editor's leftover, a crash while the
        few bytes were written); True if removed."""
        try:
            age = time.time() - self.path.stat().st_mtime
        except OSError:
            return False
        if age < 5.0:
            return False
        try:
            self.path.unlink()
        except OSError:
            return False
        return True

    # -- holding

    def _refresh(self) -> None:
        while not self._stop.wait(REFRESH_SECONDS):
            try:
                os.utime(self.path)
            except OSError:
                pass

    def release(self) -> None:
        """Give the lock up (the outermost holder in this process removes the file)."""
        key = self._key()
        with _HELD_GUARD:
            held = _HELD.get(key)
            if held is not None and held[0] is not self:
                held[1] -= 1
                return
            if held is not None:
                del _HELD[key]
        if self.holder is None or held is None:
            return
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        current = read_holder(self.path)
        if current is not None and current.token == self.holder.token:
            try:
                self.path.unlink()
            except OSError:
                pass
        self.holder = None


def holding_lock(parameter: str, *, what: str = "ensemble directory") -> Callable:
    """Decorator: the function runs holding the :class:`DirectoryLock` of the directory
    passed as its argument ``parameter``."""
    import functools
    import inspect

    def decorate(function: Callable) -> Callable:
        signature = inspect.signature(function)

        @functools.wraps(function)
        def locked(*args: Any, **kwargs: Any) -> Any:
            root = signature.bind(*args, **kwargs).arguments[parameter]
            with DirectoryLock(root, what=what):
                return function(*args, **kwargs)

        return locked

    return decorate
