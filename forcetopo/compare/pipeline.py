"""One photo against one ensemble: curves, ``d(ρ)`` and the best match."""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, field

from .. import defaults
from ..errors import InputError
from .curves import QUANTITIES, SimulatedCurves
from .diagrams import DiagramProfile
from .distance import (
    CompareWarning,
    DistanceProfile,
    Match,
    best_match,
    distance_profile,
    match_warnings,
)
from .as_photo import AsPhotoOptions
from .photos import PhotoCurves, PhotoDisks, disk_betti_curves, photo_disks, photo_options

__all__ = ["COMPARISONS", "PhotoComparison", "compare_photo", "write_comparisons"]

#: What a comparison sets against the ensemble (``compare.csv``'s ``mode``): the photo's
#: ``G²/<G²>`` against ``F/<F>``; against the ensemble rendered as the photo; the photo's
#: solved ``F/<F>`` against ``F/<F>``.
COMPARISONS = ("g2-disks", "as-photo", "solved")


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
    diagrams : DiagramProfile or None
        With ``metric``: the distance between the photo's persistence diagrams and the
        simulated ones against ρ, and the closest ρ (:mod:`.diagrams`).
    mode : str
        What was compared (:data:`COMPARISONS`): ``"g2-disks"`` (the photo's ``G²/<G²>``
        against the ensemble's ``F/<F>``), ``"as-photo"`` (against the ensemble rendered
        and read as the photo) or ``"solved"`` (the photo's solved ``F/<F>``).
    reference : SimulatedCurves or None
        The simulated curves the photo was compared with when they are not the ensemble's
        own (``as-photo``: the rendered ones).
    provenance : dict
        How the comparison was made (mode, options, solution file, renders).
    warnings : tuple of str
        What to know before reading the match (:func:`~.distance.match_warnings`; also
        issued as :class:`~.distance.CompareWarning` and recorded in ``compare.json``).
    """

    disks: PhotoDisks
    curves: PhotoCurves
    profile: DistanceProfile
    match: Match
    diagrams: DiagramProfile | None = None
    mode: str = defaults.COMPARE_MODE
    reference: SimulatedCurves | None = None
    provenance: dict = field(default_factory=dict)
    warnings: tuple = ()

    @property
    def path(self) -> str:
        """The photo."""
        return self.disks.path


def compare_photo(sim: SimulatedCurves, path: str | os.PathLike, *,
                  quantities=("b0", "b1"), fbar_max: float = defaults.COMPARE_FBAR_MAX,
                  resolution: float | None | str = "ensemble",
                  min_hole_area: int | None = None, metric: str | None = None,
                  mode: str = defaults.COMPARE_MODE, solution: str | os.PathLike | None = None,
                  as_photo: AsPhotoOptions | None = None,
                  cache_dir: str | os.PathLike | None = None, progress: bool | None = None,
                  detector: str = "find", **disk_options) -> PhotoComparison:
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
    metric : {"bottleneck", "wasserstein"}, optional
        Also place the photo at the ρ whose persistence diagrams are closest to its own, by
        this distance (:func:`~forcetopo.compare.diagrams.diagram_profile`; needs the
        ensemble's run files).
    mode : {"g2-disks", "solved"}
        ``"g2-disks"`` (default): the photo's per-disk ``G²/<G²>``; ``"solved"``: its solved
        forces ``F/<F>`` from ``solution``, counted as a simulated snapshot
        (:mod:`.solved`; the photo's pixels are not read).
    solution : str or path-like, optional
        With ``mode="solved"``: ``forcetopo solve``'s output directory or its ``solved.h5``
        (``{stem}``: the photo's file name without extension).
    as_photo : AsPhotoOptions, optional
        With ``mode="g2-disks"``: compare with the ensemble's snapshots rendered with these
        optics and read by the photo's own pipeline (:mod:`.as_photo`) instead of with its
        ``F/<F>`` curves.
    cache_dir : path, optional
        Where ``as_photo`` keeps its renders (required with it).
    progress : bool, optional
        Progress bar of the renders (default: if stderr is a terminal).
    detector : {"find", "hough"}
        Disks not given: found by :func:`forcetopo.photo.find_disks` (default) or the older
        Hough transform (:func:`~forcetopo.compare.photo_disks`).
    **disk_options
        Keywords of :func:`~forcetopo.compare.photo_disks` (``channel``, ``centers``,
        ``radius_range``, ``contact_tolerance``, ...).

    Returns
    -------
    PhotoComparison

    Warns
    -----
    CompareWarning
        Even the best ρ is more than ``MAX_DISTANCE_OVER_SPREAD`` spreads from the photo, or
        the ensemble has one realization there (:func:`~.distance.match_warnings`), or the
        photo plainly holds more disks than were found.

    Examples
    --------
    The sample photo against the committed poly-static ensemble (from a checkout's root):

    >>> import forcetopo
    >>> from forcetopo.compare import read_simulated_curves
    >>> sim = read_simulated_curves("data/reproduction/machine/systems/poly-static")
    >>> c = compare_photo(sim, forcetopo.step09_photo(), channel="green", detect_channel="red")
    >>> c.disks.radii.size, round(c.match.rho_best, 3)
    (29, 0.775)
    """
    check_comparison(mode, solution=solution, as_photo=as_photo, cache_dir=cache_dir)
    if isinstance(resolution, str):
        if resolution != "ensemble":
            raise InputError(f"resolution must be a number, None or 'ensemble', got "
                             f"{resolution!r}")
        resolution = sim.resolution
    if min_hole_area is None and resolution is not None and resolution == sim.resolution:
        min_hole_area = sim.min_hole_area
    provenance = {"mode": "as-photo" if as_photo is not None else mode,
                  "ensemble": sim.source}
    reference = None
    if mode == "solved":
        from .solved import solution_file, solved_curves, solved_disks

        disks, snap = solved_disks(solution, path)
        from ..homology import min_hole_area_for

        res = sim.resolution if resolution is None else resolution
        hole = min_hole_area if min_hole_area is not None else (
            sim.min_hole_area if res == sim.resolution else int(min_hole_area_for(res)))
        curves = solved_curves(snap, disks.path, sim.thresholds, resolution=res,
                               min_hole_area=hole)
        provenance["solution"] = os.fspath(solution_file(solution, path))
    else:
        options = disk_options.pop("options", None) or photo_options(**disk_options)
        disks = photo_disks(path, options=options, detector=detector)
        provenance.update(field=disks.field, field_reason=disks.field_reason,
                          detection=disks.detection)
        curves = disk_betti_curves(disks, sim.thresholds, resolution=resolution,
                                   min_hole_area=min_hole_area)
        if as_photo is not None:
            from .as_photo import rendered_curves

            reference, provenance["as_photo"] = rendered_curves(
                sim.source, sim, disks, options, as_photo, cache_dir=cache_dir,
                progress=progress)
    photo = {q: curves.per_disk(q) for q in QUANTITIES}
    profile = distance_profile(photo, reference or sim, quantities=quantities,
                               fbar_max=fbar_max)
    diagrams = None
    if metric is not None:
        from .diagrams import diagram_profile

        diagrams = diagram_profile(disks, sim.source, metric=metric,
                                   resolution=sim.resolution if resolution is None
                                   else resolution)
    match = best_match(profile)
    messages = disks.warnings + tuple(match_warnings(match, profile))
    for message in messages:
        warnings.warn(message, CompareWarning, stacklevel=2)
    return PhotoComparison(disks=disks, curves=curves, profile=profile, match=match,
                           diagrams=diagrams, mode=provenance["mode"], reference=reference,
                           provenance=provenance, warnings=messages)


def check_comparison(mode: str, *, solution=None, as_photo=None, cache_dir=None) -> None:
    """InputError for a mode and its inputs that do not go together: ``solved`` needs a
    solution and takes no ``as_photo``; a solution needs ``solved``; ``as_photo`` needs a
    cache directory."""
    if mode not in defaults.COMPARE_MODES:
        raise InputError(f"mode= must be one of {', '.join(defaults.COMPARE_MODES)}, got "
                         f"{mode!r}")
    if mode == "solved" and solution is None:
        raise InputError("mode='solved' compares the photo's solved forces: give solution= "
                         "(the output directory of forcetopo solve PHOTO --out DIR)")
    if mode != "solved" and solution is not None:
        raise InputError("solution= is used by mode='solved' only; add mode='solved' or drop "
                         "solution=")
    if as_photo is not None:
        if mode == "solved":
            raise InputError("as_photo= renders the ensemble for the G^2 proxy; it does not go "
                             "with mode='solved' (solved forces are compared with F/<F>)")
        if cache_dir is None:
            raise InputError("as_photo= needs cache_dir= (where the renders are kept)")


def write_comparisons(out: str | os.PathLike, sim: SimulatedCurves,
                      comparisons: list[PhotoComparison], *, plots: bool = True) -> list[str]:
    """Write ``compare.csv``, ``compare-distances.csv``, ``compare-curves.csv``,
    ``compare.json`` (provenance: the mode and options of each photo) and, unless ``plots`` is
    False, ``plots/PHOTO.png`` per photo into ``out`` (each atomically).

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
        write_provenance_json,
    )

    out = os.fspath(out)
    os.makedirs(out, exist_ok=True)
    written = []
    for name, writer in (("compare.csv", write_compare_csv),
                         ("compare-distances.csv", write_distances_csv),
                         ("compare-curves.csv", write_curves_csv),
                         ("compare.json", write_provenance_json)):
        path = os.path.join(out, name)
        if writer in (write_compare_csv, write_provenance_json):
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
