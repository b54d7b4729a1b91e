"""The force solver's compiled pixel kernels and its bounded Levenberg-Marquardt, against
independent NumPy and SciPy computations on random inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import least_squares

from forcetopo.photo.solve._fit_kernels import candidate_costs, pixel_cost, pixel_normal_equations
from forcetopo.photo.solve.disk_fit import _box_lm, _resolvable_load


def random_problem(seed, pixels=300, k=5):
    rng = np.random.default_rng(seed)
    DT = rng.normal(0, 1.0, (pixels, k))
    ST = rng.normal(0, 0.5, (pixels, k))
    q = rng.normal(0, 0.6, k)
    obs = rng.uniform(0, 1, pixels)
    return DT, ST, q, obs


def numpy_model(DT, ST, q, gain, offset, c, dark):
    """Intensity and its Jacobian over (q, gain, offset) by central differences."""
    def intensity(theta):
        d, s = DT @ theta[:-2], ST @ theta[:-2]
        sin2 = np.sin(c * np.hypot(d, 2 * s)) ** 2
        base = sin2 if dark else 1 - sin2
        return theta[-1] + theta[-2] * base

    theta = np.concatenate([q, [gain, offset]])
    h = 1e-6
    J = np.column_stack([(intensity(theta + h * e) - intensity(theta - h * e)) / (2 * h)
                         for e in np.eye(theta.size)])
    return intensity(theta), J


@pytest.mark.parametrize("dark", [True, False])
@pytest.mark.parametrize("seed", range(4))
def test_normal_equations_match_finite_differences(dark, seed):
    DT, ST, q, obs = random_problem(seed)
    gain, offset, c = 0.7, 0.05, 1.3
    model, J = numpy_model(DT, ST, q, gain, offset, c, dark)
    r = model - obs
    for fit_gain, cols in ((True, slice(None)), (False, slice(0, q.size))):
        kk = q.size + 2 if fit_gain else q.size
        JtJ, Jtr = np.empty((kk, kk)), np.empty(kk)
        cost = pixel_normal_equations(DT, ST, obs, q, gain, offset, c, dark, fit_gain, JtJ,
                                      Jtr)
        Jc = J[:, cols]
        np.testing.assert_allclose(cost, r @ r, rtol=1e-12)
        np.testing.assert_allclose(JtJ, Jc.T @ Jc, rtol=1e-6, atol=1e-6 * np.abs(JtJ).max())
        np.testing.assert_allclose(Jtr, Jc.T @ r, rtol=1e-6, atol=1e-6 * np.abs(Jtr).max())
        assert np.allclose(JtJ, JtJ.T)
    assert pixel_cost(DT, ST, obs, q, gain, offset, c, dark) == pytest.approx(r @ r, rel=1e-12)


def test_normal_equations_at_zero_load_are_finite():
    DT, ST, _, obs = random_problem(7)
    q = np.zeros(DT.shape[1])
    JtJ, Jtr = np.empty((7, 7)), np.empty(7)
    cost = pixel_normal_equations(DT, ST, obs, q, 1.0, 0.0, 1.0, True, True, JtJ, Jtr)
    assert np.isfinite(cost) and np.isfinite(JtJ).all()
    # no load: the intensity does not depend on the loads to first order
    np.testing.assert_array_equal(JtJ[:5, :5], 0.0)
    assert JtJ[6, 6] == obs.size  # d/doffset = 1 on every pixel


@pytest.mark.parametrize("fit_gain", [True, False])
def test_candidate_costs_match_numpy(fit_gain):
    DT, ST, _, obs = random_problem(3)
    rng = np.random.default_rng(11)
    trial = rng.normal(0, 0.8, (DT.shape[1], 40))
    gain, offset, c = 0.8, 0.1, 1.1
    base = np.sin(c * np.hypot(DT @ trial, 2 * ST @ trial)) ** 2
    if fit_gain:  # least-squares gain (in [0, 0.5]) and offset of each candidate
        from scipy.optimize import lsq_linear

        expected = []
        for j in range(trial.shape[1]):
            A = np.column_stack([base[:, j], np.ones(obs.size)])
            coef = lsq_linear(A, obs, bounds=([0, -np.inf], [0.5, np.inf]), tol=1e-12).x
            expected.append(np.sum((A @ coef - obs) ** 2))
    else:
        expected = np.sum((offset + gain * base - obs[:, None]) ** 2, axis=0)
    got = candidate_costs(DT, ST, obs, trial, gain, offset, c, True, fit_gain, 0.5)
    np.testing.assert_allclose(got, expected, rtol=1e-7)
    # only the best few wanted: those exact and first in the same order, the others stopped
    # (inf) or exact, and stopped only where their cost is above the keep-th best
    expected = np.asarray(expected)
    for keep in (1, 5):
        bounded = candidate_costs(DT, ST, obs, trial, gain, offset, c, True, fit_gain, 0.5,
                                  0.0, keep)
        first = np.argsort(got, kind="stable")[:keep]
        assert np.array_equal(np.argsort(bounded, kind="stable")[:keep], first)
        assert np.array_equal(bounded[first], got[first])
        done = np.isfinite(bounded)
        assert np.array_equal(bounded[done], got[done])
        assert np.all(expected[~done] > np.sort(expected)[keep - 1])


def test_candidate_costs_bound_stops_most_candidates_far_from_the_best():
    # candidates at a tenth to ten times the true loads of a noiseless "photo", in order:
    # the best is the truth, and every candidate after it (scored against a bound of 0)
    # stops
    DT, ST, q, _ = random_problem(5, pixels=600)
    c = 1.1
    obs = np.sin(c * np.hypot(DT @ q, 2 * ST @ q)) ** 2
    trial = q[:, None] * np.geomspace(0.1, 10, 41)[None, :]
    for fit_gain in (False, True):
        got = candidate_costs(DT, ST, obs, trial, 1.0, 0.0, c, True, fit_gain, 1.0, 0.0, 1)
        assert np.argmin(got) == 20 and got[20] == pytest.approx(0.0, abs=1e-12)
        assert np.all(np.isinf(got[21:]))


def exponential_problem(seed):
    """y = a exp(-b t) + c with noise; the bound on c active (truth below it)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 4, 60)
    y = 2.0 * np.exp(-1.3 * t) - 0.2 + rng.normal(0, 0.02, t.size)

    def fun(p):
        return p[0] * np.exp(-p[1] * t) + p[2] - y

    def jac(p):
        e = np.exp(-p[1] * t)
        return np.column_stack([e, -p[0] * t * e, np.ones_like(t)])

    return fun, jac


