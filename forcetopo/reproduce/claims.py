"""The paper's checkable claims, each evaluated on our ensembles: ``claims.json`` and a table.

Every claim of Kondic et al., EPL 97, 54001 (2012) that the ensembles can test becomes one
:class:`Claim`: the paper's statement (with its figure), our number with its error bar, the
ensembles it came from, a verdict and a one-sentence reason that states the numbers. The data
come from :func:`forcetopo.figures.sources.load_sources`, so a run directory and an exported
data directory (``data/reproduction/<budget>/``) give the same table.

Error bars
    ``s.e.`` is the standard error of an ensemble mean, ``std / sqrt(count)`` (the summary's
    realization standard deviation and count at that grid point); two independent ensembles
    are compared with ``sqrt(se_a**2 + se_b**2)``. ρ_c carries its 68 % bootstrap interval
    from ``rho_c.csv`` (:mod:`forcetopo.reproduce.uncertainty`; half its width is the
    error); without that file its error is unknown and taken as 0. Quantities read off a
    curve (F̄m, a peak width) carry the threshold spacing as resolution, or more where the
    curve's own s.e. blurs them (see :func:`peak_position` and :func:`half_height_width`).

Verdicts
    ``agree``: the data show the paper's statement beyond the error bars (a difference in the
    stated direction by more than :data:`SIGNIFICANCE` times its error, values inside the
    stated range within their error); ``disagree``: the data show the opposite beyond the
    error bars; ``not yet``: the data are missing (an ensemble, a ρ never reached, a NaN
    ρ_c) or too noisy to decide. The rules of each claim are in its evaluator's docstring
    and in ``docs/reproduction.md``.

Run ``python -m forcetopo.reproduce.claims DIR`` to print the table (``--fill FILE.md``
replaces the section between ``<!-- claims -->`` and ``<!-- /claims -->`` in FILE.md).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from .._atomic import write_text_atomically
from ..errors import InputError

__all__ = ["Claim", "CLAIMS", "SIGNIFICANCE", "evaluate_claims", "claims_table",
           "write_claims_json", "read_claims_json", "fill_markdown", "difference_verdict",
           "trend_verdict", "range_verdict", "half_height_width", "peak_position",
           "interior_extremum", "NEAR_JAMMING", "B1_CHANGE_RANGE"]

AGREE, DISAGREE, NOT_YET = "agree", "disagree", "not yet"

#: A difference counts when it exceeds this many times its error (about 95 % one-sided).
SIGNIFICANCE = 2.0

#: Packing fractions above jamming where the B0(F̄) peak is followed (nearest snapshots).
PEAK_RHOS = (0.78, 0.80, 0.85, 0.90)

#: Packing fractions below 0.75 where the B0(F̄) plateau is checked.
PLATEAU_RHOS = (0.65, 0.70)

#: A B0(F̄) curve whose width at half height is at least this is a "broad plateau" [F̄].
PLATEAU_MIN_WIDTH = 1.5

#: "Large ρ": the comparisons of the systems are made at ρ >= this.
LARGE_RHO = 0.85

#: The threshold "comparable to <F>" of the cluster-size comparisons [F̄].
FBAR_ONE = 1.0

#: Second and third neighbour distances of a triangular crystal [d_ave].
CRYSTAL_PEAKS = (math.sqrt(3.0), 2.0)

#: Half width of the r window a g(r) peak height is taken from [d_ave].
CRYSTAL_WINDOW = 0.05

#: Round-off allowed when a distance in ρ between grid values is compared with a limit.
_RHO_EPS = 1e-9

#: A snapshot counts as "at ρ" if its target is within this of ρ.
RHO_TOLERANCE = 0.0026

#: The range of ρ through which the paper's B0 (and, it says, B1) show the network's change.
B1_CHANGE_RANGE = (0.75, 0.80)

#: Resamplings of a mean curve within its s.e. for the error of its inflection point.
RESAMPLINGS = 200

#: "Near jamming": a peak within this of the ensemble's ρ_c(Z) (six snapshot spacings).
NEAR_JAMMING = 0.03

#: Diagrams whose rate of change is checked for a peak near jamming (interaction complex).
RATE_KEYS = ("change_w1_pd0_interaction", "change_w1_pd1_interaction")

#: The PD1 reading compared between friction models: total persistence of the loops.
PD1_KEY = "tp_pd1_interaction"

#: The friction pairs (static, kinetic) compared, same polydispersity.
FRICTION_PAIRS = (("poly-static", "poly-kinetic"), ("mono-static", "mono-kinetic"))

CLAIMS_FORMAT = "forcetopo-claims"
CLAIMS_VERSION = "1.0"


@dataclass
class Claim:
    """One claim of the paper and its check.

    Attributes
    ----------
    id : str
        Short identifier (``"rho_c_mu_range"``).
    figure : str
        Where the paper makes it (``"Fig. 4d"``, ``"text, p. 5"``).
    statement : str
        The paper's statement (quoted or paraphrased).
    measured : str
        Our number with its error bar, as text (``"0.801 +/- 0.004"``).
    value, error : float
        The main number and its error (NaN where not applicable).
    ensembles : list of str
        Ensembles it came from (relative to the reproduction root where possible).
    verdict : str
        ``"agree"``, ``"disagree"`` or ``"not yet"``.
    reason : str
        One sentence with the numbers behind the verdict.
    details : dict
        Further numbers (per ensemble or per ρ).
    """

    id: str
    figure: str
    statement: str
    measured: str = ""
    value: float = math.nan
    error: float = math.nan
    ensembles: list[str] = field(default_factory=list)
    verdict: str = NOT_YET
    reason: str = ""
    details: dict[str, Any] = field(default_factory=dict)


# ----------------------------------------------------------------------------- verdict rules


def _finite(*values: float) -> bool:
    return all(v is not None and math.isfinite(v) for v in values)


def difference_verdict(diff: float, error: float, *, expect: int) -> str:
    """Verdict on a difference expected to have the sign ``expect`` (+1 or -1).

    ``agree`` if ``expect * diff > SIGNIFICANCE * error``, ``disagree`` if
    ``expect * diff < -SIGNIFICANCE * error``, else ``not yet`` (also for NaN).
    """
    if not _finite(diff, error):
        return NOT_YET
    if expect * diff > SIGNIFICANCE * error:
        return AGREE
    if expect * diff < -SIGNIFICANCE * error:
        return DISAGREE
    return NOT_YET


def range_verdict(values: Sequence[float], errors: Sequence[float], lo: float,
                  hi: float, *, resolution: float = 0.0) -> str:
    """Verdict on "every value lies in [lo, hi]".

    ``not yet`` if a value is NaN or there is none; ``disagree`` if a value is outside the
    range by more than ``SIGNIFICANCE`` times its error; ``agree`` if every value is inside
    within one error; ``not yet`` otherwise. An error is taken as at least ``resolution``
    (the accuracy of a value beyond its statistical error, e.g. of ρ_c read off a curve
    sampled every 0.005 in ρ).
    """
    if not values or not all(_finite(v) for v in values):
        return NOT_YET
    errs = [max(e if _finite(e) else 0.0, resolution) for e in errors]
    outside = [max(lo - v, v - hi, 0.0) for v in values]
    if any(o > SIGNIFICANCE * e for o, e in zip(outside, errs) if o > 0):
        return DISAGREE
    if all(o <= e for o, e in zip(outside, errs)):
        return AGREE
    return NOT_YET


def trend_verdict(x: Sequence[float], values: Sequence[float], errors: Sequence[float], *,
                  expect: int) -> tuple[str, float, float]:
    """Verdict on "values change monotonically with x in the direction ``expect``".

    The slope is a least-squares line through the points (weights 1/error**2 when every
    error is positive, else equal weights); its error is propagated from the point errors,
    or from the residuals when no errors are known. ``disagree`` if the slope has the wrong
    sign beyond ``SIGNIFICANCE`` errors, or (errors known) if one step between neighbours
    goes the wrong way by more than ``SIGNIFICANCE`` times its error; ``agree`` if the slope has the expected
    sign beyond ``SIGNIFICANCE`` errors and no step goes significantly the wrong way;
    ``not yet`` otherwise, or with a NaN or fewer than two points.

    Returns
    -------
    (str, float, float)
        Verdict, slope and its error [units of values per unit of x].
    """
    x = np.asarray(x, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    e = np.asarray(errors, dtype=np.float64)
    if v.size < 2 or not np.all(np.isfinite(v)) or not np.all(np.isfinite(x)):
        return NOT_YET, math.nan, math.nan
    e = np.where(np.isfinite(e), e, 0.0)
    order = np.argsort(x)
    x, v, e = x[order], v[order], e[order]
    known = bool(np.all(e > 0))
    w = 1.0 / e ** 2 if known else np.ones_like(v)
    xm = np.sum(w * x) / np.sum(w)
    sxx = np.sum(w * (x - xm) ** 2)
    if sxx <= 0:
        return NOT_YET, math.nan, math.nan
    slope = float(np.sum(w * (x - xm) * (v - np.sum(w * v) / np.sum(w))) / sxx)
    if known:
        slope_err = float(math.sqrt(1.0 / sxx))
    elif v.size > 2:
        resid = v - (np.sum(w * v) / np.sum(w) + slope * (x - xm))
        slope_err = float(math.sqrt(np.sum(resid ** 2) / (v.size - 2) / sxx))
    else:
        slope_err = 0.0
    steps = np.diff(v) * expect
    step_err = np.sqrt(e[1:] ** 2 + e[:-1] ** 2)
    wrong_step = known and bool(np.any(steps < -SIGNIFICANCE * step_err))
    if expect * slope < -SIGNIFICANCE * slope_err or wrong_step:
        return DISAGREE, slope, slope_err
    if expect * slope > SIGNIFICANCE * slope_err:
        return AGREE, slope, slope_err
    return NOT_YET, slope, slope_err


# ----------------------------------------------------------------------------- curve readings


def half_height_width(x: np.ndarray, y: np.ndarray) -> float:
    """Width of a curve at half its maximum: the total length of x where ``y >= max(y) / 2``.

    Equal to the full width at half maximum for a single peak; for a plateau it is the
    plateau's extent. Counting every point above half height (not only the contiguous run
    around the maximum) keeps a noisy dip from cutting the width in two.

    Parameters
    ----------
    x : (K,) ndarray of float64
        Increasing abscissa (e.g. thresholds F̄).
    y : (K,) ndarray of float64

    Returns
    -------
    float
        [units of x]; NaN if ``y`` has a NaN or is nowhere positive.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if not np.all(np.isfinite(y)) or y.size < 2 or not np.max(y) > 0:
        return math.nan
    cell = np.gradient(x) if x.size > 1 else np.ones(1)
    return float(np.sum(cell[y >= 0.5 * np.max(y)]))


