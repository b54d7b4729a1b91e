"""One realization of an ensemble: simulate (or resume, or skip), then measure every snapshot.

:func:`run_realization` is what a pool process or a Dask worker executes. It takes a
:class:`RealizationTask` (plain data, cheap to send) and returns a :class:`RealizationResult`;
the measures themselves go to a small HDF5 file next to the run file, which the reduction
reads, so nothing large travels back to the coordinator.

What it does, in order:

1. If the measures file exists and was made from the same parameters, nothing (``skipped``).
2. If the run file exists: complete -> use it; interrupted or killed mid-run -> resume it from
   its checkpoint (bit-identical to an uninterrupted run); failed -> report. Otherwise simulate.
3. Compute :func:`forcetopo.measures.snapshot_measures` for each packing-fraction snapshot and
   write them, atomically, to the measures file.

Ordinary errors are returned as a failed result (``retryable`` says whether another attempt
could help) rather than raised, so a pool or cluster only ever loses a realization when its
process dies.
"""

from __future__ import annotations

import errno
import functools
import json
import os
import socket
import threading
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .._signals import watching
from .. import defaults
from ..errors import ForcetopoError, InputError, SimulationError
from ..io.integrity import DamagedFileError
from ._h5 import open_checked, text
from .damage import drop_good, keep_good, measures_problem, repair_run_file
from .heartbeat import Beating, Superseded

__all__ = [
    "MEASURES_FORMAT",
    "MEASURES_VERSION",
    "RealizationTask",
    "RealizationResult",
    "run_realization",
    "measures_file_matches",
    "read_realization_measures",
    "RealizationMeasures",
]

#: ``format`` root attribute of a per-realization measures file, and its version.
MEASURES_FORMAT = "forcetopo-realization-measures"
MEASURES_VERSION = (1, 1)

#: Exit status of a pool process stopped by SIGTERM after it checkpointed its run.
SIGTERM_EXIT = 128 + 15


@dataclass(frozen=True)
class RealizationTask:
    """Everything a worker needs for one realization (picklable plain data).

    Attributes
    ----------
    index : int
        Realization number in its ensemble.
    config : dict
        :meth:`SimulationConfig.to_dict` of this realization (its own seed included).
    run_path, measures_path, worker_path : str
        Files of this realization (see :class:`~forcetopo.ensemble.layout.EnsembleLayout`).
    measure_params : dict
        ``thresholds``, ``resolution``, ``min_hole_area``, ``force_bins``, ``r_bins`` (lists
        and numbers) for :func:`forcetopo.measures.snapshot_measures`.
    flush_seconds : float
        Least time between rewrites of the run file [s] (a crash loses at most this much).
    in_pool : bool
        Running in a local pool process: exit the process after a SIGTERM checkpoint (the pool
        is being torn down) instead of returning.
    token : str
        Name of this attempt, written with each heartbeat (:mod:`.heartbeat`; "" for none).
    heartbeat_seconds : float
        Least time between heartbeats [s].
    """

    index: int
    config: dict
    run_path: str
    measures_path: str
    worker_path: str
    measure_params: dict
    flush_seconds: float = defaults.FLUSH_SECONDS
    in_pool: bool = False
    token: str = ""
    heartbeat_seconds: float = 5.0


@dataclass
class RealizationResult:
    """What one attempt at a realization did.

    Attributes
    ----------
    index : int
    status : str
        ``"done"`` (measures file written or already there), ``"failed"`` or ``"interrupted"``
        (stopped by a signal; resumes next time).
    retryable : bool
        For a failure: whether another attempt could succeed (False for a numerical blow-up
        or inconsistent files, which fail the same way again).
    error : str
        One line describing the failure ("" otherwise).
    skipped : bool
        The measures file was already complete: nothing was computed.
    resumed_from_step : int
        Step of the checkpoint the simulation continued from (0: started afresh; -1: no
        simulation ran in this attempt).
    sim_seconds, measures_seconds : float
        Wall time spent simulating and measuring in this attempt [s].
    cpu_seconds : float
        CPU time of this attempt's thread [s].
    snapshots : int
        Packing-fraction snapshots measured.
    worker : str
        ``host:pid`` that ran it.
    notes : list of str
        One line per damaged file found and redone (:mod:`.damage`).
    unwritable : str
        The file that could not be written (a full disk, an unwritable directory) and why
        ("" otherwise); the run file keeps its last good checkpoint.
    """

    index: int
    status: str
    retryable: bool = False
    error: str = ""
    skipped: bool = False
    resumed_from_step: int = -1
    sim_seconds: float = 0.0
    measures_seconds: float = 0.0
    cpu_seconds: float = 0.0
    snapshots: int = 0
    worker: str = ""
    notes: list[str] = field(default_factory=list)
    unwritable: str = ""


