"""Where the force network changes: F̄m(ρ) maximizing B0, and inflection points ρ_c.

The paper finds F̄m(ρ), the threshold maximizing B0 at each ρ, and ρ_c, the inflection point
of ``B0(ρ; F̄m(ρ))``, which coincides with the inflection point of ``Z(ρ)``. Ensemble curves
are noisy, so the inflection is found on an explicitly smoothed curve:

``method="local-quadratic"`` (default)
    Local quadratic regression with Gaussian weights ``exp(-(x_i - x)**2 / (2 h**2))``
    (a Savitzky-Golay filter for unevenly spaced data) gives the slope ``y'(x)`` on a fine
    grid; the inflection point is the highest *significant* interior maximum of ``|y'|``
    (the point of steepest change, where ``y''`` changes sign), refined by a parabola
    through the three grid points around it. Significant: its prominence (height above the
    larger of the lowest ``|y'|`` on its left and on its right) exceeds
    :data:`INFLECTION_SIGNIFICANCE` standard errors of the smoothed slope, the noise being estimated
    from the residuals of the same smoother. Parameter: the bandwidth ``h`` in units of
    ``x`` (default :data:`DEFAULT_BANDWIDTH_FRACTION` of the range of ``x``). The search
    skips one bandwidth at each end, where a local fit sees data on one side only and its
    slope is noisiest. An inflection where ``|y'|`` is *smallest* (``y = x**3 + x``) is not
    a maximum of ``|y'|`` and is not reported.
``method="tanh"``
    Least-squares fit of ``y = c + a tanh((x - x0) / w)``; the inflection is ``x0``. No
    parameter; for curves that are sigmoidal over the whole range.

Tested on noisy tanh and logistic curves (``tests/test_measures_transitions.py``).
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError

__all__ = [
    "DEFAULT_BANDWIDTH_FRACTION",
    "INFLECTION_METHODS",
    "INFLECTION_SIGNIFICANCE",
    "maximizing_threshold",
    "local_quadratic",
    "inflection_point",
]

#: Default bandwidth of ``method="local-quadratic"``, as a fraction of the range of ``x``:
#: 0.05 is 0.014 in ρ over the snapshot range 0.62-0.90 (about three snapshots at the
#: default spacing of 0.005).
DEFAULT_BANDWIDTH_FRACTION = 0.05

#: Methods of :func:`inflection_point`.
INFLECTION_METHODS = ("local-quadratic", "tanh")

_FINE_POINTS = 601

#: An interior maximum of the smoothed ``|y'|`` counts as an inflection only if it stands
#: out by more than this many standard errors of the smoothed slope (see
#: :func:`inflection_point`).
INFLECTION_SIGNIFICANCE = 7.0


def maximizing_threshold(thresholds: np.ndarray, b0: np.ndarray) -> float | np.ndarray:
    """F̄m: the threshold at which B0 is largest.

    Parameters
    ----------
    thresholds : (T,) array_like of float
        Force thresholds F̄ [1].
    b0 : (T,) or (R, T) array_like of float
        B0 (or B0/N) at each threshold; one curve, or one per row (e.g. per ρ).

    Returns
    -------
    float or (R,) ndarray of float64
        ``thresholds[argmax(b0)]``, the first (smallest-index) of tied maxima; NaN entries of
        ``b0`` are ignored, and a curve that is all NaN gives NaN.

    References
    ----------
    L. Kondic et al., EPL 97, 54001 (2012), Fig. 4d.

    Examples
    --------
    >>> maximizing_threshold([0.0, 0.5, 1.0, 1.5], [10, 40, 30, 5])
    0.5
    """
    t = np.asarray(thresholds, dtype=np.float64)
    y = np.asarray(b0, dtype=np.float64)
    if t.ndim != 1 or t.size == 0:
        raise InputError(f"thresholds must be a non-empty 1-D array, got shape {t.shape}")
    if y.ndim not in (1, 2) or y.shape[-1] != t.size:
        raise InputError(f"b0 must have shape (T,) or (R, T) with T = {t.size}, got {y.shape}")
    rows = np.atleast_2d(y)
    ok = ~np.all(np.isnan(rows), axis=1)
    out = np.full(rows.shape[0], np.nan)
    if ok.any():
        out[ok] = t[np.nanargmax(rows[ok], axis=1)]
    return float(out[0]) if y.ndim == 1 else out


def _xy(x, y):
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.ndim != 1 or x.shape != y.shape:
        raise InputError(f"x and y must be 1-D arrays of the same length, got shapes "
                         f"{x.shape} and {y.shape}")
    keep = np.isfinite(x) & np.isfinite(y)
    x, y = x[keep], y[keep]
    if x.size < 5 or np.ptp(x) <= 0:
        raise InputError(f"need at least 5 finite points at 2 or more distinct x, got "
                         f"{x.size}")
    order = np.argsort(x, kind="stable")
    return x[order], y[order]


def _local_weights(x: np.ndarray, at: np.ndarray, h: float) -> np.ndarray:
    """(m, 3, n) linear weights: ``weights @ y`` gives the local quadratic's coefficients
    ``(c0, c1, c2)`` in the scaled variable ``u = (x - at) / h`` at each point of ``at``."""
    dx = x[None, :] - at[:, None]  # (m, n)
    w = np.exp(-0.5 * (dx / h) ** 2)
    u = dx / h  # scaled for conditioning
    wu = [w]
    for _ in range(4):
        wu.append(wu[-1] * u)  # w u**k, k = 0..4
    s = np.stack([q.sum(axis=1) for q in wu], axis=1)  # (m, 5)
    a = np.stack([s[:, 0:3], s[:, 1:4], s[:, 2:5]], axis=1)  # (m, 3, 3)
    design = np.stack(wu[:3], axis=1)  # (m, 3, n): X^T W
    try:
        return np.linalg.solve(a, design)
    except np.linalg.LinAlgError:
        raise InputError(f"bandwidth {h} is too small for the spacing of x: fewer than three "
                         f"points carry weight somewhere; use a larger bandwidth") from None


def local_quadratic(x: np.ndarray, y: np.ndarray, at: np.ndarray, *,
                    bandwidth: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gaussian-weighted local quadratic regression of ``y(x)``, evaluated at ``at``.

    Parameters
    ----------
    x, y : (n,) array_like of float
        Samples (any order; non-finite pairs are dropped).
    at : (m,) array_like of float
        Where to evaluate.
    bandwidth : float
        Standard deviation ``h`` of the Gaussian weights [units of x].

    Returns
    -------
    value, slope, curvature : (m,) ndarray of float64
        The fitted ``y``, ``dy/dx`` and ``d2y/dx2`` at each point.

    Examples
    --------
    A parabola is reproduced exactly:

    >>> x = np.linspace(0, 1, 11)
    >>> v, s, c = local_quadratic(x, 3 * x**2, [0.5], bandwidth=0.2)
    >>> [round(float(q[0]), 6) for q in (v, s, c)]
    [0.75, 3.0, 6.0]
    """
    x, y = _xy(x, y)
    h = _bandwidth(bandwidth)
    at = np.atleast_1d(np.asarray(at, dtype=np.float64))
    coef = _local_weights(x, at, h) @ y
    return coef[:, 0], coef[:, 1] / h, 2.0 * coef[:, 2] / h**2


