"""Simulated against photoelastic Betti curves (``forcetopo compare``).

- :mod:`.curves` — an ensemble's ``B0/N``, ``B1/N`` against ``F̄`` per ρ (``summary.h5``).
- :mod:`.photos` — a photo's disks, ``f̄ = G²/<G²>``, and its Betti curves on the same axes.
- :mod:`.distance` — the distance ``d(ρ)`` between curves, the best ρ and how sharp it is.
- :mod:`.as_photo` — the ensemble's snapshots rendered with a photo's optics and read by its
  ``G²`` pipeline (``--as-photo``).
- :mod:`.solved` — a photo's solved forces ``F/<F>`` counted as a snapshot (``--mode solved``).
- :mod:`.pipeline` — one photo against one ensemble; writing the results.
- :mod:`.report` — CSV files, plots and the printed table.

See ``docs/compare.md``. Importing this package loads neither matplotlib nor h5py.
"""

from .as_photo import AsPhotoOptions, rendered_curves
from .curves import QUANTITIES, SimulatedCurves, read_simulated_curves
from .distance import (
    MAX_DISTANCE_OVER_SPREAD,
    SPREAD_WINDOW,
    CompareWarning,
    DistanceProfile,
    Match,
    best_match,
    curve_distance,
    distance_noise,
    distance_profile,
    match_warnings,
    second_minimum,
    threshold_window,
)
from .photos import PhotoCurves, PhotoDisks, disk_betti_curves, photo_curves, photo_disks
from .pipeline import COMPARISONS, PhotoComparison, compare_photo, write_comparisons
from .solved import solved_curves, solved_disks

__all__ = [
    "QUANTITIES",
    "SimulatedCurves",
    "read_simulated_curves",
    "SPREAD_WINDOW",
    "DistanceProfile",
    "Match",
    "best_match",
    "second_minimum",
    "distance_noise",
    "match_warnings",
    "CompareWarning",
    "MAX_DISTANCE_OVER_SPREAD",
    "curve_distance",
    "distance_profile",
    "threshold_window",
    "PhotoCurves",
    "PhotoDisks",
    "disk_betti_curves",
    "photo_curves",
    "photo_disks",
    "AsPhotoOptions",
    "rendered_curves",
    "solved_curves",
    "solved_disks",
    "COMPARISONS",
    "PhotoComparison",
    "compare_photo",
    "write_comparisons",
]