class Unwritable(Exception):
    """A file of the realization could not be written: ``where`` is its path and the reason."""

    def __init__(self, path: str | Path, exc: BaseException) -> None:
        reason = getattr(exc, "strerror", None) or str(exc) or type(exc).__name__
        super().__init__(f"{str(path)!r} ({reason})")
        self.where = f"{str(path)!r} ({reason})"


#: Bytes per disk that one rewrite of a run file may add (a snapshot and the checkpoint), and
#: the free space kept in reserve besides [bytes].
GROWTH_PER_DISK = 256
RESERVE_BYTES = 1 << 20


def check_room(run_path: str | Path, n: int) -> None:
    """Raise :class:`Unwritable` if the next rewrite of the run file cannot fit: the driver
    rewrites it as a copy (its size plus a snapshot and a checkpoint), and HDF5 does not fail
    cleanly when a write is refused half-way. Checks the free space of its filesystem and
    this process's file-size limit (``RLIMIT_FSIZE``); the run file keeps its checkpoint."""
    path = Path(run_path)
    try:
        size = path.stat().st_size
        vfs = os.statvfs(path.parent)
    except OSError:
        return
    need = size + GROWTH_PER_DISK * int(n)
    if vfs.f_bavail * vfs.f_frsize < need + RESERVE_BYTES:
        raise Unwritable(path, OSError(errno.ENOSPC, os.strerror(errno.ENOSPC)))
    try:
        import resource

        limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    except (ImportError, OSError, ValueError):  # pragma: no cover - not POSIX
        return
    if limit != resource.RLIM_INFINITY and need > limit:
        raise Unwritable(path, OSError(errno.EFBIG, os.strerror(errno.EFBIG)))


#: errno values that mean "no room, or no permission, to write here".
_STORAGE_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS, errno.EACCES,
                   errno.EPERM}


def _storage_failure(exc: BaseException) -> OSError | None:
    """The OSError behind a write refused for want of room or permission (the simulation
    driver reports one as a ForcetopoError whose context is the OSError; HDF5 names the
    errno only in its message), or None for any other failure."""
    import re

    if isinstance(exc, ForcetopoError) and isinstance(exc.__context__, OSError):
        exc = exc.__context__
    if not isinstance(exc, OSError):
        return None
    code = exc.errno
    if code is None:
        found = re.search(r"errno = (\d+)", str(exc))
        code = int(found[1]) if found else None
    if code not in _STORAGE_ERRNOS:
        return None
    return exc if exc.strerror else OSError(code, os.strerror(code))


@dataclass
class RealizationMeasures:
    """The per-snapshot measures of one realization, read back from its measures file.

    Attributes
    ----------
    index : int
    seed : int
    rho_target : (S,) ndarray of float64
        Packing-fraction target of each measured snapshot.
    values : dict of str to ndarray
        For each :data:`forcetopo.measures.MEASURE_KEYS` entry, the stack over snapshots:
        shape ``(S,)`` for scalars, ``(S, T)`` over thresholds, ``(S, bins)`` over bins.
    attrs : dict
        Root attributes (timings, worker, ...).
    """

    index: int
    seed: int
    rho_target: np.ndarray
    values: dict[str, np.ndarray]
    attrs: dict[str, Any] = field(default_factory=dict)


def _params_json(params: Mapping[str, Any]) -> str:
    return json.dumps(dict(params), sort_keys=True)


def canonical_config(config: Mapping[str, Any]) -> dict[str, Any]:
    """``config`` with every SimulationConfig field present (defaults filled in), so that a
    file written before a field existed compares equal when that field has its default.
    Unknown keys (a newer forcetopo) are left as they are."""
    from ..errors import InputError
    from ..simulate.config import SimulationConfig

    try:
        return SimulationConfig.from_dict(dict(config), source="config").to_dict()
    except InputError:
        return dict(config)


