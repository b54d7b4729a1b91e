"""What a LAMMPS / LIGGGHTS input script (or the log that echoes it) says about its dumps.

``forcetopo import lammps --lammps-log log.lammps`` reads the commands that define the dumped
columns, so that ``c_ID[k]`` and ``f_ID[k]`` need not be named by hand (``docs/import.md``,
"Columns from the log"):

- ``compute ID GROUP property/local patom1 patom2 ...``: ``c_ID[k]`` is the ``k``-th
  attribute (``patom1`` / ``patom2``: the two particle ids);
- ``compute ID GROUP pair/local dist eng force fx fy fz pN ...``: ``force`` is the signed
  normal force (positive repulsive), ``fx fy fz`` its vector on the first particle, ``dist``
  the centre distance; for the granular pair styles (``gran/*``, ``granular``) ``p1 p2 p3``
  are the tangential force on the first particle and ``p4`` its magnitude;
- LIGGGHTS ``compute ID GROUP pair/gran/local KEYWORDS``: the keywords' values in
  LIGGGHTS's fixed order ``pos`` (6) ``vel`` (6) ``id`` (3: id1, id2, a periodic flag)
  ``force`` (3) ``force_normal`` (3) ``force_tangential`` (3) ``torque`` (3) ``history``
  (as many as the pair style keeps: the columns after it are not placed) ``contactArea``
  ``delta``;
- ``fix ID GROUP wall/gran ... xplane|yplane LO HI ... contacts``: flat walls, and the
  per-atom columns ``f_ID[1..4]`` (in contact, force x, y, z on the particle from the wall)
  that LAMMPS writes with the ``contacts`` keyword.

A compute with a single value is dumped as ``c_ID``. The last definition of an ID in the file
wins (``uncompute``/``unfix`` and redefinitions).
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field

from ..errors import InputError

__all__ = ["LammpsScript", "WallPlanes", "read_lammps_script", "contact_columns",
           "parse_walls"]

_GRAN_PAIR = re.compile(r"^(gran/|granular)")
#: LIGGGHTS pair/gran/local keywords in the order their values are written, and how many.
_LIGGGHTS_ORDER = (("pos", 6), ("vel", 6), ("id", 3), ("force", 3), ("force_normal", 3),
                   ("force_tangential", 3), ("torque", 3), ("history", None),
                   ("contactArea", 1), ("delta", 1))
_LIGGGHTS_NAMES = {
    "pos": ("x1", "y1", "z1", "x2", "y2", "z2"),
    "vel": ("vx1", "vy1", "vz1", "vx2", "vy2", "vz2"),
    "id": ("id1", "id2", "periodic"),
    "force": ("fx", "fy", "fz"),
    "force_normal": ("fnx", "fny", "fnz"),
    "force_tangential": ("ftx", "fty", "ftz"),
    "torque": ("tx", "ty", "tz"),
    "contactArea": ("area",), "delta": ("delta",),
}


@dataclass
class Command:
    """One command of the script: its words and the line it starts on."""

    words: list[str]
    line: int


@dataclass
class LammpsScript:
    """The commands of a LAMMPS input script or log that matter to the import.

    Attributes
    ----------
    path : str
    computes, fixes : dict
        ID -> :class:`Command` (the last definition).
    pair_style : Command or None
    """

    path: str
    computes: dict = field(default_factory=dict)
    fixes: dict = field(default_factory=dict)
    pair_style: Command | None = None

    def where(self, cmd: Command) -> str:
        return f"{self.path}: line {cmd.line}"


@dataclass
class WallPlanes:
    """Flat walls (``fix wall/gran ... xplane/yplane``) in the source's length unit.

    Attributes
    ----------
    sides : list of float
        Left, right, bottom, top wall lines (NaN where there is no wall).
    fixes : dict
        Fix ID -> ``"x"`` or ``"y"``: the fixes whose per-atom ``f_ID[1..4]`` contact columns
        may be in the atoms dump.
    source : str
        Where they came from (a log line, or ``--walls``).
    """

    sides: list[float]
    fixes: dict[str, str]
    source: str


def read_lammps_script(path: str) -> LammpsScript:
    """The ``compute``, ``fix`` and ``pair_style`` commands of a LAMMPS input or log file.

    Lines ending in ``&`` go on on the next; ``#`` starts a comment; the log's other output
    (thermo tables, messages) is skipped because it does not start with those words.
    """
    if not os.path.isfile(path):
        raise InputError(f"{path}: no such file; give the LAMMPS log (log.lammps) or input "
                         "script of the run")
    with open(path, "rb") as fh:
        text = fh.read().decode("latin-1")
    script = LammpsScript(str(path))
    pending, start = "", 0
    for number, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].rstrip()
        if not pending:
            start = number
        if line.endswith("&"):
            pending += line[:-1] + " "
            continue
        words = (pending + line).split()
        pending = ""
        if len(words) < 2:
            continue
        cmd = Command(words, start)
        if words[0] == "compute" and len(words) >= 4:
            script.computes[words[1]] = cmd
        elif words[0] == "uncompute":
            script.computes.pop(words[1], None)
        elif words[0] == "fix" and len(words) >= 4:
            script.fixes[words[1]] = cmd
        elif words[0] == "unfix":
            script.fixes.pop(words[1], None)
        elif words[0] == "pair_style":
            script.pair_style = cmd
    return script


def _values(script: LammpsScript, cid: str) -> list[str] | None:
    """The names of compute ``cid``'s columns, in order (None if unknown)."""
    cmd = script.computes.get(cid)
    if cmd is None:
        return None
    style, args = cmd.words[3], cmd.words[4:]
    if style == "property/local":
        out = []
        for a in args:
            if a in ("cutoff",):
                break
            out.append({"patom1": "id1", "patom2": "id2"}.get(a, a))
        return out
    if style == "pair/local":
        gran = script.pair_style is not None and len(script.pair_style.words) > 1 and \
            bool(_GRAN_PAIR.match(script.pair_style.words[1]))
        names = {"force": "fn", "fx": "fnx", "fy": "fny", "fz": "fnz", "dist": "dist"}
        if gran:
            names.update(p1="ftx", p2="fty", p3="ftz", p4="ft")
        out = []
        for a in args:
            if a == "cutoff":
                break
            out.append(names.get(a, a))
        return out
    if style in ("pair/gran/local",):
        keys = set(args)
        out = []
        for key, count in _LIGGGHTS_ORDER:
            if key not in keys:
                continue
            if count is None:  # history: its length depends on the pair style
                out.append(None)
                break
            out.extend(_LIGGGHTS_NAMES[key])
        return out
    return None


