"""forcetopo.photo.render.image and .scene: synthetic photos against direct stress evaluations, pixel
membership, overlaps, contacts seen from both disks, camera effects, bad input."""

import math

import numpy as np
import pytest

from forcetopo.errors import InputError
from forcetopo.photo.render.image import Optics, render_photo
from forcetopo.photo.render.scene import ContactForces, Scene, disk_loads, read_contacts_csv
from forcetopo.photo.render.stress import fringe_intensity
from reference.photo_stress_naive import disk_stress_naive

SCALE = 1e-4  # m per pixel
DIAMETRAL = [math.pi / 2, -math.pi / 2]


def one_disk(fn=2.0, ft=0.0, center=(20.0, 21.3), radius=15.2, angles=DIAMETRAL, shape=None):
    k = len(angles)
    contacts = ContactForces.from_arrays([0] * k, [-1] * k, np.broadcast_to(fn, k),
                                         np.broadcast_to(ft, k), angles)
    return Scene.build([center], [radius], contacts, shape)


def expected_intensity(scene, rows, cols, fsigma, field="dark"):
    """Intensity from the independent per-point stress at the given pixel positions of disk 0."""
    loads = disk_loads(scene.centers, scene.contacts)
    angles, fn, ft = loads.of(0)
    r_m = scene.radii[0] * SCALE
    x = (cols - scene.centers[0, 1]) * SCALE
    y = (rows - scene.centers[0, 0]) * SCALE
    sxx, syy, sxy = disk_stress_naive(x, y, r_m, angles, fn, ft)
    return fringe_intensity(np.hypot(sxx - syy, 2 * sxy), fsigma, field)


def test_each_pixel_shows_the_intensity_at_its_centre():
    scene = one_disk(fn=[1.5, 1.2, 0.8], ft=[0.2, -0.1, 0.05], angles=[0.4, 2.5, -1.9])
    photo = render_photo(scene, Optics(fsigma=90.0, m_per_px=SCALE))
    rows, cols = np.nonzero(photo.labels == 0)
    want = expected_intensity(scene, rows, cols, 90.0)
    np.testing.assert_allclose(photo.image[rows, cols], want, atol=1e-9)
    assert not photo.image[photo.labels < 0].any()


def test_pixel_belongs_to_disk_when_its_centre_is_within_r():
    scene = one_disk(center=(30.4, 25.7), radius=12.3, shape=(60, 50))
    photo = render_photo(scene, Optics(fsigma=90.0, m_per_px=SCALE))
    rows, cols = np.mgrid[0:60, 0:50]
    inside = np.hypot(rows - 30.4, cols - 25.7) <= 12.3
    np.testing.assert_array_equal(photo.labels == 0, inside)


def test_disk_at_image_edge_is_clipped():
    scene = one_disk(center=(2.0, 3.0), radius=10.0, shape=(30, 30))
    photo = render_photo(scene, Optics(fsigma=90.0, m_per_px=SCALE))
    rows, cols = np.mgrid[0:30, 0:30]
    np.testing.assert_array_equal(photo.labels == 0, np.hypot(rows - 2, cols - 3) <= 10)


def test_contact_between_two_disks_loads_both_oppositely():
    """A pair contact equals, on each disk, a boundary contact at the line of centres (i) and
    at the opposite direction (j) with the same fn and ft."""
    centers = np.array([[30.0, 25.0], [42.0, 52.0]])
    radii = np.array([14.0, 15.55])
    d = centers[1] - centers[0]
    a = math.atan2(d[0], d[1])
    pair = ContactForces.from_arrays([0, 0, 1], [1, -1, -1], [2.0, 1.0, 0.7], [0.3, -0.2, 0.1],
                                     [np.nan, a + 2.0, a - 2.5])
    scene = Scene.build(centers, radii, pair, (75, 80))
    optics = Optics(fsigma=120.0, m_per_px=SCALE)
    photo = render_photo(scene, optics)
    separate = ContactForces.from_arrays([0, 0, 1, 1], [-1, -1, -1, -1], [2.0, 1.0, 2.0, 0.7],
                                         [0.3, -0.2, 0.3, 0.1],
                                         [a, a + 2.0, a + math.pi, a - 2.5])
    alone = render_photo(Scene.build(centers, radii, separate, (75, 80)), optics)
    np.testing.assert_allclose(photo.image, alone.image, atol=1e-12)
    rows, cols = np.nonzero(photo.labels == 1)
    sub = Scene.build(centers[1:], radii[1:], ContactForces.from_arrays(
        [0, 0], [-1, -1], [2.0, 0.7], [0.3, 0.1], [a + math.pi, a - 2.5]))
    np.testing.assert_allclose(photo.image[rows, cols],
                               expected_intensity(sub, rows, cols, 120.0), atol=1e-9)


