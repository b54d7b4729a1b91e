"""Run an ensemble (or a parameter sweep of ensembles) and reduce it: the coordinator.

:func:`run_ensemble` prepares the directory and manifest (:mod:`.layout`), derives the seeds
(:mod:`.seeds`), hands one :class:`~.task.RealizationTask` per unfinished realization to a
backend (a local process pool, :mod:`.local`, or a Dask cluster, :mod:`.distributed`), retries
failures a bounded number of times, keeps the manifest's per-realization status current, and
finally reduces the finished realizations (:mod:`.reduce`) into ``summary.h5`` and
``summary.csv`` (:mod:`.summary`). :func:`run_sweep` does the same for several ensembles that
differ in one parameter, sharing one pool and one progress bar.

Ctrl-C / SIGTERM: the coordinator stops handing out work, tells the workers to checkpoint
(local pool: one forwarded SIGINT; Dask: a request through the heartbeat), records their state
in the manifest and returns with ``interrupted`` set; running the same command again
continues. A second signal aborts at once (the files stay consistent; work since the last
checkpoint is lost).

While it runs the coordinator holds the directory's lock (:mod:`.lock`), watches each running
realization's heartbeat and ends the workers of hung ones (:mod:`.heartbeat`), prints one line
per damaged file found and redone (:mod:`.damage`), and stops with one ``ForcetopoError`` line
when a file cannot be written (a full disk), every checkpoint kept.
"""

from __future__ import annotations

import dataclasses
import math
import os
import socket
import time
import uuid
from collections import deque
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from .._signals import catch_signals
from .._progress import ProgressBar, format_duration
from .. import defaults
from ..errors import ForcetopoError, InputError
from .layout import EnsembleLayout, SweepLayout, member_name, open_ensemble, open_sweep
from .layout import write_json_atomically
from .options import EnsembleOptions, measure_parameters
from .heartbeat import (
    HeartbeatWatch,
    beat_interval,
    expected_seconds,
    hang_timeout,
    read_note,
    request_stop,
)
from .lock import DirectoryLock, pid_runs
from .local import LocalPool, WorkerLost, usable_cores
from .seeds import realization_seeds
from .task import (
    RealizationResult,
    RealizationTask,
    measures_done,
    measures_file_damage,
    measures_file_matches,
    read_realization_measures,
)

__all__ = ["EnsembleResult", "SweepResult", "EnsembleRequest", "run_ensemble", "run_sweep",
           "run_ensembles", "sweep_configs", "measure_parameters"]

#: Default number of further attempts after a realization fails.
RETRIES = defaults.RETRIES

#: Times a realization may be torn down with a broken pool (not its own fault) before that
#: too counts as a failure; guards against endless loops.
MAX_LOST = 20


@dataclass
class EnsembleResult:
    """What :func:`run_ensemble` did to one ensemble directory.

    Attributes
    ----------
    out : Path
        The ensemble directory.
    realizations : int
    done : list of int
        Realizations finished (now or before).
    failed : dict of int to str
        Realizations that failed for good, with the reason.
    skipped : list of int
        Realizations that were already finished before this call.
    interrupted : str
        Name of the signal that stopped the run ("" if none).
    summary : Path or None
        ``summary.h5``, if written (not for an interrupted run).
    attempts : dict of int to int
        Failed attempts charged to each realization in this call.
    results : list of RealizationResult
        Every attempt of this call, in the order they ended.
    reduce_seconds : float
        Wall time of reading the measures and writing the summary [s].
    rho_c : dict of str to float
        ``{"b0": ..., "z": ..., "z_no_rattlers": ...}`` from the summary (empty without one).
    sweep : dict or None
        ``{"key": ..., "value": ...}`` for a sweep member.
    """

    out: Path
    realizations: int
    done: list[int] = field(default_factory=list)
    failed: dict[int, str] = field(default_factory=dict)
    skipped: list[int] = field(default_factory=list)
    interrupted: str = ""
    summary: Path | None = None
    attempts: dict[int, int] = field(default_factory=dict)
    results: list[RealizationResult] = field(default_factory=list)
    reduce_seconds: float = 0.0
    rho_c: dict[str, float] = field(default_factory=dict)
    sweep: dict | None = None

    @property
    def complete(self) -> bool:
        """Every realization finished and the summary is written."""
        return (not self.failed and not self.interrupted and self.summary is not None
                and len(self.done) == self.realizations)

    @property
    def sim_seconds(self) -> float:
        """Wall time of the simulations run in this call, summed over realizations [s]."""
        return sum(r.sim_seconds for r in self.results)

    @property
    def measures_seconds(self) -> float:
        """Wall time of the per-snapshot measures of this call, summed [s]."""
        return sum(r.measures_seconds for r in self.results)


