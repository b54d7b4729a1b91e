"""The force solver's consensus passes and joint-fit bounds on a synthetic photo with a known
truth: skipping repeated refits changes no result; fitted gains stay in [0, MAX_GAIN] and
forces below the resolvable load."""

from __future__ import annotations

import math

import numpy as np
import pytest

from forcetopo.photo.solve import packing_fit as S
from forcetopo.photo.solve.disk_fit import MAX_GAIN, _resolvable_load, _stride
from forcetopo.photo.render.image import Optics, render_photo
from forcetopo.photo.render.scene import ContactForces, Scene
from test_photo_solve import balanced_forces  # random balanced forces, fn >= 0.2 mean

FSIGMA = 100.0   # N/m
M_PER_PX = 1e-4  # m per pixel


def packing(radius=20.0):
    """Six touching disks in two rows, with boundary contacts on the outside."""
    centers = np.array([(30 + a * 2 * radius, 30 + b * 2 * radius) for a in range(2)
                        for b in range(3)], dtype=float)
    radii = np.full(len(centers), radius)
    boundary = [(k, math.pi) for k in (0, 3)] + [(k, 0.0) for k in (2, 5)] + \
        [(k, -math.pi / 2) for k in (0, 1, 2)] + [(k, math.pi / 2) for k in (3, 4, 5)]
    return centers, radii, S.contact_list(centers, radii, tolerance=0.05, boundary=boundary)


def make_photo(level, noise):
    """A render of :func:`packing` with mean force ``level * fsigma R``, gain 0.45."""
    centers, radii, contacts = packing()
    rng = np.random.default_rng(5)
    fn, ft = balanced_forces(centers, radii, contacts, rng,
                             level * FSIGMA * 20 * M_PER_PX)
    scene = Scene.build(centers, radii, ContactForces.from_arrays(
        contacts.i, contacts.j, fn, ft, contacts.angle), margin=6)
    image = render_photo(scene, Optics(fsigma=FSIGMA, m_per_px=M_PER_PX, gain=0.45,
                                       offset=0.1, noise=noise), seed=2).image
    return image, centers, radii, contacts, fn, ft


@pytest.fixture(scope="module")
def photo():
    return make_photo(0.6, 0.03)


def test_skipped_refits_change_no_fit(monkeypatch):
    # loads of 1.5 fringes and one start: disks found at wrong orders, several passes
    image, centers, radii, contacts = make_photo(1.5, 0.05)[:4]
    kw = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, fit_gain=True, starts=1, candidates=80,
              packing_scans=0, propagation=False)  # the consensus passes alone
    calls = []
    original = S.fit_disk

    def counting(*args, **kwargs):
        calls.append(kwargs.get("start") is not None)
        return original(*args, **kwargs)

    monkeypatch.setattr(S, "fit_disk", counting)
    fast = S.fit_disks(image, centers, radii, contacts, consensus=3, **kw)
    refits_fast = sum(calls)
    # the same passes without the memory of past refits
    calls.clear()
    slow = S.fit_disks(image, centers, radii, contacts, consensus=0, **kw)
    for _ in range(3):
        if not S._consensus_pass(image, centers, radii, contacts, slow, stop=None,
                                 **{k: v for k, v in kw.items()
                                    if k not in ("packing_scans", "propagation")}):
            break
    assert 0 < refits_fast < sum(calls)  # some refits were skipped
    for a, b in zip(fast, slow):
        np.testing.assert_array_equal(a.fn, b.fn)
        np.testing.assert_array_equal(a.ft, b.ft)
        assert a.gain == b.gain and a.offset == b.offset


def test_joint_fit_bounds_gains_and_loads(photo):
    image, centers, radii, contacts, fn, ft = photo
    sol = S.solve_packing(image, centers, radii, contacts, fsigma=FSIGMA, m_per_px=M_PER_PX,
                          fit_gain=True)
    assert np.all((sol.gain >= 0) & (sol.gain <= MAX_GAIN))
    limit = 2 * _resolvable_load(20.0, _stride(20.0, S.DEFAULT_MASK,
                                               S.DEFAULT_MAX_DISK_PIXELS)) \
        * FSIGMA * 20.0 * M_PER_PX
    assert np.all(sol.fn <= limit * (1 + 1e-12)) and np.all(np.abs(sol.ft) <= limit)
    # the truth (gain 0.45) is within the bounds: it is found
    np.testing.assert_allclose(np.median(sol.gain), 0.45, atol=0.05)
    err = np.hypot(sol.fn - fn, sol.ft - ft) / np.mean(np.hypot(fn, ft))
    assert np.median(err) < 0.05


def test_joint_trust_is_tighter_where_the_disks_fit_to_the_noise():
    # residuals at one level (noise 0.05) and one disk 40 % above it: full weight under the
    # general rule (twice the median), down-weighted under the joint fit's tight rule; a
    # wide spread of residuals (a real photo's) keeps the general rule
    from forcetopo.photo.solve.packing_fit import _disk_trust

    rng = np.random.default_rng(0)
    rms = 0.05 * (1 + 0.02 * rng.standard_normal(40))
    rms[7] = 0.07
    fitted = np.ones(40, dtype=bool)
    assert _disk_trust(rms, fitted)[7] == 1.0
    tight = _disk_trust(rms, fitted, tight=True)
    assert tight[7] < 0.85 and np.sum(tight < 1) == 1
    wide = np.geomspace(0.02, 0.045, 40)
    wide[7] = 0.07
    np.testing.assert_array_equal(_disk_trust(wide, fitted, tight=True),
                                  _disk_trust(wide, fitted))
