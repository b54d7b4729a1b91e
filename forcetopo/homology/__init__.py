"""Cubical homology of 2D images: Betti numbers, Betti curves and persistence pairs.

Pixels are closed unit squares: foreground pixels touching at an edge or a corner are
connected (8-connectivity) and holes are 4-connected background components that do not reach
the outside of the image (``periodic=True``: an image of a periodic box, a torus, whose own
winding loops are reported apart, :mod:`.torus`). Foreground at threshold ``t`` is ``image > t`` (strictly greater).
Persistence diagrams of the force image (the digital complex) and of the contact network
(the interaction complex, :mod:`.interaction`), and distances between diagrams
(:mod:`.distances`, GUDHI's hera). See ``docs/homology.md``.
"""

from __future__ import annotations

from ..errors import InputTypeError
from .curves import DEFAULT_MIN_HOLE_AREA, BettiCurve, betti, betti_curve, min_hole_area_for
from .persistence import PersistencePairs, persistence_pairs
from .torus import TorusBetti, torus_betti
from .diagrams import count_persistent, digital_pairs, lifetimes, total_persistence
from .distances import bottleneck_distance, diagram_distance, wasserstein_distance
from .interaction import (
    InteractionComplex,
    interaction_complex,
    interaction_pairs,
    snapshot_interaction_complex,
)

__all__ = [
    "DEFAULT_MIN_HOLE_AREA",
    "BettiCurve",
    "InputTypeError",
    "InteractionComplex",
    "PersistencePairs",
    "TorusBetti",
    "betti",
    "betti_curve",
    "bottleneck_distance",
    "count_persistent",
    "diagram_distance",
    "digital_pairs",
    "interaction_complex",
    "interaction_pairs",
    "lifetimes",
    "min_hole_area_for",
    "persistence_pairs",
    "snapshot_interaction_complex",
    "torus_betti",
    "total_persistence",
    "wasserstein_distance",
]
