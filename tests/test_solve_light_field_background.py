"""Light-field camera photos: the illumination's gradient over each disk is fitted by default
(``SolveOptions(fit_background="auto")``), since a lightly loaded disk in light field shows
the light at full strength and, without the gradient in the model, its loads are grown to
match the gradient. Known truth: an 8-bit render with a gradient on every disk."""


import numpy as np
import pytest

from forcetopo.photo.solve.from_photo import SolveOptions, resolve_optics, solve_photo
from forcetopo.photo.solve.packing_fit import model_image
from photo_cases import FSIGMA, M_PER_PX, disk_row, row_loads, write_camera_photo

GRADIENTS = np.array([[0.10, -0.06], [-0.08, 0.09], [0.05, 0.10]])


def _light_photo(tmp_path, load=0.25, gradients=GRADIENTS):
    """Three disks in a row between two walls, the middle one also squeezed across it, in
    light field (gain 0.4, offset 0.35 on a bright 0.9 background), each disk's level
    tilted by ``gradients`` (a linear gradient, zero mean over the disk), noise sd 0.01,
    written as an 8-bit PNG (a camera photo)."""
    centers, radii, contacts = disk_row(60.0)
    fn, ft = row_loads(contacts, load)
    model = model_image((120, 280), centers, radii, contacts, fn, ft, fsigma=FSIGMA,
                        m_per_px=M_PER_PX, field="light", gain=0.4, offset=0.35,
                        background=gradients)
    image = np.nan_to_num(model, nan=0.9)
    image += np.random.default_rng(5).normal(0.0, 0.01, image.shape)
    photo, contacts_csv = write_camera_photo(tmp_path, "light.png", image, contacts)
    return photo, image, centers, radii, contacts_csv, fn, ft


def _error(solution, fn, ft):
    return np.hypot(solution.fn - fn, solution.ft - ft) / np.mean(np.hypot(fn, ft))


def test_light_field_camera_photo_fits_the_gradient_and_the_loads(tmp_path):
    photo, _, centers, radii, contacts, fn, ft = _light_photo(tmp_path)
    base = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, field="light", disks=(centers, radii),
                contacts=contacts, walls="none", starts=4, blur=0.0)
    auto = solve_photo(photo, SolveOptions(**base))
    assert auto.fit_background and "background gradient fitted" in auto.optics_reason
    np.testing.assert_allclose(auto.solution.background[:, :2], GRADIENTS, atol=0.02)
    err = _error(auto.solution, fn, ft)
    assert np.max(err) < 0.05, err
    plain = solve_photo(photo, SolveOptions(**base, fit_background=False))
    # without the gradient the fit loads the disks to match it
    assert np.max(_error(plain.solution, fn, ft)) > 3 * np.max(err)
    assert np.median(plain.solution.r2) < np.median(auto.solution.r2) - 0.05


@pytest.mark.parametrize("field, fitted", [("light", True), ("dark", True)])
def test_auto_background_on_camera_photos_in_either_field(tmp_path, field, fitted):
    photo, image, centers, radii, _, _, _ = _light_photo(tmp_path)
    o = SolveOptions(fsigma=FSIGMA, m_per_px=M_PER_PX, disks=(centers, radii))
    assert o.fit_background == "auto"
    assert resolve_optics(photo, o, image, centers, radii, field=field)[2] is fitted
    given = SolveOptions(fsigma=FSIGMA, m_per_px=M_PER_PX, disks=(centers, radii),
                         fit_background=False)
    assert resolve_optics(photo, given, image, centers, radii, field=field)[2] is False
