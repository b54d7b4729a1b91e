"""Camera photos: the optics' blur measured on the disks' edges, and the gain and offset
fitted by default where the photo's intensity scale is not known
(``SolveOptions(blur="auto", fit_gain="auto")``; ``fit_background="auto"``: in light field)."""

import math

import numpy as np
import pytest
from scipy import ndimage as ndi

from forcetopo.errors import InputError
from forcetopo.photo.solve.edge_blur import edge_blur
from forcetopo.photo.solve.from_photo import (
    SolveOptions,
    camera_photo,
    resolve_optics,
    solve_photo,
)
from forcetopo.photo.solve.packing_fit import model_image
from photo_cases import FSIGMA, M_PER_PX, R, disk_row, row_loads, write_camera_photo


def _disks_image(sigma, seed=0, shape=(220, 300)):
    """Four disks (two touching) of uniform brightness 0.35 on a 0.05 background, blurred
    by a Gaussian of ``sigma`` pixels (scipy), with noise sd 0.01."""
    centers = np.array([[60.0, 60.0], [60.0, 140.0], [160.0, 90.0], [150.0, 220.0]])
    radii = np.array([R, R, 45.0, 35.0])
    yy, xx = np.mgrid[: shape[0], : shape[1]]
    image = np.full(shape, 0.05)
    for c, r in zip(centers, radii):
        image[(yy - c[0]) ** 2 + (xx - c[1]) ** 2 <= r ** 2] = 0.35
    image = ndi.gaussian_filter(image, sigma) if sigma > 0 else image
    image += np.random.default_rng(seed).normal(0.0, 0.01, shape)
    return image, centers, radii


@pytest.mark.parametrize("sigma", [1.0, 2.0, 3.5])
def test_edge_blur_measures_the_gaussian_of_the_optics(sigma):
    image, centers, radii = _disks_image(sigma)
    assert edge_blur(image, centers, radii) == pytest.approx(sigma, rel=0.15)


def test_edge_blur_ignores_a_radius_a_pixel_or_two_off():
    image, centers, radii = _disks_image(2.0, seed=1)
    assert edge_blur(image, centers, radii - 1.5) == pytest.approx(2.0, rel=0.15)
    assert edge_blur(image, centers, radii + 1.5) == pytest.approx(2.0, rel=0.15)


def test_edge_blur_without_disks_or_free_rim_is_nan():
    image, centers, radii = _disks_image(2.0)
    assert math.isnan(edge_blur(image, centers[:0], radii[:0]))
    flat = np.full((120, 120), 0.2)
    assert math.isnan(edge_blur(flat, np.array([[60.0, 60.0]]), np.array([30.0])))


def test_camera_photo_tells_camera_files_from_renders(tmp_path):
    import cv2

    from forcetopo.photo.render.files import write_photo_png

    grey = (np.random.default_rng(0).random((40, 50)) * 255).astype(np.uint8)
    cv2.imwrite(str(tmp_path / "a.jpg"), grey)
    cv2.imwrite(str(tmp_path / "b.png"), grey)
    cv2.imwrite(str(tmp_path / "c.png"), grey.astype(np.uint16) * 257)
    cv2.imwrite(str(tmp_path / "d.tiff"), np.dstack([grey] * 3))
    cv2.imwrite(str(tmp_path / "f.tiff"), grey.astype(np.uint16) * 257)
    cv2.imwrite(str(tmp_path / "g.tiff"), grey.astype(np.float32) / 255)
    write_photo_png(tmp_path / "e.png", grey / 255.0, bits=8, metadata={"request": {}})
    names = ("a.jpg", "b.png", "c.png", "d.tiff", "e.png", "f.tiff", "g.tiff")
    assert [camera_photo(tmp_path / n) for n in names] == [True, True, False, True, False,
                                                           False, False]


def _row_photo(tmp_path, blur, gain=0.55, offset=0.12, load=0.7):
    """Three disks in a row between two walls, loaded along the row, the middle one also
    squeezed across it; dimmed (``gain``, ``offset``), blurred by ``blur`` pixels over the
    whole photo (scipy) and written as an 8-bit PNG (a camera photo)."""
    centers, radii, contacts = disk_row(60.0)
    fn, ft = row_loads(contacts, load)
    model = model_image((120, 280), centers, radii, contacts, fn, ft, fsigma=FSIGMA,
                        m_per_px=M_PER_PX, field="dark", gain=gain, offset=offset)
    image = ndi.gaussian_filter(np.nan_to_num(model, nan=0.03), blur)
    image += np.random.default_rng(3).normal(0.0, 0.01, image.shape)
    photo, contacts_csv = write_camera_photo(tmp_path, "row.png", image, contacts)
    return photo, centers, radii, contacts_csv, fn


def test_camera_photo_solved_with_measured_blur_and_fitted_gain(tmp_path):
    photo, centers, radii, contacts, fn = _row_photo(tmp_path, blur=2.0)
    base = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, field="dark", disks=(centers, radii),
                contacts=contacts, walls="none", starts=4)
    auto = solve_photo(photo, SolveOptions(**base))
    assert auto.fit_gain and auto.fit_background
    assert auto.blur == pytest.approx(2.0, rel=0.25)
    assert "camera photo" in auto.optics_reason
    err = np.abs(auto.solution.fn - fn) / fn.mean()
    assert np.median(err) < 0.05, err
    assert np.median(auto.solution.gain) == pytest.approx(0.55, abs=0.08)
    fixed = solve_photo(photo, SolveOptions(**base, blur=0.0, fit_gain=False,
                                            fit_background=False, contact_width=0.0))
    assert fixed.optics_reason == "given"
    assert np.median(auto.solution.r2) > np.median(fixed.solution.r2) + 0.1


def test_auto_optics_on_a_16_bit_photo_keep_the_unit_scale(tmp_path):
    import cv2

    image, centers, radii = _disks_image(2.0)
    photo = tmp_path / "p.png"
    cv2.imwrite(str(photo), np.rint(np.clip(image, 0, 1) * 65535).astype(np.uint16))
    o = SolveOptions(fsigma=FSIGMA, m_per_px=M_PER_PX, disks=(centers, radii))
    blur, gain, background, why = resolve_optics(photo, o, image, centers, radii)
    assert (blur, gain, background) == (0.0, False, False) and "not a camera" in why
    o = SolveOptions(fsigma=FSIGMA, m_per_px=M_PER_PX, disks=(centers, radii), blur=1.5,
                     fit_gain=True, fit_background=False)
    assert resolve_optics(photo, o, image, centers, radii) == (1.5, True, False, "given")


@pytest.mark.parametrize("changes, named", [
    (dict(blur="sharp"), "blur="), (dict(blur=-1.0), "blur="),
    (dict(fit_gain="yes"), "fit_gain="), (dict(fit_background=2), "fit_background="),
])
def test_bad_optics_options_name_the_field(changes, named):
    with pytest.raises(InputError, match=named):
        SolveOptions(fsigma=1.0, m_per_px=1.0, centers="c.csv", **changes)


def test_cli_blur_takes_auto_or_pixels():
    from forcetopo.cli import build_parser

    parse = build_parser().parse_args
    base = ["solve", "p.jpg", "--fsigma", "140", "--m-per-px", "1e-4"]
    assert parse(base).blur == "auto" and parse(base).fit_gain == "auto"
    assert parse(base + ["--blur", "1.5"]).blur == 1.5
    assert parse(base).fit_background == "auto"
    assert parse(base + ["--no-fit-gain", "--fit-background"]).fit_gain is False
    with pytest.raises(SystemExit):
        parse(base + ["--blur", "-2"])
