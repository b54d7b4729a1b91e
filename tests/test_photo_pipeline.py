"""forcetopo.photo.photo_proxy, the one path from a photo file to disks and proxy values, its
options, the G^2 = 0 rule shared by analyze and compare, and the old names in raster."""

import subprocess
import sys

import cv2
import numpy as np
import pytest
from reference.photo_fringes import fringe_photo

from forcetopo.compare import photo_disks
from forcetopo.errors import InputError, flag_message
from forcetopo.photo import (
    PhotoOptions,
    photo_force_image,
    photo_proxy,
    read_centers,
    read_image,
    select_channel,
)


def _write(path, image):
    cv2.imwrite(str(path), np.round(image * 65535).astype(np.uint16))


@pytest.fixture
def fringes(tmp_path):
    """A dark-field photo of 4 loaded disks and its 1-based centres CSV."""
    image, centers, radii = fringe_photo([0.05, 0.2, 0.4, 0.1], shape=(120, 360))
    path = tmp_path / "fringes.png"
    _write(path, image)
    (tmp_path / "fringes_centers.csv").write_text(
        "".join(f"{c + 1},{r + 1},{rad}\n" for (r, c), rad in zip(centers, radii)))
    return path


@pytest.fixture
def flat_disks(tmp_path):
    """Evenly lit disks (no fringes) and their centres: clipped at the unloaded level, every
    disk's G^2 is exactly 0."""
    image = np.zeros((100, 220))
    rows, cols = np.mgrid[0:100, 0:220]
    for c in (50, 160):
        image[np.hypot(rows - 50, cols - c) <= 35] = 0.7
    path = tmp_path / "flat.png"
    _write(path, image)
    (tmp_path / "flat_centers.csv").write_text("51,51,35\n161,51,35\n")
    return path


@pytest.mark.parametrize("mode", ["intensity", "g2", "g2-disks"])
def test_photo_proxy_is_the_library_chain(fringes, mode):
    """photo_proxy = read_image, select_channel, read_centers, photo_force_image."""
    centres = fringes.parent / "fringes_centers.csv"
    got = photo_proxy(fringes, mode=mode, centers=str(fringes.parent / "{stem}_centers.csv"))
    intensity = select_channel(read_image(fringes), "luminance")
    centers, radii = read_centers(centres, shape=intensity.shape)
    want = photo_force_image(intensity, mode=mode, centers=centers, radii=radii)
    np.testing.assert_array_equal(got.image, want.image)
    np.testing.assert_array_equal(got.disk_values, want.disk_values)
    assert got.normalization == want.normalization and got.image.shape == (120, 360)


def test_compare_takes_the_same_path(fringes):
    centres = str(fringes.parent / "fringes_centers.csv")
    disks = photo_disks(fringes, centers=centres, blur=1.0, clip=0.7)
    pfi = photo_proxy(fringes, mode="g2-disks", centers=centres, g2_blur=1.0, g2_clip=0.7)
    np.testing.assert_array_equal(disks.f_bar, pfi.disk_values)
    np.testing.assert_array_equal(disks.g2, pfi.raw_disk_values)
    np.testing.assert_array_equal(disks.contacts, pfi.contacts)
    assert disks.shape == pfi.image.shape and disks.field == pfi.field == "dark"


def test_every_disk_at_g2_zero_is_refused_by_both(flat_disks):
    centres = str(flat_disks.parent / "flat_centers.csv")
    message = (f"{flat_disks}: every disk has G^2 = 0, so G^2/<G^2> is undefined; check "
               "channel= (the one with the fringes) or use g2_clip=1")
    with pytest.raises(InputError) as info:
        photo_proxy(flat_disks, mode="g2-disks", centers=centres)
    assert str(info.value) == message
    with pytest.raises(InputError) as info:
        photo_disks(flat_disks, centers=centres)
    assert str(info.value) == message
    # what the message suggests works: without clipping the blurred rims leave some G^2
    pfi = photo_proxy(flat_disks, mode="g2-disks", centers=centres, g2_clip=1.0)
    assert pfi.normalization > 0 and np.isclose(pfi.disk_values.mean(), 1.0)
    # not normalized, there is nothing to divide by and nothing is refused
    raw = photo_proxy(flat_disks, mode="g2-disks", centers=centres, normalize="none")
    assert raw.normalization == 1.0 and not raw.disk_values.any()