def test_overlapping_disks_split_at_the_radical_line():
    centers = np.array([[20.0, 20.0], [20.0, 38.0]])
    radii = np.array([12.0, 9.0])
    scene = Scene.build(centers, radii, ContactForces.empty(), (40, 60))
    labels = render_photo(scene, Optics(fsigma=100.0, m_per_px=SCALE)).labels
    rows, cols = np.mgrid[0:40, 0:60]
    p0 = (rows - 20.0) ** 2 + (cols - 20.0) ** 2 - 144.0
    p1 = (rows - 20.0) ** 2 + (cols - 38.0) ** 2 - 81.0
    want = np.where((p0 <= 0) & ((p0 <= p1) | (p1 > 0)), 0, np.where(p1 <= 0, 1, -1))
    np.testing.assert_array_equal(labels, want)
    # the radical line of these circles: x = (d^2 + r0^2 - r1^2) / (2 d) from centre 0
    x_line = 20.0 + (18.0 ** 2 + 144.0 - 81.0) / 36.0
    assert labels[20, int(math.floor(x_line))] == 0 and labels[20, int(math.ceil(x_line))] == 1


def test_supersampling_averages_subpixel_samples():
    scene = one_disk(fn=3.0, radius=10.0, center=(12.0, 12.0), shape=(25, 25))
    s = 3
    photo = render_photo(scene, Optics(fsigma=60.0, m_per_px=SCALE, supersample=s))
    offsets = (np.arange(s) + 0.5) / s - 0.5
    for row, col in [(12, 12), (5, 12), (12, 3), (3, 6), (21, 15)]:
        sr, sc = np.meshgrid(row + offsets, col + offsets, indexing="ij")
        inside = np.hypot(sr - 12.0, sc - 12.0) <= 10.0
        values = np.zeros(sr.shape)
        values[inside] = expected_intensity(scene, sr[inside], sc[inside], 60.0)
        np.testing.assert_allclose(photo.image[row, col], values.mean(), atol=1e-9)


def test_light_field_complements_dark_field_on_disks():
    scene = one_disk(fn=[1.0, 1.0], ft=[0.1, -0.1])
    dark = render_photo(scene, Optics(fsigma=80.0, m_per_px=SCALE))
    light = render_photo(scene, Optics(fsigma=80.0, m_per_px=SCALE, field="light"))
    on = dark.labels == 0
    np.testing.assert_allclose(dark.image[on] + light.image[on], 1.0)
    # the background is what unloaded material shows: black, resp. full light
    assert not dark.image[~on].any()
    np.testing.assert_array_equal(light.image[~on], 1.0)


def test_gain_offset_background_and_gamma():
    scene = one_disk()
    base = render_photo(scene, Optics(fsigma=80.0, m_per_px=SCALE)).image
    on = render_photo(scene, Optics(fsigma=80.0, m_per_px=SCALE)).labels == 0
    styled = render_photo(scene, Optics(fsigma=80.0, m_per_px=SCALE, gain=0.5, offset=0.2,
                                        background=0.9, gamma=2.0)).image
    np.testing.assert_allclose(styled[on], np.sqrt(0.2 + 0.5 * base[on]))
    np.testing.assert_allclose(styled[~on], math.sqrt(0.9))


def test_colour_channels_use_their_own_fsigma():
    scene = one_disk(fn=[2.0, 2.0], ft=[0.2, -0.2])
    rgb = render_photo(scene, Optics(fsigma=(70.0, 90.0, 130.0), m_per_px=SCALE)).image
    assert rgb.shape == scene.shape + (3,)
    for ch, fs in enumerate((70.0, 90.0, 130.0)):
        grey = render_photo(scene, Optics(fsigma=fs, m_per_px=SCALE)).image
        np.testing.assert_array_equal(rgb[:, :, ch], grey)


