"""Heartbeats: how the coordinator tells a realization that makes progress from one that hangs.

The worker side (:class:`Beating`, used by :func:`~forcetopo.ensemble.task.run_realization`):
the hidden file ``DIR/.rNNNN.worker`` reads ``HOST PID TOKEN COUNT``; ``TOKEN`` names this
attempt, ``COUNT`` goes up with each beat. A beat is given only when the work advances: the
simulation polls its stop flag after every chunk of steps (:func:`forcetopo._signals.watching`)
and the measures are taken snapshot by snapshot; beats are written at most every
``RealizationTask.heartbeat_seconds``. A process that is stopped (SIGSTOP, a suspended VM),
stuck in a loop, or waiting forever on a dead filesystem gives none.

The same beat reads ``DIR/.rNNNN.stop``, written by a coordinator about one attempt (its
token): ``stop`` asks it to checkpoint and return (how a Dask task, which Dask cannot stop, is
stopped on Ctrl-C); ``end`` says it was declared hung and replaced: it stops without writing
anything (a process that wakes up after being replaced must not touch the files).

The coordinator side (:class:`HeartbeatWatch`): a realization whose note has not changed for
its timeout (:func:`hang_timeout`, from the realization's expected cost) is hung; the backend
ends its worker and the realization resumes from its checkpoint, charged an attempt.
Changes are timed with the coordinator's own clock, so the hosts' clocks need not agree.
"""

from __future__ import annotations

import os
import socket
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

__all__ = ["HANG_FLOOR", "expected_seconds", "hang_timeout", "beat_interval", "Beating",
           "Superseded", "HeartbeatWatch", "read_note", "request_stop", "stop_order", "clear_stop"]

#: Least hang timeout [s]: covers a cold start (imports, Numba's cache, reading a large run
#: file) before the first chunk of steps.
HANG_FLOOR = 300.0

#: Fraction of a realization's expected wall time without a beat after which it is hung.
HANG_FRACTION = 0.25

#: Least time allowed between an attempt's start and its first sign of progress [s]: the
#: imports, Numba's cache and reading the run file come first, and on a loaded machine take
#: tens of seconds.
STARTUP_SECONDS = 120.0

#: Most time between two looks of a running attempt for a coordinator's order [s].
ORDER_EVERY = 0.25

#: Most time between two beats of a realization that makes progress [s].
BEAT_EVERY = 5.0

#: Cost model of one realization [CPU s on an otherwise idle core], simulation plus measures,
#: calibrated on one realization of each of the four systems run end to end
#: (``benchmarks/cost_model.py``; ``docs/benchmarks.md``, "The ensembles' cost model"):
#: 253-290 s at the paper's N = 2000, vc = 2.5e-5 (simulation about 260 s, measures about
#: 10 s) and 28-29 s at N = 1000, vc = 1e-4 (simulation 24-26 s, measures 3-3.6 s), with
#: either friction law. Simulation: ``COST_N1000 * (n / 1000) ** 1.5 * (1e-4 / vc)`` times
#: ``(n / 2000) ** STEP_COST_EXPONENT`` above N = 2000, fitted at the paper's point (it is
#: 9 % below the N = 1000 runs, whose fixed start-up of a few seconds weighs more). On a
#: shared machine a realization takes longer in wall time (the committed paper-point run:
#: about 3x), not in CPU time.
COST_N1000 = 23.0

#: Growth of the cost of a particle-step above N = 2000: a full compression at N = 40,000
#: costs 120.8x one at N = 2000 in the same run (``benchmarks/paper_size.py``), 1.35x the
#: 89.4x of N**1.5: ``1.35 = 20 ** 0.10``.
STEP_COST_EXPONENT = 0.10

#: Measures of one compression (57 snapshots, persistence included) at N = 1000 [CPU s],
#: and their growth ``(n / 1000) ** a`` up to N = 2000, ``(n / 2000) ** b`` above: 4 s at
#: N = 1000 (3.0-3.6 s measured, about 10 s at N = 2000, ``benchmarks/cost_model.py``);
#: a = 1.3 (N = 1000 to 4000) and b = 1.8 (one dense snapshot at N = 40,000 costs 223x one
#: at N = 2000, same run).
MEASURES_N1000 = 4.0
MEASURES_EXPONENTS = (1.3, 1.8)


def expected_seconds(config: Mapping) -> float:
    """Rough CPU time of one realization of ``config`` (a ``SimulationConfig.to_dict()``)
    on an otherwise idle core [s]: the simulation (proportional to 1/vc) plus the measures."""
    n, vc = float(config["n"]), float(config["vc"])
    simulation = (COST_N1000 * (n / 1000.0) ** 1.5 * (1e-4 / vc)
                  * max(1.0, n / 2000.0) ** STEP_COST_EXPONENT)
    small, large = MEASURES_EXPONENTS
    measures = (MEASURES_N1000 * (min(n, 2000.0) / 1000.0) ** small
                * max(1.0, n / 2000.0) ** large)
    return simulation + measures