@pytest.mark.parametrize("changes, message", [
    (dict(sensitivity=1.0), "sensitivity= must be in (0, 1)"),
    (dict(g2_clip=0.0), "g2_clip= must be a quantile in (0, 1]"),
    (dict(g2_blur=float("nan")), "g2_blur= must be >= 0 pixels"),
    (dict(contact_tolerance=-1.0), "contact_tolerance= must be >= 0"),
    (dict(channel="pink"), "channel= must be one of luminance, red, green, blue"),
    (dict(mode="g3"), "mode= must be one of intensity, g2, g2-disks"),
    (dict(radius_range=(5.0, 2.0)), "need 0 < MIN <= MAX"),
    (dict(centers="c.csv", radius_range=(5.0, 9.0)), "give the disks one way, not both"),
    (dict(max_pixels=0), "max_pixels= must be >= 1"),
])
def test_options_name_the_field(changes, message):
    with pytest.raises(InputError, match=None) as info:
        PhotoOptions(**changes)
    assert message in str(info.value)


def test_disk_errors(fringes, tmp_path):
    with pytest.raises(InputError, match="mode='g2-disks' needs disks: give centers="):
        photo_proxy(fringes, mode="g2-disks")
    blank = tmp_path / "blank.png"
    _write(blank, np.zeros((80, 80)))
    with pytest.raises(InputError, match="no disks detected; widen radius_range=, raise "
                                         "sensitivity= or give centers="):
        photo_proxy(blank, mode="g2-disks", radius_range=(20.0, 30.0))
    with pytest.raises(InputError, match="no disks given; check disks="):
        photo_proxy(fringes, mode="g2-disks", disks=(np.zeros((0, 2)), np.zeros(0)))


def test_flag_message():
    flags = {"centers", "radius_range", "g2_clip", "max_pixels"}
    assert flag_message("widen radius_range=, raise sensitivity= or give centers=", flags) == \
        "widen --radius-range, raise sensitivity= or give --centers"
    assert flag_message("use g2_clip=1.", flags) == "use --g2-clip 1."
    assert flag_message("max_pixels= must be >= 1 (max_pixels=0)", flags) == \
        "--max-pixels must be >= 1 (--max-pixels 0)"
    # not inside paths, words or flags
    text = "/data/centers=a.png: x_centers=1 --centers=2"
    assert flag_message(text, flags) == text


def test_photo_names_live_in_photo_not_in_raster():
    """Nothing was released: the photo names have one home, forcetopo.photo (and forcetopo)."""
    import forcetopo
    import forcetopo.photo
    import forcetopo.raster

    for name in ("read_image", "disk_g2", "photo_force_image", "detect_disks", "read_centers",
                 "PhotoForceImage", "select_channel", "gradient_squared"):
        assert getattr(forcetopo, name) is getattr(forcetopo.photo, name)
        assert not hasattr(forcetopo.raster, name)
    with pytest.raises(AttributeError):
        forcetopo.raster.no_such_name  # noqa: B018


def test_importing_forcetopo_name_does_not_warn():
    """In a fresh interpreter (no cached names), with DeprecationWarning as an error."""
    code = ("import forcetopo; forcetopo.disk_g2; forcetopo.read_image; "
            "from forcetopo import detect_disks, PhotoForceImage")
    proc = subprocess.run([sys.executable, "-W", "error::DeprecationWarning", "-c", code],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr


def test_photo_and_raster_raise_input_errors_only():
    """Bad input in forcetopo.photo and forcetopo.raster is an InputError (a one-line
    ``Error:`` on the command line), never a plain ValueError or TypeError."""
    import re
    from pathlib import Path

    import forcetopo

    root = Path(forcetopo.__file__).parent
    plain = re.compile(r"raise (ValueError|TypeError)\(")
    found = [f"{path.relative_to(root)}:{n}" for package in ("photo", "raster")
             for path in sorted((root / package).glob("*.py"))
             for n, line in enumerate(path.read_text().splitlines(), 1) if plain.search(line)]
    assert found == []
