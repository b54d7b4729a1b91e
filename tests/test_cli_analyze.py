"""``forcetopo analyze`` as a subprocess: photos, simulation HDF5 files, and failure paths."""

import csv
import math
import subprocess
import sys

import cv2
import numpy as np
import pytest

from forcetopo.cli.analyze import parse_thresholds
from forcetopo.errors import InputError
from forcetopo.io import Snapshot, create_run_file, update_run_file


def _run(*args, plots=False):
    """Run ``forcetopo analyze ARGS`` (plots off unless asked: matplotlib costs seconds)."""
    extra = [] if plots else ["--no-plots"]
    return subprocess.run(
        [sys.executable, "-m", "forcetopo", "analyze", *map(str, args), *extra],
        capture_output=True, text=True, timeout=300,
    )


def _read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _snapshot(positions, force, rho, n_step):
    n = len(force)
    return Snapshot(
        rho=rho, step=n_step, time=0.02 * n_step, positions=np.asarray(positions, float),
        radii=np.full(n, 0.5), velocities=np.zeros((n, 2)), angular_velocities=np.zeros(n),
        force=np.asarray(force, float), force_instant=np.asarray(force, float),
        contacts=np.zeros((0, 2), np.int64), contact_normal_force=np.zeros(0),
        contact_tangential_force=np.zeros(0), wall_positions=np.full(4, np.nan),
    )


@pytest.fixture
def run_file(tmp_path):
    """Two snapshots: a ring of 12 equal disks (rho 0.70), then a chain of 9 disks with
    alternating forces 3, 1, 3, ... (rho 0.75)."""
    path = tmp_path / "run.h5"
    create_run_file(path, config={"n": 12}, attrs={"status": "complete"})
    big = (0.5 - 1e-9) / math.sin(math.pi / 12)
    angles = 2 * np.pi * np.arange(12) / 12
    ring = big * np.column_stack([np.cos(angles), np.sin(angles)])
    update_run_file(path, snapshot=_snapshot(ring, np.ones(12), 0.70, 100))
    chain = np.column_stack([np.arange(9) * (1 - 1e-9), np.zeros(9)])
    force = np.where(np.arange(9) % 2 == 0, 3.0, 1.0)
    update_run_file(path, snapshot=_snapshot(chain, force, 0.75, 200))
    return path


def _fringe_photo(path, n=3):
    """Dark-field-like disks (r = 30 px, 70 px apart) whose fringes get denser disk by disk;
    returns the 1-based centres CSV text."""
    shape = (80, 40 + 70 * n)
    rows, cols = np.mgrid[0:shape[0], 0:shape[1]].astype(float)
    image = np.zeros(shape)
    lines = []
    for k in range(n):
        c = (40.0, 35.0 + 70.0 * k)
        d = np.hypot(rows - c[0], cols - c[1])
        inside = d <= 30
        image[inside] = (0.3 + 0.3 * np.cos((0.1 + 0.15 * k) * d))[inside]
        lines.append(f"{c[1] + 1},{c[0] + 1},30,0")
    cv2.imwrite(str(path), np.rint(image * 255).astype(np.uint8))
    return "\n".join(lines) + "\n"


