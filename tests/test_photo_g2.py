"""The per-disk G^2 force proxy (forcetopo.photo.g2): analytic intensities, the blur, the
clipping at the unloaded level, the field, the rim, and the crop computation."""

import math

import numpy as np
import pytest
from reference.photo_fringes import fringe_photo

from forcetopo.errors import InputError
from forcetopo.photo import (
    averaging_radii,
    clip_unloaded,
    disk_g2,
    disk_interior_mask,
    disk_means,
    gradient_squared,
    photo_field,
    photo_force_image,
)


@pytest.mark.parametrize("field", ["dark", "light"])
def test_disk_g2_grows_with_force(field):
    forces = [0.05, 0.2, 0.4, 0.1, 0.0]
    image, centers, radii = fringe_photo(forces, shape=(120, 450), field=field,
                                          texture=0.02)
    assert photo_field(image, centers, radii) == field
    g2 = disk_g2(image, centers, radii)
    assert np.argsort(g2).tolist() == np.argsort(forces).tolist()


def test_g2_of_a_paraboloid_is_exact_and_its_disk_mean_analytic():
    """``I = c rho^2`` about the disk centre: centred differences are exact for quadratics,
    so ``G^2 = |grad I|^2 = 4 c^2 rho^2`` at every pixel, and its mean over a disk of radius
    ``a`` is ``2 c^2 a^2`` (continuum), over its pixels exactly the mean of ``4 c^2 rho^2``."""
    c, centre, a = 2e-4, (60.0, 70.0), 36.0
    rows, cols = np.mgrid[0:121, 0:141].astype(float)
    rho2 = (rows - centre[0]) ** 2 + (cols - centre[1]) ** 2
    intensity = c * rho2
    np.testing.assert_allclose(gradient_squared(intensity, smooth=0)[1:-1, 1:-1],
                               4 * c * c * rho2[1:-1, 1:-1], rtol=1e-10, atol=1e-18)
    radius = a / 0.9
    got = disk_g2(intensity, [centre], [radius], blur=0.0, clip=1.0)[0]  # interior 0.9
    inside = rho2 <= a * a
    assert got == pytest.approx(np.mean(4 * c * c * rho2[inside]), rel=1e-12)
    assert got == pytest.approx(2 * c * c * a * a, rel=0.01)
    total = disk_g2(intensity, [centre], [radius], blur=0.0, clip=1.0, statistic="sum")[0]
    assert total == pytest.approx(got * inside.sum(), rel=1e-12)


def test_g2_blur_of_a_sine_divides_by_the_gaussian_transfer():
    """A Gaussian blur of width s multiplies a sine of wavenumber k by exp(-k^2 s^2 / 2), so
    ``G^2`` by exp(-k^2 s^2); the disk mean of the unblurred one is ``A^2 sin^2(k) / 2``
    (centred differences read sin(k) for k)."""
    k, amp, s = 0.25, 0.3, 2.0
    rows, cols = np.mgrid[0:200, 0:200].astype(float)
    wave = 0.5 + amp * np.sin(k * cols)
    plain = disk_g2(wave, [[100.0, 100.0]], [80.0], blur=0.0, clip=1.0)[0]
    assert plain == pytest.approx(amp ** 2 * np.sin(k) ** 2 / 2, rel=0.02)
    blurred = disk_g2(wave, [[100.0, 100.0]], [80.0], blur=s, clip=1.0)[0]
    assert blurred / plain == pytest.approx(np.exp(-(k * s) ** 2), rel=0.01)


def test_clip_unloaded_removes_the_unloaded_side_only():
    rng = np.random.default_rng(3)
    unloaded = 0.6 + 0.02 * rng.standard_normal((50, 50))  # texture around I_0 = 0.6
    mask = np.ones_like(unloaded, dtype=bool)
    light, level = clip_unloaded(unloaded, mask, field="light", clip=0.5)
    assert level == pytest.approx(np.median(unloaded)) and light.max() == level
    np.testing.assert_array_equal(light, np.minimum(unloaded, level))
    dark, level = clip_unloaded(unloaded, mask, field="dark", clip=0.3)
    assert level == pytest.approx(np.quantile(unloaded, 0.7)) and dark.min() == level
    same, level = clip_unloaded(unloaded, mask, field="light", clip=1.0)
    np.testing.assert_array_equal(same, unloaded)
    assert math.isnan(level)
    # light field: a dark fringe survives clipping, a bright blotch of texture does not
    image = unloaded.copy()
    image[10:20, 10:20] = 0.2
    image[30:40, 30:40] = 0.95
    out, _ = clip_unloaded(image, mask, field="light")
    assert out[15, 15] == 0.2 and out[35, 35] <= np.median(image)
    with pytest.raises(InputError, match="field must be one of dark, light"):
        clip_unloaded(image, mask, field="auto")
    with pytest.raises(InputError, match="quantile in"):
        clip_unloaded(image, mask, field="dark", clip=0)


