"""The additivity test: the convergence model's prediction at the paper's point against the
point run directly.

The convergence study (:mod:`forcetopo.reproduce.convergence`) fits each quantity linear in
vc (at N = ``n_ref``) and linear in 1/√N (at vc = ``vc_ref``) and predicts the paper's point
by adding the two effects::

    q(paper) = q_vc(target_vc) + [q_N(target_n) - q_N(n_ref)]

with no point off its two axes. The ``paper-point`` export runs that point itself (poly-kinetic
and poly-static at N = 2000, vc = 2.5e-5). :func:`additivity_test` reads the same quantities
(:data:`forcetopo.reproduce.convergence_file.QUANTITIES`, the same definitions) from the
paper-point summaries (:func:`point_quantities`) and sets them against the prediction:

- difference ``d = measured - predicted``;
- combined error ``sqrt(e_measured**2 + s * e_predicted**2)``, where ``e_predicted`` is the
  study's bootstrap error of ``at_paper`` and ``s = max(1, χ²/dof of the vc fit, χ²/dof of the
  N fit)``: a fit that does not describe its own points within their errors (χ²/dof > 1)
  widens the prediction's error by ``sqrt(χ²/dof)`` (the usual scale factor); an unknown χ²
  (fewer than three points, no errors) counts as 1;
- pull ``d / error``; a quantity is additive within errors (``agree``) if ``|pull| <= 2``,
  not (``disagree``) beyond, ``not yet`` when either side is NaN.

Overall (:func:`forcetopo.reproduce.verdicts.fraction_verdict` on the fraction of finite
pulls beyond 2, about 5 % by chance): at most 10 %: the model is additive within errors; above
25 %: it is not; between: not yet.

The two exports must be on the same wall model (``config["wall_rows"]`` of their summaries)
and the paper-point export at the study's target N and vc; otherwise the test refuses with
one line (``not comparable: ...``) and compares nothing.

Output: :func:`additivity_table` (the markdown section ``<!-- additivity -->`` of
``docs/reproduction.md``) and :func:`write_additivity` (``additivity.csv`` and
``additivity.json`` in the paper-point export). Run ``python -m forcetopo.reproduce.additivity
CONVERGENCE_DIR PAPER_POINT_DIR [--write]``.
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from .._atomic import write_text_atomically
from ..ensemble.layout import CONVERGENCE_JSON, REPRODUCTION_JSON
from ..errors import InputError
from .claims_json import jsonable
from .convergence_file import JAMMING_POINT, PEAK_RHO, _pm, read_convergence
from .verdicts import (AGREE, DISAGREE, NOT_YET, SIGNIFICANCE, fraction_verdict,
                       peak_position)

__all__ = ["AdditivityRow", "AdditivityResult", "point_quantities", "compare_to_model",
           "additivity_test", "additivity_pair", "additivity_table", "write_additivity",
           "NOT_COMPARABLE",
           "SECTION_START", "SECTION_END", "ADDITIVITY_FORMAT", "AGREE_AT_MOST",
           "DISAGREE_ABOVE", "MODEL_2D"]

#: The first words of a refusal.
NOT_COMPARABLE = "not comparable"

#: Markers of the section of a markdown file :func:`additivity_table` fills.
SECTION_START, SECTION_END = "<!-- additivity -->", "<!-- /additivity -->"

ADDITIVITY_FORMAT = "forcetopo-additivity"
ADDITIVITY_VERSION = "1.0"

#: Fraction of pulls beyond 2 at most which the model is additive (5 % by chance) ...
AGREE_AT_MOST = 0.10
#: ... and above which it is not.
DISAGREE_ABOVE = 0.25

#: The model of a system fitted on both axes (``fits[preset][q]["model"]``); a system run
#: against vc only is extrapolated at ``n_ref`` and is not at the paper's N.
MODEL_2D = "vc and 1/sqrt(N)"

#: The B0/Np minimum is looked for at ρ >= this, at F̄ = 1 (as the study does).
MINIMUM_FROM = 0.75


@dataclass(frozen=True)
class AdditivityRow:
    """One quantity of one system: measured at the paper's point against the prediction.

    Attributes
    ----------
    preset, quantity, label : str
    measured, measured_error : float
        From the paper-point export (its units: ρ, or B0/N, or B0/Np).
    predicted, predicted_error : float
        The study's ``at_paper`` and its bootstrap error.
    chi2_vc, chi2_n : float
        χ²/dof of the two fits (NaN: unknown).
    scale : float
        ``max(1, chi2_vc, chi2_n)``: the factor on the prediction's variance.
    difference, error, pull : float
        ``measured - predicted``, the combined (scaled) error, their ratio.
    verdict : str
        ``agree`` (|pull| <= 2), ``disagree``, ``not yet`` (NaN).
    """

    preset: str
    quantity: str
    label: str
    measured: float
    measured_error: float
    predicted: float
    predicted_error: float
    chi2_vc: float
    chi2_n: float
    scale: float
    difference: float
    error: float
    pull: float
    verdict: str


@dataclass
class AdditivityResult:
    """What :func:`additivity_test` found.

    Attributes
    ----------
    rows : list of AdditivityRow
    verdict : str
        Overall: ``agree``, ``disagree``, ``not yet``; ``not comparable`` when refused.
    refused : str
        The one-line refusal (empty when the exports are comparable).
    walls : dict
        ``{"convergence": ..., "paper_point": ...}`` wall models.
    target : dict
        The study's target ``{"n", "vc"}``; ``paper_point``: the export's ``{"n", "vc"}``.
    beyond, finite : int
        Pulls beyond 2 and finite pulls.
    """

    rows: list[AdditivityRow] = field(default_factory=list)
    verdict: str = NOT_YET
    refused: str = ""
    walls: dict[str, Any] = field(default_factory=dict)
    target: dict[str, Any] = field(default_factory=dict)
    paper_point: dict[str, Any] = field(default_factory=dict)
    beyond: int = 0
    finite: int = 0

    def to_dict(self) -> dict[str, Any]:
        return jsonable({"format": ADDITIVITY_FORMAT, "format_version": ADDITIVITY_VERSION,
                        "comparable": not self.refused, "refused": self.refused,
                        "verdict": self.verdict, "walls": self.walls, "target": self.target,
                        "paper_point": self.paper_point, "beyond_2": self.beyond,
                        "finite_pulls": self.finite,
                        "rule": {"pull": "(measured - predicted) / sqrt(e_m^2 + s e_p^2), "
                                 "s = max(1, chi2_vc, chi2_n)",
                                 "row": f"|pull| <= {SIGNIFICANCE:g}: agree",
                                 "overall": f"fraction beyond {SIGNIFICANCE:g} <= "
                                 f"{AGREE_AT_MOST:g}: agree, > {DISAGREE_ABOVE:g}: disagree"},
                        "rows": [asdict(r) for r in self.rows]})


def _f(x: Any) -> float:
    return math.nan if x is None else float(x)


# ----------------------------------------------------------------------------- the readings


def point_quantities(summary: Any, rho_c: Mapping[str, tuple]) -> dict[str, tuple[float, float]]:
    """The convergence study's quantities read from an ensemble summary: ``{quantity: (value,
    error)}`` for every key of :data:`forcetopo.reproduce.convergence_file.QUANTITIES`.

    The definitions are the study's (:func:`forcetopo.reproduce.convergence._quantities`), on
    the summary's ensemble means: ρ_c of B0 and Z (``rho_c[which] = (value, lo, hi)``, the
    68 % bootstrap interval; error half its width) and their difference (errors in
    quadrature); B0/N at the snapshot nearest ρ = 0.79 (within
    :data:`~forcetopo.reproduce.claims_context.RHO_TOLERANCE`) and the threshold nearest
    F̄ = 1.6; the largest B0/N over F̄ at ρ = 0.85; at F̄ = 1, over ρ >= 0.75, the ρ of the
    lowest B0/Np and its rise to the last snapshot. Errors: the s.e. of the mean (std /
    √count) where the study has its bootstrap over realizations; the ρ of the minimum carries
    half the extent of ρ where B0/Np is within its s.e. of the minimum (at least half the ρ
    spacing, :func:`~forcetopo.reproduce.verdicts.peak_position`).

    Parameters
    ----------
    summary : EnsembleSummary
        With ``b0_per_n`` and ``b0_per_np`` (means, std, count), ``rho_target``,
        ``thresholds``.
    rho_c : mapping
        ``{"b0": (v, lo, hi), "z": (v, lo, hi)}`` [packing fraction].
    """
    from .claims_context import RHO_TOLERANCE, key

    out: dict[str, tuple[float, float]] = {}
    for which in ("b0", "z"):
        v, lo, hi = (float(x) for x in rho_c.get(which, (math.nan,) * 3))
        out[f"rho_c_{which}"] = (v, 0.5 * (hi - lo) if math.isfinite(lo + hi) else math.nan)
    (vb, eb), (vz, ez) = out["rho_c_b0"], out["rho_c_z"]
    out["rho_c_offset"] = (vb - vz, math.hypot(eb, ez))
    grid = np.asarray(summary.rho_target, dtype=np.float64)
    thr = np.asarray(summary.thresholds, dtype=np.float64)
    per_n, se_n = key(summary, "b0_per_n")
    per_np, se_np = key(summary, "b0_per_np")
    out["b0_per_n_jamming"] = out["b0_per_n_peak"] = (math.nan, math.nan)
    out["b0_np_min_rho"] = out["b0_np_rise"] = (math.nan, math.nan)
    p = int(np.argmin(np.abs(grid - JAMMING_POINT[0])))
    if abs(grid[p] - JAMMING_POINT[0]) <= RHO_TOLERANCE:
        j = int(np.argmin(np.abs(thr - JAMMING_POINT[1])))
        out["b0_per_n_jamming"] = (float(per_n[p, j]), float(se_n[p, j]))
    p = int(np.argmin(np.abs(grid - PEAK_RHO)))
    if abs(grid[p] - PEAK_RHO) <= RHO_TOLERANCE and np.any(np.isfinite(per_n[p])):
        j = int(np.nanargmax(per_n[p]))
        out["b0_per_n_peak"] = (float(per_n[p, j]), float(se_n[p, j]))
    j = int(np.argmin(np.abs(thr - 1.0)))
    sel = (grid >= MINIMUM_FROM - 1e-9) & np.isfinite(per_np[:, j])
    if sel.sum() >= 3:
        x, y, s = grid[sel], per_np[sel, j], se_np[sel, j]
        s = np.where(np.isfinite(s), s, 0.0)
        k = int(np.argmin(y))
        out["b0_np_min_rho"] = peak_position(x, -y, s)
        out["b0_np_rise"] = (float(y[-1] - y[k]), float(math.hypot(s[-1], s[k])))
    return out


def compare_to_model(fits: Mapping[str, Mapping[str, Any]],
                     measured: Mapping[str, Mapping[str, tuple[float, float]]],
                     labels: Mapping[str, str] | None = None) -> AdditivityResult:
    """Each measured quantity against the model's ``at_paper``: the rows and the verdict.

    Parameters
    ----------
    fits : mapping
        ``convergence.json``'s ``fits``: ``fits[preset][quantity]`` with ``at_paper``,
        ``at_paper_error``, ``vc_chi2``, ``n_chi2`` and ``model``.
    measured : mapping
        ``measured[preset][quantity] = (value, error)`` at the paper's point
        (:func:`point_quantities`).
    labels : mapping, optional
        Quantity -> label for the table.

    Only the systems fitted on both axes (:data:`MODEL_2D`) and present on both sides are
    compared.
    """
    labels = labels or {}
    result = AdditivityResult()
    for preset, qs in fits.items():
        if preset not in measured:
            continue
        for q, fit in qs.items():
            if (fit or {}).get("model", MODEL_2D) != MODEL_2D or q not in measured[preset]:
                continue
            m, em = (float(x) for x in measured[preset][q])
            p, ep = _f(fit.get("at_paper")), _f(fit.get("at_paper_error"))
            cv, cn = _f(fit.get("vc_chi2")), _f(fit.get("n_chi2"))
            scale = max([1.0] + [c for c in (cv, cn) if math.isfinite(c)])
            em0 = em if math.isfinite(em) else 0.0
            ep0 = ep if math.isfinite(ep) else 0.0
            d = m - p
            err = math.sqrt(em0 ** 2 + scale * ep0 ** 2)
            pull = d / err if err > 0 else (0.0 if d == 0 else math.copysign(math.inf, d))
            if not math.isfinite(d):
                pull, verdict = math.nan, NOT_YET
            else:
                verdict = AGREE if abs(pull) <= SIGNIFICANCE else DISAGREE
            result.rows.append(AdditivityRow(preset, q, labels.get(q, q), m, em, p, ep, cv,
                                             cn, scale, d, err, pull, verdict))
    pulls = [r.pull for r in result.rows if not math.isnan(r.pull)]
    result.finite = len(pulls)
    result.beyond = sum(abs(x) > SIGNIFICANCE for x in pulls)
    result.verdict = (fraction_verdict(result.beyond / len(pulls), agree_at_most=AGREE_AT_MOST,
                                       disagree_above=DISAGREE_ABOVE) if pulls else NOT_YET)
    return result


def _wall_model(directory: Path) -> str | None:
    from .convergence_file import export_wall_rows

    return export_wall_rows(directory)


def additivity_test(convergence_dir: str | Path, paper_point_dir: str | Path) -> AdditivityResult:
    """The convergence study's prediction at the paper's point against the paper-point
    export (module docstring for the rule).

    Parameters
    ----------
    convergence_dir : str or Path
        A convergence export (``convergence.json`` and its points' summaries).
    paper_point_dir : str or Path
        A ``paper-point`` export (``systems/<preset>/summary.h5``, ``rho_c.csv``).

    Returns
    -------
    AdditivityResult
        ``refused`` (one line, no rows) when the exports are on different wall models, or
        the paper-point export is not at the study's target N and vc, or shares no system
        fitted on both axes.

    Raises
    ------
    InputError
        A directory without its export.
    """
    from ..figures.sources import load_sources
    from .convergence_file import QUANTITIES

    convergence_dir, paper_point_dir = Path(convergence_dir), Path(paper_point_dir)
    doc = read_convergence(convergence_dir)
    b = doc["budget"]
    target = {"n": int(b["target_n"]), "vc": float(b["target_vc"])}
    walls = {"convergence": _wall_model(convergence_dir),
             "paper_point": _wall_model(paper_point_dir)}
    if walls["paper_point"] is None:
        raise InputError(f"no summary.h5 under {str(paper_point_dir)!r}; give the paper-point "
                         "export (forcetopo reproduce --budget paper-point writes it)")
    base = AdditivityResult(walls=walls, target=target, verdict=NOT_COMPARABLE)
    if walls["convergence"] != walls["paper_point"]:
        base.refused = (f"{NOT_COMPARABLE}: different wall models (convergence: "
                        f"{walls['convergence']}, paper-point: {walls['paper_point']})")
        return base
    sources = load_sources([paper_point_dir])
    measured, at = {}, set()
    for preset, fits in doc["fits"].items():
        e = sources.system(preset)
        if e is None or not any((f or {}).get("model") == MODEL_2D for f in fits.values()):
            continue
        at.add((e.n, e.vc))
        if e.n == target["n"] and math.isclose(e.vc, target["vc"], rel_tol=1e-9):
            measured[preset] = point_quantities(e.summary, e.rho_c)
    if not measured:
        where = ", ".join(f"N = {n}, vc = {vc:g}" for n, vc in sorted(at)) or "no common system"
        base.refused = (f"{NOT_COMPARABLE}: the paper-point export is not at the study's "
                        f"N = {target['n']}, vc = {target['vc']:g} ({where})")
        return base
    result = compare_to_model(doc["fits"], measured, {k: v[0] for k, v in QUANTITIES.items()})
    result.walls, result.target = walls, target
    result.paper_point = {"n": target["n"], "vc": target["vc"], "systems": sorted(measured)}
    return result


def additivity_pair(directory: str | Path) -> tuple[Path, Path] | None:
    """``(convergence export, paper-point export)`` when ``directory`` is one of the two and
    the other lies next to it (``convergence/`` with ``convergence.json``, ``paper-point/``
    with summaries and a ``reproduction.json`` of that budget); None otherwise. Used by
    ``forcetopo reproduce --from-data``."""
    directory = Path(directory).resolve()
    if (directory / CONVERGENCE_JSON).is_file():
        other = directory.parent / "paper-point"
        return (directory, other) if _is_paper_point(other) else None
    if _is_paper_point(directory):
        other = directory.parent / "convergence"
        return (other, directory) if (other / CONVERGENCE_JSON).is_file() else None
    return None


def _is_paper_point(directory: Path) -> bool:
    path = directory / REPRODUCTION_JSON
    if not path.is_file():
        return False
    try:
        budget = json.loads(path.read_text(encoding="utf-8")).get("budget") or {}
    except ValueError:
        return False
    return isinstance(budget, dict) and budget.get("name") == "paper-point"


# ----------------------------------------------------------------------------- output


def _num(x: float, digits: int) -> str:
    return f"{x:.{digits}f}" if math.isfinite(x) else "n/a"


def additivity_table(result: AdditivityResult) -> str:
    """The result as markdown: one line when refused, else the table and the verdict."""
    if result.refused:
        return result.refused[0].upper() + result.refused[1:] + ".\n"
    t = result.target
    at = f" at N = {t['n']}, vc = {t['vc']:g}" if t else ""
    lines = [f"| system | quantity | measured{at} | predicted "
             "(additive model) | χ²/dof (vc, N fit) | measured − predicted | error | pull | "
             "additive |", "|---|---|---|---|---|---|---|---|---|"]
    for r in result.rows:
        digits = 3 if r.quantity == "b0_np_min_rho" else 4
        chi = f"{_num(r.chi2_vc, 2)}, {_num(r.chi2_n, 2)}"
        if r.scale > 1:
            chi += f" (error × {math.sqrt(r.scale):.2f})"
        lines.append(f"| {r.preset} | {r.label} | {_pm(r.measured, r.measured_error, digits)} "
                     f"| {_pm(r.predicted, r.predicted_error, digits)} | {chi} | "
                     f"{_num(r.difference, digits)} | {_num(r.error, digits)} | "
                     f"{_num(r.pull, 1)} | {r.verdict} |")
    lines += ["", f"**{result.verdict}**: {result.beyond} of {result.finite} pulls beyond "
              f"{SIGNIFICANCE:g} (at most {100 * AGREE_AT_MOST:.0f} %: additive within "
              f"errors; above {100 * DISAGREE_ABOVE:.0f} %: not additive)."]
    return "\n".join(lines) + "\n"


CSV_COLUMNS = ("preset", "quantity", "measured", "measured_error", "predicted",
               "predicted_error", "chi2_vc", "chi2_n", "scale", "difference", "error", "pull",
               "verdict")


def write_additivity(result: AdditivityResult, directory: str | Path) -> list[Path]:
    """Write ``additivity.csv`` (one row per quantity; only the header when refused) and
    ``additivity.json`` (everything, the refusal included) into ``directory``, atomically."""
    directory = Path(directory)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for r in result.rows:
        row = asdict(r)
        w.writerow(["" if isinstance(row[c], float) and not math.isfinite(row[c]) else
                    (f"{row[c]:.10g}" if isinstance(row[c], float) else row[c])
                    for c in CSV_COLUMNS])
    return [write_text_atomically(directory / "additivity.csv", buf.getvalue()),
            write_text_atomically(directory / "additivity.json",
                                  json.dumps(result.to_dict(), indent=1, ensure_ascii=False,
                                             allow_nan=False) + "\n")]


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m forcetopo.reproduce.additivity CONVERGENCE_DIR PAPER_POINT_DIR [--write]``."""
    import argparse
    import sys

    p = argparse.ArgumentParser(prog="python -m forcetopo.reproduce.additivity",
                                description="The convergence model's prediction at the "
                                "paper's N and vc against the paper-point export.")
    p.add_argument("convergence", help="the convergence export (data/reproduction/convergence)")
    p.add_argument("paper_point", help="the paper-point export (data/reproduction/paper-point)")
    p.add_argument("--write", action="store_true",
                   help="also write additivity.csv and additivity.json into PAPER_POINT")
    args = p.parse_args(argv)
    try:
        result = additivity_test(args.convergence, args.paper_point)
        if args.write:
            write_additivity(result, args.paper_point)
    except InputError as exc:
        print(f"Error: {exc}", file=sys.stderr)
        return 2
    sys.stdout.write(additivity_table(result))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
