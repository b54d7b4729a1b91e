"""The convergence study: the open claims against the wall speed vc and the size N.

``forcetopo reproduce --budget convergence`` runs the ensembles of a :class:`ConvergenceBudget`
(ordinary ensemble directories: resumable, locked, with heartbeats, one pool), then measures on
each ensemble ("point") the quantities of :data:`QUANTITIES` with bootstrap errors over its
realizations, fits each against vc (linear in vc, at ``n_ref``) and against N (linear in
1/sqrt(N), at ``vc_ref``) and extrapolates to the paper's parameters (``target_vc``,
``target_n``)::

    q(paper) = q_vc(target_vc) + [q_N(target_n) - q_N(n_ref)]

(the two series share the point ``(n_ref, vc_ref)``; the model assumes the effects of vc and N
add, which the data cannot test: there is no point off the two lines). A system run against
vc only (mono-kinetic) is extrapolated in vc alone, at ``n_ref``. Errors: the whole analysis
(every point's quantities, both fits, the extrapolation) is redone on
:data:`REPLICATES` bootstrap replicates, each point resampled over its own realizations with
replacement; an error is half the 16-84 % interval of the replicates (as ``rho_c.csv``).

Layout of the run directory (``--out``)::

    <preset>/n<N>_vc<vc>/        one ensemble per point, e.g. poly-static/n1000_vc2.5e-05

and of the export (``--data-out``, default ``data/reproduction/convergence``)::

    <preset>/n<N>_vc<vc>/summary.h5   trimmed compact summaries (SWEEP_KEYS + B0/Np)
    points.csv                        every quantity at every point, with its error
    extrapolation.csv                 the fits and the values at the paper's parameters
    convergence.json                  all of it, plus the budget, seeds, command, machine

``docs/reproduction.md`` ("Convergence") has the quantities, the model and the command.
"""

from __future__ import annotations

import csv
import io
import json
import math
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .._atomic import write_text_atomically
from ..ensemble.layout import CONVERGENCE_JSON, SUMMARY_H5
from ..errors import InputError
from .claims_json import jsonable
from .convergence_file import (CONVERGENCE_FORMAT, CONVERGENCE_VERSION, JAMMING_POINT, PEAK_RHO,
                               QUANTITIES, convergence_table, read_convergence)

__all__ = ["ConvergenceBudget", "ConvergencePoint", "ConvergenceAnalysis", "CONVERGENCE_BUDGETS", "QUANTITIES",
           "REPLICATES", "convergence_points", "convergence_core_seconds",
           "convergence_lines", "run_convergence_ensembles", "analyze_convergence",
           "export_convergence", "read_convergence", "reproduce_convergence",
           "is_convergence_budget", "check_convergence_inputs", "convergence_table"]

#: Bootstrap replicates of the whole analysis (each point resampled over its realizations).
REPLICATES = 200

#: The B0/Np minimum is looked for at ρ >= this, at F̄ = 1 (as the claim does).
MINIMUM_FROM = 0.75




@dataclass(frozen=True)
class ConvergencePoint:
    """One ensemble of the study.

    Attributes
    ----------
    preset : str
    n : int
    vc : float
        [d_ave / tau_c]
    realizations : int
    """

    preset: str
    n: int
    vc: float
    realizations: int

    @property
    def name(self) -> str:
        """``<preset>/n<N>_vc<vc>``, its directory relative to the run (and export) root."""
        return f"{self.preset}/n{self.n}_vc{self.vc:.2g}"


