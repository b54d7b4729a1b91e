"""The distance between a photo's Betti curves and an ensemble's, and the best-matching ρ.

For normalized curves ``b_q(t) = B_q(t)/N`` (``q`` in the chosen quantities, ``b0`` and/or
``b1``) on the thresholds ``t_1 .. t_K`` of the ensemble's grid with ``0 <= t_k <= F̄max``::

    d(a, b) = sqrt( sum_q  (1/K) sum_k (a_q(t_k) - b_q(t_k))**2 )

the root-mean-square difference over the threshold grid (an L2 distance over ``F̄`` in
``[0, F̄max]``, in units of B/N), summed over the quantities. ``d(ρ)`` is the distance of a
photo's curves to the ensemble mean at ρ. Its noise is judged by the ensemble's own spread
``s(ρ) = sqrt( sum_q (1/K) sum_k std_q(ρ, t_k)**2 )``, the typical distance of one simulated
realization from the mean, with ``std_q**2`` pooled over the ρ targets within
:data:`SPREAD_WINDOW` of ρ (a standard deviation from a few realizations is itself very noisy).
It is not scaled to the photo's number of disks: the B1 spread, measured, does not shrink
with N. See ``docs/compare.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .curves import QUANTITIES, SimulatedCurves

__all__ = ["SPREAD_WINDOW", "curve_distance", "threshold_window", "DistanceProfile",
           "distance_profile", "Match", "best_match"]

#: Half-width of the ρ window over which the ensemble's variance is pooled for the spread [1].
SPREAD_WINDOW = 0.02


def curve_distance(a: dict, b: dict, quantities=("b0",)) -> float:
    """Root-mean-square distance between two sets of normalized Betti curves.

    Parameters
    ----------
    a, b : dict of str to (K,) array_like of float
        Curves ``B_q/N`` on the same thresholds, keyed by quantity [1].
    quantities : sequence of str
        Keys to compare (``"b0"``, ``"b1"``).

    Returns
    -------
    float
        ``sqrt(sum_q mean_k (a_q - b_q)**2)`` [1]: 0 for identical curves, symmetric, and
        the triangle inequality holds (an L2 norm).

    Examples
    --------
    >>> curve_distance({"b0": [0.1, 0.2]}, {"b0": [0.1, 0.0]})
    0.1414213562373095
    """
    total = 0.0
    for q in _check_quantities(quantities):
        x = np.asarray(a[q], dtype=np.float64)
        y = np.asarray(b[q], dtype=np.float64)
        if x.shape != y.shape or x.ndim != 1 or x.size == 0:
            raise ValueError(f"curves {q!r} must be 1-D of the same non-zero length, got "
                             f"{x.shape} and {y.shape}")
        total += float(np.mean((x - y) ** 2))
    return math.sqrt(total)


def _check_quantities(quantities):
    qs = tuple(quantities)
    bad = [q for q in qs if q not in QUANTITIES]
    if not qs or bad or len(set(qs)) != len(qs):
        raise InputError(f"quantities must be a non-empty list of distinct {', '.join(QUANTITIES)}"
                         f"; got {','.join(map(str, qs)) or 'none'}")
    return qs


def threshold_window(thresholds: np.ndarray, fbar_max: float) -> np.ndarray:
    """Boolean mask of the thresholds ``0 <= t <= fbar_max`` (with a 1e-9 tolerance).

    Raises
    ------
    InputError
        ``fbar_max`` not > 0, or no threshold in the window, or beyond the grid.
    """
    t = np.asarray(thresholds, dtype=np.float64)
    if not (math.isfinite(fbar_max) and fbar_max > 0):
        raise InputError(f"--fbar-max must be > 0 (in units of the mean force), got {fbar_max}")
    if fbar_max > float(t.max()) + 1e-9:
        raise InputError(f"--fbar-max {fbar_max:g} is beyond the ensemble's thresholds (up to "
                         f"{float(t.max()):g}); choose at most {float(t.max()):g}")
    mask = (t >= -1e-9) & (t <= fbar_max + 1e-9)
    if mask.sum() < 2:
        raise InputError(f"--fbar-max {fbar_max:g}: fewer than 2 thresholds of the ensemble's "
                         f"grid in [0, {fbar_max:g}]; choose a larger value")
    return mask


@dataclass(frozen=True)
class DistanceProfile:
    """``d(ρ)`` of one photo against an ensemble.

    Attributes
    ----------
    rho : (P,) ndarray of float64
        The ensemble's ρ targets [1].
    d : (P,) ndarray of float64
        Distance over the chosen quantities [1].
    by_quantity : dict of str to (P,) ndarray of float64
        Distance of each quantity alone (``b0``, ``b1``) [1].
    spread : (P,) ndarray of float64
        The ensemble's spread ``s(ρ)`` over the chosen quantities, its variance pooled over
        ρ ± :data:`SPREAD_WINDOW` (NaN with fewer than two realizations) [1].
    quantities : tuple of str
    fbar_max : float
    n_thresholds : int
        K, thresholds in the window.
    """

    rho: np.ndarray
    d: np.ndarray
    by_quantity: dict
    spread: np.ndarray
    quantities: tuple
    fbar_max: float
    n_thresholds: int


def distance_profile(photo: dict, sim: SimulatedCurves, *,
                     quantities=("b0",), fbar_max: float = 3.0) -> DistanceProfile:
    """The distance from a photo's curves to the ensemble mean at every ρ target.

    Parameters
    ----------
    photo : dict of str to (T,) array_like of float
        The photo's ``B_q/N`` on ``sim.thresholds`` (all of :data:`QUANTITIES` that are used).
    sim : SimulatedCurves
    quantities : sequence of str
        Curves compared (default ``("b0",)``).
    fbar_max : float
        Upper end of the threshold window [1].

    Returns
    -------
    DistanceProfile
    """
    qs = _check_quantities(quantities)
    mask = threshold_window(sim.thresholds, fbar_max)
    by_q, spread2 = {}, np.zeros(sim.rho.shape[0])
    for q in QUANTITIES:
        if q not in photo:
            continue
        p = np.asarray(photo[q], dtype=np.float64)
        if p.shape != sim.thresholds.shape:
            raise ValueError(f"photo curve {q!r} has shape {p.shape}; expected the ensemble's "
                             f"{sim.thresholds.shape}")
        diff = sim.mean[q][:, mask] - p[mask][None, :]
        by_q[q] = np.sqrt(np.mean(diff ** 2, axis=1))
    missing = [q for q in qs if q not in by_q]
    if missing:
        raise ValueError(f"photo curves lack {', '.join(missing)}")
    d = np.sqrt(sum(by_q[q] ** 2 for q in qs))
    for q in qs:
        spread2 = spread2 + np.mean(sim.std[q][:, mask] ** 2, axis=1)
    spread = np.sqrt(_pooled(sim.rho, spread2, SPREAD_WINDOW))
    return DistanceProfile(rho=sim.rho.copy(), d=d, by_quantity=by_q, spread=spread,
                           quantities=qs, fbar_max=float(fbar_max),
                           n_thresholds=int(mask.sum()))


def _pooled(rho, values, half_width):
    """Mean of the finite ``values`` over the ρ within ``half_width`` of each ρ (NaN if none)."""
    out = np.full(values.shape, np.nan)
    finite = np.isfinite(values)
    for i, r in enumerate(rho):
        near = finite & (np.abs(rho - r) <= half_width + 1e-9)
        if near.any():
            out[i] = float(np.mean(values[near]))
    return out


@dataclass(frozen=True)
class Match:
    """The ρ that fits a photo best, and how sharply.

    Attributes
    ----------
    rho_best, distance : float
        ``argmin d(ρ)`` and ``d`` there [1].
    spread : float
        The ensemble's spread at ``rho_best`` (NaN if unknown) [1].
    rho_low, rho_high : float
        The smallest and largest ρ target with ``d(ρ) <= distance + spread``: the range of
        ρ the photo cannot tell apart from ``rho_best`` given the simulated noise (both
        ``rho_best`` if ``spread`` is NaN) [1].
    rho_second, distance_second : float
        The lowest local minimum of ``d(ρ)`` outside ``[rho_low, rho_high]`` (NaN if none):
        another ρ region that fits [1].
    """

    rho_best: float
    distance: float
    spread: float
    rho_low: float
    rho_high: float
    rho_second: float
    distance_second: float


def best_match(profile: DistanceProfile) -> Match:
    """Best ρ, its distance, the range within the simulated spread, and the second-best minimum.

    Parameters
    ----------
    profile : DistanceProfile

    Returns
    -------
    Match
    """
    d = np.asarray(profile.d, dtype=np.float64)
    rho = np.asarray(profile.rho, dtype=np.float64)
    if d.size == 0:
        raise InputError("no ρ target to compare with")
    i = int(np.argmin(d))
    s = float(profile.spread[i])
    lo = hi = i
    if math.isfinite(s):
        within = np.flatnonzero(d <= d[i] + s)
        lo, hi = int(within.min()), int(within.max())
    minima = [k for k in range(d.size) if (k < lo or k > hi)
              and (k == 0 or d[k] <= d[k - 1]) and (k == d.size - 1 or d[k] <= d[k + 1])]
    if minima:
        j = min(minima, key=lambda k: d[k])
        second, dsecond = float(rho[j]), float(d[j])
    else:
        second = dsecond = math.nan
    return Match(rho_best=float(rho[i]), distance=float(d[i]), spread=s,
                 rho_low=float(rho[lo]), rho_high=float(rho[hi]), rho_second=second,
                 distance_second=dsecond)
