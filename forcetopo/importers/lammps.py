"""LAMMPS and LIGGGHTS text dumps: ``dump custom`` (atoms) and ``dump local`` (contacts).

Atoms: columns found by name in the ``ITEM: ATOMS`` header: ``id``, ``x`` (or ``xu``),
``y`` (or ``yu``), ``radius`` (or ``diameter``), optional ``type``, ``z``, ``vx``, ``vy``,
``omegaz``; rows in any order, ids written as integers or floats; scaled ``xs ys [zs]``
(``dump atom``), with the radii given per type (``radius``) when the file has none.
Contacts: the columns of the ``ITEM: ENTRIES`` header mapped to roles ``id1``, ``id2``,
``fn`` (signed normal force, LAMMPS ``compute pair/local force``) or ``fnx, fny[, fnz]`` (a normal-force vector on
particle ``id1``, LIGGGHTS ``compute pair/gran/local force_normal``), optional ``ft`` or
``ftx, fty[, ftz]``; see :data:`CONTACT_PRESETS` and ``docs/import.md``. Optional
``ITEM: UNITS`` and ``ITEM: TIME``; gzip'd files; several files per stream (one per frame,
in the order given). The two dumps are matched frame by frame by timestep.
"""

from __future__ import annotations

import glob
import math
import os
from dataclasses import dataclass
from typing import Iterator, Sequence

import numpy as np

from ..errors import FormatError, InputError
from ..grids import parse_positive
from ._text import TextSource, TruncatedInput, as_ids, file_record, snippet
from .frames import ImportOptions, ImportResult, RawFrame, command_line, write_import

__all__ = ["CONTACT_PRESETS", "DumpFrame", "iter_dump", "iter_lammps_frames", "import_lammps",
           "parse_columns", "parse_radius"]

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
_ROLES = ("id1", "id2", "fn", "fnx", "fny", "fnz", "ft", "ftx", "fty", "ftz", "dist")
_OPTIONAL = {"ft", "fnz", "ftx", "fty", "ftz", "dist"}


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
    z_bounds : (2,) ndarray or None
        ``zlo, zhi`` from ``ITEM: BOX BOUNDS``, for scaled ``zs``.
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
    z_bounds: np.ndarray | None = None


def _int(text: bytes, src: TextSource, what: str) -> int:
    try:
        value = float(text.split()[0])
    except (ValueError, IndexError):
        raise FormatError(f"{src.where()}: expected {what}, got {snippet(text)}") from None
    if not math.isfinite(value) or value != int(value) or value < 0:
        raise FormatError(f"{src.where()}: {what} must be a whole number >= 0, got "
                          f"{snippet(text)}")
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
        step = units = box = count = z_bounds = None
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
                                          f"text dump), got {snippet(text)}")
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
                    z_bounds = np.array(bounds[2][:2]) if len(bounds[2]) >= 2 else None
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
                    raise FormatError(f"{src.where()}: unknown header {snippet(text)}")
                else:
                    raise FormatError(f"{src.where()}: expected an 'ITEM:' header line, got "
                                      f"{snippet(text)} (more rows than NUMBER OF "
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
                        periodic, z_bounds)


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


