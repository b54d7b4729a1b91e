"""Verdict rules and curve readings of the claims table (:mod:`forcetopo.reproduce.claims`).

Every rule turns numbers with error bars into ``agree``, ``disagree`` or ``not yet``
(``docs/reproduction.md``, "The claims"). A rule given a ``margins`` list appends the
distance of its decisive number from the boundary that would change its verdict, with the
tolerance that boundary has (:class:`Margin`); :func:`knife_edge` says whether a verdict sits
on such a boundary (within :data:`KNIFE_FRACTION` of its tolerance, or within
:data:`KNIFE_ABS_RHO` for a boundary in ρ).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

__all__ = ["AGREE", "DISAGREE", "NOT_YET", "NOT_TESTED", "VERDICTS", "SIGNIFICANCE",
           "KNIFE_FRACTION", "KNIFE_ABS_RHO", "Margin", "knife_edge", "record",
           "difference_verdict", "range_verdict", "trend_verdict", "fraction_verdict",
           "half_height_width", "peak_position", "interior_extremum", "hinge_minimum",
           "combine"]

AGREE, DISAGREE, NOT_YET = "agree", "disagree", "not yet"

#: Verdict of a claim whose data this export does not hold (an ensemble, a sweep, the
#: v_init ensembles): not tested here, as opposed to ``not yet`` (data too noisy or short).
NOT_TESTED = "not tested"

VERDICTS = (AGREE, DISAGREE, NOT_YET, NOT_TESTED)

#: A difference counts when it exceeds this many times its error (about 95 % one-sided).
SIGNIFICANCE = 2.0

#: A verdict is knife-edge when its decisive number lies within this fraction of the
#: tolerance of the boundary that would change it.
KNIFE_FRACTION = 0.05

#: ... or, for a boundary in ρ, within this distance of it [packing fraction].
KNIFE_ABS_RHO = 1e-4


@dataclass(frozen=True)
class Margin:
    """Distance of a verdict's decisive number from the boundary that would change it.

    Attributes
    ----------
    distance : float
        Absolute distance [units of the number].
    tolerance : float
        The boundary's tolerance (e.g. two errors) [same units]; 0 if it has none.
    rho : bool
        Whether the number is a packing fraction (then :data:`KNIFE_ABS_RHO` applies too).
    what : str
        Short description (for ``details``).
    """

    distance: float
    tolerance: float
    rho: bool = False
    what: str = ""

    @property
    def knife_edge(self) -> bool:
        """Within :data:`KNIFE_FRACTION` of the tolerance or :data:`KNIFE_ABS_RHO` in ρ."""
        d = abs(self.distance)
        if not math.isfinite(d):
            return False
        if self.rho and d <= KNIFE_ABS_RHO:
            return True
        return self.tolerance > 0 and d <= KNIFE_FRACTION * self.tolerance


def record(margins: list | None, distance: float, tolerance: float, *, rho: bool = False,
           what: str = "") -> None:
    """Append a :class:`Margin` to ``margins`` (nothing if it is None)."""
    if margins is not None:
        margins.append(Margin(float(distance), float(tolerance), rho, what))


def knife_edge(margins: Sequence[Margin]) -> bool:
    """Whether any recorded margin is knife-edge (:attr:`Margin.knife_edge`)."""
    return any(m.knife_edge for m in margins)


def _finite(*values: float) -> bool:
    return all(v is not None and math.isfinite(v) for v in values)


def combine(verdicts: Sequence[str], *, any_disagree: bool = False) -> str:
    """One verdict from several: the common one if all are equal; else ``disagree`` if
    ``any_disagree`` and one disagrees; else ``not yet``."""
    if not verdicts:
        return NOT_YET
    if len(set(verdicts)) == 1:
        return verdicts[0]
    if any_disagree and DISAGREE in verdicts:
        return DISAGREE
    return NOT_YET


def difference_verdict(diff: float, error: float, *, expect: int,
                       margins: list | None = None, rho: bool = False) -> str:
    """Verdict on a difference expected to have the sign ``expect`` (+1 or -1).

    ``agree`` if ``expect * diff > SIGNIFICANCE * error``, ``disagree`` if
    ``expect * diff < -SIGNIFICANCE * error``, else ``not yet`` (also for NaN).
    """
    if not _finite(diff, error):
        return NOT_YET
    s, t = expect * diff, SIGNIFICANCE * error
    record(margins, min(abs(s - t), abs(s + t)), t, rho=rho, what="difference vs 2 errors")
    if s > t:
        return AGREE
    if s < -t:
        return DISAGREE
    return NOT_YET


def range_verdict(values: Sequence[float], errors: Sequence[float], lo: float,
                  hi: float, *, resolution: float = 0.0, margins: list | None = None,
                  rho: bool = False) -> str:
    """Verdict on "every value lies in [lo, hi]".

    ``not yet`` if a value is NaN or there is none; ``disagree`` if a value is outside the
    range by more than ``SIGNIFICANCE`` times its error; ``agree`` if every value is inside
    within one error; ``not yet`` otherwise. An error is taken as at least ``resolution``
    (the accuracy of a value beyond its statistical error, e.g. of ρ_c read off a curve
    sampled every 0.005 in ρ).
    """
    if not values or not all(_finite(v) for v in values):
        return NOT_YET
    errs = [max(e if _finite(e) else 0.0, resolution) for e in errors]
    signed = [max(lo - v, v - hi) for v in values]  # < 0 inside
    outside = [max(s, 0.0) for s in signed]
    if any(o > SIGNIFICANCE * e for o, e in zip(outside, errs) if o > 0):
        worst = max(range(len(values)), key=lambda i: signed[i] - SIGNIFICANCE * errs[i])
        record(margins, signed[worst] - SIGNIFICANCE * errs[worst], SIGNIFICANCE * errs[worst],
               rho=rho, what="outside the range vs 2 errors")
        return DISAGREE
    if all(o <= e for o, e in zip(outside, errs)):
        near = min(range(len(values)), key=lambda i: errs[i] - signed[i])
        record(margins, errs[near] - signed[near], errs[near], rho=rho,
               what="inside the range within 1 error")
        return AGREE
    far = max(range(len(values)), key=lambda i: signed[i] - errs[i])
    close = min(range(len(values)), key=lambda i: SIGNIFICANCE * errs[i] - signed[i])
    a, b = signed[far] - errs[far], SIGNIFICANCE * errs[close] - signed[close]
    if a <= b:
        record(margins, a, errs[far], rho=rho, what="outside the range vs 1 error")
    else:
        record(margins, b, SIGNIFICANCE * errs[close], rho=rho,
               what="outside the range vs 2 errors")
    return NOT_YET


def trend_verdict(x: Sequence[float], values: Sequence[float], errors: Sequence[float], *,
                  expect: int, steps: bool = True, margins: list | None = None,
                  floor: float = 0.0) -> tuple[str, float, float]:
    """Verdict on "values change monotonically with x in the direction ``expect``".

    The slope is a least-squares line through the points (weights 1/error**2 when every
    error is positive, else equal weights); its error is propagated from the point errors,
    or from the residuals when no errors are known. Each error is taken as at least
    ``floor`` (the values' resolution). ``disagree`` if the slope has the wrong sign beyond
    ``SIGNIFICANCE`` errors, or (errors known, ``steps``) if one step between neighbours
    goes the wrong way by more than ``SIGNIFICANCE`` times its error; ``agree`` if the slope
    has the expected sign beyond ``SIGNIFICANCE`` errors and no step goes significantly the
    wrong way; ``not yet`` otherwise, or with a NaN or fewer than two points.

    Returns
    -------
    (str, float, float)
        Verdict, slope and its error [units of values per unit of x].
    """
    x = np.asarray(x, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    e = np.asarray(errors, dtype=np.float64)
    if v.size < 2 or not np.all(np.isfinite(v)) or not np.all(np.isfinite(x)):
        return NOT_YET, math.nan, math.nan
    e = np.maximum(np.where(np.isfinite(e), e, 0.0), floor)
    order = np.argsort(x)
    x, v, e = x[order], v[order], e[order]
    known = bool(np.all(e > 0))
    w = 1.0 / e ** 2 if known else np.ones_like(v)
    xm = np.sum(w * x) / np.sum(w)
    sxx = np.sum(w * (x - xm) ** 2)
    if sxx <= 0:
        return NOT_YET, math.nan, math.nan
    slope = float(np.sum(w * (x - xm) * (v - np.sum(w * v) / np.sum(w))) / sxx)
    if known:
        slope_err = float(math.sqrt(1.0 / sxx))
    elif v.size > 2:
        resid = v - (np.sum(w * v) / np.sum(w) + slope * (x - xm))
        slope_err = float(math.sqrt(np.sum(resid ** 2) / (v.size - 2) / sxx))
    else:
        slope_err = 0.0
    step = np.diff(v) * expect
    step_err = np.sqrt(e[1:] ** 2 + e[:-1] ** 2)
    check_steps = known and steps
    wrong_step = check_steps and bool(np.any(step < -SIGNIFICANCE * step_err))
    s, t = expect * slope, SIGNIFICANCE * slope_err
    if check_steps:
        k = int(np.argmin(step + SIGNIFICANCE * step_err))
        record(margins, step[k] + SIGNIFICANCE * step_err[k], SIGNIFICANCE * step_err[k],
               what="worst step vs 2 errors")
    if s < -t or wrong_step:
        if s < -t:
            record(margins, s + t, t, what="slope vs 2 errors")
        return DISAGREE, slope, slope_err
    record(margins, min(abs(s - t), abs(s + t)), t, what="slope vs 2 errors")
    if s > t:
        return AGREE, slope, slope_err
    return NOT_YET, slope, slope_err


def fraction_verdict(fraction: float, *, agree_at_most: float, disagree_above: float,
                     margins: list | None = None) -> str:
    """``agree`` if ``fraction <= agree_at_most``, ``disagree`` if it exceeds
    ``disagree_above``, else ``not yet`` (NaN: ``not yet``); e.g. the fraction of grid
    points where two ensembles differ beyond 2 s.e. (5 % by chance)."""
    if not _finite(fraction):
        return NOT_YET
    d = min(abs(fraction - agree_at_most), abs(fraction - disagree_above))
    record(margins, d, agree_at_most, what="fraction of points vs its limits")
    if fraction <= agree_at_most:
        return AGREE
    return DISAGREE if fraction > disagree_above else NOT_YET


# ----------------------------------------------------------------------------- curve readings


def half_height_width(x: np.ndarray, y: np.ndarray) -> float:
    """Width of a curve at half its maximum: the total length of x where ``y >= max(y) / 2``.

    Equal to the full width at half maximum for a single peak; for a plateau it is the
    plateau's extent. Counting every point above half height (not only the contiguous run
    around the maximum) keeps a noisy dip from cutting the width in two.

    Parameters
    ----------
    x : (K,) ndarray of float64
        Increasing abscissa (e.g. thresholds F̄).
    y : (K,) ndarray of float64

    Returns
    -------
    float
        [units of x]; NaN if ``y`` has a NaN or is nowhere positive.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if not np.all(np.isfinite(y)) or y.size < 2 or not np.max(y) > 0:
        return math.nan
    cell = np.gradient(x) if x.size > 1 else np.ones(1)
    return float(np.sum(cell[y >= 0.5 * np.max(y)]))