@dataclass
class SweepResult:
    """What :func:`run_sweep` did: one :class:`EnsembleResult` per swept value."""

    out: Path
    key: str
    members: list[EnsembleResult]
    table: Path | None = None

    @property
    def complete(self) -> bool:
        return all(m.complete for m in self.members)

    @property
    def interrupted(self) -> str:
        return next((m.interrupted for m in self.members if m.interrupted), "")

    @property
    def failed(self) -> dict[str, dict[int, str]]:
        return {str(m.out): m.failed for m in self.members if m.failed}


# ----------------------------------------------------------------------------- parameters


# ----------------------------------------------------------------------------- members


def _say(line: str) -> None:
    """One line on stderr (what the coordinator found and did about it)."""
    import sys

    print(line, file=sys.stderr, flush=True)


@dataclass
class _Job:
    member: "_Member"
    index: int
    task: RealizationTask
    state: str = "pending"          # pending | running | done | failed | interrupted
    attempts: int = 0               # failed attempts charged
    lost: int = 0                   # times torn down with a broken pool, not charged
    error: str = ""
    last: RealizationResult | None = None
    timeout: float = math.inf       # seconds without a heartbeat after which it is hung
    token: str = ""                 # the running attempt's name (:mod:`.heartbeat`)
    hung: str = ""                  # why the running attempt was ended ("" if it was not)


@dataclass
class _Member:
    layout: EnsembleLayout
    manifest: dict[str, Any]
    seeds: list[int]
    result: EnsembleResult
    jobs: list[_Job] = field(default_factory=list)

    def save(self) -> None:
        status = self.manifest.setdefault("status", {})
        for job in self.jobs:
            entry = {"status": job.state, "attempts": job.attempts, "error": job.error}
            if job.last is not None:
                entry.update(worker=job.last.worker, resumed_from_step=job.last.resumed_from_step,
                             sim_seconds=job.last.sim_seconds,
                             measures_seconds=job.last.measures_seconds)
            status[str(job.index)] = entry
        write_json_atomically(self.layout.manifest, self.manifest)


def _normalize_parameters(params: Mapping[str, Any]) -> dict[str, Any]:
    """Stored parameters with the config's missing fields at their defaults (a manifest
    written before a SimulationConfig field was added still matches)."""
    from .task import canonical_config

    config = dict(params.get("config", {}))
    full = canonical_config({**config, "seed": 0})
    if "seed" not in config:
        full.pop("seed", None)
    return {**params, "config": full}


def _inner_side_at_rho_min(config) -> float:
    """Expected inner box side at ``rho_min`` [d_ave] (:func:`check_image_size` says why)."""
    area = config.n * math.pi * 0.25 * (1.0 + config.rp ** 2 / 12.0)
    return math.sqrt(area / config.rho_min)


def expected_image_pixels(config, resolution: float) -> float:
    """Expected pixels of the force image of the first measured snapshot (:func:`check_image_size`)."""
    side = _inner_side_at_rho_min(config) * float(resolution) + 2.0
    return side * side


