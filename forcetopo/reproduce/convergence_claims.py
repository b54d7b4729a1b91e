"""The claims table's column "at the paper's parameters", from a convergence study.

:func:`paper_column` turns a study's ``convergence.json``
(:mod:`forcetopo.reproduce.convergence`) into one cell per claim: the open claims it answers
get the numbers extrapolated to the paper's vc and N and a verdict by the claim's own rule
(``docs/reproduction.md``, "Convergence"); the size collapse and the B0/Np minimum are the
machine table's rows themselves, run on the study's summaries. :func:`convergence_section`
is the text of the ``<!-- convergence -->`` section of ``docs/reproduction.md``. Both are written by
``python -m forcetopo.reproduce.claims DIR --fill FILE.md [--convergence DIR]``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping, Sequence

from .convergence_file import PEAK_RHO, _pm, convergence_table

__all__ = ["paper_column", "convergence_section", "NOT_RUN", "RHO_SPACING",
           "SECTION_START", "SECTION_END", "COMMAND"]

#: Spacing of the snapshots in ρ: the least tolerance of two inflections' agreement, as the
#: claim ``rho_c_b0_equals_z`` takes it.
RHO_SPACING = 0.005

#: The cell of a claim the convergence study does not test.
NOT_RUN = "not run"


def _fit(doc, preset: str, key: str, name: str = "at_paper") -> tuple[float, float]:
    f = (doc.get("fits", {}).get(preset, {}) or {}).get(key, {}) or {}
    return _f(f.get(name)), _f(f.get(name + "_error"))


def _f(x: Any) -> float:
    return math.nan if x is None else float(x)


def _measured(doc, preset: str, key: str) -> tuple[float, float]:
    b = doc["budget"]
    for p in doc["points"]:
        if p["preset"] == preset and p["n"] == b["n_ref"] and math.isclose(p["vc"],
                                                                          b["vc_ref"]):
            return _f(p["values"].get(key)), _f(p["errors"].get(key))
    return math.nan, math.nan


def _offset_cell(doc) -> str:
    inside, outside, parts = [], [], []
    for preset in doc["fits"]:
        v, e = _fit(doc, preset, "rho_c_offset")
        if not math.isfinite(v):
            continue
        tol = max(2.0 * (e if math.isfinite(e) else 0.0), RHO_SPACING)
        (inside if abs(v) <= tol else outside).append(preset)
        parts.append(f"{preset} {_pm(v, e, 4)}")
    if not parts:
        return "not yet: no finite ρ_c(B0) − ρ_c(Z) extrapolation"
    verdict = "agree" if not outside else ("disagree" if len(outside) > len(parts) / 2
                                           else "not yet")
    return (f"**{verdict}**: ρ_c(B0) − ρ_c(Z) = " + ", ".join(parts)
            + f" (within max(2 errors, {RHO_SPACING:g}) in {len(inside)} of {len(parts)})")


def _sweep_cell(doc, which: str) -> str:
    v, e = _fit(doc, "poly-static", f"rho_c_{which}")
    m, me = _measured(doc, "poly-static", f"rho_c_{which}")
    b = doc["budget"]
    if not math.isfinite(v):
        return f"{NOT_RUN} (the sweeps are not part of the convergence study)"
    return (f"{NOT_RUN} (sweeps); their base, poly-static μ = 0.5, rp = 0.2: ρ_c = "
            f"{_pm(v, e, 4)} (at N = {b['n_ref']}, vc = {b['vc_ref']:g}: {_pm(m, me, 4)})")


def _study_entries(doc, directory) -> list:
    """The study's points as claim-row ensembles: every summary under ``directory`` with its
    ρ_c (B0 and Z) and bootstrap error from ``convergence.json``'s points (value ± error as
    the interval), so the claim rows read them as they read a reproduction's."""
    import dataclasses

    from ..figures.sources import load_sources

    out = []
    for e in load_sources([directory]).entries:
        for p in doc["points"]:
            if p["preset"] == e.preset and p["n"] == e.n and math.isclose(p["vc"], e.vc,
                                                                          rel_tol=1e-9):
                rc = {}
                for w in ("b0", "z"):
                    v, err = _f(p["values"].get(f"rho_c_{w}")), _f(p["errors"].get(f"rho_c_{w}"))
                    rc[w] = (v, v - err, v + err)
                out.append(dataclasses.replace(e, rho_c=rc))
                break
    return out


