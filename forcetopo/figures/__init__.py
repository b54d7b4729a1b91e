"""Figures of the paper's analogs drawn from ensembles (``docs/figures.md``).

``load_sources(paths)`` finds the ensembles; ``figure_1(sources)`` ... ``figure_3(sources)``
(and F2's ``figure_4`` ... ``figure_6``, ``figure_rho_c``) build matplotlib figures;
``draw_figures(paths, out)`` draws and saves all of them. Importing this package does not load
matplotlib; the figure modules import it when called.
"""

from __future__ import annotations

from ._style import save_figure
from .draw import FIGURES, DrawResult, draw_figures
from .sources import EnsembleEntry, FigureSources, MissingData, load_sources, nearest_snapshot

__all__ = ["EnsembleEntry", "FigureSources", "MissingData", "load_sources", "nearest_snapshot",
           "FIGURES", "DrawResult", "draw_figures", "save_figure", "figure_1", "figure_2", "figure_3",
           "figure_4", "figure_5", "figure_6", "figure_rho_c", "figure_pd_diagrams",
           "figure_pd_complexes", "figure_pd_rate", "figure_pd_total"]


def __getattr__(name: str):
    # figure_1 ... figure_3 (and F2's figures) load matplotlib, so import them on first use
    from .draw import FIGURES as _figures

    for module_name, function in _figures.values():
        if function == name:
            import importlib

            return getattr(importlib.import_module(module_name), function)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