def first_timestep(path: str, what: str) -> int:
    """The timestep of the first frame of a dump file (its first ``ITEM: TIMESTEP``).

    Raises
    ------
    FormatError
        For an empty file (blamed on this file, whichever the other is) or one that does
        not start with ``ITEM: TIMESTEP``.
    """
    with TextSource(path, what) as src:
        try:
            seen = False
            while True:  # ITEM: UNITS and ITEM: TIME (and their values) may come first
                text = src.readline()
                if text is None:
                    if seen:
                        raise FormatError(f"{src.where()}: no ITEM: TIMESTEP in the first "
                                          f"frame's header; expected a {what}")
                    size = os.path.getsize(path)
                    raise FormatError(f"{path}: line {src.line + 1}: empty file ({size} "
                                      f"bytes), expected a {what}")
                if not text.strip():
                    continue
                if text.startswith(b"ITEM: TIMESTEP"):
                    break
                if not text.startswith(b"ITEM:") and not seen:
                    raise FormatError(f"{src.where()}: expected 'ITEM: TIMESTEP' (a LAMMPS "
                                      f"text dump), got {snippet(text)}")
                if text.startswith((b"ITEM: NUMBER", b"ITEM: ATOMS", b"ITEM: ENTRIES",
                                    b"ITEM: BOX")):
                    raise FormatError(f"{src.where()}: no ITEM: TIMESTEP in the first "
                                      f"frame's header; expected a {what}")
                seen = True
            line = src.readline()
        except TruncatedInput:
            line = None
        if line is None:
            raise FormatError(f"{src.where()}: the file ends after its first line; expected a "
                              f"{what}")
        return _int(line, src, "a timestep")


def order_dump_files(paths: Sequence[str], what: str, info: dict | None = None,
                     role: str = "") -> list[str]:
    """The dump files of one stream in the order of their first timesteps.

    LAMMPS names one file per frame ``dump.*`` with the timestep for ``*``, which the shell
    sorts as text (``dump.1000`` before ``dump.200``). A pattern with ``*`` that names no
    file is expanded here. When the order changes it is recorded in ``info``.
    """
    expanded: list[str] = []
    for p in paths:
        if not os.path.exists(p) and any(c in p for c in "*?["):
            found = glob.glob(p)
            if not found:
                raise InputError(f"{p}: no file matches; check the pattern of the {what}")
            expanded.extend(found)
        else:
            expanded.append(p)
    steps = [first_timestep(p, what) for p in expanded]
    order = sorted(range(len(expanded)), key=lambda k: steps[k])
    ordered = [expanded[k] for k in order]
    if info is not None and ordered != list(paths):
        info.setdefault("file_order", {})[role] = (
            "sorted by first timestep" if len(ordered) > 1 else "pattern expanded")
    return ordered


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


def parse_radius(spec: str | None) -> float | dict[int, float] | None:
    """``--radius``: ``"0.5"`` (every atom) or ``"1=0.5,2=0.7"`` (per atom type) [source
    length]; None stays None.

    Returns
    -------
    float, dict of int to float, or None
        One radius for all atoms, or atom type -> radius.
    """
    if spec is None:
        return None
    text = str(spec).strip()
    fix = "give --radius R (every atom) or --radius TYPE=R,TYPE=R (e.g. 1=0.5,2=0.7)"
    if "=" not in text:
        return parse_positive(text, not_a_number=f"--radius {text!r}: not a number; {fix}",
                              not_positive=f"--radius {text!r}: a radius must be a number "
                                           f"> 0; {fix}")
    out: dict[int, float] = {}
    for part in text.split(","):
        key, sep, val = (v.strip() for v in part.partition("="))
        try:
            t, value = int(key), float(val)
        except ValueError:
            raise InputError(f"--radius {text!r}: {part.strip()!r} is not TYPE=R with a whole "
                             f"type and a number; {fix}") from None
        if not sep or t < 1 or not (math.isfinite(value) and value > 0):
            raise InputError(f"--radius {text!r}: {part.strip()!r}: types are whole numbers "
                             f">= 1 and radii numbers > 0; {fix}")
        if t in out:
            raise InputError(f"--radius {text!r}: type {t} is given twice; give each type once")
        out[t] = value
    return out


def _radius_text(radius: float | dict[int, float]) -> str:
    if isinstance(radius, dict):
        return ",".join(f"{t}={float(r)!r}" for t, r in sorted(radius.items()))
    return repr(float(radius))


