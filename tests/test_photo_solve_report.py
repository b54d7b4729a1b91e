"""forcetopo.photo.solve.report and what ``forcetopo solve`` reports: the R² distribution, the
flagged disks and the warnings (a poor fit, flagged disks, too few disks), on constructed
solutions and on small synthetic photos of a chain of disks in exact balance; the residual
PNG's colour bar."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

from forcetopo.photo.solve.packing_fit import ForceSolution
from forcetopo.photo.solve.report import (
    MIN_LOADED_DISKS,
    POOR_FIT_R2,
    SolveWarning,
    fit_report,
)

FSIGMA = 100.0   # N/m
M_PER_PX = 1e-4  # m per pixel
RADIUS = 15.0    # pixels


def _solution(r2, z, flags):
    n = len(r2)
    nan = np.full(n, np.nan)
    return ForceSolution(contacts=None, fn=np.zeros(0), ft=np.zeros(0), fn_err=np.zeros(0),
                         ft_err=np.zeros(0), z=np.asarray(z), force_sum=nan, imbalance=nan,
                         r2=np.asarray(r2, dtype=float), rms=nan, flags=list(flags),
                         gain=np.ones(n), offset=np.zeros(n))


# ----------------------------------------------------------------------------- fit_report


def test_distribution_and_no_warning_on_a_good_fit():
    r2 = np.linspace(0.80, 0.99, 20)
    report = fit_report(_solution(list(r2) + [math.nan], [3] * 21, [""] * 21))
    expected = dict(zip(("median", "q25", "q75", "p10", "p90"),
                        np.percentile(r2, [50, 25, 75, 10, 90])))
    assert report.r2 == pytest.approx(expected)
    assert (report.n_disks, report.n_fitted, report.n_loaded) == (21, 20, 21)
    assert report.n_below == 0 and report.n_flagged == 0
    assert report.flags == dict.fromkeys(("z0", "z1", "failed", "nonconverged", "stopped",
                                          "nofringe"), 0)
    assert report.warnings == ()
    assert "R^2 median 0.895" in report.summary_line()


def test_poor_fit_warned_below_half_and_not_at_it():
    z, flags = [3] * 12, [""] * 12
    poor = fit_report(_solution([0.2] * 7 + [0.9] * 5, z, flags))
    assert poor.r2["median"] == pytest.approx(0.2) and poor.n_below == 7
    assert len(poor.warnings) == 1 and poor.warnings[0].startswith("poor fit: median R^2 0.20")
    assert "7 of 12 disks below 0.5" in poor.warnings[0] and "fsigma=" in poor.warnings[0]
    fair = fit_report(_solution([0.2] * 5 + [POOR_FIT_R2] * 7, z, flags))
    assert fair.r2["median"] == POOR_FIT_R2 and fair.warnings == ()
    assert fair.n_below == 5


def test_flagged_disks_warned_by_flag():
    flags = ["", "z0", "z1", "failed", "nonconverged", "z1;failed"] + [""] * 10
    z = [3, 0, 1, 3, 3, 1] + [3] * 10
    report = fit_report(_solution([0.9] * 16, z, flags))
    assert report.flags == {"z0": 1, "z1": 2, "failed": 2, "nonconverged": 1, "stopped": 0,
                            "nofringe": 0}
    assert report.n_flagged == 5
    (message,) = report.warnings
    assert message.startswith("5 of 16 disks flagged: z0 1 (no contact), z1 2 ")
    assert "failed 2" in message and "nonconverged 1" in message
    # "stopped" alone (an interrupted solve, reported as such) is counted, not warned
    report = fit_report(_solution([0.9] * 12, [3] * 12, ["stopped"] + [""] * 11))
    assert report.flags["stopped"] == 1 and report.n_flagged == 1 and report.warnings == ()


def test_too_few_loaded_disks():
    # disks with fewer than 2 contacts are flagged as well: count only the 'too few' warning
    few = fit_report(_solution([0.9] * 9, [2] * 9, [""] * 9))
    assert few.n_loaded == 9 == MIN_LOADED_DISKS - 1
    (message,) = few.warnings
    assert message.startswith("only 9 of 9 disks have 2 or more contacts (fewer than 10)")
    enough = fit_report(_solution([0.9] * 10, [2] * 10, [""] * 10))
    assert enough.warnings == ()


def test_no_disk_fitted():
    report = fit_report(_solution([math.nan] * 12, [3] * 12, [""] * 12))
    assert all(math.isnan(v) for v in report.r2.values()) and report.n_fitted == 0
    assert report.warnings == ("no disk was fitted (no R^2): nothing to judge the forces by",)
    assert report.as_dict()["r2"]["median"] is None
    assert report.summary_line() == "R^2: no disk fitted"


# ----------------------------------------------------------------------------- photos


def _chain(n):
    """``n`` touching disks in a row, each pressed by its neighbours (the end ones by walls)
    with one force F: every disk in exact balance."""
    from forcetopo.photo.solve.packing_fit import contact_list

    centers = np.array([(2 * RADIUS, 2 * RADIUS + 2 * RADIUS * k) for k in range(n)])
    radii = np.full(n, RADIUS)
    pairs = np.array([(k, k + 1) for k in range(n - 1)])
    boundary = np.array([(0, math.pi), (n - 1, 0.0)])
    contacts = contact_list(centers, radii, pairs=pairs, boundary=boundary)
    return centers, radii, contacts, np.full(contacts.m, 0.5 * FSIGMA * RADIUS * M_PER_PX)


def _write_photo(path, image):
    import cv2

    cv2.imwrite(str(path), np.round(np.clip(image, 0, 1) * 65535).astype(np.uint16))
    return path


def _write_contacts(path, contacts):
    path.write_text("i,j,angle\n" + "".join(
        f"{i},{j},{float(a)!r}\n" for i, j, a in zip(contacts.i, contacts.j, contacts.angle)))
    return path


@pytest.fixture(scope="module")
def chain_photo(tmp_path_factory):
    from forcetopo.photo.render.image import Optics, render_photo
    from forcetopo.photo.render.scene import ContactForces, Scene

    tmp = tmp_path_factory.mktemp("chain")
    centers, radii, contacts, fn = _chain(12)
    scene = Scene.build(centers, radii, ContactForces.from_arrays(
        contacts.i, contacts.j, fn, np.zeros(contacts.m), contacts.angle), margin=6)
    image = render_photo(scene, Optics(fsigma=FSIGMA, m_per_px=M_PER_PX, blur=1.0,
                                       noise=0.02), seed=3).image
    photo = _write_photo(tmp / "chain.png", image)
    noise = _write_photo(tmp / "noise.png", np.random.default_rng(5).random(image.shape))
    return photo, noise, centers, radii, _write_contacts(tmp / "contacts.csv", contacts)


def _solve(photo, centers, radii, contacts):
    from forcetopo import SolveOptions, solve_photo

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ps = solve_photo(photo, SolveOptions(fsigma=FSIGMA, m_per_px=M_PER_PX, blur=1.0,
                                             field="dark", disks=(centers, radii),
                                             contacts=contacts, starts=2))
    return ps, [str(w.message) for w in caught if issubclass(w.category, SolveWarning)]


def test_a_good_solve_warns_nothing_and_records_its_fit(chain_photo, tmp_path):
    from forcetopo import write_solution

    photo, _, centers, radii, contacts = chain_photo
    ps, warned = _solve(photo, centers, radii, contacts)
    assert warned == []
    report = ps.report
    assert report.r2["median"] > 0.9 and report.n_loaded == 12 and report.n_flagged == 0
    write_solution(tmp_path, ps)
    fit = json.loads((tmp_path / "solve.json").read_text())["fit"]
    assert fit["r2"]["median"] == pytest.approx(report.r2["median"])
    assert set(fit["r2"]) == {"median", "q25", "q75", "p10", "p90"}
    assert fit["r2_below"] == {"threshold": 0.5, "count": 0}
    assert fit["flags"]["z1"] == 0 and fit["warnings"] == [] and fit["n_loaded"] == 12


def test_noise_is_a_poor_fit_and_few_flagged_disks_are_warned(chain_photo, tmp_path):
    from forcetopo import write_solution

    photo, noise, centers, radii, contacts = chain_photo
    ps, warned = _solve(noise, centers, radii, contacts)
    assert ps.report.r2["median"] < POOR_FIT_R2
    assert len(warned) == 1 and warned[0].startswith(f"{noise}: poor fit: median R^2")
    write_solution(tmp_path, ps)
    fit = json.loads((tmp_path / "solve.json").read_text())["fit"]
    assert len(fit["warnings"]) == 1 and fit["warnings"][0].startswith("poor fit")
    # three disks of the photo, the first two touching, the third without a contact
    few = tmp_path / "few.csv"
    few.write_text("i,j\n0,1\n")
    ps, warned = _solve(photo, centers[:3], radii[:3], few)
    assert ps.report.flags["z1"] == 2 and ps.report.flags["z0"] == 1
    assert any(": 3 of 3 disks flagged: z0 1 (no contact), z1 2" in w for w in warned)
    assert any(": only 0 of 3 disks have 2 or more contacts" in w for w in warned)


def test_cli_prints_the_distribution_and_one_line_per_warning(chain_photo, tmp_path, capsys):
    from forcetopo.cli import main

    photo, noise, centers, radii, contacts = chain_photo
    centres = tmp_path / "centres.csv"
    centres.write_text("x,y,r\n" + "".join(f"{c + 1},{r + 1},{q}\n" for (r, c), q in
                                           zip(centers.tolist(), radii.tolist())))
    common = ["--centers", str(centres), "--contacts", str(contacts), "--fsigma", str(FSIGMA),
              "--m-per-px", str(M_PER_PX), "--blur", "1", "--field", "dark", "--starts", "2"]
    assert main(["solve", str(noise), *common, "--out", str(tmp_path / "noise")]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert any(line.startswith("R^2 median ") and "over 12 disks" in line and
               "0 disk(s) flagged" in line for line in err)
    warned = [line for line in err if line.startswith("Warning:")]
    assert len(warned) == 1 and warned[0].startswith(f"Warning: {noise}: poor fit: median")
    assert "check --fsigma, --m-per-px, --field, --blur" in warned[0]
    assert main(["solve", str(photo), *common, "--quiet", "--out", str(tmp_path / "ok")]) == 0
    assert capsys.readouterr().err.strip() == ""


# ----------------------------------------------------------------------------- residual PNG


def test_residual_png_keeps_the_pixels_and_adds_a_labelled_colour_bar(tmp_path):
    import cv2
    import matplotlib

    from forcetopo.photo.solve.files import residual_colour_bar, write_residual_images

    rng = np.random.default_rng(1)
    image = rng.random((300, 200))
    model = np.full(image.shape, np.nan)
    model[50:250, 40:160] = 0.5
    write_residual_images(tmp_path, image, model)
    png = cv2.imread(str(tmp_path / "residual.png"), cv2.IMREAD_COLOR)[:, :, ::-1]
    bar = residual_colour_bar(300)
    assert png.shape == (300, 200 + bar.shape[1], 3) and bar.shape[1] > 50
    # the photo's pixels one for one: grey outside the disks, the colour map inside
    assert (png[0, 0] == 128).all()
    resid = image[100, 100] - 0.5
    want = np.round(np.asarray(matplotlib.colormaps["RdBu_r"](resid + 0.5)[:3]) * 255)
    assert np.abs(png[100, 100].astype(int) - want).max() <= 1
    # the bar holds both ends of the map (dark red and dark blue) and text (black)
    right = png[:, 200:].reshape(-1, 3).astype(int)
    red, blue = (np.round(np.asarray(matplotlib.colormaps["RdBu_r"](x)[:3]) * 255)
                 for x in (1.0, 0.0))
    assert np.abs(right - red).max(axis=1).min() <= 3
    assert np.abs(right - blue).max(axis=1).min() <= 3
    assert (right.max(axis=1) < 60).sum() > 50
    # a photo shorter than the bar is padded below
    write_residual_images(tmp_path, image[:100], model[:100])
    short = cv2.imread(str(tmp_path / "residual.png"))
    assert short.shape[0] == residual_colour_bar(100).shape[0] > 100


def test_the_report_and_the_writers_load_matplotlib_only_when_drawing():
    import subprocess
    import sys

    code = ("import sys, forcetopo, forcetopo.photo.solve.report, "
            "forcetopo.photo.solve.files, forcetopo.compare.report; "
            "forcetopo.fit_report; print('matplotlib' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"