def hang_timeout(config: Mapping) -> float:
    """Default time without progress after which a realization is declared hung [s]:
    ``max(HANG_FLOOR, HANG_FRACTION * expected_seconds(config))`` — five minutes for the
    paper's N = 2000 systems, more for large or slow ones. Progress is reported every few
    thousand steps, so this is many times the longest gap of a healthy run."""
    return max(HANG_FLOOR, HANG_FRACTION * expected_seconds(config))


def beat_interval(timeout: float) -> float:
    """Time between beats for a hang ``timeout``: five per timeout, at most :data:`BEAT_EVERY`."""
    return min(BEAT_EVERY, timeout / 5.0)


class Superseded(Exception):
    """This attempt was declared hung and replaced: stop without writing anything."""


def stop_path(note: str | Path) -> Path:
    """``.rNNNN.stop`` next to the note ``.rNNNN.worker``."""
    note = Path(note)
    return note.with_name(note.name[: -len(".worker")] + ".stop")


def read_note(path: str | Path) -> tuple[str, int, str, str] | None:
    """``(host, pid, token, text)`` of a worker note; None if missing or unreadable."""
    try:
        text = Path(path).read_text()
        host, pid, token, *_ = text.split()
        return host, int(pid), token, text
    except (OSError, ValueError):
        return None


def request_stop(note: str | Path, token: str, what: str) -> None:
    """Ask attempt ``token`` to ``stop`` (checkpoint and return) or ``end`` (stop, write
    nothing); best effort."""
    from .._atomic import write_text_atomically

    try:
        write_text_atomically(stop_path(note), f"{token} {what}\n")
    except OSError:
        pass


def stop_order(note: str | Path, token: str) -> str:
    """The order (``"stop"``, ``"end"``) a coordinator left for attempt ``token``, or ""."""
    if not token:
        return ""
    try:
        found, what = stop_path(note).read_text().split()[:2]
    except (OSError, ValueError):
        return ""
    return what if found == token else ""


def clear_stop(note: str | Path) -> None:
    try:
        stop_path(note).unlink()
    except OSError:
        pass


class Beating:
    """The worker's heartbeat for one attempt (see the module docstring).

    Parameters
    ----------
    note : path
        The realization's worker note.
    token : str
        This attempt's name (empty: no heartbeat, e.g. a task run by hand).
    every : float
        Least time between beats [s].
    """

    def __init__(self, note: str | Path, token: str, every: float) -> None:
        self.note, self.token, self.every = Path(note), token, float(every)
        self.count = 0
        self.last = self.looked = -float("inf")
        self.stop = stop_path(self.note)

    def start(self) -> None:
        self.last = -float("inf")
        self.beat()

    def beat(self) -> str:
        """Give a beat if one is due. Returns ``"SIGTERM"`` if asked to stop (the caller
        checkpoints and returns), "" otherwise; raises :class:`Superseded` if replaced."""
        now = time.monotonic()
        if now - self.last < self.every:
            if now - self.looked < ORDER_EVERY:
                return ""
            self.looked = now  # between beats, look for an order more often (a stat)
            order = self._order()
            if order == "end":
                raise Superseded(f"attempt {self.token} was replaced")
            return "SIGTERM" if order == "stop" else ""
        self.last = self.looked = now
        order = self._order()
        if order == "end":
            raise Superseded(f"attempt {self.token} was replaced")
        self.count += 1
        text = f"{socket.gethostname()} {os.getpid()} {self.token or '-'} {self.count}\n"
        try:
            from .._atomic import write_text_atomically

            write_text_atomically(self.note, text)
        except OSError:
            pass  # a full disk shows where it matters: in the run file
        return "SIGTERM" if order == "stop" else ""

    def _order(self) -> str:
        return stop_order(self.note, self.token)

    def poll(self) -> str:
        """For :func:`forcetopo._signals.watching`: a beat per chunk of work."""
        return self.beat()


@dataclass
class _Seen:
    text: str
    at: float


class HeartbeatWatch:
    """The coordinator's view of the running attempts' notes (its own monotonic clock)."""

    def __init__(self, clock=time.monotonic) -> None:
        self._seen: dict[str, _Seen] = {}
        self._clock = clock

    def silent_for(self, note: str | Path, token: str) -> tuple[float, bool]:
        """Seconds since attempt ``token``'s note last changed (0 until it has first
        appeared: a task waiting for a worker is not hung), and whether it has shown progress
        yet (more than the first beat, which only says it started)."""
        now = self._clock()
        found = read_note(note)
        if found is None or found[2] != token:
            return 0.0, False
        fields = found[3].split()
        progressed = len(fields) > 3 and fields[3] != "1"
        seen = self._seen.get(token)
        if seen is None or seen.text != found[3]:
            self._seen[token] = _Seen(found[3], now)
            return 0.0, progressed
        return now - seen.at, progressed

    def hung(self, note: str | Path, token: str, timeout: float) -> float:
        """Seconds of silence of attempt ``token`` if it counts as hung, else 0: silent for
        ``timeout``, or for :data:`STARTUP_SECONDS` if longer while it has not yet shown
        progress."""
        silent, progressed = self.silent_for(note, token)
        limit = timeout if progressed else max(timeout, STARTUP_SECONDS)
        return silent if silent > limit else 0.0

    def forget(self, token: str) -> None:
        self._seen.pop(token, None)