def _given_radii(a: np.ndarray, am: dict, radius: float | dict[int, float],
                 frame: DumpFrame) -> np.ndarray:
    """Each atom's radius from ``--radius`` (:func:`parse_radius`) and its type [source
    length]; a type without a radius is refused, naming the types of the frame."""
    if not isinstance(radius, dict):
        return np.full(a.shape[0], float(radius))
    types = as_ids(a[:, am["type"]], frame.path, frame.first_row_line)
    keys = np.array(sorted(radius), dtype=np.int64)
    values = np.array([radius[int(t)] for t in keys], dtype=np.float64)
    k = np.minimum(np.searchsorted(keys, types), keys.size - 1)
    known = keys[k] == types
    if not known.all():
        present = [int(t) for t in np.unique(types)]
        missing = [t for t in present if t not in radius]
        row = int(np.argmin(known))
        suggest = ",".join(f"{t}={radius.get(t, 'R')}" for t in present)
        raise InputError(
            f"{frame.path}: line {frame.first_row_line + row}: atom type(s) "
            f"{', '.join(map(str, missing))} have no radius in --radius {_radius_text(radius)}; "
            f"the frame has types {', '.join(map(str, present))}: give --radius {suggest}")
    return values[k]


def _hint(columns: list[str], data: np.ndarray) -> str:
    """What to give when the contact columns are not known, from the file's own header."""
    whole = [c for k, c in enumerate(columns) if data.shape[0] and np.all(
        (data[:, k] == np.round(data[:, k])) & (data[:, k] >= 1))]
    ids = f" (whole numbers >= 1, ids?: {', '.join(whole)})" if whole else ""
    return (f"give --lammps-log log.lammps (its compute lines say what each column is) or "
            f"--columns id1=COLUMN,id2=COLUMN,fn=COLUMN[,ft=COLUMN] with the columns of this "
            f"file: {' '.join(columns)}{ids} (docs/import.md)")


def _contact_mapping(columns: list[str], given: dict[str, str] | None, frame: DumpFrame,
                     script=None):
    """Role -> column index for a contacts header: ``given``, else from the script's
    computes, else a preset of :data:`CONTACT_PRESETS`. Returns the indices, the mapping by
    name and where it came from."""
    where = f"{frame.path}: line {frame.first_row_line - 1}"
    origin = "given"
    if given is None and script is not None:
        from .lammps_log import contact_columns

        roles, meanings = contact_columns(script, columns)
        if "id1" in roles and "id2" in roles and (
                "fn" in roles or ("fnx" in roles and "fny" in roles)):
            given, origin = roles, meanings
        else:
            raise FormatError(
                f"{where}: {script.path} does not say which contact columns are the ids and "
                f"normal force (found {', '.join(f'{r}={c}' for r, c in roles.items()) or 'none'}"
                f"); {_hint(columns, frame.data)}")
    if given is None:
        for name, preset in CONTACT_PRESETS.items():
            required = {r: c for r, c in preset.items() if r not in _OPTIONAL}
            if all(c in columns for c in required.values()):
                given = {r: c for r, c in preset.items() if c in columns}
                origin = f"preset {name}"
                break
        else:
            raise FormatError(f"{where}: cannot tell which contact columns are the ids and "
                              f"forces ({' '.join(columns)}); {_hint(columns, frame.data)}")
    missing = [c for c in given.values() if c not in columns]
    if missing:
        raise FormatError(f"{where}: no column {missing[0]!r} in {' '.join(columns)}")
    if "id1" not in given or "id2" not in given:
        raise InputError("contact columns need id1 and id2")
    if "fn" not in given and not ("fnx" in given and "fny" in given):
        raise InputError("contact columns need fn, or fnx and fny (a normal-force vector)")
    return {role: columns.index(name) for role, name in given.items()}, given, origin


