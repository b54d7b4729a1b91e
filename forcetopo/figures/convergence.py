"""Figures of the convergence study: each quantity against vc and against 1/sqrt(N).

Drawn from an exported ``convergence.json`` (:mod:`forcetopo.reproduce.convergence`), so the
committed ``data/reproduction/convergence/`` redraws them. One panel per quantity; points with
their bootstrap errors, one colour per system (:data:`~forcetopo.figures._style.SYSTEM_COLORS`),
the fitted line of the stated model, and the value extrapolated to the paper's parameters as a
star (with its error) at the paper's vc, or at the paper's N.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping

__all__ = ["draw_convergence", "convergence_figure"]

#: Figure stems.
STEMS = {"vc": "convergence-vc", "n": "convergence-n"}


def _f(x: Any) -> float:
    return math.nan if x is None else float(x)


def convergence_figure(doc: Mapping[str, Any], axis: str):
    """The figure of every quantity of ``doc`` against ``axis`` (``"vc"`` or ``"n"``)."""
    import numpy as np

    from ._style import SYSTEM_COLORS, new_figure, panel_label

    b = doc["budget"]
    keys = list(doc["quantities"])
    ncols = 4
    nrows = math.ceil(len(keys) / ncols)
    fig, axes = new_figure(nrows, ncols, width=3.2 * ncols, height=2.6 * nrows)
    for ax in axes.flat[len(keys):]:
        ax.set_visible(False)
    for j, (key, ax) in enumerate(zip(keys, axes.flat)):
        for preset, fits in doc["fits"].items():
            fit = fits.get(key, {})
            if axis == "vc":
                pts = [p for p in doc["points"] if p["preset"] == preset and p["n"] == b["n_ref"]]
                x = np.array([p["vc"] for p in pts])
                line_x = np.linspace(0.0, max([*x, b["target_vc"]]), 50)
                line = _f(fit.get("vc_intercept")) + _f(fit.get("vc_slope")) * line_x
                star_x = b["target_vc"]
                star, star_err = _f(fit.get("at_target_vc")), _f(fit.get("at_target_vc_error"))
            else:
                pts = [p for p in doc["points"] if p["preset"] == preset
                       and math.isclose(p["vc"], b["vc_ref"])]
                if preset not in b["systems"] or len(pts) < 2:
                    continue
                x = np.array([p["n"] ** -0.5 for p in pts])
                line_x = np.linspace(b["size_check_n"] ** -0.5, x.max(), 50)
                line = _f(fit.get("n_intercept")) + _f(fit.get("n_slope")) * line_x
                star_x = b["target_n"] ** -0.5
                star = _f(fit.get("n_intercept")) + _f(fit.get("n_slope")) * star_x
                star_err = math.nan
            if not pts:
                continue
            y = np.array([_f(p["values"].get(key)) for p in pts])
            e = np.array([_f(p["errors"].get(key)) for p in pts])
            if not np.any(np.isfinite(y)):
                continue
            color = SYSTEM_COLORS.get(preset, None)
            ax.errorbar(x, y, yerr=np.where(np.isfinite(e), e, 0.0), fmt="o", ms=4,
                        color=color, label=preset, capsize=2)
            if np.all(np.isfinite(line)):
                ax.plot(line_x, line, "-", lw=1, color=color, alpha=0.7)
            if math.isfinite(star):
                ax.errorbar([star_x], [star], yerr=[star_err if math.isfinite(star_err) else 0],
                            fmt="*", ms=9, color=color, mec="k", mew=0.5, capsize=2)
        if axis == "vc":
            ax.axvline(b["target_vc"], color="0.6", lw=0.8, ls=":")
            ax.set_xlabel(r"$v_c$ [$d_{ave}/\tau_c$]" + f" (N = {b['n_ref']})")
        else:
            ax.axvline(b["target_n"] ** -0.5, color="0.6", lw=0.8, ls=":")
            ax.set_xlabel(r"$1/\sqrt{N}$" + f" ($v_c$ = {b['vc_ref']:g})")
        panel_label(ax, "abcdefghijkl"[j], doc["quantities"][key])
        if not ax.has_data():
            ax.text(0.5, 0.5, "no finite value", ha="center", va="center",
                    transform=ax.transAxes, color="0.5")
    labelled = [ax for ax in axes.flat[:len(keys)] if ax.get_legend_handles_labels()[1]]
    if labelled:
        labelled[0].legend(fontsize="x-small", frameon=False)
    return fig


def draw_convergence(doc: Mapping[str, Any], figures_dir: str | Path) -> list[Path]:
    """Draw ``convergence-vc`` and ``convergence-n`` from an exported ``convergence.json``
    (``doc``, as :func:`forcetopo.reproduce.read_convergence` reads it) into ``figures_dir``
    (PNG and PDF); the files written."""
    from ._style import save_figure

    files: list[Path] = []
    for axis, stem in STEMS.items():
        fig = convergence_figure(doc, axis)
        files += save_figure(fig, figures_dir, stem)
    return files
