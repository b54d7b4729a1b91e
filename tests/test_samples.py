"""The sample photo that ships with forcetopo: the file as licensed, and the photo recipe on it
(disks found, force image, Betti curves) with nothing outside the repository."""

import csv
import hashlib
import subprocess
import sys

import numpy as np

import forcetopo
from forcetopo.photo import find_disks, read_image, select_channel
from forcetopo.samples import SAMPLE_CITATION, sample_licence, step09_photo

#: SHA-256 of ``DATA/test/Step09-0001.jpg`` in jekollmer/PEGS: the sample must be that file.
PEGS_STEP09_SHA256 = "65e2258e81c02fbb339007301b58ab010e860fafda3ecdb59bdb1eeb36173713"


def test_the_sample_is_the_upstream_file_with_its_licence_and_citation():
    path = step09_photo()
    assert hashlib.sha256(path.read_bytes()).hexdigest() == PEGS_STEP09_SHA256
    text = sample_licence()
    assert "Copyright (c) 2016 Jonathan Kollmer" in text
    assert "shall be cited" in text
    assert "Rev. Sci. Instrum. 88, 051808 (2017)" in SAMPLE_CITATION
    assert forcetopo.step09_photo() == path


def test_the_sample_photo_has_its_channels():
    image = read_image(step09_photo())
    assert image.shape == (800, 900, 3)
    red = select_channel(image, "red").astype(float)
    green = select_channel(image, "green").astype(float)
    # dark field: the disks (red) are lit against a dark background; the fringes are in green
    assert np.median(red) > np.percentile(red, 5) + 0.1
    assert green.max() > 4 * np.median(green)


def test_its_29_disks_are_found_in_the_red_channel():
    red = select_channel(read_image(step09_photo()), "red").astype(float)
    found = find_disks(red)
    assert len(found.radii) == 29          # the photo's disks, counted by eye and by PeGS2
    small, large = np.sort(found.radii)[[0, -1]]
    assert 40 < small < 60 and 65 < large < 85  # bidisperse, r ≈ 50 and 74 px


def test_analyze_on_the_sample_gives_betti_curves(tmp_path):
    out = tmp_path / "step09"
    done = subprocess.run(
        [sys.executable, "-m", "forcetopo", "analyze", str(step09_photo()), "--channel", "green",
         "--detect-channel", "red", "--out", str(out)],
        capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    rows = list(csv.DictReader(open(out / "betti.csv", newline="")))
    assert rows
    b0 = np.array([float(r["b0"]) for r in rows])
    assert b0.max() >= 1 and (b0 >= 0).all()
    assert (out / "overlay.png").stat().st_size > 0
