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

__all__ = ["RawFrame", "ImportOptions", "ImportResult", "write_import", "BOX_RULES",
           "FRICTIONS"]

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


@dataclass
class ImportOptions:
    """How to turn foreign frames into a forcetopo run (``docs/import.md``).

    Attributes
    ----------
    wall_types : tuple of int
        Particle types that are wall particles (LAMMPS ``type``).
    wall_ids : tuple of (int, int)
        Inclusive id ranges of wall particles.
    box : str or (4,) tuple of float
        A rule of :data:`BOX_RULES` or ``(xlo, xhi, ylo, yhi)``: the region between the
        walls' inner lines [source length].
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
    z_tolerance : float
        Largest spread of z allowed, in mean diameters; more is 3D data and refused.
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

    def check(self) -> None:
        """Raise InputError naming the first bad option."""
        if isinstance(self.box, str):
            if self.box not in BOX_RULES:
                raise InputError(f"box must be one of {', '.join(BOX_RULES)} or "
                                 f"X0,X1,Y0,Y1, got {self.box!r}")
        else:
            b = tuple(float(v) for v in self.box)
            if len(b) != 4 or not all(math.isfinite(v) for v in b) or not (
                    b[0] < b[1] and b[2] < b[3]):
                raise InputError(f"box must be X0,X1,Y0,Y1 with X0 < X1 and Y0 < Y1, got "
                                 f"{self.box!r}")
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

    # -- first frame
    def _first(self, raw: RawFrame) -> None:
        opt = self.opt
        order = np.argsort(raw.ids, kind="stable")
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
            wall |= np.isin(raw.types[order], np.asarray(opt.wall_types, dtype=np.int64))
        if opt.wall_ids:
            wall |= _ranges_mask(ids, opt.wall_ids)
        self.wall = wall
        self.n = int(np.count_nonzero(~wall))
        if self.n == 0:
            raise InputError(f"{raw.where}: every particle is a wall particle; check the wall "
                             "types or ids")
        # particle index (sorted order) -> bulk index, or -1 for wall particles
        self.bulk_index = np.full(ids.shape, -1, dtype=np.int64)
        self.bulk_index[~wall] = np.arange(self.n)
        radii = raw.radii[order][~wall]
        if self.length_scale is None:
            self.length_scale = float(np.mean(2.0 * radii))
        if not (self.length_scale > 0):
            raise FormatError(f"{raw.where}: the particles' mean diameter is "
                              f"{self.length_scale}; radii must be > 0")
        rule = opt.box
        if rule == "auto":
            rule = "walls" if wall.any() else ("file" if raw.box is not None else "particles")
        if rule == "walls" and not wall.any():
            raise InputError(f"{raw.where}: box from the walls needs wall particles; give "
                             "wall types or ids, or another box rule")
        self.box_rule = rule
        self.has_velocities = raw.velocities is not None
        self.has_omega = raw.omega is not None
        self.has_ft = raw.ft is not None
        self.units = raw.units

    # -- every frame
    def convert(self, raw: RawFrame) -> dict[str, Any]:
        if self.sorted_ids is None:
            self._first(raw)
        if raw.ids.size == 0:
            raise FormatError(f"{raw.where}: empty frame (no particles) at timestep "
                              f"{raw.step}")
        order = np.argsort(raw.ids, kind="stable")
        ids = raw.ids[order]
        if ids.shape != self.sorted_ids.shape or not np.array_equal(ids, self.sorted_ids):
            raise FormatError(f"{raw.where}: timestep {raw.step} has other particles than the "
                              f"first frame ({ids.size} against {self.sorted_ids.size}); "
                              "frames must hold the same particle ids")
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
        if np.any(rad[bulk] <= 0):
            k = int(np.flatnonzero(rad[bulk] <= 0)[0])
            raise InputError(f"{raw.where}: disk radius {rad[bulk][k]:g} at timestep "
                             f"{raw.step} (row {k} of the bulk disks); radii must be > 0: "
                             "check the radius column")
        box = self._box(raw, pos, rad)
        contacts, fn_k, ft_k, force = self._contacts(raw, ids, pos, box)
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
        time = raw.time
        if not math.isfinite(time) and opt.dt is not None:
            time = raw.step * opt.dt
        return {
            "step": int(raw.step), "time": time / opt.time_scale,
            "positions": pos[bulk] / L, "radii": rb / L, "velocities": vel,
            "angular_velocities": omg, "force_raw": force, "contacts": contacts,
            "fn_raw": fn_k, "ft_raw": ft_k,
            "wall_positions": inner + np.array([-0.5, 0.5, -0.5, 0.5]),
            "rho": float(np.sum(np.pi * (rb / L) ** 2) / area), "where": raw.where,
        }

    def _contacts(self, raw: RawFrame, ids: np.ndarray, pos: np.ndarray, box: np.ndarray):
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
        keep = a >= 0  # wall-wall rows dropped
        if ft is not None:
            keep &= (fn != 0) | (ft != 0)  # neighbours within the cut-off but not touching
        else:
            keep &= fn != 0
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
        del key, lo, hi, partner, keep
        if first_rows.size != rows.size:
            rows = np.sort(rows[first_rows])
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
        return contacts, fn_k, ft_k, force

    def _box(self, raw: RawFrame, pos: np.ndarray, rad: np.ndarray) -> np.ndarray:
        rule = self.box_rule
        bulk = ~self.wall
        if not isinstance(rule, str):
            return np.asarray(rule, dtype=np.float64)
        if rule == "file":
            if raw.box is None:
                raise InputError(f"{raw.where}: the file gives no box; use box 'particles', "
                                 "'walls' or X0,X1,Y0,Y1")
            return np.asarray(raw.box, dtype=np.float64)
        p, r = pos[bulk], rad[bulk]
        edges = np.array([np.min(p[:, 0] - r), np.max(p[:, 0] + r),
                          np.min(p[:, 1] - r), np.max(p[:, 1] + r)])
        if rule == "particles":
            return edges
        wp, wr = pos[self.wall], rad[self.wall]
        # each wall particle belongs to the nearest side of the wall particles' own bounding
        # box (the bulk's may be far from a wall it does not touch); the median of the inner
        # edges per side ignores the few corner particles given to the other row
        hull = np.array([wp[:, 0].min(), wp[:, 0].max(), wp[:, 1].min(), wp[:, 1].max()])
        side = nearest_side(wp, hull)
        box = np.empty(4)
        inward = (wp[:, 0] + wr, wp[:, 0] - wr, wp[:, 1] + wr, wp[:, 1] - wr)
        for s in range(4):
            on = side == s
            if not on.any():
                raise InputError(f"{raw.where}: no wall particle on the {_SIDE_NAMES[s]} side, "
                                 "so the box cannot be found from the walls; give --box")
            box[s] = np.median(inward[s][on])
        if not (box[0] < box[1] and box[2] < box[3]):
            raise FormatError(f"{raw.where}: the walls' inner lines {box.tolist()} do not "
                              "enclose a box")
        return box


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
        kind="every", rho_target=math.nan,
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
    conv = _Converter(options)
    k = int(options.average)
    rhos = None if options.rho is None else [float(v) for v in options.rho]
    warnings_out: list[str] = []
    nframes = 0
    first_snap = None
    last_snap = None
    window: dict | None = None
    prev_step = None
    with RunFileWriter(path) as writer:
        for raw in frames:
            if isinstance(raw, str):  # a reader's warning (truncated last frame)
                warnings_out.append(raw)
                continue
            if prev_step is not None and raw.step <= prev_step:
                raise FormatError(f"{raw.where}: timestep {raw.step} after {prev_step}; "
                                  "frames must be in increasing time order")
            prev_step = raw.step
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
                    first_snap = (snap.rho, snap.wall_positions.copy(), snap.radii)
                last_snap = snap.step
                window = None
            del fr, raw  # the next frame is read without this one in memory
        if writer.count == 0:
            if nframes == 0:
                raise FormatError(f"{files[0]['path']}: no complete frame to import")
            raise InputError(f"{files[0]['path']}: {nframes} frame(s), fewer than the "
                             f"{k} averaged into one snapshot; lower the averaging")
        if window is not None:
            warnings_out.append(f"the last {window['count']} frame(s) (from timestep "
                                f"{window['first']}) do not fill an averaging window of {k} "
                                "and were left out")
        if rhos is not None and len(rhos) != writer.count:
            raise InputError(f"{len(rhos)} rho values given for {writer.count} snapshots; give "
                             "one per snapshot")
        radii = first_snap[2]
        kt = 1.0 if options.friction == "static" else 0.0
        config = {"n": conv.n, "kt": kt, "mu": kt, "friction": options.friction,
                  "dt": (options.dt / options.time_scale) if options.dt else math.nan,
                  "preset": "", "imported": source_format}
        box_rule = conv.box_rule if isinstance(conv.box_rule, str) else "given"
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
                    "given": None if isinstance(options.box, str) else list(options.box)},
            "rho": "given" if rhos is not None else "box",
            "averaging": {"frames": k, "mode": "instantaneous" if k == 1 else
                          "mean of consecutive blocks of frames, snapshot at the last"},
            "friction": options.friction,
            "absent": [name for name, present in (
                ("velocities", conv.has_velocities), ("angular_velocities", conv.has_omega),
                ("contact_tangential_force", conv.has_ft)) if not present],
            "frames_read": nframes,
            "snapshots": writer.count,
            "warnings": warnings_out,
            "command": command,
            "imported_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        }
        attrs = {
            "status": "complete", "status_message": "",
            "init": f"import:{source_format}", "walls": "box",
            "initial_wall_positions": first_snap[1], "rho_start": float(first_snap[0]),
            "disk_area": float(np.sum(np.pi * radii**2)), "end_step": int(last_snap),
            "max_wall_overlap": math.nan,
        }
        writer.finish(config=config, attrs=attrs, provenance=provenance,
                      forcetopo_version=__version__)
    return ImportResult(str(path), writer.count, nframes, conv.n, provenance, warnings_out)


def command_line() -> str:
    """The running command line, for provenance."""
    return " ".join(sys.argv)
