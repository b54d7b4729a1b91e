"""Plots of ``forcetopo analyze``: B0 and B1 against the threshold, per file and all inputs
together (PNG, written atomically; built without pyplot)."""

from __future__ import annotations

import os
from collections.abc import Sequence

from .._atomic import atomic_file
from .files import FileAnalysis
from .images import label_of

__all__ = ["plot_file", "plot_overlay"]


def _figure():
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 3.6), layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.subplots(1, 2, sharex=True)


def _save(fig, path):
    with atomic_file(path) as f:
        fig.savefig(f, format="png", dpi=120)


def plot_file(analysis: FileAnalysis, path: str | os.PathLike) -> None:
    """``B0`` and ``B1`` of one file: a photo's curves (``B1`` of the holes kept and of all
    holes), or a run's ``B0/N`` and ``B1/N`` per snapshot coloured by ``rho``."""
    import matplotlib

    fig, (ax0, ax1) = _figure()
    if analysis.kind == "simulation":
        rhos = [r.rho for r in analysis.records]
        lo, hi = min(rhos), max(rhos)
        cmap = matplotlib.colormaps["viridis"]
        norm = matplotlib.colors.Normalize(lo, hi if hi > lo else lo + 1e-9)
        for r in analysis.records:
            colour = cmap(norm(r.rho))
            n = max(r.n_disks, 1)
            ax0.plot(r.curve.thresholds, r.curve.b0 / n, color=colour, lw=1)
            ax1.plot(r.curve.thresholds, r.curve.b1 / n, color=colour, lw=1)
        ax0.set_ylabel("$B_0/N$")
        ax1.set_ylabel("$B_1/N$")
        fig.colorbar(matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap), ax=ax1,
                     label=r"$\rho$")
    else:
        curve = analysis.records[0].curve
        ax0.plot(curve.thresholds, curve.b0, "-", color="C0")
        ax1.plot(curve.thresholds, curve.b1, "-", color="C1",
                 label=f"holes >= {curve.min_hole_area} px")
        ax1.plot(curve.thresholds, curve.b1_raw, ":", color="C1", label="all holes")
        ax1.legend(fontsize="small")
        ax0.set_ylabel("$B_0$")
        ax1.set_ylabel("$B_1$")
        for ax in (ax0, ax1):
            ax.yaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
    for ax in (ax0, ax1):
        ax.set_xlabel(f"threshold on {label_of(analysis)}")
    fig.suptitle(os.path.basename(analysis.path), fontsize="medium")
    _save(fig, path)


def plot_overlay(analyses: Sequence[FileAnalysis], path: str | os.PathLike) -> None:
    """``B0`` and ``B1`` of every file on one figure (a run: its densest snapshot)."""
    from matplotlib.ticker import MaxNLocator

    fig, (ax0, ax1) = _figure()
    for analysis in analyses:
        label = os.path.basename(analysis.path)
        if analysis.kind == "simulation":
            record = max(analysis.records, key=lambda r: r.rho)
            label += f" (rho={record.rho:.3f})"
        else:
            record = analysis.records[0]
        curve = record.curve
        line, = ax0.plot(curve.thresholds, curve.b0, lw=1, label=label)
        ax1.plot(curve.thresholds, curve.b1, lw=1, color=line.get_color())
    ax0.set_ylabel("$B_0$")
    ax1.set_ylabel("$B_1$")
    labels = [label_of(a) for a in analyses]
    quantity = (f"threshold on {labels[0]}" if len(set(labels)) == 1
                else r"threshold (on $\bar F$ for run files, on the proxy for photos)")
    for ax in (ax0, ax1):
        ax.set_xlabel(quantity)
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    fig.suptitle("all inputs", fontsize="medium")
    if len(analyses) <= 12:
        ax0.legend(fontsize="x-small")
    _save(fig, path)
