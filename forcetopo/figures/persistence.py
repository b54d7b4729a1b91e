"""Persistence figures: diagrams of snapshots, the rate of change and total persistence.

- ``pd_diagrams``: PD0 and PD1 of the interaction complex at the packing fractions of Fig. 1
  (realization 0 of one system), one colour per ρ.
- ``pd_complexes``: the digital (force image) against the interaction (contact network)
  diagrams of one snapshot, PD0 and PD1.
- ``pd_rate``: the distance (W1) between consecutive snapshots' diagrams against ρ for the four
  systems, PD0 and PD1 of both complexes: the rate at which the network changes
  (Kramár et al., PRE 90, 052203 (2014)).
- ``pd_total``: total persistence against ρ for the four systems, PD0 and PD1 of both complexes.

Diagrams follow ``docs/homology.md``: superlevel filtrations, points ``(birth, death)`` with
``birth > death``, classes that never die drawn at death 0. Values are ensemble means; bands
±1 standard deviation over the realizations.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

import numpy as np

from . import _style
from .sources import FigureSources, MissingData, nearest_snapshot

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["figure_pd_diagrams", "figure_pd_complexes", "figure_pd_rate", "figure_pd_total",
           "PD_SYSTEMS", "PD_RHOS"]

#: Systems of the ρ figures, in legend order.
PD_SYSTEMS = ("poly-kinetic", "poly-static", "mono-kinetic", "mono-static")

#: Packing fractions of the diagrams (those of Fig. 1).
PD_RHOS = (0.62, 0.75, 0.85, 0.90)

_PANELS = (("digital", "pd0", "force image, PD0"), ("digital", "pd1", "force image, PD1"),
           ("interaction", "pd0", "contact network, PD0"),
           ("interaction", "pd1", "contact network, PD1"))


def _snapshots(sources: FigureSources, preset: str, rhos: Sequence[float], figure: str):
    entry = sources.require(preset, figure)
    if entry.snapshots is None:
        raise MissingData(f"{figure}: no snapshots for {preset} in {entry.path} (neither "
                          "rNNNN.h5 nor snapshots.h5)")
    return entry, [nearest_snapshot(entry.snapshots, rho)[1] for rho in rhos]


def _resolution(entry) -> float:
    return float(entry.summary.parameters.get("resolution") or 10.0)


def _diagram_axes(ax, top: float, which: str) -> None:
    ax.plot([0, top], [0, top], color="0.6", linewidth=0.8)
    ax.set_xlim(-0.03 * top, top)  # classes dying at 0 sit on the left edge: keep them visible
    ax.set_ylim(0, top)
    ax.set_aspect("equal")
    ax.set_xlabel(f"death ({which})")
    ax.set_ylabel(f"birth ({which})")


def _top(diagrams) -> float:
    births = np.concatenate([d[:, 0] for d in diagrams if d.size] or [np.ones(1)])
    return 1.05 * float(np.max(births))


def figure_pd_diagrams(sources: FigureSources, *, preset: str = "poly-kinetic",
                       rhos: Sequence[float] = PD_RHOS) -> Figure:
    """PD0 and PD1 of the interaction complex of realization 0 at the Fig. 1 packings.

    Parameters
    ----------
    sources : FigureSources
    preset : str
        The system (default poly-kinetic, the paper's Fig. 1 system).
    rhos : sequence of float
        Packing fractions; the nearest snapshots are used (their ρ in the legend).

    Returns
    -------
    matplotlib.figure.Figure
        Two panels, birth against death in ``f̄`` = contact force / mean contact force.

    Raises
    ------
    MissingData
        No ensemble of ``preset``, or no run file with snapshots.
    """
    from ..measures import snapshot_diagrams

    entry, snaps = _snapshots(sources, preset, rhos, "pd_diagrams")
    diagrams = [snapshot_diagrams(s, resolution=_resolution(entry)) for s in snaps]
    colors = _style.rho_colors(list(rhos))
    fig, axes = _style.new_figure(1, 2, width=8.0, height=4.0)
    for ax, pd, letter in zip(axes[0], ("pd0", "pd1"), "ab"):
        shown = [d.diagram("interaction", pd) for d in diagrams]
        for snap, d, color in zip(snaps, shown, colors):
            ax.scatter(d[:, 1], d[:, 0], s=6, color=color, label=f"ρ = {snap.rho:.3f}",
                       alpha=0.7, linewidths=0)
        _diagram_axes(ax, _top(shown), r"$\bar f$")
        _style.panel_label(ax, letter, f"contact network, {pd.upper()}")
    axes[0, 0].legend(fontsize="x-small", loc="lower right")
    fig.suptitle(f"{entry.description}, realization 0", fontsize="small")
    return fig


def figure_pd_complexes(sources: FigureSources, *, preset: str = "poly-kinetic",
                        rho: float = 0.85) -> Figure:
    """The digital against the interaction diagrams of one snapshot (PD0, PD1).

    Parameters
    ----------
    sources : FigureSources
    preset : str
        The system (default poly-kinetic).
    rho : float
        Packing fraction (the nearest snapshot of realization 0).

    Returns
    -------
    matplotlib.figure.Figure
        Two panels; the digital diagram is in ``F̄`` (per-disk force / mean, as painted), the
        interaction diagram in ``f̄`` (contact force / mean contact force).

    Raises
    ------
    MissingData
        No ensemble of ``preset``, or no run file with snapshots.
    """
    from ..measures import snapshot_diagrams

    entry, (snap,) = _snapshots(sources, preset, [rho], "pd_complexes")
    d = snapshot_diagrams(snap, resolution=_resolution(entry))
    fig, axes = _style.new_figure(1, 2, width=8.0, height=4.0)
    for ax, pd, letter in zip(axes[0], ("pd0", "pd1"), "ab"):
        dig, inter = d.diagram("digital", pd), d.diagram("interaction", pd)
        ax.scatter(dig[:, 1], dig[:, 0], s=8, color="C0", alpha=0.7, linewidths=0,
                   label=f"force image ({len(dig)} points, " + r"$\bar F$)")
        ax.scatter(inter[:, 1], inter[:, 0], s=8, color="C3", alpha=0.7, marker="^",
                   linewidths=0, label=f"contact network ({len(inter)}, " + r"$\bar f$)")
        _diagram_axes(ax, _top([dig, inter]), r"$\bar F$ or $\bar f$")
        _style.panel_label(ax, letter, pd.upper())
        ax.legend(fontsize="x-small", loc="lower right")
    fig.suptitle(f"{entry.description}, realization 0, ρ = {snap.rho:.3f}", fontsize="small")
    return fig


def _rho_panels(sources: FigureSources, prefix: str, figure: str, ylabel: str) -> Figure:
    entries = [e for e in (sources.system(p) for p in PD_SYSTEMS) if e is not None]
    if not entries:
        raise MissingData(f"{figure}: none of the systems {', '.join(PD_SYSTEMS)}")
    keys = [f"{prefix}_{pd}_{cx}" for cx, pd, _ in _PANELS]
    for entry in entries:
        _style.require_keys(entry, keys, figure)
    fig, axes = _style.new_figure(2, 2, width=9.0, height=6.6)
    for ax, key, (cx, pd, title), letter in zip(axes.ravel(), keys, _PANELS, "abcd"):
        for entry in entries:
            s = entry.summary
            _style.plot_band(ax, np.asarray(s.rho_target, dtype=float),
                             np.asarray(s.mean[key], dtype=float),
                             np.asarray(s.std[key], dtype=float),
                             color=_style.SYSTEM_COLORS.get(entry.preset), label=entry.preset)
        ax.set_xlabel(_style.RHO)
        ax.set_ylabel(ylabel)
        _style.panel_label(ax, letter, title)
    axes[0, 0].legend(fontsize="x-small")
    fig.suptitle(_style.std_note(entries[0].summary), fontsize="small")
    return fig


def figure_pd_rate(sources: FigureSources) -> Figure:
    """Distance between the diagrams of consecutive snapshots against ρ, four systems.

    Parameters
    ----------
    sources : FigureSources
        Summaries with the ``change_w1_*`` measures.

    Returns
    -------
    matplotlib.figure.Figure
        2 x 2 panels: force image PD0, PD1; contact network PD0, PD1.

    Raises
    ------
    MissingData
        None of the systems, or a summary without the persistence measures (written before
        they existed: measure it again, ``docs/ensemble.md``).
    """
    return _rho_panels(sources, "change_w1", "pd_rate", r"$W_1$ to the previous snapshot")


def figure_pd_total(sources: FigureSources) -> Figure:
    """Total persistence (sum of lifetimes) against ρ, four systems, both complexes.

    Returns
    -------
    matplotlib.figure.Figure
        2 x 2 panels as :func:`figure_pd_rate`.

    Raises
    ------
    MissingData
        As :func:`figure_pd_rate`.
    """
    return _rho_panels(sources, "tp", "pd_total", "total persistence")
