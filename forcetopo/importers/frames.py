"""From the frames of another simulator to forcetopo snapshots, and into a run file.

Every reader (:mod:`.lammps`, :mod:`.mercurydpm`, :mod:`.table`) yields :class:`RawFrame`
objects in the source's own units, one at a time; :func:`write_import` turns them into
:class:`forcetopo.io.Snapshot` objects (walls, box, packing fraction, units, exposure
averaging, one row per contact) and streams them into a run file that appears only when
complete. At most the frame being converted and the running sums of one averaging window are
held in memory. The rules are those of ``docs/import.md``.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from datetime import datetime, timezone
from typing import Any, Iterable, Sequence

import numpy as np

from .. import defaults
from ..errors import FormatError, InputError
from ..io.snapshot import Snapshot
from ._text import num

__all__ = ["RawFrame", "ImportOptions", "ImportResult", "write_import", "BOX_RULES",
           "FRICTIONS", "frame_selection"]

#: How the box (the region between the walls' inner lines) is found: from the file
#: (LAMMPS box bounds, MercuryDPM domain), from the wall particles' inner edges, from the bulk
#: disks' outer edges, or ``auto`` (walls if there are wall particles, else the file's box,
#: else the particles').
BOX_RULES = defaults.BOX_RULES
FRICTIONS = defaults.FRICTIONS
_SIDE_NAMES = ("left", "right", "bottom", "top")


@dataclass
class RawFrame:
    """One frame as read from another simulator's files, in its units.

    Attributes
    ----------
    step : int
        Time step of the frame.
    time : float
        Simulation time [source units] (NaN if the files do not say).
    ids : (P,) ndarray of int64
        Particle ids, any order, unique.
    positions : (P, 2) ndarray of float64
        Centres x, y [source length].
    radii : (P,) ndarray of float64
        [source length].
    types : (P,) ndarray of int64 or None
        Particle types (LAMMPS), for ``wall_types``.
    velocities : (P, 2) ndarray or None
        [source length / source time].
    omega : (P,) ndarray or None
        Angular velocity about z, counter-clockwise positive [1 / source time].
    z_spread : float
        ``max(z) - min(z)`` of the centres [source length]; NaN without a z column.
    box : (4,) ndarray or None
        ``xlo, xhi, ylo, yhi`` from the file [source length].
    pairs : (M, 2) ndarray of int64
        Contacts as particle ids; a negative second entry is a wall (``wall_codes``).
    fn : (M,) ndarray of float64
        Signed normal force, positive repulsive [source force].
    ft : (M,) ndarray of float64 or None
        Magnitude of the tangential force.
    contact_points : (M, 2) ndarray or None
        Where the contact is (MercuryDPM), to tell which wall a wall contact touches.
    wall_codes : {"none", "forcetopo", "geometric"}
        Meaning of negative partners: none allowed; -1..-4 are left, right, bottom, top (and
        other negative numbers are placed geometrically); or any negative number is a wall
        whose side is the box side nearest to the contact.
    where : str
        ``"FILE: line L"`` of the frame's start, for messages.
    contacts_path : str
        File of the contact rows; ``contacts_line`` is the line of row 0.
    units : str or None
        The source's unit system if the file says (LAMMPS ``ITEM: UNITS``).
    pairs_twice : bool
        Every pair is listed twice by design (MercuryDPM: ``i, j`` and ``j, i``), so repeated
        pairs with equal forces are not reported.
    distances : (M,) ndarray or None
        Centre distance of each contact row as the source wrote it (LAMMPS ``pair/local
        dist``), checked against the positions; NaN where not known.
    wall_planes : (4,) ndarray or None
        Flat walls' lines (left, right, bottom, top; NaN where none) [source length]: LAMMPS
        ``fix wall/gran xplane/yplane``.
    periodic : (bool, bool)
        Whether the file's box is periodic in x and y (LAMMPS ``pp`` box bounds); a box
        periodic in both is imported as periodic (``docs/import.md``).
    """

    step: int
    time: float
    ids: np.ndarray
    positions: np.ndarray
    radii: np.ndarray
    pairs: np.ndarray
    fn: np.ndarray
    where: str
    contacts_path: str
    contacts_line: int
    types: np.ndarray | None = None
    velocities: np.ndarray | None = None
    omega: np.ndarray | None = None
    z_spread: float = math.nan
    box: np.ndarray | None = None
    ft: np.ndarray | None = None
    contact_points: np.ndarray | None = None
    wall_codes: str = "none"
    units: str | None = None
    pairs_twice: bool = False
    distances: np.ndarray | None = None
    wall_planes: np.ndarray | None = None
    periodic: tuple = (False, False)


@dataclass
class ImportOptions:
    """How to turn foreign frames into a forcetopo run (``docs/import.md``).

    Attributes
    ----------
    wall_types : tuple of int
        Particle types that are wall particles (LAMMPS ``type``).
    wall_ids : tuple of (int, int)
        Inclusive id ranges of wall particles.
    box : str or (4,) tuple
        A rule of :data:`BOX_RULES` for every side, or one entry per side ``(xlo, xhi, ylo,
        yhi)``, each a number [source length] or a rule (``("walls", "walls", "walls",
        "particles")``: an open top): the region between the walls' inner lines.
    rho : sequence of float, optional
        The packing fraction of every snapshot written, instead of the one from the box.
    length_scale : float, optional
        Source length of one forcetopo length unit; default the mean bulk diameter of the
        first frame (so lengths come out in d_ave, as in ``docs/model.md``).
    force_scale : float, optional
        Source force of one forcetopo force unit; default the mean ``|F_n|`` over the
        contacts of the first frame that has any.
    time_scale : float
        Source time of one forcetopo time unit (default 1: times stay in source units).
    dt : float, optional
        Source time step, for ``time = step * dt`` when the files carry no time.
    average : int
        Frames averaged into one snapshot's ``force`` (the exposure): consecutive blocks of
        ``average`` frames, the snapshot at the block's last frame; 1 = instantaneous.
    friction : {"static", "kinetic"}
        The source's friction model, for the rattler rule of the measures.
    frames : str, optional
        The frames to import, counted from 0 in file order (:func:`frame_selection`):
        ``"0:10"``, ``"::5"``, ``"3,7,last"``; default all.
    z_tolerance : float
        Largest spread of z allowed, in mean diameters; more is 3D data and refused.
    mu : float
        The source's friction coefficient, for the check ``|ft| <= mu |fn|`` (a warning
        when more than :data:`forcetopo.defaults.COULOMB_FRACTION` of the rows exceed it).
    """

    wall_types: tuple[int, ...] = ()
    wall_ids: tuple[tuple[int, int], ...] = ()
    box: str | tuple[float, float, float, float] = defaults.BOX_RULE
    rho: Sequence[float] | None = None
    length_scale: float | None = None
    force_scale: float | None = None
    time_scale: float = defaults.TIME_SCALE
    dt: float | None = None
    average: int = defaults.AVERAGE
    friction: str = defaults.FRICTION
    z_tolerance: float = defaults.Z_TOLERANCE
    mu: float = defaults.COULOMB_MU
    frames: str | None = None

    def check(self) -> None:
        """Raise InputError naming the first bad option."""
        if isinstance(self.box, str):
            if self.box not in BOX_RULES:
                raise InputError(f"box must be one of {', '.join(BOX_RULES)} or "
                                 f"X0,X1,Y0,Y1, got {self.box!r}")
        else:
            b = tuple(self.box)
            ok = len(b) == 4 and all(
                (isinstance(v, str) and v in BOX_RULES) or (
                    not isinstance(v, str) and math.isfinite(float(v))) for v in b)
            if ok:
                for lo, hi in ((b[0], b[1]), (b[2], b[3])):
                    if not isinstance(lo, str) and not isinstance(hi, str) and \
                            not float(lo) < float(hi):
                        ok = False
            if not ok:
                raise InputError(f"box must be X0,X1,Y0,Y1 with X0 < X1 and Y0 < Y1, each a "
                                 f"number or one of {', '.join(BOX_RULES)}; got "
                                 f"{list(self.box)}")
        for name in ("length_scale", "force_scale", "dt"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v > 0):
                raise InputError(f"{name.replace('_', '-')} must be a number > 0, got {v}")
        if not (math.isfinite(self.time_scale) and self.time_scale > 0):
            raise InputError(f"time-scale must be a number > 0, got {self.time_scale}")
        if isinstance(self.average, bool) or int(self.average) != self.average or \
                self.average < 1:
            raise InputError(f"average must be a whole number of frames >= 1, got "
                             f"{self.average}")
        if self.friction not in FRICTIONS:
            raise InputError(f"friction must be 'static' or 'kinetic', got {self.friction!r}")
        frame_selection(self.frames)
        if not (math.isfinite(self.mu) and self.mu > 0):
            raise InputError(f"mu must be a number > 0, got {self.mu}")
        if not (self.z_tolerance >= 0):
            raise InputError(f"z-tolerance must be >= 0, got {self.z_tolerance}")
        if self.rho is not None:
            r = np.asarray(self.rho, dtype=float)
            if r.ndim != 1 or not np.all(np.isfinite(r) & (r > 0)):
                raise InputError("rho must be a list of packing fractions > 0, one per "
                                 "snapshot")


@dataclass
class ImportResult:
    """What :func:`write_import` wrote.

    Attributes
    ----------
    path : str
    snapshots : int
    frames : int
        Frames read (``snapshots * average`` unless frames were left over).
    n : int
        Bulk disks.
    provenance : dict
        The record stored in the file.
    warnings : list of str
    """

    path: str
    snapshots: int
    frames: int
    n: int
    provenance: dict
    warnings: list[str] = field(default_factory=list)


_LAST = object()


def frame_selection(spec: str | None):
    """``--frames``: a predicate on frame indices (from 0, in file order), or None for all.

    ``spec`` is a comma list of indices ``K``, slices ``A:B[:S]`` (``B`` excluded, either end
    may be left out) and ``last`` (the file's last frame).

    Examples
    --------
    >>> keep = frame_selection("0:4:2,7")
    >>> [k for k in range(10) if keep(k)]
    [0, 2, 7]
    """
    if spec is None or str(spec).strip() in ("", "all"):
        return None
    parts = []
    for part in (p.strip() for p in str(spec).split(",")):
        if part == "last":
            continue
        try:
            if ":" in part:
                fields = part.split(":")
                if len(fields) > 3:
                    raise ValueError
                a, b, *rest = fields
                step = int(rest[0]) if rest and rest[0] else 1
                lo = int(a) if a else 0
                hi = int(b) if b else None
                if lo < 0 or (hi is not None and hi < 0) or step < 1:
                    raise ValueError
                parts.append((lo, hi, step))
            else:
                k = int(part)
                if k < 0:
                    raise ValueError
                parts.append((k, k + 1, 1))
        except ValueError:
            raise InputError(f"--frames {spec!r}: expected frame indices K >= 0, slices "
                             "A:B[:S] or 'last' separated by commas") from None

    def keep(k: int) -> bool:
        return any(k >= lo and (hi is None or k < hi) and (k - lo) % step == 0
                   for lo, hi, step in parts)

    keep.last = "last" in [p.strip() for p in str(spec).split(",")]
    return keep


def _with_last(frames, selection):
    """The frames, then a marker for the held last frame when ``selection`` asks for it."""
    yield from frames
    if selection is not None and getattr(selection, "last", False):
        yield _LAST


def _ranges_mask(ids: np.ndarray, ranges) -> np.ndarray:
    mask = np.zeros(ids.shape, dtype=bool)
    for lo, hi in ranges:
        mask |= (ids >= lo) & (ids <= hi)
    return mask


def nearest_side(points: np.ndarray, box: np.ndarray) -> np.ndarray:
    """Index 0..3 (left, right, bottom, top) of the box line nearest to each point."""
    x0, x1, y0, y1 = box
    d = np.abs(np.stack([points[:, 0] - x0, points[:, 0] - x1,
                         points[:, 1] - y0, points[:, 1] - y1], axis=1))
    return np.argmin(d, axis=1)


def _outside_sides(wall_pos: np.ndarray, bulk_pos: np.ndarray,
                   bulk_rad: np.ndarray) -> np.ndarray:
    """Side 0..3 (left, right, bottom, top) of each wall particle, by where it lies outside
    the bulk disks' bounding box: beyond it in x only (left/right) or in y only
    (bottom/top); -1 for particles beyond it in both (corners) or in neither."""
    lo_x = np.min(bulk_pos[:, 0] - bulk_rad)
    hi_x = np.max(bulk_pos[:, 0] + bulk_rad)
    lo_y = np.min(bulk_pos[:, 1] - bulk_rad)
    hi_y = np.max(bulk_pos[:, 1] + bulk_rad)
    x, y = wall_pos[:, 0], wall_pos[:, 1]
    out_x = np.where(x < lo_x, 0, np.where(x > hi_x, 1, -1))
    out_y = np.where(y < lo_y, 2, np.where(y > hi_y, 3, -1))
    return np.where((out_x >= 0) & (out_y < 0), out_x,
                    np.where((out_y >= 0) & (out_x < 0), out_y, -1))


class _Converter:
    """Turns raw frames into per-frame arrays in forcetopo units (stateful: the particle
    set, wall mask and scales are fixed by the first frame)."""

    def __init__(self, options: ImportOptions):
        self.opt = options
        self.sorted_ids = None
        self.length_scale = options.length_scale
        self.force_scale = options.force_scale
        self.box_rule = None
        self.has_velocities = None
        self.units = None
        self.notes: list[str] = []  # said once, in the import's warnings
        self.changes: list[tuple[int, int, int]] = []  # (step, N before, N after)
        self.repeated = 0  # contact rows repeating a pair with the same force
        self.coulomb = [0, 0]  # rows with |ft| > mu |fn|, rows checked
        self.edges: dict[int, list] = {}  # side -> [disk-frames, largest overlap, first at]
        self.periodic = False
        self._last_order: tuple[np.ndarray, np.ndarray] | None = None  # (ids, their order)

    def order(self, ids: np.ndarray) -> np.ndarray:
        """The stable sort order of a frame's ``ids``: that of the frame before when its ids
        came in the same order (a dump written by one process, or sorted), else sorted anew."""
        last = self._last_order
        if last is not None and last[0].shape == ids.shape and np.array_equal(last[0], ids):
            return last[1]
        order = np.argsort(ids, kind="stable")
        self._last_order = (ids.copy(), order)  # a copy: a reader may reuse its arrays
        return order

    def warnings(self) -> list[str]:
        """What the checks found over all frames (``docs/import.md``, "Checks")."""
        out = list(self.notes)
        if self.changes:
            step, before, after = self.changes[0]
            sizes = [c[2] for c in self.changes]
            out.append(f"the particle set changes {len(self.changes)} time(s) (first at "
                       f"timestep {step}: N {before} to {after}; N from {min(sizes + [before])}"
                       f" to {max(sizes + [before])}): the snapshots have different N "
                       "(docs/file-format.md)")
        if self.repeated:
            out.append(f"{self.repeated} contact row(s) repeat a pair already listed with the "
                       "same force (LAMMPS with newton off lists some pairs twice); each pair "
                       "was kept once")
        bad, rows = self.coulomb
        if rows and bad > defaults.COULOMB_FRACTION * rows:
            out.append(f"|ft| > mu |fn| (mu = {self.opt.mu:g}) on {bad} of {rows} contact rows "
                       f"({100 * bad / rows:.0f} %): are the fn and ft columns swapped? (give "
                       "--mu when the source's friction coefficient is larger)")
        for side in sorted(self.edges):
            count, worst, where = self.edges[side]
            out.append(f"{count} disk(s) reach past the {_SIDE_NAMES[side]} box side (by up to "
                       f"{worst:.3g} mean diameters, first at {where}) with no wall contact "
                       "there: walls the import does not see (LAMMPS fix wall/gran: give "
                       "--lammps-log or --walls) or a box that is too small")
        return out

    # -- first frame
    def _first(self, raw: RawFrame) -> None:
        order = self.order(raw.ids)
        wall = self._particles(raw, order, first=True)
        ids = self.sorted_ids
        radii = raw.radii[order][~wall]
        if self.length_scale is None:
            self.length_scale = float(np.mean(2.0 * radii))
        if not (self.length_scale > 0):
            raise FormatError(f"{raw.where}: the particles' mean diameter is "
                              f"{self.length_scale}; radii must be > 0")
        del ids
        self._side_rules(raw, raw.positions[order], wall)
        self._periodicity(raw)
        self.has_velocities = raw.velocities is not None
        self.has_omega = raw.omega is not None
        self.has_ft = raw.ft is not None
        self.units = raw.units

    def _particles(self, raw: RawFrame, order: np.ndarray, first: bool) -> np.ndarray:
        """Set the particle set of a frame (sorted ids, wall mask, bulk index, N); the wall
        types and ids are checked against the first frame's particles."""
        opt = self.opt
        ids = raw.ids[order]
        if ids.size and np.any(ids[1:] == ids[:-1]):
            dup = int(ids[1:][ids[1:] == ids[:-1]][0])
            raise FormatError(f"{raw.where}: particle id {dup} appears twice in the frame")
        self.sorted_ids = ids
        wall = np.zeros(ids.shape, dtype=bool)
        if opt.wall_types:
            if raw.types is None:
                raise InputError(f"{raw.where}: wall types were given but the file has no "
                                 "'type' column; give wall ids instead")
            present = np.unique(raw.types)
            absent = [t for t in opt.wall_types if t not in present]
            if absent and first:
                shown = ", ".join(str(int(t)) for t in present[:20]) + (
                    ", ..." if present.size > 20 else "")
                raise InputError(f"{raw.where}: wall type {absent[0]} is not a particle type "
                                 f"of the file (types present: {shown}); give --wall-types "
                                 "from those")
            wall |= np.isin(raw.types[order], np.asarray(opt.wall_types, dtype=np.int64))
        if opt.wall_ids:
            for lo, hi in opt.wall_ids:
                if first and not _ranges_mask(ids, [(lo, hi)]).any():
                    span = f"{lo}-{hi}" if hi != lo else f"{lo}"
                    raise InputError(f"{raw.where}: no particle has a wall id {span} (ids "
                                     f"present: {int(ids[0])} to {int(ids[-1])}); check "
                                     "--wall-ids")
            wall |= _ranges_mask(ids, opt.wall_ids)
        self.wall = wall
        self.n = int(np.count_nonzero(~wall))
        if self.n == 0:
            raise InputError(f"{raw.where}: every particle is a wall particle; check the wall "
                             "types or ids")
        # particle index (sorted order) -> bulk index, or -1 for wall particles
        self.bulk_index = np.full(ids.shape, -1, dtype=np.int64)
        self.bulk_index[~wall] = np.arange(self.n)
        return wall

    # -- every frame
    def convert(self, raw: RawFrame) -> dict[str, Any]:
        if self.sorted_ids is None:
            self._first(raw)
        if raw.ids.size == 0:
            raise FormatError(f"{raw.where}: empty frame (no particles) at timestep "
                              f"{raw.step}")
        order = self.order(raw.ids)
        ids = raw.ids[order]
        if ids.shape != self.sorted_ids.shape or not np.array_equal(ids, self.sorted_ids):
            if self.opt.average > 1:
                raise InputError(f"{raw.where}: timestep {raw.step} has other particles than "
                                 f"the frame before ({ids.size} against "
                                 f"{self.sorted_ids.size}); per-disk forces cannot be "
                                 "averaged over frames of different particles: import with "
                                 "--average 1")
            before = self.n
            self._particles(raw, order, first=False)
            ids = self.sorted_ids
            if self.n == 0:
                raise InputError(f"{raw.where}: every particle is a wall particle at "
                                 f"timestep {raw.step}")
            self.changes.append((int(raw.step), before, self.n))
        opt = self.opt
        L = self.length_scale
        if math.isfinite(raw.z_spread) and raw.z_spread > opt.z_tolerance * L:
            raise InputError(f"{raw.where}: the particles' z spans {raw.z_spread / L:.3g} mean "
                             f"diameters (z tolerance {opt.z_tolerance:g}): 3D data; forcetopo "
                             "analyses 2D packings (LAMMPS: dimension 2 and fix enforce2d)")
        pos = raw.positions[order]
        rad = raw.radii[order]
        if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(rad))):
            raise FormatError(f"{raw.where}: non-finite positions or radii at timestep "
                              f"{raw.step}")
        bulk = ~self.wall
        if (tuple(bool(v) for v in raw.periodic) == (True, True)) != self.periodic:
            raise FormatError(f"{raw.where}: timestep {raw.step} is "
                              f"{'' if self.periodic else 'not '}periodic in x and y unlike "
                              "the first frame; frames must share the box's periodicity")
        if np.any(rad[bulk] <= 0):
            k = int(np.flatnonzero(rad[bulk] <= 0)[0])
            raise InputError(f"{raw.where}: disk radius {rad[bulk][k]:g} at timestep "
                             f"{raw.step} (row {k} of the bulk disks); radii must be > 0: "
                             "check the radius column")
        box = self._box(raw, pos, rad)
        if self.periodic:  # every centre inside the cell [x0, x1) x [y0, y1)
            pos = pos.copy()
            for axis in range(2):
                lo, length = box[2 * axis], box[2 * axis + 1] - box[2 * axis]
                if not length > 0:
                    raise FormatError(f"{raw.where}: the periodic box {box.tolist()} has no "
                                      "area")
                pos[:, axis] = lo + np.mod(pos[:, axis] - lo, length)
        contacts, fn_k, ft_k, force = self._contacts(raw, ids, pos, rad, box)
        self._edge_check(raw, pos, rad, box, contacts)
        if self.force_scale is None and np.any(fn_k != 0):  # the first frame with contacts
            self.force_scale = float(np.mean(np.abs(fn_k[fn_k != 0])))
        n = self.n
        vel = (np.zeros((n, 2)) if raw.velocities is None
               else raw.velocities[order][bulk] * (opt.time_scale / L))
        omg = (np.zeros(n) if raw.omega is None else raw.omega[order][bulk] * opt.time_scale)
        if ft_k is None:
            ft_k = np.full(fn_k.size, np.nan)
        rb = rad[bulk]
        inner = box / L
        area = (inner[1] - inner[0]) * (inner[3] - inner[2])
        if self.periodic:  # no walls: the cell is the box
            walls = np.full(4, np.nan)
        else:
            walls = inner + np.array([-0.5, 0.5, -0.5, 0.5])
        time = raw.time
        if not math.isfinite(time) and opt.dt is not None:
            time = raw.step * opt.dt
        return {
            "step": int(raw.step), "time": time / opt.time_scale,
            "positions": pos[bulk] / L, "radii": rb / L, "velocities": vel,
            "angular_velocities": omg, "force_raw": force, "contacts": contacts,
            "fn_raw": fn_k, "ft_raw": ft_k,
            "wall_positions": walls, "periodic": (self.periodic, self.periodic),
            "box": inner if self.periodic else np.full(4, np.nan),
            "rho": float(np.sum(np.pi * (rb / L) ** 2) / area), "where": raw.where,
        }

    def _side_rules(self, raw: RawFrame, pos: np.ndarray, wall: np.ndarray) -> None:
        """Each box side's rule: a number, ``file``, ``particles``, ``walls`` (the wall
        particles' inner edge) or ``planes`` (a flat wall's line); ``auto`` resolved."""
        opt = self.opt
        rules = [opt.box] * 4 if isinstance(opt.box, str) else list(opt.box)
        planes = (np.full(4, np.nan) if raw.wall_planes is None
                  else np.asarray(raw.wall_planes, dtype=float))
        has_wp = np.zeros(4, dtype=bool)
        if wall.any():
            rad = raw.radii[self.order(raw.ids)]
            sides = _outside_sides(pos[wall], pos[~wall], rad[~wall])
            has_wp[np.unique(sides[sides >= 0])] = True
        self.closed = bool(has_wp.all())
        walled = has_wp | np.isfinite(planes)
        resolved: list = []
        for s, rule in enumerate(rules):
            if rule == "auto":
                if walled.any():
                    rule = "walls" if walled[s] else "particles"
                    if not walled[s]:
                        self.notes.append(f"the {_SIDE_NAMES[s]} side has no wall: its box "
                                          "line is the bulk disks' outer edge (--box to choose)")
                else:
                    rule = "file" if raw.box is not None else "particles"
            if rule == "walls":
                if has_wp[s]:
                    rule = "walls"
                elif np.isfinite(planes[s]):
                    rule = "planes"
                else:
                    what = "no wall particle" if wall.any() else "no wall particle or flat wall"
                    raise InputError(
                        f"{raw.where}: {what} on the {_SIDE_NAMES[s]} side, so the box cannot "
                        "be found from the walls there; give that side another rule, e.g. "
                        "--box walls,walls,walls,particles for an open top")
            if rule == "file" and raw.box is None:
                raise InputError(f"{raw.where}: the file gives no box; use box 'particles', "
                                 "'walls' or X0,X1,Y0,Y1")
            resolved.append(rule if isinstance(rule, str) else float(rule))
        self.sides = resolved
        self.planes = planes
        named = [r if isinstance(r, str) else "given" for r in resolved]
        named = ["walls" if r == "planes" else r for r in named]
        self.box_rule = named[0] if len(set(named)) == 1 else "per side"
        self.edge_sides = np.array([r in ("file", "planes") or not isinstance(r, str)
                                    for r in resolved])

    def separation(self, raw: RawFrame, pos: np.ndarray, a: np.ndarray,
                   b: np.ndarray) -> np.ndarray:
        """Centre-to-centre vectors ``pos[a] - pos[b]`` [source length] of particle indices
        (sorted order): the one place that would take the minimum image of a periodic
        box."""
        sep = pos[a] - pos[b]
        if self.periodic:
            span = np.asarray(self.periodic_span(raw))
            sep -= span * np.round(sep / span)
        return sep

    def _periodicity(self, raw: RawFrame) -> None:
        """A box periodic in x and y (LAMMPS ``pp pp``): the cell is the file's box on every
        side, no edge check; periodic in one direction only: walled, with a warning."""
        self.periodic = tuple(bool(v) for v in raw.periodic) == (True, True)
        if self.periodic:
            if self.opt.box not in ("auto", "file"):
                raise InputError(f"{raw.where}: the file's box is periodic (pp pp); its cell is "
                                 "the box, so leave out --box (or give --box file)")
            if raw.box is None:
                raise FormatError(f"{raw.where}: a periodic frame without ITEM: BOX BOUNDS")
            self.sides = ["file"] * 4
            self.box_rule = "file"
            self.edge_sides = np.zeros(4, dtype=bool)
        elif any(raw.periodic):
            self.notes.append(
                f"{raw.where}: the box is periodic in {'x' if raw.periodic[0] else 'y'} only; "
                "imported as a walled box (periodic boxes are imported when periodic in both "
                "x and y)")

    def periodic_span(self, raw: RawFrame) -> tuple[float, float]:
        """Periodic lengths (x, y) of the minimum image in the contact checks [source
        length]; 0 for a walled axis."""
        if not self.periodic:
            return (0.0, 0.0)
        box = np.asarray(raw.box, dtype=np.float64)
        return (float(box[1] - box[0]), float(box[3] - box[2]))

    def _edge_check(self, raw: RawFrame, pos, rad, box, contacts) -> None:
        """Count bulk disks reaching past a box side with no wall contact on that side (sides
        found from the file or given: wall particles' rows are bumpy and the bulk's edge is
        never passed)."""
        if not self.edge_sides.any():
            return
        L = self.length_scale
        bulk = ~self.wall
        p, r = pos[bulk], rad[bulk]
        past = np.stack([box[0] - (p[:, 0] - r), (p[:, 0] + r) - box[1],
                         box[2] - (p[:, 1] - r), (p[:, 1] + r) - box[3]], axis=1) / L
        walled = np.zeros(past.shape, dtype=bool)
        w = contacts[:, 1] < 0
        walled[contacts[w, 0], -contacts[w, 1] - 1] = True
        flagged = (past > defaults.EDGE_OVERLAP) & ~walled & self.edge_sides
        for side in np.flatnonzero(flagged.any(axis=0)):
            count = int(np.count_nonzero(flagged[:, side]))
            worst = float(np.max(past[flagged[:, side], side]))
            entry = self.edges.setdefault(int(side), [0, 0.0, raw.where])
            entry[0] += count
            entry[1] = max(entry[1], worst)

    def _contacts(self, raw: RawFrame, ids: np.ndarray, pos: np.ndarray, rad: np.ndarray,
                  box: np.ndarray):
        """One row per contact, bulk index first and walls as -1..-4; signed normal force,
        tangential force (None if absent) and each disk's sum of |F_n| [source force]."""
        pairs = np.asarray(raw.pairs, dtype=np.int64).reshape(-1, 2)
        fn = np.asarray(raw.fn, dtype=np.float64).reshape(-1)
        ft = None if raw.ft is None else np.abs(np.asarray(raw.ft, dtype=np.float64))
        m = pairs.shape[0]
        code = pairs[:, 1] < 0 if raw.wall_codes != "none" else np.zeros(m, dtype=bool)
        if raw.wall_codes != "none":  # a wall code in the first column: swap it second
            first = pairs[:, 0] < 0
            if np.any(first & code):
                k = int(np.argmax(first & code))
                raise FormatError(f"{raw.contacts_path}: line {raw.contacts_line + k}: a "
                                  "contact between two walls")
            pairs = np.where(first[:, None], pairs[:, ::-1], pairs)
            code = pairs[:, 1] < 0
        idx = np.searchsorted(ids, pairs)
        idx = np.minimum(idx, ids.size - 1)
        known = ids[idx] == pairs
        known[:, 1] |= code
        if not known.all():
            k = int(np.argmin(known.all(axis=1)))
            bad = pairs[k, 0] if not known[k, 0] else pairs[k, 1]
            raise FormatError(f"{raw.contacts_path}: line {raw.contacts_line + k}: contact "
                              f"with particle id {bad}, which is not in the atoms of "
                              f"timestep {raw.step}")
        a = self.bulk_index[idx[:, 0]]
        b = np.where(code, -1, self.bulk_index[idx[:, 1]])
        # a wall particle first: swap, so the bulk disk comes first
        swap = (a < 0) & (b >= 0) & ~code
        a, b = np.where(swap, b, a), np.where(swap, a, b)
        pa = np.where(swap, idx[:, 1], idx[:, 0])
        pb = np.where(swap, idx[:, 0], idx[:, 1])
        del idx, known, swap  # (memory: a frame's temporaries are the import's peak)
        # neighbours within the cut-off but not touching are left out
        touching = ((fn != 0) | (ft != 0)) if ft is not None else fn != 0
        self_rows = touching & ~code & (pa == pb)
        if self_rows.any():
            k = int(np.argmax(self_rows))
            raise FormatError(f"{raw.contacts_path}: line {raw.contacts_line + k}: a contact "
                              f"of particle {int(ids[pa[k]])} with itself; check which "
                              "columns are id1 and id2 (--columns, --lammps-log)")
        keep = (a >= 0) & touching  # wall-wall rows dropped
        del touching
        bad = keep & ~np.isfinite(fn)  # (rows between two wall particles may be NaN)
        if bad.any():
            k = int(np.argmax(bad))
            raise FormatError(f"{raw.contacts_path}: line {raw.contacts_line + k}: "
                              "non-finite normal force")
        # one row per contact (MercuryDPM lists each pair twice; LAMMPS with newton off may)
        partner = np.where(code, pairs[:, 1], pb)  # wall codes are negative: no clash
        lo = np.minimum(pa, partner)
        hi = np.maximum(pa, partner)
        rows = np.flatnonzero(keep)
        span = np.int64(ids.size + 1)  # partners: particle indices >= 0, wall codes < 0
        key = (lo[rows] + span) * (2 * span + np.int64(2**20)) + (hi[rows] + span)
        _, first_rows = np.unique(key, return_index=True)
        del lo, hi, partner, keep
        if first_rows.size != rows.size:
            _, inverse = np.unique(key, return_inverse=True)
            self._repeats(raw, ids, pairs, fn, ft, rows, first_rows, inverse.reshape(-1))
            del inverse
            rows = np.sort(rows[first_rows])
        del key
        self._distances(raw, pos, rad, pa, pb, code, fn, rows, pairs)
        a, b, code, fn_k = a[rows], b[rows], code[rows], fn[rows]
        wall_row = b < 0
        side = np.zeros(rows.size, dtype=np.int64)
        # wall particles: the side nearest to the wall particle; codes: by convention or
        # the side nearest to the contact point (or the disk's centre)
        wp = wall_row & ~code
        if wp.any():
            side[wp] = nearest_side(pos[pb[rows][wp]], box)
        if code.any():
            codes = pairs[rows, 1][code]
            sides = np.full(codes.shape, -1, dtype=np.int64)
            if raw.wall_codes == "forcetopo":
                direct = (codes >= -4)
                sides[direct] = -codes[direct] - 1
            rest = sides < 0
            if rest.any():
                if raw.contact_points is not None:
                    points = raw.contact_points[rows][code][rest]
                else:
                    points = pos[pa[rows][code][rest]]
                sides[rest] = nearest_side(points, box)
            side[code] = sides
        b = np.where(wall_row, -(side + 1), b)
        contacts = np.stack([a, b], axis=1)
        absfn = np.abs(fn_k)
        n = self.n
        force = np.bincount(a, weights=absfn, minlength=n)
        if (~wall_row).any():
            force += np.bincount(b[~wall_row], weights=absfn[~wall_row], minlength=n)
        ft_k = None if ft is None else ft[rows]
        if ft_k is not None:
            from ._checks import coulomb_count

            over, checked = coulomb_count(fn_k, ft_k, self.opt.mu)
            self.coulomb[0] += over
            self.coulomb[1] += checked
        return contacts, fn_k, ft_k, force

    def _repeats(self, raw, ids, pairs, fn, ft, rows, first_rows, inverse) -> None:
        """Refuse a pair listed again with another force; count those with the same."""
        first = rows[first_rows][inverse]  # each kept row's first row of its pair
        f0, f1 = np.abs(fn[first]), np.abs(fn[rows])
        other = np.abs(f1 - f0) > 1e-6 * np.maximum(f0, f1)
        if ft is not None:
            t0, t1 = ft[first], ft[rows]
            other |= np.abs(t1 - t0) > 1e-6 * np.maximum(np.maximum(t0, t1), f1)
        if other.any():
            k = int(np.argmax(other))
            r, r0 = int(rows[k]), int(first[k])
            raise FormatError(
                f"{raw.contacts_path}: line {raw.contacts_line + r}: the pair {num(pairs[r, 0])}"
                f", {num(pairs[r, 1])} is listed again with another force (|fn| {num(f1[k])} "
                f"against {num(f0[k])} at line {raw.contacts_line + r0}); the rows do not "
                "belong together (check the id and force columns)")
        if not raw.pairs_twice:
            self.repeated += int(rows.size - first_rows.size)

    def _distances(self, raw, pos, rad, pa, pb, code, fn, rows, pairs) -> None:
        """Refuse a contact between two particles farther apart than touching allows
        (:data:`forcetopo.defaults.CONTACT_GAP` of ``r_i + r_j``), and one whose source
        distance (``dist``) is not the positions'. ``rows`` are the kept rows."""
        from ._checks import first_bad_contact

        far, off = first_bad_contact(pos, rad, pa, pb, code, rows, raw.distances,
                                     gap=defaults.CONTACT_GAP, span=self.periodic_span(raw))
        if off >= 0:
            row = int(rows[off])
            sep = self.separation(raw, pos, pa[row:row + 1], pb[row:row + 1])[0]
            raise FormatError(
                f"{raw.contacts_path}: line {raw.contacts_line + row}: the contact's dist "
                f"column says {num(raw.distances[row])} but particles {int(pairs[row, 0])} and "
                f"{int(pairs[row, 1])} are {num(np.hypot(*sep))} apart: the id columns or the "
                "atoms' frame do not match the contacts (--columns, --lammps-log)")
        if far < 0:
            return
        row = int(rows[far])
        sep = self.separation(raw, pos, pa[row:row + 1], pb[row:row + 1])[0]
        dist = float(np.hypot(*sep))
        reach = float(rad[pa[row]] + rad[pb[row]])
        d = float(np.mean(2 * rad[~self.wall]))
        why = ("the id columns or the atoms' frame do not match the contacts (--columns, "
               "--lammps-log)")
        if raw.box is not None:  # touching across the box: a periodic boundary
            span = np.array([raw.box[1] - raw.box[0], raw.box[3] - raw.box[2]])
            wrapped = sep - span * np.round(sep / span)
            if np.hypot(*wrapped) - reach <= defaults.CONTACT_GAP * reach:
                why = ("they touch across the box's edge: a periodic box (LAMMPS boundary "
                       "p), which this import treats as walled")
        raise FormatError(
            f"{raw.contacts_path}: line {raw.contacts_line + row}: particles "
            f"{int(pairs[row, 0])} and {int(pairs[row, 1])} are listed as a contact "
            f"(|fn| {num(abs(fn[row]))}) but their centres are {dist / d:.4g} mean "
            f"diameters apart against r_i + r_j = {reach / d:.4g}: {why}")

    def _box(self, raw: RawFrame, pos: np.ndarray, rad: np.ndarray) -> np.ndarray:
        bulk = ~self.wall
        p, r = pos[bulk], rad[bulk]
        box = np.empty(4)
        inner = None
        for s, rule in enumerate(self.sides):
            if not isinstance(rule, str):
                box[s] = rule
            elif rule == "file":
                if raw.box is None:
                    raise InputError(f"{raw.where}: the file gives no box; use box "
                                     "'particles', 'walls' or X0,X1,Y0,Y1")
                box[s] = raw.box[s]
            elif rule == "planes":
                box[s] = self.planes[s]
            elif rule == "particles":
                box[s] = (np.min(p[:, 0] - r), np.max(p[:, 0] + r), np.min(p[:, 1] - r),
                          np.max(p[:, 1] + r))[s]
            else:
                if inner is None:
                    inner = self._wall_particle_lines(pos, rad)
                if math.isnan(inner[s]):
                    raise InputError(f"{raw.where}: no wall particle on the "
                                     f"{_SIDE_NAMES[s]} side, so the box cannot be found from "
                                     "the walls; give --box")
                box[s] = inner[s]
        if not (box[0] < box[1] and box[2] < box[3]):
            raise FormatError(f"{raw.where}: the box sides {[float(v) for v in box]} do not "
                              "enclose a box")
        return box

    def _wall_particle_lines(self, pos: np.ndarray, rad: np.ndarray) -> np.ndarray:
        """Per side the median inner edge of its wall particles (NaN for a side without)."""
        wp, wr = pos[self.wall], rad[self.wall]
        if self.closed:
            # each wall particle belongs to the nearest side of the wall particles' own
            # bounding box (the bulk's may be far from a wall it does not touch); the median
            # of the inner edges per side ignores the few corner particles given to the
            # other row
            hull = np.array([wp[:, 0].min(), wp[:, 0].max(), wp[:, 1].min(),
                             wp[:, 1].max()])
            side = nearest_side(wp, hull)
        else:  # an open container: the side rows' ends stick out past the open side
            side = _outside_sides(wp, pos[~self.wall], rad[~self.wall])
        out = np.full(4, np.nan)
        inward = (wp[:, 0] + wr, wp[:, 0] - wr, wp[:, 1] + wr, wp[:, 1] - wr)
        for s in range(4):
            on = side == s
            if on.any():
                out[s] = np.median(inward[s][on])
        return out