def contact_columns(script: LammpsScript, header: list[str]) -> tuple[dict[str, str], dict]:
    """Role -> column of a ``dump local`` header, from the computes of ``script``.

    Returns the roles found (``id1``, ``id2``, ``fn`` or ``fnx, fny[, fnz]``, ``ft`` or
    ``ftx, fty[, ftz]``, and ``dist``) and, for provenance, column -> ``"PATH: line L:
    meaning"``. ``fn`` is preferred to the vector, ``ft`` to its components.
    """
    found: dict[str, str] = {}
    where: dict[str, str] = {}
    for name in header:
        m = re.fullmatch(r"c_([^\[\]]+)(?:\[(\d+)\])?", name)
        if not m:
            continue
        values = _values(script, m.group(1))
        if values is None:
            continue
        k = int(m.group(2)) if m.group(2) else 1
        if not 1 <= k <= len(values) or values[k - 1] is None:
            continue
        role = values[k - 1]
        found.setdefault(role, name)
        where[name] = f"{script.where(script.computes[m.group(1)])}: {role}"
    roles = {r: c for r, c in found.items()
             if r in ("id1", "id2", "fn", "fnx", "fny", "fnz", "ft", "ftx", "fty", "ftz",
                      "dist")}
    if "fn" in roles:
        for r in ("fnx", "fny", "fnz"):
            roles.pop(r, None)
    if "ft" in roles:
        for r in ("ftx", "fty", "ftz"):
            roles.pop(r, None)
    return roles, where


def _plane_value(text: str, what: str) -> float:
    if text == "NULL":
        return math.nan
    try:
        v = float(text)
    except ValueError:
        raise InputError(f"{what}: wall position {text!r} is not a number (a variable or a "
                         "moving wall); give --walls with the walls' positions") from None
    if not math.isfinite(v):
        raise InputError(f"{what}: wall position {text!r} is not finite")
    return v


def _planes_from_words(words: list[str], what: str) -> tuple[str, float, float] | None:
    for k, w in enumerate(words):
        if w in ("xplane", "yplane"):
            if len(words) < k + 3:
                raise InputError(f"{what}: {w} needs LO and HI (NULL for no wall)")
            return w[0], _plane_value(words[k + 1], what), _plane_value(words[k + 2], what)
        if w in ("zplane", "zcylinder", "region", "mesh", "primitive"):
            return None
    return None


def wall_planes(script: LammpsScript) -> WallPlanes | None:
    """The flat walls of the script's ``fix wall/gran`` commands (None if it has none)."""
    sides = [math.nan] * 4
    fixes: dict[str, str] = {}
    lines = []
    for fid, cmd in script.fixes.items():
        if cmd.words[3] != "wall/gran":
            continue
        found = _planes_from_words(cmd.words[4:], script.where(cmd))
        if found is None:
            continue
        axis, lo, hi = found
        base = 0 if axis == "x" else 2
        sides[base], sides[base + 1] = lo, hi
        fixes[fid] = axis
        lines.append(str(cmd.line))
    if not fixes:
        return None
    return WallPlanes(sides, fixes, f"{script.path}: line {', '.join(lines)}")


def parse_walls(spec: str) -> WallPlanes:
    """``--walls``: flat walls in LAMMPS's ``fix wall/gran`` syntax, ``[ID] xplane LO HI``
    and/or ``[ID] yplane LO HI`` separated by commas (``NULL`` for no wall); with ``ID`` the
    atoms dump's ``f_ID[1..4]`` columns are that fix's wall contacts.

    Examples
    --------
    >>> parse_walls("xwalls xplane 0 100, ywalls yplane 0 NULL").sides
    [0.0, 100.0, 0.0, nan]
    """
    sides = [math.nan] * 4
    fixes: dict[str, str] = {}
    for part in (p.strip() for p in spec.split(",")):
        if not part:
            continue
        words = part.split()
        fid = None
        if words and words[0] not in ("xplane", "yplane"):
            fid, words = words[0], words[1:]
        if len(words) != 3 or words[0] not in ("xplane", "yplane"):
            raise InputError(f"--walls {spec!r}: expected '[ID] xplane LO HI' or '[ID] yplane "
                             "LO HI' (NULL for no wall) separated by commas")
        axis, lo, hi = _planes_from_words(words, f"--walls {spec!r}")
        base = 0 if axis == "x" else 2
        sides[base], sides[base + 1] = lo, hi
        if fid is not None:
            fixes[fid] = axis
    return WallPlanes(sides, fixes, "--walls")
