"""Plain contact tables: ``particles.csv`` + ``contacts.csv`` (YADE and anything else).

``particles.csv``: header ``id,x,y,r`` (any order), optional ``vx,vy,omega``, ``z`` (checked
for 2D) and ``frame``. ``contacts.csv``: ``i,j,fn``, optional ``ft`` and ``frame``; ``j``
negative is a wall: -1 left, -2 right, -3 bottom, -4 top, any other negative number the box
side nearest to disk ``i``. With a ``frame`` column the rows of a frame must be consecutive
and the frames increasing (``step`` = frame); without, the files hold one frame. Lines
starting with ``#`` before the header are comments.
"""

from __future__ import annotations

import math
from typing import Iterator

import numpy as np

from ..errors import FormatError
from ._text import TextSource, TruncatedInput, as_ids, file_record, parse_rows, snippet
from .frames import ImportOptions, ImportResult, RawFrame, command_line, write_import

__all__ = ["iter_table_frames", "import_table"]

_CHUNK = 1 << 18  # rows parsed per numpy call


def _header(src: TextSource, required, optional) -> dict[str, int]:
    while True:
        text = src.readline()
        if text is None:
            raise FormatError(f"{src.path}: line {src.line + 1}: empty file, expected a "
                              f"header line {','.join(required)}")
        if text.strip() and not text.lstrip().startswith(b"#"):
            break
    names = [v.strip().lower() for v in text.decode("latin-1").split(",")]
    missing = [n for n in required if n not in names]
    if missing:
        raise FormatError(f"{src.where()}: header {snippet(text, 200)} lacks column "
                          f"{missing[0]!r}; {src.what} needs {','.join(required)} (optional "
                          f"{','.join(optional)})")
    return {n: names.index(n) for n in names}


def _frames(src: TextSource, cols: dict[str, int], warn) -> Iterator[tuple[float, np.ndarray,
                                                                          int]]:
    """(frame value, rows, line of the first row) per frame of an open table.

    A file that ends without a line end, or whose gzip stream breaks off, is truncated: its
    last frame is left out with a warning naming it.
    """
    ncols = len(cols)
    fcol = cols.get("frame")
    pending = None  # rows of the last frame seen, which may go on in the next chunk
    pending_line = 0
    previous = None
    while True:
        truncated = None
        try:
            lines, first = src.read_lines(_CHUNK)
        except TruncatedInput as exc:
            lines, first, truncated = [], src.line + 1, str(exc)
        if lines and src.last_line_unterminated:
            lines, truncated = lines[:-1], f"line {first + len(lines) - 1} has no line end"
        if len(lines) < _CHUNK:  # the end of the file: blank lines there are harmless
            while lines and not lines[-1].strip():
                lines.pop()
        blank = [k for k, ln in enumerate(lines) if not ln.strip()]
        if blank:
            raise FormatError(f"{src.path}: line {first + blank[0]}: empty line inside the "
                              "table; remove it")
        data = parse_rows(lines, ncols, path=src.path, first_line=first, delimiter=",")
        if pending is not None:
            data = np.concatenate([pending, data])
            first = pending_line
        end = truncated is not None or not lines
        if data.shape[0] == 0:
            if truncated is not None:
                warn(f"{src.path}: truncated ({truncated}) before its first row")
            return
        if fcol is None:
            starts = np.array([0])
        else:
            f = data[:, fcol]
            cuts = np.flatnonzero(f[1:] != f[:-1]) + 1
            back = f[cuts] < f[cuts - 1]
            if np.any(back) or (previous is not None and f[0] <= previous):
                k = int(cuts[np.argmax(back)]) if np.any(back) else 0
                before = f[k - 1] if k else previous
                raise FormatError(f"{src.path}: line {first + k}: frame {f[k]:g} after frame "
                                  f"{before:g}; rows must be grouped by frame in increasing "
                                  "order")
            starts = np.concatenate([[0], cuts])
        bounds = list(zip(starts.tolist(), starts[1:].tolist() + [data.shape[0]]))
        for s, e in bounds[:-1]:
            previous = float(data[s, fcol])
            yield previous, data[s:e], first + s
        s, e = bounds[-1]
        if not end:
            pending, pending_line = data[s:e], first + s
            continue
        value = float(data[s, fcol]) if fcol is not None else 0.0
        if truncated is None:
            yield value, data[s:e], first + s
        else:
            tail = (f"imported up to frame {previous:g}" if previous is not None
                    else "no complete frame before it")
            warn(f"{src.path}: the last frame (frame {value:g}, line {first + s}) is "
                 f"truncated ({truncated}); {tail}")
        return


