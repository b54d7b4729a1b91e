"""Reading photos (formats, bit depths, channels) and the force proxies."""

import math

import cv2
import numpy as np
import pytest

from reference.photo_fringes import fringe_photo

from forcetopo.errors import FormatError, InputError, InputTypeError
from forcetopo.photo import (
    disk_g2,
    disk_means,
    gradient_squared,
    image_header,
    photo_force_image,
    read_image,
    select_channel,
)
from forcetopo.raster import paint_disks


@pytest.fixture
def rgb():
    rng = np.random.default_rng(0)
    image = rng.integers(0, 256, size=(20, 30, 3), dtype=np.uint8)  # RGB order
    return image


@pytest.mark.parametrize("ext", [".png", ".tif", ".jpg"])
def test_read_colour_rgb_order(tmp_path, rgb, ext):
    path = tmp_path / f"photo{ext}"
    # A flat colour survives JPEG: red 200, green 100, blue 30.
    flat = np.zeros_like(rgb)
    flat[..., 0], flat[..., 1], flat[..., 2] = 200, 100, 30
    cv2.imwrite(str(path), flat[..., ::-1].copy())  # OpenCV writes BGR
    image = read_image(path)
    assert image.shape == (20, 30, 3) and image.dtype == np.uint8
    tol = 3 if ext == ".jpg" else 0
    for k, (channel, level) in enumerate([("red", 200), ("green", 100), ("blue", 30)]):
        assert np.all(np.abs(select_channel(image, channel) * 255 - level) <= tol)
    lum = 0.299 * 200 + 0.587 * 100 + 0.114 * 30
    assert np.all(np.abs(select_channel(image, "luminance") * 255 - lum) <= tol + 0.5)
    assert image_header(path) == ({".png": "png", ".tif": "tiff", ".jpg": "jpeg"}[ext],
                                  (20, 30))


@pytest.mark.parametrize("ext", [".png", ".tif"])
def test_read_16bit_grey_and_colour(tmp_path, ext):
    rng = np.random.default_rng(1)
    grey = rng.integers(0, 65536, size=(7, 11), dtype=np.uint16)
    cv2.imwrite(str(tmp_path / f"g{ext}"), grey)
    image = read_image(tmp_path / f"g{ext}")
    assert image.dtype == np.uint16
    np.testing.assert_array_equal(image, grey)
    np.testing.assert_allclose(select_channel(image, "green"), grey / 65535.0)
    colour = rng.integers(0, 65536, size=(7, 11, 3), dtype=np.uint16)
    cv2.imwrite(str(tmp_path / f"c{ext}"), colour[..., ::-1].copy())
    np.testing.assert_array_equal(read_image(tmp_path / f"c{ext}"), colour)


def test_read_grey_8bit_jpeg(tmp_path):
    cv2.imwrite(str(tmp_path / "g.jpg"), np.full((9, 9), 77, np.uint8))
    image = read_image(tmp_path / "g.jpg")
    assert image.shape == (9, 9)
    assert np.all(np.abs(select_channel(image, "red") * 255 - 77) <= 2)


