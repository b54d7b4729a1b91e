"""Claim rows tested as the paper states them: the size collapse, the B0/Np minimum, and the
claims of the text that had no row (:mod:`forcetopo.reproduce.claims` lists them all).

Each evaluator fills a :class:`~forcetopo.reproduce.claims_context.Claim` from a
:class:`~forcetopo.reproduce.claims_context.ClaimContext`; its rule is in its docstring and
in ``docs/reproduction.md``, "The claims".
"""

from __future__ import annotations

import math

import numpy as np

from .claims_context import (Claim, ClaimContext, Missing, NotReached, NotTested, finite, key,
                             pm, thr_index)
from .rho_definition import shift_nulling
from .verdicts import (AGREE, DISAGREE, NOT_YET, SIGNIFICANCE, combine, difference_verdict,
                       fraction_verdict, local_minimum, range_verdict, record,
                       trend_verdict)

__all__ = ["size_collapse", "b0_np_minimum", "clusters_shrink", "small_rho_drop",
           "np_similar", "polydispersity_static", "vinit_independence",
           "SIZE_PEAK_RHO", "MIN_B0", "MINIMUM_FBARS", "MINIMUM_WINDOW", "NP_FBARS",
           "NP_SIMILAR_UNTIL", "NP_TOLERANCE", "SMALL_RHO", "CLUSTER_FBARS", "SLIGHT"]

#: Where the peak over F̄ of B0/N is compared between sizes (the paper: it does not move).
SIZE_PEAK_RHO = 0.85

#: Grid points where either ensemble's mean B0 is below this (one cluster, or none) are left
#: out of the size comparison: B0 = 1 at every N there, so B0/N = 1/N by construction.
MIN_B0 = 2.0

#: A difference of the B0/N peak counts against independence only above this fraction.
SIZE_TOLERANCE = 0.10

#: The F̄ of the paper-like Fig. 5 (``forcetopo.figures.fig5.FIG5_FBARS``) at and above
#: ⟨F⟩, where the paper reads the B0/Np minimum ("F̄'s comparable to or larger than ⟨F⟩").
MINIMUM_FBARS = (1.0, 1.5, 2.0, 3.0)

#: The ρ window of the minimum's test: the paper's 0.85 ± 0.05.
MINIMUM_WINDOW = (0.80, 0.90)

#: Half width of the span the parabola around the lowest point is fitted to, and the
#: bandwidth of the smoothing that finds that point [packing fraction].
MINIMUM_SPAN, MINIMUM_BANDWIDTH = 0.025, 0.005

#: The paper's ρ of the minimum and how far from it a minimum "at ρ ≈ 0.85" may lie (farther
#: than the second: disagree).
MINIMUM_RHO, MINIMUM_NEAR, MINIMUM_FAR = 0.85, 0.03, 0.05

#: F̄ of the Np comparison (the curves of the paper-like Figs. 3c and 5).
NP_FBARS = (0.2, 0.5, 1.0, 1.5, 2.0, 3.0)

#: "Until ρ reaches values close to 0.8": the Np comparison stops here.
NP_SIMILAR_UNTIL = 0.78

#: "Similar": Np/N of the systems within this of each other (10 % of the disks).
NP_TOLERANCE = 0.10

#: "Small ρ": the snapshots up to this packing fraction.
SMALL_RHO = 0.70

#: "A strong decrease": B0 at F̄ > 0 at most this fraction of B0 at F̄ = 0.
STRONG_DROP = 0.5

#: Thresholds "comparable to or larger than ⟨F⟩" of the cluster-size trend [F̄].
CLUSTER_FBARS = (1.0, 1.5, 2.0)

#: Systems whose clusters shrink above jamming in the paper (mono-kinetic has its minimum).
CLUSTER_SYSTEMS = ("poly-kinetic", "poly-static", "mono-static")

#: "Only slightly": polydispersity's relative increase of B0/N with static friction at most
#: this fraction of the one with kinetic friction (where the paper finds it dramatic).
SLIGHT = 0.5

#: "Large ρ" of the polydispersity comparison.
LARGE_RHO = 0.85

SYSTEMS = ("poly-kinetic", "poly-static", "mono-kinetic", "mono-static")


# ----------------------------------------------------------------------------- shared readings


