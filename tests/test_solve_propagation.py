"""The propagation of known forces (forcetopo.photo.solve.propagation and
packing_fit._propagation_pass): the line of balanced loads a disk's known contacts leave
free and the three loads they leave free, their compiled scans against NumPy and scipy, and
the recovery of a packing at about two fringes with blur 1.5 px, which the per-disk fits and
the packing scan alone lose."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d

from forcetopo.photo.solve.disk_fit import balanced_basis, fit_disk
from forcetopo.photo.solve.packing_fit import (_propagation_pass, _seed_pass, fit_disks,
                                               solve_packing)
from forcetopo.photo.solve.propagation import (free_line, free_loads, grid_costs, line_costs,
                                               normal_directions, photo_noise)
from test_solve_multifringe import photo


def _balanced(angles, rng):
    T, lower, _ = balanced_basis(angles)
    q = rng.uniform(0.5, 2.0, T.shape[1])
    return T, T @ q


def _balance_residual(angles, p):
    z = angles.size
    fn, ft = p[:z], p[z:]
    fx = -fn * np.cos(angles) - ft * np.sin(angles)
    fy = -fn * np.sin(angles) + ft * np.cos(angles)
    return abs(fx.sum()) + abs(fy.sum()) + abs(ft.sum())


@pytest.mark.parametrize("z, n_known, free", [(3, 1, 1), (4, 2, 1), (5, 3, 1), (4, 3, 0),
                                              (4, 1, None), (5, 2, None)])
def test_free_line_passes_through_the_truth(z, n_known, free):
    # a balanced load; its first n_known contacts known: the line of balanced loads that
    # keep them holds the truth, every point of it is balanced and keeps the known forces;
    # 2z - 3 - 2 n_known loads are left free (more than one: no line)
    rng = np.random.default_rng(z * 10 + n_known)
    angles = np.sort(rng.uniform(-math.pi, math.pi, z))
    angles += np.arange(z) * 0.3  # keep the contacts apart
    T, p = _balanced(angles, rng)
    known = np.arange(z) < n_known
    values = np.vstack([p[:z], p[z:]])
    line = free_line(T, known, values)
    if free is None:
        assert line is None
        return
    p0, v = line
    if free == 0:
        assert not np.any(v)
        np.testing.assert_allclose(p0, p, atol=1e-9)
        return
    assert np.max(np.abs(v)) == pytest.approx(1.0)
    t = float((p - p0) @ v / (v @ v))
    np.testing.assert_allclose(p0 + t * v, p, atol=1e-9)
    for s in (-1.3, 0.4, 2.0):
        q = p0 + s * v
        assert _balance_residual(angles, q) < 1e-9
        np.testing.assert_allclose(q[:z][known], p[:z][known], atol=1e-9)
        np.testing.assert_allclose(q[z:][known], p[z:][known], atol=1e-9)


def _random_box(rng, rows, cols, z, scored):
    """Random phase matrices ``D``, ``S`` of a ``rows x cols`` box for ``z`` contacts, the
    ``scored`` pixels ``sel`` and their observed intensities."""
    D = rng.normal(0, 1e-2, (rows * cols, 2 * z))
    S = rng.normal(0, 1e-2, (rows * cols, 2 * z))
    sel = np.sort(rng.choice(rows * cols, scored, replace=False))
    return D, S, sel, rng.uniform(0, 1, sel.size)


def _blurred_base(D, S, shape, sel, p, fsigma, sigma):
    """The dark-field fringe base sin²(π δ / fsigma) of loads ``p`` on the pixel grid
    ``shape``, blurred by a Gaussian of ``sigma`` pixels (scipy), at the pixels ``sel``."""
    delta = np.hypot(D @ p, 2 * (S @ p))
    base = (np.sin(math.pi * delta / fsigma) ** 2).reshape(shape)
    if sigma > 0:
        base = gaussian_filter1d(gaussian_filter1d(base, sigma, axis=0, mode="nearest"),
                                 sigma, axis=1, mode="nearest")
    return base.ravel()[sel]


@pytest.mark.parametrize("sigma", [0.0, 1.5])
def test_line_costs_match_numpy_and_scipy_blur(sigma):
    rng = np.random.default_rng(7)
    rows, cols, z = 11, 14, 3
    D, S, sel, obs = _random_box(rng, rows, cols, z, 50)
    p0, v = rng.uniform(0, 50, 2 * z), rng.normal(0, 20, 2 * z)
    steps = np.linspace(-1, 1, 5)
    fsigma = 10.0
    got = line_costs(D, S, (rows, cols), sel, obs, p0, v, steps, fsigma=fsigma,
                     field="light", gain=0.9, offset=0.05, blur=sigma)
    for c, t in enumerate(steps):
        base = _blurred_base(D, S, (rows, cols), sel, p0 + t * v, fsigma, sigma)
        model = 0.05 + 0.9 * (1.0 - base)
        assert got[c] == pytest.approx(np.sum((model - obs) ** 2), rel=1e-10)


@pytest.mark.parametrize("z, n_known, three", [(4, 1, True), (5, 2, True), (6, 3, True),
                                               (3, 1, False), (5, 1, False)])
def test_free_loads_pass_through_the_truth(z, n_known, three):
    # a balanced load with its first n_known contacts known: with three contacts unknown,
    # the loads b + M fn_u are balanced, keep the known forces, give the unknown contacts
    # the normal forces fn_u, and hold the truth at its own fn_u; otherwise None
    rng = np.random.default_rng(z * 100 + n_known)
    angles = np.sort(rng.uniform(-math.pi, math.pi, z)) + np.arange(z) * 0.3
    T, p = _balanced(angles, rng)
    known = np.arange(z) < n_known
    out = free_loads(T, known, np.vstack([p[:z], p[z:]]))
    if not three:
        assert out is None
        return
    b, M = out
    np.testing.assert_allclose(b + M @ p[:z][~known], p, atol=1e-9)
    for fu in rng.uniform(0.1, 3.0, (3, 3)):
        q = b + M @ fu
        assert _balance_residual(angles, q) < 1e-9
        np.testing.assert_allclose(q[:z][~known], fu, atol=1e-9)
        np.testing.assert_allclose(q[:z][known], p[:z][known], atol=1e-9)
        np.testing.assert_allclose(q[z:][known], p[z:][known], atol=1e-9)


@pytest.mark.parametrize("sigma", [0.0, 1.5])
def test_grid_costs_match_numpy_and_scipy_blur(sigma):
    rng = np.random.default_rng(8)
    rows, cols, z = 10, 13, 4
    D, S, sel, obs = _random_box(rng, rows, cols, z, 40)
    b, M = rng.uniform(0, 50, 2 * z), rng.normal(0, 1, (2 * z, 3))
    values = np.array([5.0, 20.0, 45.0])
    fsigma = 10.0
    got = grid_costs(D, S, (rows, cols), sel, obs, b, M, values, fsigma=fsigma,
                     field="dark", gain=0.8, offset=0.1, blur=sigma)
    assert got.shape == (3, 3, 3)
    for i1, i2, i3 in np.ndindex(3, 3, 3):
        base = _blurred_base(D, S, (rows, cols), sel, b + M @ values[[i1, i2, i3]], fsigma,
                             sigma)
        model = 0.1 + 0.8 * base
        assert got[i1, i2, i3] == pytest.approx(np.sum((model - obs) ** 2), rel=1e-10)


def test_a_disk_with_three_free_loads_is_recovered_at_two_fringes_with_blur_1p5():
    # the packing at 2 fsigma R with blur 1.5 px and noise 0.05, every disk fitted from its
    # true forces except corner disk 0 (two walls) and one of its two disk neighbours,
    # both started at a tenth of them (where the per-disk fits of such disks end): disk 0
    # has one known contact and three loads left free, which no line scan reaches (the
    # propagation of one free load skipped it, and it stayed lost); the grid scan of its
    # three free normal forces on the blurred model puts each contact within 5 % of the
    # mean force in one pass
    centers, radii, contacts, fn, ft, image = photo(2.0, 1.5, seed=3)
    kw = dict(fsigma=100.0, m_per_px=1e-4, blur=1.5)
    idx0, _ = contacts.of_disk(0)
    neighbours = [int(contacts.i[c] + contacts.j[c]) for c in idx0 if contacts.j[c] >= 0]
    assert idx0.size == 4 and len(neighbours) == 2
    lost = {0, max(neighbours)}
    fits = []
    for k in range(radii.size):
        idx, ang = contacts.of_disk(k)
        start = np.vstack([fn[idx], ft[idx]]) * (0.1 if k in lost else 1.0)
        fits.append(fit_disk(image, centers[k], radii[k], ang, start=start, starts=0, **kw))
    scale = float(np.mean(np.hypot(fn, ft)))

    def err(k):
        idx, _ = contacts.of_disk(k)
        return np.hypot(fits[k].fn - fn[idx], fits[k].ft - ft[idx]) / scale

    assert min(err(k).max() for k in lost) > 0.5  # both lost
    assert err(min(neighbours)).max() < 0.02  # the known neighbour fits
    T, _, _ = balanced_basis(contacts.of_disk(0)[1])
    known = np.array([contacts.j[c] >= 0 and contacts.i[c] + contacts.j[c] == min(neighbours)
                      for c in idx0])
    assert known.sum() == 1 and free_line(T, known, np.ones((2, 4))) is None
    _propagation_pass(image, centers, radii, contacts, fits, stop=None, **kw)
    assert err(0).max() < 0.05, err(0)


def test_a_lost_disk_is_recovered_from_its_neighbours_at_two_fringes_with_blur_1p5():
    # a packing at 2 fsigma R with blur 1.5 px and noise 0.05: every disk fitted from its
    # true forces, except corner disk 0 (two disk neighbours, two walls: one load left free
    # once its neighbours are known), started at a tenth of them - where the per-disk fits
    # of such disks end (docs/solve.md). One propagation pass puts each of its contacts
    # within 5 % of the mean force (its neighbours, the source, are within 2 %) and
    # leaves those neighbours right.
    centers, radii, contacts, fn, ft, image = photo(2.0, 1.5, seed=3)
    kw = dict(fsigma=100.0, m_per_px=1e-4, blur=1.5)
    fits = []
    for k in range(radii.size):
        idx, ang = contacts.of_disk(k)
        start = np.vstack([fn[idx], ft[idx]]) * (0.1 if k == 0 else 1.0)
        fits.append(fit_disk(image, centers[k], radii[k], ang, start=start, starts=0, **kw))
    scale = float(np.mean(np.hypot(fn, ft)))

    def err(k):
        idx, _ = contacts.of_disk(k)
        return np.hypot(fits[k].fn - fn[idx], fits[k].ft - ft[idx]) / scale

    idx0, _ = contacts.of_disk(0)
    assert idx0.size == 4 and np.sum(contacts.j[idx0] >= 0) == 2
    neighbours = [int(contacts.i[c] + contacts.j[c]) for c in idx0 if contacts.j[c] >= 0]
    assert err(0).max() > 0.5  # lost
    assert max(err(k).max() for k in neighbours) < 0.02  # its neighbours fit
    before = [err(k).max() for k in range(radii.size)]
    changed = _propagation_pass(image, centers, radii, contacts, fits, stop=None, **kw)
    after = [err(k).max() for k in range(radii.size)]
    assert changed >= 1
    assert after[0] < 0.05, (before, after)  # measured: 1.58 -> 0.026
    assert max(after[k] for k in neighbours) < 0.02


def _recovery(level, blur, seed, propagation):
    centers, radii, contacts, fn, ft, image = photo(level, blur, seed)
    kw = dict(fsigma=100.0, m_per_px=1e-4, blur=blur)
    fits = fit_disks(image, centers, radii, contacts, propagation=propagation, **kw)
    sol = solve_packing(image, centers, radii, contacts, disk_fits=fits, **kw)
    return np.hypot(sol.fn - fn, sol.ft - ft) / np.mean(np.hypot(fn, ft))


@pytest.mark.slow
@pytest.mark.parametrize("level, blur", [(2.0, 1.5), (3.0, 1.5), (1.5, 1.5)])
def test_packing_recovered_at_two_fringes_with_blur_1p5(level, blur):
    # mean load 1.5-3 fsigma R, blur 1.5 px, noise 0.05, every disk loaded (gamma(4)
    # forces at least 0.3 of the mean) and with 4-6 contacts: at 2 and 3 fsigma R the first
    # pass finds none of them, so the propagation had no known contact (median error 88 %
    # and 94 % of the mean force) until the seed (packing_fit._seed_pass) found one disk
    # from the photo alone; at 1.5 it finds one disk whose neighbours have five loads left
    # free, and the propagation stopped there (55 %) until the seeds after it
    err = _recovery(level, blur, seed=3, propagation=True)
    assert np.median(err) < 0.02 and np.percentile(err, 90) < 0.05, err


@pytest.mark.parametrize("z", [3, 4, 5, 6])
def test_normal_directions_balance_without_tangential_forces(z):
    # every direction is compressive, largest force 1 and balanced by its normal forces
    # alone; a balanced normal load drawn at random lies close to one of them
    rng = np.random.default_rng(z)
    angles = 2 * math.pi * np.arange(z) / z + rng.uniform(-0.3, 0.3, z)  # all around
    dirs = normal_directions(angles, 72)
    assert dirs.shape[1] == z
    N = np.vstack([np.cos(angles), np.sin(angles)])
    np.testing.assert_allclose(N @ dirs.T, 0.0, atol=1e-9)
    assert np.all(dirs >= 0) and np.allclose(dirs.max(axis=1), 1.0)
    # a compressive balanced normal load: the nearest direction, to a few per cent (one
    # ray for z = 3; a 72-point circle for z = 4; sampled cones above)
    _, _, vt = np.linalg.svd(N)
    for _ in range(200):
        fn = vt[2:].T @ rng.normal(size=z - 2)
        fn = fn if fn.sum() > 0 else -fn
        if np.all(fn > 0):
            break
    assert np.all(fn > 0) and dirs.shape[0] >= 1
    cos = dirs @ fn / np.linalg.norm(dirs, axis=1) / np.linalg.norm(fn)
    assert cos.max() > {3: 0.999999, 4: 0.999, 5: 0.99, 6: 0.97}[z], cos.max()


def test_normal_directions_none_within_a_half_plane():
    # contacts all on one side: no compressive normal forces balance the disk
    assert normal_directions(np.array([0.1, 0.6, 1.2, 2.0]), 72).shape[0] == 0


@pytest.mark.parametrize("blur", [1.0, 1.5])
def test_photo_noise_is_the_render_noise_under_fringes(blur):
    # the packing at 2 fsigma R (one to three fringes per disk), rendered with noise sd
    # 0.05: the estimate from the disks' interiors is within 8 % of it
    centers, radii, _, _, _, image = photo(2.0, blur, seed=3)
    assert photo_noise(image, centers, radii) == pytest.approx(0.05, rel=0.08)


def test_photo_noise_of_a_noiseless_fringe_pattern_is_small():
    # straight fringes (a pattern varying along one direction) leave the estimate near 0
    rows, cols = np.mgrid[0:80, 0:80]
    image = np.sin(math.pi * (0.7 * rows + 0.4 * cols) / 9.0) ** 2
    assert photo_noise(image, np.array([[40.0, 40.0]]), np.array([30.0])) < 0.005


def _trapped_fits(level, blur, seed):
    """The packing's disks each fitted from a tenth of its true forces, where the per-disk
    fits of a fully loaded packing end (docs/solve.md)."""
    centers, radii, contacts, fn, ft, image = photo(level, blur, seed)
    kw = dict(fsigma=100.0, m_per_px=1e-4, blur=blur)
    fits = []
    for k in range(radii.size):
        idx, ang = contacts.of_disk(k)
        fits.append(fit_disk(image, centers[k], radii[k], ang,
                             start=0.1 * np.vstack([fn[idx], ft[idx]]), starts=0, **kw))
    return centers, radii, contacts, fn, ft, image, kw, fits


def test_the_seed_finds_a_disk_of_a_fully_loaded_packing():
    # every disk of the 3 x 3 packing at 2 fsigma R, blur 1.5 px, trapped at a tenth of its
    # load (RMS 0.1-0.25 against the noise's 0.05): the seed's scan of the load scale
    # along balanced normal-force directions puts one disk within 5 % of the mean force
    # on every contact, at the noise, after refitting at most six disks
    centers, radii, contacts, fn, ft, image, kw, fits = _trapped_fits(2.0, 1.5, seed=3)
    scale = float(np.mean(np.hypot(fn, ft)))
    noise = photo_noise(image, centers, radii)
    assert min(f.rms for f in fits) > 1.5 * noise
    before = list(fits)
    assert _seed_pass(image, centers, radii, contacts, fits, noise=noise, stop=None,
                      **kw) == 1
    changed = [k for k in range(radii.size) if fits[k] is not before[k]]
    seeded = [k for k in changed if fits[k].rms <= 1.3 * noise]
    assert len(seeded) == 1
    idx, _ = contacts.of_disk(seeded[0])
    err = np.hypot(fits[seeded[0]].fn - fn[idx], fits[seeded[0]].ft - ft[idx]) / scale
    assert err.max() < 0.05, err
    assert len(changed) <= 6


def test_the_seed_leaves_a_packing_with_a_disk_at_the_noise_alone():
    # one disk fitted from its true forces (at the noise): nothing to seed
    centers, radii, contacts, fn, ft, image, kw, fits = _trapped_fits(2.0, 1.5, seed=3)
    idx, ang = contacts.of_disk(4)
    fits[4] = fit_disk(image, centers[4], radii[4], ang, start=np.vstack([fn[idx], ft[idx]]),
                       starts=0, **kw)
    before = list(fits)
    noise = photo_noise(image, centers, radii)
    assert _seed_pass(image, centers, radii, contacts, fits, noise=noise, stop=None,
                      **kw) == 0
    assert all(a is b for a, b in zip(fits, before))
    # unless asked to seed among the disks off the noise: then one of them is found
    tried = {}
    assert _seed_pass(image, centers, radii, contacts, fits, noise=noise, stop=None,
                      tried=tried, anywhere=True, **kw) == 1
    scale = float(np.mean(np.hypot(fn, ft)))
    found = [k for k in tried if fits[k].rms <= 1.3 * noise]
    assert len(found) == 1 and found[0] != 4
    idx, _ = contacts.of_disk(found[0])
    assert np.max(np.hypot(fits[found[0]].fn - fn[idx],
                           fits[found[0]].ft - ft[idx])) < 0.05 * scale
    # every disk marked as tried with its present fit: none is scanned again
    again = list(fits)
    assert _seed_pass(image, centers, radii, contacts, fits, noise=noise, stop=None,
                      tried={k: f for k, f in enumerate(fits)}, anywhere=True, **kw) == 0
    assert all(a is b for a, b in zip(fits, again))