def test_simulation_file_b0_b1_by_snapshot_and_rho(tmp_path, run_file):
    out = tmp_path / "out"
    res = _run(run_file, "--thresholds", "0:3.5:0.5", "--out", out, plots=True)
    assert res.returncode == 0, res.stderr
    assert "Traceback" not in res.stderr and "1/1" in res.stderr
    rows = _read_csv(out / "betti.csv")
    assert len(rows) == 2 * 8
    got = {(int(r["snapshot"]), float(r["threshold"])): (int(r["b0"]), int(r["b1"]))
           for r in rows}
    rhos = {int(r["snapshot"]): float(r["rho"]) for r in rows}
    assert rhos == {0: 0.70, 1: 0.75}
    # ring: F/<F> = 1 everywhere: one component with one hole below 1, nothing above
    assert got[(0, 0.0)] == (1, 1) and got[(0, 0.5)] == (1, 1) and got[(0, 1.0)] == (0, 0)
    # chain: <F> = 19/9, strong disks at 27/19 = 1.42, weak at 9/19 = 0.47
    assert got[(1, 0.0)] == (1, 0) and got[(1, 0.5)] == (5, 0) and got[(1, 1.5)] == (0, 0)
    first = rows[0]
    assert first["kind"] == "simulation" and first["normalize"] == "mean"
    assert float(first["normalization"]) == 1.0 and first["n_disks"] == "12"
    assert first["resolution"] == "10.0" and first["min_hole_area"] == "5"
    assert (out / "plots" / "run.png").stat().st_size > 0
    assert (out / "overlay.png").stat().st_size > 0
    # Resolution and min-hole-area scale: 20 px per d_ave gives ceil(0.05 * 20**2) = 20.
    res = _run(run_file, "--resolution", "20", "--thresholds", "0", "--out", out,
               "--save-images")
    assert res.returncode == 0
    assert {r["min_hole_area"] for r in _read_csv(out / "betti.csv")} == {"20"}
    # --save-images: 16-bit PNG holding the force image, its scale and geometry
    from forcetopo.io import read_snapshot
    from forcetopo.raster import read_png16, snapshot_image

    names = sorted(p.name for p in (out / "images").iterdir())
    assert names == ["run-s00000-color.png", "run-s00000.png", "run-s00001-color.png",
                     "run-s00001.png"]
    image, meta = read_png16(out / "images" / "run-s00001.png")
    expected = snapshot_image(read_snapshot(run_file, 1), resolution=20)
    assert meta["rho"] == 0.75 and meta["resolution"] == 20.0
    assert meta["origin"] == list(expected.origin)
    assert np.max(np.abs(image - expected.image)) <= meta["scale"] / 2 + 1e-12


def test_coarse_resolution_warns_in_one_line(tmp_path, run_file):
    res = _run(run_file, "--resolution", "1", "--thresholds", "0", "--out", tmp_path / "out")
    assert res.returncode == 0, res.stderr
    warnings = [line for line in res.stderr.splitlines() if "Warning" in line]
    assert warnings == [f"Warning: {run_file}: the smallest disk is 0.50 pixels in radius "
                        "(below 1): contacts stay connected, but disks up to ~1.5 pixels "
                        "apart may merge; use a resolution of at least 2 pixels per d_ave"]


def test_photo_g2_disks_with_centres(tmp_path):
    photo = tmp_path / "disks.png"
    (tmp_path / "disks_centers.txt").write_text(_fringe_photo(photo))
    out = tmp_path / "out"
    res = _run(photo, "--mode", "g2-disks", "--centers", tmp_path / "{stem}_centers.txt",
               "--thresholds", "0,0.5,5", "--out", out)
    assert res.returncode == 0, res.stderr
    rows = _read_csv(out / "betti.csv")
    assert [int(r["b0"]) for r in rows] == [3, 2, 0]  # the sparsest-fringed disk drops first
    assert {r["mode"] for r in rows} == {"g2-disks"} and rows[0]["n_disks"] == "3"
    norm = float(rows[0]["normalization"])
    assert norm > 0
    # disks.csv: one row per disk, centres as given (1-based), g2 raw, f_bar = g2 / norm
    disks = _read_csv(out / "disks.csv")
    assert list(disks[0]) == ["file", "disk", "x", "y", "r", "g2", "f_bar"]
    assert [(d["file"], d["disk"]) for d in disks] == [(str(photo), str(k)) for k in range(3)]
    given = [[float(v) for v in line.split(",")[:3]]
             for line in (tmp_path / "disks_centers.txt").read_text().split()]
    np.testing.assert_allclose([[float(d[k]) for k in "xyr"] for d in disks], given)
    g2 = np.array([float(d["g2"]) for d in disks])
    f_bar = np.array([float(d["f_bar"]) for d in disks])
    np.testing.assert_allclose(f_bar, g2 / norm, rtol=1e-12)
    assert f_bar.mean() == pytest.approx(1.0) and np.all(np.diff(g2) > 0)
    assert "disks.csv (3 disks, 1 photo(s))" in res.stdout
    # the same photo without disks: whole-image G^2, normalized to mean 1; no disks.csv
    out2 = tmp_path / "out2"
    res = _run(photo, "--mode", "g2", "--thresholds", "0", "--out", out2, "--normalize",
               "none")
    assert res.returncode == 0, res.stderr
    assert _read_csv(out2 / "betti.csv")[0]["normalization"] == "1.0"
    assert not (out2 / "disks.csv").exists()