def check_image_size(config, resolution: float) -> None:
    """Refuse, before anything is simulated, a ``resolution`` whose force images of the
    first measured snapshot (the largest box, at ``rho_min``) exceed the image limit.

    The box's inner area at packing fraction rho is the disks' area over rho; the disks'
    expected area is ``n pi E[r^2]`` with radii uniform in ``0.5 (1 +- rp/2)`` [d_ave], so
    ``E[r^2] = 0.25 (1 + rp^2 / 12)``. The estimate is of a square box with a pixel of margin
    on each side [pixels].
    """
    from ..raster import DEFAULT_MAX_PIXELS

    pixels = expected_image_pixels(config, resolution)
    if pixels > DEFAULT_MAX_PIXELS:
        most = math.floor((math.sqrt(DEFAULT_MAX_PIXELS) - 2.0)
                          / _inner_side_at_rho_min(config) * 10) / 10
        raise InputError(
            f"resolution={resolution:g} gives force images of about {pixels / 1e6:.0f} "
            f"million pixels for n={config.n} disks at rho_min={config.rho_min:g}, above the "
            f"limit of {DEFAULT_MAX_PIXELS / 1e6:.0f} million: give resolution={most:g} or "
            "less, or fewer disks (checked before anything is simulated)")


def _prepare_member(config, layout: EnsembleLayout, *, realizations: int, seed: int,
                    measure_params: dict, sweep: dict | None, flush_seconds: float,
                    hang_seconds: float | None = None) -> _Member:
    from .. import __version__

    check_image_size(config, measure_params["resolution"])
    base = config.to_dict()
    base.pop("seed")
    parameters = {"config": base, "root_seed": int(seed), **measure_params, "sweep": sweep}
    seeds = realization_seeds(seed, realizations)
    manifest = open_ensemble(layout, parameters, realizations=realizations, seeds=seeds,
                             forcetopo_version=__version__, normalize=_normalize_parameters)
    member = _Member(layout, manifest, seeds, EnsembleResult(layout.root, realizations,
                                                             sweep=sweep))
    for i, s in enumerate(seeds):
        task = RealizationTask(
            index=i, config=config.replace(seed=s).to_dict(),
            # absolute: a Dask worker's working directory is not the coordinator's
            run_path=os.path.abspath(layout.run_path(i)),
            measures_path=os.path.abspath(layout.measures_path(i)),
            worker_path=os.path.abspath(layout.worker_path(i)), measure_params=measure_params,
            flush_seconds=float(flush_seconds),
        )
        job = _Job(member, i, task, timeout=float(hang_seconds) if hang_seconds is not None
                   else hang_timeout(task.config))
        damage = measures_file_damage(task)
        if damage:
            _say(f"Warning: {layout.root.name}/{damage}")
        elif measures_file_matches(task):
            job.state = "done"
            member.result.skipped.append(i)
        member.jobs.append(job)
    member.save()
    return member


# ----------------------------------------------------------------------------- progress


class EnsembleProgress(ProgressBar):
    """One bar for the whole ensemble: realizations done of all, running, failed, ETA.

    ``step`` is the work done in realizations, fractional: finished ones count 1, running
    ones the fraction of their run's steps reached at its last checkpoint (so the ETA moves
    before the first realization ends); ``done`` (a field) the whole ones.
    """

    def line(self, step: float, fields: dict[str, Any] | None = None) -> str:
        fields = dict(fields or {})
        done = fields.pop("done", int(step))
        frac = min(max(step / self.total, 0.0), 1.0)
        filled = int(round(frac * self.width))
        bar = "#" * filled + "." * (self.width - filled)
        parts = [f"[{bar}] {done}/{self.total} realizations"]
        parts += [f"{v} {k}" for k, v in fields.items() if v]
        rate = self.rate(step)
        eta = (self.total - step) / rate if rate and rate > 0 else float("nan")
        parts.append(f"ETA {format_duration(eta)}")
        return " ".join(parts)


# ----------------------------------------------------------------------------- the loop


