"""Disks found in a rendered photo of known disks by ``forcetopo analyze`` (the detector of
``forcetopo detect``), the detection and the field ``--field auto`` chose in its outputs, the
warning when the photo plainly holds more disks than were found, and the older Hough path."""

import csv
import json

import cv2
import numpy as np
import pytest

from forcetopo.cli import main
from forcetopo.photo import match_disks


def rendered_photo(path, field, *, extra_blob=False, seed=0):
    """A two-colour 16-bit PNG of 12 touching disks (r ≈ 30 px) on a square lattice: red, a
    detection render (unloaded material at 0.5, background 0.05); green, the forward
    model's photoelastic render in ``field`` (diametral loads between neighbours, blur 1 px,
    noise 0.03). ``extra_blob``: a bright disk of r = 70 px beside them in the red channel,
    larger than any radius searched. Returns the true (row, col) centres and radii."""
    from forcetopo.photo import ContactForces, Optics, Scene, render_photo

    rng = np.random.default_rng(seed)
    centers = np.array([[40.0 + 62 * i, 40.0 + 62 * j] for i in range(3) for j in range(4)])
    centers += rng.uniform(-1, 1, centers.shape)
    radii = np.full(12, 30.0) + rng.uniform(-0.5, 0.5, 12)
    i, j, fn = [], [], []
    for a in range(12):
        for b in range(a + 1, 12):
            if np.hypot(*(centers[a] - centers[b])) < 63:
                i.append(a), j.append(b), fn.append(rng.uniform(0.5, 1.5))
    contacts = ContactForces.from_arrays(i=i, j=j, fn=fn, ft=np.zeros(len(i)))
    width = 420 if extra_blob else 260
    scene = Scene.build(centers=centers, radii=radii, contacts=contacts, shape=(200, width))
    force = render_photo(scene, Optics(fsigma=140.0, m_per_px=1e-4, field=field, blur=1.0,
                                       noise=0.03), seed=1).image
    detect = render_photo(scene, Optics(fsigma=140.0, m_per_px=1e-4, offset=0.5, gain=0.0,
                                        background=0.05, blur=1.0, noise=0.03), seed=3).image
    if extra_blob:
        rows, cols = np.mgrid[0:200, 0:width]
        detect[(rows - 100) ** 2 + (cols - 340) ** 2 <= 70 ** 2] = 0.5
    bgr = np.stack([np.zeros_like(force), force, detect], axis=-1)
    cv2.imwrite(str(path), np.round(np.clip(bgr, 0, 1) * 65535).astype(np.uint16))
    return centers, radii


def _read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _analyze(photo, out, *extra):
    return main(["analyze", str(photo), "--mode", "g2-disks", "--channel", "green",
                 "--detect-channel", "red", "--thresholds", "0:2:0.5", "--no-plots",
                 "--out", str(out), *extra])


@pytest.mark.parametrize("field", ["dark", "light"])
def test_analyze_finds_the_rendered_disks_and_says_which_field(tmp_path, capsys, field):
    photo = tmp_path / f"{field}.png"
    centers, radii = rendered_photo(photo, field)
    out = tmp_path / "out"
    assert _analyze(photo, out) == 0
    stdout = capsys.readouterr().out
    disks = _read(out / "disks.csv")
    found = np.array([[float(d["y"]) - 1, float(d["x"]) - 1] for d in disks])  # 1-based
    found_r = np.array([float(d["r"]) for d in disks])
    m = match_disks(found, centers, radii, tolerance=0.2)
    assert m.recall == 1 and m.precision == 1
    assert np.median(np.abs(found_r[m.pairs[:, 0]] - radii[m.pairs[:, 1]])) <= 1.0
    record = json.loads((out / "analyze.json").read_text())["inputs"][0]
    assert record["field"] == field and record["field_reason"].startswith(f"{field} (auto: ")
    detection = record["detection"]
    assert detection["method"] == "find_disks" and detection["n"] == 12
    assert detection["channel"] == "red" and detection["radius_estimated"]
    assert detection["warning"] is None and record["warnings"] == []
    assert {r["field"] for r in _read(out / "betti.csv")} == {field}
    line = next(s for s in stdout.splitlines() if s.startswith(f"{photo}: "))
    assert "12 disks found by find_disks in the red channel" in line
    assert f"; field {field} (auto: " in line
    # the per-disk G^2 on the found disks is that on the true ones (radii within a pixel)
    truth = tmp_path / "truth.csv"
    truth.write_text("x,y,r\n" + "".join(f"{c + 1},{r + 1},{rad}\n" for (r, c), rad
                                         in zip(centers, radii)))
    assert _analyze(photo, tmp_path / "given", "--centers", str(truth),
                    "--field", field) == 0
    given = json.loads((tmp_path / "given" / "analyze.json").read_text())["inputs"][0]
    assert given["field_reason"] == "given" and given["detection"]["method"] == "centers"
    assert f"field {field} (given)" in capsys.readouterr().out
    g2_true = np.array([float(d["g2"]) for d in _read(tmp_path / "given" / "disks.csv")])
    g2_found = np.array([float(d["g2"]) for d in disks])
    np.testing.assert_allclose(g2_found[m.pairs[:, 0]], g2_true[m.pairs[:, 1]], rtol=0.1)


