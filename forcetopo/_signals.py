"""SIGINT/SIGTERM as a flag that long loops check between chunks of work (no dependencies).

Used by the simulation driver and the ensemble coordinator: the first signal sets the flag so
the loop can checkpoint and return; a second one raises :class:`KeyboardInterrupt` at once.
"""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager
from typing import Iterator

__all__ = ["StopFlag", "catch_signals"]


class StopFlag:
    """Set by :func:`catch_signals`: ``signal`` is the name of the first signal caught
    (``"SIGINT"``, ``"SIGTERM"``), ``""`` while none has arrived."""

    def __init__(self) -> None:
        self.signal = ""


@contextmanager
def catch_signals() -> Iterator[StopFlag]:
    """Turn SIGINT/SIGTERM into a :class:`StopFlag` for the duration of the block (a second
    signal raises ``KeyboardInterrupt``); the previous handlers are restored afterwards.
    Outside the main thread signals cannot be caught and the flag simply stays unset."""
    flag = StopFlag()
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return

    def handler(signum, frame):
        if flag.signal:
            raise KeyboardInterrupt
        flag.signal = signal.Signals(signum).name

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield flag
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