def _atom_mapping(frame: DumpFrame, radius=None) -> dict[str, int]:
    """Column indices of the atoms header; ``radius`` (``--radius``) stands in for a
    missing radius column and is refused when the file has one."""
    cols = frame.columns
    where = f"{frame.path}: line {frame.first_row_line - 1}"

    def pick(*names, required=True, hint="dump 'id type x y radius' at least"):
        for name in names:
            if name in cols:
                return cols.index(name)
        if required:
            raise FormatError(f"{where}: the atoms dump has no {' or '.join(names)} column "
                              f"({' '.join(cols)}); {hint}")
        return None

    scaled = "x" not in cols and "xu" not in cols and "xs" in cols and "ys" in cols
    if scaled:  # dump atom: fractions of the box
        if frame.box is None:
            raise FormatError(f"{where}: scaled coordinates xs ys but no ITEM: BOX BOUNDS")
        out = {"id": pick("id"), "x": pick("xs"), "y": pick("ys"), "scaled": True}
    else:
        out = {"id": pick("id"), "x": pick("x", "xu"), "y": pick("y", "yu"), "scaled": False}
    r = pick("radius", required=False)
    d = pick("diameter", required=False)
    t = pick("type", required=False)
    if r is None and d is None and radius is None:
        pick("radius", "diameter", hint="give the radii with --radius R (every atom) or "
             "--radius 1=R1,2=R2 (per type, in the dump's length unit), or dump 'id type x y "
             "radius'")
    if radius is not None and (r is not None or d is not None):
        raise InputError(f"{where}: the atoms dump has a {cols[r if r is not None else d]} "
                         f"column and --radius is given; the file's radii win: drop --radius")
    if isinstance(radius, dict) and t is None:
        raise InputError(f"{where}: --radius {_radius_text(radius)} is per atom type but the "
                         f"atoms dump has no type column ({' '.join(cols)}); give one radius, "
                         "--radius R")
    z = pick("z", "zu", required=False)
    z_scaled = z is None and out["scaled"] and "zs" in cols and frame.z_bounds is not None
    if z_scaled:
        z = cols.index("zs")
    out.update(radius=r, diameter=d, type=t, z=z, z_scaled=z_scaled,
               vx=pick("vx", required=False), vy=pick("vy", required=False),
               omegaz=pick("omegaz", required=False))
    return out