def peak_position(x: np.ndarray, y: np.ndarray, se: np.ndarray) -> tuple[float, float]:
    """The x of the maximum of ``y`` and its uncertainty.

    The uncertainty is half the extent of the x where ``y`` is within its standard error of
    the maximum (where the peak could be, given the noise), at least half the grid spacing.

    Returns
    -------
    (float, float)
        [units of x]; NaN if ``y`` has a NaN.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    se = np.where(np.isfinite(se), np.asarray(se, dtype=np.float64), 0.0)
    if not np.all(np.isfinite(y)) or y.size == 0:
        return math.nan, math.nan
    k = int(np.argmax(y))
    near = x[y >= y[k] - se[k]]
    spacing = float(np.min(np.diff(x))) if x.size > 1 else 0.0
    return float(x[k]), max(0.5 * float(near.max() - near.min()), 0.5 * spacing)


def interior_extremum(x: np.ndarray, y: np.ndarray, se: np.ndarray, *,
                      kind: str, margins: list | None = None) -> tuple[str, float, float, float]:
    """Does ``y(x)`` have an interior maximum (``kind="max"``) or minimum (``"min"``)?

    ``agree`` if the extremum lies inside and exceeds both end values by more than
    ``SIGNIFICANCE`` combined standard errors; ``disagree`` if it lies at an end (the curve
    never turns back); ``not yet`` if one side is within the noise, or on NaN.

    Returns
    -------
    (str, float, float, float)
        Verdict, the x of the extremum, its depth below (or height above) the near end and
        above the far end, in units of ``y``.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    se = np.where(np.isfinite(se), np.asarray(se, dtype=np.float64), 0.0)
    if y.size < 3 or not np.all(np.isfinite(y)):
        return NOT_YET, math.nan, math.nan, math.nan
    sign = 1.0 if kind == "max" else -1.0
    k = int(np.argmax(sign * y))
    left = sign * (y[k] - y[0])
    right = sign * (y[k] - y[-1])
    el = math.hypot(se[k], se[0])
    er = math.hypot(se[k], se[-1])
    if k in (0, y.size - 1):
        return DISAGREE, float(x[k]), float(left), float(right)
    side = min((left - SIGNIFICANCE * el, SIGNIFICANCE * el),
               (right - SIGNIFICANCE * er, SIGNIFICANCE * er), key=lambda p: abs(p[0]))
    record(margins, side[0], side[1], what="rise and fall vs 2 errors")
    if left > SIGNIFICANCE * el and right > SIGNIFICANCE * er:
        return AGREE, float(x[k]), float(left), float(right)
    return NOT_YET, float(x[k]), float(left), float(right)


