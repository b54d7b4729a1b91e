"""Finite contact width in the solver: photos of loads spread over an arc (a Hertz-like
pressure, ``contact_width``) are fitted back with the same width, and a point-load model
fits them worse."""


import numpy as np
import pytest

from forcetopo.errors import InputError
from forcetopo.photo.solve.packing_fit import fit_disk, model_image, solve_packing
from forcetopo.photo.solve.from_photo import SolveOptions
from photo_cases import FSIGMA, M_PER_PX, R, disk_row, row_loads

WIDTH = 0.12


def _photo(width, load=0.8, seed=0):
    """Three disks in a row between two walls, loaded along the row (``load`` in units of
    fsigma R), the middle one also squeezed across it at half that load."""
    centers, radii, contacts = disk_row()
    fn, ft = row_loads(contacts, load)
    image = model_image((100, 260), centers, radii, contacts, fn, ft, fsigma=FSIGMA,
                        m_per_px=M_PER_PX, field="dark", gain=0.8, offset=0.1,
                        contact_width=width)
    rng = np.random.default_rng(seed)
    image = np.nan_to_num(image, nan=0.0) + rng.normal(0.0, 0.02, image.shape)
    return image, centers, radii, contacts, fn, ft


@pytest.mark.parametrize("load", [0.4, 0.8])
def test_spread_loads_recovered_with_their_width(load):
    image, centers, radii, contacts, fn, ft = _photo(WIDTH, load)
    kw = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, field="dark", fit_gain=True)
    sol = solve_packing(image, centers, radii, contacts, contact_width=WIDTH, **kw)
    err = np.hypot(sol.fn - fn, sol.ft - ft) / np.mean(fn)
    assert np.max(err) < 0.03
    assert np.min(sol.r2) > 0.95
    point = solve_packing(image, centers, radii, contacts, **kw)
    assert np.median(point.r2) < np.median(sol.r2) - 0.01


def test_one_disk_fit_with_width_beats_point_loads():
    image, centers, radii, contacts, fn, ft = _photo(WIDTH, 0.8, seed=1)
    idx, ang = contacts.of_disk(1)
    kw = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, field="dark", fit_gain=True)
    spread = fit_disk(image, centers[1], R, ang, contact_width=WIDTH, **kw)
    point = fit_disk(image, centers[1], R, ang, **kw)
    np.testing.assert_allclose(spread.fn, fn[idx], rtol=0.03, atol=0.02 * np.mean(fn))
    assert spread.r2 > point.r2


def test_bad_contact_width_option_is_refused():
    with pytest.raises(InputError, match="contact_width"):
        SolveOptions(fsigma=140.0, m_per_px=1e-4, contact_width=1.5)
