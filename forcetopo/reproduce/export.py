"""Export a reproduction's reduced data: small files the figures and claims redraw from.

:func:`export_reproduction` turns a reproduction directory (``forcetopo reproduce --out``,
gigabytes of run files) into ``data/reproduction/<budget>/`` (a few MB, committed), with the
same layout::

    systems/<preset>/summary.h5      the summary, trimmed (EXPORT_KEYS) and compact (float32)
    systems/<preset>/snapshots.h5    a run file with realization 0's snapshots nearest
                                     SNAPSHOT_RHOS (Figures 1 and 6)
    vinit/<preset>/summary.h5        the systems at the second v_init, trimmed like the
                                     systems' (EXPORT_KEYS; no snapshots)
    mu/mu=V/summary.h5, rp/rp=V/summary.h5, size/n=N/summary.h5   (SWEEP_KEYS only)
    mu/sweep.json, rp/sweep.json     copied
    rho_c.csv                        ρ_c with bootstrap intervals (forcetopo.reproduce.uncertainty)
    claims.json                      the claims, evaluated on the exported files themselves
    reproduction.json                budget, plan, seeds, version, command, times, machine

Every summary stays readable by :func:`forcetopo.ensemble.read_summary`; its means are
stored as float32 rounded to :data:`MEAN_BITS` mantissa bits (relative error below 2.5e-4)
and its standard deviations to :data:`STD_BITS` bits (below 0.4 %), which compress far better
than full float32 and are far below the statistical errors. ``snapshots.h5`` is an ordinary
run file (``docs/file-format.md``) readable by :mod:`forcetopo.io`, without checkpoint, with
the velocities, contact forces and positions stored as float32 (the readers return float64)
and the root attributes ``exported_from`` and ``exported_snapshots``. Every file is written
under a temporary name and renamed.

Times in ``reproduction.json``: ``wall_seconds`` is the wall time of the ensembles in the
call that exported (a rerun that simulates nothing records seconds); ``ensembles_span_seconds``
runs from the start of the first realization to the end of the last (``ensembles_first_start``,
``ensembles_last_end``, UTC), each realization having ended when its ``rNNNN.measures.h5`` was
written (mtime) and started its ``sim_seconds + measures_seconds`` earlier: the wall time of
a reproduction made in one go (with the pauses of an interrupted one; files copied without their
mtimes make it meaningless); ``simulation_seconds`` and ``measures_seconds`` are summed over
the used realizations.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import platform
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .._atomic import atomic_path, write_text_atomically
from ..ensemble.layout import (CLAIMS_JSON, EXPORTED_RUN_NAME, MANIFEST_NAME, MEASURES_GLOB,
                                REPRODUCTION_JSON, RHO_C_CSV, SUMMARY_H5, SWEEP_NAME,
                                EnsembleLayout, ensemble_dirs)
from ..errors import InputError
from ..measures.persistence import PERSISTENCE_KEYS

__all__ = ["EXPORT_KEYS", "SWEEP_KEYS", "SNAPSHOT_RHOS", "SYSTEM_ROLES", "ExportResult", "export_reproduction",
           "export_summary", "export_snapshots", "machine_info", "reproduction_info",
           "infer_budget", "check_not_a_run_directory"]

#: Quantities kept in the four systems' exported summaries (what Figures 1-6, the persistence
#: figures and the claims read, and B1/N for ``forcetopo compare``).
EXPORT_KEYS = ("rho", "n", "z", "z_no_rattlers", "mean_force", "b0", "b0_per_n", "b0_per_np",
               "b1_per_n", "np", "mean_cluster_size", "spans", "pdf", "gr",
               # persistence: total persistence and rate of change (figures pd_rate, pd_total;
               # claims), scalars per rho; the persistent_* curves are left out
               *(k for k, axis in PERSISTENCE_KEYS.items() if axis == "scalar"))

#: Top-level directories whose summaries keep EXPORT_KEYS: the four systems and the same
#: systems at the second v_init (the claims compare them quantity by quantity).
SYSTEM_ROLES = ("systems", "vinit")

#: Quantities kept in the sweeps' and the size check's summaries (the ρ_c study, B0/N(N)).
SWEEP_KEYS = ("rho", "n", "z", "b0", "b0_per_n")

#: Packing fractions of the exported snapshots (the paper's Fig. 1 a-d; Fig. 6 uses 0.90).
SNAPSHOT_RHOS = (0.62, 0.75, 0.85, 0.90)

#: Mantissa bits kept of the exported means and standard deviations (float32 has 23).
MEAN_BITS = 12
STD_BITS = 8

#: Snapshot datasets stored as float32 in ``snapshots.h5`` (the others keep float64).
_FLOAT32_SNAPSHOT = ("positions", "velocities", "angular_velocities", "force_instant",
                     "contact_normal_force", "contact_tangential_force")

_COMPRESS = {"compression": "gzip", "compression_opts": 6, "shuffle": True}


@dataclass
class ExportResult:
    """What :func:`export_reproduction` wrote.

    Attributes
    ----------
    data_dir : Path
    files : list of Path
        Every file written.
    claims : list
        The :class:`~forcetopo.reproduce.claims.Claim` list written to ``claims.json``.
    """

    data_dir: Path
    files: list[Path] = field(default_factory=list)
    claims: list[Any] = field(default_factory=list)

    @property
    def total_bytes(self) -> int:
        """Size of the export [bytes]."""
        return sum(p.stat().st_size for p in self.files if p.exists())


def _round_mantissa(values: np.ndarray, bits: int) -> np.ndarray:
    """float32 values rounded to ``bits`` mantissa bits (round half up on the magnitude;
    NaN and inf kept), returned as float64."""
    a = np.asarray(values, dtype=np.float32)
    drop = 23 - int(bits)
    if drop <= 0:
        return a.astype(np.float64)
    u = a.view(np.uint32).copy()
    finite = np.isfinite(a)
    half = np.uint32(1 << (drop - 1))
    mask = np.uint32(~((1 << drop) - 1) & 0xFFFFFFFF)
    u[finite] = (u[finite] + half) & mask  # a carry into the exponent is the correct rounding
    out = u.view(np.float32).astype(np.float64)
    out[~finite] = a[~finite]
    return out


def export_summary(ensemble: str | Path, dest: str | Path, *,
                   keys: Sequence[str] = EXPORT_KEYS) -> Path:
    """Write a trimmed, compact copy of ``ensemble``'s ``summary.h5`` to ``dest``.

    Parameters
    ----------
    ensemble : str or Path
        Ensemble directory (or its summary file).
    dest : str or Path
        The file to write (its directory is created).
    keys : sequence of str
        Quantities kept (those absent from the summary are skipped); the derived curves,
        grids, ρ_c, parameters and realization lists are always kept.
    """
    from ..ensemble.summary import read_summary, write_summary

    s = read_summary(ensemble)
    r = s.reduction
    kept = [k for k in keys if k in r.mean]
    reduction = dataclasses.replace(
        r, axes={k: r.axes[k] for k in kept},
        mean={k: _round_mantissa(r.mean[k], MEAN_BITS) for k in kept},
        std={k: _round_mantissa(r.std[k], STD_BITS) for k in kept},
        count={k: r.count[k] for k in kept},
        span_fraction=_round_mantissa(r.span_fraction, MEAN_BITS),
        b0_at_fm=_round_mantissa(r.b0_at_fm, MEAN_BITS))
    used = [int(i) for i in r.indices]
    size = max([s.realizations, *(i + 1 for i in used), *(i + 1 for i in s.failed)])
    seeds = [0] * size
    for i, seed in zip(used, s.seeds):
        seeds[i] = int(seed)
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    return write_summary(dest, reduction, parameters=s.parameters, realizations=s.realizations,
                         seeds=seeds, failed=s.failed, compact=True)


def _nearest_indices(table: list[dict], rhos: Sequence[float]) -> list[int]:
    values = np.array([float(t.get("rho", math.nan)) for t in table])
    kinds = [str(t.get("kind", "")) for t in table]
    pick = [i for i, k in enumerate(kinds) if k == "rho"] or list(range(len(table)))
    out = []
    for rho in rhos:
        i = min(pick, key=lambda k: abs(values[k] - rho) if np.isfinite(values[k]) else math.inf)
        if i not in out:
            out.append(i)
    return sorted(out)


def export_snapshots(run_file: str | Path, dest: str | Path, *,
                     rhos: Sequence[float] = SNAPSHOT_RHOS) -> Path:
    """Write a run file holding the snapshots of ``run_file`` nearest ``rhos``.

    Parameters
    ----------
    run_file : str or Path
        A simulation run file (``rNNNN.h5``).
    dest : str or Path
        The run file to write (format ``forcetopo-simulation``, readable by
        :func:`forcetopo.io.read_snapshot` and friends).
    rhos : sequence of float
        Packing fractions; the nearest packing-fraction snapshot of each is kept (once).
    """
    from ..io.integrity import write_hdf5
    from ..io.hdf5 import SNAPSHOT_DATASETS, open_run, snapshot_names

    run_file, dest = Path(run_file), Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)

    with open_run(run_file) as src:  # written in memory, put on disk in one write
        names = snapshot_names(src)
        if not names:
            raise InputError(f"{str(run_file)!r} holds no snapshots to export")
        snaps = src["snapshots"]
        table = [dict(snaps[n].attrs) for n in names]
        chosen = _nearest_indices(table, rhos)

        def build(out) -> None:
            for k, v in src.attrs.items():
                if k != "checksum_strings":  # the source's digest: not this file's
                    out.attrs[k] = v
            out.attrs["exported_from"] = run_file.name
            out.attrs["exported_snapshots"] = np.asarray(chosen, dtype=np.int64)
            group = out.create_group("snapshots")
            for j, i in enumerate(chosen):
                g_src = snaps[names[i]]
                g = group.create_group(f"{j:05d}")
                for k, v in g_src.attrs.items():
                    g.attrs[k] = v
                for name, (dtype, _) in SNAPSHOT_DATASETS.items():
                    data = g_src[name][()]
                    if name in _FLOAT32_SNAPSHOT:
                        data = data.astype(np.float32)
                    opts = _COMPRESS if data.size > 16 else {}
                    g.create_dataset(name, data=data, **opts)

        write_hdf5(dest, build)
    return dest


def machine_info() -> dict[str, Any]:
    """Cores (all and usable), CPU model, platform and Python of this machine."""
    model = platform.processor() or ""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
            for line in fh:
                if line.lower().startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        usable = os.cpu_count()
    return {"cores": os.cpu_count(), "usable_cores": usable, "cpu_model": model,
            "platform": platform.platform(), "python": platform.python_version()}


def infer_budget(run_dir: str | Path):
    """The :data:`~forcetopo.reproduce.plan.BUDGETS` entry whose plan matches ``run_dir``'s
    ``systems/poly-kinetic`` summary (N, vc, realizations), else None."""
    from ..ensemble.summary import read_summary
    from .plan import BUDGETS

    try:
        s = read_summary(Path(run_dir) / "systems" / "poly-kinetic")
    except InputError:
        return None
    config = s.parameters.get("config", {})
    for budget in BUDGETS.values():
        if (config.get("n") == budget.n and math.isclose(config.get("vc", -1), budget.vc)
                and s.realizations == budget.realizations):
            return budget
    return None


def _sim_seconds(ensemble: Path, indices: Sequence[int],
                 span: list[float] | None = None) -> tuple[float, float]:
    """Summed simulation and measure seconds of the used realizations; ``span`` (if given)
    gets ``[earliest start, latest end]`` widened by each realization: it ended when its
    measures file was last written (mtime) and started sim + measure seconds before."""
    import h5py

    sim = meas = 0.0
    for i in indices:
        path = EnsembleLayout(ensemble).measures_path(int(i))
        if path.exists():
            with h5py.File(path, "r") as f:
                a = float(f.attrs.get("sim_seconds", 0.0))
                b = float(f.attrs.get("measures_seconds", 0.0))
            sim, meas = sim + a, meas + b
            if span is not None:
                end = path.stat().st_mtime
                span[0] = min(span[0], end - a - b)
                span[1] = max(span[1], end)
    return sim, meas


def _utc(seconds: float) -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(seconds))


def reproduction_info(run_dir: str | Path, *, budget=None, command: str | None = None,
                      wall_seconds: float | None = None) -> dict[str, Any]:
    """The content of ``reproduction.json`` for ``run_dir`` (see :func:`export_reproduction`)."""
    from .. import __version__
    from ..ensemble.summary import read_summary
    from .plan import plan_ensembles

    run_dir = Path(run_dir)
    if budget is None:
        budget = infer_budget(run_dir)
    ensembles, sim, meas, root_seeds = {}, 0.0, 0.0, set()
    span = [math.inf, -math.inf]
    for d in ensemble_dirs(run_dir):
        s = read_summary(d)
        used = [int(i) for i in s.indices]
        a, b = _sim_seconds(d, used, span)
        sim, meas = sim + a, meas + b
        root_seeds.add(s.parameters.get("root_seed"))
        ensembles[d.relative_to(run_dir).as_posix()] = {
            "realizations": s.realizations, "used": used,
            "seeds": [int(x) for x in s.seeds], "failed": {str(k): v for k, v in
                                                           s.failed.items()},
            "missing": s.missing, "sim_seconds": a, "measures_seconds": b,
            "forcetopo_version": s.forcetopo_version}
    plan = []
    if budget is not None:
        for p in plan_ensembles(budget, Path(".")):
            plan.append({"role": p.role, "out": p.out.as_posix(), "preset": p.preset,
                         "overrides": dict(p.overrides), "realizations": p.realizations,
                         "sweep_key": p.sweep_key, "sweep_values": list(p.sweep_values)})
    seeds = sorted(s for s in root_seeds if s is not None)
    return {
        "format": "forcetopo-reproduction", "format_version": "1.0",
        "budget": budget.to_dict() if budget is not None else None,
        "plan": plan, "root_seed": seeds[0] if len(seeds) == 1 else seeds,
        "ensembles": ensembles, "forcetopo_version": __version__,
        "command": command, "wall_seconds": wall_seconds,
        "ensembles_span_seconds": (span[1] - span[0]) if span[0] <= span[1] else None,
        "ensembles_first_start": _utc(span[0]) if span[0] <= span[1] else None,
        "ensembles_last_end": _utc(span[1]) if span[0] <= span[1] else None,
        "simulation_seconds": sim, "measures_seconds": meas,
        "machine": machine_info(),
        "exported_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


#: Files that mark a directory as a run (ensemble) directory, never an export.
_RUN_MARKERS = (MANIFEST_NAME, MEASURES_GLOB)


def check_not_a_run_directory(data_dir: str | Path) -> None:
    """InputError if ``data_dir`` holds ensembles (a ``manifest.json`` or
    ``rNNNN.measures.h5`` below it): exporting there would replace that run's summaries
    and ``rho_c.csv`` with another run's."""
    data_dir = Path(data_dir)
    if not data_dir.is_dir():
        return
    for pattern in _RUN_MARKERS:
        found = next(iter(data_dir.rglob(pattern)), None)
        if found is not None:
            raise InputError(f"--data-out {str(data_dir)!r} holds ensembles of a run "
                             f"({found.relative_to(data_dir).as_posix()}); exporting there "
                             "would replace its summaries: choose an export directory such "
                             "as data/reproduction/BUDGET")


