"""Write LAMMPS input scripts and data files for forcetopo's DEM model, run them, read results.

LAMMPS is a benchmark-only peer (Debian package ``lammps``, binary ``lmp``); nothing in the
``forcetopo`` package imports this module. The mapping of ``docs/model.md`` onto
LAMMPS (version 29 Sep 2021, GRANULAR package) is:

* ``units lj``, ``dimension 2``, ``atom_style sphere``, ``boundary f f p``; lengths in d_ave,
  masses in average-disk masses, times in tau_c.
* Mass ``m = d**2``: in a data file LAMMPS turns the per-atom density into a mass with the
  *sphere* volume, ``m = density * pi d**3 / 6``, even in 2D, so each atom gets the density
  ``6 / (pi d)``. ``fix nve/sphere disc`` then uses the disk moment of inertia
  ``I = m r**2 / 2``.
* Normal force: LAMMPS's Hookean granular force is ``kn x - meff gamma_n v_n`` with
  ``meff = m_i m_j / (m_i + m_j)``, i.e. model.md's form with the same ``kn`` and ``gamma_n``.
* Static friction (``kt > 0``): ``pair_style gran/hooke/history kn kt gamma_n gamma_t mu 1``.
  The shear displacement is accumulated from the relative contact velocity, projected onto the
  tangent plane (not rescaled), capped by Coulomb with the spring redefined so that it is
  consistent with the capped force: model.md's Cundall-Strack without the optional rescaling.
* Kinetic friction (``kt = 0``): ``pair_style gran/hooke kn 0 gamma_n gamma_t mu 1``
  (``F_t = -min(mu |F_n|, meff gamma_t |v_t|) v_t/|v_t|``). ``gran/hooke/history`` must not be
  used with ``kt = 0``: its Coulomb rescaling divides by ``kt``.
* Differences from model.md that remain: LAMMPS integrates with velocity Verlet, not Gear
  predictor-corrector, and uses the full radius as lever arm (model.md: ``r - x/2``).
* Walls: rows of unit disks (atom type 2) moved rigidly by ``fix move linear ... units box``
  (the default unit of ``fix move`` and ``velocity`` is the lattice spacing), not integrated,
  with a huge mass so that ``meff`` equals the bulk disk's mass (infinite wall mass), and
  ``neigh_modify exclude type 2 2`` so wall disks do not interact with each other.
* LAMMPS re-sorts atoms in memory (``atom_modify sort``); everything read back is matched by
  atom ID, never by position in a per-atom array. Contact history is not stored in data files,
  so a run started from a data file starts with zero tangential springs.
"""

from __future__ import annotations

import math
import os
import re
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = [
    "ContactLaw",
    "LammpsRun",
    "WALL_MASS",
    "pair_style_command",
    "wall_disk_rows",
    "write_data_file",
    "write_input_script",
    "run_lammps",
    "parse_loop_time",
    "read_dump",
]

#: Mass given to wall disks [average-disk mass]: large enough that ``meff = m_bulk`` to
#: double precision (relative error 1e-15), as for the infinite wall mass of model.md.
WALL_MASS = 1.0e15

#: Atom types: bulk disks and wall disks.
BULK_TYPE = 1
WALL_TYPE = 2
WALL_NAMES = ("left", "right", "bottom", "top")


@dataclass(frozen=True)
class ContactLaw:
    """Parameters of model.md's contact law, in simulation units.

    Attributes
    ----------
    kn : float
        Normal spring constant [average-disk mass / tau_c**2].
    kt : float
        Tangential spring constant; 0 selects the kinetic-only model.
    gamma_n : float
        Normal damping; the force is ``kn x - gamma_n mbar v_n`` [1 / tau_c].
    gamma_t : float
        Tangential damping [1 / tau_c].
    mu : float
        Coulomb friction coefficient.
    dt : float
        Time step [tau_c].
    """

    kn: float
    kt: float
    gamma_n: float
    gamma_t: float
    mu: float
    dt: float

    @classmethod
    def from_restitution(cls, *, kn: float, kt: float, e_n: float, mu: float, dt: float) -> "ContactLaw":
        """Build the law with ``gamma_n`` from ``e_n`` (model.md) and ``gamma_t = gamma_n / 2``."""
        a = -math.log(e_n)
        w0 = math.sqrt(kn / 0.5)
        gamma_n = 2.0 * a * w0 / math.sqrt(math.pi**2 + a**2)
        return cls(kn=kn, kt=kt, gamma_n=gamma_n, gamma_t=0.5 * gamma_n, mu=mu, dt=dt)