def test_texture_on_the_unloaded_side_does_not_count_in_light_field():
    """Bright texture (above the unloaded level) adds nothing after clipping; without
    clipping it outweighs a weakly loaded disk's fringes and misranks it."""
    forces = [0.0, 0.05, 0.15, 0.3]
    image, centers, radii = fringe_photo(forces, shape=(120, 360), field="light")
    rng = np.random.default_rng(4)
    textured = image + np.where(image > 0.85, 0.1 * rng.uniform(size=image.shape), 0.0)
    clean = disk_g2(image, centers, radii)
    assert clean[0] == 0.0  # unloaded: flat after clipping
    got = disk_g2(textured, centers, radii)
    assert np.argsort(got).tolist() == [0, 1, 2, 3]
    np.testing.assert_allclose(got, clean, rtol=0.01)  # measured within 0.4 %
    unclipped = disk_g2(textured, centers, radii, clip=1.0)
    assert unclipped[0] > 2 * clean[1]  # the texture alone: measured 3.7e-6 vs 1.2e-6
    assert unclipped[1] > 10 * clean[1]  # and it swamps the weak disk's fringes


def test_photo_field_and_averaging_radii():
    forces = [0.1, 0.2]
    for field in ("dark", "light"):
        image, centers, radii = fringe_photo(forces, shape=(120, 180), field=field)
        assert photo_field(image, centers, radii) == field
        pfi = photo_force_image(image, mode="g2-disks", centers=centers, radii=radii)
        assert pfi.field == field
        np.testing.assert_allclose(pfi.raw_disk_values, disk_g2(image, centers, radii))
        np.testing.assert_allclose(pfi.disk_values, pfi.raw_disk_values / pfi.normalization)
    # disks filling the frame: no background, dark by convention
    assert photo_field(np.ones((20, 20)), [[10.0, 10.0]], [40.0]) == "dark"
    np.testing.assert_allclose(averaging_radii([35.0, 74.0, 10.0], interior=0.9, blur=2.0),
                               [29.0, 66.6, 4.5])  # r - 6, 0.9 r, and the 0.45 r floor
    np.testing.assert_allclose(averaging_radii([35.0], blur=0.0), [31.5])
    mask = disk_interior_mask((9, 9), [[4.0, 4.0]], [3.0], interior=1.0)
    rows, cols = np.mgrid[0:9, 0:9]
    np.testing.assert_array_equal(mask, (rows - 4) ** 2 + (cols - 4) ** 2 <= 9)


def test_disk_g2_errors():
    image = np.zeros((10, 10))
    for kwargs, message in [({"field": "bright"}, "field must be one of"),
                            ({"blur": -1.0}, "blur must be"),
                            ({"clip": 1.5}, "quantile in"),
                            ({"interior": 0.0}, "interior must be"),
                            ({"statistic": "max"}, "statistic")]:
        with pytest.raises(InputError, match=message):
            disk_g2(image, [[5.0, 5.0]], [3.0], **kwargs)
    with pytest.raises(InputError, match="radii must be > 0"):
        disk_g2(image, [[5.0, 5.0]], [-3.0])
    with pytest.raises(InputError, match="field must be one of"):
        photo_force_image(image, mode="g2-disks", centers=[[5.0, 5.0]], radii=[3.0],
                          field="bright")
    assert np.isnan(disk_g2(image, [[-50.0, -50.0]], [3.0])[0])  # no pixel in the image


