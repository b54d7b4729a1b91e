"""Figure 6: the two monodisperse systems at ρ = 0.90, their contact numbers, and g(r).

a), b) Force snapshots of realization 0 of mono-static and mono-kinetic at the snapshot nearest
ρ = 0.90: every disk drawn as a circle of its radius [d_ave], filled by F̄ = F/<F> on one colour
scale for both panels. c) The contact number Z against ρ for static friction (thin black) and
kinetic friction only (thick red), monodisperse solid, polydisperse (rp = 0.2) dashed when
present; error bars ±1 standard deviation over the realizations (s.e. = std/sqrt(count)).
d) The radial distribution function g(r) at ρ nearest 0.90 for the four systems, r in d_ave;
the dotted verticals mark the neighbour distances of a hexagonal (triangular) packing of
touching unit disks, r = 1, √3, 2, where a crystallized monodisperse system has its peaks
(slightly below, where the disks overlap).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from . import _style
from .sources import FigureSources, MissingData, nearest_snapshot

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["figure_6", "HEXAGONAL_PEAKS", "FIG6_SYSTEMS"]

#: Neighbour distances of a triangular lattice of touching disks of diameter 1 [d_ave]:
#: first, second and third shell.
HEXAGONAL_PEAKS = (1.0, math.sqrt(3.0), 2.0)
#: Systems of panel d), in legend order.
FIG6_SYSTEMS = ("poly-kinetic", "poly-static", "mono-static", "mono-kinetic")

#: Line style of Z(ρ) in c), as in the paper: static thin black, kinetic thick red;
#: monodisperse solid, polydisperse dashed.
_Z_STYLE = {
    "mono-static": dict(color="black", linewidth=1.0, linestyle="-"),
    "mono-kinetic": dict(color="tab:red", linewidth=2.2, linestyle="-"),
    "poly-static": dict(color="black", linewidth=1.0, linestyle="--"),
    "poly-kinetic": dict(color="tab:red", linewidth=2.2, linestyle="--"),
}
_PEAK_NAMES = ("1", r"$\sqrt{3}$", "2")


def _snapshot(entry, rho: float):
    if entry.snapshots is None:
        raise MissingData(f"fig6: the {entry.label} ensemble ({entry.path}) has no run file "
                          "with snapshots (r0000.h5 or snapshots.h5)")
    return nearest_snapshot(entry.snapshots, rho)[1]


def figure_6(sources: FigureSources, *, rho: float = 0.90, r_max: float = 4.0) -> Figure:
    """The paper's Fig. 6: monodisperse snapshots at ρ ≈ 0.90, Z(ρ), and g(r) at ρ ≈ 0.90.

    Parameters
    ----------
    sources : FigureSources
        Needs mono-static and mono-kinetic (with a run file for the snapshots); poly-static
        and poly-kinetic are added to c) and d) when present.
    rho : float
        Packing fraction of the snapshots a), b) and of g(r) in d) (the nearest snapshot and
        the nearest target ρ of each summary are used; their ρ are in the titles / legend).
    r_max : float
        Largest r shown in d) [d_ave].

    Returns
    -------
    matplotlib.figure.Figure
        2 x 2 panels. In d) the g(r) lines are labelled by system, the peak marks have
        ``gid="hexagonal-peak"``.

    Raises
    ------
    MissingData
        mono-static or mono-kinetic absent, without snapshots, or a summary without ``z`` or
        ``gr``.
    """
    import matplotlib

    from .fig1 import draw_force_snapshot, force_values

    mono = [sources.require(preset, "fig6") for preset in ("mono-static", "mono-kinetic")]
    for entry in mono:
        _style.require_keys(entry, ["z", "gr"], "fig6")
    snapshots = [_snapshot(entry, rho) for entry in mono]
    others = {p: sources.system(p) for p in ("poly-static", "poly-kinetic")}
    others = {p: e for p, e in others.items() if e is not None}
    for entry in others.values():
        _style.require_keys(entry, ["z", "gr"], "fig6")
    by_preset = {**others, "mono-static": mono[0], "mono-kinetic": mono[1]}

    fig, axes = _style.new_figure(2, 2, width=10.0, height=8.6)
    values = np.concatenate([force_values(s) for s in snapshots])
    top = float(np.percentile(values, 99.5)) if values.size else 1.0
    norm = matplotlib.colors.Normalize(0.0, top if top > 0 else 1.0)
    for ax, letter, entry, snap in zip(axes[0], "ab", mono, snapshots):
        disks = draw_force_snapshot(ax, snap, norm=norm)
        _style.panel_label(ax, letter, fr"{entry.description}, $\rho$ = {snap.rho:.3f}")
    fig.colorbar(disks, ax=list(axes[0]), label=_style.FBAR + " (one scale for a, b)",
                 extend="max", shrink=0.9)

    ax_c = axes[1, 0]
    for preset in ("mono-static", "mono-kinetic", "poly-static", "poly-kinetic"):
        entry = by_preset.get(preset)
        if entry is None:
            continue
        s = entry.summary
        rhos = np.asarray(s.rho_target, dtype=float)
        every = max(1, rhos.size // 15)
        ax_c.errorbar(rhos, np.asarray(s.mean["z"], dtype=float),
                      yerr=np.asarray(s.std["z"], dtype=float), errorevery=every,
                      capsize=1.5, elinewidth=0.7, label=entry.description, **_Z_STYLE[preset])
    ax_c.set_xlabel(_style.RHO)
    ax_c.set_ylabel(_style.Z)
    ax_c.legend(fontsize="x-small")
    _style.panel_label(ax_c, "c", "contact number, static vs kinetic friction")

    ax_d = axes[1, 1]
    drawn_rhos: list[float] = []
    for preset in FIG6_SYSTEMS:
        entry = by_preset.get(preset)
        if entry is None:
            continue
        s = entry.summary
        edges = np.asarray(s.r_bins, dtype=float)
        centres = 0.5 * (edges[1:] + edges[:-1])
        p = _style.nearest_index(s.rho_target, rho)
        drawn_rhos.append(float(s.rho_target[p]))
        ax_d.plot(centres, np.asarray(s.mean["gr"], dtype=float)[p],
                  color=_style.SYSTEM_COLORS.get(preset),
                  linewidth=1.8 if preset == "mono-kinetic" else 1.0, label=entry.description)
    transform = matplotlib.transforms.blended_transform_factory(ax_d.transData, ax_d.transAxes)
    for r, name in zip(HEXAGONAL_PEAKS, _PEAK_NAMES):
        ax_d.axvline(r, color="0.4", linestyle=":", linewidth=1.0, gid="hexagonal-peak")
        ax_d.text(r, 0.98, f" {name}", transform=transform, va="top", ha="left",
                  fontsize="x-small", color="0.3")
    ax_d.axhline(1.0, color="0.7", linewidth=0.6)
    ax_d.set_xlim(0.0, r_max)
    ax_d.set_xlabel(_style.R_DAVE)
    ax_d.set_ylabel(r"$g(r)$")
    ax_d.legend(fontsize="x-small", loc="center right",
                title=r"dotted: hexagonal $r$ = 1, $\sqrt{3}$, 2", title_fontsize="x-small")
    shown = ", ".join(f"{r:.3f}" for r in dict.fromkeys(drawn_rhos))
    _style.panel_label(ax_d, "d", fr"radial distribution function at $\rho$ = {shown}")
    fig.suptitle(f"a), b) realization 0; c) {_style.std_note(mono[0].summary)}",
                 fontsize="small")
    return fig