def test_missed_disks_are_warned_and_recorded(tmp_path, capsys):
    photo = tmp_path / "blob.png"
    rendered_photo(photo, "dark", extra_blob=True)
    out = tmp_path / "out"
    assert _analyze(photo, out, "--radius-range", "20:40") == 0  # a warning is no failure
    err = capsys.readouterr().err
    assert f"Warning: {photo}: the photo seems to hold more disks than the 12 found" in err
    record = json.loads((out / "analyze.json").read_text())["inputs"][0]
    assert record["detection"]["missed_regions"] >= 1
    assert record["detection"]["radius_range"] == [20.0, 40.0]
    assert not record["detection"]["radius_estimated"]
    assert len(record["warnings"]) == 1 and "more disks" in record["warnings"][0]


def test_resumed_results_keep_the_detection(tmp_path, capsys):
    """A kept result (``.partial``) gives the same analyze.json as the run that made it."""
    from forcetopo.analyze import (AnalyzeOptions, PartialResults, analyze_file, provenance,
                                   write_analyze_json)
    from forcetopo.photo import PhotoOptions

    photo = tmp_path / "p.png"
    rendered_photo(photo, "dark")
    options = AnalyzeOptions(photo=PhotoOptions(mode="g2-disks", channel="green",
                                                detect_channel="red"))
    thresholds = np.array([0.0, 1.0])
    fresh = analyze_file(photo, thresholds, options)
    partial = PartialResults(tmp_path / "out")
    key = provenance(str(photo), thresholds, options)
    partial.save("p", key, fresh)
    kept = partial.load("p", key)
    assert kept is not None and kept.detection == fresh.detection and kept.field == "dark"
    write_analyze_json(tmp_path / "a.json", [fresh])
    write_analyze_json(tmp_path / "b.json", [kept])
    assert (tmp_path / "a.json").read_bytes() == (tmp_path / "b.json").read_bytes()
    # another detector is another result
    other = provenance(str(photo), thresholds, AnalyzeOptions(photo=options.photo,
                                                              detector="hough"))
    assert partial.load("p", other) is None


def test_hough_detector_kept(tmp_path, capsys):
    photo = tmp_path / "p.png"
    centers, radii = rendered_photo(photo, "dark")
    out = tmp_path / "out"
    assert _analyze(photo, out, "--detector", "hough", "--radius-range", "20:40") == 0
    record = json.loads((out / "analyze.json").read_text())["inputs"][0]
    assert record["detection"]["method"] == "hough"
    assert record["detection"]["radius_range"] == [20.0, 40.0]
    found = np.array([[float(d["y"]) - 1, float(d["x"]) - 1] for d in _read(out / "disks.csv")])
    assert match_disks(found, centers, radii).recall == 1
    assert "found by hough" in capsys.readouterr().out
    assert _analyze(photo, out, "--detector", "hough") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("Error: --detector hough needs --radius-range")