def _line(x, y, e) -> tuple[float, float]:
    """Weighted least-squares slope of y(x) and its error (errors NaN or 0: equal weights,
    error from the residuals, 0 with two points)."""
    x, y, e = (np.asarray(v, dtype=np.float64) for v in (x, y, e))
    ok = np.isfinite(x) & np.isfinite(y)
    x, y, e = x[ok], y[ok], e[ok]
    if x.size < 2 or np.ptp(x) == 0:
        return math.nan, math.nan
    known = bool(np.all(np.isfinite(e) & (e > 0)))
    w = 1.0 / e ** 2 if known else np.ones_like(y)
    xm = np.sum(w * x) / np.sum(w)
    sxx = np.sum(w * (x - xm) ** 2)
    slope = float(np.sum(w * (x - xm) * (y - np.sum(w * y) / np.sum(w))) / sxx)
    if known:
        return slope, float(math.sqrt(1.0 / sxx))
    if x.size > 2:
        resid = y - (np.sum(w * y) / np.sum(w) + slope * (x - xm))
        return slope, float(math.sqrt(np.sum(resid ** 2) / (x.size - 2) / sxx))
    return slope, 0.0


def _interp_columns(x_new: np.ndarray, x: np.ndarray, table: np.ndarray) -> np.ndarray:
    """``table`` (rows at ``x``) linearly interpolated to the rows ``x_new``, column by column."""
    order = np.argsort(x)
    x, table = x[order], table[order]
    return np.stack([np.interp(x_new, x, table[:, j]) for j in range(table.shape[1])], axis=1)


def _peak_over_fbar(mean: np.ndarray, se: np.ndarray, p: int) -> tuple[float, float]:
    row = mean[p]
    if not np.any(np.isfinite(row)):
        raise Missing("B0/N undetermined at a compared snapshot")
    k = int(np.nanargmax(row))
    return float(row[k]), float(se[p, k]) if np.isfinite(se[p, k]) else 0.0


def _grid_fraction(da, sa, db, sb, extra=None, keep=None) -> tuple[float, int, tuple]:
    """Fraction of grid points where |da - db| exceeds 2 combined errors (s.e. and the
    optional ``extra`` error in quadrature), over points with finite values where the
    combined error is positive or the values differ; also the count and the largest
    difference's index."""
    comb2 = sa ** 2 + sb ** 2 + (extra ** 2 if extra is not None else 0.0)
    comb = np.sqrt(comb2)
    diff = np.abs(da - db)
    ok = np.isfinite(diff) & np.isfinite(comb) & ((comb > 0) | (diff > 0))
    if keep is not None:
        ok &= keep
    if not np.any(ok):
        return math.nan, 0, ()
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(comb > 0, diff / comb, np.inf)
    k = np.unravel_index(np.argmax(np.where(ok, diff, -1.0)), diff.shape)
    return float(np.mean(z[ok] > SIGNIFICANCE)), int(ok.sum()), (k, float(diff[k]),
                                                                  float(comb[k]))


# ----------------------------------------------------------------------------- row 13


def _percent(fraction: float) -> str:
    return f"{100 * fraction:.0f} %" if finite(fraction) else "n/a"