def iter_lammps_frames(atoms: Sequence[str], contacts: Sequence[str], *,
                       columns: dict[str, str] | None = None,
                       info: dict | None = None, script=None,
                       walls=None, radius=None) -> Iterator[RawFrame | str]:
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
    script : LammpsScript, optional
        The run's input script or log (:func:`.lammps_log.read_lammps_script`): the contact
        columns from its computes, and its ``fix wall/gran`` walls.
    walls : WallPlanes, optional
        Flat walls (``--walls``); default those of ``script``.
    radius : float or dict of int to float, optional
        The radius of every atom, or per atom type [source length] (:func:`parse_radius`),
        for a dump without a radius or diameter column (``dump atom``).
    """
    if radius is not None and info is not None:
        info["radii"] = {"from": "--radius", "radius": _radius_text(radius),
                         **({"by_type": {str(t): r for t, r in sorted(radius.items())}}
                            if isinstance(radius, dict) else {"all": float(radius)})}
    if walls is None and script is not None:
        from .lammps_log import wall_planes

        walls = wall_planes(script)
    warnings: list[str] = []
    atom_frames = _chain(list(atoms), "LAMMPS atoms dump (dump custom)", "ATOMS",
                         warnings.append)
    contact_frames = _chain(list(contacts), "LAMMPS contacts dump (dump local)", "ENTRIES",
                            warnings.append)
    amap = cmap = None
    for pair in _common_steps(atom_frames, contact_frames, warnings):
        fa, fc = pair
        pair.clear()  # (the generator keeps no frame while this one is converted)
        if amap is None or fa.columns != amap[0]:
            amap = (fa.columns, _atom_mapping(fa, radius), _wall_mapping(fa, walls, warnings))
            if info is not None and walls is not None:
                info["walls"] = {"sides": walls.sides, "from": walls.source,
                                 "contact_columns": {f: [fa.columns[k] for k in cols]
                                                     for f, (_, cols) in amap[2].items()}}
        if cmap is None or fc.columns != cmap[0]:
            idx, used, origin = _contact_mapping(fc.columns, columns, fc, script)
            cmap = (fc.columns, idx)
            if info is not None:
                info["atom_columns"] = fa.columns
                info["contact_columns"] = used
                info["contact_columns_from"] = origin
        a, am = fa.data, amap[1]
        if a.shape[0] == 0:
            warnings.append(f"{fa.path}: line {fa.line}: timestep {fa.step} has no atoms; "
                            "left out")
            yield from _drain(warnings)
            continue
        ids = as_ids(a[:, am["id"]], fa.path, fa.first_row_line)
        if am["radius"] is not None:
            radii = a[:, am["radius"]]
        elif am["diameter"] is not None:
            radii = 0.5 * a[:, am["diameter"]]
        else:
            radii = _given_radii(a, am, radius, fa)
        velocities = (a[:, [am["vx"], am["vy"]]] if am["vx"] is not None
                      and am["vy"] is not None else None)
        z_spread = (float(np.ptp(a[:, am["z"]])) if am["z"] is not None else math.nan)
        if am["z_scaled"]:
            z_spread *= float(fa.z_bounds[1] - fa.z_bounds[0])
        c, cm = fc.data, cmap[1]
        pairs = np.stack([as_ids(c[:, cm["id1"]], fc.path, fc.first_row_line),
                          as_ids(c[:, cm["id2"]], fc.path, fc.first_row_line)], axis=1)
        pos = a[:, [am["x"], am["y"]]]
        if am["scaled"]:
            lo = fa.box[[0, 2]]
            pos = lo + pos * (fa.box[[1, 3]] - lo)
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
        dist = c[:, cm["dist"]].copy() if "dist" in cm else None
        codes = "none"
        if amap[2]:
            wp, wfn, wft = _wall_rows(a, amap[2], ids, pos, walls)
            if wp.shape[0]:
                if np.any(pairs < 0):
                    k = int(np.argmax(np.any(pairs < 0, axis=1)))
                    raise FormatError(f"{fc.path}: line {fc.first_row_line + k}: a negative "
                                      "particle id")
                pairs = np.concatenate([pairs, wp])
                fn = np.concatenate([fn, wfn])
                ft = None if ft is None else np.concatenate([ft, wft])
                dist = None if dist is None else np.concatenate(
                    [dist, np.full(wfn.size, np.nan)])
                codes = "forcetopo"
        frame = RawFrame(
            step=fa.step, time=fa.time, ids=ids, positions=pos, radii=radii.copy(),
            types=(as_ids(a[:, am["type"]], fa.path, fa.first_row_line)
                   if am["type"] is not None else None),
            velocities=velocities,
            omega=a[:, am["omegaz"]].copy() if am["omegaz"] is not None else None,
            z_spread=z_spread, box=fa.box, pairs=pairs, fn=fn.copy(),
            ft=None if ft is None else ft.copy(),
            where=f"{fa.path}: line {fa.line}", contacts_path=fc.path,
            contacts_line=fc.first_row_line, units=fa.units or fc.units,
            wall_codes=codes, distances=dist,
            wall_planes=None if walls is None else np.asarray(walls.sides, dtype=float),
            periodic=fa.periodic,
        )
        del fa, fc, a, c, radii, fn, ft  # only the columns used stay while it is converted
        frames = [frame]
        del frame
        yield from _drain(warnings)
        yield frames.pop()
    yield from warnings


def _drain(warnings: list) -> Iterator[str]:
    while warnings:
        yield warnings.pop(0)


def _common_steps(atom_frames, contact_frames, warnings: list):
    """Lists ``[atoms frame, contacts frame]`` of the same timestep (each stream in
    increasing timesteps), which the caller empties; the frames of one dump whose timestep
    the other lacks are left out and reported."""
    only = {"atoms": [], "contacts": []}
    last = {"atoms": None, "contacts": None}

    def step_of(frame, name):
        if frame is not None:
            if last[name] is not None and frame.step <= last[name]:
                raise FormatError(f"{frame.path}: line {frame.line}: timestep {frame.step} "
                                  f"after {last[name]}; frames must be in increasing time "
                                  "order")
            last[name] = frame.step
        return frame

    fa = step_of(next(atom_frames, None), "atoms")
    fc = step_of(next(contact_frames, None), "contacts")
    pairs = 0
    while fa is not None and fc is not None:
        if fa.step < fc.step:
            only["atoms"].append((fa.path, fa.line, fa.step))
            fa = None
            fa = step_of(next(atom_frames, None), "atoms")
        elif fc.step < fa.step:
            only["contacts"].append((fc.path, fc.line, fc.step))
            fc = None
            fc = step_of(next(contact_frames, None), "contacts")
        else:
            pairs += 1
            pair = [fa, fc]
            fa = fc = None  # the caller empties the list: no frame is kept here
            yield pair
            del pair
            fa = step_of(next(atom_frames, None), "atoms")
            fc = step_of(next(contact_frames, None), "contacts")
    while fa is not None:  # the rest, for the record (and a truncation's warning)
        only["atoms"].append((fa.path, fa.line, fa.step))
        fa = step_of(next(atom_frames, None), "atoms")
    while fc is not None:
        only["contacts"].append((fc.path, fc.line, fc.step))
        fc = step_of(next(contact_frames, None), "contacts")
    if not pairs and (only["atoms"] or only["contacts"]):
        fa, fc = (only["atoms"] or [None])[0], (only["contacts"] or [None])[0]
        a = f"{fa[0]}: line {fa[1]}: timestep {fa[2]}" if fa else "no atoms frame"
        c = f"{fc[0]}: line {fc[1]}: timestep {fc[2]}" if fc else "no contacts frame"
        raise FormatError(f"{a}: no timestep is in both dumps (the contacts dump starts with "
                          f"{c}); the two dumps must share timesteps")
    for name, frames in only.items():
        if frames:
            other = "contacts" if name == "atoms" else "atoms"
            steps = ", ".join(str(f[2]) for f in frames[:5]) + (
                ", ..." if len(frames) > 5 else "")
            warnings.append(f"{frames[0][0]}: line {frames[0][1]}: {len(frames)} frame(s) "
                            f"of the {name} dump (timesteps {steps}) have no frame of the same "
                            f"timestep in the {other} dump; left out, the common timesteps "
                            "imported")
        frames.clear()


def _wall_mapping(frame: DumpFrame, walls, warnings: list) -> dict:
    """Fix ID -> (axis, column indices of in-contact, fx, fy) of the ``fix wall/gran``
    contact columns ``f_ID[1..3]`` in an atoms header; a fix without them is reported."""
    out = {}
    if walls is None:
        return out
    for fid, axis in walls.fixes.items():
        names = [f"f_{fid}[{k}]" for k in (1, 2, 3)]
        if all(n in frame.columns for n in names):
            out[fid] = (axis, [frame.columns.index(n) for n in names])
        else:
            note = (f"{frame.path}: line {frame.first_row_line - 1}: the atoms dump has no "
                    f"columns {' '.join(names)} (fix {fid} wall/gran ... contacts): the "
                    f"contacts with the {axis}plane walls are not imported")
            if note not in warnings:
                warnings.append(note)
    return out


def _wall_rows(a: np.ndarray, wmap: dict, ids: np.ndarray, pos: np.ndarray, walls):
    """Wall contacts from the per-atom ``fix wall/gran ... contacts`` columns: (id, code)
    pairs (codes -1..-4: left, right, bottom, top), signed normal and tangential force.

    The wall is the fix's plane nearer to the particle; the normal force is the component of
    the wall's force on the particle along the plane's inward normal (positive repulsive).
    """
    pairs, fns, fts = [], [], []
    for axis, (kflag, kx, ky) in wmap.values():
        on = a[:, kflag] != 0
        if not on.any():
            continue
        f = a[on][:, [kx, ky]]
        ax = 0 if axis == "x" else 1
        lo, hi = walls.sides[2 * ax], walls.sides[2 * ax + 1]
        c = pos[on, ax]
        if math.isnan(hi):
            upper = np.zeros(c.size, dtype=bool)
        elif math.isnan(lo):
            upper = np.ones(c.size, dtype=bool)
        else:
            upper = np.abs(c - hi) < np.abs(c - lo)
        side = 2 * ax + upper.astype(np.int64)
        pairs.append(np.stack([ids[on], -(side + 1)], axis=1))
        fns.append(np.where(upper, -f[:, ax], f[:, ax]))
        fts.append(np.abs(f[:, 1 - ax]))
    if not pairs:
        return np.empty((0, 2), dtype=np.int64), np.empty(0), np.empty(0)
    return np.concatenate(pairs), np.concatenate(fns), np.concatenate(fts)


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
                  command: str | None = None, progress=None, script=None,
                  walls=None, radius: float | dict[int, float] | str | None = None
                  ) -> ImportResult:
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
    script : str or Path, optional
        The run's LAMMPS log or input script (``--lammps-log``): the contact columns from its
        ``compute`` lines, walls from its ``fix wall/gran`` lines.
    walls : WallPlanes or str, optional
        Flat walls in ``fix wall/gran`` syntax (``--walls``, :func:`.lammps_log.parse_walls`);
        default those of ``script``.
    radius : float, dict of int to float, or str, optional
        ``--radius``: the radius of every atom, or per atom type (``{1: 0.5, 2: 0.7}`` or
        ``"1=0.5,2=0.7"``) [source length], for a dump without a radius or diameter column
        (``dump atom``: ``id type xs ys zs``); refused when the dump has one.

    Returns
    -------
    ImportResult

    Examples
    --------
    The repository's sample run (16 disks between walls of type-2 particles; from a
    checkout's root):

    >>> import pathlib, tempfile
    >>> from forcetopo.importers import ImportOptions, import_lammps
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "run.h5"
    >>> result = import_lammps("tests/data/lammps/atoms.dump.gz", "tests/data/lammps/contacts.dump",
    ...                        out, options=ImportOptions(wall_types=(2,)))
    >>> result.snapshots, result.n
    (2, 16)
    """
    atoms = [atoms] if isinstance(atoms, (str, bytes)) or hasattr(atoms, "__fspath__") \
        else list(atoms)
    contacts = [contacts] if isinstance(contacts, (str, bytes)) or \
        hasattr(contacts, "__fspath__") else list(contacts)
    if isinstance(walls, str):
        from .lammps_log import parse_walls

        walls = parse_walls(walls)
    if isinstance(radius, str):
        radius = parse_radius(radius)
    elif isinstance(radius, dict):
        radius = parse_radius(_radius_text(radius))  # the same checks as the option's
    elif radius is not None:
        radius = parse_radius(repr(float(radius)))
    info: dict = {}
    # missing or empty files: one error before anything is read; files in timestep order
    atoms = order_dump_files([str(p) for p in atoms], "LAMMPS atoms dump (dump custom)",
                             info, "atoms")
    contacts = order_dump_files([str(p) for p in contacts],
                                "LAMMPS contacts dump (dump local)", info, "contacts")
    files = [file_record(p, "atoms") for p in atoms] + \
            [file_record(p, "contacts") for p in contacts]
    script_obj = None
    if script is not None:
        from .lammps_log import read_lammps_script

        script_obj = read_lammps_script(str(script))
        files.append(file_record(str(script), "lammps log"))
    frames = iter_lammps_frames(atoms, contacts, columns=columns, info=info,
                                script=script_obj, walls=walls, radius=radius)
    return write_import(out, frames, options or ImportOptions(), source_format="lammps",
                        files=files, source=info, command=command or command_line(),
                        progress=progress)
