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
           "half_height_width", "peak_position", "interior_extremum", "local_minimum",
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


def local_minimum(x: np.ndarray, y: np.ndarray, se: np.ndarray, *, window: tuple,
                  half_width: float, bandwidth: float, margins: list | None = None) -> dict:
    """Does ``y(x)`` fall and then rise inside ``window``: a parabola around its lowest point.

    The candidate is the lowest point, inside ``window``, of ``y`` smoothed by a Gaussian
    local quadratic (:func:`forcetopo.measures.local_quadratic`, ``bandwidth`` in units of
    x). A weighted parabola ``c0 + c1 u + c2 u**2`` (``u = x - x_candidate``; weights
    1/se**2, equal weights if an s.e. is unknown or zero; covariance scaled by
    ``max(1, chi2/dof)``) is fitted to the points within ``half_width`` of the candidate.
    The curve has a minimum there when the parabola's slope is negative at the span's left
    end and positive at its right end, each beyond ``SIGNIFICANCE`` errors. Either slope
    can have the wrong sign (a curve that is still falling, or flattens out, near its lowest
    point), so unlike the rise after the lowest point (never negative) the test can fail.

    Returns
    -------
    dict
        ``verdict`` (``agree``: both slopes significant with the right sign; ``disagree``:
        one significant with the wrong sign, or the candidate within ``half_width / 2`` of a
        window end, where the curve does not turn inside the window; ``not yet`` otherwise
        or with fewer than 4 points in the span), ``slope_left``, ``slope_left_error``,
        ``slope_right``, ``slope_right_error`` [units of y per unit of x], ``vertex`` and
        ``vertex_error`` (the parabola's minimum and its propagated error, NaN unless
        ``c2 > 0``) [units of x], ``candidate``, ``chi2_dof``.
    """
    from ..measures import local_quadratic

    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    se = np.asarray(se, dtype=np.float64)
    out = {"verdict": NOT_YET, "slope_left": math.nan, "slope_left_error": math.nan,
           "slope_right": math.nan, "slope_right_error": math.nan, "vertex": math.nan,
           "vertex_error": math.nan, "candidate": math.nan, "chi2_dof": math.nan}
    ok = np.isfinite(x) & np.isfinite(y)
    x, y, se = x[ok], y[ok], se[ok]
    lo, hi = window
    inside = (x >= lo - 1e-9) & (x <= hi + 1e-9)
    if inside.sum() < 4:
        return out
    smooth = local_quadratic(x, y, x[inside], bandwidth=bandwidth)[0]
    xc = float(x[inside][int(np.argmin(smooth))])
    out["candidate"] = xc
    span = np.abs(x - xc) <= half_width + 1e-9
    if span.sum() < 4:
        return out
    xs, ys, ss = x[span], y[span], se[span]
    known = bool(np.all(np.isfinite(ss) & (ss > 0)))
    w = 1.0 / ss ** 2 if known else np.ones_like(ys)
    u = xs - xc
    a = np.stack([np.ones_like(u), u, u ** 2], axis=1)
    aw = a * w[:, None]
    try:
        cov = np.linalg.inv(a.T @ aw)
    except np.linalg.LinAlgError:
        return out
    c = cov @ (aw.T @ ys)
    dof = max(1, xs.size - 3)
    chi2 = float(np.sum(w * (ys - a @ c) ** 2) / dof)
    cov = cov * (max(1.0, chi2) if known else chi2)
    out["chi2_dof"] = chi2 if known else math.nan
    for name, end in (("left", float(u.min())), ("right", float(u.max()))):
        g = np.array([0.0, 1.0, 2.0 * end])
        out[f"slope_{name}"] = float(g @ c)
        out[f"slope_{name}_error"] = float(math.sqrt(max(g @ cov @ g, 0.0)))
    if c[2] > 0:
        g = np.array([0.0, -1.0 / (2 * c[2]), c[1] / (2 * c[2] ** 2)])
        out["vertex"] = float(xc - c[1] / (2 * c[2]))
        out["vertex_error"] = float(math.sqrt(max(g @ cov @ g, 0.0)))
    sl, el = out["slope_left"], SIGNIFICANCE * out["slope_left_error"]
    sr, er = out["slope_right"], SIGNIFICANCE * out["slope_right_error"]
    closest = min(((abs(sl + el), el), (abs(sl - el), el), (abs(sr - er), er),
                   (abs(sr + er), er)), key=lambda p: p[0])
    record(margins, closest[0], closest[1], what="slopes around the minimum vs 2 errors")
    at_end = min(xc - lo, hi - xc) < 0.5 * half_width - 1e-9
    if at_end or sl > el or sr < -er:
        out["verdict"] = DISAGREE
    elif sl < -el and sr > er:
        out["verdict"] = AGREE
    return out
