"""White-light fading of the fringe contrast (``fringe_decay``): the model against a numerical
average over a band of wavelengths, the compiled kernels against finite differences, and the
solver's recovery of loads from a faded photo (a monochrome model fits it worse)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from forcetopo.errors import InputError
from forcetopo.photo.solve._fit_kernels import candidate_costs, pixel_cost, pixel_normal_equations
from forcetopo.photo.render.fringe import fringe_base, fringe_slope
from forcetopo.photo.solve.packing_fit import model_image, solve_packing
from forcetopo.photo.render.stress import fringe_intensity
from photo_cases import FSIGMA, M_PER_PX, disk_row, row_loads


def test_fade_is_the_average_over_a_gaussian_band():
    """sin^2(pi N k / k0) averaged over wavenumbers k ~ N(k0, (b k0)^2) is the faded model
    with decay = 2 pi^2 b^2."""
    b = 0.08
    k = np.linspace(1 - 8 * b, 1 + 8 * b, 4001)
    w = np.exp(-0.5 * ((k - 1) / b) ** 2)
    w /= w.sum()
    orders = np.linspace(0, 4, 41)
    avg = np.array([np.sum(w * np.sin(math.pi * n * k) ** 2) for n in orders])
    np.testing.assert_allclose(fringe_base(math.pi * orders, 2 * math.pi ** 2 * b ** 2), avg,
                               atol=1e-6)
    # high orders fade to the mean level
    assert abs(fringe_base(math.pi * 20.0, 2 * math.pi ** 2 * b ** 2) - 0.5) < 1e-6


def test_slope_matches_finite_differences_and_zero_decay_is_monochrome():
    delta = np.linspace(1.0, 600.0, 200)
    c = math.pi / FSIGMA
    h = 1e-4
    for decay in (0.0, 0.3, 2.0):
        fd = (fringe_base(c * (delta + h), decay) - fringe_base(c * (delta - h), decay)) / (2 * h)
        np.testing.assert_allclose(fringe_slope(c * delta, c, decay), fd, rtol=1e-5, atol=1e-9)
    np.testing.assert_allclose(fringe_intensity(delta, FSIGMA, "dark", decay=0.0),
                               np.sin(c * delta) ** 2, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(fringe_intensity(delta, FSIGMA, "light", decay=0.5),
                               1 - fringe_base(c * delta, 0.5))
    with pytest.raises(InputError, match="decay"):
        fringe_intensity(delta, FSIGMA, decay=-1.0)


@pytest.mark.parametrize("dark", [True, False])
def test_kernels_with_decay_match_finite_differences(dark):
    rng = np.random.default_rng(5)
    P, k = 300, 4
    DT, ST = rng.normal(0, 1.0, (P, k)), rng.normal(0, 0.5, (P, k))
    q, obs = rng.normal(0, 0.8, k), rng.uniform(0, 1, P)
    gain, offset, c, decay = 0.7, 0.05, 1.3, 0.4

    def model(theta):
        base = fringe_base(c * np.hypot(DT @ theta[:k], 2 * ST @ theta[:k]), decay)
        return theta[k + 1] + theta[k] * (base if dark else 1 - base)

    theta = np.concatenate([q, [gain, offset]])
    J = np.column_stack([(model(theta + 1e-6 * e) - model(theta - 1e-6 * e)) / 2e-6
                         for e in np.eye(theta.size)])
    r = model(theta) - obs
    JtJ, Jtr = np.empty((k + 2, k + 2)), np.empty(k + 2)
    cost = pixel_normal_equations(DT, ST, obs, q, gain, offset, c, dark, True, JtJ, Jtr, decay)
    assert cost == pytest.approx(r @ r, rel=1e-10)
    assert pixel_cost(DT, ST, obs, q, gain, offset, c, dark, decay) == pytest.approx(r @ r,
                                                                                    rel=1e-10)
    np.testing.assert_allclose(JtJ, J.T @ J, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(Jtr, J.T @ r, rtol=1e-5, atol=1e-6)
    costs = candidate_costs(DT, ST, obs, q[:, None], gain, offset, c, dark, False, 1.0, decay)
    assert costs[0] == pytest.approx(r @ r, rel=1e-10)


def test_faded_photo_recovered_with_its_decay():
    centers, radii, contacts = disk_row()
    fn, ft = row_loads(contacts, 0.8)
    decay = 0.5
    image = model_image((100, 260), centers, radii, contacts, fn, ft, fsigma=FSIGMA,
                        m_per_px=M_PER_PX, field="dark", gain=0.8, offset=0.1,
                        fringe_decay=decay)
    image = np.nan_to_num(image, nan=0.0) + np.random.default_rng(0).normal(0, 0.02,
                                                                            image.shape)
    kw = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, field="dark", fit_gain=True)
    sol = solve_packing(image, centers, radii, contacts, fringe_decay=decay, **kw)
    assert np.max(np.hypot(sol.fn - fn, sol.ft - ft)) / np.mean(fn) < 0.03
    mono = solve_packing(image, centers, radii, contacts, **kw)
    assert np.median(mono.r2) < np.median(sol.r2) - 0.01
