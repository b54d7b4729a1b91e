"""The force solver above one fringe (forcetopo.photo.solve.disk_fit, forcetopo.photo.solve.packing_fit):
recovery of a balanced packing rendered by the independent forward model
(forcetopo.photo.render.image) at about one and two fringes per fsigma R, with blur and noise."""

from __future__ import annotations

import math

import numpy as np
import pytest

from forcetopo.photo.render.image import Optics, render_photo
from forcetopo.photo.render.scene import ContactForces, Scene
from forcetopo.photo.solve.packing_fit import contact_list, fit_disks, solve_packing
from test_photo_solve import balanced_forces  # random balanced forces

FSIGMA = 100.0   # N/m
M_PER_PX = 1e-4  # m per pixel
RADIUS = 24.0    # px


def packing(rows=3, cols=3, radius=RADIUS):
    """A triangular packing of touching disks with walls on all four sides."""
    centers = np.array([(30 + a * 2 * radius * math.sqrt(0.75),
                         30 + b * 2 * radius + (radius if a % 2 else 0))
                        for a in range(rows) for b in range(cols)])
    radii = np.full(len(centers), radius)
    walls = [(k, math.pi) for k in range(len(centers)) if centers[k, 1] < 31]
    walls += [(k, 0.0) for k in range(len(centers))
              if centers[k, 1] > centers[:, 1].max() - 1]
    walls += [(k, -math.pi / 2) for k in range(len(centers)) if centers[k, 0] < 31]
    walls += [(k, math.pi / 2) for k in range(len(centers))
              if centers[k, 0] > centers[:, 0].max() - 1]
    return centers, radii, contact_list(centers, radii, tolerance=0.05, boundary=walls)


def photo(level, blur, seed):
    centers, radii, contacts = packing()
    # gamma(4) normal forces >= 0.3 of the mean, tangential sd 0.1 of the mean
    fn, ft = balanced_forces(centers, radii, contacts, np.random.default_rng(seed),
                             level * FSIGMA * RADIUS * M_PER_PX, shape=4.0, tangential=0.1,
                             floor=0.3)
    scene = Scene.build(centers, radii, ContactForces.from_arrays(
        contacts.i, contacts.j, fn, ft, contacts.angle), margin=6)
    image = render_photo(scene, Optics(fsigma=FSIGMA, m_per_px=M_PER_PX, blur=blur,
                                       noise=0.05), seed=seed).image
    return centers, radii, contacts, fn, ft, image


def recovery(level, blur, seed):
    centers, radii, contacts, fn, ft, image = photo(level, blur, seed)
    kw = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, blur=blur)
    fits = fit_disks(image, centers, radii, contacts, **kw)
    sol = solve_packing(image, centers, radii, contacts, disk_fits=fits, **kw)
    err = np.hypot(sol.fn - fn, sol.ft - ft) / np.mean(np.hypot(fn, ft))
    return err


@pytest.mark.parametrize("seed", [5, 10])
def test_packing_recovered_at_0p7_fsigma_r_with_blur(seed):
    # mean load 0.7 fsigma R (fringe order ~1 at the centre of a diametrally loaded disk),
    # blur 1 px: with the start scale from the whole disk's G^2 on a coarse unblurred grid
    # these two packings ended at joint p90 76 % and 21 %
    err = recovery(0.7, 1.0, seed=seed)
    assert np.median(err) < 0.02 and np.percentile(err, 90) < 0.05, err


@pytest.mark.parametrize("seed", [4, 9])
def test_packing_recovered_at_one_fsigma_r_with_blur(seed):
    # mean load 1 fsigma R, blur 1 px: these two packings were lost with 400 candidates and
    # 3 starts per disk (joint p90 58 % and 88 %)
    err = recovery(1.0, 1.0, seed=seed)
    assert np.median(err) < 0.02 and np.percentile(err, 90) < 0.05, err


@pytest.mark.parametrize("seed", [1, 3])
def test_packing_recovered_at_1p5_fsigma_r_with_blur(seed):
    # mean load 1.5 fsigma R, blur 1 px: without the per-contact start and the robust joint
    # fit these two packings ended at joint p90 90 % and 72 %
    err = recovery(1.5, 1.0, seed=seed)
    assert np.median(err) < 0.02 and np.percentile(err, 90) < 0.05, err


def test_packing_recovered_at_two_fringes_with_blur():
    # mean load 2 fsigma R, blur 1 px: lost (a strict expected failure) until the packing
    # scan, each contact seen from both its disks, put the disks at wrong orders right
    err = recovery(2.0, 1.0, seed=3)
    assert np.median(err) < 0.02 and np.percentile(err, 90) < 0.05, err


@pytest.mark.parametrize("seed", [3, 4])
def test_a_start_at_the_truth_is_kept_at_three_fsigma_r_with_blur_1p5(seed):
    # mean load 3 fsigma R, blur 1.5 px, noise 0.05: each disk refined from its true forces
    # (as the propagation, the packing scan and the consensus refine their starts) stays
    # within 5 % of the mean force; through the coarse unblurred scans and fit, which draw
    # sharp fringes where the photo is grey, two disks of each packing left it (12-106 %)
    from forcetopo.photo.solve.disk_fit import fit_disk

    centers, radii, contacts, fn, ft, image = photo(3.0, 1.5, seed)
    scale = float(np.mean(np.hypot(fn, ft)))
    for k in range(radii.size):
        idx, ang = contacts.of_disk(k)
        fit = fit_disk(image, centers[k], radii[k], ang, start=np.vstack([fn[idx], ft[idx]]),
                       starts=0, fsigma=FSIGMA, m_per_px=M_PER_PX, blur=1.5)
        err = np.hypot(fit.fn - fn[idx], fit.ft - ft[idx]) / scale
        assert err.max() < 0.05, (k, err)