def _row(entries, directory, claim_id: str, evaluate):
    """One claim row (:mod:`forcetopo.reproduce.claim_rows`) on ``entries``: the Claim, with
    ``knife_edge`` set (:func:`forcetopo.reproduce.claims_context.evaluate_one`)."""
    from pathlib import Path

    from ..figures.sources import FigureSources
    from .claims_context import Claim, ClaimContext, evaluate_one
    from .verdicts import NOT_TESTED, knife_edge

    ctx = ClaimContext(FigureSources(list(entries)), Path(directory))
    claim = Claim(claim_id, "", "")
    margins = evaluate_one(ctx, claim, evaluate)
    claim.knife_edge = claim.verdict != NOT_TESTED and knife_edge(margins)
    return claim


def _verdict(claim) -> str:
    return f"**{claim.verdict}**" + (" (knife-edge)" if claim.knife_edge else "")


def _size_cell(doc, directory) -> str:
    """Row 13 by the machine table's rule
    (:func:`forcetopo.reproduce.claim_rows.size_collapse`: B0/N against ρ − ρ_c(N) over the
    whole F̄ range, and the peak at ρ = 0.85) on the study's N series of poly-kinetic (at
    vc = ``vc_ref``)."""
    from .claim_rows import size_collapse

    b = doc["budget"]
    if directory is None:
        return "not yet: the study's summaries are needed (give its export directory)"
    entries = [e for e in _study_entries(doc, directory) if e.preset == "poly-kinetic"
               and math.isclose(e.vc, b["vc_ref"], rel_tol=1e-9)]
    if len({e.n for e in entries}) < 2:
        return "not yet: no N series of poly-kinetic"
    c = _row(entries, directory, "b0_per_n_size_independent", size_collapse)
    pairs = c.details.get("pairs", {})
    listing = "; ".join(f"N={k[2:]}: {100 * v['fraction_beyond_2se']:.0f} % beyond 2 errors, "
                        f"peak {v['peak_verdict']}" for k, v in pairs.items())
    ns = sorted(e.n for e in entries)
    fit = c.details.get("rho_c_slope_inv_sqrt_n", {}).get("b0", {})
    return (f"{_verdict(c)}: B0/N against ρ − ρ_c(N) over all F̄ and the peak at ρ = "
            f"{PEAK_RHO:g}, N = {ns[0]} against " + (listing or c.reason)
            + (f"; ρ_c(B0) moves as {_pm(fit.get('slope'), fit.get('error'), 2)} per unit 1/√N"
               if fit else "")
            + f" (the study's N series, N = {ns[0]}–{ns[-1]} at vc = {b['vc_ref']:g})")


def _minimum_cell(doc, directory) -> str:
    """Row 16 by the machine table's rule
    (:func:`forcetopo.reproduce.claim_rows.b0_np_minimum`: a parabola around the lowest B0/Np
    at F̄ = 1, 1.5, 2, 3 over ρ = 0.80–0.90, falling then rising beyond 2 errors, within 0.03
    of 0.85) on mono-kinetic measured at the paper's vc (N = ``n_ref``: no N series for
    mono-kinetic)."""
    from .claim_rows import b0_np_minimum

    b = doc["budget"]
    if directory is None:
        return "not yet: the study's summaries are needed (give its export directory)"
    entries = [e for e in _study_entries(doc, directory) if e.preset == "mono-kinetic"
               and e.n == b["n_ref"] and math.isclose(e.vc, b["target_vc"], rel_tol=1e-9)]
    if not entries:
        return f"not yet: no mono-kinetic point at vc = {b['target_vc']:g}"
    c = _row(entries[:1], directory, "mono_kinetic_b0_np_minimum", b0_np_minimum)
    per = "; ".join(f"{k.replace('fbar=', 'F̄=')} {v.get('verdict_fbar', '')}"
                    for k, v in c.details.items() if isinstance(v, dict))
    return (f"{_verdict(c)}: {c.measured}" + (f" ({per})" if per else f" ({c.reason})")
            + f" (mono-kinetic measured at vc = {b['target_vc']:g}, N = {b['n_ref']}: no N "
            "series for mono-kinetic)")


