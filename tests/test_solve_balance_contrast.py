"""The joint fit's balance weight is relative to the photo's fringe contrast (the disks'
fitted gains): the same photo at a tenth of the contrast gives the same forces, also where the
photo's fringes and the balance disagree (docs/solve.md, *The balance weight*)."""


import numpy as np
import pytest

from forcetopo.photo import ContactForces, Optics, Scene, render_photo
from forcetopo.photo.solve.packing_fit import fit_disks, solve_packing
from photo_cases import FSIGMA, M_PER_PX, R, disk_row


@pytest.fixture(scope="module")
def unbalanced_row():
    # three disks in a row, the middle one drawn with 0.25 and 0.45 fsigma R on its two
    # contacts: no balanced set of forces draws these fringes, so the joint fit trades the
    # balance rows against the pixels
    centers, radii, contacts = disk_row(squeezed=False)
    unit = FSIGMA * R * M_PER_PX
    touches_0 = (contacts.i == 0) | (contacts.j == 0)
    fn = np.where(touches_0, 0.25, 0.45) * unit
    scene = Scene.build(centers, radii, ContactForces.from_arrays(
        contacts.i, contacts.j, fn, np.zeros(contacts.m), contacts.angle))
    image = render_photo(scene, Optics(fsigma=FSIGMA, m_per_px=M_PER_PX, noise=0.01),
                         seed=0).image
    return image, centers, radii, contacts, unit


def solved(image, centers, radii, contacts):
    kw = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, field="dark", fit_gain=True)
    fits = fit_disks(image, centers, radii, contacts, **kw)
    return fits, solve_packing(image, centers, radii, contacts, disk_fits=fits, **kw)


def test_forces_do_not_depend_on_the_contrast(unbalanced_row):
    image, centers, radii, contacts, unit = unbalanced_row
    fits, full = solved(image, centers, radii, contacts)
    low_fits, low = solved(0.3 + 0.1 * image, centers, radii, contacts)
    assert [f.gain for f in low_fits] == pytest.approx([0.1 * f.gain for f in fits], rel=0.05)
    # the per-disk fits see the same fringes; the joint fit trades them against the balance
    # the same way at both contrasts
    assert np.max(np.abs(low.fn - full.fn)) < 0.01 * unit
    # and the trade is a real one: the middle disk is neither left at its own fringes nor
    # balanced exactly
    mid = np.flatnonzero((contacts.i == 1) | (contacts.j == 1))
    gap = abs(full.fn[mid[0]] - full.fn[mid[1]])
    assert 0.02 * unit < gap < 0.19 * unit