def _bandwidth(bandwidth) -> float:
    h = float(bandwidth)
    if not (np.isfinite(h) and h > 0):
        raise InputError(f"bandwidth must be a finite number > 0 [units of x], got {bandwidth}")
    return h


def _tanh_fit(x, y, guess):
    from scipy.optimize import curve_fit

    def model(x, c, a, x0, w):
        return c + a * np.tanh((x - x0) / w)

    span = float(np.ptp(x))
    a0 = 0.5 * (y[-1] - y[0]) or 0.5 * float(np.ptp(y)) or 1.0
    p0 = [0.5 * (y[-1] + y[0]), a0, guess, 0.1 * span]
    try:
        p, _ = curve_fit(model, x, y, p0=p0, maxfev=20000)
    except (RuntimeError, ValueError):
        return float("nan")
    x0 = float(p[2])
    return x0 if x[0] < x0 < x[-1] else float("nan")


def inflection_point(x: np.ndarray, y: np.ndarray, *, method: str = "local-quadratic",
                     bandwidth: float | None = None) -> float:
    """Inflection point of a noisy curve ``y(x)``, e.g. ρ_c of ``B0(ρ; F̄m(ρ))`` or ``Z(ρ)``.

    Parameters
    ----------
    x, y : (n,) array_like of float
        The curve (any order; NaN pairs are dropped; at least 5 points).
    method : {"local-quadratic", "tanh"}, optional
        Smoothing (module docstring): local quadratic regression (default) or a tanh fit.
    bandwidth : float, optional
        ``"local-quadratic"`` only: Gaussian bandwidth [units of x]; default
        ``DEFAULT_BANDWIDTH_FRACTION * (max(x) - min(x))``.

    Returns
    -------
    float
        ``"local-quadratic"``: the ``x`` of the highest significant interior maximum of the
        smoothed ``|y'|`` (module docstring), searched in ``[min(x) + h, max(x) - h]``;
        NaN when there is none: no inflection in range (``exp``, ``x**2``, a line or a
        constant with noise, a step centred outside the range or within ``h`` of an
        end), or one hidden by the noise. ``"tanh"``: the fitted centre, NaN when the fit
        fails or the centre is outside the range of ``x``; the fit returns a centre for
        any curve it can fit, inflection or not, so check it against the default.

    References
    ----------
    L. Kondic et al., EPL 97, 54001 (2012): ρ_c from the inflection points of
    ``B0(ρ; F̄m(ρ))`` and ``Z(ρ)``.

    Examples
    --------
    >>> x = np.linspace(0.62, 0.90, 57)
    >>> round(inflection_point(x, np.tanh((x - 0.8) / 0.02)), 4)
    0.8
    """
    if method not in INFLECTION_METHODS:
        raise InputError(f"method must be one of {', '.join(INFLECTION_METHODS)}, got "
                         f"{method!r}")
    x, y = _xy(x, y)
    span = float(x[-1] - x[0])
    if bandwidth is None:
        bandwidth = DEFAULT_BANDWIDTH_FRACTION * span
    elif method == "tanh":
        raise InputError("bandwidth applies to method='local-quadratic' only")
    lo, hi = x[0] + bandwidth, x[-1] - bandwidth
    if method == "local-quadratic" and not lo < hi:
        raise InputError(f"bandwidth {bandwidth} leaves no interior to search: it must be "
                         f"below half the range of x ({0.5 * span})")
    if not lo < hi:
        lo, hi = x[0], x[-1]
    guess = _steepest_interior(x, y, np.linspace(lo, hi, _FINE_POINTS), _bandwidth(bandwidth))
    if method == "local-quadratic":
        return guess
    return _tanh_fit(x, y, guess if np.isfinite(guess) else 0.5 * (x[0] + x[-1]))