def _snapshot(frames_sum: dict, last: dict, count: int, first_step: int, force_scale: float,
              rho: float, average: int) -> Snapshot:
    f = force_scale
    return Snapshot(
        rho=rho, step=last["step"], time=last["time"], positions=last["positions"],
        radii=last["radii"], velocities=last["velocities"],
        angular_velocities=last["angular_velocities"],
        force=frames_sum["force"] / count / f, force_instant=last["force_raw"] / f,
        contacts=last["contacts"], contact_normal_force=last["fn_raw"] / f,
        contact_tangential_force=last["ft_raw"] / f,
        wall_positions=last["wall_positions"],
        exposure_steps=int(last["step"] - first_step) if average > 1 else 0,
        kind="every", rho_target=math.nan, periodic=last["periodic"], box=last["box"],
    )


def write_import(path, frames: Iterable[RawFrame], options: ImportOptions, *,
                 source_format: str, files: list[dict], source: dict | None = None,
                 command: str | None = None, progress=None) -> ImportResult:
    """Convert ``frames`` and write them as the run file ``path`` (atomically).

    Parameters
    ----------
    path : str or Path
        Output run file; replaced only when everything was read and written.
    frames : iterable of RawFrame
        From a reader; consumed once, one frame at a time.
    options : ImportOptions
    source_format : str
        ``"lammps"``, ``"mercurydpm"`` or ``"table"``.
    files : list of dict
        Provenance of the input files (:func:`._text.file_record`).
    source : dict, optional
        Reader-specific provenance (column mapping, ...).
    command : str, optional
        The command line, recorded.
    progress : callable, optional
        Called with the number of frames read so far.

    Returns
    -------
    ImportResult

    Raises
    ------
    InputError, FormatError
        One line naming the file and line; nothing is written.
    """
    from .. import __version__
    from ..io.hdf5 import RunFileWriter

    options.check()
    selection = frame_selection(options.frames)
    conv = _Converter(options)
    k = int(options.average)
    rhos = None if options.rho is None else [float(v) for v in options.rho]
    warnings_out: list[str] = []
    nframes = 0
    first_snap = None
    last_snap = None
    window: dict | None = None
    prev_step = None
    n_seen: set[int] = set()
    with RunFileWriter(path) as writer:
        index = -1
        held = None  # the last frame not selected, for a selection ending in "last"
        for raw in _with_last(frames, selection):
            if isinstance(raw, str):  # a reader's warning (truncated last frame)
                warnings_out.append(raw)
                continue
            if raw is _LAST:
                if held is None:
                    continue
                raw, held = held, None
            else:
                index += 1
                if prev_step is not None and raw.step <= prev_step:
                    raise FormatError(f"{raw.where}: timestep {raw.step} after {prev_step}; "
                                      "frames must be in increasing time order")
                prev_step = raw.step
                if raw.ids.size == 0:
                    warnings_out.append(f"{raw.where}: timestep {raw.step} has no particles; "
                                        "left out")
                    continue
                if selection is not None and not selection(index):
                    held = raw
                    del raw
                    continue
                held = None
            fr = conv.convert(raw)
            nframes += 1
            if progress is not None:
                progress(nframes)
            if window is None:
                window = {"force": fr["force_raw"].copy(), "count": 1, "first": fr["step"]}
            else:
                window["force"] += fr["force_raw"]
                window["count"] += 1
            if window["count"] == k:
                index = writer.count
                if rhos is not None:
                    if index >= len(rhos):
                        raise InputError(f"{len(rhos)} rho values given but the files hold "
                                         f"more snapshots (at {fr['where']}); give one per "
                                         "snapshot")
                    rho = rhos[index]
                else:
                    rho = fr["rho"]
                scale = conv.force_scale if conv.force_scale else 1.0
                snap = _snapshot(window, fr, k, window["first"], scale, rho, k)
                writer.append(snap)
                if first_snap is None:
                    first_snap = (snap.rho, snap.wall_positions.copy(), snap.radii, snap.n)
                n_seen.add(snap.n)
                last_snap = snap.step
                window = None
            del fr, raw  # the next frame is read without this one in memory
        if writer.count == 0:
            if nframes == 0:
                if selection is not None and index >= 0:
                    raise InputError(f"--frames {options.frames}: selects none of the "
                                     f"{index + 1} frame(s) of {files[0]['path']}")
                raise FormatError(f"{files[0]['path']}: no complete frame to import")
            raise InputError(f"{files[0]['path']}: {nframes} frame(s), fewer than the "
                             f"{k} averaged into one snapshot; lower the averaging")
        warnings_out.extend(conv.warnings())
        if window is not None:
            warnings_out.append(f"the last {window['count']} frame(s) (from timestep "
                                f"{window['first']}) do not fill an averaging window of {k} "
                                "and were left out")
        if rhos is not None and len(rhos) != writer.count:
            raise InputError(f"{len(rhos)} rho values given for {writer.count} snapshots; give "
                             "one per snapshot")
        radii = first_snap[2]
        kt = 1.0 if options.friction == "static" else 0.0
        config = {"n": first_snap[3], "kt": kt, "mu": kt, "friction": options.friction,
                  "dt": (options.dt / options.time_scale) if options.dt else math.nan,
                  "preset": "", "imported": source_format}
        box_rule = conv.box_rule
        provenance = {
            "source_format": source_format,
            "files": files,
            "source": dict(source or {}),
            "units": {
                "source_units": conv.units,
                "length_scale": conv.length_scale,
                "length_scale_rule": ("given" if options.length_scale is not None
                                      else "mean bulk diameter of the first frame"),
                "force_scale": conv.force_scale if conv.force_scale else 1.0,
                "force_scale_rule": ("given" if options.force_scale is not None else
                                     "mean |F_n| over the contacts of the first frame with "
                                     "contacts"),
                "time_scale": options.time_scale,
                "length": "source length / length_scale",
                "force": "source force / force_scale",
                "time": "source time / time_scale",
            },
            "walls": {"types": list(options.wall_types),
                      "ids": [list(r) for r in options.wall_ids],
                      "wall_particles": int(np.count_nonzero(conv.wall))},
            "box": {"rule": box_rule,
                    "given": None if isinstance(options.box, str) else list(options.box),
                    "sides": dict(zip(_SIDE_NAMES, conv.sides)),
                    "periodic": [conv.periodic, conv.periodic]},
            "rho": "given" if rhos is not None else "box",
            "averaging": {"frames": k, "mode": "instantaneous" if k == 1 else
                          "mean of consecutive blocks of frames, snapshot at the last"},
            "friction": options.friction,
            "absent": [name for name, present in (
                ("velocities", conv.has_velocities), ("angular_velocities", conv.has_omega),
                ("contact_tangential_force", conv.has_ft)) if not present],
            "particles": {"n_first": first_snap[3], "n_min": min(n_seen),
                          "n_max": max(n_seen), "changes": len(conv.changes)},
            "frames": options.frames or "all",
            "frames_read": nframes,
            "snapshots": writer.count,
            "warnings": warnings_out,
            "command": command,
            "imported_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        }
        attrs = {
            "status": "complete", "status_message": "",
            "init": f"import:{source_format}",
            "walls": "periodic" if conv.periodic else "box",
            "initial_wall_positions": first_snap[1], "rho_start": float(first_snap[0]),
            "disk_area": float(np.sum(np.pi * radii**2)), "end_step": int(last_snap),
            "max_wall_overlap": math.nan,
        }
        writer.finish(config=config, attrs=attrs, provenance=provenance,
                      forcetopo_version=__version__)
    return ImportResult(str(path), writer.count, nframes, first_snap[3], provenance,
                        warnings_out)


def command_line() -> str:
    """The running command line, for provenance."""
    return " ".join(sys.argv)
