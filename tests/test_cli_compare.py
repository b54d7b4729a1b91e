"""``forcetopo compare``: a photo rendered from a snapshot of the ensemble, outputs, errors."""

import csv
import subprocess
import sys

import pytest

from forcetopo.cli import main
from test_compare_photos import PX, _snapshot, render_snapshot, write_ramp_photo


@pytest.fixture(scope="module")
def poly_static(tiny_reproduction):
    return tiny_reproduction / "systems" / "poly-static"


def _read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _centres_csv(path, centers, radii):
    """x = column, y = row, 1-based (the PeGS convention, the CLI's default)."""
    path.write_text("x,y,r\n" + "".join(f"{float(c) + 1!r},{float(r) + 1!r},{float(rad)!r}\n"
                                        for (r, c), rad in zip(centers, radii)))
    return path


@pytest.fixture(scope="module")
def snapshot_photo(poly_static, tmp_path_factory):
    """A photo of realization 0 at ρ = 0.85 (per-disk G² = F̄) and its centres CSV."""
    tmp = tmp_path_factory.mktemp("compare-photo")
    snap = _snapshot(poly_static / "r0000.h5", 0.85)
    centers, radii, _ = render_snapshot(snap, tmp / "snap085.png")
    _centres_csv(tmp / "snap085_centers.txt", centers, radii)
    # JOIN_GAP = 1 pixel at the ensemble's 10 px/d_ave is 0.1 d_ave = 0.1 PX photo pixels
    tolerance = 0.1 * PX / radii.mean()
    return tmp / "snap085.png", tolerance, snap.rho_target


def compare_snapshot_photo(ensemble, snapshot_photo, out, *options):
    """``forcetopo compare`` (a subprocess) of the ``snapshot_photo`` fixture's photo against
    ``ensemble``: its centres, no clipping or blur, its contact tolerance, then ``options``."""
    photo, tolerance, _ = snapshot_photo
    return subprocess.run(
        [sys.executable, "-m", "forcetopo", "compare", str(ensemble), str(photo),
         "--centers", str(photo.parent / "{stem}_centers.txt"), "--g2-clip", "1",
         "--g2-blur", "0", "--contact-tolerance", repr(float(tolerance)), *options,
         "--out", str(out)],
        capture_output=True, text=True, timeout=300)


def test_compare_picks_the_snapshot_rho_and_writes_everything(poly_static, snapshot_photo,
                                                              tmp_path):
    photo, _, rho = snapshot_photo
    out = tmp_path / "out"
    proc = compare_snapshot_photo(poly_static, snapshot_photo, out, "--quantity", "b0")
    assert proc.returncode == 0, proc.stderr
    rows = _read(out / "compare.csv")
    assert len(rows) == 1
    row = rows[0]
    assert row["photo"] == str(photo) and row["n_disks"] == "60" and row["quantities"] == "b0"
    assert float(row["rho_low"]) <= rho <= float(row["rho_high"])
    assert row["resolution"] == "10.0" and row["repainted"] == "1" and row["field"] in (
        "dark", "light")
    distances = _read(out / "compare-distances.csv")
    # the snapshot's own ρ fits as well as the best, within the ensemble's spread
    own = min(distances, key=lambda r: abs(float(r["rho"]) - rho))
    assert float(own["d"]) <= float(row["distance"]) + float(row["spread"])
    assert abs(float(row["rho_best"]) - rho) <= 0.02 + 1e-9
    assert len(distances) == 57  # every ρ target 0.62 .. 0.90
    best = min(distances, key=lambda r: float(r["d"]))
    assert float(best["rho"]) == float(row["rho_best"])
    assert float(best["d"]) == pytest.approx(float(row["distance"]))
    curves = _read(out / "compare-curves.csv")
    assert len(curves) == 201 and curves[0]["threshold"] == "0.0"
    assert (out / "plots" / "snap085.png").stat().st_size > 10_000
    assert "rho_best" in proc.stdout and "snap085.png" in proc.stdout
    line, = proc.stderr.strip().splitlines()  # the disks (from the CSV) and the field
    assert line.startswith(f"compared {photo}: 60 disks from ") and "; field " in line
    assert row["detection"] == "centers" and row["warnings"] == ""


