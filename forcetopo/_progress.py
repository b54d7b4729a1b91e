"""A small one-line progress bar on stderr (no dependencies).

It draws only when enabled: by default when the stream is a terminal, so redirected output and
``--quiet`` stay clean; tests pass ``enabled=True`` and a ``io.StringIO`` stream.
"""

from __future__ import annotations

import sys
import time
from typing import Any, Callable, TextIO

__all__ = ["ProgressBar", "format_duration"]


def format_duration(seconds: float) -> str:
    """``75 -> '1m15s'``, ``3725 -> '1h02m'``; ``'?'`` for unknown (inf/NaN/negative)."""
    if not seconds == seconds or seconds < 0 or seconds == float("inf"):
        return "?"
    seconds = int(round(seconds))
    if seconds < 60:
        return f"{seconds}s"
    if seconds < 3600:
        return f"{seconds // 60}m{seconds % 60:02d}s"
    return f"{seconds // 3600}h{(seconds % 3600) // 60:02d}m"


class ProgressBar:
    """Progress of a run of ``total`` steps: fraction done, named fields, steps/s and ETA.

    Parameters
    ----------
    total : int
        Step at which the run ends.
    start : int
        Step at which this session starts (resumed runs start later); the rate counts from here.
    enabled : bool or None
        Draw at all; None means "if ``stream`` is a terminal".
    stream : text stream
        Where to draw (default ``sys.stderr``).
    interval : float
        Least time between redraws [s].
    width : int
        Characters of the bar itself.
    clock : callable
        Time source (seconds), replaceable in tests.
    """

    def __init__(
        self,
        total: int,
        *,
        start: int = 0,
        enabled: bool | None = None,
        stream: TextIO | None = None,
        interval: float = 0.5,
        width: int = 24,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.stream = stream if stream is not None else sys.stderr
        if enabled is None:
            isatty = getattr(self.stream, "isatty", None)
            enabled = bool(isatty and isatty())
        self.enabled = enabled
        self.total = max(int(total), 1)
        self.start = int(start)
        self.interval = interval
        self.width = width
        self._clock = clock
        self._t0 = clock()
        self._last_draw = -float("inf")
        self._drawn = False

    def due(self) -> bool:
        """Whether :meth:`update` would redraw now (lets callers skip computing fields)."""
        return self.enabled and self._clock() - self._last_draw >= self.interval

    def rate(self, step: int) -> float:
        """Steps per second in this session so far (NaN before any time has passed)."""
        elapsed = self._clock() - self._t0
        return (step - self.start) / elapsed if elapsed > 0 else float("nan")

    def line(self, step: int, fields: dict[str, Any] | None = None) -> str:
        """The text of the bar at ``step`` (without carriage return)."""
        frac = min(max(step / self.total, 0.0), 1.0)
        filled = int(round(frac * self.width))
        bar = "#" * filled + "." * (self.width - filled)
        parts = [f"[{bar}] {100 * frac:5.1f}%"]
        for name, value in (fields or {}).items():
            parts.append(f"{name}={value:.4g}" if isinstance(value, float) else f"{name}={value}")
        rate = self.rate(step)
        eta = (self.total - step) / rate if rate and rate > 0 else float("nan")
        parts.append(f"{rate:,.0f} steps/s" if rate == rate else "- steps/s")
        parts.append(f"ETA {format_duration(eta)}")
        return " ".join(parts)

    def update(self, step: int, force: bool = False, **fields: Any) -> None:
        """Redraw if due (or ``force``) with the given fields (e.g. ``rho=0.71, Z=3.1``)."""
        if not self.enabled or not (force or self.due()):
            return
        self._last_draw = self._clock()
        self.stream.write("\r" + self.line(step, fields) + "\x1b[K")
        self.stream.flush()
        self._drawn = True

    def close(self) -> None:
        """End the bar's line (if anything was drawn)."""
        if self._drawn:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False