def test_disk_g2_on_crops_equals_the_whole_image_computation():
    """disk_g2 differences each disk on a crop; the numbers are those of G^2 over the whole
    (blurred, clipped) image, also for disks cut by the image edge."""
    from scipy import ndimage

    rng = np.random.default_rng(5)
    image = rng.uniform(size=(70, 90))
    centers = np.array([[0.0, 0.0], [69.0, 89.0], [35.0, -3.0], [30.2, 44.7], [-30.0, 5.0]])
    radii = np.array([5.0, 12.0, 9.0, 20.0, 4.0])
    for field, clip, blur, statistic in [("dark", 0.5, 2.0, "mean"), ("light", 0.3, 0.0, "sum"),
                                         ("light", 1.0, 1.0, "mean")]:
        inner = averaging_radii(radii, blur=blur)
        ref = ndimage.gaussian_filter(image, blur, mode="nearest") if blur else image.copy()
        if clip < 1:
            ref, _ = clip_unloaded(ref, disk_interior_mask(ref.shape, centers, inner,
                                                           interior=1.0),
                                   field=field, clip=clip)
        expected = disk_means(gradient_squared(ref, smooth=0), centers, inner, interior=1.0,
                              statistic=statistic)
        got = disk_g2(image, centers, radii, blur=blur, clip=clip, field=field,
                      statistic=statistic)
        np.testing.assert_allclose(got, expected, rtol=1e-12)
        assert np.isnan(got[-1])
    before = image.copy()
    disk_g2(image, centers, radii, blur=0.0)  # clipping works on a copy
    np.testing.assert_array_equal(image, before)


def _rendered_packing(field, load, rng):
    """A rendered photo of 12 touching disks on a square lattice (diametral loads between
    neighbours, scaled by ``load``; 0 = unloaded), in ``field``, with blur and noise."""
    from forcetopo.photo import ContactForces, Optics, Scene, render_photo

    centers = np.array([[40.0 + 62 * i, 40.0 + 62 * j] for i in range(3) for j in range(4)])
    radii = np.full(12, 30.0) + rng.uniform(-0.5, 0.5, 12)
    i, j, fn, ang = [], [], [], []
    for a in range(12):
        for b in range(a + 1, 12):
            if np.hypot(*(centers[a] - centers[b])) < 63:
                i.append(a), j.append(b), fn.append(load * rng.uniform(0.5, 1.5)), ang.append(0.0)
    contacts = ContactForces.from_arrays(i=i, j=j, fn=fn, ft=np.zeros(len(i)), angle=ang)
    scene = Scene.build(centers=centers, radii=radii, contacts=contacts, shape=(200, 260))
    optics = Optics(fsigma=140.0, m_per_px=1e-4, field=field, blur=1.0, noise=0.03)
    return render_photo(scene, optics, seed=1).image, centers, radii


@pytest.mark.parametrize("field", ["dark", "light"])
@pytest.mark.parametrize("load", [0.0, 0.5, 2.0])
def test_field_auto_on_renders(field, load):
    from forcetopo.photo import field_evidence

    image, centers, radii = _rendered_packing(field, load, np.random.default_rng(0))
    evidence = field_evidence(image, centers, radii)
    assert evidence.field == field == photo_field(image, centers, radii)
    assert evidence.describe().startswith(f"{field} (auto: ")
    if load == 0:
        assert evidence.reason == "background level"
    else:
        assert evidence.reason == ("disks brighter" if field == "dark" else "disks darker")


def test_field_auto_on_renders_with_detected_disks():
    """Disks found from a detection image (the renderer's camera offset makes unloaded
    material brighter than the background), field from the force image."""
    from forcetopo.photo import ContactForces, Optics, Scene, find_disks, render_photo

    image, centers, radii = _rendered_packing("dark", 1.0, np.random.default_rng(2))
    scene = Scene.build(centers=centers, radii=radii, shape=image.shape,
                        contacts=ContactForces.from_arrays(i=[], j=[], fn=[], ft=[], angle=[]))
    detection = render_photo(scene, Optics(fsigma=140.0, m_per_px=1e-4, offset=0.5,
                                           background=0.05, blur=1.0, noise=0.03), seed=3)
    found = find_disks(detection.image, (20, 40))
    assert found.n == 12
    for field in ("dark", "light"):
        image, _, _ = _rendered_packing(field, 1.0, np.random.default_rng(2))
        assert photo_field(image, found.centers, found.radii) == field
