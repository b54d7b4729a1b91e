"""Draw and save every figure: :func:`draw_figures` (what ``forcetopo figures`` runs).

Each figure is a function ``figure_X(sources) -> Figure`` in its own module, listed in
:data:`FIGURES` and imported only when drawn. A figure whose data is absent raises
:class:`~forcetopo.figures.sources.MissingData` and is reported as skipped, with the reason;
a figure module not installed yet is skipped the same way.
"""

from __future__ import annotations

import importlib
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from .. import defaults
from ..errors import InputError
from .sources import FigureSources, MissingData, load_sources

__all__ = ["FIGURES", "SYSTEM_FIGURES", "DrawResult", "draw_figures", "parse_only",
           "parse_formats"]

#: Figure name -> (module, function). Output files are ``fig<name>.<format>`` (``rho_c.<fmt>``).
FIGURES: dict[str, tuple[str, str]] = {
    "1": ("forcetopo.figures.fig1", "figure_1"),
    "2": ("forcetopo.figures.fig2", "figure_2"),
    "3": ("forcetopo.figures.fig3", "figure_3"),
    "4": ("forcetopo.figures.fig4", "figure_4"),
    "5": ("forcetopo.figures.fig5", "figure_5"),
    "6": ("forcetopo.figures.fig6", "figure_6"),
    "rho_c": ("forcetopo.figures.rho_c", "figure_rho_c"),
    # persistence diagrams (docs/figures.md)
    "pd_diagrams": ("forcetopo.figures.persistence", "figure_pd_diagrams"),
    "pd_complexes": ("forcetopo.figures.persistence", "figure_pd_complexes"),
    "pd_rate": ("forcetopo.figures.persistence", "figure_pd_rate"),
    "pd_total": ("forcetopo.figures.persistence", "figure_pd_total"),
}
#: Figures of one system (their ``preset=`` argument; default poly-kinetic, the paper's).
SYSTEM_FIGURES = ("1", "2", "3", "pd_diagrams", "pd_complexes")


@dataclass
class DrawResult:
    """What :func:`draw_figures` did.

    Attributes
    ----------
    written : dict of str to list of Path
        Figure name -> the files written (one per format).
    skipped : dict of str to str
        Figure name -> the reason, e.g. ``"fig4: no mono-static ensemble"``.
    failed : dict of str to str
        Figure name -> the error, for figures that raised something else than
        :class:`MissingData` (only with ``keep_going=True``).
    sources : FigureSources
        The ensembles the figures were drawn from.
    """

    written: dict[str, list[Path]] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)
    failed: dict[str, str] = field(default_factory=dict)
    sources: FigureSources | None = None

    @property
    def files(self) -> list[Path]:
        """Every file written, in drawing order."""
        return [p for paths in self.written.values() for p in paths]


def _stem(name: str) -> str:
    return name if not name[0].isdigit() else f"fig{name}"


def parse_only(text: str | Sequence[str] | None) -> list[str]:
    """``"1,2,rho_c"`` (or a list) -> figure names in :data:`FIGURES` order; None -> all.

    Raises
    ------
    InputError
        An unknown figure name.
    """
    if text is None:
        return list(FIGURES)
    items = text.split(",") if isinstance(text, str) else list(text)
    names = []
    for item in items:
        name = str(item).strip().lower()
        if name.startswith("fig") and name[3:] in FIGURES:
            name = name[3:]
        if not name:
            continue
        if name not in FIGURES:
            raise InputError(f"unknown figure {item!r}; choose from {', '.join(FIGURES)}")
        names.append(name)
    if not names:
        raise InputError(f"no figure given; choose from {', '.join(FIGURES)}")
    return [n for n in FIGURES if n in names]


def parse_formats(text: str | Sequence[str]) -> tuple[str, ...]:
    """``"png,pdf"`` (or a list) -> ``("png", "pdf")``; InputError for an unknown format."""
    items = text.split(",") if isinstance(text, str) else list(text)
    formats = tuple(dict.fromkeys(str(f).strip().lower().lstrip(".") for f in items
                                  if str(f).strip()))
    allowed = ("png", "pdf", "svg", "eps", "ps", "jpg", "jpeg", "tif", "tiff", "webp")
    bad = [f for f in formats if f not in allowed]
    if bad or not formats:
        raise InputError(f"unknown figure format {', '.join(bad) or repr(text)}; use a "
                         f"comma-separated list of {', '.join(allowed[:4])}, ...")
    return formats


