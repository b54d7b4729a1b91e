"""A background over each disk (``fit_background``: a linear gradient, non-uniform stray light
or illumination, and a radial term, a rim dimmer than the middle): recovered with the loads
from a synthetic photo that has one, and left at zero where there is none."""


import numpy as np

from forcetopo.photo.solve.disk_fit import background_level
from forcetopo.photo.solve.packing_fit import fit_disk, model_image, solve_packing
from photo_cases import FSIGMA, M_PER_PX, R, disk_row, row_loads


def _photo(gradients, seed=0):
    centers, radii, contacts = disk_row()
    fn, ft = row_loads(contacts, 0.6)
    image = model_image((100, 260), centers, radii, contacts, fn, ft, fsigma=FSIGMA,
                        m_per_px=M_PER_PX, field="dark", gain=0.6, offset=0.15,
                        background=gradients)
    image = np.nan_to_num(image, nan=0.0)
    image += np.random.default_rng(seed).normal(0.0, 0.01, image.shape)
    return image, centers, radii, contacts, fn, ft


def test_background_level_is_linear_with_zero_mean_over_the_disk():
    yy, xx = np.mgrid[-20:21, -20:21]
    inside = np.hypot(xx, yy) <= 20
    level = background_level(xx[inside], yy[inside], 20.0, (0.1, -0.05))
    assert abs(level.mean()) < 1e-12
    assert background_level(20.0, 0.0, 20.0, (0.1, -0.05)) == 0.1


def test_radial_term_is_zero_mean_and_rises_to_the_rim():
    yy, xx = np.mgrid[-200:201, -200:201]
    inside = np.hypot(xx, yy) <= 200
    level = background_level(xx[inside], yy[inside], 200.0, (0.0, 0.0, 0.1))
    assert abs(level.mean()) < 1e-4                       # continuum: exactly zero
    assert background_level(0.0, 0.0, 200.0, (0.0, 0.0, 0.1)) == -0.05
    assert background_level(0.0, 200.0, 200.0, (0.0, 0.0, 0.1)) == 0.05


def test_gradient_and_loads_recovered():
    grads = np.array([[0.08, -0.04], [-0.06, 0.05], [0.0, 0.07]])
    image, centers, radii, contacts, fn, ft = _photo(grads)
    kw = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, field="dark", fit_gain=True)
    sol = solve_packing(image, centers, radii, contacts, fit_background=True, **kw)
    np.testing.assert_allclose(sol.background[:, :2], grads, atol=0.01)
    np.testing.assert_allclose(sol.background[:, 2], 0.0, atol=0.01)
    assert np.max(np.hypot(sol.fn - fn, sol.ft - ft)) / np.mean(fn) < 0.03
    plain = solve_packing(image, centers, radii, contacts, **kw)
    assert np.median(plain.r2) < np.median(sol.r2) - 0.01


def test_no_gradient_fits_none():
    image, centers, radii, contacts, fn, ft = _photo(None, seed=2)
    idx, ang = contacts.of_disk(1)
    fit = fit_disk(image, centers[1], R, ang, fsigma=FSIGMA, m_per_px=M_PER_PX, field="dark",
                   fit_gain=True, fit_background=True)
    assert np.all(np.abs(fit.background) < 0.01)
    np.testing.assert_allclose(fit.fn, fn[idx], rtol=0.03)


def test_dim_rim_and_gradient_recovered_with_the_loads():
    """A rim 0.06 dimmer than the middle (``c = -0.06``, a tenth of the gain) and a gradient
    on each disk: the three numbers within 0.01 and the forces within 3 % of the mean."""
    bg = np.array([[0.05, -0.03, -0.06], [-0.04, 0.0, -0.06], [0.0, 0.05, -0.04]])
    image, centers, radii, contacts, fn, ft = _photo(bg, seed=1)
    kw = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, field="dark", fit_gain=True)
    sol = solve_packing(image, centers, radii, contacts, fit_background=True, **kw)
    np.testing.assert_allclose(sol.background, bg, atol=0.01)
    assert np.max(np.hypot(sol.fn - fn, sol.ft - ft)) / np.mean(fn) < 0.03


def test_refit_from_a_known_background_matches_the_fit_from_none():
    # a disk refitted with the background of an earlier fit as the alternation's start (the
    # packing's refits) lands where the alternation from zero does, on random backgrounds
    rng = np.random.default_rng(7)
    grads = np.column_stack([rng.uniform(-0.08, 0.08, (3, 2)), rng.uniform(-0.06, 0.06, 3)])
    image, centers, radii, contacts, fn, ft = _photo(grads, seed=3)
    idx, ang = contacts.of_disk(1)
    kw = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, field="dark", fit_gain=True,
              fit_background=True)
    cold = fit_disk(image, centers[1], R, ang, **kw)
    start = np.stack([cold.fn, cold.ft]) * 1.1
    again = fit_disk(image, centers[1], R, ang, start=start, starts=0, **kw)
    warm = fit_disk(image, centers[1], R, ang, start=start, starts=0,
                    background=cold.background, **kw)
    np.testing.assert_allclose(cold.background, grads[1], atol=0.01)
    np.testing.assert_allclose(warm.background, again.background, atol=2e-3)
    np.testing.assert_allclose(warm.fn, again.fn, rtol=0.01)
    assert warm.rms <= again.rms * 1.01
    # a start that is not the truth is still refitted (the given background is only a start)
    off = fit_disk(image, centers[1], R, ang, start=start, starts=0, background=(0.1, 0.1, 0.1),
                   **kw)
    np.testing.assert_allclose(off.background, grads[1], atol=0.01)
