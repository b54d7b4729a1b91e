"""The ρ_c study: ρ_c against the friction coefficient μ and against the polydispersity rp.

ρ_c is the inflection point of B0(ρ; F̄m(ρ)) (the mean B0 at the threshold maximizing it) and
of the mean contact number Z(ρ) (``forcetopo.measures.inflection_point``; docs/measures.md). The
paper (Kondic et al. 2012) finds both at the same ρ_c, decreasing in μ and rp, with
0.79 ≤ ρ_c ≤ 0.83 across μ (rp = 0.2) and 0.785 ≤ ρ_c ≤ 0.81 across rp (μ = 0.5); those ranges
are shaded. a) the μ sweep, b) the rp sweep (poly-static; each includes the base system
μ = 0.5, rp = 0.2), sharing the ρ_c axis; with one sweep only, its panel alone. Error bars are the 68 % bootstrap intervals over the
realizations where known (``rho_c.csv`` of an exported reproduction); points where ρ_c was not
determined (NaN) are left out and counted in each panel's note.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from . import _style
from .sources import FigureSources, MissingData

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["figure_rho_c", "sweep_points", "PAPER_RHO_C_RANGES", "RHO_C_METHODS"]

#: The paper's ρ_c ranges: across μ at rp = 0.2, and across rp at μ = 0.5 (dimensionless).
PAPER_RHO_C_RANGES = {"mu": (0.79, 0.83), "rp": (0.785, 0.81)}
#: ρ_c estimates drawn: key of ``EnsembleEntry.rho_c`` -> (legend label, marker style).
RHO_C_METHODS = {
    "b0": (r"inflection of $B_0(\rho;\ \bar F_m)$",
           dict(marker="o", color="tab:blue", linestyle="-")),
    "z": (r"inflection of $Z(\rho)$",
          dict(marker="s", color="tab:red", linestyle="--", markerfacecolor="none")),
}
_AXIS = {"mu": r"friction coefficient $\mu$", "rp": r"polydispersity $r_p$"}
_OTHER = {"mu": "rp", "rp": "mu"}
_NAME = {"mu": r"$\mu$", "rp": r"$r_p$"}
_SHORT = {"b0": "B0", "z": "Z"}


def sweep_points(entries, key: str, method: str):
    """ρ_c of one estimate over a sweep, NaN values dropped.

    Parameters
    ----------
    entries : list of EnsembleEntry
        The sweep (:meth:`FigureSources.sweep`).
    key : str
        The swept parameter ("mu" or "rp").
    method : str
        "b0" or "z" (a key of ``EnsembleEntry.rho_c``).

    Returns
    -------
    x : (K,) ndarray of float64
        Swept values with a finite ρ_c (dimensionless).
    value, lo, hi : (K,) ndarray of float64
        ρ_c and its 68 % interval (NaN bounds where unknown).
    omitted : int
        Members whose ρ_c is NaN.
    """
    rows = []
    for entry in entries:
        value, lo, hi = (tuple(entry.rho_c.get(method, ())) + (math.nan,) * 3)[:3]
        rows.append((entry.sweep_value(key), float(value), float(lo), float(hi)))
    data = np.array(rows, dtype=float).reshape(-1, 4)
    finite = np.isfinite(data[:, 1])
    data = data[finite]
    return data[:, 0], data[:, 1], data[:, 2], data[:, 3], int((~finite).sum())


def _panel(ax, entries, key: str) -> str:
    """Draw one sweep on ``ax``; return the text naming the fixed parameter."""
    notes = []
    for method, (label, style) in RHO_C_METHODS.items():
        x, value, lo, hi, omitted = sweep_points(entries, key, method)
        ax.plot(x, value, label=label, gid=f"rho_c-{method}", markersize=6, linewidth=1.0,
                **style)
        bounded = np.isfinite(lo) & np.isfinite(hi)
        if bounded.any():
            err = np.vstack([value[bounded] - lo[bounded], hi[bounded] - value[bounded]])
            ax.errorbar(x[bounded], value[bounded], yerr=np.clip(err, 0.0, None), fmt="none",
                        ecolor=style["color"], capsize=3, elinewidth=1.0)
        notes.append(f"{_SHORT[method]} {omitted} of {len(entries)}")
    lo_paper, hi_paper = PAPER_RHO_C_RANGES[key]
    other = _OTHER[key]
    fixed = sorted({f"{e.sweep_value(other):g}" for e in entries})
    ax.axhspan(lo_paper, hi_paper, color="0.85", zorder=0,
               label=f"paper: {lo_paper:g}–{hi_paper:g}")
    ax.text(0.02, 0.02, "not determined (NaN, not drawn): " + ", ".join(notes),
            transform=ax.transAxes, fontsize="x-small", va="bottom", gid="rho_c-note")
    ax.set_xlabel(_AXIS[key])
    ax.set_xticks(sorted({e.sweep_value(key) for e in entries}))
    ax.legend(fontsize="x-small", loc="upper right")
    return f"{_NAME[other]} = {', '.join(fixed)}"


def figure_rho_c(sources: FigureSources) -> Figure:
    """ρ_c against μ and against rp, from the B0 and the Z inflection, on one figure.

    Parameters
    ----------
    sources : FigureSources
        The μ sweep and/or the rp sweep (:meth:`FigureSources.sweep`; the base
        poly-static system is added to each when present).

    Returns
    -------
    matplotlib.figure.Figure
        One panel per sweep present (μ, then rp), sharing the ρ_c axis; in each, the lines
        with ``gid`` ``"rho_c-b0"`` and ``"rho_c-z"`` hold the finite ρ_c at their swept
        values.

    Raises
    ------
    MissingData
        Neither a μ nor an rp sweep.
    """
    sweeps = {key: sources.sweep(key) for key in ("mu", "rp")}
    sweeps = {key: entries for key, entries in sweeps.items() if entries}
    if not sweeps:
        raise MissingData("rho_c: no mu sweep and no rp sweep (run forcetopo ensemble "
                          "--sweep mu=... or forcetopo reproduce)")

    fig, axes = _style.new_figure(1, len(sweeps), width=4.5 * len(sweeps), height=3.8,
                                  sharey=True)
    for ax, letter, key in zip(axes[0], "ab", sweeps):
        fixed = _panel(ax, sweeps[key], key)
        _style.panel_label(ax, letter, fr"$\rho_c$ against {_NAME[key]} ({fixed})")
    axes[0, 0].set_ylabel(r"$\rho_c$ (packing fraction)")
    realizations = sorted({len(getattr(e.summary, "indices", ())) for key in sweeps
                           for e in sweeps[key]})
    sep = "; " if len(sweeps) > 1 else "\n"        # one panel: too narrow for one line
    fig.suptitle(f"poly-static sweeps{sep}error bars: 68 % bootstrap interval where known; "
                 f"realizations per value: {', '.join(map(str, realizations))}",
                 fontsize="small")
    return fig