def _run_fraction(path: str) -> float:
    """Fraction of a run's steps done at its last checkpoint (0 if unreadable)."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            end = float(f.attrs.get("end_step", 0))
            step = float(f["checkpoint"].attrs.get("step", 0)) if "checkpoint" in f else 0.0
    except (OSError, KeyError, ValueError):
        return 0.0
    return min(step / end, 0.99) if end > 0 else 0.0


#: Seconds between looks at the running realizations' checkpoints (for the progress bar).
PARTIAL_EVERY = 10.0


def _settle(job: _Job, result: RealizationResult, queue: deque, *, retries: int,
            stopping: bool) -> None:
    """Record one attempt's result and decide: done, retry, failed for good, or interrupted."""
    job.last = result
    job.member.result.results.append(result)
    for note in result.notes:  # damaged files found and redone
        _say(f"Warning: {job.member.layout.root.name}/{note}")
    if result.status == "done":
        job.state, job.error = "done", ""
        return
    if result.status == "interrupted" or stopping:
        job.state, job.error = "interrupted", result.error
        return
    job.attempts += 1
    job.member.result.attempts[job.index] = job.attempts
    job.error = result.error
    if result.retryable and job.attempts <= retries:
        job.state = "pending"
        queue.append(job)
    else:
        job.state = "failed"


#: Seconds between looks at the running realizations' heartbeats.
HEARTBEAT_CHECK = 1.0


def _end_hung(inflight: dict[Any, _Job], backend, watch: HeartbeatWatch) -> None:
    """End the worker of every running realization that has given no heartbeat for its
    timeout; its attempt then fails (charged) and it resumes from its checkpoint."""
    for handle, job in inflight.items():
        if job.hung or not job.token:
            continue
        silent = watch.hung(job.task.worker_path, job.token, job.timeout)
        if not silent:
            continue
        request_stop(job.task.worker_path, job.token, "end")  # should it wake up: write nothing
        ended = backend.end(handle, job.task.worker_path)
        job.hung = (f"no progress for {silent:.0f} s (limit {job.timeout:.0f} s): its worker "
                    "was hung and " + ("has been ended" if ended else "could not be ended (a "
                                       "Dask worker without a nanny); its task was cancelled"))
        watch.forget(job.token)


def _running_elsewhere(job: _Job, watch: HeartbeatWatch, issued: set[str]) -> bool:
    """Whether an attempt this coordinator did not start works on ``job`` now (a Dask task
    left running by an earlier, interrupted command): its note has changed within the
    realization's hang timeout, and on this host its process still runs."""
    found = read_note(job.task.worker_path)
    if found is None or found[2] in issued:
        return False
    host, pid, token, _ = found
    if host == socket.gethostname() and not pid_runs(pid):
        return False
    if not watch.hung(job.task.worker_path, token, job.timeout):
        return True
    request_stop(job.task.worker_path, token, "end")  # silent: should it wake, it writes nothing
    return False