@dataclass(frozen=True)
class ConvergenceBudget:
    """Sizes of a convergence study.

    Attributes
    ----------
    name : str
    vcs : tuple of float
        Wall speeds of the vc series, at ``n_ref`` [d_ave / tau_c].
    ns : tuple of int
        Sizes of the N series, at ``vc_ref``.
    n_ref, vc_ref : int, float
        The point both series share.
    realizations : int
        Realizations of a point.
    fewer : tuple of ((n, vc), realizations)
        Points with fewer realizations (the expensive ones; the cost model decides).
    systems : tuple of str
        Presets run against vc and against N.
    vc_only : tuple of str
        Presets run against vc only.
    target_vc, target_n : float, int
        The paper's parameters the quantities are extrapolated to.
    size_check_n : int
        The paper's size check; the N fit is also evaluated there.
    description : str
    """

    name: str
    vcs: tuple
    ns: tuple
    n_ref: int
    vc_ref: float
    realizations: int
    fewer: tuple = ()
    systems: tuple = ("poly-kinetic", "poly-static")
    vc_only: tuple = ("mono-kinetic",)
    target_vc: float = 2.5e-5
    target_n: int = 2000
    size_check_n: int = 40000
    description: str = ""

    def realizations_at(self, n: int, vc: float) -> int:
        for (pn, pvc), r in self.fewer:
            if pn == n and math.isclose(pvc, vc):
                return int(r)
        return int(self.realizations)

    def to_dict(self) -> dict[str, Any]:
        return {k: (list(map(list, v)) if k == "fewer" else
                    list(v) if isinstance(v, tuple) else v)
                for k, v in ((k, getattr(self, k)) for k in self.__dataclass_fields__)}


#: The budgets of ``forcetopo reproduce --budget``: ``convergence`` fits this project's
#: 2-core machine in about 2 h (the cost model's expectation is printed at the start).
CONVERGENCE_BUDGETS: dict[str, ConvergenceBudget] = {
    "convergence": ConvergenceBudget(
        "convergence", vcs=(4e-4, 2e-4, 1e-4, 5e-5, 2.5e-5), ns=(500, 1000, 2000, 4000),
        n_ref=1000, vc_ref=1e-4, realizations=10,
        fewer=(((1000, 5e-5), 8), ((1000, 2.5e-5), 5), ((2000, 1e-4), 6), ((4000, 1e-4), 3)),
        description="the open claims against vc (4e-4 to the paper's 2.5e-5, N = 1000) and "
        "N (500 to 4000, vc = 1e-4); about 2 h on 2 cores"),
}


def is_convergence_budget(name: str) -> bool:
    return name in CONVERGENCE_BUDGETS


def convergence_points(budget: ConvergenceBudget) -> list[ConvergencePoint]:
    """Every point of the study, the vc series first (each point once)."""
    out: list[ConvergencePoint] = []
    seen = set()
    for preset in (*budget.systems, *budget.vc_only):
        pairs = [(budget.n_ref, vc) for vc in budget.vcs]
        if preset in budget.systems:
            pairs += [(n, budget.vc_ref) for n in budget.ns]
        for n, vc in pairs:
            key = (preset, n, round(vc, 15))
            if key not in seen:
                seen.add(key)
                out.append(ConvergencePoint(preset, int(n), float(vc),
                                            budget.realizations_at(n, vc)))
    return out


def convergence_core_seconds(budget: ConvergenceBudget) -> float:
    """Cost of the budget's realizations by the one cost model [core seconds]
    (:func:`forcetopo.ensemble.heartbeat.expected_seconds`)."""
    from ..ensemble.heartbeat import expected_seconds

    return sum(p.realizations * expected_seconds({"n": p.n, "vc": p.vc})
               for p in convergence_points(budget))


def convergence_lines(budget: ConvergenceBudget, workers: int) -> list[str]:
    """What the study runs, for ``forcetopo reproduce``'s start message."""
    from .plan import _duration

    points = convergence_points(budget)
    core = convergence_core_seconds(budget)
    fewer = ", ".join(f"{r} at N = {n}, vc = {vc:g}" for (n, vc), r in budget.fewer)
    return [
        f"budget {budget.name}: {budget.description}",
        f"  vc = {', '.join(f'{v:g}' for v in budget.vcs)} at N = {budget.n_ref}; N = "
        f"{', '.join(str(n) for n in budget.ns)} at vc = {budget.vc_ref:g}; "
        f"{', '.join(budget.systems)} on both, {', '.join(budget.vc_only) or 'none'} on vc only",
        f"  {len(points)} ensembles ({sum(p.realizations for p in points)} realizations): "
        f"{budget.realizations} per point" + (f", fewer where the cost model demands ({fewer})"
                                              if fewer else ""),
        f"  expected: about {_duration(core)} of simulation, {_duration(core / max(1, workers))}"
        f" wall time on {workers} worker{'s' if workers != 1 else ''} (a rough model of idle "
        "cores: a shared machine takes longer; finished realizations are skipped)",
    ]


