"""Ensemble reduction: mean, standard deviation and count of every measure on a common grid.

The grid is the union of the realizations' packing-fraction targets (rounded to 1e-10) times
the measure's own axis (F̄ thresholds, force bins or r bins, shared by construction: every
realization is measured with the ensemble's parameters). A realization enters each statistic
once, keyed by its index, in index order (so the result does not depend on which worker
finished first); a value that is NaN (e.g. the mean cluster size where B0 is 0) or missing
(a packing fraction a realization never reached) is left out of that grid point's count.

Derived quantities follow the paper (Kondic et al. 2012):

- ``span_fraction`` (ρ, F̄): fraction of realizations with a cluster of above-threshold
  particles spanning the box in x or in y; the percolation threshold F̄(ρ) is where it first
  drops to 0.5 or below (:func:`forcetopo.measures.percolation_threshold`).
- ``fm`` (ρ): the threshold maximizing the ensemble-mean B0 at each ρ
  (:func:`forcetopo.measures.maximizing_threshold`); ``b0_at_fm`` is that mean B0.
- ``rho_c_b0``: the inflection point of ``b0_at_fm`` over ρ; ``rho_c_z`` and
  ``rho_c_z_no_rattlers``: those of the mean coordination number
  (:func:`forcetopo.measures.inflection_point`, its default smoothing).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from ..errors import InputError

__all__ = ["DERIVED_KEYS", "EnsembleReduction", "rho_grid", "stack_realizations",
           "ensemble_statistics", "reduce_ensemble"]

#: Per-realization quantities computed from the measures before averaging -> their axis.
DERIVED_KEYS = {
    "spans": "threshold",       # spans_x or spans_y
    "b0_per_n": "threshold",    # B0 / N
    "b1_per_n": "threshold",    # B1 / N
    "b0_per_np": "threshold",   # B0 / Np (NaN where Np = 0)
}

#: Decimals the packing-fraction targets are rounded to when matched across realizations.
RHO_DECIMALS = 10


@dataclass
class EnsembleReduction:
    """The reduced ensemble.

    Attributes
    ----------
    rho_target : (P,) ndarray of float64
        Packing-fraction grid.
    thresholds : (T,) ndarray of float64
        F̄ thresholds [mean particle force].
    force_bins : (B + 1,) ndarray of float64
        Bin edges of ``pdf`` [mean particle force].
    r_bins : (G + 1,) ndarray of float64
        Bin edges of ``gr`` [d_ave].
    axes : dict of str to str
        Axis of each quantity: ``"scalar"`` (shape ``(P,)``), ``"threshold"`` (``(P, T)``),
        ``"force_bin"`` (``(P, B)``) or ``"r_bin"`` (``(P, G)``).
    mean, std : dict of str to ndarray of float64
        Ensemble mean and sample standard deviation (``ddof=1``; NaN where fewer than two
        values) of each measure and derived quantity.
    count : dict of str to ndarray of int64
        Number of realizations with a finite value at each grid point.
    span_fraction : (P, T) ndarray of float64
        Fraction of realizations spanning in x or y (= ``mean["spans"]``).
    percolation_threshold : (P,) ndarray of float64
        F̄ at which ``span_fraction`` first drops to <= 0.5 (NaN if never).
    fm : (P,) ndarray of float64
        Threshold maximizing the mean B0 [mean particle force].
    b0_at_fm : (P,) ndarray of float64
        Mean B0 at ``fm``.
    rho_c_b0, rho_c_z, rho_c_z_no_rattlers : float
        Inflection points of ``b0_at_fm`` and of the mean Z (with / without rattlers) over ρ
        (NaN if undetermined; ``notes`` says why).
    indices : (R,) ndarray of int64
        Realizations used, in order.
    notes : dict of str to str
        How ρ_c was found (``inflection``) and why a derived number is NaN, if it is.
    """

    rho_target: np.ndarray
    thresholds: np.ndarray
    force_bins: np.ndarray
    r_bins: np.ndarray
    axes: dict[str, str]
    mean: dict[str, np.ndarray]
    std: dict[str, np.ndarray]
    count: dict[str, np.ndarray]
    span_fraction: np.ndarray
    percolation_threshold: np.ndarray
    fm: np.ndarray
    b0_at_fm: np.ndarray
    rho_c_b0: float
    rho_c_z: float
    rho_c_z_no_rattlers: float
    indices: np.ndarray
    notes: dict[str, str] = field(default_factory=dict)


def rho_grid(targets: list[np.ndarray]) -> np.ndarray:
    """Sorted union of packing-fraction targets (rounded to :data:`RHO_DECIMALS` decimals)."""
    if not targets:
        return np.zeros(0)
    return np.unique(np.round(np.concatenate([np.asarray(t, dtype=np.float64) for t in targets]),
                              RHO_DECIMALS))


def stack_realizations(records: Mapping[int, Any], axes: Mapping[str, str],
                       grid: np.ndarray) -> dict[str, np.ndarray]:
    """Stack each measure over realizations onto the common ρ grid.

    Parameters
    ----------
    records : mapping of int to RealizationMeasures
        Keyed by realization index; stacked in increasing index order.
    axes : mapping of str to str
        The measures to stack and their axes (:data:`forcetopo.measures.MEASURE_KEYS`).
    grid : (P,) ndarray of float64
        From :func:`rho_grid`.

    Returns
    -------
    dict of str to ndarray of float64
        ``(R, P)`` for scalars, ``(R, P, K)`` otherwise; NaN where a realization has no
        snapshot at that ρ or no such measure (a measures file written before it existed);
        booleans as 0.0 / 1.0. A measure no realization has is left out.
    """
    order = sorted(records)
    stacks: dict[str, np.ndarray] = {}
    for r, index in enumerate(order):
        rec = records[index]
        targets = np.round(np.asarray(rec.rho_target, dtype=np.float64), RHO_DECIMALS)
        if len(np.unique(targets)) != len(targets):
            raise InputError(f"realization {index} has two snapshots at the same rho target")
        pos = np.searchsorted(grid, targets)
        if not (np.all(pos < len(grid)) and np.array_equal(grid[np.minimum(pos, len(grid) - 1)],
                                                           targets)):
            raise InputError(f"realization {index}: rho targets outside the common grid")
        for key in axes:
            if key not in rec.values:
                continue  # a file from before the measure existed: NaN for it
            value = np.asarray(rec.values[key], dtype=np.float64)
            if value.shape[0] != len(targets):
                raise InputError(f"realization {index}: {key} has {value.shape[0]} rows for "
                                 f"{len(targets)} snapshots")
            if key not in stacks:
                stacks[key] = np.full((len(order), len(grid)) + value.shape[1:], np.nan)
            elif stacks[key].shape[2:] != value.shape[1:]:
                raise InputError(f"realization {index}: {key} has shape {value.shape[1:]} per "
                                 f"snapshot, others {stacks[key].shape[2:]}")
            stacks[key][r, pos] = value
    return stacks


def derived_stacks(stacks: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The :data:`DERIVED_KEYS` stacks from the measure stacks (same NaN conventions)."""
    out = {}
    with np.errstate(divide="ignore", invalid="ignore"):
        sx, sy = stacks["spans_x"], stacks["spans_y"]
        out["spans"] = np.where(np.isfinite(sx) & np.isfinite(sy), np.maximum(sx, sy), np.nan)
        n = stacks["n"][..., None]
        out["b0_per_n"] = stacks["b0"] / n
        out["b1_per_n"] = stacks["b1"] / n
        npart = stacks["np"]
        out["b0_per_np"] = np.where(npart > 0, stacks["b0"] / npart, np.nan)
    return out