def _drive(jobs: list[_Job], backend, *, retries: int, bar: EnsembleProgress) -> str:
    queue = deque(j for j in jobs if j.state != "done")
    waiting: list[_Job] = []  # worked on by an attempt of an earlier command: wait for it
    issued: set[str] = set()
    inflight: dict[Any, _Job] = {}
    done_count = sum(j.state == "done" for j in jobs)
    interrupted_sent = False
    partial, partial_at = 0.0, -math.inf
    watch, watched_at = HeartbeatWatch(), time.monotonic()
    unwritable = ""  # the file that could not be written, and why
    with catch_signals() as stop:
        try:
            while ((queue or waiting) and not stop.signal) or inflight:
                while queue and not stop.signal and len(inflight) < backend.capacity:
                    job = queue.popleft()
                    if _running_elsewhere(job, watch, issued):
                        waiting.append(job)
                        continue
                    if measures_done(job.task):  # finished by that earlier attempt
                        _settle(job, RealizationResult(job.index, "done", skipped=True), queue,
                                retries=retries, stopping=False)
                        done_count += 1
                        continue
                    job.state, job.hung = "running", ""
                    job.token = uuid.uuid4().hex[:16]
                    issued.add(job.token)
                    task = dataclasses.replace(job.task, token=job.token,
                                               heartbeat_seconds=beat_interval(job.timeout))
                    inflight[backend.submit(task)] = job
                for handle in backend.wait(list(inflight), timeout=0.25):
                    partial_at = -math.inf  # look again: this one's fraction is now whole
                    job = inflight.pop(handle)
                    try:
                        result = backend.outcome(handle)
                    except WorkerLost as exc:
                        if job.hung:  # we ended it
                            exc = WorkerLost(f"realization {job.index}: {job.hung}")
                        if not exc.culprit and not stop.signal and job.lost < MAX_LOST:
                            job.lost += 1
                            job.state = "pending"
                            queue.appendleft(job)  # torn down with the pool: not its fault
                            continue
                        result = RealizationResult(job.index, "failed", retryable=True,
                                                   error=str(exc))
                    except KeyboardInterrupt:
                        result = RealizationResult(job.index, "interrupted",
                                                   error="stopped by SIGINT")
                    except Exception as exc:  # noqa: BLE001 - e.g. a result lost in transport
                        result = RealizationResult(job.index, "failed", retryable=True,
                                                   error=f"{type(exc).__name__}: {exc}")
                    if result.unwritable and not unwritable:  # a full disk: stop, keep all
                        unwritable, stop.signal = result.unwritable, stop.signal or "unwritable"
                    _settle(job, result, queue, retries=retries, stopping=bool(stop.signal))
                    try:
                        job.member.save()
                    except OSError as exc:
                        if not unwritable:
                            unwritable = _unwritable(job.member.layout.manifest, exc)
                            stop.signal = stop.signal or "unwritable"
                    done_count += job.state == "done"
                if stop.signal and not interrupted_sent:
                    backend.interrupt()
                    interrupted_sent = True
                if time.monotonic() - watched_at >= HEARTBEAT_CHECK:
                    _end_hung(inflight, backend, watch)
                    free = [j for j in waiting if not _running_elsewhere(j, watch, issued)]
                    queue.extend(free)
                    waiting = [j for j in waiting if all(j is not f for f in free)]
                    watched_at = time.monotonic()
                if waiting and not inflight and not queue:
                    time.sleep(0.25)  # nothing of ours runs: do not spin
                if bar.enabled and time.monotonic() - partial_at >= PARTIAL_EVERY:
                    partial = sum(_run_fraction(j.task.run_path) for j in inflight.values())
                    partial_at = time.monotonic()
                failed = sum(j.state == "failed" for j in jobs)
                bar.update(done_count + partial, done=done_count, running=len(inflight),
                           failed=failed, stopping="(stopping)" if stop.signal else "")
        finally:
            bar.close()
    for job in list(queue) + waiting:  # never started because of the stop
        job.state = "pending"
    if unwritable:
        for m in {id(j.member): j.member for j in jobs}.values():
            try:
                m.save()
            except OSError:
                pass
        raise ForcetopoError(_UNWRITABLE_FIX.format(unwritable))
    return stop.signal


#: The one line for a full disk or an unwritable directory.
_UNWRITABLE_FIX = ("cannot write {}; the realizations stopped and keep their last good "
                   "checkpoints: free space (or make the directory writable) and run the same "
                   "command again to continue")


def _unwritable(path: Path, exc: OSError) -> str:
    """The file that failed (the one the error names, else ``path``) and why."""
    where = exc.filename if isinstance(getattr(exc, "filename", None), str) else path
    return f"{str(where)!r} ({exc.strerror or exc})"


# ----------------------------------------------------------------------------- reduce


