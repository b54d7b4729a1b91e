"""The packing scan (forcetopo.photo.solve.packing_scan): each contact's force from the fringes
near it on both its disks, and its compiled zone costs (forcetopo.photo.solve.contact_start)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d

from forcetopo.photo.solve.contact_start import _gaussian_taps, _zone_bounded, _zone_costs
from forcetopo.photo.solve.packing_scan import scan_packing
from test_solve_multifringe import FSIGMA, M_PER_PX, RADIUS, photo


@pytest.mark.parametrize("sigma", [0.0, 0.7, 1.5])
def test_zone_costs_match_numpy_and_scipy_blur(sigma):
    # the kernel against the same model written with NumPy and scipy.ndimage on the box
    rng = np.random.default_rng(3)
    rows, cols = 13, 17
    ph = rng.normal(0, 2.0, (rows * cols, 6))
    fn_c, ft_c = rng.uniform(0, 3, 7), rng.normal(0, 0.5, 7)
    rr, cc = np.divmod(np.arange(rows * cols), cols)
    # scattered pixels, and a compact triangle in a corner of the box (the kernel evaluates
    # each pass only where the next one reads it)
    for where in (np.sort(rng.choice(rows * cols, 60, replace=False)),
                  np.flatnonzero((rr >= 6) & (cc >= 9) & (rr - 6 >= cc - 9))):
        check_zone_costs(ph, rows, cols, where, rng.uniform(0, 1, where.size), fn_c, ft_c,
                         sigma)


def check_zone_costs(ph, rows, cols, where, obs, fn_c, ft_c, sigma):
    got = _zone_costs(ph, rows, cols, where, obs, fn_c, ft_c, _gaussian_taps(sigma), 0.8, 0.1,
                      True)
    for c in range(fn_c.size):
        d = ph[:, 0] + ph[:, 2] * fn_c[c] + ph[:, 3] * ft_c[c]
        s = ph[:, 1] + ph[:, 4] * fn_c[c] + ph[:, 5] * ft_c[c]
        base = (np.sin(np.hypot(d, 2 * s)) ** 2).reshape(rows, cols)
        if sigma > 0:
            base = gaussian_filter1d(gaussian_filter1d(base, sigma, axis=0, mode="nearest"),
                                     sigma, axis=1, mode="nearest")
        model = 0.1 + 0.8 * base.ravel()[where]
        assert got[c] == pytest.approx(np.sum((model - obs) ** 2), rel=1e-10)
    # bounded (only a minimum sought): the values kept are the full ones to the last bit,
    # the others stopped only above the bound, the minimum the same
    rng = np.random.default_rng(int(10 * sigma))
    prior, weight = rng.uniform(0, 0.5, fn_c.size) * got.mean(), 0.6
    full = prior + weight * got
    for best, final in ((math.inf, True), (full[-1], True), (full[3], False)):
        bounded = _zone_bounded(ph, rows, cols, where, obs, fn_c, ft_c, _gaussian_taps(sigma),
                                0.8, 0.1, True, prior, weight, best, final)
        kept = np.isfinite(bounded)
        assert np.array_equal(bounded[kept], full[kept])
        assert np.all(full[~kept] > min(best, full.min()))
        if final:
            assert np.argmin(bounded) == np.argmin(full)
        else:
            assert np.all(kept[full <= best])


@pytest.mark.parametrize("blur", [0.0, 1.0])
def test_scan_puts_a_disk_at_a_wrong_fringe_order_right(blur):
    # a packing at 1.5 fsigma R: from the true forces with every contact of the middle
    # disk 2.5 times too large (a fit at a wrong fringe order, whose residual gives it a
    # low weight), the scan of those contacts, each seen from both its disks, finds them
    # again within 10 % of the mean force (at full weight the wrong disk's other contacts
    # pull the zones on its side: with blur two of its six contacts stay 0.9-1.4 off)
    centers, radii, contacts, fn, ft, image = photo(1.5, blur, seed=1)
    idx, _ = contacts.of_disk(4)
    start_fn, start_ft = fn.copy(), ft.copy()
    start_fn[idx] *= 2.5
    start_ft[idx] *= 2.5
    active = np.zeros(contacts.m, dtype=bool)
    active[idx] = True
    n = radii.size
    weights = np.ones(n)
    weights[4] = 0.1
    got_fn, got_ft = scan_packing(image, centers, radii, contacts, start_fn, start_ft,
                                  fsigma=FSIGMA, m_per_px=M_PER_PX, field="dark", blur=blur,
                                  gains=np.ones(n), offsets=np.zeros(n), mask=0.9,
                                  max_pixels=4000, active=active,
                                  weights=weights)
    scale = float(np.mean(np.hypot(fn, ft)))
    start_err = np.hypot(start_fn - fn, start_ft - ft)[idx] / scale
    err = np.hypot(got_fn - fn, got_ft - ft) / scale
    assert start_err.min() > 0.5
    assert err[idx].max() < 0.1, err[idx]
    held = ~active
    assert np.array_equal(got_fn[held], start_fn[held])  # the others are not scanned
    assert math.isfinite(float(err.sum()))


def test_frontier_is_the_changed_disks_and_their_neighbours():
    # a chain 0-1-2-3-4 with a wall contact on 4: a change of disk 1 reaches 0 and 2 only
    from forcetopo.photo.solve.packing_fit import _frontier, contact_list

    centers = np.array([[0.0, 0.0], [0.0, 2.0], [0.0, 4.0], [0.0, 6.0], [0.0, 8.0]])
    contacts = contact_list(centers, np.ones(5), pairs=[[0, 1], [1, 2], [2, 3], [3, 4]],
                            boundary=[[4, 0.0]])
    changed = np.array([False, True, False, False, False])
    assert _frontier(contacts, changed).tolist() == [True, True, True, False, False]
    changed = np.array([False, False, False, False, True])
    assert _frontier(contacts, changed).tolist() == [False, False, False, True, True]
    assert not _frontier(contacts, np.zeros(5, dtype=bool)).any()
