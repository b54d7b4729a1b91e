"""LAMMPS and LIGGGHTS text dumps: ``dump custom`` (atoms) and ``dump local`` (contacts).

Atoms: columns found by name in the ``ITEM: ATOMS`` header: ``id``, ``x`` (or ``xu``),
``y`` (or ``yu``), ``radius`` (or ``diameter``), optional ``type``, ``z``, ``vx``, ``vy``,
``omegaz``; rows in any order, ids written as integers or floats. Contacts: the columns of the
``ITEM: ENTRIES`` header mapped to roles ``id1``, ``id2``, ``fn`` (signed normal force,
LAMMPS ``compute pair/local force``) or ``fnx, fny[, fnz]`` (a normal-force vector on
particle ``id1``, LIGGGHTS ``compute pair/gran/local force_normal``), optional ``ft`` or
``ftx, fty[, ftz]``; see :data:`CONTACT_PRESETS` and ``docs/import.md``. Optional
``ITEM: UNITS`` and ``ITEM: TIME``; gzip'd files; several files per stream (one per frame,
in the order given). The two dumps are matched frame by frame by timestep.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterator, Sequence

import numpy as np

from ..errors import FormatError, InputError
from ._text import TextSource, TruncatedInput, as_ids, file_record
from .frames import ImportOptions, ImportResult, RawFrame, command_line, write_import

__all__ = ["CONTACT_PRESETS", "DumpFrame", "iter_dump", "iter_lammps_frames", "import_lammps",
           "parse_columns"]

#: Contact column mappings recognised without ``columns``: the LAMMPS lines of
#: ``docs/import.md`` (``compute pair all property/local patom1 patom2``, ``compute force all
#: pair/local force p4``) and LIGGGHTS's (``compute gran all pair/gran/local id force_normal
#: force_tangential``), and plain names.
CONTACT_PRESETS: dict[str, dict[str, str]] = {
    "lammps": {"id1": "c_pair[1]", "id2": "c_pair[2]", "fn": "c_force[1]",
               "ft": "c_force[2]"},
    "liggghts": {"id1": "c_gran[1]", "id2": "c_gran[2]", "fnx": "c_gran[4]",
                 "fny": "c_gran[5]", "fnz": "c_gran[6]", "ftx": "c_gran[7]",
                 "fty": "c_gran[8]", "ftz": "c_gran[9]"},
    "plain": {"id1": "id1", "id2": "id2", "fn": "fn", "ft": "ft"},
}
_ROLES = ("id1", "id2", "fn", "fnx", "fny", "fnz", "ft", "ftx", "fty", "ftz")
_OPTIONAL = {"ft", "fnz", "ftx", "fty", "ftz"}


@dataclass
class DumpFrame:
    """One frame of a LAMMPS text dump.

    Attributes
    ----------
    step : int
    time : float
        ``ITEM: TIME`` (NaN if absent).
    units : str or None
        ``ITEM: UNITS``.
    box : (4,) ndarray or None
        ``xlo, xhi, ylo, yhi`` from ``ITEM: BOX BOUNDS`` (the bounding box for a
        triclinic box).
    columns : list of str
    data : (rows, columns) ndarray of float64
    path : str
    line : int
        Line of the frame's ``ITEM: TIMESTEP``.
    first_row_line : int
        Line of data row 0.
    periodic : (bool, bool)
        Whether the box is periodic in x and y (``pp`` in ``ITEM: BOX BOUNDS``).
    """

    step: int
    time: float
    units: str | None
    box: np.ndarray | None
    columns: list[str]
    data: np.ndarray
    path: str
    line: int
    first_row_line: int
    periodic: tuple = (False, False)


def _int(text: bytes, src: TextSource, what: str) -> int:
    try:
        value = float(text.split()[0])
    except (ValueError, IndexError):
        raise FormatError(f"{src.where()}: expected {what}, got {text[:40]!r}") from None
    if value != int(value) or value < 0:
        raise FormatError(f"{src.where()}: {what} must be a whole number >= 0, got "
                          f"{text.decode('latin-1')!r}")
    return int(value)


def iter_dump(src: TextSource, *, kind: str, warn) -> Iterator[DumpFrame]:
    """Yield the frames of one open dump; a truncated last frame is reported through
    ``warn(message)`` and ends the iteration.

    Parameters
    ----------
    kind : {"ATOMS", "ENTRIES"}
        ``dump custom`` or ``dump local``.
    """
    count_item = b"ITEM: NUMBER OF " + kind.encode()
    data_item = b"ITEM: " + kind.encode()
    previous = None
    while True:
        step = units = box = count = None
        periodic = (False, False)
        time = math.nan
        start = None
        try:
            while True:
                text = src.readline()
                if text is None:
                    if start is None:
                        return  # clean end of file
                    raise TruncatedInput("end of file in the frame header")
                if not text.strip() and start is None:
                    continue
                if start is None:
                    start = src.line
                    if not text.startswith(b"ITEM:"):
                        raise FormatError(f"{src.where()}: expected 'ITEM: TIMESTEP' (a LAMMPS "
                                          f"text dump), got {text[:40]!r}")
                if text.startswith(b"ITEM: TIMESTEP"):
                    line = src.readline()
                    if line is None:
                        raise TruncatedInput("end of file after ITEM: TIMESTEP")
                    step = _int(line, src, "a timestep")
                elif text.startswith(b"ITEM: TIME"):
                    line = src.readline()
                    if line is None:
                        raise TruncatedInput("end of file after ITEM: TIME")
                    try:
                        time = float(line)
                    except ValueError:
                        raise FormatError(f"{src.where()}: ITEM: TIME must be a number") \
                            from None
                elif text.startswith(b"ITEM: UNITS"):
                    line = src.readline()
                    if line is None:
                        raise TruncatedInput("end of file after ITEM: UNITS")
                    units = line.decode("latin-1").strip()
                elif text.startswith(count_item):
                    line = src.readline()
                    if line is None:
                        raise TruncatedInput(f"end of file after {count_item.decode()}")
                    count = _int(line, src, "a number of rows")
                elif text.startswith(b"ITEM: BOX BOUNDS"):
                    periodic = _periodic_flags(text)
                    bounds = []
                    for _ in range(3):
                        line = src.readline()
                        if line is None:
                            raise TruncatedInput("end of file in ITEM: BOX BOUNDS")
                        try:
                            bounds.append([float(v) for v in line.split()])
                        except ValueError:
                            raise FormatError(f"{src.where()}: box bounds must be numbers") \
                                from None
                    box = np.array([bounds[0][0], bounds[0][1], bounds[1][0], bounds[1][1]])
                    if any(periodic) and any(len(b) > 2 and b[2] != 0 for b in bounds):
                        raise FormatError(f"{src.where()}: a tilted (triclinic) periodic box; "
                                          "forcetopo reads orthogonal periodic boxes only")
                elif text.startswith(data_item):
                    columns = text.decode("latin-1").split()[2:]
                    break
                elif text.startswith(b"ITEM: NUMBER OF") or text.startswith(b"ITEM: ATOMS") \
                        or text.startswith(b"ITEM: ENTRIES"):
                    other = "dump local (ITEM: ENTRIES)" if kind == "ATOMS" else \
                        "dump custom (ITEM: ATOMS)"
                    raise FormatError(f"{src.where()}: this is a {other} file, expected a "
                                      f"{src.what}; check which file is which")
                elif text.startswith(b"ITEM:"):
                    raise FormatError(f"{src.where()}: unknown header {text[:40]!r}")
                else:
                    raise FormatError(f"{src.where()}: expected an 'ITEM:' header line, got "
                                      f"{text[:40]!r} (more rows than NUMBER OF "
                                      f"{kind} says?)")
            if step is None or count is None:
                raise FormatError(f"{src.where()}: frame without ITEM: TIMESTEP or ITEM: "
                                  f"NUMBER OF {kind}")
            if not columns:
                raise FormatError(f"{src.where()}: ITEM: {kind} names no columns")
            data, first, cut = src.read_rows(count, len(columns))
            if cut:
                raise TruncatedInput(f"row {data.shape[0] + 1} of {count} has no line end")
            if data.shape[0] < count:
                raise TruncatedInput(f"{data.shape[0]} of {count} rows")
        except TruncatedInput as exc:
            tail = (f"imported up to timestep {previous}" if previous is not None
                    else "no frame before it")
            warn(f"{src.path}: the last frame (line {start}, timestep "
                 f"{step if step is not None else '?'}) is truncated ({exc}); {tail}")
            return
        previous = step
        rows = [data]
        del data  # no local of this generator keeps the rows while the caller uses them
        yield DumpFrame(step, time, units, box, columns, rows.pop(), src.path, start, first,
                        periodic)


def _periodic_flags(header: bytes) -> tuple[bool, bool]:
    """Periodicity in x and y from ``ITEM: BOX BOUNDS [xy xz yz] pp pp pp``: ``pp`` is
    periodic, ``f``/``s``/``m`` pairs are not; a header without flags is not periodic."""
    flags = header.decode("latin-1").split()[3:]
    flags = [f for f in flags if f not in ("xy", "xz", "yz")]
    return (len(flags) >= 2 and flags[0] == "pp", len(flags) >= 2 and flags[1] == "pp")


def _chain(paths: Sequence[str], what: str, kind: str, warn) -> Iterator[DumpFrame]:
    for k, path in enumerate(paths):
        with TextSource(path, what) as src:
            truncated = []

            def note(message):
                truncated.append(message)
                warn(message)

            yield from iter_dump(src, kind=kind, warn=note)
            if truncated and k < len(paths) - 1:
                raise FormatError(f"{path}: truncated, but more files follow it; repair or "
                                  "leave out this file")


def parse_columns(spec: str | None) -> dict[str, str] | None:
    """``"id1=c_p[1],id2=c_p[2],fn=c_f[1]"`` into a role -> column dict (None stays None)."""
    if spec is None:
        return None
    out = {}
    for part in str(spec).split(","):
        if "=" not in part:
            raise InputError(f"columns {spec!r}: expected ROLE=COLUMN pairs separated by "
                             f"commas (roles: {', '.join(_ROLES)})")
        role, name = (v.strip() for v in part.split("=", 1))
        if role not in _ROLES:
            raise InputError(f"columns {spec!r}: unknown role {role!r}; roles are "
                             f"{', '.join(_ROLES)}")
        out[role] = name
    return out


def _contact_mapping(columns: list[str], given: dict[str, str] | None, frame: DumpFrame):
    """Role -> column index for a contacts header."""
    if given is None:
        for name, preset in CONTACT_PRESETS.items():
            required = {r: c for r, c in preset.items() if r not in _OPTIONAL}
            if all(c in columns for c in required.values()):
                given = {r: c for r, c in preset.items() if c in columns}
                break
        else:
            raise FormatError(
                f"{frame.path}: line {frame.first_row_line - 1}: cannot tell which contact "
                f"columns are the ids and forces ({' '.join(columns)}); name them, e.g. "
                "--columns id1=c_pl[1],id2=c_pl[2],fn=c_pf[1],ft=c_pf[2] (docs/import.md)")
    missing = [c for c in given.values() if c not in columns]
    if missing:
        raise FormatError(f"{frame.path}: line {frame.first_row_line - 1}: no column "
                          f"{missing[0]!r} in {' '.join(columns)}")
    if "id1" not in given or "id2" not in given:
        raise InputError("contact columns need id1 and id2")
    if "fn" not in given and not ("fnx" in given and "fny" in given):
        raise InputError("contact columns need fn, or fnx and fny (a normal-force vector)")
    return {role: columns.index(name) for role, name in given.items()}, given


def _atom_mapping(frame: DumpFrame) -> dict[str, int]:
    cols = frame.columns
    where = f"{frame.path}: line {frame.first_row_line - 1}"

    def pick(*names, required=True):
        for name in names:
            if name in cols:
                return cols.index(name)
        if required:
            raise FormatError(f"{where}: the atoms dump has no {' or '.join(names)} column "
                              f"({' '.join(cols)}); dump 'id type x y radius' at least")
        return None

    out = {"id": pick("id"), "x": pick("x", "xu"), "y": pick("y", "yu")}
    r = pick("radius", required=False)
    d = pick("diameter", required=False)
    if r is None and d is None:
        pick("radius", "diameter")
    out.update(radius=r, diameter=d, type=pick("type", required=False),
               z=pick("z", "zu", required=False), vx=pick("vx", required=False),
               vy=pick("vy", required=False), omegaz=pick("omegaz", required=False))
    return out


def iter_lammps_frames(atoms: Sequence[str], contacts: Sequence[str], *,
                       columns: dict[str, str] | None = None,
                       info: dict | None = None) -> Iterator[RawFrame | str]:
    """Yield :class:`RawFrame` objects from LAMMPS/LIGGGHTS dumps (and warnings as str).

    Parameters
    ----------
    atoms, contacts : sequence of str
        The ``dump custom`` and ``dump local`` files, each a sequence of files read in turn.
    columns : dict, optional
        Role -> contact column name (:func:`parse_columns`); default: a preset of
        :data:`CONTACT_PRESETS` that matches the header.
    info : dict, optional
        Filled with the column mappings used, for provenance.
    """
    warnings: list[str] = []
    atom_frames = _chain(list(atoms), "LAMMPS atoms dump (dump custom)", "ATOMS",
                         warnings.append)
    contact_frames = _chain(list(contacts), "LAMMPS contacts dump (dump local)", "ENTRIES",
                            warnings.append)
    amap = cmap = None
    while True:
        fa = next(atom_frames, None)
        fc = next(contact_frames, None) if fa is not None else None
        if fa is None or fc is None:
            if fa is not None and fc is None and not warnings:
                raise FormatError(f"{fa.path}: line {fa.line}: timestep {fa.step} has no "
                                  "frame in the contacts dump (it ended); the two dumps must "
                                  "hold the same timesteps")
            if fa is None:
                extra = next(contact_frames, None)
                if extra is not None and not warnings:
                    raise FormatError(f"{extra.path}: line {extra.line}: timestep {extra.step}"
                                      " has no frame in the atoms dump (it ended); the two "
                                      "dumps must hold the same timesteps")
            yield from warnings
            return
        if fa.step != fc.step:
            raise FormatError(f"{fc.path}: line {fc.line}: timestep {fc.step}, but the atoms "
                              f"dump's frame is timestep {fa.step} ({fa.path}: line "
                              f"{fa.line}); the two dumps must hold the same timesteps")
        if amap is None or fa.columns != amap[0]:
            amap = (fa.columns, _atom_mapping(fa))
        if cmap is None or fc.columns != cmap[0]:
            idx, used = _contact_mapping(fc.columns, columns, fc)
            cmap = (fc.columns, idx)
            if info is not None:
                info["atom_columns"] = fa.columns
                info["contact_columns"] = used
        a, am = fa.data, amap[1]
        if a.shape[0] == 0:
            raise FormatError(f"{fa.path}: line {fa.line}: empty frame (no atoms) at timestep "
                              f"{fa.step}")
        ids = as_ids(a[:, am["id"]], fa.path, fa.first_row_line)
        radius = a[:, am["radius"]] if am["radius"] is not None else 0.5 * a[:, am["diameter"]]
        velocities = (a[:, [am["vx"], am["vy"]]] if am["vx"] is not None
                      and am["vy"] is not None else None)
        z_spread = (float(np.ptp(a[:, am["z"]])) if am["z"] is not None else math.nan)
        c, cm = fc.data, cmap[1]
        pairs = np.stack([as_ids(c[:, cm["id1"]], fc.path, fc.first_row_line),
                          as_ids(c[:, cm["id2"]], fc.path, fc.first_row_line)], axis=1)
        pos = a[:, [am["x"], am["y"]]]
        if "fn" in cm:
            fn = c[:, cm["fn"]]
        else:
            fn = _vector_normal(c, cm, pairs, ids, pos,
                                fa.box if fa.periodic != (False, False) else None, fa.periodic)
        ft = None
        if "ft" in cm:
            ft = c[:, cm["ft"]]
        elif "ftx" in cm and "fty" in cm:
            comps = [c[:, cm[k]] for k in ("ftx", "fty", "ftz") if k in cm]
            ft = np.sqrt(sum(v * v for v in comps))
        frame = RawFrame(
            step=fa.step, time=fa.time, ids=ids, positions=pos, radii=radius.copy(),
            types=(as_ids(a[:, am["type"]], fa.path, fa.first_row_line)
                   if am["type"] is not None else None),
            velocities=velocities,
            omega=a[:, am["omegaz"]].copy() if am["omegaz"] is not None else None,
            z_spread=z_spread, box=fa.box, pairs=pairs, fn=fn.copy(),
            ft=None if ft is None else ft.copy(),
            where=f"{fa.path}: line {fa.line}", contacts_path=fc.path,
            contacts_line=fc.first_row_line, units=fa.units or fc.units,
            periodic=fa.periodic,
        )
        del fa, fc, a, c, radius, fn, ft  # only the columns used stay while it is converted
        frames = [frame]
        del frame
        yield frames.pop()


def _vector_normal(c, cm, pairs, ids, pos, box=None, periodic=(False, False)) -> np.ndarray:
    """Signed normal force from a vector on particle ``id1``: ``|F_n|``, positive when it
    pushes ``id1`` away from ``id2`` (LIGGGHTS ``force_normal``); in a periodic box the
    separation is that of the nearest images."""
    comps = [c[:, cm[k]] for k in ("fnx", "fny", "fnz") if k in cm]
    mag = np.sqrt(sum(v * v for v in comps))
    order = np.argsort(ids)
    sid = ids[order]
    i = order[np.minimum(np.searchsorted(sid, pairs[:, 0]), sid.size - 1)]
    j = order[np.minimum(np.searchsorted(sid, pairs[:, 1]), sid.size - 1)]
    sep = pos[i] - pos[j]  # unknown ids: caught (with their line) by the converter
    for axis in range(2):
        if box is not None and periodic[axis]:
            length = box[2 * axis + 1] - box[2 * axis]
            sep[:, axis] -= length * np.round(sep[:, axis] / length)
    push = comps[0] * sep[:, 0] + comps[1] * sep[:, 1]
    return np.where(push < 0, -mag, mag)


def import_lammps(atoms: str | Sequence[str], contacts: str | Sequence[str], out, *,
                  options: ImportOptions | None = None, columns: dict[str, str] | None = None,
                  command: str | None = None, progress=None) -> ImportResult:
    """Import LAMMPS or LIGGGHTS dumps as the forcetopo run file ``out``.

    Parameters
    ----------
    atoms : str or sequence of str
        ``dump custom`` file(s): ``id type x y radius`` (optional ``z vx vy omegaz``).
    contacts : str or sequence of str
        ``dump local`` file(s) of the same timesteps (:data:`CONTACT_PRESETS`).
    out : str or Path
        Run file to write (atomically; replaced only on success).
    options : ImportOptions, optional
        Walls, box, scaling, averaging (``docs/import.md``).
    columns : dict, optional
        Role -> contact column (:func:`parse_columns`).

    Returns
    -------
    ImportResult

    Examples
    --------
    >>> from forcetopo.importers import ImportOptions, import_lammps  # doctest: +SKIP
    >>> import_lammps("atoms.dump", "contacts.dump", "run.h5",
    ...               options=ImportOptions(wall_types=(2,)))  # doctest: +SKIP
    """
    atoms = [atoms] if isinstance(atoms, (str, bytes)) or hasattr(atoms, "__fspath__") \
        else list(atoms)
    contacts = [contacts] if isinstance(contacts, (str, bytes)) or \
        hasattr(contacts, "__fspath__") else list(contacts)
    atoms = [str(p) for p in atoms]
    contacts = [str(p) for p in contacts]
    for p in atoms + contacts:  # missing files: one error before anything is read
        TextSource(p, "LAMMPS dump").close()
    info: dict = {}
    files = [file_record(p, "atoms") for p in atoms] + \
            [file_record(p, "contacts") for p in contacts]
    frames = iter_lammps_frames(atoms, contacts, columns=columns, info=info)
    return write_import(out, frames, options or ImportOptions(), source_format="lammps",
                        files=files, source=info, command=command or command_line(),
                        progress=progress)