def _reduce_member(member: _Member) -> None:
    from .reduce import reduce_ensemble
    from .summary import write_summary

    t0 = time.perf_counter()
    result = member.result
    params = member.manifest["parameters"]
    result.failed = {j.index: j.error for j in member.jobs if j.state == "failed"}
    if result.interrupted:
        result.done = [j.index for j in member.jobs if j.state == "done"]
        return
    records = {}
    for job in member.jobs:
        if job.state != "done":
            continue
        record = read_realization_measures(member.layout.measures_path(job.index))
        if record.index != job.index or record.seed != member.seeds[job.index]:
            raise InputError(f"{str(member.layout.measures_path(job.index))!r} belongs to "
                             f"realization {record.index} (seed {record.seed}); move it away")
        records[job.index] = record
    result.done = sorted(records)
    if not records:
        return
    reduction = reduce_ensemble(records, thresholds=np.asarray(params["thresholds"]),
                                force_bins=np.asarray(params["force_bins"]),
                                r_bins=np.asarray(params["r_bins"]))
    result.summary = write_summary(
        member.layout.summary, reduction, parameters=params,
        realizations=result.realizations, seeds=member.seeds, failed=result.failed,
        csv_path=member.layout.summary_csv,
    )
    result.reduce_seconds = time.perf_counter() - t0
    result.rho_c = {"b0": reduction.rho_c_b0, "z": reduction.rho_c_z,
                    "z_no_rattlers": reduction.rho_c_z_no_rattlers}
    def number(value: float) -> float | None:  # strict JSON has no NaN: null instead
        return float(value) if math.isfinite(value) else None

    member.manifest["summary"] = {
        "file": member.layout.summary.name, "used": result.done,
        "failed": sorted(result.failed), "rho_c_b0": number(reduction.rho_c_b0),
        "rho_c_z": number(reduction.rho_c_z),
        "rho_c_z_no_rattlers": number(reduction.rho_c_z_no_rattlers),
    }
    member.save()


# ----------------------------------------------------------------------------- public


def _cost(job: _Job) -> float:
    """Cost of a realization, for longest-first scheduling: the cost model of
    :func:`.heartbeat.expected_seconds`, proportional to N**1.5 / vc (the side, and so the
    walls' travel, grows as sqrt(N))."""
    return expected_seconds(job.task.config)


def _run_members(members: list[_Member], *, workers: int | None, client: Any, retries: int,
                 progress: bool | None, longest_first: bool = False) -> None:
    jobs = [job for m in members for job in m.jobs]
    if longest_first:  # stable: equal costs keep their order
        jobs.sort(key=lambda j: -_cost(j))
    todo = sum(j.state != "done" for j in jobs)
    if todo:
        if client is not None:
            from .distributed import DaskBackend

            backend = DaskBackend(client)
        else:
            cores = usable_cores() if workers is None else workers
            backend = LocalPool(max(1, min(cores, todo)))
        bar = EnsembleProgress(len(jobs), start=len(jobs) - todo,
                               enabled=None if progress is not False else False)
        try:
            stopped = _drive(jobs, backend, retries=retries, bar=bar)
        finally:
            backend.close(cancel=True)
        for m in members:
            m.result.interrupted = stopped
            m.save()
    for m in members:
        try:
            _reduce_member(m)
        except OSError as exc:  # the summary (or manifest) could not be written
            raise ForcetopoError(_UNWRITABLE_FIX.format(_unwritable(m.layout.summary, exc))
                                 ) from None


def run_ensemble(
    config,
    out: str | Path,
    *,
    realizations: int,
    **options: Any,
) -> EnsembleResult:
    """Run ``realizations`` independent compressions of ``config`` and reduce them.

    Parameters
    ----------
    config : SimulationConfig
        Parameters of every realization; its ``seed`` is replaced by the realization's own
        (derived from ``seed``).
    out : str or Path
        Ensemble directory (created; see :mod:`forcetopo.ensemble.layout`). Running again on
        it skips finished realizations and resumes interrupted ones; different parameters are
        refused.
    realizations : int
        Number of realizations (may change between calls: seeds are derived per index).
    **options
        The fields of :class:`~forcetopo.ensemble.options.EnsembleOptions`, by keyword: the
        root ``seed``, ``workers`` or a Dask ``client``, ``retries``, the measures'
        ``thresholds``, ``resolution``, ``min_hole_area``, ``force_bins`` and ``r_bins``,
        ``flush_seconds``, ``progress`` and ``hang_seconds``; the rest take their defaults
        (from :mod:`forcetopo.defaults`).

    Returns
    -------
    EnsembleResult
        Check ``complete``, ``failed`` and ``interrupted``.

    Raises
    ------
    InputError
        Bad parameters, or ``out`` holds a different ensemble (the message names the first
        differing parameter).
    """
    request = EnsembleRequest(out, (config,), realizations)
    return run_ensembles([request], **options)[0]