def export_reproduction(run_dir: str | Path, data_dir: str | Path, *, budget=None,
                        command: str | None = None, wall_seconds: float | None = None,
                        resamples: int | None = None, seed: int = 0,
                        progress=None) -> ExportResult:
    """Write the reduced data of reproduction ``run_dir`` into ``data_dir``.

    Parameters
    ----------
    run_dir : str or Path
        A reproduction directory (``systems/``, ``mu/``, ``rp/``, ``size/``).
    data_dir : str or Path
        Output directory, e.g. ``data/reproduction/machine`` (created; files in it are
        replaced one by one, each atomically).
    budget : Budget, optional
        Recorded in ``reproduction.json``; default :func:`infer_budget`.
    command, wall_seconds
        Recorded in ``reproduction.json``.
    resamples, seed
        For ``rho_c.csv`` when ``run_dir`` has none (:func:`reproduction_rho_c`); default
        400 resamples. An existing ``run_dir/rho_c.csv`` is copied.
    progress : callable, optional
        Called with a short message per step.

    Returns
    -------
    ExportResult
    """
    from .claims import evaluate_claims, write_claims_json
    from .uncertainty import DEFAULT_RESAMPLES, reproduction_rho_c, write_rho_c_csv

    run_dir, data_dir = Path(run_dir), Path(data_dir)
    dirs = ensemble_dirs(run_dir)
    if not dirs:
        raise InputError(f"no ensemble (summary.h5) under {str(run_dir)!r}; run forcetopo "
                         "reproduce first")
    if data_dir.resolve() == run_dir.resolve() or run_dir.resolve() in data_dir.resolve().parents:
        raise InputError(f"--data-out {str(data_dir)!r} lies inside the run directory "
                         f"{str(run_dir)!r}; choose a directory outside it")
    check_not_a_run_directory(data_dir)
    say = progress or (lambda message: None)
    data_dir.mkdir(parents=True, exist_ok=True)
    result = ExportResult(data_dir)
    for d in dirs:
        rel = d.relative_to(run_dir)
        full = rel.parts[0] in SYSTEM_ROLES
        say(f"export {rel.as_posix()}")
        result.files.append(export_summary(d, data_dir / rel / SUMMARY_H5,
                                           keys=EXPORT_KEYS if full else SWEEP_KEYS))
        run0 = EnsembleLayout(d).run_path(0)
        if rel.parts[0] == "systems" and run0.exists():
            result.files.append(export_snapshots(run0, data_dir / rel / EXPORTED_RUN_NAME))
    for sweep in sorted(run_dir.glob(f"*/{SWEEP_NAME}")):
        dest = data_dir / sweep.relative_to(run_dir)
        dest.parent.mkdir(parents=True, exist_ok=True)
        result.files.append(write_text_atomically(dest, sweep.read_text(encoding="utf-8")))
    rho_c = run_dir / RHO_C_CSV
    if rho_c.exists():
        with atomic_path(data_dir / RHO_C_CSV) as tmp:
            shutil.copyfile(rho_c, tmp)
        result.files.append(data_dir / RHO_C_CSV)
    else:
        say("rho_c bootstrap")
        rows = reproduction_rho_c(run_dir, resamples=DEFAULT_RESAMPLES if resamples is None
                                  else resamples, seed=seed)
        result.files.append(write_rho_c_csv(rows, data_dir / RHO_C_CSV))
    info = reproduction_info(run_dir, budget=budget, command=command,
                             wall_seconds=wall_seconds)
    result.files.append(write_text_atomically(data_dir / REPRODUCTION_JSON,
                                     json.dumps(_strict(info), indent=1) + "\n"))
    say("claims")
    result.claims = evaluate_claims([data_dir])
    result.files.append(write_claims_json(result.claims, data_dir / CLAIMS_JSON,
                                          source=data_dir.name))
    return result


def _strict(value: Any) -> Any:
    """NaN/inf -> None, recursively (strict JSON)."""
    if isinstance(value, dict):
        return {k: _strict(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_strict(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