def run_convergence_ensembles(budget: ConvergenceBudget, out: str | Path, *, seed: int = 0,
                              workers: int | None = None, client: Any = None,
                              progress: bool | None = True) -> list[Any]:
    """Run (or continue) every point of ``budget`` under ``out`` on one pool or cluster;
    one EnsembleResult per point (:func:`forcetopo.ensemble.run.run_ensembles`)."""
    from ..ensemble.run import EnsembleRequest, run_ensembles
    from ..simulate.config import build_config

    out = Path(out)
    requests = [EnsembleRequest(out / p.name,
                                (build_config(preset=p.preset,
                                              overrides={"n": p.n, "vc": p.vc}),),
                                p.realizations) for p in convergence_points(budget)]
    return run_ensembles(requests, seed=seed, workers=workers, client=client,
                         progress=progress)


# ----------------------------------------------------------------------------- quantities


def _index_near(grid: np.ndarray, value: float, tolerance: float) -> int | None:
    if grid.size == 0:
        return None
    k = int(np.argmin(np.abs(grid - value)))
    return k if abs(grid[k] - value) <= tolerance else None


def _quantities(grid: np.ndarray, thresholds: np.ndarray, stacks: Mapping[str, np.ndarray],
                pick: np.ndarray) -> dict[str, float]:
    """Every quantity of :data:`QUANTITIES` from the realizations ``pick`` of the stacks."""
    from ..ensemble.reduce import ensemble_statistics
    from .claims import RHO_TOLERANCE
    from .uncertainty import rho_c_of_stacks

    b0, z = stacks["b0"][pick], stacks["z"][pick]
    out = dict.fromkeys(QUANTITIES, math.nan)
    out["rho_c_b0"], out["rho_c_z"] = rho_c_of_stacks(grid, thresholds, b0, z)
    out["rho_c_offset"] = out["rho_c_b0"] - out["rho_c_z"]
    with np.errstate(divide="ignore", invalid="ignore"):
        per_n = ensemble_statistics(b0 / stacks["n"][pick][..., None])[0]
        npart = stacks["np"][pick]
        per_np = ensemble_statistics(np.where(npart > 0, b0 / npart, np.nan))[0]
    p = _index_near(grid, JAMMING_POINT[0], RHO_TOLERANCE)
    if p is not None:
        out["b0_per_n_jamming"] = float(per_n[p, int(np.argmin(np.abs(thresholds
                                                                      - JAMMING_POINT[1])))])
    p = _index_near(grid, PEAK_RHO, RHO_TOLERANCE)
    if p is not None and np.any(np.isfinite(per_n[p])):
        out["b0_per_n_peak"] = float(np.nanmax(per_n[p]))
    j = int(np.argmin(np.abs(thresholds - 1.0)))
    sel = (grid >= MINIMUM_FROM - 1e-9) & np.isfinite(per_np[:, j])
    if sel.sum() >= 3:
        x, y = grid[sel], per_np[sel, j]
        k = int(np.argmin(y))
        out["b0_np_min_rho"] = float(x[k])
        out["b0_np_rise"] = float(y[-1] - y[k])
    return out


def _point_stacks(ensemble: Path) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """``(grid, thresholds, stacks of b0, z, n, np)`` of an ensemble's used realizations."""
    from ..ensemble.reduce import rho_grid, stack_realizations
    from .uncertainty import used_records

    summary, records = used_records(ensemble, "the convergence analysis")
    grid = rho_grid([records[i].rho_target for i in sorted(records)])
    stacks = stack_realizations(records, {"b0": "threshold", "z": "scalar", "n": "scalar",
                                          "np": "threshold"}, grid)
    return grid, np.asarray(summary.thresholds, dtype=np.float64), stacks


