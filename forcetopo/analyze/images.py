"""Force images and axis labels of ``forcetopo analyze`` (the value each image shows)."""

from __future__ import annotations

import os

import numpy as np

__all__ = ["axis_label", "label_of", "save_force_image"]


def axis_label(kind: str, mode: str, normalize: str, statistic: str = "mean") -> str:
    """Axis label of the analysed value: ``F/<F>`` for run files (``kind="simulation"``), the
    photo proxy ``mode`` otherwise (mathtext)."""
    if kind == "simulation":
        if normalize == "mean":
            return r"$\bar F = F/\langle F\rangle$"
        return r"$F$ [$m\,d_{ave}/\tau_c^2$]"
    if mode == "intensity":
        return r"$I/\langle I\rangle$" if normalize == "mean" else r"intensity $I$ (0-1)"
    if normalize == "mean":
        return r"$G^2/\langle G^2\rangle$"
    if mode == "g2-disks" and statistic == "sum":
        return r"$\sum_{disk} G^2$ [intensity$^2$]"
    return r"$G^2$ [intensity$^2$/pixel$^2$]"


def label_of(analysis) -> str:
    """:func:`axis_label` of a :class:`~forcetopo.analyze.FileAnalysis`."""
    return axis_label(analysis.kind, analysis.mode, analysis.normalize, analysis.statistic)


def save_force_image(directory: str, name: str, image: np.ndarray, mask: np.ndarray,
                     metadata: dict, *, extent=None, title: str = "", label: str = "",
                     robust: bool = False) -> None:
    """Write ``NAME.png`` (16-bit, value = grey * scale, scale and ``metadata`` in its
    ``forcetopo`` text chunk) and ``NAME-color.png`` (colour map with a colour bar) into
    ``directory``; ``robust`` tops the colour scale at the 99.5th percentile of the particle
    pixels (pixel proxies have rare huge values at rims and noise)."""
    from ..raster import render_force_image, write_png16

    os.makedirs(directory, exist_ok=True)
    write_png16(os.path.join(directory, name + ".png"), image, metadata=metadata)
    vmax = None
    if robust and mask.any():
        vmax = float(np.percentile(image[mask], 99.5)) or None
    render_force_image(image, mask=mask, extent=extent, title=title, label=label, vmax=vmax,
                       path=os.path.join(directory, name + "-color.png"))
