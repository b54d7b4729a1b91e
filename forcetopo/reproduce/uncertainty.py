"""Uncertainty of ρ_c: a bootstrap over the realizations of an ensemble, and ``rho_c.csv``.

ρ_c is the inflection point of the ensemble-mean ``B0(ρ; F̄m(ρ))`` or of the mean ``Z(ρ)``
(Kondic et al., EPL 97, 54001, 2012; :mod:`forcetopo.ensemble.reduce`). Its uncertainty comes
from the finite number of realizations, so it is estimated by resampling them: draw R of the R
realizations with replacement, redo the reduction's steps on that resample — mean B0(ρ, F̄)
and Z(ρ) (:func:`forcetopo.ensemble.reduce.ensemble_statistics`), F̄m(ρ)
(:func:`forcetopo.measures.maximizing_threshold`, rows with a missing value skipped as in the
reduction), B0(ρ; F̄m) by linear interpolation over F̄, and ρ_c with
:func:`forcetopo.measures.inflection_point` at its default settings (those of the summary) —
and take the 16th and 84th percentiles of the finite resampled ρ_c (a 68 % percentile
interval). The point value is that of the full sample, i.e. the summary's ρ_c. A resample
whose curve shows no significant inflection gives NaN; the fraction of finite resamples is
reported, and the interval is NaN when fewer than half of the resamples are finite.

``rho_c.csv`` (at the reproduction root) has one row per ensemble and sweep it belongs to::

    ensemble,role,key,value,rho_c_b0,rho_c_b0_lo,rho_c_b0_hi,rho_c_z,rho_c_z_lo,rho_c_z_hi,
    realizations,finite_b0,finite_z,resamples

``ensemble`` is the directory relative to the root (``systems/poly-static``, ``mu/mu=0.1``);
``role`` is ``system``, ``mu``, ``rp``, ``size`` or ``vinit`` (``key=v_init``, a system again at
the second initial velocity spread); ``key``/``value`` the swept parameter and its value. A system that is the base of a sweep has one row per sweep with that key:
``systems/poly-static`` appears as ``key=mu, value=0.5`` and as ``key=rp, value=0.2`` (same
numbers), ``systems/poly-kinetic`` as ``key=n, value=N`` (the base of the size check); the
other systems have empty ``key``/``value``. Empty cells are NaN.
"""

from __future__ import annotations

import csv
import io
import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from .. import defaults
from .._atomic import write_text_atomically
from ..ensemble.layout import RHO_C_CSV, EnsembleLayout, ensemble_dirs
from ..errors import FormatError, InputError

__all__ = ["RhoCInterval", "RhoCUncertainty", "RhoCRow", "RHO_C_COLUMNS",
           "rho_c_of_stacks", "bootstrap_rho_c", "ensemble_rho_c_uncertainty",
           "reproduction_rho_c", "write_rho_c_csv", "read_rho_c_csv", "ensemble_role"]

#: Columns of ``rho_c.csv``, in order.
RHO_C_COLUMNS = ("ensemble", "role", "key", "value", "rho_c_b0", "rho_c_b0_lo", "rho_c_b0_hi",
                 "rho_c_z", "rho_c_z_lo", "rho_c_z_hi", "realizations", "finite_b0",
                 "finite_z", "resamples")

#: Resamples of :func:`bootstrap_rho_c` by default.
DEFAULT_RESAMPLES = defaults.RESAMPLES

#: Percentiles of the reported interval (a 68 % interval, ±1σ for a normal distribution).
INTERVAL_PERCENTILES = (16.0, 84.0)

#: Least fraction of finite resamples for an interval to be reported (else NaN bounds).
MIN_FINITE_FRACTION = 0.5


@dataclass(frozen=True)
class RhoCInterval:
    """One ρ_c with its bootstrap interval.

    Attributes
    ----------
    value : float
        ρ_c of the full sample (NaN: no inflection found) [packing fraction].
    lo, hi : float
        16th and 84th percentiles of the finite resampled ρ_c (NaN when fewer than
        :data:`MIN_FINITE_FRACTION` of the resamples are finite) [packing fraction].
    finite_fraction : float
        Fraction of resamples with a finite ρ_c.
    """

    value: float
    lo: float
    hi: float
    finite_fraction: float

    @property
    def error(self) -> float:
        """Half the width of the interval, ``(hi - lo) / 2`` (NaN if unknown)."""
        return 0.5 * (self.hi - self.lo)

    def as_tuple(self) -> tuple[float, float, float]:
        return (self.value, self.lo, self.hi)


