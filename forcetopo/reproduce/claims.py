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

The ρ definition
    A claim that tests a ρ position (a ρ_c against the paper's range, a minimum "at ρ ≈ 0.85",
    a reading "for ρ < 0.75") is evaluated again with every alternative definition of ρ of
    :mod:`forcetopo.reproduce.rho_definition` (each wall's reference line moved by a quarter
    or half a wall-disk diameter, either way): the largest change of its number is its second
    error (``rho_systematic``), and the table says whether its verdict depends on the
    definition.

Verdicts
    ``agree``: the data show the paper's statement beyond the error bars (a difference in the
    stated direction by more than :data:`SIGNIFICANCE` times its error, values inside the
    stated range within their error); ``disagree``: the data show the opposite beyond the
    error bars; ``not yet``: the data are too short or too noisy to decide (a ρ never reached,
    a NaN ρ_c); ``not tested``: the export holds no data for it (an ensemble, a sweep, the
    v_init ensembles). A verdict whose decisive number lies within
    :data:`~forcetopo.reproduce.verdicts.KNIFE_FRACTION` of its tolerance (or 1e-4 in ρ) of
    the boundary that would change it is marked knife-edge. The rules of each claim are in
    its evaluator's docstring and in ``docs/reproduction.md``.

The statistics of the curve readings are in :mod:`.claim_statistics`, ``claims.json`` in
:mod:`.claims_json`, the markdown table and its filler in :mod:`.claims_markdown`. Run
``python -m forcetopo.reproduce.claims DIR`` (the command of :mod:`forcetopo.cli.claims`) to
print the table (``--fill FILE.md`` replaces the section between ``<!-- claims -->`` and
``<!-- /claims -->`` in FILE.md).
"""

from __future__ import annotations

import copy
import math
import os
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .claim_statistics import resampled_inflection, width_with_error
from .claims_context import (RHO_TOLERANCE, Claim, ClaimContext, Missing, NotReached,
                             NotTested, evaluate_one, finite, key, pm, thr_index)
from .claims_json import read_claims_json, write_claims_json
from .claims_markdown import (MARK_END, MARK_START, MEASURED_TITLE, claims_table, fill_markdown,
                              measured_column)
from .rho_definition import RHO_SHIFTS, shift_label
from .verdicts import (AGREE, DISAGREE, NOT_TESTED, NOT_YET, SIGNIFICANCE, VERDICTS, combine,
                       difference_verdict, half_height_width, interior_extremum,
                       knife_edge, peak_position, range_verdict, record, trend_verdict)

__all__ = ["Claim", "CLAIMS", "SIGNIFICANCE", "evaluate_claims", "claims_table",
           "measured_column", "MEASURED_TITLE",
           "write_claims_json", "read_claims_json", "fill_markdown", "difference_verdict",
           "trend_verdict", "range_verdict", "half_height_width", "peak_position",
           "interior_extremum", "NEAR_JAMMING", "B1_CHANGE_RANGE", "RHO_TOLERANCE",
           "NOT_TESTED", "VERDICTS", "MARK_START", "MARK_END"]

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

#: The range of ρ through which the paper's B0 (and, it says, B1) show the network's change.
B1_CHANGE_RANGE = (0.75, 0.80)

#: "Near jamming": a peak within this of the ensemble's ρ_c(Z) (six snapshot spacings).
NEAR_JAMMING = 0.03

#: Diagrams whose rate of change is checked for a peak near jamming (interaction complex).
RATE_KEYS = ("change_w1_pd0_interaction", "change_w1_pd1_interaction")

#: The PD1 reading compared between friction models: total persistence of the loops.
PD1_KEY = "tp_pd1_interaction"

#: The friction pairs (static, kinetic) compared, same polydispersity.
FRICTION_PAIRS = (("poly-static", "poly-kinetic"), ("mono-static", "mono-kinetic"))

#: The four systems of the paper.
SYSTEMS = ("poly-kinetic", "poly-static", "mono-kinetic", "mono-static")

# ----------------------------------------------------------------------------- the claims


def _rho_c_sweep(swept: str, which: str, lo: float, hi: float, part: str):
    name = {"mu": "μ", "rp": "rp"}[swept]
    curve = {"b0": "B0(ρ; F̄m)", "z": "Z(ρ)"}[which]
    other = "rp = 0.2" if swept == "mu" else "μ = 0.5"

    def evaluate(ctx: ClaimContext, claim: Claim) -> None:
        """range: range_verdict of the ρ_c against [lo, hi], errors at least half the ρ
        spacing; trend: trend_verdict (expect -1) with the same floor on the errors."""
        members = ctx.sources.sweep(swept)
        if not members:
            raise NotTested(f"no {swept} sweep in this export")
        xs = [m.sweep_value(swept) for m in members]
        vals, errs = zip(*(ctx.rho_c(m, which) for m in members))
        resolution = _rho_c_resolution(ctx, members)
        claim.ensembles = [ctx.name(m) for m in members]
        claim.details = {"values": {f"{swept}={x:g}": {"rho_c": v, "error": e}
                                    for x, v, e in zip(xs, vals, errs)},
                         "resolution": resolution}
        listing = ", ".join(f"{x:g}: {pm(v, e)}" for x, v, e in zip(xs, vals, errs))
        nan = [f"{x:g}" for x, v in zip(xs, vals) if not finite(v)]
        no_errors = not any(finite(e) and e > 0 for e in errs)
        if part == "range":
            good = [v for v in vals if finite(v)]
            claim.value = min(good) if good else math.nan
            if ctx.shift is None and good:
                at = members[[v for v in vals].index(claim.value)]
                claim.rho_systematic = ctx.rho_systematic(at, claim.value)
            claim.error = max((max(e, resolution) for e in errs if finite(e)),
                              default=math.nan)
            claim.measured = (f"{min(good):.3f}–{max(good):.3f}" if good else "n/a")
            claim.verdict = range_verdict(list(vals), list(errs), lo, hi,
                                          resolution=resolution, margins=ctx.margins,
                                          rho=True)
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
            verdict, slope, slope_err = trend_verdict(xs, vals, errs, expect=-1,
                                                      floor=resolution,
                                                      margins=ctx.margins)
            claim.value, claim.error = slope, slope_err
            claim.measured = f"slope {pm(slope, slope_err)} per unit {name}"
            claim.verdict = verdict
            claim.reason = f"ρ_c from {curve} against {name} ({listing})"
            claim.reason += (f"; no inflection found at {name} = {', '.join(nan)}" if nan else
                             f"; least-squares slope {pm(slope, slope_err)}")
            if not nan:
                claim.reason += _wrong_steps(xs, vals, errs, name, expect=-1,
                                             floor=resolution)
                if resolution > 0:
                    claim.reason += (f" (errors taken as at least {resolution:.4f}, half the "
                                     "ρ spacing of the snapshots)")
        if no_errors:
            claim.reason += " (no bootstrap error bars: rho_c.csv absent, errors taken as 0)"
        claim.reason += "."

    statement = (f"ρ_c lies in {lo:g}–{hi:g} as {name} varies ({other})" if part == "range"
                 else f"ρ_c is a monotonically decreasing function of {name} ({other})")
    return Claim(id=f"rho_c_{which}_{swept}_{part}", figure="text, ρ_c study (p. 5)",
                 statement=statement + f"; ρ_c from {curve}"), evaluate


def _rho_c_resolution(ctx: ClaimContext, members) -> float:
    """Half the median ρ spacing of the members' snapshots: the accuracy of a ρ_c compared
    with the paper's values beyond its bootstrap error (the inflection moves by about this
    much when the smoothing bandwidth changes from 3 % to 8 % of the ρ range)."""
    spacings = [float(np.median(np.diff(ctx.grid(m)))) for m in members
                if ctx.grid(m).size > 1]
    return 0.5 * float(np.median(spacings)) if spacings else 0.0


def _wrong_steps(xs, vals, errs, name: str, *, expect: int, floor: float = 0.0) -> str:
    """``"; but ρ_c rises from μ = 0.2 to 0.4 by 0.005 ± 0.002"`` for each step between
    neighbours that goes the wrong way by more than SIGNIFICANCE errors (else "")."""
    order = np.argsort(xs)
    x = np.asarray(xs, dtype=float)[order]
    v = np.asarray(vals, dtype=float)[order]
    e = np.asarray([max(er if finite(er) else 0.0, floor) for er in errs], dtype=float)[order]
    parts = []
    for k in range(len(x) - 1):
        step, err = v[k + 1] - v[k], math.hypot(e[k], e[k + 1])
        if err > 0 and expect * step < -SIGNIFICANCE * err:
            parts.append(f"{name} = {x[k]:g} to {x[k + 1]:g} by {abs(step):.3f} ± {err:.3f}")
    word = "rises" if expect < 0 else "falls"
    return f"; but ρ_c {word} from {'; from '.join(parts)}" if parts else ""


def _inflections_coincide(ctx: ClaimContext, claim: Claim) -> None:
    """Per ensemble |ρ_c(B0) - ρ_c(Z)| against max(SIGNIFICANCE * combined error, ρ spacing)
    ("within the accuracy of our data": the snapshot spacing in ρ is the data's resolution).
    agree: every ensemble with both ρ_c finite within tolerance; disagree: more than half
    outside; not yet: none with both finite, or a mixed result."""
    rows, inside, outside, missing = {}, [], [], []
    for e in ctx.sources.entries:
        b, eb = ctx.rho_c(e, "b0")
        z, ez = ctx.rho_c(e, "z")
        name = ctx.name(e)
        if not finite(b, z):
            missing.append(name)
            continue
        comb = math.hypot(eb if finite(eb) else 0.0, ez if finite(ez) else 0.0)
        grid = ctx.grid(e)
        spacing = float(np.median(np.diff(grid))) if grid.size > 1 else 0.0
        tol = max(SIGNIFICANCE * comb, spacing)
        rows[name] = {"rho_c_b0": b, "rho_c_z": z, "difference": b - z, "tolerance": tol}
        (inside if abs(b - z) <= tol else outside).append(name)
        record(ctx.margins, abs(b - z) - tol, tol, rho=True, what=f"{name}: |Δρ_c| vs tolerance")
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


def _plateau(ctx: ClaimContext, claim: Claim) -> None:
    """Width at half height of B0/N(F̄) at each ρ of PLATEAU_RHOS (poly-kinetic). agree: all
    at least PLATEAU_MIN_WIDTH within their error; disagree: one narrower by more than
    SIGNIFICANCE errors; not yet otherwise."""
    e = ctx.system("poly-kinetic")
    mean, se = key(e.summary, "b0_per_n")
    t = np.asarray(e.summary.thresholds)
    claim.ensembles = [ctx.name(e)]
    widths, errs = [], []
    for rho in PLATEAU_RHOS:
        p = ctx.index(e, rho)
        w, err = width_with_error(t, mean[p], se[p])
        widths.append(w)
        errs.append(err)
    claim.details = {f"rho={r:g}": {"width": w, "error": er}
                     for r, w, er in zip(PLATEAU_RHOS, widths, errs)}
    claim.value, claim.error = min(widths), errs[int(np.argmin(widths))]
    claim.measured = ", ".join(f"ρ={r:g}: {pm(w, er, 2)}" for r, w, er in
                               zip(PLATEAU_RHOS, widths, errs))
    claim.verdict = range_verdict(widths, errs, PLATEAU_MIN_WIDTH, math.inf,
                                  margins=ctx.margins)
    claim.reason = (f"B0/N(F̄) stays above half its maximum over a width in F̄ of "
                    f"{claim.measured} against a plateau's ≥ {PLATEAU_MIN_WIDTH:g}.")


def _peak(part: str):
    def evaluate(ctx: ClaimContext, claim: Claim) -> None:
        e = ctx.system("poly-kinetic")
        mean, se = key(e.summary, "b0_per_n")
        t = np.asarray(e.summary.thresholds)
        claim.ensembles = [ctx.name(e)]
        rhos, vals, errs = [], [], []
        for rho in PEAK_RHOS:
            p = ctx.index(e, rho)
            if part == "position":
                v, er = peak_position(t, mean[p], se[p])
            else:
                v, er = width_with_error(t, mean[p], se[p])
            rhos.append(rho)
            vals.append(v)
            errs.append(er)
        verdict, slope, slope_err = trend_verdict(rhos, vals, errs, expect=-1,
                                                  margins=ctx.margins)
        what = "F̄m" if part == "position" else "width at half height"
        claim.details = {f"rho={r:g}": {what: v, "error": er}
                         for r, v, er in zip(rhos, vals, errs)}
        claim.value, claim.error = slope, slope_err
        claim.measured = ", ".join(f"ρ={r:g}: {pm(v, er, 2)}" for r, v, er in
                                   zip(rhos, vals, errs))
        claim.verdict = verdict
        claim.reason = (f"{what} of B0/N(F̄) at ρ = {', '.join(f'{r:g}' for r in rhos)}: "
                        f"{', '.join(f'{v:.2f}' for v in vals)}; slope "
                        f"{pm(slope, slope_err, 2)} per unit ρ.")
    return evaluate


def _large_rho(ctx: ClaimContext, entries) -> int:
    """Index, in each summary, of the largest ρ >= LARGE_RHO that every entry reached."""
    common = None
    for e in entries:
        g = set(np.round(np.asarray(e.summary.rho_target), 6).tolist())
        common = g if common is None else common & g
    big = sorted(r for r in (common or ()) if r >= LARGE_RHO - 1e-9)
    if not big:
        raise Missing(f"no common snapshot at ρ ≥ {LARGE_RHO:g}")
    return big[-1]


OTHERS = ("poly-kinetic", "poly-static", "mono-static")


def _mono_smaller_b0(ctx: ClaimContext, claim: Claim) -> None:
    """max over F̄ of B0/N at the largest common ρ >= 0.85: mono-kinetic against each other
    system (difference_verdict, expect -1, combined s.e. at each maximum). agree/disagree if
    all three comparisons do; not yet otherwise."""
    def peak(e, rho):
        mean, se = key(e.summary, "b0_per_n")
        p = ctx.index(e, rho)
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
        verdicts.append(difference_verdict(v0 - v, math.hypot(e0, e), expect=expect,
                                           margins=ctx.margins))
        claim.details[o.preset] = {"value": v, "se": e}
        parts.append(f"{o.preset} {pm(v, e, digits)}")
    claim.ensembles = [ctx.name(target)] + [ctx.name(o) for o in others]
    claim.value, claim.error = v0, e0
    claim.measured = f"{pm(v0, e0, digits)} at ρ={rho:g}"
    claim.verdict = verdicts[0] if len(set(verdicts)) == 1 else NOT_YET
    claim.reason = (f"{what} at ρ={rho:g}: {target.preset} {pm(v0, e0, digits)} against "
                    f"{', '.join(parts)} (s.e.).")


def _mono_rise_fall(ctx: ClaimContext, claim: Claim) -> None:
    """B0(ρ; F̄m) of mono-kinetic has an interior maximum (interior_extremum, kind max); s.e.
    from the B0 std and count at F̄m."""
    e = ctx.system("mono-kinetic")
    s = e.summary
    mean, se = key(s, "b0")
    t = np.asarray(s.thresholds)
    fm = np.asarray(s.fm)
    ok = np.isfinite(fm)
    if ok.sum() < 3:
        raise Missing("F̄m is undetermined at most ρ")
    rows = np.nonzero(ok)[0]
    cols = [int(np.argmin(np.abs(t - f))) for f in fm[ok]]
    y = np.asarray(s.b0_at_fm)[ok]
    err = se[rows, cols]
    x = np.asarray(s.rho_target)[ok]
    verdict, xk, left, right = interior_extremum(x, y, err, kind="max", margins=ctx.margins)
    k = int(np.argmax(y))
    claim.ensembles = [ctx.name(e)]
    claim.value, claim.error = xk, float(err[k])
    claim.details = {"rho_of_max": xk, "b0_max": float(y[k]), "rise": left, "fall": right,
                     "b0_first": float(y[0]), "b0_last": float(y[-1])}
    claim.measured = (f"max B0 = {pm(y[k], err[k], 1)} at ρ={xk:.3f}; rise {left:.1f}, "
                      f"fall {right:.1f}")
    claim.verdict = verdict
    claim.reason = (f"B0(ρ; F̄m) rises from {y[0]:.1f} at ρ={x[0]:.3f} to {y[k]:.1f} at "
                    f"ρ={xk:.3f} and ends at {y[-1]:.1f} at ρ={x[-1]:.3f} (s.e. at the "
                    f"maximum {err[k]:.1f}).")


def _mono_higher_z(ctx: ClaimContext, claim: Claim) -> None:
    """Z at the largest common ρ >= 0.85: mono-kinetic against mono-static (the paper's
    Fig. 6c pair; difference_verdict, expect +1); the other systems in details."""
    mk, ms = ctx.system("mono-kinetic"), ctx.system("mono-static")
    rho = _large_rho(ctx, [mk, ms])

    def z(e):
        mean, se = key(e.summary, "z")
        p = ctx.index(e, rho)
        return float(mean[p]), float(se[p])

    _compare_to_others(ctx, claim, mk, [ms], z, expect=+1, rho=rho, what="Z", digits=3)


def _crystalline_gr(ctx: ClaimContext, claim: Claim) -> None:
    """g(r) peak heights at r = √3 and 2 (max over ±CRYSTAL_WINDOW) at the largest common
    ρ >= 0.85, the mean of the two: mono-kinetic against each other system (expect +1)."""
    def heights(e, rho):
        mean, se = key(e.summary, "gr")
        p = ctx.index(e, rho)
        edges = np.asarray(e.summary.r_bins)
        centres = 0.5 * (edges[1:] + edges[:-1])
        vals, errs = [], []
        for r0 in CRYSTAL_PEAKS:
            w = np.abs(centres - r0) <= CRYSTAL_WINDOW
            if not np.any(w) or not np.all(np.isfinite(mean[p, w])):
                raise Missing(f"no g(r) near r={r0:.2f}")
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
        raise Missing(f"no common snapshot{of} at ρ ≥ {LARGE_RHO:g}")
    return rhos


def _static_clusters(quantity: str, expect: int, what: str):
    def evaluate(ctx: ClaimContext, claim: Claim) -> None:
        st, ki = ctx.system("poly-static"), ctx.system("poly-kinetic")
        rhos = _common_large_rhos(st, ki, "")
        ms, ss = key(st.summary, quantity)
        mk, sk = key(ki.summary, quantity)
        js, jk = thr_index(st.summary, FBAR_ONE), thr_index(ki.summary, FBAR_ONE)
        diffs, errs = [], []
        for r in rhos:
            ps, pk = ctx.index(st, r), ctx.index(ki, r)
            diffs.append(ms[ps, js] - mk[pk, jk])
            errs.append(math.hypot(ss[ps, js], sk[pk, jk]))
        diff = float(np.mean(diffs))
        err = float(np.mean(errs))  # the ρ are correlated: no 1/sqrt(count) gain
        claim.ensembles = [ctx.name(st), ctx.name(ki)]
        claim.value, claim.error = diff, err
        claim.details = {f"rho={r:g}": {"difference": d, "se": e}
                         for r, d, e in zip(rhos, diffs, errs)}
        claim.measured = f"Δ = {pm(diff, err)} (static − kinetic, F̄=1, ρ ≥ {LARGE_RHO:g})"
        claim.verdict = difference_verdict(diff, err, expect=expect, margins=ctx.margins)
        claim.reason = (f"{what} at F̄=1, averaged over {len(rhos)} snapshots at ρ = "
                        f"{rhos[0]:.3f}–{rhos[-1]:.3f}: poly-static minus poly-kinetic = "
                        f"{pm(diff, err)} (mean s.e.).")
    return evaluate


def _b1_change(ctx: ClaimContext, claim: Claim) -> None:
    """ρ of the steepest change of B1 (poly-kinetic): the inflection point of the peak of
    the mean B1/N(F̄) over ρ (max over F̄ at each ρ, as B0(ρ; F̄m) for B0), with the
    resampling error of :func:`_resampled_inflection`, against B1_CHANGE_RANGE
    (range_verdict, errors at least half the ρ spacing); ρ_c(B0) in details."""
    e = ctx.system("poly-kinetic")
    mean, se = key(e.summary, "b1_per_n")
    x = ctx.grid(e)
    ok = np.all(np.isfinite(mean), axis=1)
    if ok.sum() < 5:
        raise Missing("B1/N is undetermined at most ρ")
    x, mean, se = x[ok], mean[ok], se[ok]
    k = np.argmax(mean, axis=1)
    rows = np.arange(mean.shape[0])
    y, err_y = mean[rows, k], se[rows, k]
    value, err = resampled_inflection(x, y, err_y)
    resolution = 0.5 * float(np.median(np.diff(x)))
    lo, hi = B1_CHANGE_RANGE
    b0, b0_err = ctx.rho_c(e, "b0")
    claim.ensembles = [ctx.name(e)]
    claim.value, claim.error = value, err
    if ctx.shift is None:
        claim.rho_systematic = ctx.rho_systematic(e, value)
    claim.details = {"rho_c_b1": value, "error": err, "resolution": resolution,
                     "rho_c_b0": b0, "rho_c_b0_error": b0_err,
                     "b1_per_n_peak_first": float(y[0]), "b1_per_n_peak_last": float(y[-1])}
    claim.measured = f"ρ_c(B1) = {pm(value, err)}"
    claim.verdict = range_verdict([value], [err], lo, hi, resolution=resolution,
                                  margins=ctx.margins, rho=True)
    claim.reason = (f"the peak over F̄ of B1/N rises from {y[0]:.4f} (ρ={x[0]:.3f}) to "
                    f"{y[-1]:.4f} (ρ={x[-1]:.3f}); its inflection is at ρ = {pm(value, err)} "
                    f"(resampled within the s.e.; errors taken as at least {resolution:.4f}) "
                    f"against {lo:g}–{hi:g}; ρ_c(B0) = {pm(b0, b0_err)}.")
    if not finite(value):
        claim.reason = ("no significant inflection in the peak of B1/N over ρ "
                        f"({y[0]:.4f} at ρ={x[0]:.3f} to {y[-1]:.4f} at ρ={x[-1]:.3f}).")


def _rate_peak(ctx: ClaimContext, claim: Claim) -> None:
    """For each system and each of RATE_KEYS: the mean W1 between consecutive snapshots'
    diagrams over ρ has an interior maximum (interior_extremum, kind max) whose position
    (peak_position error, combined with ρ_c(Z)'s bootstrap error) lies within NEAR_JAMMING
    of the ensemble's ρ_c(Z) (range_verdict). A reading agrees if both do, disagrees if
    either does; agree / disagree if every reading does, not yet otherwise. The systems the
    export holds are read (all four in a full reproduction)."""
    entries = ctx.systems(SYSTEMS)
    if not entries:
        raise NotTested("none of the four systems in this export")
    verdicts, parts, rows = [], [], {}
    for e in entries:
        rc, rc_err = ctx.rho_c(e, "z")
        if not finite(rc):
            raise Missing(f"no ρ_c(Z) for {e.preset}")
        for name in RATE_KEYS:
            mean, se = key(e.summary, name)
            x = ctx.grid(e)
            ok = np.isfinite(mean)
            if ok.sum() < 3:
                raise Missing(f"{name} of {e.preset} is undetermined at most ρ")
            x, y, err = x[ok], mean[ok], se[ok]
            shape, xk, _, _ = interior_extremum(x, y, err, kind="max", margins=ctx.margins)
            peak, peak_err = peak_position(x, y, err)
            spread = math.hypot(peak_err, rc_err if finite(rc_err) else 0.0)
            near = range_verdict([peak], [spread], rc - NEAR_JAMMING, rc + NEAR_JAMMING,
                                 margins=ctx.margins, rho=True)
            verdict = (DISAGREE if DISAGREE in (shape, near) else
                       AGREE if shape == near == AGREE else NOT_YET)
            verdicts.append(verdict)
            pd = name.split("_")[2].upper()
            rows[f"{e.preset}:{name}"] = {"rho_peak": peak, "error": peak_err,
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


def _friction_separation(ctx: ClaimContext, claim: Claim) -> None:
    """Static against kinetic friction at equal polydispersity (FRICTION_PAIRS), at the
    snapshots at ρ >= LARGE_RHO both reached. PD1: z = |mean over ρ of Δ PD1_KEY| over the
    mean combined s.e.; P(F̄): the fraction of (ρ, F̄ bin) points where |ΔP| exceeds 2
    combined s.e. (5 % expected by chance). A pair agrees if PD1 separates (z > SIGNIFICANCE)
    while P(F̄) does not (at most 10 % of points), disagrees if P(F̄) separates (more than
    25 %) while PD1 does not (z <= SIGNIFICANCE); agree / disagree if both pairs do (the
    pairs the export holds)."""
    verdicts, parts, rows, names = [], [], {}, []
    pairs = [(a, b) for a, b in FRICTION_PAIRS if ctx.sources.system(a) is not None
             and ctx.sources.system(b) is not None]
    if not pairs:
        raise NotTested("no static/kinetic pair of systems in this export")
    for static, kinetic in pairs:
        st, ki = ctx.system(static), ctx.system(kinetic)
        names += [ctx.name(st), ctx.name(ki)]
        rhos = _common_large_rhos(st, ki, f" of {static} and {kinetic}")
        m1s, s1s = key(st.summary, PD1_KEY)
        m1k, s1k = key(ki.summary, PD1_KEY)
        mps, sps = key(st.summary, "pdf")
        mpk, spk = key(ki.summary, "pdf")
        diffs, errs, beyond, points = [], [], 0, 0
        for r in rhos:
            ps, pk = ctx.index(st, r), ctx.index(ki, r)
            diffs.append(m1s[ps] - m1k[pk])
            errs.append(math.hypot(s1s[ps], s1k[pk]))
            dp = np.abs(mps[ps] - mpk[pk])
            comb = np.hypot(sps[ps], spk[pk])
            ok = np.isfinite(dp) & np.isfinite(comb) & ((comb > 0) | (dp > 0))
            points += int(ok.sum())
            beyond += int(np.sum(dp[ok] > 2 * comb[ok]))
        diff, err = float(np.mean(diffs)), float(np.mean(errs))
        if not finite(diff, err) or points == 0:
            raise Missing(f"{PD1_KEY} or P(F̄) undetermined for {static} and {kinetic}")
        z = abs(diff) / err if err > 0 else math.inf
        frac = beyond / points
        pd1_separates = z > SIGNIFICANCE
        verdict = (AGREE if pd1_separates and frac <= 0.10 else
                   DISAGREE if not pd1_separates and frac > 0.25 else NOT_YET)
        verdicts.append(verdict)
        rows[f"{static} vs {kinetic}"] = {"pd1_difference": diff, "pd1_se": err, "pd1_z": z,
                                          "pdf_fraction_beyond_2se": frac,
                                          "pdf_points": points, "verdict": verdict}
        parts.append(f"{static} − {kinetic}: Δ total persistence of PD1 = {pm(diff, err)} "
                     f"(z = {z:.1f}), P(F̄) differs beyond 2 s.e. at {100 * frac:.0f} % of "
                     f"{points} points")
    claim.ensembles = names
    claim.details = rows
    first = rows[f"{pairs[0][0]} vs {pairs[0][1]}"]
    claim.value, claim.error = first["pd1_difference"], first["pd1_se"]
    claim.measured = "; ".join(f"{k}: z(PD1) = {v['pd1_z']:.1f}, P(F̄) "
                               f"{100 * v['pdf_fraction_beyond_2se']:.0f} % beyond 2 s.e."
                               for k, v in rows.items())
    claim.verdict = verdicts[0] if len(set(verdicts)) == 1 else NOT_YET
    claim.reason = (f"at ρ ≥ {LARGE_RHO:g}: " + "; ".join(parts)
                    + " (10 % or less: P(F̄) does not separate them; above 25 %: it does).")


def _claim_list() -> list[tuple[Claim, Callable, bool]]:
    """Every claim, its evaluator, and whether it tests a ρ position (then it is evaluated
    with every alternative ρ definition too)."""
    from . import claim_rows as rows

    out = []
    for swept, (lo, hi) in (("mu", (0.79, 0.83)), ("rp", (0.785, 0.81))):
        for which in ("b0", "z"):
            for part in ("range", "trend"):
                out.append((*_rho_c_sweep(swept, which, lo, hi, part), True))
    out += [
        (Claim("rho_c_b0_equals_z", "text, ρ_c study (p. 5)",
               "the inflection points of B0(ρ; F̄m) and Z(ρ) occur, within the accuracy of "
               "the data, at the same ρ_c for all systems"), _inflections_coincide, True),
        (Claim("b0_plateau_below_075", "Fig. 2d",
               "for ρ < 0.75 there is a broad plateau in B0(F̄) (poly-kinetic)"), _plateau,
         True),
        (Claim("b0_peak_moves_lower", "Fig. 2d",
               "as ρ increases a strong peak in B0(F̄) forms and shifts toward lower F̄"),
         _peak("position"), True),
        (Claim("b0_peak_narrows", "Fig. 2d",
               "as ρ increases the peak in B0(F̄) decreases in width"), _peak("width"), True),
        (Claim("b0_per_n_size_independent", "text, p. 3",
               "B0/N is independent of the system size N"), rows.size_collapse, True),
        (Claim("mono_kinetic_smaller_b0", "Fig. 4c, 4d",
               "the monodisperse kinetic-friction system has a much smaller B0 at large ρ "
               "than the other three"), _mono_smaller_b0, False),
        (Claim("mono_kinetic_rise_fall", "Fig. 4c",
               "for the monodisperse kinetic-friction system B0 first increases with ρ, then "
               "decreases"), _mono_rise_fall, False),
        (Claim("mono_kinetic_b0_np_minimum", "Fig. 5f",
               "for the monodisperse kinetic-friction system B0/Np goes through a minimum at "
               "ρ ≈ 0.85, followed by an increase"), rows.b0_np_minimum, True),
        (Claim("mono_kinetic_higher_z", "Fig. 6c",
               "at large ρ the monodisperse system has more contacts (larger Z) with kinetic "
               "friction only than with static friction"), _mono_higher_z, False),
        (Claim("mono_kinetic_crystalline_gr", "Fig. 6d",
               "g(r) of the monodisperse kinetic-friction system shows better defined "
               "correlations (partial crystallization)"), _crystalline_gr, False),
        (Claim("static_more_clusters", "Conclusions; Fig. 3d vs 5b",
               "for polydisperse systems static friction leads to a larger number of clusters "
               "(B0/N) at large ρ than kinetic friction"),
         _static_clusters("b0_per_n", +1, "B0/N"), False),
        (Claim("static_smaller_clusters", "Conclusions; Fig. 3d vs 5b",
               "for polydisperse systems static friction leads to smaller clusters at large ρ "
               "than kinetic friction"),
         _static_clusters("mean_cluster_size", -1, "mean cluster size"), False),
        # persistence (the follow-ups: Kramár et al. PRE 87, 042207 (2013); PRE 90, 052203
        # (2014)); docs/reproduction.md
        (Claim("b1_change_075_080", "text, p. 3",
               "B1 shows the same significant change of the force network as ρ increases "
               "through 0.75–0.80 as B0 (poly-kinetic)"), _b1_change, True),
        (Claim("rate_of_change_peaks_near_jamming", "PRE 90, 052203 (2014)",
               "the rate of change of the force network (distance between the persistence "
               "diagrams of consecutive snapshots) peaks near jamming"), _rate_peak, True),
        (Claim("pd1_separates_friction", "PRE 87, 042207 (2013)",
               "PD1 separates static from kinetic friction where P(F̄) does not"),
         _friction_separation, False),
        # claims of the paper's text with no row before
        (Claim("clusters_shrink_above_jamming", "Abstract; Fig. 3d, 5b, 5d",
               "above jamming the size of connected clusters with forces larger than a given "
               "threshold decreases significantly with increasing ρ (F̄ ≥ 1; poly-kinetic and "
               "the static-friction systems)"), rows.clusters_shrink, True),
        (Claim("b0_drop_at_small_rho", "Fig. 2c",
               "at small ρ the number of components strongly decreases at F̄ ≠ 0: most "
               "particles experience very small force (poly-kinetic)"), rows.small_rho_drop,
         True),
        (Claim("np_similar_below_08", "Fig. 3c, 5a, 5c, 5e",
               "Np behaves similarly in all systems until ρ reaches values close to 0.8"),
         rows.np_similar, True),
        (Claim("polydispersity_slight_static", "Conclusions; Fig. 4a, 4b",
               "with static friction polydispersity leads to an only slightly increased number "
               "of clusters at large ρ (with kinetic friction the difference is dramatic)"),
         rows.polydispersity_static, False),
        (Claim("vinit_independent", "Methods",
               "the results are independent of the distribution and magnitude of the initial "
               "velocities (two v_init × four systems)"), rows.vinit_independence, False),
    ]
    return out


#: Identifiers of the claims :func:`evaluate_claims` checks, in table order.
CLAIMS = tuple(c.id for c, _, _ in _claim_list())


def _alternatives(ctx: ClaimContext, claim: Claim, evaluate: Callable) -> None:
    """Evaluate ``claim`` with every alternative ρ definition: ``rho_definition`` and
    ``rho_systematic`` (the largest change of its value)."""
    changes = []
    for shift in RHO_SHIFTS:
        alt = Claim(claim.id, claim.figure, claim.statement)
        evaluate_one(ctx.shifted(shift), alt, evaluate)
        reached = not alt.details.get("not_reached", False)
        claim.rho_definition[shift_label(shift)] = {
            "shift": shift, "verdict": alt.verdict if reached else "not reached",
            "value": alt.value if reached else math.nan}
        if reached and finite(alt.value, claim.value):
            changes.append(abs(alt.value - claim.value))
    if not finite(claim.rho_systematic):  # a ρ-valued claim sets it from its own value
        claim.rho_systematic = max(changes) if changes else math.nan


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
        One per entry of :data:`CLAIMS`; a claim whose data this export does not hold is
        ``not tested``, one whose data are too short ``not yet``, each with the reason. A
        claim that tests a ρ position carries its verdict and value with every alternative ρ
        definition (``rho_definition``) and the largest change of its value
        (``rho_systematic``); ``knife_edge`` marks a verdict on its boundary.
    """
    if isinstance(sources, (str, os.PathLike)):
        sources = [sources]
    if isinstance(sources, (list, tuple)):
        from ..figures.sources import load_sources

        if root is None and len(sources) == 1:
            root = sources[0]
        sources = load_sources(sources)
    ctx = ClaimContext(sources, Path(root) if root is not None else None)
    claims = []
    for claim, evaluate, rho_position in _claim_list():
        margins = evaluate_one(ctx, claim, evaluate)
        claim.details.pop("not_reached", None)
        if margins:
            nearest = min(margins, key=lambda m: (abs(m.distance) / m.tolerance
                                                  if m.tolerance > 0 else math.inf))
            claim.margin = {"distance": nearest.distance, "tolerance": nearest.tolerance,
                            "what": nearest.what}
        claim.knife_edge = claim.verdict != NOT_TESTED and knife_edge(margins)
        if rho_position and claim.verdict != NOT_TESTED:
            _alternatives(ctx, claim, evaluate)
        claims.append(claim)
    return claims


if __name__ == "__main__":  # pragma: no cover - the command lives in forcetopo.cli.claims
    import importlib

    raise SystemExit(importlib.import_module("forcetopo.cli.claims").main())