def sweep_configs(key: str, values: Sequence[Any], *, preset: str | None = None,
                  toml: str | Path | None = None,
                  overrides: Mapping[str, Any] | None = None) -> list:
    """One :class:`SimulationConfig` per swept value, each assembled by ``build_config`` (so a
    static preset's ``kt = 0.8 kn`` follows a swept ``kn``)."""
    from ..simulate.config import FIELD_NAMES, build_config

    if key not in FIELD_NAMES or key in ("seed", "preset"):
        allowed = ", ".join(n for n in FIELD_NAMES if n not in ("seed", "preset"))
        raise InputError(f"cannot sweep {key!r}; sweep one of {allowed}")
    overrides = dict(overrides or {})
    if key in overrides:
        flag = "--" + key.replace("_", "-")
        raise InputError(f"{key} is both swept and set ({flag}); drop {flag}")
    if not values:
        raise InputError(f"--sweep {key}= needs at least one value")
    names = [member_name(key, v) for v in values]
    if len(set(names)) != len(names):
        raise InputError(f"--sweep {key}: a value is repeated")
    return [build_config(preset=preset, toml=toml, overrides={**overrides, key: v})
            for v in values]


def run_sweep(
    configs: Sequence[Any],
    out: str | Path,
    *,
    key: str,
    realizations: int,
    **options: Any,
) -> SweepResult:
    """Run one ensemble per config (each a value of ``key``) under ``out/KEY=VALUE/``.

    All realizations of all values share one pool (or cluster) and one progress bar; each
    value's directory is an ordinary ensemble with its own manifest and summary, and
    ``out/sweep.csv`` lists ρ_c against the swept value. The realizations of every value use
    the same seeds (common random numbers: differences between values are not seed noise).
    Other parameters as for :func:`run_ensemble`.
    """
    if not configs:
        raise InputError(f"--sweep {key}= needs at least one value")
    request = EnsembleRequest(out, tuple(configs), realizations, sweep_key=key)
    return run_ensembles([request], **options)[0]


@dataclass(frozen=True)
class EnsembleRequest:
    """One entry of a batch for :func:`run_ensembles`: an ensemble, or a sweep of ensembles.

    Attributes
    ----------
    out : str or Path
        The ensemble directory, or the sweep directory (members under ``out/KEY=VALUE/``).
    configs : sequence of SimulationConfig
        One config for an ensemble; one per swept value for a sweep.
    realizations : int
        Realizations of each ensemble.
    sweep_key : str or None
        The swept parameter (None: a plain ensemble, ``configs`` holds one config).
    """

    out: str | Path
    configs: tuple
    realizations: int
    sweep_key: str | None = None


def run_ensembles(
    requests: Sequence[EnsembleRequest],
    **options: Any,
) -> list[EnsembleResult | SweepResult]:
    """Run a batch of ensembles and sweeps on one pool (or cluster), longest realizations first.

    Each request's directory is exactly what :func:`run_ensemble` (or :func:`run_sweep`) makes
    of it, so either of them, or ``forcetopo ensemble``, continues or extends it; running the
    same batch again skips what is finished. Sharing one pool keeps every core busy to the end
    of the batch rather than of each ensemble. Other parameters as for :func:`run_ensemble`.

    Returns
    -------
    list of EnsembleResult or SweepResult
        One per request, in order.
    """
    if not requests:
        raise InputError("run_ensembles needs at least one EnsembleRequest")
    opts = EnsembleOptions(**options)
    for req in requests:
        opts.check(req.realizations)
        _check_configs(req)  # before any lock creates a directory
    params = opts.measures.parameters()
    with ExitStack() as locks:  # one coordinator per directory (:mod:`.lock`)
        for req in requests:
            locks.enter_context(DirectoryLock(req.out))
        return _run_requests(requests, params, seed=opts.seed, workers=opts.workers,
                             client=opts.client, retries=opts.retries,
                             flush_seconds=opts.flush_seconds, progress=opts.progress,
                             hang_seconds=opts.hang_seconds)