@dataclass(frozen=True)
class RhoCUncertainty:
    """ρ_c from B0 and from Z of one ensemble, with their bootstrap intervals.

    Attributes
    ----------
    b0, z : RhoCInterval
    realizations : int
        Realizations resampled.
    resamples : int
    seed : int
        Seed of the resampling (``numpy.random.default_rng(seed)``).
    """

    b0: RhoCInterval
    z: RhoCInterval
    realizations: int
    resamples: int
    seed: int


@dataclass(frozen=True)
class RhoCRow:
    """One row of ``rho_c.csv``.

    Attributes
    ----------
    ensemble : str
        Ensemble directory relative to the reproduction root (POSIX separators).
    role : str
        ``"system"``, ``"mu"``, ``"rp"``, ``"size"`` or ``"vinit"`` (or ``"other"``).
    key : str
        Swept parameter (``""`` for a system that is the base of no sweep).
    value : float
        Its value (NaN when ``key`` is empty).
    uncertainty : RhoCUncertainty
    """

    ensemble: str
    role: str
    key: str
    value: float
    uncertainty: RhoCUncertainty


def _inflection(grid: np.ndarray, curve: np.ndarray) -> float:
    """ρ_c of one curve exactly as the reduction finds it (NaN where none)."""
    from ..ensemble.reduce import safe_value
    from ..measures import inflection_point

    ok = np.isfinite(curve)
    return safe_value(inflection_point, grid[ok], curve[ok], note_key="rho_c", notes={})


def rho_c_of_stacks(grid: np.ndarray, thresholds: np.ndarray, b0: np.ndarray,
                    z: np.ndarray) -> tuple[float, float]:
    """ρ_c from B0 and from Z of the realizations stacked in ``b0`` and ``z``.

    The steps of :func:`forcetopo.ensemble.reduce.reduce_ensemble`, restricted to the two
    curves ρ_c is read from.

    Parameters
    ----------
    grid : (P,) ndarray of float64
        Packing-fraction targets.
    thresholds : (T,) ndarray of float64
        F̄ grid [mean particle force].
    b0 : (R, P, T) ndarray of float64
        Image B0 of each realization (NaN where a realization has no snapshot).
    z : (R, P) ndarray of float64
        Mean coordination number of each realization.

    Returns
    -------
    (float, float)
        ρ_c of ``B0(ρ; F̄m(ρ))`` and of ``Z(ρ)`` (NaN when not found) [packing fraction].
    """
    from ..ensemble.reduce import per_rho, ensemble_statistics
    from ..measures import maximizing_threshold

    mean_b0 = ensemble_statistics(b0)[0]
    mean_z = ensemble_statistics(z)[0]
    fm = per_rho(maximizing_threshold, thresholds, mean_b0)
    b0_at_fm = np.array([np.interp(f, thresholds, row) if np.isfinite(f) else np.nan
                         for f, row in zip(fm, mean_b0)])
    return _inflection(grid, b0_at_fm), _inflection(grid, mean_z)


def _interval(point: float, samples: np.ndarray) -> RhoCInterval:
    finite = samples[np.isfinite(samples)]
    fraction = finite.size / samples.size if samples.size else 0.0
    if samples.size and fraction >= MIN_FINITE_FRACTION:
        lo, hi = np.percentile(finite, INTERVAL_PERCENTILES)
    else:
        lo = hi = math.nan
    return RhoCInterval(float(point), float(lo), float(hi), float(fraction))