@pytest.mark.parametrize("seed", range(3))
def test_box_lm_matches_scipy_with_an_active_bound(seed):
    fun, jac = exponential_problem(seed)
    lo, hi = np.array([0.0, 0.0, 0.0]), np.array([10.0, 5.0, 1.0])
    x0 = np.array([1.0, 0.5, 0.5])

    def normal(p):
        r, J = fun(p), jac(p)
        return float(r @ r), J.T @ J, J.T @ r

    x, converged, nfev = _box_lm(normal, lambda p: float(np.sum(fun(p) ** 2)), x0, lo, hi,
                                 200)
    ref = least_squares(fun, x0, jac=jac, bounds=(lo, hi), method="trf", xtol=1e-12,
                        ftol=1e-12, gtol=1e-12)
    assert converged and nfev < 200
    assert x[2] == 0.0  # held at its bound
    np.testing.assert_allclose(x, ref.x, rtol=1e-5, atol=1e-7)
    assert np.sum(fun(x) ** 2) <= np.sum(fun(ref.x) ** 2) * (1 + 1e-8)


def test_box_lm_stops_at_max_nfev_unconverged():
    fun, jac = exponential_problem(0)

    def normal(p):
        r, J = fun(p), jac(p)
        return float(r @ r), J.T @ J, J.T @ r

    x, converged, nfev = _box_lm(normal, lambda p: float(np.sum(fun(p) ** 2)),
                                 np.array([0.1, 3.0, 0.5]), np.full(3, -np.inf),
                                 np.full(3, np.inf), 3)
    assert not converged and nfev <= 3 and np.isfinite(x).all()


def test_resolvable_load_is_two_sampling_steps_at_half_a_radius():
    radius, stride = 120.0, 3
    load = _resolvable_load(radius, stride) * radius  # in pixels (force / (fsigma m_per_px))
    d = radius / 2
    assert math.pi * d ** 2 / (2 * load) == pytest.approx(2 * stride)
    assert _resolvable_load(radius, 1) == pytest.approx(3 * _resolvable_load(radius, 3))


