"""F̄m and inflection points, on analytic curves with noise (the stated tolerances)."""

import numpy as np
import pytest

from forcetopo.errors import InputError
from forcetopo.measures import inflection_point, local_quadratic, maximizing_threshold

RHO = np.round(np.arange(0.62, 0.90 + 1e-9, 0.005), 10)  # the default snapshot grid


def test_maximizing_threshold():
    t = np.array([0.0, 0.5, 1.0, 1.5])
    assert maximizing_threshold(t, [1, 4, 4, 2]) == 0.5  # first of tied maxima
    grid = np.array([[1, 2, 3, 0], [5, 1, 1, 1], [np.nan] * 4, [np.nan, 1, 2, np.nan]])
    out = maximizing_threshold(t, grid)
    assert out[:2].tolist() == [1.0, 0.0] and np.isnan(out[2]) and out[3] == 1.0
    # a Gaussian peak at 1.4 sampled on the default grid
    t = np.round(np.arange(0, 4.001, 0.02), 10)
    assert maximizing_threshold(t, np.exp(-(t - 1.4) ** 2)) == pytest.approx(1.4)


def test_local_quadratic_exact_on_quadratics():
    rng = np.random.default_rng(0)
    x = np.sort(rng.uniform(0, 1, 40))
    y = 2 - 3 * x + 5 * x**2
    at = np.linspace(0.1, 0.9, 7)
    v, s, c = local_quadratic(x, y, at, bandwidth=0.1)
    assert v == pytest.approx(2 - 3 * at + 5 * at**2)
    assert s == pytest.approx(-3 + 10 * at)
    assert c == pytest.approx(np.full(7, 10.0))


@pytest.mark.parametrize("method, curves, tol_noise_2pct, tol_noise_5pct",
                         [("local-quadratic", 200, 0.005, 0.02), ("tanh", 40, 0.003, 0.007)])
def test_inflection_of_noisy_tanh(method, curves, tol_noise_2pct, tol_noise_5pct):
    """Random tanh steps (centre 0.74-0.84, width 0.01-0.04) on the 57-point ρ grid,
    noise 2 % and 5 % of the step height: every recovered centre within the tolerance
    (measured over 200 curves each: max error 0.0046 / 0.016 local-quadratic,
    0.0023 / 0.0052 tanh). At 5 % noise local-quadratic finds no significant inflection
    in 2 of 200 (wide steps, w near 0.04): NaN, never a wrong value."""
    for noise, tol in ((0.02, tol_noise_2pct), (0.05, tol_noise_5pct)):
        errors = []
        for seed in range(curves):
            rng = np.random.default_rng(seed)
            x0, w = rng.uniform(0.74, 0.84), rng.uniform(0.01, 0.04)
            y = 0.5 + 0.5 * np.tanh((RHO - x0) / w) + rng.normal(0, noise, RHO.size)
            errors.append(abs(inflection_point(RHO, y, method=method) - x0))
        errors = np.array(errors)
        missed = np.isnan(errors).sum()
        assert missed <= (2 if noise == 0.05 and method == "local-quadratic" else 0)
        assert np.nanmax(errors) < tol


def test_inflection_of_noisy_logistic_and_falling_curves():
    rng = np.random.default_rng(1)
    for _ in range(20):
        x0 = rng.uniform(0.76, 0.82)
        y = 4.0 / (1 + np.exp(-60 * (RHO - x0))) + rng.normal(0, 0.08, RHO.size)  # Z-like
        assert inflection_point(RHO, y) == pytest.approx(x0, abs=0.005)
        assert inflection_point(RHO, -y) == pytest.approx(x0, abs=0.005)  # falling
        assert inflection_point(RHO[::-1], y[::-1]) == pytest.approx(x0, abs=0.005)


def test_no_interior_inflection_is_nan():
    assert np.isnan(inflection_point(RHO, np.exp(5 * RHO)))
    assert np.isnan(inflection_point(RHO, RHO**2))


def test_nan_points_are_dropped():
    y = np.tanh((RHO - 0.8) / 0.02)
    y[[3, 30, 40]] = np.nan
    assert inflection_point(RHO, y) == pytest.approx(0.8, abs=1e-3)