def _system_hint(sources: FigureSources) -> str:
    """`` (found X; --system X draws it)`` when the default system of figures 1-3 is absent
    but another system is present, else ``""``."""
    presets = sorted({e.preset for e in sources.entries if e.sweep is None and e.preset})
    if not presets or defaults.FIGURE_SYSTEM in presets:
        return ""
    return f" (found {', '.join(presets)}; --system {presets[0]} draws it)"


def _load(name: str):
    module_name, function = FIGURES[name]
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name != module_name:
            raise
        return None
    return getattr(module, function, None)


def draw_figures(paths: Sequence[str | os.PathLike] | FigureSources,
                 out: str | os.PathLike, *, formats: Sequence[str] = ("png", "pdf"),
                 only: Sequence[str] | str | None = None, progress=None,
                 keep_going: bool = False, system: str | None = None) -> DrawResult:
    """Draw the figures from the ensembles under ``paths`` and save them into ``out``.

    Parameters
    ----------
    paths : sequence of str or path-like, or FigureSources
        Ensemble, sweep or reproduction directories (:func:`load_sources`), or sources
        already loaded.
    out : str or path-like
        Output directory (created); files ``fig1.png``, ``fig1.pdf``, ..., ``rho_c.pdf``,
        each written atomically (an existing file is replaced only by a complete one).
    formats : sequence of str
        matplotlib formats (default PNG and PDF).
    only : sequence of str or str, optional
        Figure names (keys of :data:`FIGURES`, or ``"1,2,rho_c"``); default all.
    progress : callable, optional
        Called after each figure with ``(name, status, detail)``: ``status`` is
        ``"written"`` (``detail`` the list of paths), ``"skipped"`` or ``"failed"``
        (``detail`` the reason).
    keep_going : bool
        If a figure function fails with another error than :class:`MissingData` (e.g. a
        corrupt snapshot file), record it in ``failed`` and draw the others (default: raise
        it). Errors saving a figure (e.g. an unwritable ``out``) always raise.
    system : str, optional
        Preset drawn in the one-system figures 1-3 (:data:`SYSTEM_FIGURES`), e.g.
        ``"poly-static"``; default their own (poly-kinetic, the paper's).

    Returns
    -------
    DrawResult
        Files written per figure, and skipped figures with their reasons.

    Raises
    ------
    InputError
        Nothing found under ``paths``, an unreadable summary, an unknown figure or format,
        or an output directory that is a file.
    OSError
        A figure could not be written (a full disk, a read-only directory), naming the file;
        no figure is drawn after it.
    """
    from ._style import save_figure

    names = parse_only(only)
    formats = parse_formats(formats)
    sources = paths if isinstance(paths, FigureSources) else load_sources(paths)
    result = DrawResult(sources=sources)
    for name in names:
        function = _load(name)
        if function is None:
            reason = f"{_stem(name)}: module {FIGURES[name][0]} not available yet"
            result.skipped[name] = reason
            if progress:
                progress(name, "skipped", reason)
            continue
        kwargs = {"preset": system} if system and name in SYSTEM_FIGURES else {}
        try:
            fig = function(sources, **kwargs)
        except MissingData as exc:
            reason = str(exc) if str(exc).startswith(_stem(name)) else f"{_stem(name)}: {exc}"
            if name in SYSTEM_FIGURES and not system:
                reason += _system_hint(sources)
            result.skipped[name] = reason
            if progress:
                progress(name, "skipped", reason)
            continue
        except Exception as exc:  # noqa: BLE001 - one broken figure must not stop the others
            if not keep_going:
                raise
            text = " ".join(str(exc).split())
            result.failed[name] = f"{_stem(name)}: {type(exc).__name__}: {text}"
            if progress:
                progress(name, "failed", result.failed[name])
            continue
        written = save_figure(fig, out, _stem(name), formats)   # InputError if unwritable
        result.written[name] = written
        if progress:
            progress(name, "written", written)
    return result