@pytest.mark.parametrize("dark", [True, False])
@pytest.mark.parametrize("sigma", [0.0, 0.8, 1.5])
def test_blurred_normal_equations_match_scipy_blur_and_finite_differences(dark, sigma):
    """The blurred kernel against the model blurred by scipy.ndimage.gaussian_filter
    (mode "nearest") on the grid, its Jacobian by central differences of that."""
    rows_n, cols_n, k = 13, 11, 4
    rng = np.random.default_rng(int(10 * sigma) + dark)
    DT = rng.normal(0, 1.0, (rows_n * cols_n, k))
    ST = rng.normal(0, 0.5, (rows_n * cols_n, k))
    q = rng.normal(0, 0.6, k)
    for sel in (np.sort(rng.choice(rows_n * cols_n, 60, replace=False)).astype(np.int64),
                # compact, in a corner: the passes are formed only where the next reads
                np.flatnonzero((np.arange(rows_n * cols_n) // cols_n >= 7)
                               & (np.arange(rows_n * cols_n) % cols_n <= 4))):
        check_blurred_normal_equations(DT, ST, rows_n, cols_n, sel, q, dark, sigma,
                                       rng.uniform(0, 1, sel.size))


def check_blurred_normal_equations(DT, ST, rows_n, cols_n, sel, q, dark, sigma, obs):
    from scipy import ndimage

    from forcetopo.photo.solve._fit_kernels import blurred_normal_equations
    from forcetopo.photo.solve.contact_start import _gaussian_taps

    k = q.size
    gain, offset, c = 0.7, 0.05, 1.3

    def intensity(theta):
        d, s = DT @ theta[:-2], ST @ theta[:-2]
        sin2 = np.sin(c * np.hypot(d, 2 * s)) ** 2
        base = (sin2 if dark else 1 - sin2).reshape(rows_n, cols_n)
        if sigma > 0:
            base = ndimage.gaussian_filter(base, sigma, mode="nearest")
        return theta[-1] + theta[-2] * base.ravel()[sel]

    theta = np.concatenate([q, [gain, offset]])
    h = 1e-6
    J = np.column_stack([(intensity(theta + h * e) - intensity(theta - h * e)) / (2 * h)
                         for e in np.eye(theta.size)])
    r = intensity(theta) - obs
    taps = _gaussian_taps(sigma)
    for fit_gain, cols in ((True, slice(None)), (False, slice(0, k))):
        kk = k + 2 if fit_gain else k
        JtJ, Jtr = np.empty((kk, kk)), np.empty(kk)
        cost = blurred_normal_equations(DT, ST, rows_n, cols_n, sel, obs, q, gain, offset, c,
                                        dark, fit_gain, taps, 0.0, True, JtJ, Jtr)
        Jc = J[:, cols]
        np.testing.assert_allclose(cost, r @ r, rtol=1e-12)
        np.testing.assert_allclose(JtJ, Jc.T @ Jc, rtol=1e-6, atol=1e-6 * np.abs(JtJ).max())
        np.testing.assert_allclose(Jtr, Jc.T @ r, rtol=1e-6, atol=1e-6 * np.abs(Jtr).max())
    only = blurred_normal_equations(DT, ST, rows_n, cols_n, sel, obs, q, gain, offset, c, dark,
                                    False, taps, 0.0, False, np.empty((0, 0)), np.empty(0))
    assert only == pytest.approx(r @ r, rel=1e-12)


def test_polynomial_sine_matches_numpy_to_rounding():
    # the kernels' sin^2 and sin 2x (range reduction by pi, Taylor polynomials) against
    # NumPy's sine over the phases a disk can hold, up to 1e6 radians
    import numba

    from forcetopo.photo.solve._fit_kernels import _sin2, _sin2_sin2x

    @numba.njit
    def both(x):
        out = np.empty((x.size, 3))
        for i in range(x.size):
            out[i, 0] = _sin2(x[i])
            out[i, 1], out[i, 2] = _sin2_sin2x(x[i])
        return out

    rng = np.random.default_rng(2)
    x = np.concatenate([rng.uniform(0, 60, 20000), rng.uniform(-60, 0, 2000),
                        np.geomspace(1e-12, 1e6, 2000), np.arange(-40, 41) * math.pi / 2])
    got = both(x)
    np.testing.assert_allclose(got[:, 0], np.sin(x) ** 2, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(got[:, 0], got[:, 1])
    np.testing.assert_allclose(got[:, 2], np.sin(2 * x), rtol=0, atol=1e-15)
    assert np.isnan(both(np.array([np.nan, np.inf]))).all()


@pytest.mark.parametrize("dark", [True, False])
@pytest.mark.parametrize("sigma", [0.0, 0.8, 1.5])
def test_blurred_bases_match_scipy_blur(dark, sigma):
    """The batched kernel's base of each candidate against the model blurred by
    scipy.ndimage.gaussian_filter (mode "nearest") on the grid, at the fitted pixels."""
    from scipy import ndimage

    from forcetopo.photo.solve._fit_kernels import blurred_bases
    from forcetopo.photo.solve.contact_start import _gaussian_taps

    rows_n, cols_n, k, n_cand, c = 14, 12, 4, 7, 1.3
    rng = np.random.default_rng(int(10 * sigma) + 3 * dark)
    DT = rng.normal(0, 1.0, (rows_n * cols_n, k))
    ST = rng.normal(0, 0.5, (rows_n * cols_n, k))
    trial = rng.normal(0, 0.8, (k, n_cand)) * np.geomspace(0.1, 10.0, n_cand)
    for sel in (np.sort(rng.choice(rows_n * cols_n, 70, replace=False)).astype(np.int64),
                np.flatnonzero((np.arange(rows_n * cols_n) // cols_n <= 5)
                               & (np.arange(rows_n * cols_n) % cols_n >= 6))):
        got = blurred_bases(DT, ST, rows_n, cols_n, sel, trial, c, dark,
                            _gaussian_taps(sigma), 0.0)
        for j in range(n_cand):
            sin2 = np.sin(c * np.hypot(DT @ trial[:, j], 2 * ST @ trial[:, j])) ** 2
            base = (sin2 if dark else 1 - sin2).reshape(rows_n, cols_n)
            if sigma > 0:
                base = ndimage.gaussian_filter(base, sigma, mode="nearest")
            np.testing.assert_allclose(got[j], base.ravel()[sel], rtol=1e-12, atol=1e-13)


@pytest.mark.parametrize("blur", [0.0, 1.5])
@pytest.mark.parametrize("field", ["dark", "light"])
def test_g2_scale_models_match_the_numpy_model(blur, field):
    """The G^2 scale's batched models and gradients against :func:`_model` (NumPy, blurred
    by scipy.ndimage) and :func:`_grad2`, one load at a time, on a disk's crop with random
    photo values and contacts."""
    from forcetopo.photo.solve.disk_fit import (_disk_pixels, _g2_models, _grad2, _grad2_rows,
                                                _model, balanced_basis)

    rng = np.random.default_rng(7 + int(blur) + (field == "dark"))
    radius, fsigma, m_per_px, gain = 18.0, 120.0, 1e-4, 0.8
    image = rng.uniform(0, 1, (48, 50))
    angles = np.sort(rng.uniform(0, 2 * math.pi, 4))
    px = _disk_pixels(image, (24.3, 25.1), radius, angles, m_per_px=m_per_px, mask=0.7,
                      blur=blur, max_pixels=400)
    T = balanced_basis(angles)[0]
    unit = fsigma * radius * m_per_px
    loads = np.column_stack([T @ rng.normal(0, 1, T.shape[1]) * s * unit
                             for s in np.geomspace(0.05, 20.0, 9)])
    got = _g2_models(px, loads, fsigma, field, gain)
    g2 = _grad2_rows(got, px)
    for j in range(loads.shape[1]):
        want = _model(px, loads[:, j], fsigma, field, gain, 0.0)[0]
        np.testing.assert_allclose(got[j], want, rtol=1e-12, atol=1e-13)
        assert g2[j] == pytest.approx(_grad2(want, px), rel=1e-12)
    assert g2.std() > 0  # the loads span fringe densities


@pytest.mark.parametrize("blur", [0.0, 1.5])
def test_disk_result_matches_the_numpy_model(blur):
    """A fit's R², RMS and standard errors from the compiled normal equations against the
    NumPy model's residuals and Jacobian (:func:`_model`, blurred by scipy.ndimage)."""
    from forcetopo.photo.solve.disk_fit import _disk_pixels, _DiskProblem, balanced_basis

    rng = np.random.default_rng(11 + int(blur))
    radius, fsigma, m_per_px = 18.0, 120.0, 1e-4
    angles = np.sort(rng.uniform(0, 2 * math.pi, 4))
    px = _disk_pixels(rng.uniform(0, 1, (48, 50)), (24.3, 25.1), radius, angles,
                      m_per_px=m_per_px, mask=0.9, blur=blur, max_pixels=400)
    T, lower, _ = balanced_basis(angles)
    prob = _DiskProblem(px, T, lower, fsigma * radius * m_per_px, fsigma, "dark", None, True,
                        1.0, 0.0)
    theta = np.concatenate([np.abs(rng.normal(0, 1, T.shape[1])), [0.7, 0.1]])
    got = prob.result(theta, angles, "", True, 1)
    resid = prob.fun(theta)[: px.obs.size]
    J = prob.jac(theta)[: px.obs.size, : T.shape[1]]
    ss_tot = np.sum((px.obs - px.obs.mean()) ** 2)
    assert got.r2 == pytest.approx(1 - resid @ resid / ss_tot, rel=1e-12)
    assert got.rms == pytest.approx(np.sqrt(np.mean(resid ** 2)), rel=1e-12)
    cov = np.linalg.pinv(J.T @ J) * (resid @ resid) / (px.obs.size - theta.size)
    Tu = prob.Tu
    err = np.sqrt(np.clip(np.diag(Tu @ cov @ Tu.T), 0, None))
    np.testing.assert_allclose(np.concatenate([got.fn_err, got.ft_err]), err, rtol=1e-8)
