"""A photo placed at the ρ whose persistence diagrams are closest to its own.

Both sides are *digital* diagrams (``docs/homology.md``): PD0 and PD1 of the superlevel
filtration of a force image of per-disk values normalised by their mean — the photo's disks
painted with ``f̄ = G²/<G²>`` at the ensemble's resolution (as for its Betti curves), the
simulation's snapshots painted with ``F̄ = F/<F>`` (:func:`forcetopo.raster.snapshot_image`).
The simulated diagrams are those of one realization (the ensemble's lowest-numbered run file,
``r0000.h5``, or an exported ``snapshots.h5``), at each of its packing-fraction snapshots::

    D(ρ) = sqrt( d(PD0_photo, PD0(ρ))**2 + d(PD1_photo, PD1(ρ))**2 )

with ``d`` the bottleneck distance or Wasserstein W2 (:func:`forcetopo.homology
.diagram_distance`, GUDHI's hera). Distances between diagrams are not divided by N: compare a
photo with an ensemble of a similar number of disks (``docs/compare.md``).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..errors import InputError

__all__ = ["DIAGRAM_METRICS", "DiagramProfile", "diagram_profile", "simulated_diagrams",
           "photo_diagrams"]

#: ``--metric`` values -> :func:`forcetopo.homology.diagram_distance` names.
DIAGRAM_METRICS = {"bottleneck": "bottleneck", "wasserstein": "w2"}


@dataclass(frozen=True)
class DiagramProfile:
    """``D(ρ)`` of one photo against one realization of an ensemble.

    Attributes
    ----------
    metric : str
        ``"bottleneck"`` or ``"wasserstein"`` (W2).
    rho : (S,) ndarray of float64
        Packing-fraction target of each snapshot of the realization (its ρ if it has none),
        the ρ of the ensemble's grid [1].
    d, d_pd0, d_pd1 : (S,) ndarray of float64
        ``D(ρ)`` and its two parts [F̄].
    rho_best, distance : float
        ``argmin D`` and ``D`` there.
    run : str
        The run file the simulated diagrams came from.
    """

    metric: str
    rho: np.ndarray
    d: np.ndarray
    d_pd0: np.ndarray
    d_pd1: np.ndarray
    rho_best: float
    distance: float
    run: str


def _run_file(source: str) -> Path:
    from ..ensemble.layout import first_run_file

    path = Path(source)
    directory = path if path.is_dir() else path.parent
    run = first_run_file(directory)
    if run is None:
        raise InputError(f"{source}: --metric needs the ensemble's run files (r0000.h5) or an "
                         "exported snapshots.h5 next to summary.h5; give the ensemble's own "
                         "directory")
    return run


@lru_cache(maxsize=4)
def simulated_diagrams(source: str, resolution: float) -> tuple:
    """``(run_file, rho, diagrams)`` of the packing-fraction snapshots of the ensemble's first
    run file (computed once per ensemble and resolution)."""
    from ..homology import digital_pairs
    from ..io import iter_snapshots
    from ..raster import snapshot_image

    run = _run_file(source)
    rhos, diagrams = [], []
    for snap in iter_snapshots(run):
        if snap.kind not in ("rho", ""):
            continue
        fi = snapshot_image(snap, resolution=resolution)
        diagrams.append(digital_pairs(fi.image, lowest=0.0, periodic=all(fi.periodic)))
        rhos.append(float(snap.rho_target if math.isfinite(snap.rho_target) else snap.rho))
    if not rhos:
        raise InputError(f"{run}: no packing-fraction snapshots to compare with")
    return str(run), np.asarray(rhos), tuple(diagrams)


def photo_diagrams(disks, resolution: float | None):
    """Digital diagrams of a photo's disks painted with ``f̄`` at ``resolution`` pixels per
    mean diameter (None: the photo's own pixels), as its Betti curves are painted."""
    from ..homology import digital_pairs
    from .photos import paint_photo_disks

    return digital_pairs(paint_photo_disks(disks, resolution)[0], lowest=0.0)


def diagram_profile(disks, source: str | os.PathLike, *, metric: str,
                    resolution: float) -> DiagramProfile:
    """``D(ρ)`` of a photo's disks against the ensemble at ``source``.

    Parameters
    ----------
    disks : PhotoDisks
        :func:`forcetopo.compare.photo_disks` of the photo.
    source : str or path-like
        The ensemble directory (or its summary file).
    metric : {"bottleneck", "wasserstein"}
    resolution : float
        Pixels per d_ave of both images (the ensemble's).

    Returns
    -------
    DiagramProfile

    Raises
    ------
    InputError
        Unknown metric, no run file, or no GUDHI (the message says what to install).
    """
    from ..homology import diagram_distance

    if metric not in DIAGRAM_METRICS:
        raise InputError(f"--metric must be one of {', '.join(DIAGRAM_METRICS)}, got "
                         f"{metric!r}")
    name = DIAGRAM_METRICS[metric]
    run, rho, sims = simulated_diagrams(os.fspath(source), float(resolution))
    photo = photo_diagrams(disks, resolution)
    d0 = np.array([diagram_distance(photo.components, s.components, name) for s in sims])
    d1 = np.array([diagram_distance(photo.holes, s.holes, name) for s in sims])
    d = np.hypot(d0, d1)
    i = int(np.argmin(d))
    return DiagramProfile(metric=metric, rho=rho, d=d, d_pd0=d0, d_pd1=d1,
                          rho_best=float(rho[i]), distance=float(d[i]), run=run)
