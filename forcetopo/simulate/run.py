"""The run driver: compress a packing and write force snapshots to an HDF5 file.

:func:`simulate` builds the initial state, the engine and the snapshot schedule, then steps the
engine in chunks between events (the start of each force-averaging window, each snapshot,
health checks, checkpoints). :func:`resume_run` continues an interrupted run from its checkpoint;
the result is bit for bit that of an uninterrupted run, because every chunk boundary only reads
the state and the engine's :meth:`~forcetopo.simulate.engine.Engine.get_state` captures it all.

Ctrl-C and SIGTERM are caught between chunks: the driver writes a checkpoint, marks the file
``interrupted`` and returns. Numerical blow-up (non-finite values, an overlap beyond 40 % of the
smaller diameter, disks escaping through a wall, runaway kinetic energy) marks the file
``failed`` and raises :class:`~forcetopo.errors.SimulationError`; the snapshots written so far
stay in the file. The overlap of a disk wedged in a corner pocket is exempt from the limit (with
rigid rows and static friction it grows with the compression by geometry, ``docs/model.md``):
the largest bulk-wall overlap is kept in the root attribute ``max_wall_overlap`` and a warning
names the remedy (``wall_rows = "affine"``, the default) once it passes the limit.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import numpy as np

from .. import defaults
from .._signals import catch_signals
from .._progress import ProgressBar
from ..errors import ForcetopoError, FormatError, InputError, SimulationError
from ..io.hdf5 import (
    Checkpoint,
    create_run_file,
    read_checkpoint,
    read_run_attrs,
    remove_stale_temp_files,
    snapshot_count,
    update_run_file,
    verify_run_file,
)
from ..io.snapshot import Snapshot
from .config import SimulationConfig
from .initial import InitialState, check_overlaps, load_initial, square_lattice
from .model import MAX_OVERLAP_FRACTION
from .schedule import Event, build_events, disk_area, inner_size

if TYPE_CHECKING:
    from .engine import Engine

__all__ = ["RunSummary", "simulate", "resume_run", "Start", "prepare_initial", "make_engine",
           "take_snapshot", "CornerCrushWarning"]

#: Walls modes of :func:`simulate`.
WALL_MODES = ("box", "none", "snapshot")

#: Default least time between rewrites of the run file [s] (see :func:`simulate`).
FLUSH_SECONDS = defaults.FLUSH_SECONDS

#: Peak memory of a run per disk [bytes]: engine state, neighbour list, snapshot copies
#: (measured: 1.15 kB per disk between N = 20,000 and 200,000).
BYTES_PER_DISK = 1200

#: Kinetic energy beyond this many times (initial KE + an elastic-energy scale) is a blow-up.
KE_RUNAWAY_FACTOR = 10.0


class CornerCrushWarning(UserWarning):
    """A disk wedged in a corner pocket overlaps a wall disk beyond the overlap limit (rigid
    rows with static friction, ``docs/model.md`` "Walls"); the run continues."""


@dataclass
class RunSummary:
    """What a call of :func:`simulate` or :func:`resume_run` did.

    Attributes
    ----------
    path : Path
        The run file.
    status : str
        ``"complete"`` or ``"interrupted"`` (a failed run raises instead).
    step : int
        Step the run stopped at.
    end_step : int
        Step at which the run is complete.
    snapshots : int
        Number of snapshots in the file.
    signal : str
        Name of the signal that interrupted the run ("" if none).
    """

    path: Path
    status: str
    step: int
    end_step: int
    snapshots: int
    signal: str = ""

    @property
    def complete(self) -> bool:
        """Whether the run reached its end."""
        return self.status == "complete"


# --------------------------------------------------------------------------- set-up


def _parse_walls(walls: Sequence[float] | np.ndarray) -> np.ndarray:
    arr = np.asarray(walls, dtype=np.float64).reshape(-1)
    text = ",".join(f"{v:g}" for v in arr)
    if arr.shape != (4,) or not np.all(np.isfinite(arr)):
        raise InputError(
            f"box must be 4 finite numbers x_left,x_right,y_bottom,y_top, got {text}"
        )
    if not (arr[1] - arr[0] > 1.0 and arr[3] - arr[2] > 1.0):
        raise InputError(
            f"box {text}: need x_right - x_left > 1 and y_top - y_bottom > 1 (the values "
            "are wall-disk centre lines; the box inside is one wall-disk diameter smaller)"
        )
    return arr


def prepare_initial(
    config: SimulationConfig,
    *,
    init: str | Path | InitialState | None = None,
    walls: str | None = None,
    box: Sequence[float] | None = None,
    allow_overlap: bool = False,
) -> "Start":
    """The initial state of a run, its walls, and the config with ``n`` set to its size.

    Parameters
    ----------
    config : SimulationConfig
    init : path, InitialState or None
        None: the paper's square lattice from ``config``. A path: CSV or forcetopo HDF5 (see
        :func:`~forcetopo.simulate.initial.load_initial`).
    walls : {"box", "none", "snapshot"} or None
        ``"none"``: open box. ``"box"``: walls at ``box`` (or the lattice's own box).
        ``"snapshot"``: the walls stored with an HDF5 init snapshot. None picks ``"box"`` for
        the lattice or when ``box`` is given, else ``"snapshot"`` if the init file has walls.
    box : 4 floats, optional
        Wall centre lines ``x_left, x_right, y_bottom, y_top`` [d_ave].
    allow_overlap : bool
        Accept initial overlaps up to 40 % of the smaller diameter (HDF5 snapshots of a
        compressed packing always are).

    Returns
    -------
    Start
        ``state.walls`` is None for an open box; ``rho_start`` NaN then.
    """
    if walls is not None and walls not in WALL_MODES:
        raise InputError(f"walls={walls!r} is not one of {', '.join(WALL_MODES)}")
    box_arr = _parse_walls(box) if box is not None else None
    if init is None:
        _check_memory(config.n)
    if box_arr is not None and walls in ("none", "snapshot"):
        raise InputError(f"--box contradicts --walls {walls}: drop --box, or use --walls box")
    if init is None:
        if walls == "snapshot":
            raise InputError("--walls snapshot needs --init FILE.h5 (a snapshot with walls)")
        state, rho_start = square_lattice(
            config.n, rp=config.rp, rho0=config.rho0, v_init=config.v_init, rng=config.seed
        )
        if walls == "none":
            state.walls = None
        elif box_arr is not None:
            state.walls = box_arr
        walls = walls or "box"
        from_snapshot = False
    else:
        given = isinstance(init, InitialState)
        state = dataclasses.replace(init) if given else load_initial(init)
        from_snapshot = not given and state.walls is not None  # only HDF5 files carry walls
        if walls is None:
            has_walls = state.walls is not None
            walls = "box" if box_arr is not None else ("snapshot" if has_walls else None)
            if walls is None:
                raise InputError(
                    f"init file {state.source!r} has no walls: give --box x_left,x_right,"
                    "y_bottom,y_top or --walls none (open box)"
                )
        if walls == "none":
            state.walls = None
        elif walls == "box":
            if box_arr is None:
                raise InputError("--walls box with --init needs --box x_left,x_right,y_bottom,y_top")
            state.walls = box_arr
        elif state.walls is None:
            raise InputError(
                f"--walls snapshot: init file {state.source!r} stores no walls; give --box or "
                "--walls none"
            )
        if state.n != config.n:
            config = config.replace(n=state.n)
    if walls == "snapshot" and state.wall_reference is not None:
        _warn_affine_rows_restart(state)
    max_fraction = 0.4 if (allow_overlap or from_snapshot) else 0.0
    check_overlaps(
        state.positions, state.radii, state.walls, max_fraction=max_fraction,
        source=f"initial configuration ({state.source})",
    )
    if state.walls is None:
        rho_start = math.nan
    else:
        lx, ly = inner_size(state.walls)
        rho_start = disk_area(state.radii) / (lx * ly)
    return Start(config, state, rho_start, walls)


def _warn_affine_rows_restart(state: InitialState) -> None:
    """A snapshot of an affine-row run starts with touching rows: say how far they jump."""
    ref = state.wall_reference
    lx, ly = state.walls[1] - state.walls[0], state.walls[3] - state.walls[2]
    # the left/right rows had spacing ly / ly_ref, the bottom/top rows lx / lx_ref; their disks
    # at the perpendicular walls (half a side out) move the most
    jump = max((1.0 - ly / (ref[3] - ref[2])) * ly, (1.0 - lx / (ref[1] - ref[0])) * lx) / 2.0
    if jump > 1e-9:
        warnings.warn(
            f"{state.source} comes from a run with affine wall rows, compressed there; this run "
            f"starts its rows touching at the snapshot's walls, so wall disks near the corners "
            f"move by up to {jump:.2g} d_ave at the start; to continue that run exactly use "
            "--resume on its file",
            stacklevel=3,
        )


@dataclass
class Start:
    """Everything :func:`prepare_initial` decides about the start of a run.

    Attributes
    ----------
    config : SimulationConfig
        With ``n`` equal to the number of disks.
    state : InitialState
    rho_start : float
        Packing fraction at step 0 (NaN for an open box).
    walls : str
        The walls mode used: ``"box"``, ``"none"`` or ``"snapshot"``.
    """

    config: SimulationConfig
    state: InitialState
    rho_start: float
    walls: str


def _check_output(out: Path, *, overwrite: bool) -> None:
    """Refuse an output path that cannot take a new run file (before anything is computed)."""
    if out.is_dir():
        raise InputError(
            f"output {str(out)!r} is a directory; give a file name, e.g. --out {out / 'run.h5'}"
        )
    if out.exists() and not overwrite:
        raise InputError(
            f"output file {str(out)!r} exists; continue it with --resume, or pass --overwrite"
        )
    if not out.parent.is_dir():
        raise InputError(f"output directory {str(out.parent)!r} does not exist; create it first")
    probe = out.with_name(f".{out.name}.probe-{os.getpid()}")
    try:
        probe.open("xb").close()
        probe.unlink()
    except OSError as exc:  # read-only, no permission, full: an I/O error naming it (exit 1)
        raise OSError(exc.errno, exc.strerror or str(exc), str(out.parent)) from None


def make_engine(config: SimulationConfig, state: InitialState, *, threads: int = 1) -> "Engine":
    """An :class:`~forcetopo.simulate.engine.Engine` for ``state`` with the parameters of ``config``.

    ``threads`` > 1 runs the engine's kernels on that many threads from
    :data:`~forcetopo.simulate.engine.MIN_THREADED_N` disks on (same bits).
    """
    from .engine import Engine

    return Engine(
        state.positions,
        state.radii,
        velocities=state.velocities,
        angular_velocities=state.angular_velocities,
        kn=config.kn,
        kt=config.kt,
        e_n=config.e_n,
        mu=config.mu,
        dt=config.dt,
        walls=state.walls,
        wall_speed=config.vc if state.walls is not None else 0.0,
        threads=threads,
        wall_rows=config.wall_rows,
    )


def take_snapshot(engine: "Engine", event: Event | None = None) -> Snapshot:
    """The engine's current state as a :class:`~forcetopo.io.Snapshot`.

    ``force`` is the engine's averaged force if steps were accumulated, else the instant force.
    """
    pairs, fn, ft = engine.contacts()
    instant = engine.instant_force()
    averaged = engine.averaged_force() if engine.accumulated_steps > 0 else instant.copy()
    return Snapshot(
        rho=float(engine.packing_fraction()),
        step=int(engine.step),
        time=float(engine.time),
        positions=engine.positions,
        radii=engine.radii,
        velocities=engine.velocities,
        angular_velocities=engine.angular_velocities,
        force=averaged,
        force_instant=instant,
        contacts=pairs,
        contact_normal_force=fn,
        contact_tangential_force=ft,
        wall_positions=np.asarray(engine.wall_positions, dtype=np.float64),
        exposure_steps=int(engine.accumulated_steps),
        kind=event.kind if event is not None else "",
        rho_target=event.rho_target if event is not None else math.nan,
    )


def _check_run_options(*, threads: int, flush_seconds: float) -> None:
    if isinstance(threads, bool) or not (isinstance(threads, int) and threads >= 1):
        raise InputError(f"threads={threads!r} is invalid: give a positive integer (1 = serial)")
    if not flush_seconds >= 0.0:  # NaN too
        raise InputError(
            f"flush_seconds={flush_seconds!r} is invalid: give seconds >= 0 (0 = write every "
            "snapshot at once; default 30)"
        )


def _available_memory() -> int | None:
    """Bytes of memory available to new allocations (Linux ``MemAvailable``), or None."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _check_memory(n: int) -> None:
    """Refuse a run that cannot fit in memory (instead of being killed by the OS)."""
    need = n * BYTES_PER_DISK
    available = _available_memory()
    if available is not None and need > available:
        raise InputError(
            f"n={n:,} needs about {need / 1e9:.3g} GB of memory and {available / 1e9:.3g} GB "
            f"are available; use at most n={available // BYTES_PER_DISK:,}"
        )


def _schedule(config: SimulationConfig, walls0: np.ndarray | None, area: float) -> list[Event]:
    """The run's snapshots; packing-fraction targets apply only to walls that move."""
    moving = walls0 is not None and config.vc > 0.0
    return build_events(config, walls0=walls0, area=area, moving=moving)


def _ke_limit(config: SimulationConfig, ke0: float) -> float:
    """Kinetic energy beyond which the run has blown up.

    Compression stores elastic energy of order ``kn x**2 / 2`` per contact with overlaps ``x``
    of a few percent of a diameter; even releasing all of it at overlaps of 10 % on every disk
    gives ``0.5 kn 0.01 N``. Ten times that plus the initial kinetic energy cannot be reached
    by the physics, while a numerical instability grows exponentially past it.
    """
    return KE_RUNAWAY_FACTOR * (ke0 + 0.5 * config.kn * 0.1**2 * config.n)


# --------------------------------------------------------------------------- the loop


def _checkpoint(engine: "Engine", snapshots: int, ke_limit: float) -> Checkpoint:
    return Checkpoint(
        attrs={"step": int(engine.step), "snapshot_count": int(snapshots), "ke_limit": ke_limit},
        state=engine.get_state(),
    )


def _drive(
    engine: "Engine",
    config: SimulationConfig,
    events: list[Event],
    path: Path,
    *,
    snapshots: int,
    ke_limit: float,
    progress: bool | None,
    flush_seconds: float,
    max_wall_overlap: float = 0.0,
) -> RunSummary:
    end_step = events[-1].step
    index = next((i for i, ev in enumerate(events) if ev.step > engine.step), len(events))
    bar = ProgressBar(end_step, start=engine.step, enabled=None if progress is not False else False)
    hint = (f"(dt={config.dt:g}, kn={config.kn:g}, vc={config.vc:g}); use a smaller dt or vc, "
            "or a larger kn")
    pending: list[Snapshot] = []
    last_flush = time.monotonic()
    worst_wall = float(max_wall_overlap)  # largest bulk-wall overlap seen at a health check

    def flush(*, checkpoint: bool = True, attrs: dict | None = None) -> None:
        # pending snapshots, the checkpoint of the current state and the status in one rewrite
        nonlocal snapshots, pending, last_flush
        count = snapshots + len(pending)
        attrs = {**(attrs or {}), "max_wall_overlap": worst_wall}
        try:
            snapshots = update_run_file(
                path, snapshots=pending, attrs=attrs,
                checkpoint=_checkpoint(engine, count, ke_limit) if checkpoint else None,
            )
        except OSError as exc:
            bar.close()
            raise ForcetopoError(
                f"cannot write {str(path)!r} at step {engine.step} ({exc.strerror or exc}); the "
                f"file is intact as of its last checkpoint: free space and continue with "
                f"--resume {path}"
            ) from None
        pending = []
        last_flush = time.monotonic()

    def fail(message: str):
        bar.close()
        flush(checkpoint=False, attrs={"status": "failed", "status_message": message})
        raise SimulationError(message + f"; the {snapshots} snapshots written so far are in {path}")

    with catch_signals() as stop:
        try:
            while index < len(events):
                ev = events[index]
                step = engine.step
                accumulate = step >= ev.window_start
                if step == ev.window_start:
                    engine.reset_accumulator()
                target = ev.step if accumulate else ev.window_start
                limits = [target]
                for every in (config.check_every, config.checkpoint_every):
                    if every > 0:
                        limits.append((step // every + 1) * every)
                engine.run(min(limits) - step, accumulate=accumulate)
                step = engine.step
                if step % config.check_every == 0 or step == ev.step:
                    try:
                        ov = engine.check_health()
                    except SimulationError as exc:
                        fail(str(exc))
                    wall_ov = max(ov.wall, ov.corner)
                    if ov.corner > MAX_OVERLAP_FRACTION >= worst_wall:
                        warnings.warn(_corner_crush_message(engine, ov.corner),
                                      CornerCrushWarning, stacklevel=3)
                    worst_wall = max(worst_wall, wall_ov)
                    ke = engine.kinetic_energy()
                    if not ke <= ke_limit:
                        fail(f"kinetic energy {ke:.4g} at step {step} exceeds {ke_limit:.4g}, "
                             f"growing without bound {hint}")
                if step == ev.step:
                    pending.append(take_snapshot(engine, ev))
                    index += 1
                if index == len(events):
                    bar.update(step, force=True, rho=float(engine.packing_fraction()),
                               Z=float(engine.coordination()))
                    break
                periodic = config.checkpoint_every > 0 and step % config.checkpoint_every == 0
                if periodic or (pending and time.monotonic() - last_flush >= flush_seconds):
                    flush()
                if stop.signal:
                    bar.close()
                    flush(attrs={"status": "interrupted",
                                 "status_message": f"stopped by {stop.signal} at step {step}"})
                    return RunSummary(path, "interrupted", step, end_step, snapshots, stop.signal)
                if bar.due():
                    bar.update(step, rho=float(engine.packing_fraction()),
                               Z=float(engine.coordination()))
        finally:
            bar.close()
    flush(attrs={"status": "complete", "status_message": ""})
    return RunSummary(path, "complete", engine.step, end_step, snapshots, "")


def _corner_crush_message(engine: "Engine", overlap: float) -> str:
    return (
        f"a disk wedged in a corner pocket overlaps a wall disk by {100 * overlap:.0f}% of its "
        f"diameter at rho={engine.packing_fraction():.3f} (step {engine.step}): with rigid wall "
        "rows the rows slide through each other at the corners and a disk held there by static "
        "friction is crushed (docs/model.md, 'Walls'). The run continues (the file's "
        "max_wall_overlap records the worst); to avoid it use the default --wall-rows affine "
        "(wall_rows = \"affine\")"
    )


def simulate(
    config: SimulationConfig,
    out: str | Path,
    *,
    init: str | Path | InitialState | None = None,
    walls: str | None = None,
    box: Sequence[float] | None = None,
    allow_overlap: bool = False,
    overwrite: bool = False,
    progress: bool | None = True,
    flush_seconds: float = FLUSH_SECONDS,
    threads: int = 1,
    resume: bool = False,
) -> RunSummary:
    """Run a compression (or a fixed-length run) and write its snapshots to ``out``.

    Parameters
    ----------
    config : SimulationConfig
        Run parameters (``n`` is replaced by the size of an ``init`` configuration).
    out : str or Path
        HDF5 file to write (``docs/file-format.md``); refused if it exists unless ``overwrite``.
    init, walls, box, allow_overlap
        Initial configuration and walls, see :func:`prepare_initial`.
    overwrite : bool
        Replace an existing ``out``.
    progress : bool or None
        Draw a progress bar on stderr when it is a terminal (False: never).
    flush_seconds : float
        Least wall-clock time between rewrites of the file [s]: snapshots are kept in memory
        and written together with a checkpoint at most this often (0: at every snapshot), and
        always at checkpoints, on Ctrl-C / SIGTERM, on failure and at the end. A crash
        (``kill -9``, power loss) loses at most this much work; the file stays consistent.
    threads : int
        Threads for the engine (results are bit-identical for any count; used from
        :data:`~forcetopo.simulate.engine.MIN_THREADED_N` disks on, and faster only with a
        free core per thread).
    resume : bool
        Continue the run already in ``out`` instead (``config`` and the other arguments are
        then ignored: the file's own parameters are used). Same as :func:`resume_run`.

    Returns
    -------
    RunSummary

    Raises
    ------
    InputError
        Bad parameters, init file or walls; ``out`` exists (without ``overwrite``), is a
        directory or cannot be created; the run would not fit in memory. Raised before
        anything is written.
    SimulationError
        Numerical blow-up; the file keeps the snapshots written so far, marked ``failed``.
    ForcetopoError
        Writing the file failed mid-run (disk full, ...); the file is intact as of its last
        rewrite and can be resumed.
    """
    out = Path(out)
    if resume:
        return resume_run(out, progress=progress, flush_seconds=flush_seconds, threads=threads)
    _check_run_options(threads=threads, flush_seconds=flush_seconds)
    _check_output(out, overwrite=overwrite)
    start = prepare_initial(config, init=init, walls=walls, box=box, allow_overlap=allow_overlap)
    config, state, rho_start = start.config, start.state, start.rho_start
    area = disk_area(state.radii)
    walls0 = state.walls
    events = _schedule(config, walls0, area)
    engine = make_engine(config, state, threads=threads)
    ke_limit = _ke_limit(config, engine.kinetic_energy())
    try:
        create_run_file(
            out,
            config=config.to_dict(),
            attrs={
                "status": "running",
                "status_message": "",
                "init": state.source,
                "walls": start.walls,
                "initial_wall_positions": walls0 if walls0 is not None else np.full(4, np.nan),
                "rho_start": rho_start,
                "disk_area": area,
                "end_step": events[-1].step,
                "max_wall_overlap": 0.0,
            },
            checkpoint=_checkpoint(engine, 0, ke_limit),
        )
    except OSError as exc:
        raise InputError(
            f"cannot create output file {str(out)!r} ({exc.strerror or exc}); choose a writable "
            "directory"
        ) from None
    return _drive(engine, config, events, out, snapshots=0, ke_limit=ke_limit, progress=progress,
                  flush_seconds=flush_seconds)


def resume_run(
    path: str | Path,
    *,
    progress: bool | None = True,
    flush_seconds: float = FLUSH_SECONDS,
    threads: int = 1,
) -> RunSummary:
    """Continue an interrupted run from the checkpoint in its file.

    The parameters, walls and schedule are those stored in the file; the continuation is bit
    for bit what the uninterrupted run would have produced.

    Raises
    ------
    InputError
        If the file is missing, not a run file, has no checkpoint or an inconsistent one
        (:class:`~forcetopo.errors.FormatError`), or the run failed.
    SimulationError, ForcetopoError
        As for :func:`simulate`.
    """
    from .engine import Engine

    _check_run_options(threads=threads, flush_seconds=flush_seconds)
    path = Path(path)
    config_dict, attrs = read_run_attrs(path)
    status = attrs.get("status", "")
    count = snapshot_count(path)
    if status == "complete":
        step = int(attrs.get("end_step", 0))
        return RunSummary(path, "complete", step, step, count, "")
    if status == "failed":
        raise InputError(
            f"run {str(path)!r} failed ({attrs.get('status_message', '')}); resuming would fail "
            "again: start a new run with a smaller dt or vc"
        )
    checkpoint = read_checkpoint(path)
    if checkpoint is None:
        raise FormatError(f"run file {str(path)!r} has no checkpoint to resume from")
    verify_run_file(path)  # every checksum: damage is refused, not carried forward
    from .. import __version__

    written_by = attrs.get("forcetopo_version", "")
    if written_by != __version__:
        warnings.warn(
            f"{str(path)!r} was started by forcetopo {written_by}, this is {__version__}: the "
            "continuation is valid physics but need not be bit-identical to an uninterrupted run",
            stacklevel=2,
        )
    config = SimulationConfig.from_dict(config_dict, source=f"{str(path)!r}")
    walls0 = np.asarray(attrs["initial_wall_positions"], dtype=np.float64)
    walls0 = walls0 if np.all(np.isfinite(walls0)) else None
    events = _schedule(config, walls0, float(attrs["disk_area"]))
    engine = Engine.from_state(checkpoint.state, threads=threads)
    done = int(checkpoint.attrs["snapshot_count"])
    expected = sum(1 for ev in events if ev.step <= engine.step)
    if done != expected or count != done:
        raise FormatError(
            f"run file {str(path)!r}: checkpoint at step {engine.step} records {done} snapshots, "
            f"the schedule {expected} and the file {count}; the file is inconsistent"
        )
    remove_stale_temp_files(path)
    update_run_file(path, attrs={"status": "running", "status_message": ""})
    return _drive(
        engine, config, events, path, snapshots=done,
        ke_limit=float(checkpoint.attrs["ke_limit"]), progress=progress,
        flush_seconds=flush_seconds, max_wall_overlap=float(attrs.get("max_wall_overlap", 0.0)),
    )