def test_a_bad_photo_is_one_line_and_the_others_are_written(poly_static, snapshot_photo,
                                                            tmp_path, capsys):
    photo, tolerance, _ = snapshot_photo
    bad = tmp_path / "bad.jpg"
    bad.write_bytes(b"\xff\xd8\xff" + b"\0" * 50)
    out = tmp_path / "out"
    code = main(["compare", str(poly_static), str(bad), str(photo), "--centers",
                 str(photo.parent / "snap085_centers.txt"), "--out", str(out), "--no-plots"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert err[0].startswith(f"Error: {bad}: ") and len(err) == 3
    assert err[-1] == "Error: 1 of 2 photo(s) failed"
    assert [r["photo"] for r in _read(out / "compare.csv")] == [str(photo)]
    assert not (out / "plots").exists()


@pytest.mark.parametrize("detector, message", [
    ("hough", "no disks detected; widen --radius-range, raise --sensitivity or give "
              "--centers"),
    ("find", "no disks found in the luminance channel; give --detect-channel"),
])
def test_no_disks_detected(poly_static, tmp_path, capsys, detector, message):
    blank = tmp_path / "blank.png"
    write_ramp_photo(blank, (100, 100), [(50, 50)], [20.0], [0.0])  # uniform grey
    code = main(["compare", str(poly_static), str(blank), "--radius-range", "10:30",
                 "--detector", detector, "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert err[0].startswith(f"Error: {blank}: {message}")
    assert not (tmp_path / "out").exists()  # every photo failed: nothing written


def test_every_disk_at_g2_zero_is_refused(poly_static, tmp_path, capsys):
    """The same rule and message as forcetopo analyze (forcetopo.photo.photo_proxy)."""
    flat = tmp_path / "flat.png"
    centers, radii = write_ramp_photo(flat, (100, 100), [(50, 50)], [20.0], [0.0])
    centres = _centres_csv(tmp_path / "flat_centers.txt", centers, radii)
    code = main(["compare", str(poly_static), str(flat), "--centers", str(centres),
                 "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert err[0] == (f"Error: {flat}: every disk has G^2 = 0, so G^2/<G^2> is undefined; "
                      "check --channel (the one with the fringes) or use --g2-clip 1")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("args, message", [
    (["--quantity", "b2"], "--quantity 'b2' is not valid; use b0, b1 or b0,b1"),
    (["--fbar-max", "5"], "--fbar-max 5 is beyond the ensemble's thresholds (up to 4)"),
    (["--fbar-max", "0"], "--fbar-max must be > 0"),
    (["--resolution", "abc"], "--resolution 'abc' is not valid"),
    (["--radius-range", "9"], "--radius-range '9' is not valid"),
    (["--detector", "hough"], "--detector hough needs --radius-range MIN:MAX"),
])
def test_bad_options_are_one_line(poly_static, snapshot_photo, tmp_path, capsys, args,
                                  message):
    photo, _, _ = snapshot_photo
    disks = [] if "--radius-range" in args or "--detector" in args else [
        "--centers", str(photo.parent / "snap085_centers.txt")]
    code = main(["compare", str(poly_static), str(photo), *disks, *args,
                 "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("Error: ")
    assert message in err[0]
    assert not (tmp_path / "out").exists()


def test_ensemble_without_summary(snapshot_photo, tmp_path, capsys):
    photo, _, _ = snapshot_photo
    code = main(["compare", str(tmp_path), str(photo), "--centers",
                 str(photo.parent / "snap085_centers.txt"), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert err == [f"Error: {tmp_path}: no summary.h5 in this directory; give an ensemble "
                   "directory (forcetopo ensemble --out DIR), or run forcetopo ensemble on "
                   "it to write the summary"]
    assert not (tmp_path / "out").exists()


def test_earlier_results_are_kept_when_every_photo_fails(poly_static, snapshot_photo,
                                                         tmp_path, capsys):
    photo, _, _ = snapshot_photo
    out = tmp_path / "out"
    centres = ["--centers", str(photo.parent / "snap085_centers.txt")]
    assert main(["compare", str(poly_static), str(photo), *centres, "--out", str(out),
                 "--no-plots"]) == 0
    before = (out / "compare.csv").read_bytes()
    assert main(["compare", str(poly_static), str(tmp_path / "missing.png"), *centres,
                 "--out", str(out), "--no-plots"]) == 2
    assert f"Error: {tmp_path / 'missing.png'}: no such file" in capsys.readouterr().err
    assert (out / "compare.csv").read_bytes() == before


def test_a_photo_unlike_every_simulated_rho_is_warned(poly_static, tmp_path, capsys):
    """36 disks far apart, each its own component at every threshold it passes: B0/N far
    above any simulated packing's, so even the best ρ is many spreads away."""
    import json

    import numpy as np

    photo = tmp_path / "apart.png"
    centers = [(30 + 60 * a, 30 + 60 * b) for a in range(6) for b in range(6)]
    slopes = np.linspace(0.002, 0.02, len(centers))
    centers, radii = write_ramp_photo(photo, (360, 360), centers, [20.0] * len(centers),
                                      slopes)
    centres = _centres_csv(tmp_path / "apart_centers.txt", centers, radii)
    out = tmp_path / "out"
    code = main(["compare", str(poly_static), str(photo), "--centers", str(centres),
                 "--g2-clip", "1", "--out", str(out), "--no-plots"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 0
    warned = [line for line in err if line.startswith("Warning:")]
    assert len(warned) == 1 and warned[0].startswith(f"Warning: {photo}: no simulated rho is "
                                                     "within 3 spreads of the photo")
    row = _read(out / "compare.csv")[0]
    assert float(row["distance_over_spread"]) > 3
    record = json.loads((out / "compare.json").read_text())
    assert record["photos"][0]["warnings"][0].startswith("no simulated rho")


def test_disks_found_in_the_photo_and_recorded(poly_static, tmp_path, capsys):
    """Without --centers the disks are found (find_disks); the detection, the field and the
    warning of the disks plainly missed are in the outputs."""
    import json

    from test_analyze_photos import rendered_photo

    photo = tmp_path / "blob.png"
    rendered_photo(photo, "light", extra_blob=True)
    out = tmp_path / "out"
    assert main(["compare", str(poly_static), str(photo), "--channel", "green",
                 "--detect-channel", "red", "--radius-range", "20:40", "--no-plots",
                 "--out", str(out)]) == 0
    err = capsys.readouterr().err.splitlines()
    assert any(e.startswith(f"Warning: {photo}: the photo seems to hold more disks than the "
                            "12 found") for e in err)
    assert any(e.startswith(f"compared {photo}: 12 disks found by find_disks in the red "
                            "channel") and "; field light (auto: " in e for e in err)
    row, = _read(out / "compare.csv")
    assert row["n_disks"] == "12" and row["detection"] == "find_disks"
    assert row["field"] == "light" and "more disks" in row["warnings"]
    record = json.loads((out / "compare.json").read_text())["photos"][0]
    assert record["detection"]["n"] == 12 and record["detection"]["missed_regions"] >= 1
    assert record["field"] == "light" and record["field_reason"].startswith("light (auto: ")
    assert any("more disks" in w for w in record["warnings"])
