"""The progress bars of forcetopo, on stderr (no dependencies).

- :class:`ProgressBar` — a run of steps (fraction, named fields, steps/s, ETA). It draws only
  when enabled: by default when the stream is a terminal, so redirected output and
  ``--quiet`` stay clean; tests pass ``enabled=True`` and a ``io.StringIO`` stream.
- :class:`ItemProgress` — a list of items (files): ``NAME [###---] k/n ITEM``, redrawn in place
  on a terminal and one line per item otherwise, with messages (warnings, errors) printed on
  their own lines.
- :class:`Counter` — open-ended work (frames read from a file of unknown length): ``NAME: k UNIT
  (rate UNIT/s)``, drawn like :class:`ProgressBar`.

A line drawn in place is open until its bar is closed. :func:`end_open_lines` ends every open
line with a newline: the command line calls it before its last line (``Error: ...``,
``Interrupted by ...``), so that a failing command's stderr ends with that line alone, never
glued to the tail of a progress line.
"""

from __future__ import annotations

import sys
import time
from typing import Any, Callable, TextIO

__all__ = ["Counter", "ItemProgress", "ProgressBar", "end_open_lines", "format_duration"]

#: Bars whose line is drawn and not yet ended (insertion-ordered; a bar leaves when closed).
_open_lines: dict[int, "_InPlaceLine"] = {}


def end_open_lines() -> None:
    """End the line of every bar still open (drawn in place, no newline yet) with a newline,
    and flush its stream; the bars stay usable (a later draw starts a new line)."""
    for bar in list(_open_lines.values()):
        try:
            bar.close()
        except (OSError, ValueError):  # a closed or broken stream: nothing more to end
            _open_lines.pop(id(bar), None)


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


def _bar(frac: float, width: int, empty: str) -> str:
    """``width`` characters, the first ``frac`` of them ``#``, the rest ``empty``."""
    filled = int(round(frac * width))
    return "#" * filled + empty * (width - filled)


class _InPlaceLine:
    """What the bars share: a line drawn in place on ``self.stream``, open (no newline yet)
    from :meth:`_opened` until :meth:`close`."""

    _open = False

    def _opened(self) -> None:
        self._open = True
        _open_lines[id(self)] = self

    def close(self) -> None:
        """End the bar's line (if one is open)."""
        _open_lines.pop(id(self), None)
        if self._open:
            self._open = False
            self.stream.write("\n")
            self.stream.flush()


class ProgressBar(_InPlaceLine):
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
        parts = [f"[{_bar(frac, self.width, '.')}] {100 * frac:5.1f}%"]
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
        self._opened()


class ItemProgress(_InPlaceLine):
    """Progress over ``total`` items (e.g. the files of ``forcetopo analyze``).

    Parameters
    ----------
    total : int
        Number of items.
    name : str
        Shown first on the line (the command).
    stream : text stream
        Where to draw (default ``sys.stderr``). On a terminal the line is redrawn in place,
        otherwise each item gets its own line.
    width : int
        Characters of the bar itself.
    """

    def __init__(self, total: int, name: str = "", *, stream: TextIO | None = None,
                 width: int = 24) -> None:
        self.total = max(int(total), 1)
        self.name = name
        self.stream = stream if stream is not None else sys.stderr
        isatty = getattr(self.stream, "isatty", None)
        self.tty = bool(isatty and isatty())
        self.width = width
        self.done = 0

    def step(self, item: str) -> None:
        """One more item done; ``item`` is shown after the count."""
        self.done += 1
        bar = _bar(self.done / self.total, self.width, "-")
        text = f"{self.name} [{bar}] {self.done}/{self.total} {item}".lstrip()
        if self.tty:
            self.stream.write("\r\x1b[K" + text)
            self._opened()
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def message(self, text: str) -> None:
        """Print ``text`` on a line of its own (ending the bar's line first)."""
        self.close()
        self.stream.write(text + "\n")
        self.stream.flush()

class Counter(ProgressBar):
    """Progress of work whose total is not known: a count, its unit and its rate.

    Parameters
    ----------
    name : str
        Shown first on the line (the command).
    unit : str
        What is counted (plural), e.g. ``"frames"``.
    enabled, stream, interval, clock
        As for :class:`ProgressBar`: by default it draws only on a terminal.

    Calling it, ``counter(k)``, is :meth:`update` (a ``progress(count)`` callback).
    """

    def __init__(self, name: str = "", unit: str = "steps", *, enabled: bool | None = None,
                 stream: TextIO | None = None, interval: float = 0.5,
                 clock: Callable[[], float] = time.monotonic) -> None:
        super().__init__(1, enabled=enabled, stream=stream, interval=interval, clock=clock)
        self.name = name
        self.unit = unit

    def line(self, step: int, fields: dict[str, Any] | None = None) -> str:
        """The text at count ``step`` (without carriage return): ``NAME: k UNIT (r UNIT/s)``
        and any fields."""
        rate = self.rate(step)
        parts = [f"{self.name}:"] if self.name else []
        parts.append(f"{step:,} {self.unit}")
        for name, value in (fields or {}).items():
            parts.append(f"{name}={value:.4g}" if isinstance(value, float) else f"{name}={value}")
        parts.append(f"({rate:,.0f} {self.unit}/s)" if rate == rate else f"(- {self.unit}/s)")
        return " ".join(parts)

    def __call__(self, count: int) -> None:
        self.update(count)