def _half_interval(samples: np.ndarray) -> float:
    finite = samples[np.isfinite(samples)]
    if finite.size < max(2, samples.size // 2):
        return math.nan
    lo, hi = np.percentile(finite, [16.0, 84.0])
    return 0.5 * float(hi - lo)


# ----------------------------------------------------------------------------- fits


def _line(x: np.ndarray, y: np.ndarray, err: np.ndarray | None) -> tuple[float, float]:
    """Weighted least-squares ``y = a + b x`` over the finite points: ``(a, b)`` (NaN with
    fewer than two). Weights 1/err² where every error is finite and positive, else equal."""
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 2 or np.ptp(x[ok]) == 0:
        return math.nan, math.nan
    w = np.ones(int(ok.sum()))
    if err is not None:
        e = err[ok]
        if np.all(np.isfinite(e)) and np.all(e > 0):
            w = 1.0 / e**2
    b, a = np.polyfit(x[ok], y[ok], 1, w=np.sqrt(w))
    return float(a), float(b)


def _chi2(x, y, err, a, b) -> float:
    ok = np.isfinite(x) & np.isfinite(y) & np.isfinite(err) & (err > 0)
    dof = int(ok.sum()) - 2
    if dof <= 0 or not math.isfinite(a):
        return math.nan
    return float(np.sum(((y[ok] - a - b * x[ok]) / err[ok]) ** 2) / dof)


def _series(budget: ConvergenceBudget, points: Sequence[ConvergencePoint], preset: str):
    """Indices (into ``points``) of ``preset``'s vc series and N series."""
    vc = [i for i, p in enumerate(points) if p.preset == preset and p.n == budget.n_ref]
    ns = [i for i, p in enumerate(points) if p.preset == preset
          and math.isclose(p.vc, budget.vc_ref)] if preset in budget.systems else []
    return sorted(vc, key=lambda i: points[i].vc), sorted(ns, key=lambda i: points[i].n)


def _extrapolate(budget, points, preset, values: np.ndarray, errors: np.ndarray) -> dict:
    """The fits of one quantity of one system on one set of point values."""
    vc_idx, n_idx = _series(budget, points, preset)
    x_vc = np.array([points[i].vc for i in vc_idx])
    a, b = _line(x_vc, values[vc_idx], errors[vc_idx])
    out = {"vc_intercept": a, "vc_slope": b, "at_target_vc": a + b * budget.target_vc,
           "n_intercept": math.nan, "n_slope": math.nan, "n_shift": 0.0 if not n_idx else
           math.nan, "at_size_check": math.nan, "size_check_change": math.nan}
    if n_idx:
        x_n = np.array([points[i].n ** -0.5 for i in n_idx])
        c, d = _line(x_n, values[n_idx], errors[n_idx])
        out.update(n_intercept=c, n_slope=d,
                   n_shift=d * (budget.target_n ** -0.5 - budget.n_ref ** -0.5),
                   at_size_check=c + d * budget.size_check_n ** -0.5,
                   size_check_change=d * (budget.size_check_n ** -0.5
                                          - budget.target_n ** -0.5))
    out["at_paper"] = out["at_target_vc"] + out["n_shift"]
    return out


# ----------------------------------------------------------------------------- analysis


@dataclass
class ConvergenceAnalysis:
    """What :func:`analyze_convergence` found (``to_dict`` is ``convergence.json``'s core).

    Attributes
    ----------
    budget : ConvergenceBudget
    points : list of ConvergencePoint
        The points with data (missing ensembles are left out and listed in ``missing``).
    values, errors : dict of str to ndarray
        Quantity -> per point value and bootstrap error.
    used : list of int
        Realizations used per point.
    fits : dict
        ``fits[preset][quantity]`` -> the fit parameters, ``at_paper`` and each one's error.
    missing : list of str
    replicates : int
    seed : int
    """

    budget: ConvergenceBudget
    points: list[ConvergencePoint]
    values: dict[str, np.ndarray]
    errors: dict[str, np.ndarray]
    used: list[int]
    fits: dict[str, dict[str, dict[str, float]]] = field(default_factory=dict)
    missing: list[str] = field(default_factory=list)
    replicates: int = REPLICATES
    seed: int = 0

    def to_dict(self) -> dict[str, Any]:
        return {
            "budget": self.budget.to_dict(), "replicates": self.replicates, "seed": self.seed,
            "model": {"vc": "q = a + b vc (at n_ref)", "n": "q = c + d / sqrt(N) (at vc_ref)",
                      "at_paper": "q_vc(target_vc) + q_N(target_n) - q_N(n_ref)",
                      "errors": "half the 16-84 % interval of bootstrap replicates"},
            "quantities": {k: v[0] for k, v in QUANTITIES.items()},
            "points": [{"name": p.name, "preset": p.preset, "n": p.n, "vc": p.vc,
                        "realizations": self.used[i],
                        "values": {k: _num(self.values[k][i]) for k in QUANTITIES},
                        "errors": {k: _num(self.errors[k][i]) for k in QUANTITIES}}
                       for i, p in enumerate(self.points)],
            "fits": jsonable(self.fits), "missing": self.missing,
        }


def _num(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def analyze_convergence(budget: ConvergenceBudget, run_dir: str | Path, *,
                        replicates: int = REPLICATES, seed: int = 0,
                        say: Callable[[str], None] = lambda m: None,
                        progress: bool | None = None) -> ConvergenceAnalysis:
    """The quantities at every point, their fits and the values at the paper's parameters.

    Parameters
    ----------
    budget : ConvergenceBudget
    run_dir : str or Path
        The study's run directory (its points' ensembles with their measures files).
    replicates : int
        Bootstrap replicates (0: point values only, NaN errors).
    seed : int
        Seed of the resampling.
    say : callable
        Receives one line per point read.
    progress : bool or None
        A progress bar of the replicates on stderr (None: when it is a terminal).

    Cost: about 20 ms of CPU per point and replicate (two inflections, the means): some
    minutes for the ``convergence`` budget at 400 replicates.

    Raises
    ------
    InputError
        No point of the budget has a summary under ``run_dir``.
    """
    from .._progress import ProgressBar

    run_dir = Path(run_dir)
    points, data, missing = [], [], []
    for p in convergence_points(budget):
        d = run_dir / p.name
        if not (d / SUMMARY_H5).exists():
            missing.append(p.name)
            continue
        say(f"convergence: {p.name}")
        points.append(p)
        data.append(_point_stacks(d))
    if not points:
        raise InputError(f"no convergence ensemble (summary.h5) under {str(run_dir)!r}; run "
                         "forcetopo reproduce --budget convergence first")
    keys = list(QUANTITIES)
    count = [int(s["b0"].shape[0]) for _, _, s in data]
    rng = np.random.default_rng(seed)
    reps = np.full((replicates, len(points), len(keys)), np.nan)
    point = np.full((len(points), len(keys)), np.nan)
    bar = ProgressBar(len(points) * (replicates + 1), enabled=None if progress is None
                      else bool(progress))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for i, (grid, thr, stacks) in enumerate(data):
            q = _quantities(grid, thr, stacks, np.arange(count[i]))
            point[i] = [q[k] for k in keys]
            for r in range(replicates):
                q = _quantities(grid, thr, stacks, rng.integers(0, count[i], size=count[i]))
                reps[r, i] = [q[k] for k in keys]
                bar.update(i * (replicates + 1) + r + 1, point=points[i].name)
    bar.close()
    errors = np.array([[_half_interval(reps[:, i, j]) if replicates else math.nan
                        for j in range(len(keys))] for i in range(len(points))])
    analysis = ConvergenceAnalysis(budget, points, {k: point[:, j] for j, k in enumerate(keys)},
                                   {k: errors[:, j] for j, k in enumerate(keys)}, count,
                                   missing=missing, replicates=replicates, seed=seed)
    for preset in dict.fromkeys(p.preset for p in points):
        analysis.fits[preset] = {}
        for j, k in enumerate(keys):
            fit = _extrapolate(budget, points, preset, point[:, j], errors[:, j])
            rep_fits = [_extrapolate(budget, points, preset, reps[r, :, j], errors[:, j])
                        for r in range(replicates)]
            for name in list(fit):
                fit[name + "_error"] = _half_interval(np.array([f[name] for f in rep_fits])) \
                    if replicates else math.nan
            vc_idx, n_idx = _series(budget, points, preset)
            fit["vc_chi2"] = _chi2(np.array([points[i].vc for i in vc_idx]), point[vc_idx, j],
                                   errors[vc_idx, j], fit["vc_intercept"], fit["vc_slope"])
            fit["n_chi2"] = _chi2(np.array([points[i].n ** -0.5 for i in n_idx]),
                                  point[n_idx, j], errors[n_idx, j], fit["n_intercept"],
                                  fit["n_slope"]) if n_idx else math.nan
            direct = [i for i in vc_idx if math.isclose(points[i].vc, budget.target_vc)]
            fit["measured_at_target_vc"] = point[direct[0], j] if direct else math.nan
            fit["measured_at_target_vc_error"] = errors[direct[0], j] if direct else math.nan
            fit["model"] = "vc and 1/sqrt(N)" if n_idx else f"vc only (N = {budget.n_ref})"
            analysis.fits[preset][k] = fit
    return analysis


# ----------------------------------------------------------------------------- export


def _csv(rows: Sequence[Sequence[Any]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    for row in rows:
        w.writerow(["" if isinstance(v, float) and not math.isfinite(v) else
                    (f"{v:.10g}" if isinstance(v, float) else v) for v in row])
    return buf.getvalue()


FIT_COLUMNS = ("model", "vc_intercept", "vc_slope", "vc_chi2", "n_intercept", "n_slope",
               "n_chi2", "measured_at_target_vc", "at_target_vc", "n_shift", "at_paper",
               "at_size_check", "size_check_change")


def export_convergence(analysis: ConvergenceAnalysis, run_dir: str | Path,
                       data_dir: str | Path, *, command: str | None = None,
                       wall_seconds: float | None = None) -> list[Path]:
    """Write the study's reduced data into ``data_dir`` (each file atomically); the files."""
    from .. import __version__
    from ..ensemble.summary import read_summary
    from .export import SWEEP_KEYS, check_not_a_run_directory, export_summary, machine_info

    run_dir, data_dir = Path(run_dir), Path(data_dir)
    check_not_a_run_directory(data_dir)
    data_dir.mkdir(parents=True, exist_ok=True)
    files, seeds = [], {}
    for p in analysis.points:
        files.append(export_summary(run_dir / p.name, data_dir / p.name / SUMMARY_H5,
                                    keys=(*SWEEP_KEYS, "b0_per_np")))
        s = read_summary(run_dir / p.name)
        seeds[p.name] = {"root_seed": s.parameters.get("root_seed"),
                         "seeds": [int(x) for x in s.seeds]}
    keys = list(QUANTITIES)
    rows = [["ensemble", "preset", "n", "vc", "realizations",
             *(c for k in keys for c in (k, k + "_error"))]]
    for i, p in enumerate(analysis.points):
        rows.append([p.name, p.preset, p.n, float(p.vc), analysis.used[i],
                     *(float(v) for k in keys for v in (analysis.values[k][i],
                                                         analysis.errors[k][i]))])
    files.append(write_text_atomically(data_dir / "points.csv", _csv(rows)))
    rows = [["preset", "quantity", *(c for k in FIT_COLUMNS for c in
                                     ((k,) if k == "model" else (k, k + "_error")))]]
    for preset, fits in analysis.fits.items():
        for k, fit in fits.items():
            row = [preset, k]
            for c in FIT_COLUMNS:
                row += [fit[c]] if c == "model" else [float(fit[c]),
                                                      float(fit.get(c + "_error", math.nan))]
            rows.append(row)
    files.append(write_text_atomically(data_dir / "extrapolation.csv", _csv(rows)))
    doc = {"format": CONVERGENCE_FORMAT, "format_version": CONVERGENCE_VERSION,
           **analysis.to_dict(), "seeds": seeds, "forcetopo_version": __version__,
           "command": command, "wall_seconds": wall_seconds, "machine": machine_info(),
           "exported_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    files.append(write_text_atomically(data_dir / CONVERGENCE_JSON,
                                       json.dumps(doc, indent=1, ensure_ascii=False,
                                                  allow_nan=False) + "\n"))
    return files


# ----------------------------------------------------------------------------- pipeline


def check_convergence_inputs(budget: ConvergenceBudget, out: str | Path,
                             data_out: str | Path | None, figures_out: str | Path | None, *,
                             figures: bool = True) -> tuple[Path, Path]:
    """The export and figures directories (defaults filled in) after the checks
    :func:`forcetopo.reproduce.pipeline.reproduce` makes before it runs anything: the export
    outside ``out`` and not a run directory, every directory writable; InputError if not."""
    from .export import check_not_a_run_directory
    from .pipeline import check_paths, check_writable

    out = Path(out)
    data_dir = Path(data_out) if data_out is not None else \
        Path("data/reproduction") / budget.name
    figures_dir = Path(figures_out) if figures_out is not None else out / "figures"
    check_paths(out, data_dir)
    check_not_a_run_directory(data_dir)
    for path, option in ((out, "--out"), (data_dir, "--data-out")):
        check_writable(path, option)
    if figures:
        check_writable(figures_dir, "--figures-out")
    return data_dir, figures_dir


def reproduce_convergence(budget: ConvergenceBudget, out: str | Path, *,
                          data_out: str | Path | None = None,
                          figures_out: str | Path | None = None, workers: int | None = None,
                          client: Any = None, seed: int = 0, figures: bool = True,
                          replicates: int = REPLICATES, progress: bool | None = True,
                          command: str | None = None,
                          say: Callable[[str], None] = lambda m: None):
    """Run (or continue) the study, analyse, export and draw; a ReproduceOutcome.

    Parameters as for :func:`forcetopo.reproduce.pipeline.reproduce` (``replicates`` replaces
    its ``resamples``). The outcome's ``claims`` is empty; its ``convergence`` holds the
    lines of the extrapolation table.
    """
    from ..ensemble.lock import holding_lock
    from .pipeline import ReproduceOutcome, _failures

    out = Path(out)
    data_dir, figures_dir = check_convergence_inputs(budget, out, data_out, figures_out,
                                                     figures=figures)

    @holding_lock("out", what="reproduction directory")
    def _run(out: Path) -> ReproduceOutcome:
        t0 = time.perf_counter()
        outcome = ReproduceOutcome(budget=budget, out=out, data_dir=data_dir,
                                   figures_dir=figures_dir if figures else None)
        say(f"ensembles -> {out}")
        results = run_convergence_ensembles(budget, out, seed=seed, workers=workers,
                                            client=client, progress=progress)
        outcome.run = results
        outcome.interrupted = next((r.interrupted for r in results if r.interrupted), "")
        outcome.failed = sum(_failures(r) for r in results)
        if outcome.interrupted:
            outcome.wall_seconds = time.perf_counter() - t0
            return outcome
        ens = time.perf_counter() - t0
        say(f"convergence analysis ({replicates} bootstrap replicates)")
        analysis = analyze_convergence(budget, out, replicates=replicates, seed=seed, say=say,
                                       progress=progress)
        say(f"export -> {data_dir}")
        outcome.exported = export_convergence(analysis, out, data_dir, command=command,
                                              wall_seconds=ens)
        outcome.export_bytes = sum(p.stat().st_size for p in outcome.exported)
        doc = read_convergence(data_dir)
        outcome.convergence = convergence_table(doc).splitlines()
        if figures:
            from ..figures.convergence import draw_convergence

            say(f"figures (from {data_dir}) -> {figures_dir}")
            outcome.figures = draw_convergence(doc, figures_dir)
        outcome.wall_seconds = time.perf_counter() - t0
        return outcome

    return _run(out)
