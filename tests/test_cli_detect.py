"""``forcetopo detect``: files written, centres readable by --centers, one-line errors."""

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest

from forcetopo.cli import main
from forcetopo.photo import match_disks, read_centers


def _photo(path, rng):
    """Bright disks (r 14-18 px) on a dark background, some touching."""
    centers, radii = [], []
    for row in (30.0, 64.0, 98.0):
        for col in np.arange(30.0, 200.0, 34.0):
            centers.append([row + rng.uniform(-1, 1), col + rng.uniform(-1, 1)])
            radii.append(rng.uniform(14, 16.5))
    big = np.full((130 * 4, 230 * 4), 20, np.uint8)
    for (row, col), r in zip(centers, radii):
        cv2.circle(big, (int(round(((col + 0.5) * 4 - 0.5) * 16)),
                         int(round(((row + 0.5) * 4 - 0.5) * 16))),
                   int(round(r * 64)), 190, -1, cv2.LINE_8, 4)
    img = cv2.resize(big, (230, 130), interpolation=cv2.INTER_AREA)
    img = np.clip(img + rng.normal(0, 4, img.shape), 0, 255).astype(np.uint8)
    cv2.imwrite(str(path), img)
    return np.array(centers), np.array(radii)


def test_detect_writes_centers_overlay_and_json(tmp_path, capsys):
    rng = np.random.default_rng(0)
    centers, radii = _photo(tmp_path / "p.png", rng)
    out = tmp_path / "out"
    assert main(["detect", str(tmp_path / "p.png"), "--out", str(out)]) == 0
    assert (out / "centers.csv").read_text().splitlines()[0] == "x,y,r"
    found, found_r = read_centers(out / "centers.csv", shape=(130, 230))  # 1-based
    m = match_disks(found, centers, radii, tolerance=0.2)
    assert m.recall == 1 and m.precision == 1
    assert np.median(np.abs(found_r[m.pairs[:, 0]] - radii[m.pairs[:, 1]])) < 0.5
    overlay = cv2.imread(str(out / "overlay.png"))
    assert overlay.shape == (130, 230, 3)
    record = json.loads((out / "detect.json").read_text())
    assert record["result"]["disks"] == len(radii) and record["result"]["radius_range_estimated"]
    assert record["parameters"]["channel"] == "luminance" and len(record["photo"]["sha256"]) == 64
    assert f"{len(radii)} disks" in capsys.readouterr().err
    # 0-based output and a given range
    assert main(["detect", str(tmp_path / "p.png"), "--out", str(out), "--radius-range",
                 "10:20", "--centers-index-base", "0", "--quiet"]) == 0
    zero, _ = read_centers(out / "centers.csv", index_base=0)
    np.testing.assert_allclose(np.sort(zero[:, 0]), np.sort(found[:, 0]), atol=0.05)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "forcetopo", "detect", *map(str, args)],
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("make, extra, message", [
    (None, [], "no such photo"),
    ("photo", ["--radius-range", "20:10"], "--radius-range"),
    ("photo", ["--radius-range", "abc"], "--radius-range"),
    ("photo", ["--sensitivity", "1.5"], "--sensitivity must be in"),
    ("blank", ["--radius-range", "5:10"], "no disks found"),
])
def test_detect_errors_are_one_line(tmp_path, make, extra, message):
    path = tmp_path / "p.png"
    if make == "photo":
        _photo(path, np.random.default_rng(1))
    elif make == "blank":
        cv2.imwrite(str(path), np.zeros((50, 50), np.uint8))
    res = _cli(path, "--out", tmp_path / "out", *extra)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error:") and message in lines[0], res.stderr
    assert not (tmp_path / "out" / "centers.csv").exists()
