"""Ensembles of independent realizations, run on a local process pool or a Dask cluster.

:func:`run_ensemble` runs N compressions with seeds derived from one root seed, measures every
snapshot (:func:`forcetopo.measures.snapshot_measures`) right after each simulation, and
reduces them to ensemble means and standard deviations on a common (ρ, F̄) grid plus the
paper's derived numbers (F̄m(ρ), the percolation threshold F̄(ρ), ρ_c), written to
``summary.h5`` / ``summary.csv`` next to the per-realization files (:func:`read_summary`).
:func:`run_sweep` does this for several values of one parameter. See ``docs/ensemble.md``.

Names are resolved lazily: importing this package (as pool processes do before they have set
their thread limits) loads neither NumPy, h5py, Numba nor Dask.
"""

from __future__ import annotations

from .._lazy import lazy_names

#: Public name -> defining module.
_LAZY = {
    "run_ensemble": "forcetopo.ensemble.run",
    "run_sweep": "forcetopo.ensemble.run",
    "run_ensembles": "forcetopo.ensemble.run",
    "EnsembleRequest": "forcetopo.ensemble.run",
    "sweep_configs": "forcetopo.ensemble.run",
    "measure_parameters": "forcetopo.ensemble.options",
    "MeasureOptions": "forcetopo.ensemble.options",
    "EnsembleOptions": "forcetopo.ensemble.options",
    "EnsembleResult": "forcetopo.ensemble.run",
    "SweepResult": "forcetopo.ensemble.run",
    "realization_seeds": "forcetopo.ensemble.seeds",
    "EnsembleLayout": "forcetopo.ensemble.layout",
    "RealizationTask": "forcetopo.ensemble.task",
    "RealizationResult": "forcetopo.ensemble.task",
    "RealizationMeasures": "forcetopo.ensemble.task",
    "run_realization": "forcetopo.ensemble.task",
    "read_realization_measures": "forcetopo.ensemble.task",
    "EnsembleReduction": "forcetopo.ensemble.reduce",
    "reduce_ensemble": "forcetopo.ensemble.reduce",
    "ensemble_statistics": "forcetopo.ensemble.reduce",
    "EnsembleSummary": "forcetopo.ensemble.summary",
    "write_summary": "forcetopo.ensemble.summary",
    "read_summary": "forcetopo.ensemble.summary",
    "LocalPool": "forcetopo.ensemble.local",
    "usable_cores": "forcetopo.ensemble.local",
    "DirectoryLock": "forcetopo.ensemble.lock",
    "DirectoryLocked": "forcetopo.ensemble.lock",
    "hang_timeout": "forcetopo.ensemble.heartbeat",
    "DaskBackend": "forcetopo.ensemble.distributed",
    "connect": "forcetopo.ensemble.distributed",
}

__all__ = list(_LAZY)


__getattr__, __dir__ = lazy_names(__name__, _LAZY, globals())
