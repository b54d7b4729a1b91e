"""Figure 1: force snapshots of one realization, and a thresholded crop with its B0 and B1.

a)–d) the packing at four ρ (the snapshots nearest them), every disk drawn as a circle of
its true radius [d_ave] filled by its F̄ = F/<F>; e)–f) the central part of d) (the black
square) keeping only what is above two thresholds F̄ — painted and counted exactly as
``forcetopo analyze`` does (:func:`forcetopo.raster.snapshot_image` and
:func:`forcetopo.homology.betti`) — with the crop's B0 and B1 printed in the panel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import numpy as np

from .. import defaults
from . import _style
from .sources import FigureSources, MissingData, nearest_snapshot

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.collections import PatchCollection
    from matplotlib.figure import Figure

__all__ = ["figure_1", "FIG1_THRESHOLDS", "force_values", "draw_force_snapshot", "central_box",
           "ThresholdCrop", "threshold_crop"]

#: Default F̄ thresholds of panels e), f): the connected network with its holes at F̄ = 1, and
#: the network broken into many clusters near the peak of B0 (F̄ ≈ 1.4, the paper's Fig. 2).
#: At F̄ = 2 the crop is nearly empty: on the machine run (N = 1000, ρ = 0.90) 6 of its 260
#: disks, 6 isolated components and no hole, against 35 disks in 21 components at F̄ = 1.5;
#: on the quick run (N = 150) no disk at all.
FIG1_THRESHOLDS = (1.0, 1.5)


def force_values(snapshot) -> np.ndarray:
    """F̄ = F/<F> of every bulk disk of a snapshot (dimensionless; all 0 if <F> = 0), as
    painted by :func:`forcetopo.raster.snapshot_image` with ``normalize="mean"``."""
    force = np.asarray(snapshot.force, dtype=float)
    mean = float(force.mean()) if force.size else 0.0
    return force / mean if mean > 0 else np.zeros_like(force)


def draw_force_snapshot(ax: Axes, snapshot, *, norm=None, cmap: str = _style.FBAR_CMAP,
                        include_walls: bool = False, edgecolor: str = "none") -> PatchCollection:
    """Draw every disk of ``snapshot`` on ``ax`` as a circle of its radius, filled by F̄.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    snapshot : forcetopo.io.Snapshot
        Positions and radii in d_ave.
    norm : matplotlib.colors.Normalize, optional
        Colour scale of F̄; default 0 to the largest F̄.
    cmap : str
        Colour map (default the figures' F̄ map).
    include_walls : bool
        Also draw the rough walls' disks, in grey.
    edgecolor : str
        Disk outline colour.

    Returns
    -------
    matplotlib.collections.PatchCollection
        The bulk disks (a mappable for a colour bar).
    """
    import matplotlib
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    values = force_values(snapshot)
    if norm is None:
        norm = matplotlib.colors.Normalize(0.0, float(values.max()) if values.size and
                                           values.max() > 0 else 1.0)
    positions = np.asarray(snapshot.positions, dtype=float)
    radii = np.asarray(snapshot.radii, dtype=float)
    circles = [Circle((float(x), float(y)), float(r)) for (x, y), r in zip(positions, radii)]
    disks = PatchCollection(circles, cmap=cmap, norm=norm, edgecolor=edgecolor, linewidth=0.2)
    disks.set_array(values)
    ax.add_collection(disks)
    lo = (positions - radii[:, None]).min(axis=0) if radii.size else np.zeros(2)
    hi = (positions + radii[:, None]).max(axis=0) if radii.size else np.ones(2)
    walls = np.asarray(snapshot.wall_positions, dtype=float)
    if include_walls and walls.size == 4 and np.all(np.isfinite(walls)):
        from ..raster import wall_disks

        wpos, wrad = wall_disks(walls)
        ax.add_collection(PatchCollection([Circle((float(x), float(y)), float(r))
                                           for (x, y), r in zip(wpos, wrad)],
                                          facecolor="0.6", edgecolor="0.4", linewidth=0.2))
        lo = np.minimum(lo, (wpos - wrad[:, None]).min(axis=0))
        hi = np.maximum(hi, (wpos + wrad[:, None]).max(axis=0))
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel(_style.X_DAVE)
    ax.set_ylabel(_style.Y_DAVE)
    return disks


def central_box(snapshot, fraction: float = 0.5) -> tuple[float, float, float, float]:
    """The central square of the packing: ``(x0, x1, y0, y1)`` [d_ave], side ``fraction`` of
    the smaller extent of the disks, centred on the middle of their bounding box."""
    if not 0 < fraction <= 1:
        raise ValueError(f"fraction must be in (0, 1], got {fraction}")
    positions = np.asarray(snapshot.positions, dtype=float)
    radii = np.asarray(snapshot.radii, dtype=float)
    lo = (positions - radii[:, None]).min(axis=0)
    hi = (positions + radii[:, None]).max(axis=0)
    centre = 0.5 * (lo + hi)
    half = 0.5 * fraction * float(np.min(hi - lo))
    return (centre[0] - half, centre[0] + half, centre[1] - half, centre[1] + half)


@dataclass(frozen=True)
class ThresholdCrop:
    """A crop of a snapshot's force image, thresholded, and its Betti numbers.

    Attributes
    ----------
    threshold : float
        F̄ threshold; the foreground is ``image > threshold``.
    image : (H, W) ndarray of float64
        The crop of the force image (F̄; 0 on the background).
    foreground : (H, W) ndarray of bool
        ``image > threshold``.
    extent : tuple of float
        ``(left, right, bottom, top)`` of the crop [d_ave].
    b0, b1 : int
        Components (8-connected) and holes (4-connected background not reaching the crop's
        border, of at least ``min_hole_area`` pixels) of the foreground.
    min_hole_area : int
        [pixels]
    resolution : float
        [pixels / d_ave]
    """

    threshold: float
    image: np.ndarray
    foreground: np.ndarray
    extent: tuple
    b0: int
    b1: int
    min_hole_area: int
    resolution: float


def threshold_crop(snapshot, threshold: float, box: tuple[float, float, float, float], *,
                   resolution: float = defaults.RESOLUTION, min_hole_area: int | None = None,
                   image=None) -> ThresholdCrop:
    """Paint ``snapshot`` (:func:`forcetopo.raster.snapshot_image`, F̄), cut ``box`` out of
    it and count B0, B1 of ``crop > threshold`` (:func:`forcetopo.homology.betti`).

    Parameters
    ----------
    snapshot : forcetopo.io.Snapshot
    threshold : float
        F̄ threshold (dimensionless).
    box : (x0, x1, y0, y1)
        Crop [d_ave] (:func:`central_box`); the pixels whose centres lie inside.
    resolution : float
        Pixels per d_ave (the ensemble's; default 10).
    min_hole_area : int, optional
        Smallest hole counted [pixels]; default
        :func:`forcetopo.homology.min_hole_area_for` of ``resolution``, as ``forcetopo
        analyze`` does.
    image : forcetopo.raster.ForceImage, optional
        The painted snapshot, if already made (same ``resolution``).
    """
    from ..homology import betti, min_hole_area_for
    from ..raster import snapshot_image

    if min_hole_area is None:
        min_hole_area = min_hole_area_for(resolution)
    fi = image if image is not None else snapshot_image(snapshot, resolution=resolution)
    x0, x1, y0, y1 = box
    rows, cols = fi.image.shape
    r_lo, c_lo = fi.to_pixel(x0, y1)
    r_hi, c_hi = fi.to_pixel(x1, y0)
    r0 = max(0, int(math.ceil(float(r_lo))))
    c0 = max(0, int(math.ceil(float(c_lo))))
    r1 = min(rows, int(math.floor(float(r_hi))) + 1)
    c1 = min(cols, int(math.floor(float(c_hi))) + 1)
    if r1 <= r0 or c1 <= c0:
        raise ValueError(f"crop box {box} lies outside the image")
    crop = np.array(fi.image[r0:r1, c0:c1], dtype=float)
    foreground = crop > float(threshold)
    b0, b1 = betti(foreground, min_hole_area=int(min_hole_area))
    h = fi.pixel_size
    ox, oy = fi.origin
    extent = (ox + c0 * h, ox + c1 * h, oy - r1 * h, oy - r0 * h)
    return ThresholdCrop(threshold=float(threshold), image=crop, foreground=foreground,
                         extent=extent, b0=int(b0), b1=int(b1),
                         min_hole_area=int(min_hole_area), resolution=float(fi.resolution))


def figure_1(sources: FigureSources, *, preset: str = defaults.FIGURE_SYSTEM,
             rhos: Sequence[float] = (0.62, 0.75, 0.85, 0.90),
             thresholds: Sequence[float] = FIG1_THRESHOLDS, include_walls: bool = False,
             crop_fraction: float = 0.5) -> Figure:
    """The paper's Fig. 1 from realization 0 of one system.

    Parameters
    ----------
    sources : FigureSources
    preset : str
        The system (default the paper's Fig. 1 system, poly-kinetic: kt = 0, rp = 0.2).
    rhos : sequence of 4 float
        Packing fractions of panels a)–d); the nearest snapshots are drawn (their ρ in the
        titles).
    thresholds : sequence of 2 float
        F̄ thresholds of panels e)–f), applied to the central part of d); default
        :data:`FIG1_THRESHOLDS` (1 and 1.5).
    include_walls : bool
        Draw the wall disks in a)–d) (grey).
    crop_fraction : float
        Side of the central square of e)–f) as a fraction of the packing's smaller side.

    Returns
    -------
    matplotlib.figure.Figure
        Attribute ``crops``: the :class:`ThresholdCrop` of e) and f).

    Raises
    ------
    MissingData
        No ensemble of ``preset``, or it has no run file with snapshots.
    """
    import matplotlib
    from matplotlib.patches import Rectangle

    from ..raster import snapshot_image

    rhos, thresholds = list(rhos), list(thresholds)
    if len(rhos) != 4 or len(thresholds) != 2:
        raise ValueError("figure_1 needs four rhos and two thresholds")
    entry = sources.require(preset, "fig1")
    if entry.snapshots is None:
        raise MissingData(f"fig1: no snapshots for {preset} in {entry.path} (neither rNNNN.h5 "
                          "nor snapshots.h5)")
    snaps = [nearest_snapshot(entry.snapshots, rho)[1] for rho in rhos]
    # one colour scale for all panels, set by the densest packing d) (at low ρ a few disks
    # carry many times <F> and would wash out the rest); larger F̄ take the top colour
    dense = force_values(snaps[3])
    vmax = float(np.percentile(dense, 99.5)) if dense.size else 0.0
    vmax = max(vmax, 1.25 * max(thresholds), 1.0)
    norm = matplotlib.colors.Normalize(0.0, vmax)
    params = entry.summary.parameters
    resolution = float(params.get("resolution") or defaults.RESOLUTION)
    min_hole_area = params.get("min_hole_area")

    fig, axes = _style.new_figure(2, 3, width=10.5, height=7.0)
    panels = list(axes.ravel())
    mappable = None
    for k, (ax, snap) in enumerate(zip(panels[:4], snaps)):
        mappable = draw_force_snapshot(ax, snap, norm=norm, include_walls=include_walls)
        _style.panel_label(ax, "abcd"[k], fr"$\rho$ = {snap.rho:.3f}")
    box = central_box(snaps[3], crop_fraction)
    panels[3].add_patch(Rectangle((box[0], box[2]), box[1] - box[0], box[3] - box[2],
                                  fill=False, edgecolor="black", linewidth=1.2))
    fi = snapshot_image(snaps[3], resolution=resolution)
    crops = []
    for k, (ax, t) in enumerate(zip(panels[4:], thresholds)):
        crop = threshold_crop(snaps[3], t, box, resolution=resolution,
                              min_hole_area=min_hole_area, image=fi)
        crops.append(crop)
        shown = np.ma.masked_array(crop.image, mask=~crop.foreground)
        ax.imshow(shown, extent=crop.extent, origin="upper", cmap=_style.FBAR_CMAP, norm=norm,
                  interpolation="nearest")
        ax.set_xlim(crop.extent[0], crop.extent[1])
        ax.set_ylim(crop.extent[2], crop.extent[3])
        ax.set_aspect("equal")
        ax.set_xlabel(_style.X_DAVE)
        ax.set_ylabel(_style.Y_DAVE)
        _style.panel_label(ax, "ef"[k], fr"centre of d), $\bar F$ > {t:g}")
        ax.text(0.03, 0.97, f"$B_0$ = {crop.b0}\n$B_1$ = {crop.b1}", transform=ax.transAxes,
                va="top", ha="left", fontsize="medium",
                bbox=dict(facecolor="white", edgecolor="0.5", alpha=0.85))
    fig.colorbar(mappable, ax=panels, label=_style.FBAR, extend="max", shrink=0.8)
    fig.suptitle(f"{entry.description}, realization 0 ({entry.snapshots.name}); holes of "
                 f"≥ {crops[0].min_hole_area} px counted at {resolution:g} px/$d_{{ave}}$",
                 fontsize="small")
    fig.crops = crops
    return fig
