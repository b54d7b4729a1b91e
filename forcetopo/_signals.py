"""SIGINT/SIGTERM handling (no dependencies): a flag for long loops, and the command line's
handlers.

Four pieces:

* :func:`catch_signals` — used by the simulation driver and the ensemble coordinator: the first
  signal sets a :class:`StopFlag` that the loop checks between chunks of work, so it can
  checkpoint and return; a second one raises :class:`Interrupted` at once.
* :func:`command_signals` — installed by ``forcetopo.cli.main`` around every command: outside
  such loops a signal raises :class:`Interrupted` (a ``KeyboardInterrupt`` naming the signal),
  which the CLI turns into one line and exit status 130 (SIGINT) or 143 (SIGTERM). Where Python
  cannot propagate an exception (a weakref callback, a ``__del__``, a thread's last words) it
  would print "Exception ignored in ..." and carry on; instead the signal is sent again, to be
  raised at the next point that can propagate it.
* :func:`watching` — a poll (an ensemble worker's heartbeat) called each time a loop checks
  its flag, which may also stop the loop.
* :func:`defer_signals` — for worker processes: a signal arriving while no loop is watching is
  remembered, and the next :func:`catch_signals` block starts with its flag already set (an idle
  pool process told to stop neither dies with a traceback nor ignores it).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from contextlib import contextmanager
from typing import Callable, Iterator

__all__ = ["StopFlag", "Interrupted", "catch_signals", "command_signals", "defer_signals",
           "exit_status", "watching"]

_CAUGHT = (signal.SIGINT, signal.SIGTERM)

#: Name of a signal received under :func:`defer_signals` and not yet taken by a loop.
_pending = ""


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived: ``signal`` is its name (``"SIGINT"``, ``"SIGTERM"``)."""

    def __init__(self, name: str = "SIGINT") -> None:
        super().__init__(name)
        self.signal = name


def exit_status(name: str) -> int:
    """The conventional exit status of a command stopped by signal ``name``: 128 + its number
    (130 for SIGINT, 143 for SIGTERM)."""
    return 128 + int(getattr(signal, name, signal.SIGINT))


#: Per thread: the poll installed by :func:`watching` (a heartbeat), or None.
_local = threading.local()


class StopFlag:
    """Set by :func:`catch_signals`: ``signal`` is the name of the first signal caught
    (``"SIGINT"``, ``"SIGTERM"``), ``""`` while none has arrived.

    Loops read ``signal`` between chunks of work; each read also calls the poll installed by
    :func:`watching` in this thread, if any (a heartbeat), whose non-empty answer stops the
    loop as that signal would, and which may raise (also after a signal) to abandon the work.
    """

    def __init__(self) -> None:
        self._signal = ""
        self._poll = getattr(_local, "poll", None)

    @property
    def signal(self) -> str:
        if self._poll is not None:
            # polled even once a signal is in: the poll may raise to say that the work is no
            # longer this loop's (a replaced ensemble attempt must not write its checkpoint)
            answer = self._poll() or ""
            self._signal = self._signal or answer
        return self._signal

    @signal.setter
    def signal(self, name: str) -> None:
        self._signal = name


@contextmanager
def watching(poll: Callable[[], str]) -> Iterator[None]:
    """Within the block, every :class:`StopFlag` created in this thread calls ``poll()`` each
    time its ``signal`` is read (between chunks of work: a sign of progress); a non-empty
    answer (a signal name) stops the loop. ``poll`` may raise to abandon the work."""
    previous = getattr(_local, "poll", None)
    _local.poll = poll
    try:
        yield
    finally:
        _local.poll = previous


def _in_main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


@contextmanager
def catch_signals() -> Iterator[StopFlag]:
    """Turn SIGINT/SIGTERM into a :class:`StopFlag` for the duration of the block (a second
    signal raises :class:`Interrupted`); the previous handlers are restored afterwards.
    Outside the main thread signals cannot be caught and the flag simply stays unset."""
    global _pending
    flag = StopFlag()
    if not _in_main_thread():
        yield flag
        return
    flag.signal, _pending = _pending, ""

    def handler(signum, frame):
        name = signal.Signals(signum).name
        if flag._signal:  # not the property: no poll inside a signal handler
            raise Interrupted(name)
        flag.signal = name

    previous = {sig: signal.signal(sig, handler) for sig in _CAUGHT}
    try:
        yield flag
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def _raise_interrupted(signum, frame):
    raise Interrupted(signal.Signals(signum).name)


def _send_later(signum: int) -> None:
    time.sleep(0.05)  # well after the hook has returned
    os.kill(os.getpid(), signum)


def _unraisable_hook(previous):
    def hook(unraisable):
        exc = unraisable.exc_value
        if isinstance(exc, KeyboardInterrupt):
            # swallowed by Python here: deliver it again, from another thread so that the
            # handler runs after this hook has returned, where the exception can propagate
            signum = int(getattr(signal, getattr(exc, "signal", "SIGINT"), signal.SIGINT))
            threading.Thread(target=_send_later, args=(signum,), daemon=True).start()
            return
        previous(unraisable)
    return hook


@contextmanager
def command_signals() -> Iterator[None]:
    """SIGINT and SIGTERM raise :class:`Interrupted` for the duration of the block (see the
    module docstring); previous handlers and ``sys.unraisablehook`` are restored afterwards.
    A no-op outside the main thread."""
    if not _in_main_thread():
        yield
        return
    previous = {sig: signal.signal(sig, _raise_interrupted) for sig in _CAUGHT}
    old_hook = sys.unraisablehook
    sys.unraisablehook = _unraisable_hook(old_hook)
    try:
        yield
    finally:
        sys.unraisablehook = old_hook
        for sig, old in previous.items():
            signal.signal(sig, old)


def _remember(signum, frame):
    global _pending
    _pending = signal.Signals(signum).name


def defer_signals(names: tuple[str, ...] = ("SIGINT", "SIGTERM")) -> None:
    """For a worker process (main thread): from now on the signals ``names`` arriving outside
    a :func:`catch_signals` block are remembered, and the next block starts stopped."""
    for name in names:
        signal.signal(getattr(signal, name), _remember)


def pending_signal() -> str:
    """The signal remembered by :func:`defer_signals` and not yet taken ("" if none)."""
    return _pending