def size_collapse(ctx: ClaimContext, claim: Claim) -> None:
    """B0/N of poly-kinetic at every size the export holds (same vc), against ρ − ρ_c(N)
    with ρ_c(N) each size's own ρ_c(B0), over the whole (ρ − ρ_c, F̄) range both cover: the
    larger size's B0/N interpolated linearly in ρ to the smallest size's points; the error of
    a point combines both s.e. and the shift's error (the two ρ_c errors times the local
    slope dB0/N/dρ); points where either mean B0 is below MIN_B0 are left out. Collapse:
    fraction_verdict (at most 10 % of points beyond 2 errors: agree, 5 % by chance; above
    25 %: disagree). Peak: max over F̄ of B0/N at ρ = SIZE_PEAK_RHO; agree if the sizes
    differ by at most 2 errors, disagree if by more and by more than 10 %. A pair agrees if
    both parts do and disagrees if either does; the claim agrees if every pair does and
    disagrees if one does. ρ_c(N) (from B0 and from Z) is fitted linear in 1/√N (a finding:
    how far the jamming point moves with N), with the reference-line shift that would make
    it N-independent."""
    sizes = ctx.sizes()
    if len(sizes) < 2:
        raise NotTested("poly-kinetic at one size only in this export")
    ref = sizes[0]
    rcs = {e.n: {w: ctx.rho_c(e, w) for w in ("b0", "z")} for e in sizes}
    if not all(finite(rcs[e.n]["b0"][0]) for e in sizes):
        raise Missing("a NaN ρ_c(B0) at one of the sizes")
    ma, sa = key(ref.summary, "b0_per_n")
    b0a, _ = key(ref.summary, "b0")
    ga = ctx.grid(ref)
    ra, era = rcs[ref.n]["b0"]
    xa = ga - ra
    pa = ctx.index(ref, SIZE_PEAK_RHO)
    peak_a, peak_ea = _peak_over_fbar(ma, sa, pa)
    pairs, verdicts, parts = {}, [], []
    for other in sizes[1:]:
        if other.summary.thresholds.shape != ref.summary.thresholds.shape:
            raise Missing(f"N={ref.n} and N={other.n} have different F̄ grids")
        mb, sb = key(other.summary, "b0_per_n")
        b0b, _ = key(other.summary, "b0")
        gb = ctx.grid(other)
        rb, erb = rcs[other.n]["b0"]
        xb = gb - rb
        inside = (xa >= xb.min() - 1e-12) & (xa <= xb.max() + 1e-12)
        if inside.sum() < 2:
            raise Missing(f"N={ref.n} and N={other.n} share no range of ρ − ρ_c")
        mbi = _interp_columns(xa[inside], xb, mb)
        sbi = _interp_columns(xa[inside], xb, np.where(np.isfinite(sb), sb, np.nan))
        b0bi = _interp_columns(xa[inside], xb, b0b)
        slope = np.gradient(ma, ga, axis=0)[inside]
        shift_err = math.hypot(era if finite(era) else 0.0, erb if finite(erb) else 0.0)
        keep = (b0a[inside] >= MIN_B0) & (b0bi >= MIN_B0)
        extra = np.abs(slope) * shift_err
        frac, points, worst = _grid_fraction(ma[inside], sa[inside], mbi, sbi,
                                             extra=extra, keep=keep)
        above = (xa[inside] >= 0)[:, None]
        frac_above, points_above, _ = _grid_fraction(ma[inside], sa[inside], mbi, sbi,
                                                     extra=extra, keep=keep & above)
        frac_below, points_below, _ = _grid_fraction(ma[inside], sa[inside], mbi, sbi,
                                                     extra=extra, keep=keep & ~above)
        if not finite(frac):
            raise Missing(f"no comparable grid point between N={ref.n} and N={other.n}")
        collapse = fraction_verdict(frac, agree_at_most=0.10, disagree_above=0.25,
                                    margins=ctx.margins)
        pb = ctx.index(other, SIZE_PEAK_RHO)
        peak_b, peak_eb = _peak_over_fbar(mb, sb, pb)
        d, e = peak_b - peak_a, math.hypot(peak_ea, peak_eb)
        t = SIGNIFICANCE * e
        record(ctx.margins, abs(abs(d) - t), t, what="peak difference vs 2 errors")
        peak = (AGREE if abs(d) <= t else
                DISAGREE if abs(d) > SIZE_TOLERANCE * abs(peak_a) else NOT_YET)
        verdict = combine([collapse, peak], any_disagree=True)
        verdicts.append(verdict)
        (k, dmax, emax) = worst
        pairs[f"n={other.n}"] = {
            "fraction_beyond_2se": frac, "points": points, "collapse": collapse,
            "fraction_above_jamming": frac_above, "points_above_jamming": points_above,
            "fraction_below_jamming": frac_below, "points_below_jamming": points_below,
            "max_abs_difference": dmax, "error_there": emax,
            "at_rho_minus_rho_c": float(xa[inside][k[0]]),
            "at_fbar": float(ref.summary.thresholds[k[1]]), "peak": peak_b,
            "peak_error": peak_eb, "peak_difference": d, "peak_verdict": peak,
            "verdict": verdict}
        parts.append(f"N={other.n}: {100 * frac:.0f} % of {points} points beyond 2 errors "
                     f"({_percent(frac_above)} of {points_above} at ρ ≥ ρ_c, "
                     f"{_percent(frac_below)} of {points_below} below; largest |ΔB0/N| {dmax:.4f} ± {emax:.4f} at ρ − ρ_c = "
                     f"{xa[inside][k[0]]:+.3f}, F̄ = {ref.summary.thresholds[k[1]]:.2f}); "
                     f"peak at ρ = {SIZE_PEAK_RHO:g}: {pm(peak_b, peak_eb, 4)} against "
                     f"{pm(peak_a, peak_ea, 4)}")
    inv = [1.0 / math.sqrt(e.n) for e in sizes]
    fits = {}
    for w in ("b0", "z"):
        fits[w] = _line(inv, [rcs[e.n][w][0] for e in sizes], [rcs[e.n][w][1] for e in sizes])
    nulling = math.nan
    if ctx.shift is None:
        nulling = shift_nulling([(rcs[e.n]["b0"][0], ctx.geometry(e)) for e in sizes])
    first = pairs[f"n={sizes[1].n}"]
    claim.ensembles = [ctx.name(e) for e in sizes]
    claim.value, claim.error = first["fraction_beyond_2se"], math.nan
    claim.verdict = combine(verdicts, any_disagree=True)
    claim.details = {"n": [e.n for e in sizes], "pairs": pairs,
                     "rho_c": {f"n={n}": {w: {"value": v[0], "error": v[1]}
                                         for w, v in r.items()} for n, r in rcs.items()},
                     "rho_c_slope_inv_sqrt_n": {w: {"slope": f[0], "error": f[1]}
                                                for w, f in fits.items()},
                     "nulling_shift": nulling}
    listing = ", ".join(f"N={e.n} {pm(*rcs[e.n]['b0'], 4)}" for e in sizes)
    claim.measured = (f"{100 * first['fraction_beyond_2se']:.0f} % of points beyond 2 errors "
                      f"against ρ − ρ_c(N) (N={ref.n} vs {sizes[1].n}); ρ_c(N) = ρ_c(∞) + "
                      f"({pm(*fits['b0'], 2)})/√N")
    finding = (f"ρ_c(B0) ({listing}) moves as {pm(*fits['b0'], 2)} per unit 1/√N "
               f"(ρ_c(Z): {pm(*fits['z'], 2)})")
    if finite(nulling):
        finding += (f"; each wall's reference line moved {'out' if nulling > 0 else 'in'} by "
                    f"{abs(nulling):.2f} d_w would make it independent of N (a wall-layer "
                    "effect)")
    claim.reason = (f"B0/N against ρ − ρ_c(N) over all F̄ (the shift's error included; points "
                    f"with B0 < {MIN_B0:g} left out), against N={ref.n}: " + "; ".join(parts)
                    + f". Finding: {finding}.")


