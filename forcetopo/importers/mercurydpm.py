"""MercuryDPM output: ``NAME.data`` (particles) + ``NAME.fstat`` (contacts).

The layout read is the one MercuryDPM documents (its "Understanding the output files" page):

``.data``, per time step, a header line then one line per particle:

* 2D: ``N time xmin zmin xmax zmax``, then ``x z vx vz rad qz omez xi`` (8 columns; the two
  in-plane axes become forcetopo's x and y);
* 3D layout (accepted when z is flat within the tolerance): ``N time xmin ymin zmin xmax ymax
  zmax``, then ``rx ry rz vx vy vz rad alpha beta gamma omex omey omez info`` (14 columns).

Particle ``i`` is the ``i``-th line of its time step, counted from 0.

``.fstat``, per time step, three lines starting with ``#`` (``# time fstatVersion``, ``# xmin
ymin zmin xmax ymax zmax``, ``#``), then one line per contact: ``time i j cx cy cz delta
deltat fn ft nx ny nz tx ty tz`` (16 columns): ``fn``, ``ft`` the magnitudes of the normal
and tangential force on ``i``, ``j < 0`` a wall (the box side nearest to the contact point
``cx, cy``; in 2D the in-plane axes are the first and third of ``cx cy cz`` when the second
is flat, like the ``.data``). Each particle pair appears twice (``i, j`` and ``j, i``) and is
kept once. The two files are matched time step by time step on ``time``.

MercuryDPM is not installable here: this reader is tested on files written from that
documented layout (``docs/import.md``).
"""

from __future__ import annotations

import math
import os
from typing import Iterator

import numpy as np

from ..errors import FormatError
from ._text import (GzipStream, TextSource, TruncatedInput, file_record, num, parse_rows,
                    snippet)
from .frames import ImportOptions, ImportResult, RawFrame, command_line, write_import

__all__ = ["iter_data_frames", "iter_fstat_frames", "iter_mercurydpm_frames",
           "import_mercurydpm"]

_FSTAT_COLUMNS = 16


def _truncated(frame: str, exc: TruncatedInput, previous: float | None) -> str:
    """The warning for a truncated last ``frame``: what is missing and up to which time
    the import got."""
    tail = (f"imported up to time {num(previous)}" if previous is not None
            else "no frame before it")
    return f"{frame} is truncated ({exc}); {tail}"


def iter_data_frames(src: TextSource, warn) -> Iterator[dict]:
    """Frames of an open ``.data`` file: dict with time, box (4,), rows, line numbers."""
    previous = None
    while True:
        try:
            head = src.readline()
            if head is None:
                return
            if not head.strip():
                continue
            line = src.line
            try:
                values = [float(v) for v in head.split()]
            except ValueError:
                raise FormatError(f"{src.where()}: expected a time-step header 'N time xmin "
                                  f"zmin xmax zmax', got {snippet(head)}") from None
            if len(values) == 6:
                layout, box = "2d", np.array([values[2], values[4], values[3], values[5]])
                ncols = 8
            elif len(values) == 8:
                layout, box = "3d", np.array([values[2], values[5], values[3], values[6]])
                ncols = 14
            else:
                raise FormatError(f"{src.where()}: a time-step header has 6 (2D) or 8 (3D) "
                                  f"values, got {len(values)} (more particle lines than N "
                                  "says?)")
            n = values[0]
            if n != int(n) or n < 0:
                raise FormatError(f"{src.where()}: particle count {num(values[0])} is not a whole "
                                  "number")
            rows, first, cut = src.read_rows(int(n), ncols)
            if cut or rows.shape[0] < n:
                raise TruncatedInput(f"{rows.shape[0]} of {int(n)} particle lines")
        except TruncatedInput as exc:
            warn(_truncated(f"{src.path}: the last frame (line {src.line})", exc, previous))
            return
        previous = values[1]
        yield {"time": values[1], "box": box, "layout": layout, "rows": rows, "line": line,
               "first": first}