def ensemble_statistics(stack: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean, sample standard deviation (ddof=1) and count over axis 0, ignoring NaN.

    Mean is NaN where the count is 0, the standard deviation where it is below 2.
    """
    stack = np.asarray(stack, dtype=np.float64)
    finite = np.isfinite(stack)
    count = finite.sum(axis=0).astype(np.int64)
    values = np.where(finite, stack, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        mean = values.sum(axis=0) / count
        dev = np.where(finite, stack - mean, 0.0)
        std = np.sqrt((dev * dev).sum(axis=0) / (count - 1))
    mean = np.where(count > 0, mean, np.nan)
    std = np.where(count > 1, std, np.nan)
    return mean, std, count


def safe_value(fn: Any, *args: Any, note_key: str, notes: dict[str, str],
               **kwargs: Any) -> float:
    """``float(fn(*args, **kwargs))``, or NaN with the error recorded in ``notes[note_key]``
    when it raises a ValueError or ArithmeticError (RuntimeWarnings silenced)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            value = float(fn(*args, **kwargs))
    except (ValueError, ArithmeticError) as exc:  # InputError is a ValueError
        notes[note_key] = f"{type(exc).__name__}: {exc}"
        return math.nan
    if not math.isfinite(value):
        notes.setdefault(note_key, "no finite value (curve too short or without inflection)")
    return value


def per_rho(fn, thresholds: np.ndarray, curves: np.ndarray) -> np.ndarray:
    """``fn(thresholds, curve)`` for each ρ row with no missing value (NaN otherwise)."""
    out = np.full(curves.shape[0], np.nan)
    for p, curve in enumerate(curves):
        if np.all(np.isfinite(curve)):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                out[p] = fn(thresholds, curve)
    return out


def reduce_ensemble(
    records: Mapping[int, Any],
    *,
    thresholds: np.ndarray,
    force_bins: np.ndarray,
    r_bins: np.ndarray,
) -> EnsembleReduction:
    """Reduce per-realization measures to ensemble statistics and the paper's derived numbers.

    Parameters
    ----------
    records : mapping of int to RealizationMeasures
        One entry per realization, keyed by index (a dict cannot count one twice).
    thresholds, force_bins, r_bins : 1-D ndarray of float64
        The grids the realizations were measured on.

    Returns
    -------
    EnsembleReduction
    """
    from ..measures import (
        DEFAULT_BANDWIDTH_FRACTION,
        MEASURE_KEYS,
        inflection_point,
        maximizing_threshold,
        percolation_threshold,
    )

    if not records:
        raise InputError("no finished realization to reduce")
    thresholds = np.asarray(thresholds, dtype=np.float64)
    grid = rho_grid([records[i].rho_target for i in sorted(records)])
    stacks = stack_realizations(records, MEASURE_KEYS, grid)
    stacks.update(derived_stacks(stacks))
    axes = {key: axis for key, axis in MEASURE_KEYS.items() if key in stacks}
    axes.update(DERIVED_KEYS)
    mean, std, count = {}, {}, {}
    for key in axes:
        mean[key], std[key], count[key] = ensemble_statistics(stacks[key])
    notes: dict[str, str] = {
        "inflection": "forcetopo.measures.inflection_point, method local-quadratic, bandwidth "
                      f"{DEFAULT_BANDWIDTH_FRACTION:g} of the rho range",
    }
    span_fraction = mean["spans"]
    perc = per_rho(percolation_threshold, thresholds, span_fraction)
    fm = per_rho(maximizing_threshold, thresholds, mean["b0"])
    b0_at_fm = np.array([np.interp(f, thresholds, row) if np.isfinite(f) else np.nan
                         for f, row in zip(fm, mean["b0"])])

    def rho_c(curve: np.ndarray, name: str) -> float:
        ok = np.isfinite(curve)
        return safe_value(inflection_point, grid[ok], curve[ok], note_key=name, notes=notes)

    return EnsembleReduction(
        rho_target=grid, thresholds=thresholds,
        force_bins=np.asarray(force_bins, dtype=np.float64),
        r_bins=np.asarray(r_bins, dtype=np.float64),
        axes=axes, mean=mean, std=std, count=count,
        span_fraction=span_fraction, percolation_threshold=perc, fm=fm, b0_at_fm=b0_at_fm,
        rho_c_b0=rho_c(b0_at_fm, "rho_c_b0"), rho_c_z=rho_c(mean["z"], "rho_c_z"),
        rho_c_z_no_rattlers=rho_c(mean["z_no_rattlers"], "rho_c_z_no_rattlers"),
        indices=np.asarray(sorted(records), dtype=np.int64), notes=notes,
    )
