"""The per-contact start (forcetopo.photo.solve.contact_start) and the joint fit's disk weights
(forcetopo.photo.solve.packing_fit._disk_trust)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from forcetopo.photo.solve.contact_start import contact_start
from forcetopo.photo.solve.disk_fit import _disk_crop, _select_pixels
from forcetopo.photo.render.image import Optics, render_photo
from forcetopo.photo.render.scene import ContactForces, Scene
from forcetopo.photo.solve.packing_fit import _disk_trust

FSIGMA = 100.0   # N/m
M_PER_PX = 1e-4  # m per pixel
RADIUS = 25.0    # px


def one_disk(fn, ft, angles, blur):
    """A photo of one disk at the centre of a 70 x 70 image with the given contact loads."""
    centers = np.array([[35.0, 35.0]])
    z = len(angles)
    scene = Scene.build(centers, np.array([RADIUS]), ContactForces.from_arrays(
        np.zeros(z, dtype=np.int64), np.full(z, -1, dtype=np.int64), np.asarray(fn),
        np.asarray(ft), np.asarray(angles)), margin=10)
    image = render_photo(scene, Optics(fsigma=FSIGMA, m_per_px=M_PER_PX, blur=blur,
                                       noise=0.05), seed=1).image
    return image, scene.centers[0]


@pytest.mark.parametrize("blur", [0.0, 1.0])
def test_contact_start_finds_each_force_near_it(blur):
    # a balanced three-contact load at about two fringes per fsigma R, started from a
    # scale 40 % off: each contact's normal force is found within 15 % from the fringes
    # near it, and its force vector within 30 % (a spurious tangential force of one
    # direction step is allowed; the refinement needs a start within about 20 %)
    angles = np.array([0.0, 2.0, -2.2])
    n = np.stack([np.cos(angles), np.sin(angles)], 1)
    # normal forces balancing on the three directions (no tangential ones)
    a = np.array([[n[0, 0], n[1, 0], n[2, 0]], [n[0, 1], n[1, 1], n[2, 1]], [1, 1, 1]])
    fn = np.linalg.solve(a, [0, 0, 3 * 2.0 * FSIGMA * RADIUS * M_PER_PX])
    assert (fn > 0).all()
    image, center = one_disk(fn, np.zeros(3), angles, blur)
    crop = _disk_crop(center, RADIUS, angles, image.shape, m_per_px=M_PER_PX, mask=0.9,
                      blur=blur, stride=1)
    if blur > 0:
        dx, dy, fitted, D, S = crop.dx, crop.dy, crop.fitted, crop.D, crop.S
        rows, cols = crop.rows, crop.cols
    else:
        px = _select_pixels(crop, image, RADIUS, angles)
        dx, dy = px.cols - center[1], px.rows - center[0]
        fitted, D, S, rows, cols = np.ones(dx.size, bool), px.D, px.S, px.rows, px.cols
    obs = image[np.clip(rows, 0, image.shape[0] - 1), np.clip(cols, 0, image.shape[1] - 1)]
    loads = contact_start(dx, dy, obs, fitted, D, S, RADIUS, angles, fsigma=FSIGMA,
                          m_per_px=M_PER_PX, field="dark", gain=1.0, offset=0.0, blur=blur,
                          stride=1, scale=0.6 * float(fn.mean()), grid=crop.shape)
    assert np.abs(loads[0] / fn - 1).max() < 0.15, (loads, fn)
    assert (np.hypot(loads[0] - fn, loads[1]) / fn).max() < 0.3, (loads, fn)


def test_disk_trust_weights_only_the_outliers_down():
    rms = np.array([0.05, 0.051, 0.049, 0.05, 0.3, np.nan, 0.09])
    fitted = np.array([True] * 5 + [False, True])
    trust = _disk_trust(rms, fitted)
    assert np.allclose(trust[[0, 1, 2, 3, 6]], 1.0)
    limit = 2.0 * float(np.median(rms[fitted]))  # the median over the fitted disks
    assert trust[4] == pytest.approx((limit / 0.3) ** 2)
    assert trust[5] == 1.0
    assert np.all(_disk_trust(rms[:2], fitted[:2]) == 1.0)  # too few disks to judge
    assert math.isclose(_disk_trust(np.array([0.05, 0.05, 0.05, 50.0]),
                                    np.ones(4, bool))[3], 1e-3)