class _ByteFrames:
    """Split an ``.fstat`` file into time steps at its ``#`` lines without a Python loop over
    rows: blocks of bytes are searched with ``bytes.find``."""

    def __init__(self, path: str, compressed: bool):
        self.fh = GzipStream(path) if compressed else open(path, "rb")
        self.buf = b""
        self.eof = False
        self.line = 1  # line number of buf[0]

    def _more(self) -> None:
        try:
            chunk = self.fh.read(1 << 22)
        except (EOFError, OSError) as exc:
            self.eof = True
            raise TruncatedInput(str(exc)) from None
        if not chunk:
            self.eof = True
        self.buf += chunk

    def next_header(self) -> tuple[list[bytes], int] | None:
        """The three ``#`` lines of the next time step and the line of the first."""
        while self.buf.count(b"\n", 0, 4096) < 3 and not self.eof:
            self._more()
        if not self.buf.strip():
            return None
        out = []
        start = self.line
        for _ in range(3):
            end = self.buf.find(b"\n")
            if end < 0:
                raise TruncatedInput("end of file in a time-step header")
            out.append(self.buf[:end].rstrip(b"\r"))
            self.buf = self.buf[end + 1:]
            self.line += 1
        return out, start

    def body(self) -> tuple[list[bytes], int, bool]:
        """The contact lines up to the next ``#`` line (or the end), their first line, and
        whether the file ended without a line end."""
        start = self.line
        pos = 0
        while True:
            if self.buf.startswith(b"#"):
                cut = 0
                break
            cut = self.buf.find(b"\n#", pos)
            if cut >= 0:
                cut += 1
                break
            if self.eof:
                cut = len(self.buf)
                break
            pos = max(0, len(self.buf) - 1)
            self._more()
        text, self.buf = self.buf[:cut], self.buf[cut:]
        unterminated = bool(text) and not text.endswith(b"\n") and self.eof
        lines = text.splitlines()
        self.line += len(lines)
        return lines, start, unterminated

    def close(self) -> None:
        self.fh.close()


def iter_fstat_frames(src: TextSource, warn) -> Iterator[dict]:
    """Frames of an ``.fstat`` file: dict with time, rows (M, 16), line numbers."""
    reader = _ByteFrames(src.path, src.compressed)
    previous = None
    try:
        while True:
            try:
                header = reader.next_header()
                if header is None:
                    return
                heads, line = header
                if not heads[0].startswith(b"#"):
                    raise FormatError(f"{src.path}: line {line}: expected a '# time "
                                      f"fstatVersion' line, got {snippet(heads[0])}")
                if not (heads[1].startswith(b"#") and heads[2].startswith(b"#")):
                    raise FormatError(f"{src.path}: line {line + 1}: a time step's header is "
                                      "three lines starting with '#'")
                try:
                    time = float(heads[0][1:].split()[0])
                except (ValueError, IndexError):
                    raise FormatError(f"{src.path}: line {line}: no time in "
                                      f"{snippet(heads[0])}") from None
                lines, first, unterminated = reader.body()
                if unterminated:
                    raise TruncatedInput(f"line {first + len(lines) - 1} has no line end")
            except TruncatedInput as exc:
                warn(_truncated(f"{src.path}: the last frame", exc, previous))
                return
            rows = parse_rows(lines, _FSTAT_COLUMNS, path=src.path, first_line=first)
            previous = time
            yield {"time": time, "rows": rows, "line": line, "first": first}
    finally:
        reader.close()


def _same_time(a: float, b: float) -> bool:
    return a == b or abs(a - b) <= 1e-9 * max(abs(a), abs(b))


