"""The claims table's column "at the paper's parameters", from a convergence study.

:func:`paper_column` turns a study's ``convergence.json``
(:mod:`forcetopo.reproduce.convergence`) into one cell per claim: the open claims it answers
get the numbers extrapolated to the paper's vc and N and a verdict by the claim's own rule
(``docs/reproduction.md``, "Convergence"); :func:`convergence_section` is the text of the
``<!-- convergence -->`` section of ``docs/reproduction.md``. Both are written by
``python -m forcetopo.reproduce.claims DIR --fill FILE.md [--convergence DIR]``.
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

from .convergence_file import JAMMING_POINT, PEAK_RHO, _pm, convergence_table

__all__ = ["paper_column", "convergence_section", "NOT_RUN", "RHO_SPACING", "SIZE_TOLERANCE",
           "SECTION_START", "SECTION_END", "COMMAND"]

#: Spacing of the snapshots in ρ: the least tolerance of two inflections' agreement, as the
#: claim ``rho_c_b0_equals_z`` takes it.
RHO_SPACING = 0.005

#: "Independent of N": the change of B0/N from the paper's N to its size check is below this
#: fraction of B0/N, beyond 2 errors.
SIZE_TOLERANCE = 0.10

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


def _size_cell(doc) -> str:
    d, e = _fit(doc, "poly-kinetic", "b0_per_n_jamming", "size_check_change")
    q, _ = _fit(doc, "poly-kinetic", "b0_per_n_jamming")
    dp, ep = _fit(doc, "poly-kinetic", "b0_per_n_peak", "size_check_change")
    b = doc["budget"]
    if not (math.isfinite(d) and math.isfinite(q)):
        return "not yet: no N series of poly-kinetic"
    e0 = e if math.isfinite(e) else 0.0
    limit = SIZE_TOLERANCE * abs(q)
    verdict = ("agree" if abs(d) + 2 * e0 <= limit else
               "disagree" if abs(d) - 2 * e0 > limit else "not yet")
    return (f"**{verdict}**: B0/N at ρ = {JAMMING_POINT[0]:g}, F̄ = {JAMMING_POINT[1]:g} "
            f"changes by {_pm(d, e, 4)} from N = {b['target_n']} to {b['size_check_n']:,} "
            f"(fit in 1/√N, N = {min(b['ns'])}–{max(b['ns'])}; B0/N = {q:.4f}, limit "
            f"{100 * SIZE_TOLERANCE:.0f} %); peak at ρ = {PEAK_RHO:g}: {_pm(dp, ep, 4)}")


def _minimum_cell(doc) -> str:
    r, er = _fit(doc, "mono-kinetic", "b0_np_min_rho")
    u, eu = _fit(doc, "mono-kinetic", "b0_np_rise")
    b = doc["budget"]
    if not (math.isfinite(r) and math.isfinite(u)):
        return "not yet: no mono-kinetic vc series"
    eu0, off = (eu if math.isfinite(eu) else 0.0), abs(r - 0.85)
    verdict = ("disagree" if u < -2 * eu0 or off > 0.05 else
               "agree" if u > 2 * eu0 and off <= 0.03 else "not yet")
    return (f"**{verdict}**: minimum at ρ = {_pm(r, er, 3)}, rise after it {_pm(u, eu, 4)} "
            f"(vc = {b['target_vc']:g}, N = {b['n_ref']}: no N series for mono-kinetic)")


def paper_column(doc: Mapping[str, Any] | None, claim_ids: Sequence[str]) -> dict[str, str]:
    """The claims table's column "at the paper's parameters": claim id -> cell.

    From a convergence study's ``convergence.json`` (``doc``; None: every cell
    :data:`NOT_RUN`): the open claims it answers get the extrapolated numbers and a verdict by
    the claim's own rule (``docs/reproduction.md``), the ρ_c sweeps their base system's ρ_c;
    the others are :data:`NOT_RUN`.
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
            cells[cid] = _size_cell(doc)
        elif cid == "mono_kinetic_b0_np_minimum":
            cells[cid] = _minimum_cell(doc)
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