# ----------------------------------------------------------------------------- row 16


def b0_np_minimum(ctx: ClaimContext, claim: Claim) -> None:
    """B0/Np of mono-kinetic at each F̄ of MINIMUM_FBARS over the ρ window MINIMUM_WINDOW
    (the paper's 0.85 ± 0.05): :func:`~forcetopo.reproduce.verdicts.local_minimum` (a
    parabola through the points within MINIMUM_SPAN of the smoothed curve's lowest point:
    falling at the span's left end and rising at its right end, each slope beyond 2 errors;
    a slope of the wrong sign beyond 2 errors, or the lowest point at a window end: no
    minimum, disagree), and the parabola's minimum against 0.85 ± 0.03 (range_verdict, errors at least half the ρ
    spacing: outside by more than 2 errors disagree; farther than 0.05 disagree whatever
    its error). One F̄ agrees if both parts do; the claim agrees
    if every F̄ does and disagrees if more than half do."""
    e = ctx.system("mono-kinetic")
    mean, se = key(e.summary, "b0_per_np")
    g = ctx.grid(e)
    lo, hi = MINIMUM_WINDOW
    spacing = float(np.median(np.diff(g))) if g.size > 1 else 0.0
    if g.min() > lo + 0.51 * spacing or g.max() < hi - 0.51 * spacing:
        raise NotReached(f"the snapshots do not cover ρ = {lo:g}–{hi:g}")
    sel = (g >= lo - 0.51 * spacing) & (g <= hi + 0.51 * spacing)
    rows, verdicts, parts, vertices, verr = {}, [], [], [], []
    for f in MINIMUM_FBARS:
        j = thr_index(e.summary, f)
        x, y, s = g[sel], mean[sel, j], se[sel, j]
        if np.isfinite(y).sum() < 4:  # counts as open: the claim cannot agree without it
            verdicts.append(NOT_YET)
            rows[f"fbar={f:g}"] = {"vertex": math.nan, "vertex_error": math.nan,
                                   "verdict_fbar": NOT_YET, "undetermined": True}
            parts.append(f"F̄={f:g}: undetermined")
            continue
        fit = local_minimum(g, mean[:, j], se[:, j], window=MINIMUM_WINDOW,
                            half_width=MINIMUM_SPAN, bandwidth=MINIMUM_BANDWIDTH,
                            margins=ctx.margins)
        v, ve = fit["vertex"], fit["vertex_error"]
        where = NOT_YET
        if fit["verdict"] == AGREE and finite(v):
            where = range_verdict([v], [ve], MINIMUM_RHO - MINIMUM_NEAR,
                                  MINIMUM_RHO + MINIMUM_NEAR, resolution=0.5 * spacing,
                                  margins=ctx.margins, rho=True)
            if abs(v - MINIMUM_RHO) > MINIMUM_FAR:
                where = DISAGREE
            vertices.append(v)
            verr.append(ve)
        verdict = (DISAGREE if DISAGREE in (fit["verdict"], where) else
                   AGREE if fit["verdict"] == where == AGREE else NOT_YET)
        verdicts.append(verdict)
        rows[f"fbar={f:g}"] = {**fit, "position": where, "verdict_fbar": verdict}
        parts.append(f"F̄={f:g}: slopes {fit['slope_left']:+.2f} ± {fit['slope_left_error']:.2f}"
                     f" and {fit['slope_right']:+.2f} ± {fit['slope_right_error']:.2f}, "
                     + (f"minimum at {pm(v, ve)}" if finite(v) else "no minimum")
                     + f" ({verdict})")
    if all(r.get("undetermined") for r in rows.values()):
        raise Missing(f"B0/Np undetermined in ρ = {lo:g}–{hi:g}")
    claim.ensembles = [ctx.name(e)]
    claim.details = rows
    claim.value = float(np.mean(vertices)) if vertices else math.nan
    claim.error = max(verr) if verr else math.nan
    if ctx.shift is None:
        claim.rho_systematic = ctx.rho_systematic(e, claim.value)
    n_dis = verdicts.count(DISAGREE)
    claim.verdict = (AGREE if all(v == AGREE for v in verdicts) else
                     DISAGREE if n_dis > len(verdicts) / 2 else NOT_YET)
    claim.measured = ", ".join(
        f"F̄={f:g}: " + (pm(rows[f"fbar={f:g}"]["vertex"], rows[f"fbar={f:g}"]["vertex_error"])
                        if finite(rows[f"fbar={f:g}"]["vertex"]) else "none")
        for f in MINIMUM_FBARS)
    claim.measured = "minimum of B0/Np at ρ " + claim.measured
    claim.reason = (f"a parabola fitted to B0/Np within ±{MINIMUM_SPAN:g} of its smoothed lowest "
                    f"point in ρ = {lo:g}–{hi:g} (slopes per unit ρ at the span's ends, a "
                    "minimum if it falls then rises beyond 2 errors): "
                    + "; ".join(parts) + ".")


