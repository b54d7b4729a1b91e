"""The per-disk Levenberg-Marquardt loop compiled (``_fit_kernels.box_lm``, called by
``_DiskProblem.fit``) against the Python loop it replaced (``disk_fit._box_lm`` on the
problem's ``normal`` and ``sq_cost``): the same unknowns, convergence flag and evaluation
count to the last bit on random disks, blurred and not, with and without a fitted gain."""

from __future__ import annotations

import math

import numpy as np
import pytest

from forcetopo.photo.solve.disk_fit import _box_lm, _DiskPixels, _DiskProblem, balanced_basis


def random_disk(seed, blur, fit_gain, field, decay):
    """A disk of random contacts on a small grid, its 'photo' the model at random balanced
    loads plus noise, and a start away from them (a fit of a few tens of steps)."""
    rng = np.random.default_rng(seed)
    z = int(rng.integers(2, 6))
    angles = np.sort(rng.uniform(0, 2 * math.pi, z))
    T, lower, _ = balanced_basis(angles)
    rows_n, cols_n = 15, 17
    G = rows_n * cols_n
    Dfull = rng.normal(0, 1.0, (G, 2 * z))
    Sfull = rng.normal(0, 0.5, (G, 2 * z))
    sel = np.sort(rng.choice(G, 120, replace=False)).astype(np.int64)
    D, S = Dfull[sel], Sfull[sel]
    grid = ((rows_n, cols_n), sel, blur, Dfull, Sfull) if blur > 0 else None
    px = _DiskPixels(sel // cols_n, sel % cols_n, np.zeros(sel.size), D, S, grid, 1,
                     float(decay))
    fsigma, unit, gain, offset = 2.0, 1.0, 0.8, 0.1
    upper = np.where(np.isfinite(lower), 4.0, np.inf)
    prob = _DiskProblem(px, T, lower, unit, fsigma, field, None, fit_gain, gain, offset,
                        upper)
    q_true = np.clip(rng.normal(0.8, 0.4, T.shape[1]), lower + 0.05, upper)
    theta_true = np.concatenate([q_true, [gain, offset]]) if fit_gain else q_true
    px.obs[:] = model_values(prob, theta_true) + rng.normal(0, 0.05, sel.size)
    theta0 = theta_true * rng.uniform(0.6, 1.5, theta_true.size)
    if rng.uniform() < 0.5:
        theta0[: T.shape[1]] = np.where(np.isfinite(lower), 0.0, theta0[: T.shape[1]])
    return prob, theta0


def model_values(prob, theta):
    """The model at ``theta`` on the fitted pixels, by NumPy (and ``scipy.ndimage`` for the
    blur, ``mode="nearest"``)."""
    from scipy import ndimage

    from forcetopo.photo.render.fringe import fringe_base

    g, o = prob.optics(theta)
    p = prob.loads(theta)
    px = prob.px
    if px.grid is None:
        d, s = px.D @ p, px.S @ p
        base = fringe_base((math.pi / prob.fsigma) * np.hypot(d, 2 * s), px.decay)
        return o + g * (base if prob.field == "dark" else 1 - base)
    (rows_n, cols_n), sel, sigma, Dfull, Sfull = px.grid
    d, s = Dfull @ p, Sfull @ p
    base = fringe_base((math.pi / prob.fsigma) * np.hypot(d, 2 * s), px.decay)
    base = base if prob.field == "dark" else 1 - base
    blurred = ndimage.gaussian_filter(base.reshape(rows_n, cols_n), sigma, mode="nearest")
    return o + g * blurred.ravel()[sel]


@pytest.mark.parametrize("blur", [0.0, 1.5])
@pytest.mark.parametrize("fit_gain", [False, True])
@pytest.mark.parametrize("field,decay", [("dark", 0.0), ("light", 0.0), ("dark", 0.3)])
def test_compiled_lm_equals_the_python_loop(blur, fit_gain, field, decay):
    nfevs = []
    for seed in range(6):
        prob, theta0 = random_disk(seed, blur, fit_gain, field, decay)
        lo, hi = prob.bounds()
        for max_nfev in (400, 7):  # to convergence, and stopped by the evaluations
            ref = _box_lm(prob.normal, prob.sq_cost, theta0, lo, hi, max_nfev)
            got = prob.fit(theta0, max_nfev)
            np.testing.assert_array_equal(got[0], ref[0])
            assert got[1:] == ref[1:]
            nfevs.append(ref[2])
    assert max(nfevs) > 10  # the loops did iterate


def test_compiled_lm_refines_to_the_true_loads():
    """Independent of the Python loop: from a start within 10 %, the fit of a noiseless
    blurred disk returns the loads it was drawn from."""
    prob, _ = random_disk(3, 1.5, False, "dark", 0.0)
    rng = np.random.default_rng(0)
    q = np.clip(rng.normal(0.8, 0.3, prob.k), prob.lower + 0.1, 3.0)
    prob.px.obs[:] = model_values(prob, q)
    theta, converged, _ = prob.fit(q * 1.05, 400)
    assert converged
    np.testing.assert_allclose(theta, q, rtol=1e-6, atol=1e-8)