def bootstrap_rho_c(records: Mapping[int, Any], *, thresholds: np.ndarray,
                    resamples: int = DEFAULT_RESAMPLES, seed: int = 0) -> RhoCUncertainty:
    """ρ_c from B0 and from Z with 68 % bootstrap intervals over realizations.

    Parameters
    ----------
    records : mapping of int to RealizationMeasures
        The realizations (:func:`forcetopo.ensemble.read_realization_measures`), keyed by
        index; only their ``rho_target`` and ``values["b0"]``, ``values["z"]`` are used.
    thresholds : (T,) array_like of float
        The F̄ grid the realizations were measured on [mean particle force].
    resamples : int, optional
        Bootstrap resamples (default 400). 0 gives the point values with NaN intervals.
    seed : int, optional
        Seed of the resampling: the same records and seed give the same intervals.

    Returns
    -------
    RhoCUncertainty

    Notes
    -----
    With one realization every resample is the sample itself, so the interval collapses to
    the point (or is NaN); the spread of realizations is then unknown, not zero.
    """
    from ..ensemble.reduce import rho_grid, stack_realizations

    if not records:
        raise InputError("no realization to resample; run the ensemble first")
    if resamples < 0:
        raise InputError(f"resamples must be >= 0, got {resamples}")
    thresholds = np.asarray(thresholds, dtype=np.float64)
    grid = rho_grid([records[i].rho_target for i in sorted(records)])
    stacks = stack_realizations(records, {"b0": "threshold", "z": "scalar"}, grid)
    b0, z = stacks["b0"], stacks["z"]
    point_b0, point_z = rho_c_of_stacks(grid, thresholds, b0, z)
    rng = np.random.default_rng(seed)
    count = b0.shape[0]
    samples = np.full((resamples, 2), np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for k in range(resamples):
            pick = rng.integers(0, count, size=count)
            samples[k] = rho_c_of_stacks(grid, thresholds, b0[pick], z[pick])
    return RhoCUncertainty(_interval(point_b0, samples[:, 0]), _interval(point_z, samples[:, 1]),
                           realizations=count, resamples=resamples, seed=seed)


def used_records(ensemble: str | Path, what: str) -> tuple[Any, dict[int, Any]]:
    """The summary of ``ensemble`` and the measures of the realizations it used, by index.

    Raises
    ------
    InputError
        No summary, or a used realization's ``rNNNN.measures.h5`` is missing (e.g. an exported
        directory, which holds summaries only); ``what`` names the step that needs them.
    """
    from ..ensemble.summary import read_summary
    from ..ensemble.task import read_realization_measures

    ensemble = Path(ensemble)
    summary = read_summary(ensemble)
    records = {}
    for index in summary.indices:
        path = EnsembleLayout(ensemble).measures_path(int(index))
        if not path.exists():
            raise InputError(f"{str(path)!r} not found: {what} needs the per-realization "
                             "measures files of a run directory (an exported data directory "
                             "has only summaries)")
        records[int(index)] = read_realization_measures(path)
    return summary, records


def ensemble_rho_c_uncertainty(ensemble: str | Path, *, resamples: int = DEFAULT_RESAMPLES,
                               seed: int = 0) -> RhoCUncertainty:
    """:func:`bootstrap_rho_c` of one ensemble directory.

    Uses the realizations its ``summary.h5`` was reduced from (``rNNNN.measures.h5``) and the
    summary's thresholds, so the point values equal the summary's ρ_c.

    Raises
    ------
    InputError
        No summary, or a measures file of a used realization is missing (e.g. an exported
        directory, which holds summaries only).
    """
    summary, records = used_records(ensemble, "the rho_c bootstrap")
    return bootstrap_rho_c(records, thresholds=summary.thresholds, resamples=resamples,
                           seed=seed)


def ensemble_role(relative: str, parameters: Mapping[str, Any]) -> list[tuple[str, str, float]]:
    """``(role, key, value)`` rows of one ensemble from its place in the layout.

    Parameters
    ----------
    relative : str
        Directory relative to the reproduction root, e.g. ``"mu/mu=0.1"``.
    parameters : mapping
        The summary's parameters (``config`` and ``sweep``).
    """
    config = parameters.get("config", {}) or {}
    sweep = parameters.get("sweep") or None
    top = relative.split("/", 1)[0]
    if sweep:
        role = top if top in ("mu", "rp") else str(sweep["key"])
        return [(role, str(sweep["key"]), float(sweep["value"]))]
    if top == "size":
        return [("size", "n", float(config.get("n", math.nan)))]
    if top == "vinit":
        return [("vinit", "v_init", float(config.get("v_init", math.nan)))]
    if top == "systems":
        preset = config.get("preset")
        if preset == "poly-static":
            return [("system", "mu", float(config["mu"])), ("system", "rp", float(config["rp"]))]
        if preset == "poly-kinetic":
            return [("system", "n", float(config["n"]))]
        return [("system", "", math.nan)]
    return [("other", "", math.nan)]


def reproduction_rho_c(root: str | Path, *, resamples: int = DEFAULT_RESAMPLES, seed: int = 0,
                       progress: Any = None) -> list[RhoCRow]:
    """The bootstrap ρ_c of every ensemble under a reproduction directory.

    Parameters
    ----------
    root : str or Path
        A reproduction directory (:mod:`forcetopo.reproduce.plan`); every directory below it
        holding ``summary.h5`` is an ensemble.
    resamples, seed
        As for :func:`bootstrap_rho_c` (the same seed for every ensemble).
    progress : callable, optional
        Called with each ensemble's relative path before it is resampled.

    Returns
    -------
    list of RhoCRow
        Sorted by role (system, mu, rp, size, vinit), then key and value.
    """
    from ..ensemble.summary import read_summary

    root = Path(root)
    dirs = ensemble_dirs(root)
    if not dirs:
        raise InputError(f"no ensemble (summary.h5) under {str(root)!r}; run forcetopo "
                         "reproduce first")
    rows = []
    for d in dirs:
        relative = d.relative_to(root).as_posix()
        if progress is not None:
            progress(relative)
        unc = ensemble_rho_c_uncertainty(d, resamples=resamples, seed=seed)
        for role, key, value in ensemble_role(relative, read_summary(d).parameters):
            rows.append(RhoCRow(relative, role, key, value, unc))
    order = {"system": 0, "mu": 1, "rp": 2, "size": 3, "vinit": 4}
    rows.sort(key=lambda r: (order.get(r.role, 9), r.key,
                             r.value if math.isfinite(r.value) else -1.0, r.ensemble))
    return rows


def _fmt(value: float) -> str:
    return "" if not math.isfinite(value) else f"{float(value):.10g}"


def _csv_text(rows: Sequence[RhoCRow]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(RHO_C_COLUMNS)
    for r in rows:
        u = r.uncertainty
        w.writerow([r.ensemble, r.role, r.key, _fmt(r.value), *map(_fmt, u.b0.as_tuple()),
                    *map(_fmt, u.z.as_tuple()), u.realizations, _fmt(u.b0.finite_fraction),
                    _fmt(u.z.finite_fraction), u.resamples])
    return buf.getvalue()


def write_rho_c_csv(rows: Sequence[RhoCRow], path: str | Path) -> Path:
    """Write ``rho_c.csv`` atomically (:mod:`forcetopo._atomic`)."""
    return write_text_atomically(path, _csv_text(rows))


def _float(text: str) -> float:
    return float(text) if text.strip() else math.nan


def read_rho_c_csv(path: str | Path) -> list[RhoCRow]:
    """Read ``rho_c.csv`` back (a file, or a directory holding one).

    Raises
    ------
    InputError
        Missing file.
    FormatError
        Missing columns or values that are not numbers.
    """
    path = Path(path)
    if path.is_dir():
        path = path / RHO_C_CSV
    if not path.exists():
        raise InputError(f"{str(path)!r} not found; run forcetopo reproduce (it writes it)")
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        missing = [c for c in RHO_C_COLUMNS[:11] if c not in (reader.fieldnames or [])]
        if missing:
            raise FormatError(f"{str(path)!r} is not a rho_c table: no column "
                              f"{', '.join(missing)}")
        rows = []
        for line, rec in enumerate(reader, start=2):
            try:
                b0 = RhoCInterval(_float(rec["rho_c_b0"]), _float(rec["rho_c_b0_lo"]),
                                  _float(rec["rho_c_b0_hi"]), _float(rec.get("finite_b0") or ""))
                z = RhoCInterval(_float(rec["rho_c_z"]), _float(rec["rho_c_z_lo"]),
                                 _float(rec["rho_c_z_hi"]), _float(rec.get("finite_z") or ""))
                unc = RhoCUncertainty(b0, z, int(rec["realizations"]),
                                      int(rec.get("resamples") or 0), 0)
                rows.append(RhoCRow(rec["ensemble"], rec["role"], rec["key"],
                                    _float(rec["value"]), unc))
            except (TypeError, ValueError):
                raise FormatError(f"{str(path)!r} line {line}: a value is not a number") from None
    return rows