def _config_json(config: Mapping[str, Any]) -> str:
    return json.dumps(canonical_config(config), sort_keys=True)


def measures_file_matches(task: RealizationTask) -> bool:
    """Whether the task's measures file is complete and made from the task's parameters."""
    path = Path(task.measures_path)
    if not path.exists():
        return False
    import h5py

    try:
        with h5py.File(path, "r") as f:
            attrs = f.attrs
            return (
                text(attrs.get("format")) == MEASURES_FORMAT
                and _config_json(json.loads(text(attrs.get("config")))) ==
                _config_json(task.config)
                and text(attrs.get("measure_params")) == _params_json(task.measure_params)
                and _has_every_measure(f)
            )
    except (OSError, TypeError, ValueError, KeyError, RuntimeError):  # damaged: measured again
        return False


def _has_every_measure(f) -> bool:
    """Whether a measures file holds every measure of this version (an older file without
    the persistence measures is measured again from its complete run file)."""
    from ..measures import MEASURE_KEYS

    return "measures" in f and set(MEASURE_KEYS) <= set(f["measures"])


def measures_file_damage(task: RealizationTask) -> str:
    """One line if the task's measures file exists but does not read back, or a checksum of
    it fails ("" otherwise).

    Raises
    ------
    FormatVersionError
        The file is of a newer major format version: refused, not overwritten (upgrade
        forcetopo, or move the file away).
    """
    path = Path(task.measures_path)
    if not path.is_file():
        return ""
    problem = measures_problem(path, read_realization_measures, format_name=MEASURES_FORMAT,
                               version=MEASURES_VERSION)
    return f"{path.name} is damaged ({problem}); realization measured again" if problem else ""


def measures_done(task: RealizationTask) -> bool:
    """The task's measures file is there, made from its parameters, and reads back."""
    return measures_file_matches(task) and not measures_file_damage(task)


def _limit_threads() -> None:
    """One Numba thread for this thread (an ensemble is parallel over realizations)."""
    try:
        import numba

        numba.set_num_threads(1)
    except Exception:  # pragma: no cover - a Numba without a threading layer
        pass


def _worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def _release_note(task: RealizationTask) -> None:
    """Remove the worker note, unless another attempt has taken it over."""
    from .heartbeat import clear_stop, read_note, stop_order

    found = read_note(task.worker_path)
    if found is not None and task.token and found[2] != task.token:
        return
    if task.token and stop_order(task.worker_path, task.token) == "stop":
        clear_stop(task.worker_path)  # done with: the next attempt has another token anyway
    try:
        os.unlink(task.worker_path)
    except OSError:
        pass


def _simulate(task: RealizationTask, result: RealizationResult) -> str:
    """Bring the run file to completion; returns the run's final status."""
    from ..io.hdf5 import read_checkpoint, read_run_attrs
    from ..simulate.config import SimulationConfig
    from ..simulate.run import resume_run, simulate

    run_path = Path(task.run_path)
    t0 = time.perf_counter()
    if run_path.exists():
        note = repair_run_file(run_path)
        if note:
            result.notes.append(note)
    if run_path.exists():
        config, attrs = read_run_attrs(run_path)
        if _config_json(config) != _config_json(task.config):
            mine, theirs = canonical_config(task.config), canonical_config(config)
            differing = sorted(k for k in set(mine) | set(theirs)
                               if mine.get(k) != theirs.get(k))
            raise InputError(
                f"{str(run_path)!r} was made with other parameters ({', '.join(differing)}) "
                "than this ensemble's manifest; move it away to recompute it"
            )
        status = attrs.get("status", "")
        if status == "complete":
            return "complete"
        checkpoint = read_checkpoint(run_path)
        result.resumed_from_step = int(checkpoint.attrs.get("step", 0)) if checkpoint else 0
        run = functools.partial(resume_run, run_path, progress=False,
                                flush_seconds=task.flush_seconds)
    else:
        config = SimulationConfig.from_dict(task.config, source="ensemble manifest")
        result.resumed_from_step = 0
        run = functools.partial(simulate, config, run_path, progress=False,
                                flush_seconds=task.flush_seconds)
    try:
        summary = run()
    except (OSError, ForcetopoError) as exc:
        cause = _storage_failure(exc)
        if cause is None or isinstance(exc, (SimulationError, InputError)):
            raise
        raise Unwritable(run_path, cause) from None
    result.sim_seconds += time.perf_counter() - t0
    if summary.status == "interrupted":
        keep_good(run_path)  # as good as it gets: just written, checkpoint and all
        if task.in_pool and summary.signal == "SIGTERM":
            # the pool is being torn down: the checkpoint is on disk, leave now
            os._exit(SIGTERM_EXIT)
        result.status = "interrupted"
        result.error = f"stopped by {summary.signal} at step {summary.step:,}"
    return summary.status