# ----------------------------------------------------------------------------- new rows


def clusters_shrink(ctx: ClaimContext, claim: Claim) -> None:
    """The mean cluster size (Np/B0) at each F̄ of CLUSTER_FBARS decreases with ρ from the
    system's ρ_c(B0) to the last snapshot: trend_verdict (expect -1, the slope beyond 2
    errors; single steps not tested), for each of CLUSTER_SYSTEMS the export holds; agree /
    disagree if every reading does, not yet otherwise."""
    entries = ctx.systems(CLUSTER_SYSTEMS)
    if not entries:
        raise NotTested("no poly-kinetic, poly-static or mono-static ensemble in this export")
    verdicts, rows, parts = [], {}, []
    for e in entries:
        rc, _ = ctx.rho_c(e, "b0")
        if not finite(rc):
            raise Missing(f"no ρ_c(B0) for {e.preset}")
        mean, se = key(e.summary, "mean_cluster_size")
        g = ctx.grid(e)
        sel = g >= rc
        if sel.sum() < 3:
            raise Missing(f"fewer than 3 snapshots above ρ_c for {e.preset}")
        text = []
        for f in CLUSTER_FBARS:
            j = thr_index(e.summary, f)
            y = mean[sel, j]
            if not np.all(np.isfinite(y)):
                raise Missing(f"mean cluster size of {e.preset} undetermined above ρ_c")
            verdict, slope, err = trend_verdict(g[sel], y, se[sel, j], expect=-1, steps=False,
                                                margins=ctx.margins)
            verdicts.append(verdict)
            rows[f"{e.preset}:fbar={f:g}"] = {"slope": slope, "error": err, "first": y[0],
                                               "last": y[-1], "verdict": verdict}
            text.append(f"F̄={f:g} {y[0]:.1f} → {y[-1]:.1f} ({pm(slope, err, 0)})")
        parts.append(f"{e.preset} from ρ_c = {rc:.3f}: " + ", ".join(text))
    first = next(iter(rows.values()))
    claim.ensembles = [ctx.name(e) for e in entries]
    claim.details = rows
    claim.value, claim.error = first["slope"], first["error"]
    claim.verdict = combine(verdicts)
    claim.measured = (f"{verdicts.count(AGREE)}/{len(verdicts)} readings decrease beyond 2 "
                      "errors")
    claim.reason = ("mean cluster size Np/B0 from ρ_c(B0) to the last snapshot (slope per unit "
                    "ρ): " + "; ".join(parts) + ".")