def test_validation():
    with pytest.raises(InputError, match="method must be"):
        inflection_point(RHO, RHO, method="spline")
    with pytest.raises(InputError, match="at least 5"):
        inflection_point([1, 2, 3], [1, 2, 3])
    with pytest.raises(InputError, match="same length"):
        inflection_point(RHO, RHO[:-1])
    with pytest.raises(InputError, match="no interior"):
        inflection_point(RHO, RHO, bandwidth=0.2)
    with pytest.raises(InputError, match="bandwidth applies"):
        inflection_point(RHO, RHO, method="tanh", bandwidth=0.01)
    with pytest.raises(InputError, match="too small"):
        local_quadratic([0, 0.1, 0.2, 10, 10.1], [0, 1, 2, 3, 4], [5.0], bandwidth=0.01)
    with pytest.raises(InputError, match="bandwidth must be"):
        local_quadratic(RHO, RHO, [0.7], bandwidth=0.0)
    with pytest.raises(InputError, match="shape"):
        maximizing_threshold([0, 1], [1, 2, 3])


def _noisy(rng, y, frac):
    return y + rng.normal(0, frac * np.ptp(y), y.size)


def test_cubic_inflection_where_the_slope_is_steepest():
    """y = u - 0.3 u^3, u = (ρ - x0)/0.1: y'' changes sign at x0, where |y'| is largest."""
    errors = []
    for seed in range(20):
        rng = np.random.default_rng(seed)
        x0 = rng.uniform(0.74, 0.84)
        u = (RHO - x0) / 0.1
        y = u - 0.3 * u**3
        assert inflection_point(RHO, y) == pytest.approx(x0, abs=1e-3)
        errors.append(abs(inflection_point(RHO, _noisy(rng, y, 0.01)) - x0))
    assert not np.isnan(errors).any()
    assert max(errors) < 0.03  # a broad slope maximum: the error is a fraction of its width


def test_cubic_with_the_slope_smallest_at_the_inflection_is_not_reported():
    # y = u^3 + 0.2 u: an inflection at x0, but |y'| is *smallest* there; ρ_c is the
    # steepest point ("the network evolves the fastest"), and here that is an end: NaN
    u = (RHO - 0.79) / 0.1
    assert np.isnan(inflection_point(RHO, u**3 + 0.2 * u))


def test_uneven_spacing():
    errors = []
    for seed in range(30):
        rng = np.random.default_rng(seed)
        x = np.sort(rng.uniform(0.62, 0.90, 57))
        x0 = rng.uniform(0.74, 0.84)
        y = np.tanh((x - x0) / 0.02) + rng.normal(0, 0.04, x.size)  # 2 % of the step
        errors.append(abs(inflection_point(x, y) - x0))
    assert not np.isnan(errors).any() and max(errors) < 0.01
    # a gap in the data next to the step
    x = np.concatenate([np.linspace(0.62, 0.76, 20), np.linspace(0.78, 0.90, 40)])
    assert inflection_point(x, np.tanh((x - 0.8) / 0.02)) == pytest.approx(0.8, abs=1e-3)


@pytest.mark.parametrize("name", ["constant", "line", "exp", "parabola", "step beyond range",
                                  "step within a bandwidth of the end"])
def test_noisy_curves_without_interior_inflection_are_nan(name):
    """Noise 2 % of the curve's range: not a single spurious inflection in 20 curves (a
    line's wiggles are the hardest case: the largest of 200 stands out by 6.3 standard
    errors, INFLECTION_SIGNIFICANCE is 7)."""
    found = []
    for seed in range(20):
        rng = np.random.default_rng(seed)
        y = {"constant": np.ones_like(RHO), "line": RHO, "exp": np.exp(10 * RHO),
             "parabola": (RHO - 0.6) ** 2,
             "step beyond range": np.tanh((RHO - rng.uniform(0.92, 1.0)) / 0.04),
             "step within a bandwidth of the end": np.tanh((RHO - 0.89) / 0.02)}[name]
        y = y + rng.normal(0, 0.02 * (np.ptp(y) or 1.0), y.size)
        found.append(inflection_point(RHO, y))
    assert np.isnan(found).all(), found
