"""Newton's third law between the per-disk fits (forcetopo.photo.solve.packing_fit): the disk
whose estimates of its shared contacts its neighbours contradict beyond the error bars is
found, and its wall contacts follow from its balance with the contacts its neighbours set.
Synthetic per-disk estimates of a balanced packing with known forces."""

from __future__ import annotations

import numpy as np
import pytest

from forcetopo.photo.solve.disk_fit import DiskFit, balanced_basis
from forcetopo.photo.solve.packing_fit import (_third_law_gaps, _third_law_outliers,
                                               _walls_from_balance)
from test_solve_multifringe import packing
from test_photo_solve import balanced_forces


def _fits(contacts, fn, ft, rng, sd):
    """Per-disk estimates of the true forces, each contact off by normal noise of ``sd`` [N]
    and with that standard error, at one RMS residual."""
    fits = []
    for k in range(int(max(contacts.i.max(), contacts.j.max())) + 1):
        idx, ang = contacts.of_disk(k)
        err = np.full(idx.size, sd)
        fits.append(DiskFit(ang, fn[idx] + sd * rng.standard_normal(idx.size),
                            ft[idx] + sd * rng.standard_normal(idx.size), err, err.copy(),
                            rms=0.05 * (1 + 0.01 * rng.standard_normal())))
    return fits


def _balanced_wrong(ang, rng, scale):
    """A balanced load of a disk with contacts at ``ang`` [rad], normal forces >= 0."""
    T, lower, _ = balanced_basis(ang)
    while True:
        q = rng.uniform(0.2, 2.0, T.shape[1]) * scale
        q[~np.isfinite(lower)] = rng.normal(0, 0.2 * scale, np.sum(~np.isfinite(lower)))
        p = T @ q
        if np.all(p[:ang.size] >= 0):
            return p[:ang.size], p[ang.size:]


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_the_disk_at_a_wrong_minimum_alone_is_blamed(seed):
    # a 3 x 3 packing, every disk's estimates within their error bars of the truth but one
    # disk's, replaced by another balanced load (a wrong minimum at the same residual)
    rng = np.random.default_rng(seed)
    centers, radii, contacts = packing()
    fn, ft = balanced_forces(centers, radii, contacts, rng, 1.0, shape=4.0, tangential=0.1,
                             floor=0.3)
    fits = _fits(contacts, fn, ft, rng, 0.002)
    assert not _third_law_outliers(contacts, fits).any()
    wrong = int(rng.integers(9))
    idx, ang = contacts.of_disk(wrong)
    fits[wrong].fn, fits[wrong].ft = _balanced_wrong(ang, rng, float(np.mean(fn[idx])))
    blamed = _third_law_outliers(contacts, fits)
    assert np.flatnonzero(blamed).tolist() == [wrong]
    # the gaps of the honest contacts are of the order of their error bars
    honest = [g for a, b, g in _third_law_gaps(contacts, fits).values()
              if wrong not in (a, b)]
    assert np.median(honest) < 2.0


@pytest.mark.parametrize("seed", [0, 1])
def test_wall_contacts_follow_from_the_balance_with_the_shared_ones(seed):
    # every disk with wall contacts: its shared contacts at the truth, its walls' forces
    # scrambled; the balance puts a single wall contact back exactly, two or more to a
    # balanced load (the walls' share of the truth where one wall is left free)
    rng = np.random.default_rng(seed)
    centers, radii, contacts = packing()
    fn, ft = balanced_forces(centers, radii, contacts, rng, 1.0, shape=4.0, tangential=0.1,
                             floor=0.3)
    for k in range(radii.size):
        idx, ang = contacts.of_disk(k)
        wall = contacts.j[idx] < 0
        if not wall.any():
            continue
        f, t = fn.copy(), ft.copy()
        f[idx[wall]] *= rng.uniform(0.3, 2.0, wall.sum())
        t[idx[wall]] += rng.normal(0, 0.3, wall.sum())
        _walls_from_balance(contacts, k, f, t)
        c, s = np.cos(ang), np.sin(ang)
        balance = [np.sum(-c * f[idx] - s * t[idx]), np.sum(-s * f[idx] + c * t[idx]),
                   np.sum(t[idx])]
        np.testing.assert_allclose(balance, 0.0, atol=1e-5 * np.mean(fn[idx]))
        np.testing.assert_array_equal(f[idx[~wall]], fn[idx[~wall]])
        if wall.sum() == 1:
            np.testing.assert_allclose(f[idx[wall]], fn[idx[wall]], rtol=1e-5)
            np.testing.assert_allclose(t[idx[wall]], ft[idx[wall]],
                                       atol=1e-5 * np.mean(fn[idx]))


@pytest.mark.parametrize("seed", [3, 4])
def test_joint_fit_holds_a_disk_its_neighbours_contradict_to_their_forces(seed):
    # the 3 x 3 packing at a mean load of 2.5 fsigma R with blur 1.5 px, rendered by the
    # independent forward model: every disk fitted from its true forces, then one disk's fit
    # replaced by another balanced load at the same residual (a wrong minimum its residual
    # does not show). The joint fit blames it and recovers the truth from its neighbours
    from forcetopo.photo.solve.disk_fit import fit_disk
    from forcetopo.photo.solve.packing_fit import solve_packing
    from test_solve_multifringe import FSIGMA, M_PER_PX, photo

    centers, radii, contacts, fn, ft, image = photo(2.5, 1.5, seed)
    kw = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, blur=1.5)
    fits = []
    for k in range(radii.size):
        idx, ang = contacts.of_disk(k)
        fits.append(fit_disk(image, centers[k], radii[k], ang, starts=0, seed=k,
                             start=np.vstack([fn[idx], ft[idx]]), **kw))
    wrong = 4  # the middle disk: six disk neighbours
    idx, ang = contacts.of_disk(wrong)
    rng = np.random.default_rng(seed)
    fits[wrong].fn, fits[wrong].ft = _balanced_wrong(ang, rng, float(np.mean(fn[idx])))
    assert np.flatnonzero(_third_law_outliers(contacts, fits)).tolist() == [wrong]
    sol = solve_packing(image, centers, radii, contacts, disk_fits=fits, **kw)
    err = np.hypot(sol.fn - fn, sol.ft - ft) / np.mean(np.hypot(fn, ft))
    assert np.median(err) < 0.01 and err.max() < 0.03, (np.median(err), err.max())
