"""Figure 3: force distribution, cluster sizes, percolation, Np and B0/Np for one system.

a) P(F̄, ρ), the probability density of F̄ = F/<F> over the force-bin centres, as a colour
map; b) the mean cluster size [disks] over (F̄, ρ) with labelled isolines and the percolation
threshold F̄(ρ) (thick line: the F̄ below which more than half of the realizations have a
spanning cluster); c) Np, the number of disks with F̄ above the threshold, against ρ for a range
of F̄; d) B0/Np against ρ for the same F̄. Bands are ±1 standard deviation over the
realizations (s.e. = std/sqrt(count)).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

import numpy as np

from .. import defaults
from . import _style
from .sources import FigureSources, MissingData

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["figure_3", "FIG3_FBARS"]

#: Default F̄ of panels c) and d).
FIG3_FBARS = (0.2, 0.5, 1.0, 1.5, 2.0, 3.0)


def figure_3(sources: FigureSources, *, preset: str = defaults.FIGURE_SYSTEM,
             fbars: Sequence[float] = FIG3_FBARS, fbar_max: float | None = 3.0) -> Figure:
    """The paper's Fig. 3 for one system.

    Parameters
    ----------
    sources : FigureSources
    preset : str
        The system (default poly-kinetic, as in the paper).
    fbars : sequence of float
        Thresholds F̄ of the curves in c) and d) (nearest grid thresholds; the arrow points
        to increasing F̄).
    fbar_max : float or None
        Largest F̄ shown in a) and b); None for the whole grid.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    MissingData
        No ensemble of ``preset``, or its summary lacks ``pdf``, ``mean_cluster_size``,
        ``np`` or ``b0_per_np``.
    """
    import matplotlib

    entry = sources.require(preset, "fig3")
    _style.require_keys(entry, ["pdf", "mean_cluster_size", "np", "b0_per_np"], "fig3")
    s = entry.summary
    rho = np.asarray(s.rho_target, dtype=float)
    thr = np.asarray(s.thresholds, dtype=float)
    edges = np.asarray(s.force_bins, dtype=float)
    centres = 0.5 * (edges[1:] + edges[:-1])
    limit = np.inf if fbar_max is None else float(fbar_max) + 1e-12

    fig, axes = _style.new_figure(2, 2, width=10.0, height=7.6)
    (ax_a, ax_b), (ax_c, ax_d) = axes

    bins = centres <= limit
    for key in ("pdf", "mean_cluster_size"):
        if not np.isfinite(np.asarray(s.mean[key], dtype=float)).any():
            raise MissingData(f"fig3: the {entry.label} summary ({entry.path}) has no finite "
                              f"{key}")
    pdf = np.ma.masked_invalid(np.asarray(s.mean["pdf"], dtype=float)[:, bins])
    top = float(np.percentile(pdf.compressed(), 99)) if pdf.count() else 1.0
    mesh = ax_a.pcolormesh(centres[bins], rho, pdf, shading="nearest", cmap="viridis",
                           vmin=0.0, vmax=top if top > 0 else 1.0)
    fig.colorbar(mesh, ax=ax_a, label=_style.PDF, extend="max")
    _style.map_panel(ax_a, "a", r"$P(\bar F, \rho)$")

    keep = thr <= limit
    size = np.asarray(s.mean["mean_cluster_size"], dtype=float)[:, keep]
    size = np.ma.masked_invalid(np.where(size > 0, size, np.nan))
    n = max(int(entry.n), 2)
    levels = np.geomspace(1.0, n, 13)
    norm = matplotlib.colors.LogNorm(1.0, n)
    filled = ax_b.contourf(thr[keep], rho, np.ma.clip(size, 1.0, n), levels=levels,
                           norm=norm, cmap="magma_r")
    iso_levels = [v for v in (2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000)
                  if v < n]
    if iso_levels and size.count():
        iso = ax_b.contour(thr[keep], rho, size, levels=iso_levels, colors="0.3",
                           linewidths=0.6)
        ax_b.clabel(iso, fontsize="x-small", fmt="%g")
    fig.colorbar(filled, ax=ax_b, label=_style.CLUSTER, ticks=[1, 10, 100, 1000, 10000][
        :int(np.log10(n)) + 1])
    threshold_line = np.asarray(s.percolation_threshold, dtype=float)
    # markers too: a ρ whose neighbours do not percolate (NaN) is a lone point, which a line
    # alone does not draw (the machine run's poly-kinetic at ρ = 0.76)
    ax_b.plot(threshold_line, rho, color="tab:cyan", linewidth=2.5, marker="o", markersize=3,
              label="percolation threshold")
    ax_b.set_xlim(thr[keep][0], thr[keep][-1])
    ax_b.legend(fontsize="x-small", loc="lower right")
    _style.map_panel(ax_b, "b", "mean cluster size")

    colors = _style.rho_colors(list(fbars), "plasma")
    markers = "os^vD<>px*"
    for j, (f, color) in enumerate(zip(fbars, colors)):
        k = _style.nearest_index(thr, f)
        every = max(1, rho.size // 10)
        for ax, key in ((ax_c, "np"), (ax_d, "b0_per_np")):
            _style.plot_band(ax, rho, s.mean[key][:, k], s.std[key][:, k], color=color,
                             marker=markers[j % len(markers)], markevery=every,
                             markersize=3.5, label=fr"$\bar F$ = {thr[k]:g}")
    ax_c.set_ylabel(_style.NP)
    ax_d.set_ylabel(_style.B0_NP)
    for ax, letter, title in ((ax_c, "c", r"$N_p$"), (ax_d, "d", r"$B_0/N_p$")):
        ax.set_xlabel(_style.RHO)
        _style.panel_label(ax, letter, title)
        ax.legend(fontsize="x-small", title=r"$\bar F$ increases ↓", title_fontsize="x-small")
    fig.suptitle(f"{entry.description}; {_style.std_note(s)}", fontsize="small")
    return fig