def test_read_errors(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_image(tmp_path / "missing.png")
    (tmp_path / "empty.png").write_bytes(b"")
    with pytest.raises(FormatError, match="empty.png: empty file"):
        read_image(tmp_path / "empty.png")
    (tmp_path / "notes.png").write_text("hello, not an image")
    with pytest.raises(FormatError, match="not a PNG, JPEG or TIFF"):
        read_image(tmp_path / "notes.png")
    cv2.imwrite(str(tmp_path / "ok.png"), np.zeros((50, 50), np.uint8))
    data = (tmp_path / "ok.png").read_bytes()
    (tmp_path / "cut.png").write_bytes(data[:60])
    with pytest.raises(FormatError, match="cut.png"):
        read_image(tmp_path / "cut.png")
    (tmp_path / "hdr.png").write_bytes(data[:12])
    with pytest.raises(FormatError, match="corrupt or truncated PNG header"):
        read_image(tmp_path / "hdr.png")
    cv2.imwrite(str(tmp_path / "ok.jpg"), np.zeros((50, 50), np.uint8))
    (tmp_path / "cut.jpg").write_bytes((tmp_path / "ok.jpg").read_bytes()[:40])
    with pytest.raises(FormatError, match="cut.jpg"):
        read_image(tmp_path / "cut.jpg")
    with pytest.raises(InputError, match="above the limit of 2000;"):
        read_image(tmp_path / "ok.png", max_pixels=2000)
    with pytest.raises(InputError, match="is a directory"):
        read_image(tmp_path)
    # float TIFFs: a NaN or a negative intensity would silently zero the normalized image
    nan = np.ones((6, 6), np.float32)
    nan[2, 3] = np.nan
    cv2.imwrite(str(tmp_path / "nan.tif"), nan)
    with pytest.raises(FormatError, match="nan.tif: 1 pixel.s. are NaN or infinite"):
        read_image(tmp_path / "nan.tif")
    cv2.imwrite(str(tmp_path / "neg.tif"), np.full((6, 6), -0.5, np.float32))
    with pytest.raises(FormatError, match="neg.tif: float pixels must be >= 0"):
        read_image(tmp_path / "neg.tif")


def _noise_jpeg(shape=(200, 300)):
    image = (np.random.default_rng(3).uniform(size=shape) * 255).astype(np.uint8)
    ok, buf = cv2.imencode(".jpg", image)
    return buf.tobytes()


def test_truncated_jpeg_is_refused_and_decoders_stay_quiet(tmp_path, capfd):
    data = _noise_jpeg()
    # libjpeg decodes a file cut inside its image data without failing (grey rows)
    (tmp_path / "cut.jpg").write_bytes(data[: len(data) * 2 // 3])
    with pytest.raises(FormatError, match="cut.jpg: truncated JPEG file"):
        read_image(tmp_path / "cut.jpg")
    # an Exif thumbnail (a complete JPEG, end marker included) inside APP1 does not hide it
    thumb = _noise_jpeg((8, 8))
    app1 = b"Exif\x00\x00" + thumb
    exif = data[:2] + b"\xff\xe1" + (len(app1) + 2).to_bytes(2, "big") + app1
    (tmp_path / "thumb.jpg").write_bytes(exif + data[2:])
    assert read_image(tmp_path / "thumb.jpg").shape == (200, 300)
    (tmp_path / "thumbcut.jpg").write_bytes(exif + data[2: len(data) * 2 // 3])
    with pytest.raises(FormatError, match="truncated JPEG"):
        read_image(tmp_path / "thumbcut.jpg")
    # PNG cut short: libpng's complaint goes into the one-line error, not on stderr
    ok, png = cv2.imencode(".png", cv2.imdecode(np.frombuffer(data, np.uint8), 0))
    (tmp_path / "cut.png").write_bytes(png.tobytes()[: png.size * 2 // 3])
    with pytest.raises(FormatError, match="cut.png: could not decode this PNG file .libpng"):
        read_image(tmp_path / "cut.png")
    # damaged scan data: decoded, with the decoder's message as one warning
    bad = bytearray(data)
    bad[len(data) // 2: len(data) // 2 + 4] = b"\xff\xd3\x00\x00"
    (tmp_path / "bad.jpg").write_bytes(bytes(bad))
    with pytest.warns(UserWarning, match="JPEG decoder reports: Corrupt JPEG data"):
        read_image(tmp_path / "bad.jpg")
    out, err = capfd.readouterr()
    assert err == ""


def test_select_channel_errors():
    with pytest.raises(InputError, match="channel must be one of"):
        select_channel(np.zeros((2, 2), np.uint8), "alpha")
    with pytest.raises(InputTypeError, match="uint8, uint16 or float"):
        select_channel(np.zeros((2, 2), np.int32))
    with pytest.raises(InputError, match="shape"):
        select_channel(np.zeros((2, 2, 4), np.uint8))


def test_g2_of_linear_ramp_is_squared_slope():
    rows, cols = np.mgrid[0:20, 0:30].astype(float)
    a, b = 0.013, -0.021  # per row, per column
    g2 = gradient_squared(a * rows + b * cols, smooth=0)
    np.testing.assert_allclose(g2[1:-1, 1:-1], a * a + b * b, rtol=1e-12)
    smoothed = gradient_squared(a * rows + b * cols, smooth=1.5)
    np.testing.assert_allclose(smoothed[8:-8, 8:-8], a * a + b * b, rtol=1e-9)


def test_g2_nearly_isotropic():
    rows, cols = np.mgrid[0:200, 0:200].astype(float)
    k = 0.3  # rad / pixel; |grad|^2 averages to k^2 / 2 for a unit-amplitude sine
    means = []
    for angle in np.linspace(0, np.pi / 2, 7):
        wave = np.sin(k * (np.cos(angle) * cols + np.sin(angle) * rows))
        means.append(gradient_squared(wave, smooth=0)[10:-10, 10:-10].mean())
    means = np.array(means)
    assert means.max() / means.min() < 1.025  # measured 1.018 at k = 0.3 rad/pixel
    # finite differences read sin(k)/k of the slope at this k: within 3% of k^2/2
    assert abs(means.mean() / (k * k / 2) - 1) < 0.03


def test_disk_means_equal_masked_means():
    rng = np.random.default_rng(2)
    values = rng.uniform(size=(40, 50))
    centers = np.array([[10.3, 12.7], [30.0, 40.0], [0.0, 0.0]])
    radii = np.array([6.0, 8.5, 4.0])
    rows, cols = np.mgrid[0:40, 0:50]
    got = disk_means(values, centers, radii, interior=0.8)
    sums = disk_means(values, centers, radii, interior=0.8, statistic="sum")
    for (r, c), rad, m, s in zip(centers, radii, got, sums):
        inside = (rows - r) ** 2 + (cols - c) ** 2 <= (0.8 * rad) ** 2
        assert np.isclose(m, values[inside].mean())
        assert np.isclose(s, values[inside].sum())
    assert np.isnan(disk_means(values, [[-50.0, -50.0]], [3.0])[0])


def test_photo_force_image_modes_normalize():
    image, centers, radii = fringe_photo([0.05, 0.2, 0.4, 0.1])
    for mode in ("intensity", "g2"):
        whole = photo_force_image(image, mode=mode)
        assert whole.mask.all() and np.isclose(whole.image.mean(), 1.0)
        disks = photo_force_image(image, mode=mode, centers=centers, radii=radii)
        assert np.isclose(disks.image[disks.mask].mean(), 1.0)
        assert not disks.mask.all() and np.all(disks.image[~disks.mask] == 0)  # background
        np.testing.assert_allclose(disks.image[disks.mask] * disks.normalization,
                                   (image if mode == "intensity"
                                    else gradient_squared(image))[disks.mask])
        assert disks.disk_values.shape == (4,)
        raw = photo_force_image(image, mode=mode, normalize="none")
        assert raw.normalization == 1.0
    pd = photo_force_image(image, mode="g2-disks", centers=centers, radii=radii)
    assert np.isclose(pd.disk_values.mean(), 1.0)
    np.testing.assert_allclose(pd.disk_values * pd.normalization,
                               disk_g2(image, centers, radii))
    painted, mask, _ = paint_disks(image.shape, centers, radii, pd.disk_values,
                                   contacts=pd.contacts)
    np.testing.assert_array_equal(pd.image, painted)
    # disks 90 px apart with r = 40: gap 10 px > 0.15 * 40, so no contacts
    assert pd.contacts.shape == (0, 2)
    close = photo_force_image(image, mode="g2-disks", centers=centers, radii=radii,
                              contact_tolerance=0.3)
    assert close.contacts.tolist() == [[0, 1], [1, 2], [2, 3]]


def test_photo_force_image_errors():
    image = np.zeros((10, 10))
    with pytest.raises(InputError, match="mode must be one of"):
        photo_force_image(image, mode="fringes")
    with pytest.raises(InputError, match="needs disks"):
        photo_force_image(image, mode="g2-disks")
    with pytest.raises(InputError, match="both centers and radii"):
        photo_force_image(image, centers=[[1, 1]])
    with pytest.raises(InputError, match="radii must be > 0"):
        photo_force_image(image, centers=[[1, 1]], radii=[0])
    with pytest.raises(InputError, match="normalize"):
        photo_force_image(image, normalize="max")
    with pytest.raises(InputError, match="intensity proxy must be finite and >= 0"):
        photo_force_image(image - 1, mode="intensity")
    with pytest.raises(InputError, match="smooth"):
        gradient_squared(image, smooth=-1)
    with pytest.raises(InputError, match="statistic"):
        disk_means(image, [[1, 1]], [1], statistic="median")
    assert math.isfinite(photo_force_image(image).normalization)
