"""``solve`` with the container's walls and contacts taken from the photo: walls given in
pixels, found, or none; contacts from the photo's evidence or from the geometry. Synthetic
photos of a packing in a box, rendered by the independent forward model from balanced forces
(the truth), wall contacts included."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from forcetopo.photo.render.image import Optics, render_photo
from forcetopo.photo.render.scene import ContactForces, Scene
from forcetopo.photo.solve.packing_fit import contact_list
from forcetopo.photo.solve.from_photo import SolveOptions, solve_photo, write_solution
from test_photo_solve import balanced_forces  # random balanced forces, fn >= 0.2 mean

FSIGMA = 100.0   # N/m
M_PER_PX = 1e-4  # m per pixel
RADIUS = 22.0    # pixels


def boxed_packing(rows, cols):
    """A triangular packing of touching disks in a box whose walls touch the outer disks."""
    r = RADIUS
    centers = np.array([(30 + a * 2 * r * math.sqrt(0.75), 30 + b * 2 * r + (r if a % 2 else 0))
                        for a in range(rows) for b in range(cols)])
    radii = np.full(len(centers), r)
    top, left = centers[:, 0].min() - r, centers[:, 1].min() - r
    bottom, right = centers[:, 0].max() + r, centers[:, 1].max() + r
    boundary = ([(k, -math.pi / 2) for k in range(len(centers)) if centers[k, 0] - r <= top + 1]
                + [(k, math.pi / 2) for k in range(len(centers))
                   if centers[k, 0] + r >= bottom - 1]
                + [(k, math.pi) for k in range(len(centers)) if centers[k, 1] - r <= left + 1]
                + [(k, 0.0) for k in range(len(centers)) if centers[k, 1] + r >= right - 1])
    contacts = contact_list(centers, radii, tolerance=0.05, boundary=boundary)
    box = dict(top=top, bottom=bottom, left=left, right=right)
    return centers, radii, contacts, box


@pytest.fixture(scope="module")
def boxed(tmp_path_factory):
    """A 6 x 5 packing in a box (three disks or more on every wall): photo, centres CSV
    (1-based x, y, r) and the truth."""
    import cv2

    centers, radii, contacts, box = boxed_packing(6, 5)
    fn, ft = balanced_forces(centers, radii, contacts, np.random.default_rng(3),
                             0.5 * FSIGMA * RADIUS * M_PER_PX)
    scene = Scene.build(centers, radii, ContactForces.from_arrays(
        contacts.i, contacts.j, fn, ft, contacts.angle), margin=6)
    image = render_photo(scene, Optics(fsigma=FSIGMA, m_per_px=M_PER_PX, blur=1.0,
                                       noise=0.05), seed=1).image
    d = tmp_path_factory.mktemp("boxed")
    photo = d / "photo.png"
    cv2.imwrite(str(photo), np.round(np.clip(image, 0, 1) * 65535).astype(np.uint16))
    disks = d / "disks.csv"
    disks.write_text("x,y,r\n" + "".join(f"{c + 1},{r_ + 1},{rad}\n"
                                          for (r_, c), rad in zip(centers, radii)))
    return dict(photo=photo, disks=disks, centers=centers, radii=radii, contacts=contacts,
                fn=fn, ft=ft, box=box)


def _solve(boxed, **options):
    return solve_photo(boxed["photo"], SolveOptions(
        fsigma=FSIGMA, m_per_px=M_PER_PX, centers=boxed["disks"], field="dark", blur=1.0,
        **options))


def _boundary(contacts):
    """``{(disk, side)}`` of the boundary contacts, side the wall's outward direction rounded
    to a quarter turn."""
    b = contacts.j < 0
    quarter = np.round(contacts.angle[b] / (math.pi / 2)).astype(int) % 4
    return set(zip(contacts.i[b].tolist(), quarter.tolist()))


def test_given_walls_give_every_wall_contact_and_the_forces(boxed):
    box = boxed["box"]
    spec = ",".join(f"{side}={value:g}" for side, value in box.items())
    ps = _solve(boxed, walls=spec)
    assert {w.source for w in ps.walls} == {"given"} and len(ps.walls) == 4
    truth = boxed["contacts"]
    assert _boundary(ps.contacts) == _boundary(truth)
    pairs = {(min(i, j), max(i, j)) for i, j in zip(ps.contacts.i, ps.contacts.j) if j >= 0}
    assert pairs == {(min(i, j), max(i, j)) for i, j in zip(truth.i, truth.j) if j >= 0}
    # the same contacts in the same order as the truth: the forces are recovered
    order = {(int(i), int(j), int(round(a / (math.pi / 2))) % 4 if j < 0 else 0): k
             for k, (i, j, a) in enumerate(zip(truth.i, truth.j, truth.angle))}
    s = ps.solution
    err = []
    for k, (i, j, a) in enumerate(zip(ps.contacts.i, ps.contacts.j, ps.contacts.angle)):
        key = (int(i), int(j), int(round(a / (math.pi / 2))) % 4 if j < 0 else 0)
        if key not in order:
            key = (int(j), int(i), 0)
        t = order[key]
        err.append(math.hypot(s.fn[k] - boxed["fn"][t], s.ft[k] - boxed["ft"][t]))
    assert np.median(err) / boxed["fn"].mean() < 0.02


# without its walls the outer disks cannot balance: the fit is poor, and says so
@pytest.mark.filterwarnings("ignore::forcetopo.photo.solve.report.SolveWarning")
@pytest.mark.slow  # 30 disks that cannot balance fitted (~20 s of CPU)
def test_no_walls_means_no_wall_contacts(boxed):
    ps = _solve(boxed, walls="none")
    assert ps.walls == () and not (ps.contacts.j < 0).any()


def test_found_walls_lie_on_the_box(boxed):
    ps = _solve(boxed, walls="auto", joint=False)
    assert ps.walls, "no wall found on a box with loaded outer disks"
    box = boxed["box"]
    lines = {"top": (0, box["top"]), "bottom": (0, box["bottom"]),
             "left": (1, box["left"]), "right": (1, box["right"])}
    for w in ps.walls:
        axis = 0 if abs(w.normal[0]) > abs(w.normal[1]) else 1
        offsets = [abs(0.5 * (w.p0[axis] + w.p1[axis]) - v) for a, v in lines.values()
                   if a == axis]
        assert min(offsets) < 3.0, w      # within 3 px of a side of the box
    found, truth = _boundary(ps.contacts), _boundary(boxed["contacts"])
    assert found and found <= truth      # every wall contact found is a true one


@pytest.mark.filterwarnings("ignore::forcetopo.photo.solve.report.SolveWarning")
def test_geometry_contacts_keep_every_touching_pair(boxed):
    # the box's walls given, so that every disk can balance (the fit stays cheap)
    spec = ",".join(f"{side}={value:g}" for side, value in boxed["box"].items())
    ps = _solve(boxed, walls=spec, contacts_from="geometry", joint=False)
    expected = contact_list(boxed["centers"], boxed["radii"], tolerance=0.1)
    assert ({(min(i, j), max(i, j)) for i, j in zip(ps.contacts.i, ps.contacts.j) if j >= 0}
            == {(min(i, j), max(i, j)) for i, j in zip(expected.i, expected.j)})
    # and a wall contact for every disk against a wall
    assert _boundary(ps.contacts) == _boundary(boxed["contacts"])


def test_solve_json_records_walls_and_where_the_contacts_came_from(boxed, tmp_path):
    box = boxed["box"]
    # all four walls given, so that every disk can balance (the fit stays cheap)
    ps = _solve(boxed, walls=",".join(f"{side}={value:g}" for side, value in box.items()),
                joint=False)
    write_solution(tmp_path, ps)
    record = json.loads((tmp_path / "solve.json").read_text())
    prov = record["provenance"]
    assert prov["contacts_from"] == "photo" and prov["contact_tolerance"] == 0.15
    assert [w["source"] for w in prov["walls"]] == ["given"] * 4
    rows = sorted(w["p0"][0] for w in prov["walls"] if w["p0"][0] == w["p1"][0])
    assert rows == pytest.approx(sorted([box["top"], box["bottom"]]), abs=1e-3)
    cols = sorted(w["p0"][1] for w in prov["walls"] if w["p0"][1] == w["p1"][1])
    assert cols == pytest.approx(sorted([box["left"], box["right"]]), abs=1e-3)


@pytest.mark.parametrize("spec, words", [
    ("top=abc", "walls"),
    ("1,2,3", "walls"),
    ("", "walls"),
])
def test_bad_walls_are_one_line_errors(boxed, tmp_path, spec, words):
    res = subprocess.run([sys.executable, "-m", "forcetopo", "solve", str(boxed["photo"]),
                          "--centers", str(boxed["disks"]), "--fsigma", str(FSIGMA),
                          "--m-per-px", str(M_PER_PX), "--walls", spec, "--out",
                          str(tmp_path / "out")], capture_output=True, text=True)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error:") and words in lines[0], lines
    assert not (tmp_path / "out").exists()


@pytest.fixture(scope="module")
def two_colour(boxed, tmp_path_factory):
    """The boxed packing as a PeGS-like photo: red the disks evenly lit (detection), green
    the photoelastic image."""
    import cv2

    from forcetopo.photo import read_image

    green = read_image(boxed["photo"]).astype(float)
    green = green if green.ndim == 2 else green[..., 1]
    green = green / green.max()
    rows, cols = np.indices(green.shape)
    red = np.full(green.shape, 0.05)
    for (r, c), rad in zip(boxed["centers"], boxed["radii"]):
        red[(rows - r) ** 2 + (cols - c) ** 2 <= rad ** 2] = 0.7
    red = cv2.GaussianBlur(red, (0, 0), 1.0)
    rgb = np.stack([np.zeros_like(red), green, red], axis=-1)  # OpenCV writes BGR
    path = tmp_path_factory.mktemp("two-colour") / "photo.png"
    cv2.imwrite(str(path), np.round(np.clip(rgb, 0, 1) * 65535).astype(np.uint16))
    return path


def test_a_raw_photo_is_solved_with_disks_walls_and_contacts_found(boxed, two_colour,
                                                                   tmp_path):
    out = tmp_path / "out"
    res = subprocess.run([sys.executable, "-m", "forcetopo", "solve", str(two_colour),
                          "--channel", "green", "--detect-channel", "red", "--fsigma",
                          str(FSIGMA), "--m-per-px", str(M_PER_PX), "--blur", "1",
                          "--out", str(out)], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    assert "found in the photo" in res.stderr and "field dark (auto" in res.stderr
    record = json.loads((out / "solve.json").read_text())
    prov = record["provenance"]
    assert prov["detection"]["disks"] == boxed["radii"].size
    assert prov["field"] == "dark" and prov["contacts_from"] == "photo"
    # the disks found are the true ones, measured at their edges
    import csv as csv_module

    with open(out / "disks.csv") as fh:
        rows = list(csv_module.DictReader(fh))
    found = np.array([(float(r["y"]) - 1, float(r["x"]) - 1, float(r["r"])) for r in rows])
    truth = np.column_stack([boxed["centers"], boxed["radii"]])
    nearest = np.linalg.norm(found[:, None, :2] - truth[None, :, :2], axis=-1).argmin(axis=1)
    assert sorted(nearest.tolist()) == list(range(len(truth)))
    assert np.abs(found[:, :2] - truth[nearest, :2]).max() < 1.5
    assert np.median(np.abs(found[:, 2] - truth[nearest, 2])) < 1.0
    # the fit: the balanced truth's fringes are matched
    assert record["fit"]["r2"]["median"] > 0.9
    assert (out / "overlay.png").stat().st_size > 0


def test_detect_finds_walls_and_contacts_that_solve_reads(boxed, two_colour, tmp_path):
    box = boxed["box"]
    spec = ",".join(f"{side}={float(value)!r}" for side, value in box.items())
    out = tmp_path / "disks"
    res = subprocess.run([sys.executable, "-m", "forcetopo", "detect", str(two_colour),
                          "--channel", "red", "--force-channel", "green", "--walls", spec,
                          "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    record = json.loads((out / "detect.json").read_text())
    assert [w["source"] for w in record["result"]["walls"]] == ["given"] * 4
    # the contacts found on the found disks are the true ones, wall contacts included
    from forcetopo.photo import read_centers
    from forcetopo.photo.solve.from_photo import read_contact_rows

    centers, radii = read_centers(out / "centers.csv")
    order = np.linalg.norm(centers[:, None] - boxed["centers"][None], axis=-1).argmin(axis=1)
    pairs, boundary = read_contact_rows(out / "contacts.csv", radii.size)
    truth = boxed["contacts"]
    assert ({tuple(sorted(order[p].tolist())) for p in pairs}
            == {tuple(sorted((int(i), int(j)))) for i, j in zip(truth.i, truth.j) if j >= 0})
    quarter = np.round(boundary[:, 1] / (math.pi / 2)).astype(int) % 4
    assert set(zip(order[boundary[:, 0].astype(int)].tolist(), quarter.tolist())) == \
        _boundary(truth)
    # solve reads both files as they are
    solved = tmp_path / "solved"
    res = subprocess.run([sys.executable, "-m", "forcetopo", "solve", str(two_colour),
                          "--channel", "green", "--centers", str(out / "centers.csv"),
                          "--contacts", str(out / "contacts.csv"), "--fsigma", str(FSIGMA),
                          "--m-per-px", str(M_PER_PX), "--blur", "1", "--field", "dark",
                          "--out", str(solved)], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    assert json.loads((solved / "solve.json").read_text())["fit"]["r2"]["median"] > 0.9