def pair_style_command(law: ContactLaw) -> str:
    """The LAMMPS ``pair_style`` line for ``law`` (``gran/hooke`` when ``kt == 0``)."""
    style = "gran/hooke" if law.kt == 0.0 else "gran/hooke/history"
    return (
        f"pair_style {style} {law.kn!r} {law.kt!r} {law.gamma_n!r} {law.gamma_t!r} "
        f"{law.mu!r} 1"
    )


def wall_disk_rows(walls) -> list[np.ndarray]:
    """Centres of the wall disks of the four walls at centre lines ``walls``.

    The layout is the one documented in :mod:`forcetopo.simulate.engine`: each wall is a
    straight row of unit disks at centre spacing 1 along its centre line, centred on the
    midpoint of the box side and reaching one disk beyond it at both ends: ``2 M + 1`` disks
    at ``mid - M + k``, ``M = ceil(side / 2) + 1``, where ``side`` is the distance between the
    perpendicular walls' centre lines. Walls only move inward, so the rows span the box for a
    whole compression.

    Parameters
    ----------
    walls : (4,) array_like of float
        x_left, x_right, y_bottom, y_top of the wall-disk centre lines [d_ave].

    Returns
    -------
    list of four (K, 2) ndarrays of float64
        Left, right, bottom and top rows, each from low to high coordinate.
    """
    x0, x1, y0, y1 = (float(v) for v in walls)
    rows = []
    for w, line in enumerate((x0, x1, y0, y1)):
        lo, hi = (y0, y1) if w < 2 else (x0, x1)
        m = math.ceil((hi - lo) / 2.0) + 1
        along = 0.5 * (lo + hi) - m + np.arange(2 * m + 1, dtype=np.float64)
        fixed = np.full_like(along, line)
        rows.append(np.column_stack([fixed, along] if w < 2 else [along, fixed]))
    return rows


def _fmt(value: float) -> str:
    return repr(float(value))


def write_data_file(
    path,
    positions,
    radii,
    *,
    velocities=None,
    angular_velocities=None,
    wall_rows=None,
    box=None,
) -> dict[str, tuple[int, int]]:
    """Write a LAMMPS data file (``atom_style sphere``, 2D) for bulk disks and wall disks.

    Bulk disk ``i`` gets atom ID ``i + 1`` and type 1; wall disks follow with type 2, row by
    row (left, right, bottom, top), mass :data:`WALL_MASS`, zero velocity.

    Parameters
    ----------
    path : str or Path
        File to write (written to a temporary name, then renamed).
    positions : (N, 2) array_like of float
        Bulk disk centres [d_ave].
    radii : (N,) array_like of float
        Bulk disk radii [d_ave].
    velocities : (N, 2) array_like of float, optional
        [d_ave / tau_c]; zero if omitted.
    angular_velocities : (N,) array_like of float, optional
        [1 / tau_c]; zero if omitted.
    wall_rows : list of (K, 2) arrays, optional
        Wall-disk centres, as from :func:`wall_disk_rows`; no walls if omitted.
    box : (4,) array_like of float, optional
        xlo, xhi, ylo, yhi of the LAMMPS box (fixed boundaries: every atom must stay inside
        for the whole run); by default the bounding box of all disks plus 2 d_ave.

    Returns
    -------
    dict
        Atom-ID ranges (first, last), inclusive: ``"bulk"`` and one per wall present.
    """
    pos = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    rad = np.asarray(radii, dtype=np.float64).reshape(-1)
    n = len(rad)
    vel = np.zeros((n, 2)) if velocities is None else np.asarray(velocities, np.float64).reshape(n, 2)
    omg = np.zeros(n) if angular_velocities is None else np.asarray(angular_velocities, np.float64).reshape(n)
    rows = [] if wall_rows is None else [np.asarray(r, np.float64).reshape(-1, 2) for r in wall_rows]
    everything = np.vstack([pos] + rows) if rows else pos
    if box is None:
        lo = everything.min(axis=0) - 2.0
        hi = everything.max(axis=0) + 2.0
        box = (lo[0], hi[0], lo[1], hi[1])
    n_total = n + sum(len(r) for r in rows)
    ranges = {"bulk": (1, n)}
    lines = [
        "LAMMPS data file written by forcetopo benchmarks/lammps_input.py",
        "",
        f"{n_total} atoms",
        "2 atom types",
        "",
        f"{_fmt(box[0])} {_fmt(box[1])} xlo xhi",
        f"{_fmt(box[2])} {_fmt(box[3])} ylo yhi",
        "-0.5 0.5 zlo zhi",
        "",
        "Atoms # sphere",
        "",
    ]
    # atom-ID atom-type diameter density x y z ; LAMMPS: mass = density * pi d^3 / 6
    for i in range(n):
        d = 2.0 * rad[i]
        density = 6.0 / (math.pi * d)
        lines.append(f"{i + 1} {BULK_TYPE} {_fmt(d)} {_fmt(density)} {_fmt(pos[i, 0])} {_fmt(pos[i, 1])} 0")
    wall_density = WALL_MASS * 6.0 / math.pi
    next_id = n + 1
    for name, row in zip(WALL_NAMES, rows):
        ranges[name] = (next_id, next_id + len(row) - 1)
        for x, y in row:
            lines.append(f"{next_id} {WALL_TYPE} 1.0 {_fmt(wall_density)} {_fmt(x)} {_fmt(y)} 0")
            next_id += 1
    lines += ["", "Velocities", ""]
    # atom-ID vx vy vz wx wy wz
    for i in range(n):
        lines.append(f"{i + 1} {_fmt(vel[i, 0])} {_fmt(vel[i, 1])} 0 0 0 {_fmt(omg[i])}")
    for atom_id in range(n + 1, next_id):
        lines.append(f"{atom_id} 0 0 0 0 0 0")
    _write_atomically(path, "\n".join(lines) + "\n")
    return ranges