def _local_vertex(x, y, w, k, half, scale) -> tuple[float, float]:
    """Vertex of a weighted parabola through the ``2 half + 1`` points around index ``k``
    and its propagated error; NaN unless it opens upward with its vertex inside them."""
    lo, hi = max(0, k - half), min(x.size, k + half + 1)
    u = x[lo:hi] - x[k]
    a = np.stack([np.ones_like(u), u, u ** 2], axis=1)
    aw = a * w[lo:hi, None]
    try:
        cov = np.linalg.inv(a.T @ aw) * scale
    except np.linalg.LinAlgError:
        return math.nan, math.nan
    c = cov / scale @ (aw.T @ y[lo:hi])
    if not c[2] > 0:
        return math.nan, math.nan
    v = -c[1] / (2 * c[2])
    if not (u.min() <= v <= u.max()):
        return math.nan, math.nan
    g = np.array([0.0, -1.0 / (2 * c[2]), c[1] / (2 * c[2] ** 2)])
    return float(x[k] + v), float(math.sqrt(max(g @ cov @ g, 0.0)))


def hinge_minimum(x: np.ndarray, y: np.ndarray, se: np.ndarray, *, min_side: int = 3,
                  margins: list | None = None) -> dict:
    """Does ``y(x)`` fall and then rise: a weighted two-segment fit and its slopes.

    Fits ``y = a + s_left min(x - x_b, 0) + s_right max(x - x_b, 0)`` (continuous at the
    break ``x_b``) by weighted least squares (weights 1/se**2; equal weights if an s.e. is
    unknown or zero) for every break at a grid point with at least ``min_side`` points on
    each side, and keeps the break with the least χ²; the slopes' covariance is scaled by
    ``max(1, chi2/dof)`` (a fit worse than its errors widens them). The curve has a minimum
    when ``s_left < 0`` and ``s_right > 0``, each beyond ``SIGNIFICANCE`` errors. Unlike the
    rise after the lowest point (never negative), both slopes are fitted over many points
    and either can have the wrong sign (a curve still falling, or flattening out, after its
    best break), so the test can fail.

    Returns
    -------
    dict
        ``verdict`` (``agree``: both slopes significant with the right sign; ``disagree``:
        one significant with the wrong sign; ``not yet`` otherwise or with too few finite
        points), ``slope_left``, ``slope_left_error``, ``slope_right``,
        ``slope_right_error`` [units of y per unit of x], ``vertex`` (the vertex of a
        parabola through the ``2 min_side + 1`` points around the best break, or the break
        itself if that parabola has no minimum there) and ``vertex_error`` (the larger of
        its propagated error and half the range of breaks within one unit of scaled χ² of
        the best, at least half the grid spacing) [units of x], ``chi2_dof``.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    se = np.asarray(se, dtype=np.float64)
    out = {"verdict": NOT_YET, "slope_left": math.nan, "slope_left_error": math.nan,
           "slope_right": math.nan, "slope_right_error": math.nan, "vertex": math.nan,
           "vertex_error": math.nan, "chi2_dof": math.nan}
    ok = np.isfinite(x) & np.isfinite(y)
    x, y, se = x[ok], y[ok], se[ok]
    order = np.argsort(x)
    x, y, se = x[order], y[order], se[order]
    if x.size < 2 * min_side + 1:
        return out
    known = bool(np.all(np.isfinite(se) & (se > 0)))
    w = 1.0 / se ** 2 if known else np.ones_like(y)
    fits = []
    for k in range(min_side, x.size - min_side):
        u = x - x[k]
        a = np.stack([np.ones_like(u), np.minimum(u, 0.0), np.maximum(u, 0.0)], axis=1)
        aw = a * w[:, None]
        try:
            cov = np.linalg.inv(a.T @ aw)
        except np.linalg.LinAlgError:
            continue
        c = cov @ (aw.T @ y)
        fits.append((float(np.sum(w * (y - a @ c) ** 2)), k, c, cov))
    if not fits:
        return out
    chi2, k, c, cov = min(fits, key=lambda f: f[0])
    dof = max(1, x.size - 4)  # three coefficients and the break
    scale = max(1.0, chi2 / dof) if known else chi2 / dof
    cov = cov * scale
    near = [x[f[1]] for f in fits if f[0] <= chi2 + max(scale, 1e-300)]
    spacing = float(np.min(np.diff(x))) if x.size > 1 else 0.0
    vertex, vertex_err = _local_vertex(x, y, w, k, min_side, scale)
    if not math.isfinite(vertex):
        vertex = float(x[k])
    out.update(slope_left=float(c[1]), slope_left_error=float(math.sqrt(max(cov[1, 1], 0))),
               slope_right=float(c[2]), slope_right_error=float(math.sqrt(max(cov[2, 2], 0))),
               vertex=vertex,
               vertex_error=max(0.5 * float(max(near) - min(near)), vertex_err, 0.5 * spacing),
               chi2_dof=chi2 / dof if known else math.nan)
    sl, el = out["slope_left"], SIGNIFICANCE * out["slope_left_error"]
    sr, er = out["slope_right"], SIGNIFICANCE * out["slope_right_error"]
    closest = min(((abs(sl + el), el), (abs(sl - el), el), (abs(sr - er), er),
                   (abs(sr + er), er)), key=lambda p: p[0])
    record(margins, closest[0], closest[1], what="segment slopes vs 2 errors")
    if sl > el or sr < -er:
        out["verdict"] = DISAGREE
    elif sl < -el and sr > er:
        out["verdict"] = AGREE
    return out
