"""Figures of the paper's analogs drawn from ensembles (``docs/figures.md``).

``load_sources(paths)`` finds the ensembles; ``figure_1(sources)`` ... ``figure_3(sources)``
(and F2's ``figure_4`` ... ``figure_6``, ``figure_rho_c``) build matplotlib figures;
``draw_figures(paths, out)`` draws and saves all of them. Importing this package does not load
matplotlib; the figure modules import it when called.
"""

from __future__ import annotations

from .sources import EnsembleEntry, FigureSources, MissingData, load_sources

__all__ = ["EnsembleEntry", "FigureSources", "MissingData", "load_sources"]
