"""The raster and ``analyze`` on real photoelastic photos (skipped when the data is absent).

Data: ``../shared/data/photoelastic/`` (see its README; never committed here). Reference
centres and contacts are PeGS outputs, not independent truth.
"""

import csv
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from forcetopo.homology import betti
from forcetopo.raster import (
    contact_pairs,
    detect_disks,
    disk_g2,
    match_disks,
    photo_force_image,
    read_centers,
    read_image,
    select_channel,
)

# The repository sits next to ``shared/`` (../shared/data/photoelastic from its root).
DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "photoelastic"
STEP09 = DATA / "PeGS2" / "images" / "Step09-0001.jpg"
STEP09_CENTERS = DATA / "PeGS2" / "particles" / "Step09-0001_centers.txt"
STEP09_CONTACTS = DATA / "PeGS2" / "contacts" / "Step09-0001_contacts.mat"
HOPPER = DATA / "PeGS2" / "images" / "test.jpg"
HOPPER_CENTERS = DATA / "PeGS2" / "particles" / "test_centers.txt"
LIGHT_FIELD = DATA / "Gsq_Method" / "fixed_condition" / "image.jpg"

pytestmark = pytest.mark.skipif(not STEP09.exists(), reason="photoelastic data not present")


def _pegs_particles():
    from scipy.io import loadmat

    return loadmat(STEP09_CONTACTS, squeeze_me=True, struct_as_record=False)["particle"]


def test_pegs_and_pegs2_copies_agree():
    pegs2 = read_image(STEP09)
    pegs = read_image(DATA / "PEGS" / "Step09-0001.jpg")
    assert pegs2.shape == (840, 900, 3) and pegs.shape == (800, 900, 3)
    np.testing.assert_array_equal(pegs, pegs2[20:-20])


def test_step09_hough_finds_the_reference_disks():
    image = read_image(STEP09)
    centers, radii = read_centers(STEP09_CENTERS, shape=image.shape[:2])
    found, _ = detect_disks(select_channel(image, "red"), radius_range=(45, 80))
    match = match_disks(found, centers, radii, tolerance=0.2)
    # measured: 29 found, 29 of 29 matched within 0.2 r
    assert match.n_matched >= 28 and match.n_found <= 31


def test_step09_contacts_and_g2_agree_with_pegs():
    from scipy.stats import spearmanr

    image = read_image(STEP09)
    centers, radii = read_centers(STEP09_CENTERS, shape=image.shape[:2])
    particles = _pegs_particles()
    reference = {(min(p.id, q) - 1, max(p.id, q) - 1) for p in particles
                 for q in np.atleast_1d(p.neighbours) if q > 0}
    pairs = contact_pairs(centers, radii, tolerance=0.15 * radii.mean())
    assert set(map(tuple, pairs.tolist())) == reference  # 52 contacts
    green = select_channel(image, "green")
    ours = disk_g2(green, centers, radii, statistic="sum")
    rho = spearmanr(ours, [p.g2 for p in particles])[0]
    assert rho > 0.9  # measured 0.935
    pfi = photo_force_image(green, mode="g2-disks", centers=centers, radii=radii)
    assert pfi.contacts.shape == (52, 2)
    # Every face of the planar contact graph is a pore: B1 = E - V + B0 = 52 - 29 + 1.
    assert betti(pfi.image > 0) == (1, 24)


@pytest.mark.slow
def test_hopper_hough_against_reference():
    image = read_image(HOPPER)
    centers, radii = read_centers(HOPPER_CENTERS, shape=image.shape[:2])
    found, _ = detect_disks(select_channel(image, "red"), radius_range=(110, 155))
    match = match_disks(found, centers, radii, tolerance=0.2)
    # measured: 185 found, 184 of 188 matched
    assert match.n_matched >= 180 and match.precision > 0.95


def _analyze(*args):
    return subprocess.run([sys.executable, "-m", "forcetopo", "analyze", *map(str, args)],
                          capture_output=True, text=True, timeout=300)


def test_light_field_photo_hough_and_g2_disks():
    image = select_channel(read_image(LIGHT_FIELD), "luminance")
    centers, radii = detect_disks(image, radius_range=(28, 42))
    assert 38 <= len(radii) <= 46  # 42 disks in the photo; measured 42 found, 39 matched
    pfi = photo_force_image(image, mode="g2-disks", centers=centers, radii=radii)
    assert np.isclose(pfi.disk_values.mean(), 1.0) and pfi.contacts.shape[0] > 30


def test_analyze_step09_green_with_centres(tmp_path):
    out = tmp_path / "out"
    res = _analyze(STEP09, "--mode", "g2-disks", "--channel", "green", "--centers",
                   STEP09_CENTERS, "--thresholds", "0:3:0.05", "--out", out)
    assert res.returncode == 0, res.stderr
    with open(out / "betti.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 61 and rows[0]["b0"] == "1" and rows[0]["b1_raw"] == "24"
    assert rows[-1]["b0"] == "0"


def test_truncated_camera_jpeg_is_refused(tmp_path):
    """A real camera JPEG (Nikon, Exif with a thumbnail) cut short: libjpeg alone would
    decode it with grey rows; read_image refuses it."""
    from forcetopo.errors import FormatError

    data = (DATA / "PEGS" / "Step09-0001.jpg").read_bytes()
    assert data.find(b"\xff\xd8\xff", 2) > 0  # the Exif thumbnail: a JPEG inside the JPEG
    (tmp_path / "cut.jpg").write_bytes(data[: len(data) * 7 // 10])
    with pytest.raises(FormatError, match="truncated JPEG"):
        read_image(tmp_path / "cut.jpg")
