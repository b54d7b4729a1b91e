"""Figure 2: B0/N over the force threshold F̄ and the packing fraction ρ, for one system.

a) B0/N over (F̄, ρ) as filled contours; b) the same as labelled isolines; c) B0/N against ρ
at selected F̄, with the contact number Z(ρ) on a twin axis; d) B0/N against F̄ at selected ρ.
Values are ensemble means; bands are ±1 standard deviation over the realizations (the
standard error of the mean is std/sqrt(count)).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

import numpy as np

from .. import defaults
from . import _style
from .sources import FigureSources, MissingData

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["figure_2", "FIG2_FBARS", "FIG2_RHOS"]

#: Default F̄ of panel c).
FIG2_FBARS = (0.0, 0.5, 1.0, 1.4, 2.0)
#: Default ρ of panel d).
FIG2_RHOS = (0.65, 0.75, 0.80, 0.85, 0.90)


def figure_2(sources: FigureSources, *, preset: str = defaults.FIGURE_SYSTEM,
             fbars: Sequence[float] = FIG2_FBARS, rhos: Sequence[float] = FIG2_RHOS,
             fbar_max: float | None = 3.0) -> Figure:
    """The paper's Fig. 2 for one system.

    Parameters
    ----------
    sources : FigureSources
    preset : str
        The system (default poly-kinetic: kt = 0, rp = 0.2, as in the paper).
    fbars : sequence of float
        Thresholds F̄ of the curves in c) (the nearest thresholds of the ensemble's grid).
    rhos : sequence of float
        Packing fractions of the curves in d) (the nearest target ρ of the grid).
    fbar_max : float or None
        Largest F̄ shown in a), b) and d); None for the whole threshold grid.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    MissingData
        No ensemble of ``preset``, or its summary lacks ``b0_per_n`` or ``z`` (or has no
        finite value of ``b0_per_n``).
    """
    import matplotlib

    entry = sources.require(preset, "fig2")
    _style.require_keys(entry, ["b0_per_n", "z"], "fig2")
    s = entry.summary
    thr = np.asarray(s.thresholds, dtype=float)
    rho = np.asarray(s.rho_target, dtype=float)
    keep = thr <= fbar_max + 1e-12 if fbar_max is not None else np.ones(thr.size, bool)
    mean = np.asarray(s.mean["b0_per_n"], dtype=float)
    std = np.asarray(s.std["b0_per_n"], dtype=float)
    surface = np.ma.masked_invalid(mean[:, keep])
    if not surface.count():
        raise MissingData(f"fig2: the {entry.label} summary ({entry.path}) has no finite B0/N")

    fig, axes = _style.new_figure(2, 2, width=10.0, height=7.6)
    (ax_a, ax_b), (ax_c, ax_d) = axes
    vmax = float(np.nanmax(surface)) if surface.count() else 1.0
    levels = _style.contour_levels(vmax)
    filled = ax_a.contourf(thr[keep], rho, surface, levels=levels, cmap="viridis")
    fig.colorbar(filled, ax=ax_a, label=_style.B0_N)
    _style.map_panel(ax_a, "a", "contour plot")

    iso = ax_b.contour(thr[keep], rho, surface, levels=levels[2::2], cmap="viridis",
                       linewidths=1.0)
    ax_b.clabel(iso, iso.levels[::2], fontsize="x-small", fmt="%g")
    _style.map_panel(ax_b, "b", r"isolines of $B_0/N$")

    colors = _style.rho_colors(list(fbars), "plasma")
    for f, color in zip(fbars, colors):
        k = _style.nearest_index(thr, f)
        _style.plot_band(ax_c, rho, mean[:, k], std[:, k], color=color,
                         label=fr"$\bar F$ = {thr[k]:g}")
    ax_c.set_xlabel(_style.RHO)
    ax_c.set_ylabel(_style.B0_N)
    twin = ax_c.twinx()
    _style.plot_band(twin, rho, s.mean["z"], s.std["z"], color="black", linestyle="--",
                     label="Z")
    twin.set_ylabel(_style.Z)
    handles, labels = ax_c.get_legend_handles_labels()
    h2, l2 = twin.get_legend_handles_labels()
    ax_c.legend(handles + h2, labels + l2, fontsize="x-small", loc="upper left")
    _style.panel_label(ax_c, "c", r"$B_0/N$ at fixed $\bar F$, and $Z$")

    colors = _style.rho_colors(list(rhos))
    for r, color in zip(rhos, colors):
        p = _style.nearest_index(rho, r)
        _style.plot_band(ax_d, thr[keep], mean[p, keep], std[p, keep], color=color,
                         label=fr"$\rho$ = {rho[p]:.3f}")
    ax_d.set_xlabel(_style.FBAR)
    ax_d.set_ylabel(_style.B0_N)
    ax_d.legend(fontsize="x-small")
    _style.panel_label(ax_d, "d", r"$B_0/N$ at fixed $\rho$")
    for ax in (ax_c, ax_d):
        ax.yaxis.set_major_locator(matplotlib.ticker.MaxNLocator(6))
    fig.suptitle(f"{entry.description}; {_style.std_note(s)}", fontsize="small")
    return fig