def write_input_script(
    path,
    *,
    data_file,
    law: ContactLaw,
    runs,
    id_ranges: dict[str, tuple[int, int]],
    wall_speed: float = 0.0,
    skin: float = 0.3,
    trajectory_file=None,
    trajectory_every: int = 0,
) -> None:
    """Write a LAMMPS input script that runs model.md's dynamics in one or more segments.

    Parameters
    ----------
    path : str or Path
        Script to write.
    data_file : str or Path
        Data file from :func:`write_data_file`.
    law : ContactLaw
        Contact law and time step.
    runs : sequence of (int, str or None)
        Consecutive ``run`` commands: steps, and the dump file written after it (columns
        ``id type x y vx vy omegaz radius``, sorted by ID, full precision) or None. The log
        has one ``Loop time`` line per run.
    id_ranges : dict
        Atom-ID ranges returned by :func:`write_data_file`.
    wall_speed : float, optional
        Inward speed of every wall [d_ave / tau_c].
    skin : float, optional
        Neighbour-list skin [d_ave].
    trajectory_file : str or Path, optional
        If given with ``trajectory_every > 0``, dump the same columns every
        ``trajectory_every`` steps to this file.
    """
    lines = [
        "# written by forcetopo benchmarks/lammps_input.py",
        "units lj",
        "dimension 2",
        "atom_style sphere",
        "atom_modify map array",
        "boundary f f p",
        "comm_modify vel yes",
        f"read_data {data_file}",
        f"group bulk type {BULK_TYPE}",
        f"neighbor {skin!r} bin",
        "neigh_modify delay 0 every 1 check yes" + (f" exclude type {WALL_TYPE} {WALL_TYPE}" if len(id_ranges) > 1 else ""),
        pair_style_command(law),
        "pair_coeff * *",
        f"timestep {law.dt!r}",
        "fix integrate bulk nve/sphere disc",
    ]
    directions = {"left": (1, 0), "right": (-1, 0), "bottom": (0, 1), "top": (0, -1)}
    for name in WALL_NAMES:
        if name not in id_ranges:
            continue
        first, last = id_ranges[name]
        vx, vy = (wall_speed * c for c in directions[name])
        lines.append(f"group wall_{name} id {first}:{last}")
        lines.append(f"fix move_{name} wall_{name} move linear {vx!r} {vy!r} 0 units box")
    lines += [
        "fix flat all enforce2d",
        "compute bulk_ke bulk ke",
        "thermo_style custom step atoms c_bulk_ke",
        "thermo_modify norm no",
        "thermo 0",
    ]
    columns = "id type x y vx vy omegaz radius"
    if trajectory_file is not None and trajectory_every > 0:
        lines.append(f"dump traj all custom {int(trajectory_every)} {trajectory_file} {columns}")
        lines.append("dump_modify traj sort id format float %.17g")
    for nsteps, dump_file in runs:
        lines.append(f"run {int(nsteps)}")
        if dump_file is not None:
            lines.append(
                f"write_dump all custom {dump_file} {columns} modify sort id format float %.17g"
            )
    _write_atomically(path, "\n".join(lines) + "\n")