def _steepest_interior(x: np.ndarray, y: np.ndarray, fine: np.ndarray, h: float) -> float:
    """The highest significant interior maximum of the smoothed ``|y'|`` on ``fine``
    (parabola-refined), NaN if there is none.

    A local maximum is *significant* when its prominence (its height above the larger of
    the lowest ``|y'|`` to its left and to its right) exceeds :data:`INFLECTION_SIGNIFICANCE` standard
    errors of the smoothed slope there (noise from the residuals of the same smoother) and
    ``1e-3`` of the largest ``|y'|`` (round-off of noise-free data)."""
    weights = _local_weights(x, fine, h)
    slope_w = weights[:, 1, :] / h  # (m, n)
    mag = np.abs(slope_w @ y)
    at_data = _local_weights(x, x, h)[:, 0, :]  # hat matrix of the smoothed values
    dof = x.size - float(np.trace(at_data))
    resid = y - at_data @ y
    sigma = float(np.sqrt(np.sum(resid**2) / dof)) if dof > 0 else 0.0
    se = sigma * np.sqrt(np.sum(slope_w**2, axis=1))
    inner = np.arange(1, mag.size - 1)
    peaks = inner[(mag[inner] > mag[inner - 1]) & (mag[inner] >= mag[inner + 1])]
    if peaks.size == 0:
        return float("nan")
    left_min = np.minimum.accumulate(mag)
    right_min = np.minimum.accumulate(mag[::-1])[::-1]
    prominence = mag[peaks] - np.maximum(left_min[peaks], right_min[peaks])
    ok = (prominence > INFLECTION_SIGNIFICANCE * se[peaks]) & (prominence > 1e-3 * mag.max())
    if not ok.any():
        return float("nan")
    peaks = peaks[ok]
    k = int(peaks[np.argmax(mag[peaks])])
    y0, y1, y2 = mag[k - 1], mag[k], mag[k + 1]
    denom = y0 - 2.0 * y1 + y2
    shift = 0.5 * (y0 - y2) / denom if denom < 0 else 0.0
    return float(fine[k] + shift * (fine[1] - fine[0]))
