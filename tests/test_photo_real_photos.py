"""The raster and ``analyze`` on real photoelastic photos (skipped when the data is absent).

Data: ``../shared/data/photoelastic/`` (see its README; never committed here). Reference
centres, contacts and forces are PeGS outputs, not independent truth. The figures quoted are
those of ``python benchmarks/photo.py`` (``docs/photoelastic.md``).
"""

import csv
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from forcetopo.homology import betti
from forcetopo.photo import (
    detect_disks,
    disk_g2,
    match_disks,
    photo_field,
    photo_force_image,
    read_centers,
    read_image,
    select_channel,
)
from forcetopo.raster import contact_pairs

# The repository sits next to ``shared/`` (../shared/data/photoelastic from its root).
DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "photoelastic"
STEP09 = DATA / "PeGS2" / "images" / "Step09-0001.jpg"
STEP09_CENTERS = DATA / "PeGS2" / "particles" / "Step09-0001_centers.txt"
STEP09_CONTACTS = DATA / "PeGS2" / "contacts" / "Step09-0001_contacts.mat"
HOPPER = DATA / "PeGS2" / "images" / "test.jpg"
HOPPER_CENTERS = DATA / "PeGS2" / "particles" / "test_centers.txt"
LIGHT_FIELD = DATA / "Gsq_Method" / "fixed_condition" / "image.jpg"
GSQ = {
    "fixed_condition": (DATA / "Gsq_Method" / "fixed_condition", "image", (28, 42)),
    "multi-points-compress": (DATA / "Gsq_Method" / "multi-points-compress", "Image",
                              (33, 44)),
}

pytestmark = pytest.mark.skipif(not STEP09.exists(), reason="photoelastic data not present")


def _loadmat(path, key):
    from scipy.io import loadmat

    return loadmat(path, squeeze_me=True, struct_as_record=False)[key]


def _pegs_particles():
    return _loadmat(STEP09_CONTACTS, "particle")


def _gsq(name):
    """A Gsq_Method light-field photo: image, reference disks, stored g2, solved forces."""
    folder, stem, radius_range = GSQ[name]
    particles = _loadmat(folder / f"{stem}_preprocessing.mat", "particle")
    solved = _loadmat(folder / f"{stem}_solved.mat", "pres")
    adjacency = np.loadtxt(folder / f"{stem}_solved.mat-joAdjacencyAbs.dlm", delimiter=",")
    assert adjacency.shape == (len(particles),) * 2 and np.allclose(adjacency, adjacency.T)
    return {
        "image": read_image(folder / f"{stem}.jpg"),
        "centers": np.array([[p.y - 1.0, p.x - 1.0] for p in particles]),  # 1-based x, y
        "radii": np.array([float(p.r) for p in particles]),
        "stored_g2": np.array([float(p.g2) for p in particles]),
        # per-disk sum of the solved contact-force magnitudes (disk-disk contacts)
        "force_dlm": adjacency.sum(axis=1),
        # and of each disk's own fitted |forces|, wall contacts included
        "force_all": np.array([np.abs(np.atleast_1d(p.forces)).sum() for p in solved]),
        "radius_range": radius_range,
    }


def _spearman(a, b):
    from scipy.stats import spearmanr

    return float(spearmanr(a, b)[0])


@pytest.mark.parametrize("name, stored_dlm, stored_all", [
    ("fixed_condition", 0.615, 0.790), ("multi-points-compress", 0.827, 0.896)])
def test_gsq_g2_ranks_disks_by_solved_force_at_least_as_well_as_stored(name, stored_dlm,
                                                                       stored_all):
    g = _gsq(name)
    # the figures quoted in docs/photoelastic.md (0.62, 0.83) are those of the dlm row sums
    assert _spearman(g["stored_g2"], g["force_dlm"]) == pytest.approx(stored_dlm, abs=5e-4)
    assert _spearman(g["stored_g2"], g["force_all"]) == pytest.approx(stored_all, abs=5e-4)
    ours = disk_g2(select_channel(g["image"], "luminance"), g["centers"], g["radii"])
    # measured 0.702 / 0.795 (fixed_condition), 0.841 / 0.910 (multi-points-compress)
    assert _spearman(ours, g["force_dlm"]) >= stored_dlm
    assert _spearman(ours, g["force_all"]) >= stored_all
    # the plain mean of |grad I|^2 over 0.9 r (no blur, no clipping) is what fell short
    plain = disk_g2(select_channel(g["image"], "luminance"), g["centers"], g["radii"],
                    blur=0.0, clip=1.0)
    assert _spearman(plain, g["force_dlm"]) < stored_dlm  # measured 0.44, 0.43