@dataclass(frozen=True)
class LammpsRun:
    """Timing of one LAMMPS run, from its log.

    Attributes
    ----------
    loop_time : float
        Wall-clock time of the ``run`` loop [s].
    steps : int
        Steps run.
    atoms : int
        Atoms in the run (bulk and wall disks).
    version : str
        LAMMPS version line.
    cpu_use : float
        CPU time of the loop over its wall-clock time, from the ``% CPU use`` line that
        follows it (NaN if absent); ``cpu_time`` is their product [s].
    """

    loop_time: float
    steps: int
    atoms: int
    version: str
    cpu_use: float = float("nan")

    @property
    def cpu_time(self) -> float:
        """CPU seconds of the ``run`` loop (``loop_time * cpu_use``)."""
        return self.loop_time * self.cpu_use


_LOOP_RE = re.compile(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")
_CPU_RE = re.compile(r"^([0-9.]+)% CPU use", re.MULTILINE)
_VERSION_RE = re.compile(r"^LAMMPS \((.*)\)", re.MULTILINE)


def parse_loop_time(log_text: str) -> list[LammpsRun]:
    """Read every ``Loop time of ...`` line (one per ``run``), the ``% CPU use`` line after
    it and the version from a LAMMPS log.

    Raises
    ------
    ValueError
        If the log has no loop-time line (the run failed).
    """
    matches = list(_LOOP_RE.finditer(log_text))
    if not matches:
        raise ValueError("LAMMPS log has no 'Loop time' line; the run did not finish")
    version = _VERSION_RE.search(log_text)
    name = version.group(1) if version else "unknown"
    runs = []
    for k, m in enumerate(matches):
        end = matches[k + 1].start() if k + 1 < len(matches) else len(log_text)
        cpu = _CPU_RE.search(log_text, m.end(), end)
        runs.append(LammpsRun(float(m.group(1)), int(m.group(3)), int(m.group(4)), name,
                              float(cpu.group(1)) / 100.0 if cpu else float("nan")))
    return runs


def run_lammps(input_file, *, log_file, lmp: str = "lmp", cwd=None) -> list[LammpsRun]:
    """Run ``lmp -in input_file -log log_file`` on one core (one MPI rank, one thread).

    Returns one :class:`LammpsRun` per ``run`` command of the script.

    Raises
    ------
    RuntimeError
        With the tail of the log if LAMMPS fails.
    """
    env = dict(os.environ, OMP_NUM_THREADS="1")
    cmd = [lmp, "-in", str(input_file), "-log", str(log_file), "-screen", "none", "-nocite"]
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    log_path = Path(cwd or ".") / log_file
    text = log_path.read_text() if log_path.exists() else ""
    if proc.returncode != 0:
        tail = "\n".join((text or proc.stdout + proc.stderr).splitlines()[-15:])
        raise RuntimeError(f"LAMMPS failed (exit {proc.returncode}):\n{tail}")
    return parse_loop_time(text)


def read_dump(path) -> dict[str, np.ndarray]:
    """Read a single-frame LAMMPS ``custom`` dump into arrays keyed by column name, sorted by ID."""
    lines = Path(path).read_text().splitlines()
    header = next(i for i, line in enumerate(lines) if line.startswith("ITEM: ATOMS"))
    columns = lines[header].split()[2:]
    data = np.loadtxt(lines[header + 1 :], ndmin=2)
    order = np.argsort(data[:, columns.index("id")])
    data = data[order]
    return {name: data[:, k] for k, name in enumerate(columns)}


def _write_atomically(path, text: str) -> None:
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
