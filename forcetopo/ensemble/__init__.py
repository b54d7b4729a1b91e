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

#: Defining module -> its public names.
_MODULES = {
    "run": ("run_ensemble", "run_sweep", "run_ensembles", "EnsembleRequest", "sweep_configs",
            "EnsembleResult", "SweepResult"),
    "options": ("measure_parameters", "MeasureOptions", "EnsembleOptions"),
    "seeds": ("realization_seeds",),
    "layout": ("EnsembleLayout",),
    "task": ("RealizationTask", "RealizationResult", "RealizationMeasures", "run_realization",
             "read_realization_measures"),
    "reduce": ("EnsembleReduction", "reduce_ensemble", "ensemble_statistics"),
    "summary": ("EnsembleSummary", "write_summary", "read_summary"),
    "local": ("LocalPool", "usable_cores"),
    "lock": ("DirectoryLock", "DirectoryLocked"),
    "heartbeat": ("hang_timeout",),
    "distributed": ("DaskBackend", "connect"),
}

#: Public name -> defining module.
_LAZY = {name: f"{__name__}.{module}" for module, names in _MODULES.items() for name in names}

__all__ = list(_LAZY)


__getattr__, __dir__ = lazy_names(__name__, _LAZY, globals())