def small_rho_drop(ctx: ClaimContext, claim: Claim) -> None:
    """poly-kinetic at every snapshot with ρ <= SMALL_RHO: B0 at F̄ > 0 (the threshold grid's
    first value, which must be 0) against B0 at F̄ = 0 as the paper counts it, every disk
    painted: B0(0)/N = 1 − Np(F̄ > 0)/N + B0(F̄ > 0)/N (a disk without force had no contact
    during the exposure and is a component of its own). The ratio must be at most
    STRONG_DROP at every such ρ (range_verdict: within 1 error agree, above by 2 errors
    disagree)."""
    e = ctx.system("poly-kinetic")
    if abs(float(e.summary.thresholds[0])) > 1e-12:
        raise NotTested("the threshold grid does not start at F̄ = 0")
    mb, sb = key(e.summary, "b0_per_n")
    mn, sn = key(e.summary, "np")
    n = float(e.n)
    g = ctx.grid(e)
    sel = np.nonzero(g <= SMALL_RHO + 1e-9)[0]
    if sel.size == 0:
        raise NotReached(f"no snapshot at ρ ≤ {SMALL_RHO:g}")
    ratios, errs = [], []
    for p in sel:
        b, eb = mb[p, 0], sb[p, 0]
        q, eq = mn[p, 0] / n, sn[p, 0] / n
        d = 1.0 - q + b
        ratios.append(float(b / d))
        errs.append(float(math.hypot((1.0 - q) / d ** 2 * eb, b / d ** 2 * eq)))
    claim.ensembles = [ctx.name(e)]
    claim.details = {f"rho={g[p]:.4f}": {"ratio": r, "error": er,
                                         "force_free_fraction": 1.0 - mn[p, 0] / n}
                     for p, r, er in zip(sel, ratios, errs)}
    k = int(np.argmax(ratios))
    claim.value, claim.error = ratios[k], errs[k]
    claim.verdict = range_verdict(ratios, errs, 0.0, STRONG_DROP, margins=ctx.margins)
    free = [1.0 - mn[p, 0] / n for p in sel]
    claim.measured = (f"B0(F̄>0)/B0(F̄=0) ≤ {pm(ratios[k], errs[k])} at ρ = "
                      f"{g[sel[0]]:.3f}–{g[sel[-1]]:.3f}")
    claim.reason = (f"at ρ ≤ {SMALL_RHO:g}, {100 * min(free):.0f}–{100 * max(free):.0f} % of "
                    f"the disks carry no force, so B0 at F̄ = 0 (every disk painted) is "
                    f"{1 - max(free) + mb[sel, 0].min():.2f}–{1 - min(free) + mb[sel, 0].max():.2f} N "
                    f"and at F̄ > 0 {mb[sel, 0].min():.4f}–{mb[sel, 0].max():.4f} N: a ratio of "
                    f"at most {pm(ratios[k], errs[k])} (ρ = {g[sel[k]]:.3f}) against a strong "
                    f"decrease's ≤ {STRONG_DROP:g}.")


