"""Initial configurations: the paper's square lattice, or a user's packing from CSV / HDF5.

Every function returns an :class:`InitialState`; :func:`check_overlaps` refuses disks that
overlap each other or reach beyond the walls' inner tangent lines.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import FormatError, InputError

__all__ = [
    "InitialState",
    "random_radii",
    "square_lattice",
    "load_csv",
    "load_initial",
    "check_overlaps",
]

_CSV_COLUMNS = ("x", "y", "r", "vx", "vy", "omega")


@dataclass
class InitialState:
    """Disks (and optionally walls) to start a run from.

    Attributes
    ----------
    positions : (N, 2) ndarray of float64
        Disk centres [d_ave].
    radii : (N,) ndarray of float64
        [d_ave].
    velocities : (N, 2) ndarray of float64
        [d_ave / tau_c].
    angular_velocities : (N,) ndarray of float64
        [1 / tau_c].
    walls : (4,) ndarray of float64 or None
        Wall centre lines x_left, x_right, y_bottom, y_top [d_ave], or None (no walls known).
    source : str
        Where the state came from ("lattice", a file name, ...); recorded in the output.
    wall_reference : (4,) ndarray of float64 or None
        For a snapshot of a run with affine wall rows: that run's initial walls, where its rows
        touched (its rows at ``walls`` were denser); None otherwise.
    """

    positions: np.ndarray
    radii: np.ndarray
    velocities: np.ndarray
    angular_velocities: np.ndarray
    walls: np.ndarray | None = None
    source: str = ""
    wall_reference: np.ndarray | None = None

    @property
    def n(self) -> int:
        """Number of bulk disks."""
        return int(self.radii.shape[0])


def random_radii(n: int, *, rp: float, rng: np.random.Generator) -> np.ndarray:
    """Radii uniform in ``[r_ave (1 - rp/2), r_ave (1 + rp/2)]``, ``r_ave = 1/2`` [d_ave].

    ``rp = 0`` gives exactly 1/2 without drawing random numbers.
    """
    if rp == 0.0:
        return np.full(n, 0.5)
    return 0.5 * (1.0 + rp * (rng.random(n) - 0.5))


def square_lattice(
    n: int, *, rp: float, rho0: float, v_init: float, rng: np.random.Generator | int
) -> tuple[InitialState, float]:
    """The paper's start: disks on a square lattice in a square box at packing fraction ``rho0``.

    The box holds ``k x k`` cells, ``k = ceil(sqrt(n))``, filled row by row from the bottom;
    each disk sits at a cell centre. The cell size is ``sqrt(A / rho0) / k`` (``A`` the total
    disk area) unless that is smaller than the largest diameter, in which case it is the largest
    diameter, so that no disks overlap and the start packing fraction is lower than ``rho0``.

    Parameters
    ----------
    n : int
        Number of disks.
    rp : float
        Polydispersity (see :func:`random_radii`).
    rho0 : float
        Requested start packing fraction.
    v_init : float
        Standard deviation of each velocity component [d_ave / tau_c]; the mean is removed.
    rng : numpy.random.Generator or int
        Random source (or seed). Radii are drawn first, then velocities.

    Returns
    -------
    state : InitialState
        With walls: centre lines half a wall-disk diameter outside the box, so the walls' inner
        tangent lines are the box edges ``0`` and ``k * spacing``.
    rho_start : float
        The actual start packing fraction.
    """
    rng = np.random.default_rng(rng)
    radii = random_radii(n, rp=rp, rng=rng)
    k = max(1, math.ceil(math.sqrt(n)))
    area = float(np.sum(np.pi * radii**2))
    spacing = math.sqrt(area / rho0) / k
    spacing = max(spacing, 2.0 * float(radii.max()))
    side = k * spacing
    index = np.arange(n)
    positions = np.empty((n, 2))
    positions[:, 0] = (index % k + 0.5) * spacing
    positions[:, 1] = (index // k + 0.5) * spacing
    velocities = rng.normal(0.0, v_init, size=(n, 2)) if v_init > 0 else np.zeros((n, 2))
    if n > 1:
        velocities -= velocities.mean(axis=0)
    walls = np.array([-0.5, side + 0.5, -0.5, side + 0.5])
    state = InitialState(positions, radii, velocities, np.zeros(n), walls, "lattice")
    return state, area / side**2


def load_csv(path: str | Path) -> InitialState:
    """Read disks from a CSV file with columns ``x,y,r`` and optionally ``vx,vy,omega``.

    A header line naming the columns (any order, those names only) is optional; without one
    the columns are taken in the order above (3 or 6 columns). Lines starting with ``#`` are
    comments.

    Raises
    ------
    InputError
        If the file cannot be read or its contents are not such a table of finite numbers with
        positive radii.
    """
    path = Path(path)
    hint = "expected a CSV table with columns x,y,r[,vx,vy,omega]"
    try:
        text = path.read_text(encoding="utf-8-sig")  # spreadsheets may write a BOM
    except FileNotFoundError:
        raise InputError(f"init file {str(path)!r} not found; check the path") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read init file {str(path)!r} ({exc}); {hint}") from None
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise InputError(f"init file {str(path)!r} holds no disks; {hint}")
    names: list[str]
    first = [c.strip().lower() for c in lines[0].split(",")]
    if any(c and not _is_number(c) for c in first):
        names = first
        lines = lines[1:]
        unknown = [c for c in names if c not in _CSV_COLUMNS]
        if unknown or len(set(names)) != len(names) or not {"x", "y", "r"} <= set(names):
            raise InputError(f"init file {str(path)!r}: bad header {','.join(first)!r}; {hint}")
    else:
        names = list(_CSV_COLUMNS[: len(first)])
        if len(first) not in (3, 6):
            raise InputError(
                f"init file {str(path)!r} has {len(first)} columns; {hint} (or a header line)"
            )
    rows = []
    for lineno, line in enumerate(lines, 1):
        cells = line.split(",")
        if len(cells) != len(names):
            raise InputError(
                f"init file {str(path)!r}: row {lineno} has {len(cells)} values, expected "
                f"{len(names)}; {hint}"
            )
        try:
            rows.append([float(c) for c in cells])
        except ValueError:
            raise InputError(
                f"init file {str(path)!r}: row {lineno} is not numeric ({line.strip()!r}); {hint}"
            ) from None
    if not rows:
        raise InputError(f"init file {str(path)!r} holds no disks; {hint}")
    table = np.array(rows, dtype=np.float64)
    col = {name: table[:, i] for i, name in enumerate(names)}
    n = table.shape[0]
    positions = np.column_stack([col["x"], col["y"]])
    velocities = np.column_stack([col.get("vx", np.zeros(n)), col.get("vy", np.zeros(n))])
    state = InitialState(
        positions, col["r"].copy(), velocities, col.get("omega", np.zeros(n)).copy(), None,
        str(path),
    )
    _check_values(state, str(path))
    return state


def load_initial(spec: str | Path) -> InitialState:
    """Load an initial configuration from CSV or from a forcetopo HDF5 file.

    ``spec`` is a path; for an HDF5 file it may end in ``:K`` to pick snapshot ``K``
    (negative counts from the end; default the last). The HDF5 state carries its walls.
    """
    spec = str(spec)
    path, index, indexed = spec, -1, False
    head, sep, tail = spec.rpartition(":")
    if sep and _is_int(tail) and not Path(spec).exists():
        path, index, indexed = head, int(tail), True
    if _is_hdf5(path):
        from ..io.hdf5 import read_run_attrs, read_snapshot, snapshot_count

        try:
            snap = read_snapshot(path, index)
            index %= snapshot_count(path)  # record which snapshot, not "the last"
            config, attrs = read_run_attrs(path)
        except FormatError as exc:
            raise InputError(f"cannot use {path!r} as init file: {exc}") from None
        if snap.is_periodic:
            raise InputError(f"snapshot {index} of {path!r} is of a periodic box; forcetopo "
                             "simulate runs walled boxes only: start it from a walled run or "
                             "a CSV of the disks")
        walls = np.asarray(snap.wall_positions, dtype=np.float64)
        reference = None
        if config.get("wall_rows") == "affine":
            reference = np.asarray(attrs.get("initial_wall_positions", np.full(4, np.nan)),
                                   dtype=np.float64).reshape(4)
        state = InitialState(
            np.array(snap.positions, dtype=np.float64),
            np.array(snap.radii, dtype=np.float64),
            np.array(snap.velocities, dtype=np.float64),
            np.array(snap.angular_velocities, dtype=np.float64),
            walls if np.all(np.isfinite(walls)) else None,
            f"{path}:{index}",
            reference if reference is not None and np.all(np.isfinite(reference)) else None,
        )
        _check_values(state, path)
        return state
    if indexed and Path(path).is_file():
        raise InputError(
            f"init file {path!r} is not HDF5, so ':{tail}' (a snapshot index) does not apply; "
            f"give just {path!r}"
        )
    if Path(path).suffix.lower() in (".h5", ".hdf5", ".hdf") and Path(path).is_file():
        raise InputError(
            f"init file {path!r} is not an HDF5 file (no HDF5 signature); give a forcetopo run "
            "file or a CSV table with columns x,y,r[,vx,vy,omega]"
        )
    return load_csv(path)


def check_overlaps(
    positions: np.ndarray,
    radii: np.ndarray,
    walls: np.ndarray | None = None,
    *,
    max_fraction: float = 0.0,
    source: str = "initial configuration",
) -> None:
    """Refuse disks that overlap each other or the walls.

    Parameters
    ----------
    positions : (N, 2) ndarray of float64
        [d_ave].
    radii : (N,) ndarray of float64
        [d_ave].
    walls : (4,) ndarray of float64 or None
        Wall centre lines; a disk must lie between the inner tangent lines (half a wall-disk
        diameter inside each centre line).
    max_fraction : float
        Largest overlap accepted, as a fraction of the smaller diameter (0 = none; a tiny
        rounding tolerance of 1e-9 d_ave is always allowed).

    Raises
    ------
    InputError
        Naming the worst pair and how many pairs overlap.
    """
    from scipy.spatial import cKDTree

    positions = np.asarray(positions, dtype=np.float64)
    radii = np.asarray(radii, dtype=np.float64)
    tol = 1e-9
    n = radii.shape[0]
    if n > 1:
        tree = cKDTree(positions)
        pairs = tree.query_pairs(2.0 * float(radii.max()), output_type="ndarray")
        if pairs.size:
            i, j = pairs[:, 0], pairs[:, 1]
            dist = np.hypot(*(positions[i] - positions[j]).T)
            overlap = radii[i] + radii[j] - dist
            allowed = max_fraction * 2.0 * np.minimum(radii[i], radii[j]) + tol
            bad = np.flatnonzero(overlap > allowed)
            if bad.size:
                worst = bad[np.argmax(overlap[bad])]
                a, b = int(i[worst]), int(j[worst])
                raise InputError(
                    f"{source}: disks {a} and {b} overlap by {overlap[worst]:.4g} d_ave "
                    f"({bad.size} overlapping pair{'s' if bad.size > 1 else ''}); move the disks "
                    "apart or shrink their radii"
                )
    if walls is not None:
        x_left, x_right, y_bottom, y_top = (float(v) for v in walls)
        x, y = positions[:, 0], positions[:, 1]
        reach = np.stack(
            [
                (x_left + 0.5) - (x - radii),
                (x + radii) - (x_right - 0.5),
                (y_bottom + 0.5) - (y - radii),
                (y + radii) - (y_top - 0.5),
            ],
            axis=1,
        )
        allowed = (max_fraction * 2.0 * np.minimum(radii, 0.5) + tol)[:, None]
        bad = np.argwhere(reach > allowed)
        if bad.size:
            disk, side = (int(v) for v in bad[np.argmax(reach[bad[:, 0], bad[:, 1]])])
            name = ("left", "right", "bottom", "top")[side]
            raise InputError(
                f"{source}: disk {disk} reaches {reach[disk, side]:.4g} d_ave past the {name} "
                f"wall's inner tangent line ({len(bad)} such disk/wall pairs); move the walls "
                "out (--box is the wall-disk centre lines, which sit half a diameter outside "
                "the box) or the disks in"
            )


def _check_values(state: InitialState, source: str) -> None:
    for name in ("positions", "radii", "velocities", "angular_velocities"):
        if not np.all(np.isfinite(getattr(state, name))):
            raise InputError(f"init file {source!r}: {name} contain non-finite values")
    if np.any(state.radii <= 0.0):
        i = int(np.argmin(state.radii))
        raise InputError(
            f"init file {source!r}: disk {i} has radius {float(state.radii[i])!r}; radii must be positive"
        )


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _is_int(text: str) -> bool:
    return text.lstrip("-").isdigit()


def _is_hdf5(path: str) -> bool:
    try:
        with open(path, "rb") as fh:
            return fh.read(8) == b"\x89HDF\r\n\x1a\n"
    except OSError:
        return False