def _measure(task: RealizationTask, result: RealizationResult, beat=lambda: "") -> None:
    """Measure every packing-fraction snapshot of the run and write the measures file."""
    from ..io.hdf5 import iter_snapshots, read_run_attrs
    from ..measures import MEASURE_KEYS, CompressionDiagrams, friction_of, snapshot_measures

    t0 = time.perf_counter()
    params = task.measure_params
    friction = friction_of(task.config)
    kwargs = dict(
        friction=friction,
        thresholds=np.asarray(params["thresholds"], dtype=np.float64),
        resolution=float(params["resolution"]),
        min_hole_area=params["min_hole_area"],
        force_bins=np.asarray(params["force_bins"], dtype=np.float64),
        r_bins=np.asarray(params["r_bins"], dtype=np.float64),
        compression=CompressionDiagrams(),  # rate of change between consecutive snapshots
    )
    rows: dict[str, list[np.ndarray]] = {key: [] for key in MEASURE_KEYS}
    targets, steps, rhos = [], [], []
    for snap in iter_snapshots(task.run_path):
        if snap.kind != "rho":
            continue
        beat()
        values = snapshot_measures(snap, **kwargs)
        missing = set(MEASURE_KEYS) - set(values)
        if missing:
            raise RuntimeError(f"snapshot_measures returned no {sorted(missing)}")
        for key in MEASURE_KEYS:
            rows[key].append(np.asarray(values[key]))
        targets.append(snap.rho_target)
        steps.append(snap.step)
        rhos.append(snap.rho)
    if not targets:
        raise InputError(f"{task.run_path!r} has no packing-fraction snapshots to measure")
    stacks = {key: np.stack(rows[key]) for key in MEASURE_KEYS}
    _, run_attrs = read_run_attrs(task.run_path)
    result.measures_seconds += time.perf_counter() - t0
    result.snapshots = len(targets)
    _write_measures(task, stacks, np.asarray(targets, dtype=np.float64),
                    np.asarray(steps, dtype=np.int64), np.asarray(rhos, dtype=np.float64),
                    friction=friction, run_version=str(run_attrs.get("forcetopo_version", "")),
                    result=result)


def _write_measures(task: RealizationTask, stacks: dict[str, np.ndarray], targets: np.ndarray,
                    steps: np.ndarray, rhos: np.ndarray, *, friction: str, run_version: str,
                    result: RealizationResult) -> None:
    """Write the measures file: checksummed, built in memory, written in one atomic step."""
    from .. import __version__
    from .._atomic import remove_stale_temp_files
    from ..io.integrity import create_dataset, write_hdf5

    path = Path(task.measures_path)
    remove_stale_temp_files(path)

    def build(f) -> None:
        f.attrs["format"] = MEASURES_FORMAT
        f.attrs["format_version"] = f"{MEASURES_VERSION[0]}.{MEASURES_VERSION[1]}"
        f.attrs["forcetopo_version"] = __version__
        f.attrs["run_forcetopo_version"] = run_version
        f.attrs["index"] = np.int64(task.index)
        f.attrs["seed"] = np.int64(task.config["seed"])
        f.attrs["config"] = _config_json(task.config)
        f.attrs["measure_params"] = _params_json(task.measure_params)
        f.attrs["friction"] = friction
        f.attrs["run_file"] = Path(task.run_path).name
        f.attrs["resumed_from_step"] = np.int64(result.resumed_from_step)
        f.attrs["sim_seconds"] = np.float64(result.sim_seconds)
        f.attrs["measures_seconds"] = np.float64(result.measures_seconds)
        f.attrs["worker"] = result.worker
        create_dataset(f, "rho_target", targets)
        create_dataset(f, "rho", rhos)
        create_dataset(f, "step", steps)
        g = f.create_group("measures")
        for key, value in stacks.items():
            if value.dtype == np.bool_:
                value = value.astype(np.uint8)  # portable; read back as bool
                create_dataset(g, key, value).attrs["bool"] = np.bool_(True)
            else:
                create_dataset(g, key, value)

    try:
        write_hdf5(path, build)
    except OSError as exc:
        cause = _storage_failure(exc)
        if cause is None:
            raise
        raise Unwritable(path, cause) from None