def peak_position(x: np.ndarray, y: np.ndarray, se: np.ndarray) -> tuple[float, float]:
    """The x of the maximum of ``y`` and its uncertainty.

    The uncertainty is half the extent of the x where ``y`` is within its standard error of
    the maximum (where the peak could be, given the noise), at least half the grid spacing.

    Returns
    -------
    (float, float)
        [units of x]; NaN if ``y`` has a NaN.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    se = np.where(np.isfinite(se), np.asarray(se, dtype=np.float64), 0.0)
    if not np.all(np.isfinite(y)) or y.size == 0:
        return math.nan, math.nan
    k = int(np.argmax(y))
    near = x[y >= y[k] - se[k]]
    spacing = float(np.min(np.diff(x))) if x.size > 1 else 0.0
    return float(x[k]), max(0.5 * float(near.max() - near.min()), 0.5 * spacing)


def interior_extremum(x: np.ndarray, y: np.ndarray, se: np.ndarray, *,
                      kind: str) -> tuple[str, float, float, float]:
    """Does ``y(x)`` have an interior maximum (``kind="max"``) or minimum (``"min"``)?

    ``agree`` if the extremum lies inside and exceeds both end values by more than
    ``SIGNIFICANCE`` combined standard errors; ``disagree`` if it lies at an end (the curve
    never turns back); ``not yet`` if one side is within the noise, or on NaN.

    Returns
    -------
    (str, float, float, float)
        Verdict, the x of the extremum, its depth below (or height above) the near end and
        above the far end, in units of ``y``.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    se = np.where(np.isfinite(se), np.asarray(se, dtype=np.float64), 0.0)
    if y.size < 3 or not np.all(np.isfinite(y)):
        return NOT_YET, math.nan, math.nan, math.nan
    sign = 1.0 if kind == "max" else -1.0
    k = int(np.argmax(sign * y))
    left = sign * (y[k] - y[0])
    right = sign * (y[k] - y[-1])
    el = math.hypot(se[k], se[0])
    er = math.hypot(se[k], se[-1])
    if k in (0, y.size - 1):
        return DISAGREE, float(x[k]), float(left), float(right)
    if left > SIGNIFICANCE * el and right > SIGNIFICANCE * er:
        return AGREE, float(x[k]), float(left), float(right)
    return NOT_YET, float(x[k]), float(left), float(right)


# ----------------------------------------------------------------------------- data access


class _Missing(Exception):
    """Data a claim needs is absent: the claim is ``not yet`` with this reason."""


