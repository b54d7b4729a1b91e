"""Shared look of the figures: labels, colour maps, figure creation and atomic saving.

matplotlib is imported inside the functions (``import forcetopo`` must not load it), and
figures are built as :class:`matplotlib.figure.Figure` with an Agg canvas: no pyplot, no GUI.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

from .. import defaults

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["RHO", "FBAR", "B0_N", "B1_N", "B0_NP", "NP", "Z", "CLUSTER", "PDF", "R_DAVE",
           "X_DAVE", "Y_DAVE", "FBAR_CMAP", "RHO_CMAP", "SYSTEM_COLORS", "FORMATS", "DPI",
           "new_figure", "save_figure", "panel_label", "rho_colors", "std_note", "require_keys",
           "nearest_index", "plot_band", "contour_levels", "map_panel"]

#: Axis labels (units: lengths in d_ave, forces as F̄ = F/<F>, ρ and counts dimensionless).
RHO = r"$\rho$"
FBAR = r"$\bar F = F/\langle F\rangle$"
B0_N = r"$B_0/N$"
B1_N = r"$B_1/N$"
B0_NP = r"$B_0/N_p$"
NP = r"$N_p$ (disks with $\bar F >$ threshold)"
Z = r"$Z$ (contacts per disk)"
CLUSTER = r"mean cluster size [disks]"
PDF = r"$P(\bar F)$"
R_DAVE = r"$r$ [$d_{ave}$]"
X_DAVE = r"$x$ [$d_{ave}$]"
Y_DAVE = r"$y$ [$d_{ave}$]"

#: The one colour map for F̄ (disk fills, force maps); "jet" as in the paper and in
#: ``forcetopo analyze`` renderings.
FBAR_CMAP = "jet"
#: Colour map for families of curves at several ρ (or several F̄).
RHO_CMAP = "viridis"
#: A fixed colour per system, so every figure shows a system in the same colour.
SYSTEM_COLORS = {"poly-kinetic": "C0", "poly-static": "C1", "mono-kinetic": "C2",
                 "mono-static": "C3"}

FORMATS = tuple(defaults.FIGURE_FORMATS.split(","))
DPI = 150


def new_figure(nrows: int = 1, ncols: int = 1, *, width: float | None = None,
               height: float | None = None, squeeze: bool = False,
               **subplot_kw: Any) -> tuple[Figure, Any]:
    """A :class:`~matplotlib.figure.Figure` (constrained layout, Agg canvas) and its axes.

    Parameters
    ----------
    nrows, ncols : int
        Panel grid.
    width, height : float, optional
        Figure size [inch]; default 3.4 per column and 2.9 per row.
    squeeze : bool
        As in :meth:`Figure.subplots`; default False (always a 2-D array of axes).
    **subplot_kw
        Passed to :meth:`Figure.subplots` (``sharex=``, ``gridspec_kw=``, ...).

    Returns
    -------
    fig : matplotlib.figure.Figure
    axes : ndarray of Axes (``nrows x ncols``), or one Axes if ``squeeze`` and 1 x 1
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    size = (width or 3.4 * ncols, height or 2.9 * nrows)
    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=squeeze, **subplot_kw)
    return fig, axes


def panel_label(ax, letter: str, title: str | None = None) -> None:
    """Write ``a)`` (and an optional title) in the top-left corner of ``ax``, as the paper."""
    text = f"{letter})" + (f" {title}" if title else "")
    ax.set_title(text, loc="left", fontsize="medium")


def map_panel(ax, letter: str, title: str | None = None) -> None:
    """Label ``ax`` as a map over (F̄, ρ): F̄ on x, ρ on y, and ``a)`` with its title
    (:func:`panel_label`)."""
    ax.set_xlabel(FBAR)
    ax.set_ylabel(RHO)
    panel_label(ax, letter, title)


def rho_colors(values: Sequence[float], cmap: str = RHO_CMAP) -> list:
    """One colour per value (ρ or F̄), spread over ``cmap`` from its low to its high end."""
    import matplotlib

    colormap = matplotlib.colormaps[cmap]
    count = len(values)
    return [colormap(0.9 * k / (count - 1) if count > 1 else 0.0) for k in range(count)]


def std_note(summary) -> str:
    """Caption text for error bands: the realization std, and how to get the s.e."""
    realizations = len(getattr(summary, "indices", ()))
    return (f"bands: ±1 std over {realizations} realization(s); s.e. = std/sqrt(count)")


