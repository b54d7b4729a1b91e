"""One photo against one ensemble: curves, ``d(ρ)`` and the best match."""

from __future__ import annotations

import os
from dataclasses import dataclass

from .. import defaults
from ..errors import InputError
from .curves import QUANTITIES, SimulatedCurves
from .distance import DistanceProfile, Match, best_match, distance_profile
from .photos import PhotoCurves, PhotoDisks, disk_betti_curves, photo_disks

__all__ = ["PhotoComparison", "compare_photo", "write_comparisons"]


@dataclass(frozen=True)
class PhotoComparison:
    """Everything :func:`compare_photo` found for one photo.

    Attributes
    ----------
    disks : PhotoDisks
        The photo's disks and ``f̄``.
    curves : PhotoCurves
        Its Betti curves on the ensemble's thresholds.
    profile : DistanceProfile
        ``d(ρ)`` against the ensemble.
    match : Match
        Best ρ, distance, range within the spread, second-best minimum.
    """

    disks: PhotoDisks
    curves: PhotoCurves
    profile: DistanceProfile
    match: Match

    @property
    def path(self) -> str:
        """The photo."""
        return self.disks.path


def compare_photo(sim: SimulatedCurves, path: str | os.PathLike, *,
                  quantities=("b0", "b1"), fbar_max: float = defaults.COMPARE_FBAR_MAX,
                  resolution: float | None | str = "ensemble",
                  min_hole_area: int | None = None,
                  **disk_options) -> PhotoComparison:
    """Compare one photo's normalized Betti curves with an ensemble's, ρ by ρ.

    Parameters
    ----------
    sim : SimulatedCurves
        :func:`~forcetopo.compare.read_simulated_curves` of the ensemble.
    path : str or path-like
        The photo.
    quantities : sequence of str
        Curves in the distance (``"b0"``, ``"b1"``; default both).
    fbar_max : float
        Thresholds ``0 <= F̄ <= fbar_max`` of the ensemble's grid are compared [1].
    resolution : float, None or "ensemble"
        Repaint the photo's disks at this many pixels per ``d_ave = 2 <r>``; ``"ensemble"``
        (default) the ensemble's resolution, ``None`` the photo's own pixels.
    min_hole_area : int, optional
        [pixels]; default the ensemble's when repainted at its resolution, else
        ``forcetopo.homology.min_hole_area_for`` of the image's pixels per d_ave.
    **disk_options
        Keywords of :func:`~forcetopo.compare.photo_disks` (``channel``, ``centers``,
        ``radius_range``, ``contact_tolerance``, ...).

    Returns
    -------
    PhotoComparison

    Examples
    --------
    >>> sim = read_simulated_curves("runs/poly-static")               # doctest: +SKIP
    >>> c = compare_photo(sim, "Step09-0001.jpg", channel="green",
    ...                   centers="Step09-0001_centers.txt")          # doctest: +SKIP
    >>> c.match.rho_best, c.match.distance                            # doctest: +SKIP
    """
    if isinstance(resolution, str):
        if resolution != "ensemble":
            raise InputError(f"resolution must be a number, None or 'ensemble', got "
                             f"{resolution!r}")
        resolution = sim.resolution
    if min_hole_area is None and resolution is not None and resolution == sim.resolution:
        min_hole_area = sim.min_hole_area
    disks = photo_disks(path, **disk_options)
    curves = disk_betti_curves(disks, sim.thresholds, resolution=resolution,
                               min_hole_area=min_hole_area)
    photo = {q: curves.per_disk(q) for q in QUANTITIES}
    profile = distance_profile(photo, sim, quantities=quantities, fbar_max=fbar_max)
    return PhotoComparison(disks=disks, curves=curves, profile=profile,
                           match=best_match(profile))


def write_comparisons(out: str | os.PathLike, sim: SimulatedCurves,
                      comparisons: list[PhotoComparison], *, plots: bool = True) -> list[str]:
    """Write ``compare.csv``, ``compare-distances.csv``, ``compare-curves.csv`` and, unless
    ``plots`` is False, ``plots/PHOTO.png`` per photo into ``out`` (each atomically).

    Returns
    -------
    list of str
        What was written, one line each (a path, or the plot directory and its count).
    """
    from .report import (
        plot_comparison,
        plot_names,
        write_compare_csv,
        write_curves_csv,
        write_distances_csv,
    )

    out = os.fspath(out)
    os.makedirs(out, exist_ok=True)
    written = []
    for name, writer in (("compare.csv", write_compare_csv),
                         ("compare-distances.csv", write_distances_csv),
                         ("compare-curves.csv", write_curves_csv)):
        path = os.path.join(out, name)
        if writer is write_compare_csv:
            writer(path, comparisons, sim)
        else:
            writer(path, comparisons)
        written.append(path)
    if plots:
        plot_dir = os.path.join(out, "plots")
        os.makedirs(plot_dir, exist_ok=True)
        names = plot_names([c.path for c in comparisons])
        for c in comparisons:
            plot_comparison(os.path.join(plot_dir, names[c.path] + ".png"), c, sim)
        written.append(f"{plot_dir}/ ({len(comparisons)} plot(s))")
    return written