@pytest.mark.parametrize("path", [GSQ["fixed_condition"][0] / "image_preprocessing.mat",
                                  STEP09_CONTACTS])
def test_stored_g2_is_the_gradient_sum_of_force_image_within_r_minus_1(path):
    """What the stored g2 is (docs/photoelastic.md): MATLAB ``gradient`` (centred
    differences) of the stored ``forceImage`` (the disk cut out and masked; for Gsq_Method a
    complemented, contrast-stretched green channel), squared, summed over the pixels within
    ``r - 1`` of the crop centre."""
    for p in _loadmat(path, "particle"):
        crop = np.asarray(p.forceImage, dtype=float)
        gy, gx = np.gradient(crop)
        h, w = crop.shape
        rows, cols = np.mgrid[0:h, 0:w]
        inside = np.hypot(rows - (h - 1) / 2, cols - (w - 1) / 2) <= p.r - 1
        assert (gx ** 2 + gy ** 2)[inside].sum() == pytest.approx(p.g2, rel=1e-9)


def test_gsq_hold_out_photo():
    """static_verification/IMG_0765 was not used to choose the defaults (its stored g2 is
    all zero; only about half its disks were detected, so the force sums are partial)."""
    base = DATA / "Gsq_Method" / "static_verification"
    particles = _loadmat(base / "IMG_0765_preprocessing.mat", "particle")
    force = np.loadtxt(base / "IMG_0765_solved.mat-joAdjacencyAbs.dlm", delimiter=",").sum(1)
    centers = np.array([[p.y - 1.0, p.x - 1.0] for p in particles])
    radii = np.array([float(p.r) for p in particles])
    lum = select_channel(read_image(base / "IMG_0765.jpg"), "luminance")
    ours = _spearman(disk_g2(lum, centers, radii), force)
    plain = _spearman(disk_g2(lum, centers, radii, blur=0.0, clip=1.0), force)
    assert ours > 0.5 and ours > plain + 0.1  # measured 0.566 and 0.368


@pytest.mark.parametrize("name", list(GSQ))
def test_gsq_g2_on_hough_disks(name):
    g = _gsq(name)
    lum = select_channel(g["image"], "luminance")
    found, found_r = detect_disks(lum, radius_range=g["radius_range"])
    match = match_disks(found, g["centers"], g["radii"], tolerance=0.2)
    assert match.recall > 0.9  # measured 39/42 and 57/58
    ours = disk_g2(lum, found, found_r)[match.pairs[:, 0]]
    ref = match.pairs[:, 1]
    # on the matched disks, as good as the stored g2 (measured 0.724 vs 0.670, 0.833 vs 0.822)
    assert _spearman(ours, g["force_dlm"][ref]) >= _spearman(g["stored_g2"][ref],
                                                              g["force_dlm"][ref])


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
    # the bar: >= 95 % of the reference centres within 0.2 r, <= 5 % spurious;
    # measured: 29 found, 29 of 29 matched
    assert match.recall >= 0.95 and 1 - match.precision <= 0.05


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
    stored = np.array([p.g2 for p in particles])
    # PeGS2's g2 sums |grad I|^2 over the pixels within r - 1: compare like with like
    plain = disk_g2(green, centers, radii, statistic="sum", blur=0.0, clip=1.0)
    assert spearmanr(plain, stored)[0] > 0.9  # measured 0.935
    ours = disk_g2(green, centers, radii, statistic="sum")
    assert spearmanr(ours, stored)[0] > 0.85  # measured 0.876
    area = np.pi * (np.array([p.r for p in particles]) - 1.0) ** 2
    mean = disk_g2(green, centers, radii)
    assert spearmanr(mean, stored / area)[0] > 0.9  # measured 0.920
    assert photo_field(green, centers, radii) == "dark"
    # Without clipping every disk has G^2 > 0, and every face of the planar contact graph
    # is a pore: B1 = E - V + B0 = 52 - 29 + 1.
    pfi = photo_force_image(green, mode="g2-disks", centers=centers, radii=radii, clip=1.0)
    assert pfi.contacts.shape == (52, 2) and np.all(pfi.disk_values > 0)
    assert betti(pfi.image > 0) == (1, 24)
    # Clipped at the median, the 4 disks with no fringe above it have G^2 = 0 exactly (they
    # are among the 8 lowest of the 29 in PeGS2's g2), like unloaded disks in a simulation.
    pfi = photo_force_image(green, mode="g2-disks", centers=centers, radii=radii)
    zero = np.flatnonzero(pfi.disk_values == 0)
    assert len(zero) == 4 and set(zero) <= set(np.argsort(stored)[:8])


