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
with N.

:func:`best_match` reports the best ρ, the range within the spread and the second-best
minimum (:func:`second_minimum`: a dip of ``d`` separated from the best by more than the
noise of the ensemble mean, :func:`distance_noise`, inside the range or outside it);
:func:`match_warnings` says when a match should not be taken at face value. See
``docs/compare.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .curves import QUANTITIES, SimulatedCurves

__all__ = ["SPREAD_WINDOW", "curve_distance", "threshold_window", "DistanceProfile",
           "distance_profile", "Match", "best_match", "second_minimum", "distance_noise",
           "MAX_DISTANCE_OVER_SPREAD", "CompareWarning", "match_warnings"]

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
    >>> round(curve_distance({"b0": [0.1, 0.2]}, {"b0": [0.1, 0.0]}), 12)
    0.141421356237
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
    count : (P,) ndarray of int64, optional
        Realizations behind the ensemble mean at each ρ (None: not known).
    """

    rho: np.ndarray
    d: np.ndarray
    by_quantity: dict
    spread: np.ndarray
    quantities: tuple
    fbar_max: float
    n_thresholds: int
    count: np.ndarray | None = None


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
                           n_thresholds=int(mask.sum()),
                           count=np.asarray(sim.count, dtype=np.int64).copy())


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
        ρ the photo cannot tell apart from ``rho_best`` given the simulated noise; NaN, a
        range not defined, when ``spread`` is NaN (one realization) [1].
    rho_second, distance_second : float
        The lowest other local minimum of ``d(ρ)``, inside or outside
        ``[rho_low, rho_high]``, that ``d`` has to climb out of by more than the noise of
        ``d`` itself (:func:`second_minimum`) on the way to ``rho_best``: another ρ region
        that fits (NaN if none) [1].
    """

    rho_best: float
    distance: float
    spread: float
    rho_low: float
    rho_high: float
    rho_second: float
    distance_second: float


def distance_noise(profile: DistanceProfile) -> np.ndarray:
    """How much ``d(ρ)`` can move by chance at each ρ: the standard error of the ensemble
    mean, ``s(ρ) / sqrt(n(ρ))`` [1].

    ``d`` is the distance to a mean of ``n`` realizations; that mean is off by its standard
    error, of RMS ``s / sqrt(n)`` over the thresholds, and by the triangle inequality ``d``
    is off by at most as much. Without ``profile.count`` the spread itself (``n = 1``);
    0 where the spread is unknown (NaN: one realization), so that any rise counts.

    Returns
    -------
    (P,) ndarray of float64
    """
    s = np.asarray(profile.spread, dtype=np.float64)
    n = (np.ones(s.shape) if profile.count is None
         else np.maximum(np.asarray(profile.count, dtype=np.float64), 1.0))
    return np.where(np.isfinite(s), s / np.sqrt(n), 0.0)


def second_minimum(profile: DistanceProfile, best: int | None = None) -> int | None:
    """The index of the second-best minimum of ``d(ρ)``, or None.

    Candidates are the local minima of ``d`` (``d[k]`` no larger than its neighbours; an end
    of the ρ grid counts) other than ``best``. A candidate is a separate minimum when, on the
    way from it to ``best``, ``d`` rises above ``d[k]`` by more than :func:`distance_noise`
    at ``k``: a dip that the sampling noise of the ensemble mean could not make. The lowest
    such minimum is returned, wherever it lies, inside the range within the spread of the
    best or outside it.

    Parameters
    ----------
    profile : DistanceProfile
    best : int, optional
        Index of the best ρ (default ``argmin d``).

    Returns
    -------
    int or None
    """
    d = np.asarray(profile.d, dtype=np.float64)
    i = int(np.argmin(d)) if best is None else int(best)
    noise = distance_noise(profile)
    found = None
    for k in range(d.size):
        if k == i or (k > 0 and d[k] > d[k - 1]) or (k < d.size - 1 and d[k] > d[k + 1]):
            continue
        lo, hi = min(k, i), max(k, i)
        rise = float(np.max(d[lo:hi + 1])) - d[k]
        if rise > noise[k] and rise > 0 and (found is None or d[k] < d[found]):
            found = k
    return found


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
    low = high = math.nan  # no spread (one realization): no range, not a zero-width one
    if math.isfinite(s):
        within = np.flatnonzero(d <= d[i] + s)
        low, high = float(rho[int(within.min())]), float(rho[int(within.max())])
    j = second_minimum(profile, i)
    if j is not None:
        second, dsecond = float(rho[j]), float(d[j])
    else:
        second = dsecond = math.nan
    return Match(rho_best=float(rho[i]), distance=float(d[i]), spread=s,
                 rho_low=low, rho_high=high, rho_second=second,
                 distance_second=dsecond)


#: ``distance / spread`` above this at the best ρ: no simulated ρ is within a few spreads
#: of the photo (warned by :func:`match_warnings`) [1].
MAX_DISTANCE_OVER_SPREAD = 3.0


class CompareWarning(UserWarning):
    """A comparison whose best ρ should not be taken at face value
    (:func:`match_warnings`)."""


def match_warnings(match: Match, profile: DistanceProfile) -> list[str]:
    """What a user should know before reading a match, one sentence each.

    - ``distance / spread >`` :data:`MAX_DISTANCE_OVER_SPREAD`: even the best ρ is further
      from the photo than a few simulated realizations are from their mean, so the
      ensemble's packings do not look like the photo and ``rho_best`` is only the least bad;
    - no spread at the best ρ (one realization): ``d(ρ)`` cannot be judged against the
      simulated noise, and the range ``rho_low .. rho_high`` is not defined (NaN).

    Parameters
    ----------
    match : Match
    profile : DistanceProfile
        Of the same comparison (its ``count``, the realizations at each ρ).

    Returns
    -------
    list of str
        Empty when there is nothing to warn about.
    """
    out = []
    s = match.spread
    if math.isfinite(s) and s > 0 and match.distance / s > MAX_DISTANCE_OVER_SPREAD:
        out.append(f"no simulated rho is within {MAX_DISTANCE_OVER_SPREAD:g} spreads of the "
                   f"photo: at the best rho = {match.rho_best:.3f}, d = {match.distance:.4f} "
                   f"is {match.distance / s:.2f} spreads ({s:.4f}); the ensemble's packings "
                   "do not look like this photo and its best rho is only the least unlike")
    elif not math.isfinite(s):
        rho = np.asarray(profile.rho, dtype=np.float64)
        i = int(np.argmin(np.abs(rho - match.rho_best)))
        n = None if profile.count is None else int(np.asarray(profile.count)[i])
        many = "one realization" if n is not None and n <= 1 else "no spread"
        out.append(f"the ensemble has {many} at the best rho = {match.rho_best:.3f}: no "
                   "spread to judge d by, so no rho range and no distance/spread (not "
                   "defined); use 2 or more realizations")
    return out