def test_failed_files_do_not_stop_the_others(tmp_path, run_file):
    good = tmp_path / "good.png"
    cv2.imwrite(str(good), (np.random.default_rng(0).uniform(size=(30, 40)) * 255)
                .astype(np.uint8))
    cut = tmp_path / "cut.png"
    cut.write_bytes(good.read_bytes()[:70])
    empty = tmp_path / "empty.jpg"
    empty.write_bytes(b"")
    text = tmp_path / "notes.txt"
    text.write_text("not an image")
    h5cut = tmp_path / "cut.h5"
    h5cut.write_bytes(run_file.read_bytes()[:300])
    import h5py

    with h5py.File(tmp_path / "other.h5", "w") as f:
        f["x"] = 1
    missing = tmp_path / "missing.png"
    jcut = tmp_path / "cut.jpg"  # cut inside the image data: libjpeg alone would decode it
    ok, jpeg = cv2.imencode(".jpg", (np.random.default_rng(1).uniform(size=(60, 80)) * 255)
                            .astype(np.uint8))
    jcut.write_bytes(jpeg.tobytes()[: jpeg.size * 2 // 3])
    out = tmp_path / "out"
    bad = [cut, empty, text, h5cut, tmp_path / "other.h5", missing, jcut, tmp_path]
    res = _run(cut, empty, good, text, h5cut, run_file, tmp_path / "other.h5", missing, jcut,
               tmp_path, "--thresholds", "0:1:0.5", "--out", out)
    assert res.returncode == 2
    # every stderr line is a progress line or a one-line error: no decoder chatter
    assert all(line.startswith(("Error: ", "analyze ")) for line in res.stderr.splitlines()), \
        res.stderr
    errors = [line for line in res.stderr.splitlines() if line.startswith("Error:")]
    for path in bad:
        assert sum(line.startswith(f"Error: {path}: ") for line in errors) == 1, (path, errors)
    assert errors[-1] == "Error: 8 of 10 input(s) failed"
    files = {r["file"] for r in _read_csv(out / "betti.csv")}
    assert files == {str(good), str(run_file)}


def test_all_failed_keeps_previous_results(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "betti.csv").write_text("previous results\n")
    res = _run(tmp_path / "missing.png", "--out", out)
    assert res.returncode == 2
    assert (out / "betti.csv").read_text() == "previous results\n"
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temp files left


def test_bad_thresholds_is_a_one_line_error(tmp_path):
    res = _run(tmp_path / "a.png", "--thresholds", "0:3", "--out", tmp_path / "out")
    assert res.returncode == 2
    assert res.stderr.startswith("Error: --thresholds '0:3': expected 3 numbers")
    assert len(res.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("args, message", [
    (["--radius-range", "9"], "--radius-range '9' is not valid"),
    (["--radius-range", "5:2"], "need 0 < MIN <= MAX"),
    (["--min-hole-area", "-1"], "--min-hole-area must be >= 0"),
    (["--resolution", "0"], "--resolution must be > 0"),
    (["--sensitivity", "1"], "--sensitivity must be in (0, 1)"),
    (["--contact-tolerance", "-1"], "--contact-tolerance must be >= 0"),
    (["--g2-blur", "-1"], "--g2-blur must be >= 0 pixels"),
    (["--g2-blur", "nan"], "--g2-blur must be >= 0 pixels"),
    (["--g2-clip", "0"], "--g2-clip must be a quantile in (0, 1]"),
    (["--g2-clip", "1.5"], "--g2-clip must be a quantile in (0, 1]"),
    (["--centers", "c.csv", "--radius-range", "5:9"], "not both"),
])
def test_bad_options_in_process(tmp_path, capsys, args, message):
    from forcetopo.cli import main

    assert main(["analyze", str(tmp_path / "a.png"), *args, "--out",
                 str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("Error: ") and message in err and len(err.splitlines()) == 1


def test_bad_centres_csv_names_file_and_row(tmp_path):
    photo = tmp_path / "p.png"
    _fringe_photo(photo)
    other = tmp_path / "q.png"
    (tmp_path / "q_c.csv").write_text(_fringe_photo(other))
    (tmp_path / "p_c.csv").write_text("10,10,5\n20,20,-3\n")
    res = _run(photo, other, "--mode", "g2-disks", "--centers", tmp_path / "{stem}_c.csv",
               "--out", tmp_path / "out", "--thresholds", "0")
    assert res.returncode == 2
    assert f"Error: {photo}: {tmp_path / 'p_c.csv'}: line 2: radius must be > 0" in res.stderr
    assert {r["file"] for r in _read_csv(tmp_path / "out" / "betti.csv")} == {str(other)}
    assert {r["file"] for r in _read_csv(tmp_path / "out" / "disks.csv")} == {str(other)}
    res = _run(photo, "--mode", "g2-disks", "--detector", "hough", "--out", tmp_path / "out")
    assert res.returncode == 2 and "--detector hough needs --radius-range" in res.stderr


@pytest.mark.parametrize("text, message", [
    ("36,41,30\n106,41\n", "line 2: expected columns x,y,r, got 2 value(s)"),
    ("x,y\n36,41\n", "line 1: header lacks column(s) r; expected x,y,r [pixels]"),
    ("36,41,30\n106,41,0\n", "line 2: radius must be > 0, got 0.0"),
    ("36,41,30\n\n900,41,30\n", "line 3: centre x=900.0, y=41.0 is outside the 250 x 80 "
                                "image (index base 1)"),
])
def test_bad_centres_rows_one_line_errors(tmp_path, capsys, text, message):
    """In process (fast): each bad centres file gives one ``Error: PHOTO: CSV: line N: ...``
    line, and the results already in --out stay as they were."""
    from forcetopo.cli import main

    photo = tmp_path / "p.png"
    _fringe_photo(photo)
    out = tmp_path / "out"
    out.mkdir()
    (out / "betti.csv").write_text("earlier results\n")
    centres = tmp_path / "bad.csv"
    centres.write_text(text)
    assert main(["analyze", str(photo), "--mode", "g2-disks", "--centers", str(centres),
                 "--no-plots", "--out", str(out)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[0] == f"Error: {photo}: {centres}: {message}"
    assert err[-1] == "Error: 1 of 1 input(s) failed" and len(err) == 3  # and the progress
    assert (out / "betti.csv").read_text() == "earlier results\n"
    assert not (out / "disks.csv").exists()


def test_pixel_limit_is_stated(tmp_path, run_file):
    photo = tmp_path / "p.png"
    _fringe_photo(photo)
    res = _run(photo, run_file, "--max-pixels", "1000", "--out", tmp_path / "out")
    assert res.returncode == 2
    lines = [line for line in res.stderr.splitlines() if line.startswith("Error:")]
    assert len(lines) == 3  # the photo, the run file's snapshot images, the summary
    assert all("--max-pixels" in line for line in lines[:2])


@pytest.mark.parametrize("detector", ["find", "hough"])
def test_detection_from_the_command_line(tmp_path, detector):
    """Both detectors find three uniform disks (r = 35 px) given a radius range; the
    default one also without it."""
    photo = tmp_path / "p.png"
    shape = (120, 300)
    image = np.zeros(shape, np.uint8)
    for k in range(3):
        cv2.circle(image, (50 + 95 * k, 60), 35, 200, -1)
    cv2.imwrite(str(photo), image)
    flags = ["--detector", detector, "--radius-range", "28:42"]
    # uniform disks: G^2 = 0 on every disk once clipped at the unloaded level, refused
    res = _run(photo, "--mode", "g2-disks", *flags, "--out", tmp_path / "out",
               "--thresholds", "0")
    assert res.returncode == 2
    assert f"Error: {photo}: every disk has G^2 = 0" in res.stderr
    assert "check --channel (the one with the fringes) or use --g2-clip 1" in res.stderr
    for extra in (flags, [] if detector == "find" else flags):
        res = _run(photo, "--mode", "g2-disks", *extra, "--g2-clip", "1",
                   "--out", tmp_path / "out", "--thresholds", "0")
        assert res.returncode == 0, res.stderr
        assert _read_csv(tmp_path / "out" / "betti.csv")[0]["n_disks"] == "3"
        method = "find_disks" if detector == "find" else "hough"
        assert f"{photo}: 3 disks found by {method} in the luminance channel" in res.stdout
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.zeros(shape, np.uint8))
    res = _run(blank, "--mode", "g2-disks", *flags, "--out", tmp_path / "out")
    assert res.returncode == 2
    assert ("no disks found" if detector == "find" else "no disks detected") in res.stderr


def test_duplicate_stems_get_distinct_names():
    from forcetopo.analyze import output_names

    names = output_names(["a/x.png", "b/x.png", "c/x.h5", "y.jpg"])
    assert names == {"a/x.png": "x", "b/x.png": "x-2", "c/x.h5": "x-3", "y.jpg": "y"}


def test_parse_thresholds():
    np.testing.assert_allclose(parse_thresholds("0:3:0.05"), np.arange(61) * 0.05)
    assert parse_thresholds("0:1:0.3").tolist() == [0.0, 0.3, 0.6, 0.9]
    assert parse_thresholds("2, 1,0.5,1").tolist() == [0.5, 1.0, 2.0]
    assert parse_thresholds("1.5").tolist() == [1.5]
    for spec, message in [("x", "is not valid"), ("0:3", "expected 3 numbers"),
                          ("2:1:0.1", "STOP >= START"), ("0:1:0", "STEP > 0"),
                          ("0,inf", "finite"), ("0:1e9:1e-3", "at most 100,000"),
                          ("", "is not valid")]:
        with pytest.raises(InputError, match=message):
            parse_thresholds(spec)


def test_unwritable_out_is_a_one_line_error(tmp_path, capsys, monkeypatch, run_file):
    from forcetopo.analyze import write
    from forcetopo.cli import main

    (tmp_path / "file.txt").write_text("x")
    assert main(["analyze", str(run_file), "--out", str(tmp_path / "file.txt" / "sub")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("Error: --out ") and "choose a writable directory" in err
    assert len(err.splitlines()) == 1

    def refuse(path, analyses):
        raise PermissionError(13, "Permission denied", path)

    monkeypatch.setattr(write, "write_betti_csv", refuse)
    assert main(["analyze", str(run_file), "--thresholds", "0", "--no-plots",
                 "--out", str(tmp_path / "out")]) == 1  # an I/O error, naming the file
    err = capsys.readouterr().err.splitlines()
    assert err[-1].startswith(f"Error: '{tmp_path / 'out'}") and "Permission denied" in err[-1]
    assert "Traceback" not in "".join(err)


def test_axis_quantity_names_the_proxy():
    from forcetopo.analyze import axis_label

    def q(kind, mode="g2", normalize="mean", statistic="mean"):
        return axis_label(kind, mode, normalize, statistic)

    assert q("simulation") == r"$\bar F = F/\langle F\rangle$"
    assert "tau_c" in q("simulation", normalize="none")
    assert q("image") == q("image", mode="g2-disks") == r"$G^2/\langle G^2\rangle$"
    assert q("image", mode="intensity") == r"$I/\langle I\rangle$"
    assert "pixel" in q("image", normalize="none")
    assert "pixel" not in q("image", mode="g2-disks", normalize="none", statistic="sum")


def test_channel_index_base_and_min_hole_area_options(tmp_path, capsys):
    """--channel picks the fringe channel, --centers-index-base 0 takes the CSV as is,
    --min-hole-area is used as given (in process: the options' plumbing)."""
    from forcetopo.cli import main
    from forcetopo.photo import disk_g2

    grey = tmp_path / "grey.png"
    text = _fringe_photo(grey)  # 1-based centres
    fringes = cv2.imread(str(grey), cv2.IMREAD_GRAYSCALE)
    colour = np.stack([np.zeros_like(fringes), fringes, 255 - fringes], axis=-1)  # B, G, R
    photo = tmp_path / "colour.png"
    cv2.imwrite(str(photo), colour)
    rows = [[float(v) for v in line.split(",")] for line in text.split()]
    (tmp_path / "c0.csv").write_text("".join(f"{x - 1},{y - 1},{r}\n" for x, y, r, _ in rows))
    out = tmp_path / "out"
    assert main(["analyze", str(photo), "--mode", "g2-disks", "--channel", "green",
                 "--centers", str(tmp_path / "c0.csv"), "--centers-index-base", "0",
                 "--min-hole-area", "7", "--thresholds", "0,0.5,5", "--no-plots",
                 "--out", str(out)]) == 0
    got = _read_csv(out / "betti.csv")
    assert [int(r["b0"]) for r in got] == [3, 2, 0] and {r["min_hole_area"] for r in got} == {"7"}
    centers = np.array([[y - 1, x - 1] for x, y, _, _ in rows])
    expected = disk_g2(fringes / 255.0, centers, np.full(3, 30.0)).mean()
    assert np.isclose(float(got[0]["normalization"]), expected, rtol=1e-12)
    capsys.readouterr()


def test_parser_defaults_are_the_library_defaults():
    """The parser and the library take their defaults from forcetopo.defaults."""
    from forcetopo import defaults, photo, raster
    from forcetopo.analyze import AnalyzeOptions
    from forcetopo.cli._parser import build_parser
    from forcetopo.photo import PhotoOptions

    args = build_parser().parse_args(["analyze", "x.png"])
    assert args.sensitivity == photo.DEFAULT_SENSITIVITY == defaults.SENSITIVITY
    assert args.contact_tolerance == photo.DEFAULT_CONTACT_TOLERANCE
    assert args.resolution == raster.DEFAULT_RESOLUTION == AnalyzeOptions().resolution
    assert args.max_pixels == raster.DEFAULT_MAX_PIXELS == PhotoOptions().max_pixels
    assert args.g2_blur == photo.DEFAULT_G2_BLUR and args.g2_clip == photo.DEFAULT_G2_CLIP
    assert args.field == PhotoOptions().field == "auto" and photo.FIELDS == defaults.FIELDS
    assert args.mode == PhotoOptions().mode and photo.PROXIES == defaults.PHOTO_MODES
    assert args.channel == PhotoOptions().channel and photo.CHANNELS == defaults.CHANNELS
    from forcetopo.analyze.photos import DEFAULT_DETECTOR, DETECTORS

    assert args.detector == AnalyzeOptions().detector == DEFAULT_DETECTOR
    parser = args.parser
    choices = {a.dest: a.choices for a in parser._actions if a.choices}
    assert tuple(choices["detector"]) == DETECTORS
    assert tuple(choices["channel"]) == photo.CHANNELS
    assert tuple(choices["mode"]) == photo.PROXIES and tuple(choices["field"]) == photo.FIELDS
