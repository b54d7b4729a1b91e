"""Cubical homology of 2D images: Betti numbers, Betti curves and persistence pairs.

Pixels are closed unit squares: foreground pixels touching at an edge or a corner are
connected (8-connectivity) and holes are 4-connected background components that do not reach
the outside of the image. Foreground at threshold ``t`` is ``image > t`` (strictly greater).
See ``docs/homology.md``.
"""

from __future__ import annotations

from ._validation import InputTypeError
from .curves import DEFAULT_MIN_HOLE_AREA, BettiCurve, betti, betti_curve, min_hole_area_for
from .persistence import PersistencePairs, persistence_pairs

__all__ = [
    "DEFAULT_MIN_HOLE_AREA",
    "BettiCurve",
    "InputTypeError",
    "PersistencePairs",
    "betti",
    "betti_curve",
    "min_hole_area_for",
    "persistence_pairs",
]
