"""The contact width and the fringes' blur measured on a photo's own fringes
(:mod:`forcetopo.photo.solve.fringe_optics`): renders with a known width and blur give them
back, a render of point loads gives no width, and ``contact_width="auto"`` measures nothing
on a render."""

import numpy as np
import pytest

from forcetopo.errors import InputError
from forcetopo.photo.solve.fringe_optics import contact_width_profile, fringe_blur_profile
from forcetopo.photo.solve.from_photo import SolveOptions, resolve_fringe_optics
from forcetopo.photo.solve.packing_fit import model_image
from photo_cases import FSIGMA, M_PER_PX, disk_row, row_loads

KW = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, field="dark", fit_gain=True)


def _photo(width, blur, load=0.9, seed=0):
    """The three disks in a row (radius 40 px), loaded ``load`` fsigma R along the row,
    rendered with a contact half-width ``width`` and a blur ``blur`` [px], noise 0.01."""
    centers, radii, contacts = disk_row()
    fn, ft = row_loads(contacts, load)
    image = model_image((100, 260), centers, radii, contacts, fn, ft, fsigma=FSIGMA,
                        m_per_px=M_PER_PX, field="dark", gain=0.7, offset=0.1,
                        contact_width=width, blur=blur)
    image = np.nan_to_num(image, nan=0.0)
    image += np.random.default_rng(seed).normal(0.0, 0.01, image.shape)
    return image, centers, radii, contacts


@pytest.mark.parametrize("width", [0.0, 0.12])
def test_contact_width_recovered(width):
    image, centers, radii, contacts = _photo(width, 0.0)
    profile = contact_width_profile(image, centers, radii, contacts, **KW)
    assert profile.disks.size == 3
    assert abs(profile.best - width) < 0.03
    # the profile's minimum is where the truth is, not at the trial next to it
    assert profile.ssr[np.argmin(np.abs(profile.values - width))] == profile.ssr.min()


def test_fringe_blur_recovered_from_a_smaller_edge_blur():
    image, centers, radii, contacts = _photo(0.1, 2.0, seed=1)
    profile = fringe_blur_profile(image, centers, radii, contacts, edge_blur=1.0,
                                  contact_width=0.1, **KW)
    assert abs(profile.best - 2.0) < 0.4


def test_auto_measures_nothing_on_a_render(tmp_path):
    image, centers, radii, contacts = _photo(0.12, 0.0)
    path = tmp_path / "render.tiff"
    import tifffile

    tifffile.imwrite(path, image.astype(np.float32))
    o = SolveOptions(fsigma=FSIGMA, m_per_px=M_PER_PX)
    assert o.contact_width == "auto"
    blur, width, reason = resolve_fringe_optics(path, o, image, centers, radii, contacts,
                                                field="dark", blur=0.0, fit_gain=False,
                                                fit_background=False)
    assert (blur, width, reason) == (0.0, 0.0, "")


def test_bad_contact_width_names_the_field():
    with pytest.raises(InputError, match="contact_width"):
        SolveOptions(fsigma=FSIGMA, m_per_px=M_PER_PX, contact_width="wide")


def test_no_estimate_without_disks_that_fit():
    # a photo of noise: no disk's first fit explains it (R² < 0.7), so nothing is measured
    _, centers, radii, contacts = _photo(0.12, 0.0)
    noise = np.random.default_rng(5).uniform(0.0, 1.0, (100, 260))
    profile = contact_width_profile(noise, centers, radii, contacts, **KW)
    assert profile.disks.size == 0 and np.isnan(profile.best)
