"""Simulated against photoelastic Betti curves (``forcetopo compare``).

- :mod:`.curves` — an ensemble's ``B0/N``, ``B1/N`` against ``F̄`` per ρ (``summary.h5``).
- :mod:`.photos` — a photo's disks, ``f̄ = G²/<G²>``, and its Betti curves on the same axes.
- :mod:`.distance` — the distance ``d(ρ)`` between curves, the best ρ and how sharp it is.
- :mod:`.pipeline` — one photo against one ensemble; writing the results.
- :mod:`.report` — CSV files, plots and the printed table.

See ``docs/compare.md``. Importing this package loads neither matplotlib nor h5py.
"""

from .curves import QUANTITIES, SimulatedCurves, read_simulated_curves
from .distance import (
    SPREAD_WINDOW,
    DistanceProfile,
    Match,
    best_match,
    curve_distance,
    distance_profile,
    threshold_window,
)
from .photos import PhotoCurves, PhotoDisks, disk_betti_curves, photo_curves, photo_disks
from .pipeline import PhotoComparison, compare_photo, write_comparisons

__all__ = [
    "QUANTITIES",
    "SimulatedCurves",
    "read_simulated_curves",
    "SPREAD_WINDOW",
    "DistanceProfile",
    "Match",
    "best_match",
    "curve_distance",
    "distance_profile",
    "threshold_window",
    "PhotoCurves",
    "PhotoDisks",
    "disk_betti_curves",
    "photo_curves",
    "photo_disks",
    "PhotoComparison",
    "compare_photo",
    "write_comparisons",
]