def iter_table_frames(particles: str, contacts: str) -> Iterator[RawFrame | str]:
    """Yield :class:`RawFrame` objects (and warnings as str) from the two tables."""
    warnings: list[str] = []
    psrc = TextSource(particles, "particles table (CSV)")
    csrc = TextSource(contacts, "contacts table (CSV)")
    with psrc, csrc:
        pcols = _header(psrc, ("id", "x", "y", "r"), ("vx", "vy", "omega", "z", "frame"))
        ccols = _header(csrc, ("i", "j", "fn"), ("ft", "frame"))
        if ("frame" in pcols) != ("frame" in ccols):
            raise FormatError(f"{contacts}: line {csrc.line}: only one of the two tables has a "
                              "'frame' column; give it in both or in neither")
        cut: list[str] = []  # warnings of a truncated contacts table

        def contacts_cut(message):
            cut.append(message)
            warnings.append(message)

        pf = _frames(psrc, pcols, warnings.append)
        cf = _frames(csrc, ccols, contacts_cut)
        contact_frame = next(cf, None)
        for frame, p, pline in pf:
            if contact_frame is None and cut:
                break  # the contacts of this frame and the later ones are lost
            # a frame without contacts has no rows in contacts.csv
            if contact_frame is not None and contact_frame[0] < frame:
                raise FormatError(f"{contacts}: line {contact_frame[2]}: frame "
                                  f"{contact_frame[0]:g} is not in {particles}")
            if contact_frame is not None and contact_frame[0] == frame:
                _, c, cline = contact_frame
                contact_frame = next(cf, None)
            else:
                c, cline = np.empty((0, len(ccols))), csrc.line
            ids = as_ids(p[:, pcols["id"]], particles, pline)
            vel = (p[:, [pcols["vx"], pcols["vy"]]] if "vx" in pcols and "vy" in pcols
                   else None)
            yield RawFrame(
                step=int(frame), time=math.nan, ids=ids,
                positions=p[:, [pcols["x"], pcols["y"]]], radii=p[:, pcols["r"]],
                velocities=vel, omega=p[:, pcols["omega"]] if "omega" in pcols else None,
                z_spread=float(np.ptp(p[:, pcols["z"]])) if "z" in pcols else math.nan,
                pairs=np.stack([as_ids(c[:, ccols["i"]], contacts, cline),
                                as_ids(c[:, ccols["j"]], contacts, cline)], axis=1),
                fn=c[:, ccols["fn"]], ft=c[:, ccols["ft"]] if "ft" in ccols else None,
                wall_codes="forcetopo", where=f"{particles}: line {pline}",
                contacts_path=contacts, contacts_line=cline,
            )
        if contact_frame is not None and not warnings:
            raise FormatError(f"{contacts}: line {contact_frame[2]}: frame "
                              f"{contact_frame[0]:g} is not in {particles}")
    yield from warnings


def import_table(particles: str, contacts: str, out, *, options: ImportOptions | None = None,
                 command: str | None = None, progress=None) -> ImportResult:
    """Import ``particles.csv`` + ``contacts.csv`` as the forcetopo run file ``out``.

    Parameters
    ----------
    particles : str
        ``id,x,y,r`` [length], optional ``vx,vy`` [length/time], ``omega`` [1/time],
        ``z``, ``frame``.
    contacts : str
        ``i,j,fn`` (``fn`` signed, positive repulsive [force]), optional ``ft`` (magnitude)
        and ``frame``; ``j < 0`` a wall (-1 left, -2 right, -3 bottom, -4 top).
    out : str or Path
        Run file to write (atomically).
    options : ImportOptions, optional
        Default box rule ``auto``: here the particles' outer edges unless walls are given.

    Returns
    -------
    ImportResult
    """
    particles, contacts = str(particles), str(contacts)
    files = [file_record(particles, "particles"), file_record(contacts, "contacts")] \
        if _exists(particles, contacts) else []
    return write_import(out, iter_table_frames(particles, contacts),
                        options or ImportOptions(), source_format="table", files=files,
                        source={"particles_columns": "id,x,y,r[,vx,vy,omega,z,frame]",
                                "contacts_columns": "i,j,fn[,ft,frame]"},
                        command=command or command_line(), progress=progress)


def _exists(*paths: str) -> bool:
    for p in paths:
        TextSource(p, "table").close()  # raises the one-line error for a missing file
    return True