def paper_column(doc: Mapping[str, Any] | None, claim_ids: Sequence[str],
                 directory: str | Path | None = None) -> dict[str, str]:
    """The claims table's column "at the paper's parameters": claim id -> cell.

    From a convergence study's ``convergence.json`` (``doc``; None: every cell
    :data:`NOT_RUN`): the open claims it answers get the extrapolated numbers and a verdict by
    the claim's own rule (``docs/reproduction.md``), the ρ_c sweeps their base system's ρ_c;
    the others are :data:`NOT_RUN`. Rows 13 and 16 are evaluated by the machine table's own
    rows (:func:`forcetopo.reproduce.claim_rows.size_collapse` on the study's N series,
    :func:`~forcetopo.reproduce.claim_rows.b0_np_minimum` on mono-kinetic at the paper's vc)
    and need the study's summaries: ``directory``, its export (None: those two cells say
    so).
    """
    cells = dict.fromkeys(claim_ids, NOT_RUN)
    if not doc:
        return cells
    for cid in claim_ids:
        if cid == "rho_c_b0_equals_z":
            cells[cid] = _offset_cell(doc)
        elif cid.startswith(("rho_c_b0_mu", "rho_c_b0_rp")):
            cells[cid] = _sweep_cell(doc, "b0")
        elif cid.startswith(("rho_c_z_mu", "rho_c_z_rp")):
            cells[cid] = _sweep_cell(doc, "z")
        elif cid == "b0_per_n_size_independent":
            cells[cid] = _size_cell(doc, directory)
        elif cid == "mono_kinetic_b0_np_minimum":
            cells[cid] = _minimum_cell(doc, directory)
    return cells


#: Markers of the convergence section of a markdown file (:func:`convergence_section`).
SECTION_START, SECTION_END = "<!-- convergence -->", "<!-- /convergence -->"

#: The command of the study, as ``docs/reproduction.md`` gives it.
COMMAND = ("forcetopo reproduce --budget convergence --out runs/convergence "
           "--data-out data/reproduction/convergence --figures-out docs/reproduction")


def convergence_section(doc: Mapping[str, Any] | None, figures: str = "reproduction") -> str:
    """The text between :data:`SECTION_START` and :data:`SECTION_END`: the extrapolation
    table and the figures (``figures``: their directory relative to the markdown file), or
    that the results are pending."""
    if not doc:
        return (f"Results pending: the study has not been run yet (the claims table's column "
                f"\"at the paper's parameters\" reads \"{NOT_RUN}\" until then). Run "
                f"`{COMMAND}`, then `python -m forcetopo.reproduce.claims "
                "data/reproduction/machine --fill docs/reproduction.md --convergence "
                "data/reproduction/convergence`.\n")
    b = doc["budget"]
    return (f"{sum(p['realizations'] for p in doc['points'])} realizations in "
            f"{len(doc['points'])} ensembles ({doc.get('exported_at', '')}; "
            f"{doc['replicates']} bootstrap replicates).\n\n" + convergence_table(doc)
            + f"\n![against vc]({figures}/convergence-vc.png)\n\n"
            f"**Against vc** (N = {b['n_ref']}): points with 68 % bootstrap errors, the "
            "linear fit, and the value at the paper's vc (star).\n\n"
            f"![against 1/√N]({figures}/convergence-n.png)\n\n"
            f"**Against 1/√N** (vc = {b['vc_ref']:g}): the fit linear in 1/√N and its value "
            f"at N = {b['target_n']} (star).\n")
