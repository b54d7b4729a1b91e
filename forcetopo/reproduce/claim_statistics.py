"""The statistics of the claims' curve readings: a peak width and an inflection point, each with
its error from the curve's standard errors (:mod:`forcetopo.reproduce.claims`)."""

from __future__ import annotations

import math

import numpy as np

from .claims_context import finite
from .verdicts import half_height_width

__all__ = ["RESAMPLINGS", "width_with_error", "resampled_inflection"]

#: Resamplings of a mean curve within its s.e. for the error of its inflection point.
RESAMPLINGS = 200


def width_with_error(t: np.ndarray, y: np.ndarray, se: np.ndarray) -> tuple[float, float]:
    """Width at half height of ``y(t)`` and its error: half the change of the width when the
    curve moves by its s.e. ``se``, at least the spacing of ``t``."""
    w = half_height_width(t, y)
    se = np.where(np.isfinite(se), se, 0.0)
    spread = abs(half_height_width(t, y + se) - half_height_width(t, np.maximum(y - se, 0)))
    spacing = float(np.min(np.diff(t))) if t.size > 1 else 0.0
    return w, max(0.5 * spread, spacing) if finite(spread) else spacing


def resampled_inflection(x: np.ndarray, y: np.ndarray, se: np.ndarray) -> tuple[float, float]:
    """Inflection point of ``y(x)`` and its error: half the 68 % interval of the inflection
    over :data:`RESAMPLINGS` curves ``y + se * N(0, 1)`` (independent per point, seed 0);
    NaN error when fewer than half of them have an inflection."""
    from ..measures import inflection_point

    def inflection(curve):
        try:
            return float(inflection_point(x, curve))
        except (ValueError, ArithmeticError):
            return math.nan

    value = inflection(y)
    se = np.where(np.isfinite(se), se, 0.0)
    rng = np.random.default_rng(0)
    draws = np.array([inflection(y + se * rng.standard_normal(y.size))
                      for _ in range(RESAMPLINGS)])
    draws = draws[np.isfinite(draws)]
    if draws.size < RESAMPLINGS // 2:
        return value, math.nan
    lo, hi = np.percentile(draws, [16, 84])
    return value, 0.5 * float(hi - lo)