def save_figure(fig: Figure, out_dir: str | os.PathLike, stem: str,
                formats: Sequence[str] = FORMATS, *, dpi: int = DPI) -> list[Path]:
    """Save ``fig`` as ``out_dir/stem.<format>`` for each format, each atomically.

    Each file is written atomically (:mod:`forcetopo._atomic`: a temporary name in ``out_dir``,
    fsync, rename), so an interrupted save never leaves a truncated figure nor removes an
    older one.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    out_dir : str or path-like
        Created if missing.
    stem : str
        File name without extension, e.g. ``"fig1"``.
    formats : sequence of str
        matplotlib formats, e.g. ``("png", "pdf")``.
    dpi : int
        Resolution of raster formats.

    Returns
    -------
    list of Path
        The files written, in the order of ``formats``.

    Raises
    ------
    InputError
        An unknown format, or ``out_dir`` is a file.
    OSError
        A file or ``out_dir`` could not be written (a full disk, a file-size limit, a
        read-only directory), naming it; no temporary file is left.
    """
    from ..errors import InputError
    from .._atomic import atomic_file

    out_dir = Path(out_dir)
    formats = [str(f).strip().lower().lstrip(".") for f in formats]
    if fig.canvas is None or not hasattr(fig.canvas, "print_figure"):
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        FigureCanvasAgg(fig)
    supported = fig.canvas.get_supported_filetypes()
    for fmt in formats:
        if fmt not in supported:
            raise InputError(f"unknown figure format {fmt!r}; use one of "
                             f"{', '.join(sorted(supported))}")
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"cannot create output directory {str(out_dir)!r} (it is a file); "
                         "choose a directory for --out")
    out_dir.mkdir(parents=True, exist_ok=True)  # an OSError names it (a read-only disk)
    written = []
    for fmt in formats:
        path = out_dir / f"{stem}.{fmt}"
        with atomic_file(path, "wb") as fh:  # an OSError names ``path`` (a full disk)
            fig.savefig(fh, format=fmt, dpi=dpi)
        written.append(path)
    return written


def require_keys(entry, keys: Sequence[str], figure: str) -> None:
    """Raise :class:`~forcetopo.figures.sources.MissingData` if the summary of ``entry``
    lacks a measure in ``keys`` (an exported summary may hold fewer quantities)."""
    from .sources import MissingData

    missing = [k for k in keys if k not in entry.summary.mean]
    if missing:
        raise MissingData(f"{figure}: the {entry.label} summary ({entry.path}) has no "
                          f"{', '.join(missing)}")


def contour_levels(vmax: float, count: int = 20):
    """About ``count`` contour levels from 0 past ``vmax`` at round steps (1, 2, 2.5 or 5 ×
    10^k), so the colour-bar ticks and the isoline labels read as the levels they are.

    Parameters
    ----------
    vmax : float
        Largest value drawn (e.g. the maximum of B0/N); <= 0 or NaN gives levels to 1.
    count : int
        Wanted number of intervals.

    Returns
    -------
    (K,) ndarray of float64
        Increasing, starting at 0, the last >= ``vmax``.
    """
    import numpy as np
    from matplotlib.ticker import MaxNLocator

    top = float(vmax) if np.isfinite(vmax) and vmax > 0 else 1.0
    levels = MaxNLocator(nbins=count, steps=[1, 2, 2.5, 5, 10]).tick_values(0.0, top)
    levels = levels[levels >= -1e-15]
    if levels[-1] < top:
        levels = np.append(levels, levels[-1] + (levels[1] - levels[0]))
    # drop the float noise of the multiples (0.30000000000000004 -> 0.3)
    return np.round(np.maximum(levels, 0.0), 12)


def nearest_index(grid, value: float) -> int:
    """Index of the grid point nearest ``value`` (e.g. a threshold F̄ or a target ρ)."""
    import numpy as np

    grid = np.asarray(grid, dtype=float)
    return int(np.nanargmin(np.abs(grid - float(value))))


def plot_band(ax, x, mean, std, *, color=None, label=None, alpha: float = 0.25, **line_kw):
    """A line at ``mean`` with a shaded ±1 ``std`` band (NaN points left out); returns the
    Line2D."""
    import numpy as np

    x, mean, std = (np.asarray(a, dtype=float) for a in (x, mean, std))
    (line,) = ax.plot(x, mean, color=color, label=label, **line_kw)
    ok = np.isfinite(mean) & np.isfinite(std)
    if ok.any():
        ax.fill_between(x, np.where(ok, mean - std, np.nan), np.where(ok, mean + std, np.nan),
                        color=line.get_color(), alpha=alpha, linewidth=0)
    return line