def _se(summary, key: str) -> np.ndarray:
    std = np.asarray(summary.std[key], dtype=np.float64)
    count = np.asarray(summary.count[key], dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        return std / np.sqrt(count)


def _rho_index(summary, rho: float) -> int:
    grid = np.asarray(summary.rho_target)
    if grid.size == 0:
        raise _Missing("an empty summary")
    p = int(np.argmin(np.abs(grid - rho)))
    if abs(grid[p] - rho) > RHO_TOLERANCE:
        raise _Missing(f"no snapshot at rho={rho:g}")
    return p


def _key(summary, key: str) -> tuple[np.ndarray, np.ndarray]:
    if key not in summary.mean:
        raise _Missing(f"the summaries hold no {key}")
    return np.asarray(summary.mean[key], dtype=np.float64), _se(summary, key)


def _thr_index(summary, fbar: float) -> int:
    t = np.asarray(summary.thresholds)
    return int(np.argmin(np.abs(t - fbar)))


class _Context:
    """The sources plus names relative to the root for the ``ensembles`` column."""

    def __init__(self, sources, root: Path | None):
        self.sources = sources
        self.root = root

    def name(self, entry) -> str:
        if self.root is not None:
            try:
                return Path(entry.path).resolve().relative_to(self.root.resolve()).as_posix()
            except ValueError:
                pass
        return str(entry.path)

    def system(self, preset: str):
        entry = self.sources.system(preset)
        if entry is None:
            raise _Missing(f"no {preset} ensemble")
        return entry


def _pm(value: float, error: float, digits: int = 3) -> str:
    if not _finite(value):
        return "n/a"
    if not _finite(error) or error == 0:
        return f"{value:.{digits}f}"
    return f"{value:.{digits}f} ± {error:.{digits}f}"


def _rho_c(entry, which: str) -> tuple[float, float]:
    value, lo, hi = entry.rho_c.get(which, (math.nan, math.nan, math.nan))
    err = 0.5 * (hi - lo) if _finite(lo, hi) else math.nan
    return float(value), float(err)


# ----------------------------------------------------------------------------- the claims


def _rho_c_sweep(key: str, which: str, lo: float, hi: float, part: str):
    name = {"mu": "μ", "rp": "rp"}[key]
    curve = {"b0": "B0(ρ; F̄m)", "z": "Z(ρ)"}[which]
    other = "rp = 0.2" if key == "mu" else "μ = 0.5"

    def evaluate(ctx: _Context, claim: Claim) -> None:
        members = ctx.sources.sweep(key)
        if not members:
            raise _Missing(f"no {key} sweep")
        xs = [m.sweep_value(key) for m in members]
        vals, errs = zip(*(_rho_c(m, which) for m in members))
        claim.ensembles = [ctx.name(m) for m in members]
        claim.details = {"values": {f"{key}={x:g}": {"rho_c": v, "error": e}
                                    for x, v, e in zip(xs, vals, errs)}}
        listing = ", ".join(f"{x:g}: {_pm(v, e)}" for x, v, e in zip(xs, vals, errs))
        nan = [f"{x:g}" for x, v in zip(xs, vals) if not _finite(v)]
        no_errors = not any(_finite(e) and e > 0 for e in errs)
        if part == "range":
            finite = [v for v in vals if _finite(v)]
            resolution = _rho_c_resolution(members)
            claim.value = min(finite) if finite else math.nan
            claim.error = max((max(e, resolution) for e in errs if _finite(e)),
                              default=math.nan)
            claim.measured = (f"{min(finite):.3f}–{max(finite):.3f}" if finite else "n/a")
            claim.verdict = range_verdict(list(vals), list(errs), lo, hi,
                                          resolution=resolution)
            claim.details["resolution"] = resolution
            claim.reason = f"ρ_c from {curve} against {name} ({listing})"
            if nan:
                claim.reason += f"; no inflection found at {name} = {', '.join(nan)}"
            else:
                claim.reason += f" against the range {lo:g}–{hi:g}"
                out = [f"{name} = {x:g} by {max(lo - v, v - hi):.3f}"
                       for x, v in zip(xs, vals) if v < lo or v > hi]
                if out:
                    claim.reason += f"; outside: {', '.join(out)}"
                if resolution > 0:
                    claim.reason += (f" (errors taken as at least {resolution:.4f}, half the "
                                     "ρ spacing of the snapshots: the paper's range is "
                                     f"approximate, {lo:g} ≲ ρ_c ≲ {hi:g})")
        else:
            verdict, slope, slope_err = trend_verdict(xs, vals, errs, expect=-1)
            claim.value, claim.error = slope, slope_err
            claim.measured = f"slope {_pm(slope, slope_err)} per unit {name}"
            claim.verdict = verdict
            claim.reason = f"ρ_c from {curve} against {name} ({listing})"
            claim.reason += (f"; no inflection found at {name} = {', '.join(nan)}" if nan else
                             f"; least-squares slope {_pm(slope, slope_err)}")
            if not nan:
                claim.reason += _wrong_steps(xs, vals, errs, name, expect=-1)
        if no_errors:
            claim.reason += " (no bootstrap error bars: rho_c.csv absent, errors taken as 0)"
        claim.reason += "."

    statement = (f"ρ_c lies in {lo:g}–{hi:g} as {name} varies ({other})" if part == "range"
                 else f"ρ_c is a monotonically decreasing function of {name} ({other})")
    return Claim(id=f"rho_c_{which}_{key}_{part}", figure="text, ρ_c study (p. 5)",
                 statement=statement + f"; ρ_c from {curve}"), evaluate


def _rho_c_resolution(members) -> float:
    """Half the median ρ spacing of the members' snapshots: the accuracy of a ρ_c compared
    with the paper's values beyond its bootstrap error (the inflection moves by about this
    much when the smoothing bandwidth changes from 3 % to 8 % of the ρ range)."""
    spacings = [float(np.median(np.diff(np.asarray(m.summary.rho_target))))
                for m in members if np.asarray(m.summary.rho_target).size > 1]
    return 0.5 * float(np.median(spacings)) if spacings else 0.0


def _wrong_steps(xs, vals, errs, name: str, *, expect: int) -> str:
    """``"; but ρ_c rises from μ = 0.2 to 0.4 by 0.005 ± 0.002"`` for each step between
    neighbours that goes the wrong way by more than SIGNIFICANCE errors (else "")."""
    order = np.argsort(xs)
    x = np.asarray(xs, dtype=float)[order]
    v = np.asarray(vals, dtype=float)[order]
    e = np.asarray([er if _finite(er) else 0.0 for er in errs], dtype=float)[order]
    parts = []
    for k in range(len(x) - 1):
        step, err = v[k + 1] - v[k], math.hypot(e[k], e[k + 1])
        if err > 0 and expect * step < -SIGNIFICANCE * err:
            parts.append(f"{name} = {x[k]:g} to {x[k + 1]:g} by {abs(step):.3f} ± {err:.3f}")
    word = "rises" if expect < 0 else "falls"
    return f"; but ρ_c {word} from {'; from '.join(parts)}" if parts else ""


def _inflections_coincide(ctx: _Context, claim: Claim) -> None:
    """Per ensemble |ρ_c(B0) - ρ_c(Z)| against max(SIGNIFICANCE * combined error, ρ spacing)
    ("within the accuracy of our data": the snapshot spacing in ρ is the data's resolution).
    agree: every ensemble with both ρ_c finite within tolerance; disagree: more than half
    outside; not yet: none with both finite, or a mixed result."""
    rows, inside, outside, missing = {}, [], [], []
    for e in ctx.sources.entries:
        b, eb = _rho_c(e, "b0")
        z, ez = _rho_c(e, "z")
        name = ctx.name(e)
        if not _finite(b, z):
            missing.append(name)
            continue
        comb = math.hypot(eb if _finite(eb) else 0.0, ez if _finite(ez) else 0.0)
        grid = np.asarray(e.summary.rho_target)
        spacing = float(np.median(np.diff(grid))) if grid.size > 1 else 0.0
        tol = max(SIGNIFICANCE * comb, spacing)
        rows[name] = {"rho_c_b0": b, "rho_c_z": z, "difference": b - z, "tolerance": tol}
        (inside if abs(b - z) <= tol else outside).append(name)
    claim.ensembles = list(rows) + missing
    claim.details = {"ensembles": rows, "no_rho_c": missing}
    checked = len(inside) + len(outside)
    if not checked:
        claim.verdict = NOT_YET
        claim.reason = (f"no ensemble has both ρ_c finite ({len(missing)} have a NaN "
                        "ρ_c: the curves are too noisy or too short).")
        claim.measured = "n/a"
        return
    worst = max(rows.values(), key=lambda r: abs(r["difference"]) / r["tolerance"])
    claim.value = max(abs(r["difference"]) for r in rows.values())
    claim.error = worst["tolerance"]
    claim.measured = f"max |Δρ_c| = {claim.value:.3f}; within tolerance in {len(inside)}/{checked}"
    claim.verdict = AGREE if not outside else (DISAGREE if len(outside) > checked / 2
                                              else NOT_YET)
    claim.reason = (f"|ρ_c(B0) − ρ_c(Z)| is within tolerance in {len(inside)} of {checked} "
                    f"ensembles" + (f" (outside: {', '.join(outside)})" if outside else "")
                    + (f"; {len(missing)} ensembles have a NaN ρ_c" if missing else "") + ".")


def _plateau(ctx: _Context, claim: Claim) -> None:
    """Width at half height of B0/N(F̄) at each ρ of PLATEAU_RHOS (poly-kinetic). agree: all
    at least PLATEAU_MIN_WIDTH within their error; disagree: one narrower by more than
    SIGNIFICANCE errors; not yet otherwise."""
    e = ctx.system("poly-kinetic")
    mean, se = _key(e.summary, "b0_per_n")
    t = np.asarray(e.summary.thresholds)
    claim.ensembles = [ctx.name(e)]
    widths, errs = [], []
    for rho in PLATEAU_RHOS:
        p = _rho_index(e.summary, rho)
        w, err = _width_with_error(t, mean[p], se[p])
        widths.append(w)
        errs.append(err)
    claim.details = {f"rho={r:g}": {"width": w, "error": er}
                     for r, w, er in zip(PLATEAU_RHOS, widths, errs)}
    claim.value, claim.error = min(widths), errs[int(np.argmin(widths))]
    claim.measured = ", ".join(f"ρ={r:g}: {_pm(w, er, 2)}" for r, w, er in
                               zip(PLATEAU_RHOS, widths, errs))
    claim.verdict = range_verdict(widths, errs, PLATEAU_MIN_WIDTH, math.inf)
    claim.reason = (f"B0/N(F̄) stays above half its maximum over a width in F̄ of "
                    f"{claim.measured} against a plateau's ≥ {PLATEAU_MIN_WIDTH:g}.")


def _width_with_error(t: np.ndarray, y: np.ndarray, se: np.ndarray) -> tuple[float, float]:
    w = half_height_width(t, y)
    se = np.where(np.isfinite(se), se, 0.0)
    spread = abs(half_height_width(t, y + se) - half_height_width(t, np.maximum(y - se, 0)))
    spacing = float(np.min(np.diff(t))) if t.size > 1 else 0.0
    return w, max(0.5 * spread, spacing) if _finite(spread) else spacing


def _peak(part: str):
    def evaluate(ctx: _Context, claim: Claim) -> None:
        e = ctx.system("poly-kinetic")
        mean, se = _key(e.summary, "b0_per_n")
        t = np.asarray(e.summary.thresholds)
        claim.ensembles = [ctx.name(e)]
        rhos, vals, errs = [], [], []
        for rho in PEAK_RHOS:
            p = _rho_index(e.summary, rho)
            if part == "position":
                v, er = peak_position(t, mean[p], se[p])
            else:
                v, er = _width_with_error(t, mean[p], se[p])
            rhos.append(rho)
            vals.append(v)
            errs.append(er)
        verdict, slope, slope_err = trend_verdict(rhos, vals, errs, expect=-1)
        what = "F̄m" if part == "position" else "width at half height"
        claim.details = {f"rho={r:g}": {what: v, "error": er}
                         for r, v, er in zip(rhos, vals, errs)}
        claim.value, claim.error = slope, slope_err
        claim.measured = ", ".join(f"ρ={r:g}: {_pm(v, er, 2)}" for r, v, er in
                                   zip(rhos, vals, errs))
        claim.verdict = verdict
        claim.reason = (f"{what} of B0/N(F̄) at ρ = {', '.join(f'{r:g}' for r in rhos)}: "
                        f"{', '.join(f'{v:.2f}' for v in vals)}; slope "
                        f"{_pm(slope, slope_err, 2)} per unit ρ.")
    return evaluate


def _size_independence(ctx: _Context, claim: Claim) -> None:
    """B0/N of poly-kinetic at its two sizes on the common (ρ, F̄) grid: z = ΔB0/N over the
    combined s.e. at every point with both s.e. known and not both zero. agree: at most 10 %
    of the points have |z| > 2 (5 % expected by chance); disagree: more than 25 %; not yet
    otherwise or without two sizes."""
    sizes = ctx.sources.sizes()
    if len(sizes) < 2:
        raise _Missing("poly-kinetic at only one size")
    a, b = sizes[0], sizes[-1]
    ma, sa = _key(a.summary, "b0_per_n")
    mb, sb = _key(b.summary, "b0_per_n")
    ga, gb = np.round(a.summary.rho_target, 6), np.round(b.summary.rho_target, 6)
    common, ia, ib = np.intersect1d(ga, gb, return_indices=True)
    if common.size == 0 or a.summary.thresholds.shape != b.summary.thresholds.shape:
        raise _Missing("the two sizes share no (ρ, F̄) grid")
    da, db = ma[ia], mb[ib]
    comb = np.hypot(sa[ia], sb[ib])
    ok = np.isfinite(da) & np.isfinite(db) & np.isfinite(comb) & ((comb > 0) | (da != db))
    if not np.any(ok):
        raise _Missing("no grid point with both standard errors known (one realization?)")
    diff = np.abs(da - db)
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(comb > 0, diff / comb, np.inf)
    frac = float(np.mean(z[ok] > 2))
    k = np.unravel_index(np.argmax(np.where(ok, diff, -1)), diff.shape)
    claim.ensembles = [ctx.name(a), ctx.name(b)]
    claim.value, claim.error = float(diff[k]), float(comb[k])
    claim.details = {"n": [a.n, b.n], "max_abs_difference": float(diff[k]),
                     "at_rho": float(common[k[0]]),
                     "at_fbar": float(a.summary.thresholds[k[1]]),
                     "se_there": float(comb[k]), "fraction_beyond_2se": frac,
                     "points": int(ok.sum()), "peak_b0_per_n": float(np.nanmax(da))}
    claim.measured = (f"max |ΔB0/N| = {_pm(diff[k], comb[k])} (N={a.n} vs {b.n}); "
                      f"{100 * frac:.0f} % of points beyond 2 s.e.")
    claim.verdict = AGREE if frac <= 0.10 else (DISAGREE if frac > 0.25 else NOT_YET)
    claim.reason = (f"B0/N differs by at most {diff[k]:.4f} (s.e. {comb[k]:.4f}, at ρ="
                    f"{common[k[0]]:.3f}, F̄={a.summary.thresholds[k[1]]:.2f}; peak B0/N "
                    f"{np.nanmax(da):.3f}) and by more than 2 s.e. at {100 * frac:.0f} % of "
                    f"{int(ok.sum())} grid points (5 % expected by chance).")


def _large_rho(ctx: _Context, entries) -> int:
    """Index, in each summary, of the largest ρ >= LARGE_RHO that every entry reached."""
    common = None
    for e in entries:
        g = set(np.round(np.asarray(e.summary.rho_target), 6).tolist())
        common = g if common is None else common & g
    big = sorted(r for r in (common or ()) if r >= LARGE_RHO - 1e-9)
    if not big:
        raise _Missing(f"no common snapshot at ρ ≥ {LARGE_RHO:g}")
    return big[-1]


OTHERS = ("poly-kinetic", "poly-static", "mono-static")


def _mono_smaller_b0(ctx: _Context, claim: Claim) -> None:
    """max over F̄ of B0/N at the largest common ρ >= 0.85: mono-kinetic against each other
    system (difference_verdict, expect -1, combined s.e. at each maximum). agree/disagree if
    all three comparisons do; not yet otherwise."""
    def peak(e, rho):
        mean, se = _key(e.summary, "b0_per_n")
        p = _rho_index(e.summary, rho)
        k = int(np.nanargmax(mean[p])) if np.any(np.isfinite(mean[p])) else 0
        return float(mean[p, k]), float(se[p, k])

    _mono_kinetic_against_others(ctx, claim, peak, expect=-1, what="max over F̄ of B0/N")


def _mono_kinetic_against_others(ctx, claim, reading, *, expect, what, digits=4) -> None:
    """:func:`_compare_to_others` of mono-kinetic against the three other systems at the
    largest common ρ >= LARGE_RHO; ``reading(entry, rho)`` -> (value, s.e.)."""
    mk = ctx.system("mono-kinetic")
    others = [ctx.system(p) for p in OTHERS]
    rho = _large_rho(ctx, [mk, *others])
    _compare_to_others(ctx, claim, mk, others, lambda e: reading(e, rho), expect=expect,
                       rho=rho, what=what, digits=digits)


def _compare_to_others(ctx, claim, target, others, reading, *, expect, rho, what,
                       digits=4) -> None:
    v0, e0 = reading(target)
    verdicts, parts = [], []
    claim.details = {target.preset: {"value": v0, "se": e0}}
    for o in others:
        v, e = reading(o)
        verdicts.append(difference_verdict(v0 - v, math.hypot(e0, e), expect=expect))
        claim.details[o.preset] = {"value": v, "se": e}
        parts.append(f"{o.preset} {_pm(v, e, digits)}")
    claim.ensembles = [ctx.name(target)] + [ctx.name(o) for o in others]
    claim.value, claim.error = v0, e0
    claim.measured = f"{_pm(v0, e0, digits)} at ρ={rho:g}"
    claim.verdict = verdicts[0] if len(set(verdicts)) == 1 else NOT_YET
    claim.reason = (f"{what} at ρ={rho:g}: {target.preset} {_pm(v0, e0, digits)} against "
                    f"{', '.join(parts)} (s.e.).")


def _mono_rise_fall(ctx: _Context, claim: Claim) -> None:
    """B0(ρ; F̄m) of mono-kinetic has an interior maximum (interior_extremum, kind max); s.e.
    from the B0 std and count at F̄m."""
    e = ctx.system("mono-kinetic")
    s = e.summary
    mean, se = _key(s, "b0")
    t = np.asarray(s.thresholds)
    fm = np.asarray(s.fm)
    ok = np.isfinite(fm)
    if ok.sum() < 3:
        raise _Missing("F̄m is undetermined at most ρ")
    rows = np.nonzero(ok)[0]
    cols = [int(np.argmin(np.abs(t - f))) for f in fm[ok]]
    y = np.asarray(s.b0_at_fm)[ok]
    err = se[rows, cols]
    x = np.asarray(s.rho_target)[ok]
    verdict, xk, left, right = interior_extremum(x, y, err, kind="max")
    k = int(np.argmax(y))
    claim.ensembles = [ctx.name(e)]
    claim.value, claim.error = xk, float(err[k])
    claim.details = {"rho_of_max": xk, "b0_max": float(y[k]), "rise": left, "fall": right,
                     "b0_first": float(y[0]), "b0_last": float(y[-1])}
    claim.measured = (f"max B0 = {_pm(y[k], err[k], 1)} at ρ={xk:.3f}; rise {left:.1f}, "
                      f"fall {right:.1f}")
    claim.verdict = verdict
    claim.reason = (f"B0(ρ; F̄m) rises from {y[0]:.1f} at ρ={x[0]:.3f} to {y[k]:.1f} at "
                    f"ρ={xk:.3f} and ends at {y[-1]:.1f} at ρ={x[-1]:.3f} (s.e. at the "
                    f"maximum {err[k]:.1f}).")


def _mono_b0_np_minimum(ctx: _Context, claim: Claim) -> None:
    """B0/Np of mono-kinetic at F̄ = 1 over ρ >= 0.75 has an interior minimum
    (interior_extremum, kind min) at ρ within 0.03 of 0.85. agree: both; disagree: no
    interior minimum or it lies more than 0.05 from 0.85; not yet otherwise."""
    e = ctx.system("mono-kinetic")
    mean, se = _key(e.summary, "b0_per_np")
    g = np.asarray(e.summary.rho_target)
    j = _thr_index(e.summary, FBAR_ONE)
    sel = (g >= 0.75 - 1e-9) & np.isfinite(mean[:, j])
    if sel.sum() < 3:
        raise _Missing("B0/Np at F̄=1 is undetermined at ρ ≥ 0.75")
    x, y, err = g[sel], mean[sel, j], se[sel, j]
    verdict, xk, left, right = interior_extremum(x, y, err, kind="min")
    off = abs(xk - 0.85)  # grid values: 0.88 - 0.85 is 0.030000000000000027 in floats
    if verdict == AGREE and off > 0.03 + _RHO_EPS:
        verdict = DISAGREE if off > 0.05 + _RHO_EPS else NOT_YET
    k = int(np.argmin(y))
    claim.ensembles = [ctx.name(e)]
    claim.value, claim.error = xk, float(np.min(np.diff(x))) if x.size > 1 else math.nan
    claim.details = {"fbar": float(e.summary.thresholds[j]), "rho_of_min": xk,
                     "b0_per_np_min": float(y[k]), "drop_from_start": left,
                     "rise_to_end": right}
    claim.measured = f"minimum {_pm(y[k], err[k])} at ρ={xk:.3f}"
    claim.verdict = verdict
    claim.reason = (f"B0/Np at F̄=1 goes from {y[0]:.3f} (ρ={x[0]:.3f}) to a minimum "
                    f"{y[k]:.3f} at ρ={xk:.3f} and ends at {y[-1]:.3f} (ρ={x[-1]:.3f}); "
                    f"s.e. at the minimum {err[k]:.3f}.")


def _mono_higher_z(ctx: _Context, claim: Claim) -> None:
    """Z at the largest common ρ >= 0.85: mono-kinetic against mono-static (the paper's
    Fig. 6c pair; difference_verdict, expect +1); the other systems in details."""
    mk, ms = ctx.system("mono-kinetic"), ctx.system("mono-static")
    rho = _large_rho(ctx, [mk, ms])

    def z(e):
        mean, se = _key(e.summary, "z")
        p = _rho_index(e.summary, rho)
        return float(mean[p]), float(se[p])

    _compare_to_others(ctx, claim, mk, [ms], z, expect=+1, rho=rho, what="Z", digits=3)


def _crystalline_gr(ctx: _Context, claim: Claim) -> None:
    """g(r) peak heights at r = √3 and 2 (max over ±CRYSTAL_WINDOW) at the largest common
    ρ >= 0.85, the mean of the two: mono-kinetic against each other system (expect +1)."""
    def heights(e, rho):
        mean, se = _key(e.summary, "gr")
        p = _rho_index(e.summary, rho)
        edges = np.asarray(e.summary.r_bins)
        centres = 0.5 * (edges[1:] + edges[:-1])
        vals, errs = [], []
        for r0 in CRYSTAL_PEAKS:
            w = np.abs(centres - r0) <= CRYSTAL_WINDOW
            if not np.any(w) or not np.all(np.isfinite(mean[p, w])):
                raise _Missing(f"no g(r) near r={r0:.2f}")
            k = np.nonzero(w)[0][int(np.argmax(mean[p, w]))]
            vals.append(float(mean[p, k]))
            errs.append(float(se[p, k]) if np.isfinite(se[p, k]) else 0.0)
        return 0.5 * sum(vals), 0.5 * math.hypot(*errs)

    _mono_kinetic_against_others(ctx, claim, heights, expect=+1, digits=2,
                                 what="mean height of the g(r) peaks at r=√3 and r=2")


def _common_large_rhos(st, ki, of: str) -> list:
    """The ρ targets (rounded to 1e-6) both systems have at ρ ≥ LARGE_RHO; ``_Missing`` naming
    them (``of``) if there are none."""
    gs = np.round(np.asarray(st.summary.rho_target), 6)
    gk = np.round(np.asarray(ki.summary.rho_target), 6)
    rhos = [r for r in np.intersect1d(gs, gk) if r >= LARGE_RHO - 1e-9]
    if not rhos:
        raise _Missing(f"no common snapshot{of} at ρ ≥ {LARGE_RHO:g}")
    return rhos


def _static_clusters(key: str, expect: int, what: str):
    def evaluate(ctx: _Context, claim: Claim) -> None:
        st, ki = ctx.system("poly-static"), ctx.system("poly-kinetic")
        rhos = _common_large_rhos(st, ki, "")
        ms, ss = _key(st.summary, key)
        mk, sk = _key(ki.summary, key)
        js, jk = _thr_index(st.summary, FBAR_ONE), _thr_index(ki.summary, FBAR_ONE)
        diffs, errs = [], []
        for r in rhos:
            ps, pk = _rho_index(st.summary, r), _rho_index(ki.summary, r)
            diffs.append(ms[ps, js] - mk[pk, jk])
            errs.append(math.hypot(ss[ps, js], sk[pk, jk]))
        diff = float(np.mean(diffs))
        err = float(np.mean(errs))  # the ρ are correlated: no 1/sqrt(count) gain
        claim.ensembles = [ctx.name(st), ctx.name(ki)]
        claim.value, claim.error = diff, err
        claim.details = {f"rho={r:g}": {"difference": d, "se": e}
                         for r, d, e in zip(rhos, diffs, errs)}
        claim.measured = f"Δ = {_pm(diff, err)} (static − kinetic, F̄=1, ρ ≥ {LARGE_RHO:g})"
        claim.verdict = difference_verdict(diff, err, expect=expect)
        claim.reason = (f"{what} at F̄=1, averaged over {len(rhos)} snapshots at ρ = "
                        f"{rhos[0]:.3f}–{rhos[-1]:.3f}: poly-static minus poly-kinetic = "
                        f"{_pm(diff, err)} (mean s.e.).")
    return evaluate


def _resampled_inflection(x: np.ndarray, y: np.ndarray, se: np.ndarray) -> tuple[float, float]:
    """Inflection point of ``y(x)`` and its error: half the 68 % interval of the inflection
    over :data:`RESAMPLINGS` curves ``y + se * N(0, 1)`` (independent per point, seed 0);
    NaN error when fewer than half of them have an inflection."""
    from ..measures import inflection_point

    def inflection(curve):
        try:
            return float(inflection_point(x, curve))
        except (ValueError, ArithmeticError):
            return math.nan

    value = inflection(y)
    se = np.where(np.isfinite(se), se, 0.0)
    rng = np.random.default_rng(0)
    draws = np.array([inflection(y + se * rng.standard_normal(y.size))
                      for _ in range(RESAMPLINGS)])
    draws = draws[np.isfinite(draws)]
    if draws.size < RESAMPLINGS // 2:
        return value, math.nan
    lo, hi = np.percentile(draws, [16, 84])
    return value, 0.5 * float(hi - lo)


def _b1_change(ctx: _Context, claim: Claim) -> None:
    """ρ of the steepest change of B1 (poly-kinetic): the inflection point of the peak of
    the mean B1/N(F̄) over ρ (max over F̄ at each ρ, as B0(ρ; F̄m) for B0), with the
    resampling error of :func:`_resampled_inflection`, against B1_CHANGE_RANGE
    (range_verdict, errors at least half the ρ spacing); ρ_c(B0) in details."""
    e = ctx.system("poly-kinetic")
    mean, se = _key(e.summary, "b1_per_n")
    x = np.asarray(e.summary.rho_target, dtype=np.float64)
    ok = np.all(np.isfinite(mean), axis=1)
    if ok.sum() < 5:
        raise _Missing("B1/N is undetermined at most ρ")
    x, mean, se = x[ok], mean[ok], se[ok]
    k = np.argmax(mean, axis=1)
    rows = np.arange(mean.shape[0])
    y, err_y = mean[rows, k], se[rows, k]
    value, err = _resampled_inflection(x, y, err_y)
    resolution = 0.5 * float(np.median(np.diff(x)))
    lo, hi = B1_CHANGE_RANGE
    b0, b0_err = _rho_c(e, "b0")
    claim.ensembles = [ctx.name(e)]
    claim.value, claim.error = value, err
    claim.details = {"rho_c_b1": value, "error": err, "resolution": resolution,
                     "rho_c_b0": b0, "rho_c_b0_error": b0_err,
                     "b1_per_n_peak_first": float(y[0]), "b1_per_n_peak_last": float(y[-1])}
    claim.measured = f"ρ_c(B1) = {_pm(value, err)}"
    claim.verdict = range_verdict([value], [err], lo, hi, resolution=resolution)
    claim.reason = (f"the peak over F̄ of B1/N rises from {y[0]:.4f} (ρ={x[0]:.3f}) to "
                    f"{y[-1]:.4f} (ρ={x[-1]:.3f}); its inflection is at ρ = {_pm(value, err)} "
                    f"(resampled within the s.e.; errors taken as at least {resolution:.4f}) "
                    f"against {lo:g}–{hi:g}; ρ_c(B0) = {_pm(b0, b0_err)}.")
    if not _finite(value):
        claim.reason = ("no significant inflection in the peak of B1/N over ρ "
                        f"({y[0]:.4f} at ρ={x[0]:.3f} to {y[-1]:.4f} at ρ={x[-1]:.3f}).")


def _rate_peak(ctx: _Context, claim: Claim) -> None:
    """For each system and each of RATE_KEYS: the mean W1 between consecutive snapshots'
    diagrams over ρ has an interior maximum (interior_extremum, kind max) whose position
    (peak_position error, combined with ρ_c(Z)'s bootstrap error) lies within NEAR_JAMMING
    of the ensemble's ρ_c(Z) (range_verdict). A reading agrees if both do, disagrees if
    either does; agree / disagree if every reading does, not yet otherwise."""
    entries = [ctx.system(p) for p in ("poly-kinetic", "poly-static", "mono-kinetic",
                                       "mono-static")]
    verdicts, parts, rows = [], [], {}
    for e in entries:
        rc, rc_err = _rho_c(e, "z")
        if not _finite(rc):
            raise _Missing(f"no ρ_c(Z) for {e.preset}")
        for key in RATE_KEYS:
            mean, se = _key(e.summary, key)
            x = np.asarray(e.summary.rho_target, dtype=np.float64)
            ok = np.isfinite(mean)
            if ok.sum() < 3:
                raise _Missing(f"{key} of {e.preset} is undetermined at most ρ")
            x, y, err = x[ok], mean[ok], se[ok]
            shape, xk, _, _ = interior_extremum(x, y, err, kind="max")
            peak, peak_err = peak_position(x, y, err)
            spread = math.hypot(peak_err, rc_err if _finite(rc_err) else 0.0)
            near = range_verdict([peak], [spread], rc - NEAR_JAMMING, rc + NEAR_JAMMING)
            verdict = (DISAGREE if DISAGREE in (shape, near) else
                       AGREE if shape == near == AGREE else NOT_YET)
            verdicts.append(verdict)
            pd = key.split("_")[2].upper()
            rows[f"{e.preset}:{key}"] = {"rho_peak": peak, "error": peak_err,
                                         "rho_c_z": rc, "interior_max": shape, "near": near,
                                         "verdict": verdict}
            parts.append(f"{e.preset} {pd} {peak:.3f} ± {peak_err:.3f} (ρ_c(Z) {rc:.3f})")
    claim.ensembles = [ctx.name(e) for e in entries]
    claim.details = rows
    offsets = [abs(r["rho_peak"] - r["rho_c_z"]) for r in rows.values()]
    claim.value = max(offsets)
    claim.error = max(r["error"] for r in rows.values())
    claim.measured = (f"max |ρ_peak − ρ_c(Z)| = {claim.value:.3f}; "
                      f"{verdicts.count(AGREE)}/{len(verdicts)} peaks near jamming")
    claim.verdict = verdicts[0] if len(set(verdicts)) == 1 else NOT_YET
    claim.reason = (f"peak of W1 between consecutive snapshots' diagrams of the contact "
                    f"network (PD0, PD1) against ρ, within ±{NEAR_JAMMING:g} of ρ_c(Z): "
                    + "; ".join(parts) + ".")


def _friction_separation(ctx: _Context, claim: Claim) -> None:
    """Static against kinetic friction at equal polydispersity (FRICTION_PAIRS), at the
    snapshots at ρ >= LARGE_RHO both reached. PD1: z = |mean over ρ of Δ PD1_KEY| over the
    mean combined s.e.; P(F̄): the fraction of (ρ, F̄ bin) points where |ΔP| exceeds 2
    combined s.e. (5 % expected by chance). A pair agrees if PD1 separates (z > SIGNIFICANCE)
    while P(F̄) does not (at most 10 % of points), disagrees if P(F̄) separates (more than
    25 %) while PD1 does not (z <= SIGNIFICANCE); agree / disagree if both pairs do."""
    verdicts, parts, rows, names = [], [], {}, []
    for static, kinetic in FRICTION_PAIRS:
        st, ki = ctx.system(static), ctx.system(kinetic)
        names += [ctx.name(st), ctx.name(ki)]
        rhos = _common_large_rhos(st, ki, f" of {static} and {kinetic}")
        m1s, s1s = _key(st.summary, PD1_KEY)
        m1k, s1k = _key(ki.summary, PD1_KEY)
        mps, sps = _key(st.summary, "pdf")
        mpk, spk = _key(ki.summary, "pdf")
        diffs, errs, beyond, points = [], [], 0, 0
        for r in rhos:
            ps, pk = _rho_index(st.summary, r), _rho_index(ki.summary, r)
            diffs.append(m1s[ps] - m1k[pk])
            errs.append(math.hypot(s1s[ps], s1k[pk]))
            dp = np.abs(mps[ps] - mpk[pk])
            comb = np.hypot(sps[ps], spk[pk])
            ok = np.isfinite(dp) & np.isfinite(comb) & ((comb > 0) | (dp > 0))
            points += int(ok.sum())
            beyond += int(np.sum(dp[ok] > 2 * comb[ok]))
        diff, err = float(np.mean(diffs)), float(np.mean(errs))
        if not _finite(diff, err) or points == 0:
            raise _Missing(f"{PD1_KEY} or P(F̄) undetermined for {static} and {kinetic}")
        z = abs(diff) / err if err > 0 else math.inf
        frac = beyond / points
        pd1_separates = z > SIGNIFICANCE
        verdict = (AGREE if pd1_separates and frac <= 0.10 else
                   DISAGREE if not pd1_separates and frac > 0.25 else NOT_YET)
        verdicts.append(verdict)
        rows[f"{static} vs {kinetic}"] = {"pd1_difference": diff, "pd1_se": err, "pd1_z": z,
                                          "pdf_fraction_beyond_2se": frac,
                                          "pdf_points": points, "verdict": verdict}
        parts.append(f"{static} − {kinetic}: Δ total persistence of PD1 = {_pm(diff, err)} "
                     f"(z = {z:.1f}), P(F̄) differs beyond 2 s.e. at {100 * frac:.0f} % of "
                     f"{points} points")
    claim.ensembles = names
    claim.details = rows
    first = rows[f"{FRICTION_PAIRS[0][0]} vs {FRICTION_PAIRS[0][1]}"]
    claim.value, claim.error = first["pd1_difference"], first["pd1_se"]
    claim.measured = "; ".join(f"{k}: z(PD1) = {v['pd1_z']:.1f}, P(F̄) "
                               f"{100 * v['pdf_fraction_beyond_2se']:.0f} % beyond 2 s.e."
                               for k, v in rows.items())
    claim.verdict = verdicts[0] if len(set(verdicts)) == 1 else NOT_YET
    claim.reason = (f"at ρ ≥ {LARGE_RHO:g}: " + "; ".join(parts)
                    + " (10 % or less: P(F̄) does not separate them; above 25 %: it does).")


def _claim_list() -> list[tuple[Claim, Callable]]:
    out = []
    for key, (lo, hi) in (("mu", (0.79, 0.83)), ("rp", (0.785, 0.81))):
        for which in ("b0", "z"):
            for part in ("range", "trend"):
                out.append(_rho_c_sweep(key, which, lo, hi, part))
    out += [
        (Claim("rho_c_b0_equals_z", "text, ρ_c study (p. 5)",
               "the inflection points of B0(ρ; F̄m) and Z(ρ) occur, within the accuracy of "
               "the data, at the same ρ_c for all systems"), _inflections_coincide),
        (Claim("b0_plateau_below_075", "Fig. 2d",
               "for ρ < 0.75 there is a broad plateau in B0(F̄) (poly-kinetic)"), _plateau),
        (Claim("b0_peak_moves_lower", "Fig. 2d",
               "as ρ increases a strong peak in B0(F̄) forms and shifts toward lower F̄"),
         _peak("position")),
        (Claim("b0_peak_narrows", "Fig. 2d",
               "as ρ increases the peak in B0(F̄) decreases in width"), _peak("width")),
        (Claim("b0_per_n_size_independent", "text, p. 3",
               "B0/N is independent of the system size N"), _size_independence),
        (Claim("mono_kinetic_smaller_b0", "Fig. 4c, 4d",
               "the monodisperse kinetic-friction system has a much smaller B0 at large ρ "
               "than the other three"), _mono_smaller_b0),
        (Claim("mono_kinetic_rise_fall", "Fig. 4c",
               "for the monodisperse kinetic-friction system B0 first increases with ρ, then "
               "decreases"), _mono_rise_fall),
        (Claim("mono_kinetic_b0_np_minimum", "Fig. 5f",
               "for the monodisperse kinetic-friction system B0/Np goes through a minimum at "
               "ρ ≈ 0.85, followed by an increase"), _mono_b0_np_minimum),
        (Claim("mono_kinetic_higher_z", "Fig. 6c",
               "at large ρ the monodisperse system has more contacts (larger Z) with kinetic "
               "friction only than with static friction"), _mono_higher_z),
        (Claim("mono_kinetic_crystalline_gr", "Fig. 6d",
               "g(r) of the monodisperse kinetic-friction system shows better defined "
               "correlations (partial crystallization)"), _crystalline_gr),
        (Claim("static_more_clusters", "Conclusions; Fig. 3d vs 5b",
               "for polydisperse systems static friction leads to a larger number of clusters "
               "(B0/N) at large ρ than kinetic friction"),
         _static_clusters("b0_per_n", +1, "B0/N")),
        (Claim("static_smaller_clusters", "Conclusions; Fig. 3d vs 5b",
               "for polydisperse systems static friction leads to smaller clusters at large ρ "
               "than kinetic friction"),
         _static_clusters("mean_cluster_size", -1, "mean cluster size")),
        # persistence (the follow-ups: Kramár et al. PRE 87, 042207 (2013); PRE 90, 052203
        # (2014)); docs/reproduction.md
        (Claim("b1_change_075_080", "text, p. 3",
               "B1 shows the same significant change of the force network as ρ increases "
               "through 0.75–0.80 as B0 (poly-kinetic)"), _b1_change),
        (Claim("rate_of_change_peaks_near_jamming", "PRE 90, 052203 (2014)",
               "the rate of change of the force network (distance between the persistence "
               "diagrams of consecutive snapshots) peaks near jamming"), _rate_peak),
        (Claim("pd1_separates_friction", "PRE 87, 042207 (2013)",
               "PD1 separates static from kinetic friction where P(F̄) does not"),
         _friction_separation),
    ]
    return out


#: Identifiers of the claims :func:`evaluate_claims` checks, in table order.
CLAIMS = tuple(c.id for c, _ in _claim_list())


def evaluate_claims(sources: Any, *, root: str | Path | None = None) -> list[Claim]:
    """Check every claim on the ensembles of ``sources``.

    Parameters
    ----------
    sources : FigureSources or sequence of paths
        :func:`forcetopo.figures.sources.load_sources` output, or paths to load it from (a
        reproduction directory or an exported ``data/reproduction/<budget>/``).
    root : str or Path, optional
        Ensembles are named relative to it (default: the single path given, if any).

    Returns
    -------
    list of Claim
        One per entry of :data:`CLAIMS`; a claim whose data are missing is ``not yet`` with
        the reason.
    """
    if isinstance(sources, (str, os.PathLike)):
        sources = [sources]
    if isinstance(sources, (list, tuple)):
        from ..figures.sources import load_sources

        if root is None and len(sources) == 1:
            root = sources[0]
        sources = load_sources(sources)
    ctx = _Context(sources, Path(root) if root is not None else None)
    claims = []
    for claim, evaluate in _claim_list():
        try:
            evaluate(ctx, claim)
        except _Missing as exc:
            claim.verdict = NOT_YET
            claim.measured = claim.measured or "n/a"
            claim.reason = f"data missing: {exc}."
        claims.append(claim)
    return claims


# ----------------------------------------------------------------------------- output


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def write_claims_json(claims: Sequence[Claim], path: str | Path, *,
                      source: str = "") -> Path:
    """Write ``claims.json`` atomically (strict JSON: NaN becomes null)."""
    doc = {"format": CLAIMS_FORMAT, "format_version": CLAIMS_VERSION, "source": source,
           "significance": SIGNIFICANCE,
           "counts": {v: sum(c.verdict == v for c in claims) for v in (AGREE, DISAGREE, NOT_YET)},
           "claims": [_jsonable(asdict(c)) for c in claims]}
    return write_text_atomically(Path(path), json.dumps(doc, indent=1, ensure_ascii=False,
                                                     allow_nan=False) + "\n")


def read_claims_json(path: str | Path) -> list[Claim]:
    """Read ``claims.json`` back (a file or a directory holding one)."""
    from ..errors import FormatError

    path = Path(path)
    if path.is_dir():
        path = path / "claims.json"
    if not path.exists():
        raise InputError(f"{str(path)!r} not found; run forcetopo reproduce (it writes it)")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        if doc.get("format") != CLAIMS_FORMAT:
            raise ValueError("not a claims file")
        claims = []
        for c in doc["claims"]:
            c = dict(c)
            for k in ("value", "error"):
                c[k] = math.nan if c.get(k) is None else float(c[k])
            claims.append(Claim(**c))
    except (ValueError, KeyError, TypeError) as exc:
        raise FormatError(f"{str(path)!r} is not a forcetopo claims file ({exc})") from None
    return claims


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def claims_table(claims: Sequence[Claim], paper: dict[str, str] | None = None) -> str:
    """The claims as a markdown table: claim, figure, ours, ensembles, verdict, reason, and
    with ``paper`` (claim id -> cell, :func:`forcetopo.reproduce.convergence.paper_column`)
    a last column "at the paper's parameters"."""
    extra = paper is not None
    lines = ["| # | the paper | fig. | ours | from | verdict | why |"
             + (" at the paper's parameters |" if extra else ""),
             "|---|---|---|---|---|---|---|" + ("---|" if extra else "")]
    for i, c in enumerate(claims, 1):
        lines.append("| " + " | ".join(_cell(x) for x in (
            str(i), c.statement, c.figure, c.measured, ", ".join(c.ensembles) or "–",
            f"**{c.verdict}**", c.reason, *((paper.get(c.id, "not run"),) if extra else ())))
            + " |")
    counts = {v: sum(c.verdict == v for c in claims) for v in (AGREE, DISAGREE, NOT_YET)}
    lines.append("")
    lines.append(f"{counts[AGREE]} agree, {counts[DISAGREE]} disagree, "
                 f"{counts[NOT_YET]} not yet.")
    return "\n".join(lines) + "\n"


MARK_START, MARK_END = "<!-- claims -->", "<!-- /claims -->"


def fill_markdown(path: str | Path, table: str, *, start: str = MARK_START,
                  end: str = MARK_END) -> Path:
    """Replace the text between ``<!-- claims -->`` and ``<!-- /claims -->`` (or the markers
    ``start`` and ``end``) in ``path`` (atomically); InputError if the markers are missing."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"{str(path)!r} not found; give the markdown file to fill")
    text = path.read_text(encoding="utf-8")
    first = text.find(start)
    last = text.find(end, first + len(start)) if first >= 0 else -1
    if first < 0 or last < 0:
        raise InputError(f"{str(path)!r} has no '{start}' ... '{end}' section; add "
                         "the two markers where the table should go")
    new = text[:first + len(start)] + "\n" + table + text[last:]
    return write_text_atomically(path, new)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m forcetopo.reproduce.claims DIR [--json OUT] [--fill FILE.md]``."""
    import argparse
    import sys

    p = argparse.ArgumentParser(prog="python -m forcetopo.reproduce.claims",
                                description="Check the paper's claims on a reproduction "
                                "directory (run or exported data) and print the table.")
    p.add_argument("dir", help="reproduction directory or data/reproduction/<budget>/")
    p.add_argument("--json", metavar="FILE", help="also write claims.json here")
    p.add_argument("--fill", metavar="FILE.md",
                   help=f"replace the {MARK_START} ... {MARK_END} section of FILE.md (with the "
                   "column 'at the paper's parameters'), and its <!-- convergence --> section "
                   "if it has one")
    p.add_argument("--convergence", metavar="DIR",
                   help="a convergence study's export for the column 'at the paper's "
                   "parameters' (default: a convergence directory next to DIR, if it holds "
                   "convergence.json; without one the column says 'not run')")
    args = p.parse_args(argv)
    try:
        from .convergence_file import read_convergence
        from .convergence_claims import (SECTION_END, SECTION_START, convergence_section,
                                         paper_column)

        claims = evaluate_claims([args.dir])
        source = (Path(args.convergence) if args.convergence else
                  Path(args.dir).resolve().parent / "convergence")
        doc = (read_convergence(source) if args.convergence or
               (source / "convergence.json").exists() else None)
        table = claims_table(claims, paper_column(doc, [c.id for c in claims])
                             if args.fill or doc else None)
        if args.json:
            write_claims_json(claims, args.json, source=str(args.dir))
        if args.fill:
            fill_markdown(args.fill, table)
            if SECTION_START in Path(args.fill).read_text(encoding="utf-8"):
                fill_markdown(args.fill, convergence_section(doc), start=SECTION_START,
                              end=SECTION_END)
    except InputError as exc:
        print(f"Error: {exc}", file=sys.stderr)
        return 2
    sys.stdout.write(table)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