def read_realization_measures(path: str | Path) -> RealizationMeasures:
    """Read a per-realization measures file (written by :func:`run_realization`).

    Raises
    ------
    FormatError, FormatVersionError
        Not such a file, or a newer major format version.
    """
    from ..io.integrity import STRINGS_ATTRIBUTE, reading

    path = Path(path)
    with open_checked(path, format_name=MEASURES_FORMAT, version=MEASURES_VERSION,
                      what="forcetopo realization measures file") as f, reading(path):
        values = {}
        for key, ds in f["measures"].items():
            data = ds[()]
            values[key] = data.astype(np.bool_) if ds.attrs.get("bool", False) else data
        attrs = {k: text(v.item() if isinstance(v, np.generic) else v) for k, v in f.attrs.items()
                 if k != STRINGS_ATTRIBUTE}
        return RealizationMeasures(
            index=int(f.attrs["index"]), seed=int(f.attrs["seed"]),
            rho_target=np.asarray(f["rho_target"][()], dtype=np.float64),
            values=values, attrs=attrs,
        )


def run_realization(task: RealizationTask) -> RealizationResult:
    """Simulate (or resume) one realization and measure its snapshots.

    Parameters
    ----------
    task : RealizationTask

    Returns
    -------
    RealizationResult
        Never raises for an ordinary error: the failure is described in the result. A
        ``KeyboardInterrupt`` (a second Ctrl-C during a simulation) propagates.
    """
    result = RealizationResult(index=task.index, status="done", worker=_worker_name())
    cpu0 = time.thread_time()
    _RUNNING.set()
    try:
        if measures_done(task):
            result.skipped = True
            return result
        _limit_threads()
        beating = Beating(task.worker_path, task.token, task.heartbeat_seconds)
        beating.start()  # the worker note: who works on it, and that it makes progress
        n = int(task.config["n"])

        def poll() -> str:  # between chunks of steps: room for the next write, a heartbeat
            check_room(task.run_path, n)
            return beating.poll()

        with watching(poll):
            status = _simulate(task, result)
        if status == "complete":
            from .damage import run_file_problem

            problem = run_file_problem(task.run_path)  # damaged while it ran: not measured
            if problem:
                raise DamagedFileError(f"{Path(task.run_path).name} is damaged ({problem}); "
                                       "the next attempt resumes it from its previous good "
                                       "checkpoint")
            _measure(task, result, beating.beat)
            drop_good(task.run_path)
    except Unwritable as exc:  # a full disk: not this realization's fault, and not retried
        result.status, result.retryable, result.error = "failed", False, str(exc)
        result.unwritable = exc.where
    except Superseded as exc:  # declared hung and replaced: the files are the other's now
        result.status, result.retryable, result.error = "failed", True, str(exc)
    except DamagedFileError as exc:  # damage from outside: the next attempt repairs the file
        result.status, result.retryable, result.error = "failed", True, str(exc)
    except SimulationError as exc:  # deterministic: another attempt blows up the same way
        result.status, result.retryable, result.error = "failed", False, str(exc)
    except InputError as exc:  # inconsistent files or parameters: same again
        result.status, result.retryable, result.error = "failed", False, str(exc)
    except Exception as exc:  # noqa: BLE001 - I/O trouble, a bug: worth another attempt
        where = traceback.extract_tb(exc.__traceback__)[-1]
        result.status, result.retryable = "failed", True
        result.error = (f"{type(exc).__name__}: {exc} (at {Path(where.filename).name}:"
                        f"{where.lineno})")
    finally:
        result.cpu_seconds = time.thread_time() - cpu0
        _release_note(task)
        _RUNNING.clear()
    return result


#: Set while :func:`run_realization` runs in this process (a pool process whose coordinator
#: died waits for it to clear before exiting, :mod:`.local`).
_RUNNING = threading.Event()


def realization_running() -> bool:
    """Whether :func:`run_realization` is running in this process."""
    return _RUNNING.is_set()