def test_hopper_hough_against_reference():
    image = select_channel(read_image(HOPPER), "red")  # 21 megapixels, about 10 s
    centers, radii = read_centers(HOPPER_CENTERS, shape=image.shape)
    found, _ = detect_disks(image, radius_range=(110, 155))
    match = match_disks(found, centers, radii, tolerance=0.2)
    # measured: 185 found, 184 of 188 matched (recall 0.979, spurious 0.005)
    assert match.recall >= 0.95 and 1 - match.precision <= 0.05


def _analyze(*args):
    return subprocess.run([sys.executable, "-m", "forcetopo", "analyze", *map(str, args)],
                          capture_output=True, text=True, timeout=300)


def test_light_field_photo_hough_and_g2_disks():
    image = select_channel(read_image(LIGHT_FIELD), "luminance")
    centers, radii = detect_disks(image, radius_range=(28, 42))
    assert 38 <= len(radii) <= 46  # 42 disks in the photo; measured 42 found, 39 matched
    pfi = photo_force_image(image, mode="g2-disks", centers=centers, radii=radii)
    assert pfi.field == "light"
    assert np.isclose(pfi.disk_values.mean(), 1.0) and pfi.contacts.shape[0] > 30


def test_analyze_step09_green_with_centres(tmp_path):
    out = tmp_path / "out"
    res = _analyze(STEP09, "--mode", "g2-disks", "--channel", "green", "--centers",
                   STEP09_CENTERS, "--thresholds", "0:3:0.05", "--out", out)
    assert res.returncode == 0, res.stderr
    with open(out / "betti.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 61 and rows[-1]["b0"] == "0"
    with open(out / "disks.csv", newline="") as f:
        disks = list(csv.DictReader(f))
    assert list(disks[0]) == ["file", "disk", "x", "y", "r", "g2", "f_bar"]
    assert len(disks) == 29 and [int(d["disk"]) for d in disks] == list(range(29))
    image = read_image(STEP09)
    centers, radii = read_centers(STEP09_CENTERS, shape=image.shape[:2])
    xyr = np.array([[float(d[k]) for k in "xyr"] for d in disks])
    np.testing.assert_allclose(xyr, np.loadtxt(STEP09_CENTERS, delimiter=",",
                                               usecols=(0, 1, 2)))  # as given, 1-based
    g2 = np.array([float(d["g2"]) for d in disks])
    np.testing.assert_allclose(g2, disk_g2(select_channel(image, "green"), centers, radii),
                               rtol=1e-12)
    f_bar = np.array([float(d["f_bar"]) for d in disks])
    np.testing.assert_allclose(f_bar, g2 / g2.mean(), rtol=1e-12)
    assert float(rows[0]["normalization"]) == pytest.approx(g2.mean(), rel=1e-12)
    pfi = photo_force_image(select_channel(image, "green"), mode="g2-disks", centers=centers,
                            radii=radii)
    assert (int(rows[0]["b0"]), int(rows[0]["b1_raw"])) == betti(pfi.image > 0)


def test_truncated_camera_jpeg_is_refused(tmp_path):
    """A real camera JPEG (Nikon, Exif with a thumbnail) cut short: libjpeg alone would
    decode it with grey rows; read_image refuses it."""
    from forcetopo.errors import FormatError

    data = (DATA / "PEGS" / "Step09-0001.jpg").read_bytes()
    assert data.find(b"\xff\xd8\xff", 2) > 0  # the Exif thumbnail: a JPEG inside the JPEG
    (tmp_path / "cut.jpg").write_bytes(data[: len(data) * 7 // 10])
    with pytest.raises(FormatError, match="truncated JPEG"):
        read_image(tmp_path / "cut.jpg")