def _check_configs(req: EnsembleRequest) -> None:
    """An ensemble request has one config, a sweep request at least one (InputError)."""
    configs = list(req.configs)
    if req.sweep_key is None and len(configs) != 1:
        raise InputError(f"{str(req.out)!r}: an ensemble takes one config, got "
                         f"{len(configs)}; give sweep_key for a sweep")
    if req.sweep_key is not None and not configs:
        raise InputError(f"--sweep {req.sweep_key}= needs at least one value")


def _run_requests(requests: Sequence[EnsembleRequest], params: dict, *, seed: int,
                  workers: int | None, client: Any, retries: int, flush_seconds: float,
                  progress: bool | None, hang_seconds: float | None = None
                  ) -> list[EnsembleResult | SweepResult]:
    groups: list[tuple[EnsembleRequest, list[_Member], SweepLayout | None]] = []
    for req in requests:
        configs = list(req.configs)
        if req.sweep_key is None:
            members = [_prepare_member(configs[0], EnsembleLayout(Path(req.out)),
                                       realizations=req.realizations, seed=seed,
                                       measure_params=params, sweep=None,
                                       flush_seconds=flush_seconds,
                                       hang_seconds=hang_seconds)]
            groups.append((req, members, None))
            continue
        values = [getattr(c, req.sweep_key) for c in configs]
        layout = SweepLayout(Path(req.out))
        open_sweep(layout, req.sweep_key, values)
        members = [
            _prepare_member(c, layout.member(req.sweep_key, v), realizations=req.realizations,
                            seed=seed, measure_params=params,
                            sweep={"key": req.sweep_key, "value": v},
                            flush_seconds=flush_seconds, hang_seconds=hang_seconds)
            for c, v in zip(configs, values)
        ]
        groups.append((req, members, layout))
    _run_members([m for _, ms, _ in groups for m in ms], workers=workers, client=client,
                 retries=retries, progress=progress, longest_first=True)
    results: list[EnsembleResult | SweepResult] = []
    for req, members, layout in groups:
        if layout is None:
            results.append(members[0].result)
            continue
        result = SweepResult(layout.root, req.sweep_key, [m.result for m in members])
        if not result.interrupted:
            result.table = _write_sweep_table(layout, req.sweep_key, members)
        results.append(result)
    return results


def _write_sweep_table(layout: SweepLayout, key: str, members: list[_Member]) -> Path:
    """``sweep.csv``: one row per value recorded in ``sweep.json`` (this call's and earlier
    calls'), sorted by value, from each member's manifest."""
    from .._atomic import write_text_atomically
    from .layout import MANIFEST_NAME, read_json

    rows: dict[str, tuple[Any, dict, int, int]] = {}
    for m in members:
        s = m.manifest.get("summary", {})
        rows[m.layout.root.name] = (m.result.sweep["value"], s, len(m.result.done),
                                    len(m.result.failed))
    recorded = read_json(layout.manifest, kind="sweep manifest").get("members", [])
    for name in recorded:
        path = layout.root / name / MANIFEST_NAME
        if name in rows or not path.exists():
            continue
        manifest = read_json(path, kind="ensemble manifest")
        s = manifest.get("summary", {})
        value = (manifest.get("parameters", {}).get("sweep") or {}).get("value")
        if value is None:
            continue
        rows[name] = (value, s, len(s.get("used", [])), len(s.get("failed", [])))

    def num(s: dict, name: str) -> str:
        v = s.get(name)
        return "" if v is None or not math.isfinite(v) else repr(float(v))

    def order(item):
        value = item[1][0]
        return (0, float(value), "") if isinstance(value, (int, float)) else (1, 0.0, str(value))

    lines = [f"{key},directory,used,failed,rho_c_b0,rho_c_z,rho_c_z_no_rattlers"]
    for name, (value, s, used, failed) in sorted(rows.items(), key=order):
        lines.append(f"{value},{name},{used},{failed},{num(s, 'rho_c_b0')},"
                     f"{num(s, 'rho_c_z')},{num(s, 'rho_c_z_no_rattlers')}")
    return write_text_atomically(layout.summary_csv, "\n".join(lines) + "\n")
