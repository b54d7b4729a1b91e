"""Figure 4: B0/N over (F̄, ρ) for the three other systems, and the cross-sections at F̄m.

a) poly-static (rp = 0.2, static friction), b) mono-static (rp = 0, static friction),
c) mono-kinetic (rp = 0, kinetic friction only): B0/N over the force threshold F̄ and the
packing fraction ρ as filled contours on one colour scale (the same levels in each); d) the
cross-sections B0(ρ; F̄m(ρ))/N, where F̄m(ρ) is the threshold maximizing the mean B0 at each ρ
(``summary.fm``, ``summary.b0_at_fm``), for the four systems on one axis (poly-kinetic, the
paper's Fig. 2 system, when present). Values are ensemble means; the bands in d) are ±1
standard deviation over the realizations of B0/N at F̄m (s.e. = std/sqrt(count)).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from . import _style
from .sources import FigureSources, MissingData

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["figure_4", "FIG4_MAP_SYSTEMS", "FIG4_SYSTEMS"]

#: Systems of the maps a)–c), in panel order.
FIG4_MAP_SYSTEMS = ("poly-static", "mono-static", "mono-kinetic")
#: Systems of the cross-sections d): the three above and poly-kinetic (optional).
FIG4_SYSTEMS = ("poly-kinetic",) + FIG4_MAP_SYSTEMS


def _b0_at_fm_std(summary) -> np.ndarray:
    """Realization std of B0/N at F̄m(ρ) [dimensionless] (NaN where unknown)."""
    std = np.asarray(summary.std["b0_per_n"], dtype=float)
    thr = np.asarray(summary.thresholds, dtype=float)
    fm = np.asarray(summary.fm, dtype=float)
    out = np.full(fm.shape, np.nan)
    for p, f in enumerate(fm):
        if np.isfinite(f):
            out[p] = std[p, _style.nearest_index(thr, f)]
    return out


def figure_4(sources: FigureSources, *, fbar_max: float | None = 3.0) -> Figure:
    """The paper's Fig. 4: B0/N of poly-static, mono-static and mono-kinetic, and B0/N at F̄m.

    Parameters
    ----------
    sources : FigureSources
        Needs the poly-static, mono-static and mono-kinetic ensembles; poly-kinetic is added
        to d) when present.
    fbar_max : float or None
        Largest F̄ shown in the maps a)–c); None for the whole threshold grid.

    Returns
    -------
    matplotlib.figure.Figure
        2 x 2 panels; the lines of d) are ``b0_at_fm / N`` of each system (labelled by
        :attr:`EnsembleEntry.description`).

    Raises
    ------
    MissingData
        One of the three map systems is absent, or a summary lacks ``b0_per_n`` (or has no
        finite value of it).
    """
    entries = [sources.require(preset, "fig4") for preset in FIG4_MAP_SYSTEMS]
    extra = sources.system("poly-kinetic")
    for entry in entries + ([extra] if extra is not None else []):
        _style.require_keys(entry, ["b0_per_n"], "fig4")

    surfaces = []
    for entry in entries:
        s = entry.summary
        thr = np.asarray(s.thresholds, dtype=float)
        keep = thr <= fbar_max + 1e-12 if fbar_max is not None else np.ones(thr.size, bool)
        surface = np.ma.masked_invalid(np.asarray(s.mean["b0_per_n"], dtype=float)[:, keep])
        if not surface.count():
            raise MissingData(f"fig4: the {entry.label} summary ({entry.path}) has no finite "
                              "B0/N")
        surfaces.append((thr[keep], np.asarray(s.rho_target, dtype=float), surface))
    vmax = max(float(z.max()) for _, _, z in surfaces)
    levels = _style.contour_levels(vmax)

    fig, axes = _style.new_figure(2, 2, width=10.0, height=7.6)
    map_axes = [axes[0, 0], axes[0, 1], axes[1, 0]]
    for ax, letter, entry, (thr, rho, surface) in zip(map_axes, "abc", entries, surfaces):
        filled = ax.contourf(thr, rho, surface, levels=levels, cmap="viridis")
        # the same levels in every panel: one colour scale, repeated for readability
        fig.colorbar(filled, ax=ax, label=_style.B0_N)
        _style.map_panel(ax, letter, entry.description)

    ax_d = axes[1, 1]
    for entry in ([extra] if extra is not None else []) + entries:
        s = entry.summary
        n = max(int(entry.n), 1)
        _style.plot_band(ax_d, np.asarray(s.rho_target, dtype=float),
                         np.asarray(s.b0_at_fm, dtype=float) / n, _b0_at_fm_std(s),
                         color=_style.SYSTEM_COLORS.get(entry.preset), label=entry.description)
    ax_d.set_xlabel(_style.RHO)
    ax_d.set_ylabel(r"$B_0(\rho;\ \bar F_m(\rho))/N$")
    ax_d.legend(fontsize="x-small")
    _style.panel_label(ax_d, "d", r"cross-sections at $\bar F_m(\rho)$ (max. of $B_0$)")
    fig.suptitle("a)–c) one colour scale; d) " + _style.std_note(entries[0].summary),
                 fontsize="small")
    return fig