def np_similar(ctx: ClaimContext, claim: Claim) -> None:
    """Np/N of the systems the export holds (at least two), at each F̄ of NP_FBARS and each
    snapshot with ρ <= NP_SIMILAR_UNTIL: the spread (largest minus smallest Np/N, error the
    two s.e. combined) must be at most NP_TOLERANCE (range_verdict: every spread within 1
    error agree, one above by 2 errors disagree)."""
    entries = ctx.systems(SYSTEMS)
    if len(entries) < 2:
        raise NotTested("fewer than two systems in this export")
    first = entries[0]
    g = ctx.grid(first)
    targets = g[g <= NP_SIMILAR_UNTIL + 1e-9]
    if targets.size == 0:
        raise NotReached(f"no snapshot at ρ ≤ {NP_SIMILAR_UNTIL:g}")
    data = [(e, *key(e.summary, "np")) for e in entries]
    spreads, errs, where = [], [], []
    for rho in targets:
        idx = [ctx.index(e, float(rho)) for e, _, _ in data]
        for f in NP_FBARS:
            vals, ses = [], []
            for (e, m, s), p in zip(data, idx):
                j = thr_index(e.summary, f)
                vals.append(m[p, j] / e.n)
                ses.append(s[p, j] / e.n if np.isfinite(s[p, j]) else 0.0)
            if not all(np.isfinite(vals)):
                raise Missing(f"Np undetermined at ρ={rho:.3f}")
            hi, lo = int(np.argmax(vals)), int(np.argmin(vals))
            spreads.append(float(vals[hi] - vals[lo]))
            errs.append(float(math.hypot(ses[hi], ses[lo])))
            where.append((float(rho), f, entries[hi].preset, entries[lo].preset))
    k = int(np.argmax(spreads))
    claim.ensembles = [ctx.name(e) for e in entries]
    claim.value, claim.error = spreads[k], errs[k]
    claim.verdict = range_verdict(spreads, errs, 0.0, NP_TOLERANCE, margins=ctx.margins)
    beyond = sum(s - 2 * er > NP_TOLERANCE for s, er in zip(spreads, errs))
    rho, f, top, bottom = where[k]
    claim.details = {"largest_spread": spreads[k], "error": errs[k], "at_rho": rho,
                     "at_fbar": f, "highest": top, "lowest": bottom,
                     "points": len(spreads), "beyond_tolerance": beyond}
    claim.measured = f"largest spread of Np/N {pm(spreads[k], errs[k])} (ρ={rho:.3f}, F̄={f:g})"
    claim.reason = (f"Np/N of {', '.join(e.preset for e in entries)} at F̄ = "
                    f"{', '.join(f'{x:g}' for x in NP_FBARS)} and ρ ≤ {NP_SIMILAR_UNTIL:g}: the "
                    f"largest spread is {pm(spreads[k], errs[k])} ({top} above {bottom} at "
                    f"ρ = {rho:.3f}, F̄ = {f:g}); {beyond} of {len(spreads)} spreads exceed "
                    f"{NP_TOLERANCE:g} by more than 2 errors.")


def _peak_mean(ctx, a, b) -> tuple[float, float, float, int]:
    """mean over the common snapshots at ρ >= LARGE_RHO of (max over F̄ of B0/N of a minus
    that of b), the mean combined s.e., b's mean peak, and the number of snapshots."""
    ga = np.round(np.asarray(a.summary.rho_target), 6)
    gb = np.round(np.asarray(b.summary.rho_target), 6)
    rhos = [r for r in np.intersect1d(ga, gb) if r >= LARGE_RHO - 1e-9]
    if not rhos:
        raise Missing(f"no common snapshot of {a.preset} and {b.preset} at ρ ≥ {LARGE_RHO:g}")
    ma, sa = key(a.summary, "b0_per_n")
    mb, sb = key(b.summary, "b0_per_n")
    diffs, errs, base = [], [], []
    for r in rhos:
        va, ea = _peak_over_fbar(ma, sa, int(np.argmin(np.abs(ga - r))))
        vb, eb = _peak_over_fbar(mb, sb, int(np.argmin(np.abs(gb - r))))
        diffs.append(va - vb)
        errs.append(math.hypot(ea, eb))
        base.append(vb)
    return float(np.mean(diffs)), float(np.mean(errs)), float(np.mean(base)), len(rhos)


def polydispersity_static(ctx: ClaimContext, claim: Claim) -> None:
    """Polydispersity's effect on the peak over F̄ of B0/N at ρ >= LARGE_RHO (mean over the
    common snapshots): poly-static minus mono-static (Δ_s, relative to mono-static r_s) and
    poly-kinetic minus mono-kinetic (r_k). agree: Δ_s > 0 beyond 2 errors and r_s <= SLIGHT
    r_k; disagree: Δ_s < 0 beyond 2 errors, or r_s >= r_k; not yet otherwise."""
    ps, ms = ctx.system("poly-static"), ctx.system("mono-static")
    pk, mk = ctx.system("poly-kinetic"), ctx.system("mono-kinetic")
    ds, es, bs, count = _peak_mean(ctx, ps, ms)
    dk, ek, bk, _ = _peak_mean(ctx, pk, mk)
    rs, rk = ds / bs, dk / bk
    sign = difference_verdict(ds, es, expect=+1, margins=ctx.margins)
    record(ctx.margins, SLIGHT * rk - rs, SLIGHT * abs(rk), what="relative increase vs SLIGHT")
    if sign == DISAGREE or rs >= rk:
        verdict = DISAGREE
    elif sign == AGREE and rs <= SLIGHT * rk:
        verdict = AGREE
    else:
        verdict = NOT_YET
    claim.ensembles = [ctx.name(e) for e in (ps, ms, pk, mk)]
    claim.value, claim.error = ds, es
    claim.verdict = verdict
    claim.details = {"static_difference": ds, "static_se": es, "static_relative": rs,
                     "kinetic_difference": dk, "kinetic_se": ek, "kinetic_relative": rk,
                     "snapshots": count}
    claim.measured = (f"+{100 * rs:.0f} % with static friction, +{100 * rk:.0f} % with "
                      "kinetic friction")
    claim.reason = (f"the peak over F̄ of B0/N, averaged over {count} snapshots at ρ ≥ "
                    f"{LARGE_RHO:g}: poly-static minus mono-static = {pm(ds, es, 4)} "
                    f"(+{100 * rs:.0f} %), poly-kinetic minus mono-kinetic = {pm(dk, ek, 4)} "
                    f"(+{100 * rk:.0f} %); \"only slightly\": at most {SLIGHT:g} of the "
                    "kinetic increase.")