def iter_mercurydpm_frames(data: str, fstat: str, *, dt: float | None = None
                           ) -> Iterator[RawFrame | str]:
    """Yield :class:`RawFrame` objects (and warnings as str) from a ``.data``/``.fstat``
    pair. ``step`` is ``round(time / dt)`` with ``dt`` given, else the frame's index."""
    warnings: list[str] = []
    dsrc = TextSource(data, "MercuryDPM .data file")
    fsrc = TextSource(fstat, "MercuryDPM .fstat file")
    with dsrc, fsrc:
        dframes = iter_data_frames(dsrc, warnings.append)
        fframes = iter_fstat_frames(fsrc, warnings.append)
        index = 0
        for pair in _common_times(dframes, fframes, data, fstat, warnings):
            d, f = pair
            pair.clear()  # (the generator keeps no frame while this one is converted)
            yield from _drain(warnings)
            rows = d["rows"]
            if rows.shape[0] == 0:
                yield (f"{data}: line {d['line']}: time {num(d['time'])} has no particles; "
                       "left out")
                continue
            if d["layout"] == "2d":
                pos, vel = rows[:, [0, 1]], rows[:, [2, 3]]
                rad, omega, z = rows[:, 4], rows[:, 6], None
            else:
                pos, vel = rows[:, [0, 1]], rows[:, [3, 4]]
                rad, omega, z = rows[:, 6], rows[:, 12], rows[:, 2]
            c = f["rows"]
            pairs = c[:, 1:3]
            ints = pairs.astype(np.int64)
            if np.any(ints != pairs):
                k = int(np.argmax((ints != pairs).any(axis=1)))
                raise FormatError(f"{fstat}: line {f['first'] + k}: particle indices must be "
                                  "whole numbers")
            cp = c[:, 3:6]
            if d["layout"] == "2d" and cp.shape[0] and np.ptp(cp[:, 1]) == 0 and \
                    np.ptp(cp[:, 2]) != 0:
                points = cp[:, [0, 2]]  # 2D runs in the x-z plane
            else:
                points = cp[:, [0, 1]]
            time = d["time"]
            step = int(round(time / dt)) if dt else index
            yield RawFrame(
                step=step, time=time, ids=np.arange(rows.shape[0], dtype=np.int64),
                positions=pos, radii=rad, velocities=vel, omega=omega,
                z_spread=float(np.ptp(z)) if z is not None else math.nan,
                box=d["box"], pairs=ints, fn=c[:, 8], ft=c[:, 9],
                contact_points=points, wall_codes="geometric",
                where=f"{data}: line {d['line']}", contacts_path=fstat,
                contacts_line=f["first"], pairs_twice=True,
            )
            index += 1
    yield from warnings


def _drain(warnings: list):
    while warnings:
        yield warnings.pop(0)


def _common_times(dframes, fframes, data: str, fstat: str, warnings: list):
    """Pairs of ``.data`` and ``.fstat`` time steps of the same time (both files in
    increasing time); the time steps one file lacks are left out and reported."""
    only: dict[str, list] = {data: [], fstat: []}
    d, f = next(dframes, None), next(fframes, None)
    pairs = 0
    while d is not None and f is not None:
        if _same_time(d["time"], f["time"]):
            pairs += 1
            pair = [d, f]
            d = f = None  # the caller empties the list: no frame is kept here
            yield pair
            del pair
            d, f = next(dframes, None), next(fframes, None)
        elif d["time"] < f["time"]:
            only[data].append((d["line"], d["time"]))
            d = next(dframes, None)
        else:
            only[fstat].append((f["line"], f["time"]))
            f = next(fframes, None)
    for it, x, name in ((dframes, d, data), (fframes, f, fstat)):
        while x is not None:
            only[name].append((x["line"], x["time"]))
            x = next(it, None)
    if not pairs and (only[data] or only[fstat]):
        line, time = (only[data] or only[fstat])[0]
        raise FormatError(f"{data if only[data] else fstat}: line {line}: time {num(time)}: no "
                          f"time is in both {data} and {fstat}; the two files must share "
                          "time steps")
    for name, other in ((data, fstat), (fstat, data)):
        if only[name]:
            times = ", ".join(num(t) for _, t in only[name][:5]) + (
                ", ..." if len(only[name]) > 5 else "")
            warnings.append(f"{name}: line {only[name][0][0]}: {len(only[name])} time step(s) "
                            f"(times {times}) have no time step of the same time in {other}; "
                            "left out, the common times imported")


def import_mercurydpm(data: str, fstat: str, out, *, options: ImportOptions | None = None,
                      command: str | None = None, progress=None) -> ImportResult:
    """Import a MercuryDPM ``.data`` + ``.fstat`` pair as the forcetopo run file ``out``.

    Parameters
    ----------
    data, fstat : str
        The two output files of one MercuryDPM run (plain or gzip'd).
    out : str or Path
        Run file to write (atomically).
    options : ImportOptions, optional
        Default box: the domain of the ``.data`` header.

    Returns
    -------
    ImportResult
    """
    data, fstat = os.fspath(data), os.fspath(fstat)
    for p in (data, fstat):
        TextSource(p, "MercuryDPM output file").close()
    options = options or ImportOptions()
    files = [file_record(data, "data"), file_record(fstat, "fstat")]
    return write_import(out, iter_mercurydpm_frames(data, fstat, dt=options.dt), options,
                        source_format="mercurydpm", files=files,
                        source={"data_layout": "N time xmin zmin xmax zmax / x z vx vz rad qz "
                                               "omez xi (2D) or the 3D layout",
                                "fstat_columns": "time i j cx cy cz delta deltat fn ft nx ny "
                                                 "nz tx ty tz"},
                        command=command or command_line(), progress=progress)
