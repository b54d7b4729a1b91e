"""Figure 5: Np and B0/Np against ρ for a range of F̄, for the three other systems.

Rows: a), b) poly-static (rp = 0.2, static friction); c), d) mono-static (rp = 0, static
friction); e), f) mono-kinetic (rp = 0, kinetic friction only). Left column: Np, the number of
disks with F̄ above the threshold; right column: B0/Np, the inverse mean cluster size. One
curve per threshold F̄ (the same F̄ and colours in every panel, the legend's arrow points to
increasing F̄); poly-kinetic is the paper's Fig. 3 c), d). Values are ensemble means; bands are
±1 standard deviation over the realizations (s.e. = std/sqrt(count)).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

import numpy as np

from . import _style
from .sources import FigureSources

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["figure_5", "FIG5_SYSTEMS", "FIG5_FBARS"]

#: Systems of the three rows, top to bottom.
FIG5_SYSTEMS = ("poly-static", "mono-static", "mono-kinetic")
#: Default thresholds F̄ of the curves (as in Fig. 3 c), d)).
FIG5_FBARS = (0.2, 0.5, 1.0, 1.5, 2.0, 3.0)


def figure_5(sources: FigureSources, *, fbars: Sequence[float] = FIG5_FBARS) -> Figure:
    """The paper's Fig. 5: Np and B0/Np against ρ for poly-static, mono-static, mono-kinetic.

    Parameters
    ----------
    sources : FigureSources
        Needs the poly-static, mono-static and mono-kinetic ensembles.
    fbars : sequence of float
        Thresholds F̄ of the curves (dimensionless); each is drawn at the nearest threshold
        of the ensemble's grid (repeats dropped).

    Returns
    -------
    matplotlib.figure.Figure
        3 x 2 panels; row k is ``FIG5_SYSTEMS[k]``, column 0 ``np``, column 1 ``b0_per_np``
        (one line per F̄, labelled ``F̄ = value``).

    Raises
    ------
    MissingData
        One of the three systems is absent, or its summary lacks ``np`` or ``b0_per_np``.
    InputError
        ``fbars`` is empty.
    """
    from ..errors import InputError

    if len(fbars) == 0:
        raise InputError("fig5: no thresholds given; pass fbars=(0.5, 1.0, ...)")
    entries = [sources.require(preset, "fig5") for preset in FIG5_SYSTEMS]
    for entry in entries:
        _style.require_keys(entry, ["np", "b0_per_np"], "fig5")

    fig, axes = _style.new_figure(3, 2, width=9.0, height=10.5, sharex=True)
    markers = "os^vD<>px*"
    letters = iter("abcdef")
    for row, entry in enumerate(entries):
        s = entry.summary
        rho = np.asarray(s.rho_target, dtype=float)
        thr = np.asarray(s.thresholds, dtype=float)
        columns = list(dict.fromkeys(_style.nearest_index(thr, f) for f in fbars))
        colors = _style.rho_colors(columns, "plasma")
        every = max(1, rho.size // 10)
        for j, (k, color) in enumerate(zip(columns, colors)):
            for ax, key in ((axes[row, 0], "np"), (axes[row, 1], "b0_per_np")):
                _style.plot_band(ax, rho, s.mean[key][:, k], s.std[key][:, k], color=color,
                                 marker=markers[j % len(markers)], markevery=every,
                                 markersize=3.5, label=fr"$\bar F$ = {thr[k]:g}")
        # the row's system is named once, in its left panel's title
        for ax, ylabel, title in ((axes[row, 0], _style.NP, f"$N_p$: {entry.description}"),
                                  (axes[row, 1], _style.B0_NP, r"$B_0/N_p$")):
            ax.set_ylabel(ylabel)
            _style.panel_label(ax, next(letters), title)
        axes[row, 1].legend(fontsize="x-small", title=r"$\bar F$ increases ↓",
                            title_fontsize="x-small")
    for ax in axes[-1]:
        ax.set_xlabel(_style.RHO)
    fig.suptitle(_style.std_note(entries[0].summary), fontsize="small")
    return fig
