"""The joint fit with free gains keeps each disk's gain at >= JOINT_GAIN_FLOOR times its per-disk
fit's (docs/photoelastic.md, Step09 frames): a disk may not switch its fringes off."""

import dataclasses

import numpy as np
import pytest

from forcetopo.photo import ContactForces, Optics, Scene, render_photo
from forcetopo.photo.solve import packing_fit
from forcetopo.photo.solve.packing_fit import fit_disks, solve_packing
from photo_cases import FSIGMA, M_PER_PX, R, disk_row


@pytest.fixture(scope="module")
def row_of_disks():
    centers, radii, contacts = disk_row(squeezed=False)
    fn = np.full(contacts.m, 0.3 * FSIGMA * R * M_PER_PX)
    scene = Scene.build(centers, radii, ContactForces.from_arrays(
        contacts.i, contacts.j, fn, np.zeros(contacts.m), contacts.angle))
    image = render_photo(scene, Optics(fsigma=FSIGMA, m_per_px=M_PER_PX, gain=0.3, offset=0.1,
                                       noise=0.01), seed=0).image
    kw = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, field="dark", fit_gain=True)
    return image, centers, radii, contacts, fn, kw, fit_disks(image, centers, radii, contacts,
                                                              **kw)


def test_joint_gains_stay_above_the_floor(row_of_disks, monkeypatch):
    image, centers, radii, contacts, fn, kw, fits = row_of_disks
    assert [f.gain for f in fits] == pytest.approx([0.3] * 3, rel=0.05)
    # per-disk fits claiming twice the photo's fringe contrast on disk 1: the joint fit would
    # bring its gain back to 0.3; the floor holds it at half the claimed 0.9
    claimed = list(fits)
    claimed[1] = dataclasses.replace(fits[1], gain=0.9)
    held = solve_packing(image, centers, radii, contacts, disk_fits=claimed, **kw)
    assert held.gain[1] == pytest.approx(packing_fit.JOINT_GAIN_FLOOR * 0.9, rel=1e-6)
    monkeypatch.setattr(packing_fit, "JOINT_GAIN_FLOOR", 0.0)
    free = solve_packing(image, centers, radii, contacts, disk_fits=claimed, **kw)
    assert free.gain[1] == pytest.approx(0.3, rel=0.05)
    # with consistent per-disk fits the floor is not reached and the forces are recovered
    monkeypatch.undo()
    sol = solve_packing(image, centers, radii, contacts, disk_fits=fits, **kw)
    assert np.all(sol.gain >= packing_fit.JOINT_GAIN_FLOOR * np.array([f.gain for f in fits]))
    np.testing.assert_allclose(np.hypot(sol.fn, sol.ft), fn, rtol=0.02)