def test_blur_and_seeded_noise():
    from scipy.ndimage import gaussian_filter

    scene = one_disk(shape=(60, 60), center=(30.0, 30.0))
    clean = render_photo(scene, Optics(fsigma=80.0, m_per_px=SCALE, background=0.5,
                                       offset=0.1, gain=0.8)).image
    blurred = render_photo(scene, Optics(fsigma=80.0, m_per_px=SCALE, background=0.5,
                                         offset=0.1, gain=0.8, blur=1.5)).image
    np.testing.assert_allclose(blurred, gaussian_filter(clean, 1.5, mode="nearest"), atol=1e-12)
    noisy = [render_photo(scene, Optics(fsigma=80.0, m_per_px=SCALE, background=0.5,
                                        offset=0.1, gain=0.8, noise=0.05), seed=s).image
             for s in (7, 7, 8)]
    np.testing.assert_array_equal(noisy[0], noisy[1])
    assert not np.array_equal(noisy[0], noisy[2])
    residual = (noisy[0] - clean)[:10, :10]  # background, far from clipping
    assert 0.04 < residual.std() < 0.06


def test_disk_loads_assembly():
    centers = np.array([[0.0, 0.0], [0.0, 10.0], [10.0, 0.0]])
    c = ContactForces.from_arrays([0, 0, 1], [1, 2, -1], [1.0, 2.0, 3.0], [0.1, 0.2, 0.3],
                                  [np.nan, 99.0, 1.0])
    loads = disk_loads(centers, c)
    np.testing.assert_array_equal(loads.start, [0, 2, 4, 5])
    np.testing.assert_allclose(loads.of(0)[0], [0.0, math.pi / 2])   # line of centres
    np.testing.assert_allclose(sorted(loads.of(1)[0]), [1.0, math.pi])
    np.testing.assert_allclose(loads.of(2)[0], [-math.pi / 2])
    np.testing.assert_allclose(loads.of(2)[1:], [[2.0], [0.2]])


@pytest.mark.parametrize("i, j, fn, angle, match", [
    (0, 5, 1.0, 0.0, "j must be a disk index"),
    (3, -1, 1.0, 0.0, "i must be a disk index"),
    (0, 0, 1.0, 0.0, "cannot touch itself"),
    (0, 1, -1.0, 0.0, "fn = -1.0 < 0"),
    (0, -1, 1.0, np.nan, "needs its angle"),
    (0, -2, 1.0, 0.0, "or -1"),
])
def test_bad_contacts_are_input_errors(i, j, fn, angle, match):
    contacts = ContactForces.from_arrays([i], [j], [fn], [0.0], [angle])
    with pytest.raises(InputError, match=match):
        Scene.build([[5.0, 5.0], [5.0, 15.0]], [5.0, 5.0], contacts)


@pytest.mark.parametrize("kwargs, match", [
    (dict(fsigma=0.0), "fsigma"), (dict(field="grey"), "field"), (dict(m_per_px=-1.0), "m_per_px"),
    (dict(supersample=0), "supersample"), (dict(noise=-0.1), "noise"),
])
def test_bad_optics_are_input_errors(kwargs, match):
    with pytest.raises(InputError, match=match):
        Optics(**({"fsigma": 100.0, "m_per_px": SCALE} | kwargs))


def test_read_contacts_csv(tmp_path):
    path = tmp_path / "c.csv"
    path.write_text("fn,ft,i,j,angle,fn_err\n1.5,0.1,0,1,,0.01\n2.0,-0.2,1,-1,0.5,0.02\n")
    c = read_contacts_csv(path)
    np.testing.assert_array_equal(c.i, [0, 1])
    np.testing.assert_array_equal(c.j, [1, -1])
    np.testing.assert_allclose(c.fn, [1.5, 2.0])
    assert math.isnan(c.angle[0]) and c.angle[1] == 0.5
    path.write_text("i,j,fn\n0,1,2\n")
    with pytest.raises(InputError, match="lacks column"):
        read_contacts_csv(path)
    path.write_text("i,j,fn,ft\n0,x,2,0\n")
    with pytest.raises(InputError, match="line 2"):
        read_contacts_csv(path)
    with pytest.raises(InputError, match="no such"):
        read_contacts_csv(tmp_path / "missing.csv")


@pytest.mark.parametrize("name", ["render.stress", "render.image"])
def test_examples_run_as_written(name):
    import doctest
    import importlib

    result = doctest.testmod(importlib.import_module(f"forcetopo.photo.{name}"))
    assert result.attempted > 0 and result.failed == 0