def vinit_independence(ctx: ClaimContext, claim: Claim) -> None:
    """Each system at its main v_init against its v_init ensemble (same N): B0/N over the
    common (ρ, F̄) grid (fraction_verdict on the fraction of points beyond 2 combined s.e.:
    at most 10 % agree, above 25 % disagree), ρ_c(B0) and ρ_c(Z) (within max(2 combined
    errors, the ρ spacing) agree, beyond twice that disagree). A system agrees if all three
    do and disagrees if one does; the claim agrees if every system the export has a v_init
    ensemble of does and disagrees if one does."""
    pairs = [p for p in (ctx.vinit_pair(s) for s in SYSTEMS) if p is not None]
    if not pairs:
        raise NotTested("no vinit ensembles in this export")
    verdicts, rows, parts, names = [], {}, [], []
    for a, b in pairs:
        names += [ctx.name(a), ctx.name(b)]
        ma, sa = key(a.summary, "b0_per_n")
        mb, sb = key(b.summary, "b0_per_n")
        ga, gb = np.round(a.summary.rho_target, 6), np.round(b.summary.rho_target, 6)
        common, ia, ib = np.intersect1d(ga, gb, return_indices=True)
        if common.size == 0 or a.summary.thresholds.shape != b.summary.thresholds.shape:
            raise Missing(f"{a.preset} and its v_init ensemble share no (ρ, F̄) grid")
        frac, points, _ = _grid_fraction(ma[ia], sa[ia], mb[ib], sb[ib])
        grid = fraction_verdict(frac, agree_at_most=0.10, disagree_above=0.25,
                                margins=ctx.margins)
        spacing = float(np.median(np.diff(common))) if common.size > 1 else 0.0
        rc = {}
        for w in ("b0", "z"):
            va, ea = ctx.rho_c(a, w)
            vb, eb = ctx.rho_c(b, w)
            if not finite(va, vb):
                rc[w] = (math.nan, math.nan, NOT_YET)
                continue
            tol = max(SIGNIFICANCE * math.hypot(ea if finite(ea) else 0.0,
                                                eb if finite(eb) else 0.0), spacing)
            d = vb - va
            record(ctx.margins, abs(abs(d) - tol), tol, rho=True, what="Δρ_c vs tolerance")
            rc[w] = (d, tol, AGREE if abs(d) <= tol else DISAGREE if abs(d) > 2 * tol
                     else NOT_YET)
        verdict = combine([grid, rc["b0"][2], rc["z"][2]], any_disagree=True)
        verdicts.append(verdict)
        v_a = a.summary.parameters.get("config", {}).get("v_init")
        v_b = b.summary.parameters.get("config", {}).get("v_init")
        rows[a.preset] = {"v_init": [v_a, v_b], "fraction_beyond_2se": frac, "points": points,
                          "rho_c_b0_difference": rc["b0"][0], "rho_c_b0_tolerance": rc["b0"][1],
                          "rho_c_z_difference": rc["z"][0], "rho_c_z_tolerance": rc["z"][1],
                          "verdict": verdict}
        parts.append(f"{a.preset} (v_init {v_a:g} vs {v_b:g}): B0/N differs beyond 2 s.e. at "
                     f"{100 * frac:.0f} % of {points} points, Δρ_c(B0) = {rc['b0'][0]:+.4f}, "
                     f"Δρ_c(Z) = {rc['z'][0]:+.4f} (tolerance {rc['b0'][1]:.4f}, "
                     f"{rc['z'][1]:.4f})")
    claim.ensembles = names
    claim.details = rows
    first = next(iter(rows.values()))
    claim.value, claim.error = first["fraction_beyond_2se"], math.nan
    claim.verdict = combine(verdicts, any_disagree=True)
    claim.measured = ", ".join(f"{p}: {100 * r['fraction_beyond_2se']:.0f} % of points beyond "
                               "2 s.e." for p, r in rows.items())
    claim.reason = "; ".join(parts) + f" ({len(pairs)} of 4 systems have a v_init ensemble)."
