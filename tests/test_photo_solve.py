"""The force solver (forcetopo.photo.solve.packing_fit) on synthetic photos with a known truth: photos made
by the independent forward model (forcetopo.photo.render.image) from balanced forces, with noise and
blur; balance by construction; the joint fit; the Coulomb cap; fsigma calibration; the CLI and
its run file; real photos (skipped without ../shared/data/photoelastic)."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from forcetopo.photo.render.image import Optics, render_photo
from forcetopo.photo.render.scene import ContactForces, Scene
from forcetopo.photo.solve.packing_fit import (
    balanced_basis,
    calibrate_fsigma,
    calibrate_fsigma_boundary,
    calibrate_fsigma_diametral,
    contact_list,
    fit_disk,
    fit_disks,
    solve_packing,
)

FSIGMA = 100.0   # N/m
M_PER_PX = 1e-4  # m per pixel
DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "photoelastic"


def balance_matrix(angles_of_disks, contacts_of_disks, m):
    """Rows (sum Fx, sum Fy, sum ft) of every disk over the 2m loads (fn..., ft...)."""
    rows = []
    for idx, ang in zip(contacts_of_disks, angles_of_disks):
        c, s = np.cos(ang), np.sin(ang)
        for cf, ct in ((-c, -s), (-s, c), (0 * c, 1 + 0 * c)):
            row = np.zeros(2 * m)
            np.add.at(row, idx, cf)
            np.add.at(row, m + idx, ct)
            rows.append(row)
    return np.array(rows).reshape(-1, 2 * m)


def balanced_forces(centers, radii, contacts, rng, mean, *, shape=3.0, tangential=0.2,
                    floor=0.2):
    """Random forces balancing every disk: gamma normal forces (``shape``) and normal
    tangential ones (sd ``tangential`` of the mean) projected (stiff least squares,
    fn >= ``floor`` of the mean) onto the balanced set."""
    from scipy.optimize import lsq_linear

    m = contacts.m
    per = [contacts.of_disk(k) for k in range(radii.size)]
    A = balance_matrix([a for _, a in per], [i for i, _ in per], m)
    p0 = np.concatenate([rng.gamma(shape, mean / shape, m),
                         rng.normal(0, tangential * mean, m)])
    M = np.vstack([1e4 * A, np.eye(2 * m)])
    b = np.concatenate([np.zeros(A.shape[0]), p0])
    lo = np.concatenate([np.full(m, floor * mean), np.full(m, -np.inf)])
    p = lsq_linear(M, b, bounds=(lo, np.inf), tol=1e-12, max_iter=5000).x
    assert np.abs(A @ p).max() < 1e-6 * mean
    return p[:m], p[m:]


def render(centers, radii, contacts, fn, ft, *, blur=1.0, noise=0.05, seed=1,
           fsigma=FSIGMA):
    scene = Scene.build(centers, radii,
                        ContactForces.from_arrays(contacts.i, contacts.j, fn, ft,
                                                  contacts.angle), margin=6)
    optics = Optics(fsigma=fsigma, m_per_px=M_PER_PX, blur=blur, noise=noise)
    return render_photo(scene, optics, seed=seed).image


def small_packing(rows=3, cols=3, radius=22.0):
    """A triangular packing of touching disks with side walls (boundary contacts)."""
    centers = np.array([(30 + a * 2 * radius * math.sqrt(0.75),
                         30 + b * 2 * radius + (radius if a % 2 else 0))
                        for a in range(rows) for b in range(cols)])
    radii = np.full(len(centers), radius)
    left = [(k, math.pi) for k in range(len(centers)) if centers[k, 1] < 31]
    right = [(k, 0.0) for k in range(len(centers)) if centers[k, 1] > centers[:, 1].max() - 1]
    top = [(k, -math.pi / 2) for k in range(len(centers)) if centers[k, 0] < 31]
    bottom = [(k, math.pi / 2) for k in range(len(centers))
              if centers[k, 0] > centers[:, 0].max() - 1]
    contacts = contact_list(centers, radii, tolerance=0.05,
                            boundary=left + right + top + bottom)
    return centers, radii, contacts


# ----------------------------------------------------------------------------- balance


@pytest.mark.parametrize("z", [3, 4, 5, 7])
def test_balanced_basis_spans_exactly_the_balanced_loads(z):
    rng = np.random.default_rng(z)
    angles = np.sort(rng.uniform(-math.pi, math.pi, z))
    T, lower, flag = balanced_basis(angles)
    assert flag == "" and T.shape == (2 * z, 2 * z - 3)
    A = balance_matrix([angles], [np.arange(z)], z)
    assert np.abs(A @ T).max() < 1e-12                         # every load T q is balanced
    assert np.linalg.matrix_rank(T) == 2 * z - 3 == 2 * z - np.linalg.matrix_rank(A)
    assert np.array_equal(T[:z, :z], np.eye(z))                # the normal forces are q[:z]
    assert np.all(lower[:z] == 0) and np.all(np.isneginf(lower[z:]))


def test_two_contacts_load_along_their_chord():
    T, _, flag = balanced_basis([0.0, math.pi])                # diametral
    assert flag == "" and np.allclose(T[:, 0], [1, 1, 0, 0])
    T, _, _ = balanced_basis([0.3, 2.5])                        # a chord: fn and ft, balanced
    A = balance_matrix([np.array([0.3, 2.5])], [np.arange(2)], 2)
    assert np.abs(A @ T).max() < 1e-12 and abs(T[2, 0]) > 0.1
    assert balanced_basis([1.0])[2] == "z1" and balanced_basis([])[2] == "z0"


# ----------------------------------------------------------------------------- one disk


def one_disk(angles, fn, ft, radius=30.0, **kw):
    contacts = contact_list([[40.0, 40.0]], [radius], pairs=np.zeros((0, 2), int),
                            boundary=[(0, a) for a in angles])
    return render([[40.0, 40.0]], [radius], contacts, fn, ft, **kw)


def test_diametral_load_recovered_with_noise_and_blur():
    f = 0.6 * FSIGMA * 30 * M_PER_PX
    image = one_disk([0.4, 0.4 + math.pi], [f, f], [0.0, 0.0])
    fit = fit_disk(image, (40.0, 40.0), 30.0, [0.4, 0.4 + math.pi], fsigma=FSIGMA,
                   m_per_px=M_PER_PX, blur=1.0)
    assert fit.flag == "" and fit.converged
    assert np.allclose(fit.fn, f, rtol=0.01) and np.allclose(fit.ft, 0, atol=1e-12)
    assert 0 < fit.fn_err[0] < 0.01 * f and fit.r2 > 0.9


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_balanced_loads_recovered_and_balance_exact(seed):
    rng = np.random.default_rng(seed)
    z = 3 + seed % 3
    angles = np.linspace(-math.pi, math.pi, z, endpoint=False) + rng.normal(0, 0.25, z)
    T, _, _ = balanced_basis(angles)
    unit = FSIGMA * 30 * M_PER_PX
    while True:
        q = np.concatenate([rng.uniform(0.2, 0.9, z), rng.normal(0, 0.1, z - 3)])
        p = T @ q * unit
        if np.all(p[:z] > 0.1 * unit):
            break
    image = one_disk(angles, p[:z], p[z:], seed=seed)
    fit = fit_disk(image, (40.0, 40.0), 30.0, angles, fsigma=FSIGMA, m_per_px=M_PER_PX,
                   blur=1.0, seed=seed)
    err = np.abs(np.concatenate([fit.fn - p[:z], fit.ft - p[z:]])) / p[:z].mean()
    assert err.max() < 0.03, err
    c, s = np.cos(angles), np.sin(angles)
    net = np.hypot(np.sum(-fit.fn * c - fit.ft * s), np.sum(-fit.fn * s + fit.ft * c))
    assert net < 1e-12 * fit.fn.sum() and abs(fit.ft.sum()) < 1e-12 * fit.fn.sum()
    assert np.all(fit.fn >= 0)


def test_coulomb_cap_bounds_the_tangential_forces():
    angles = np.array([0.0, 2.1, 4.2])
    unit = FSIGMA * 30 * M_PER_PX
    T, _, _ = balanced_basis(angles)
    p = T @ np.array([0.5, 0.7, 0.6]) * unit                    # |ft| up to 0.25 fn
    image = one_disk(angles, p[:3], p[3:], noise=0.02)
    free = fit_disk(image, (40.0, 40.0), 30.0, angles, fsigma=FSIGMA, m_per_px=M_PER_PX,
                    blur=1.0)
    assert np.max(np.abs(free.ft) / free.fn) > 0.15
    capped = fit_disk(image, (40.0, 40.0), 30.0, angles, fsigma=FSIGMA, m_per_px=M_PER_PX,
                      blur=1.0, mu=0.05)
    assert np.all(np.abs(capped.ft) <= 0.05 * capped.fn + 1e-3 * unit)


def test_single_contact_flagged_and_no_contact():
    image = one_disk([0.0], [0.01], [0.0])
    fit = fit_disk(image, (40.0, 40.0), 30.0, [0.0], fsigma=FSIGMA, m_per_px=M_PER_PX)
    assert fit.flag == "z1" and fit.fn[0] >= 0
    fit = fit_disk(image, (40.0, 40.0), 30.0, [], fsigma=FSIGMA, m_per_px=M_PER_PX)
    assert fit.flag == "z0" and fit.fn.size == 0


def test_bad_parameters_are_input_errors():
    from forcetopo.errors import InputError

    image = np.zeros((80, 80))
    with pytest.raises(InputError, match="fsigma"):
        fit_disk(image, (40, 40), 30, [0, math.pi], fsigma=-1, m_per_px=M_PER_PX)
    with pytest.raises(InputError, match="field"):
        fit_disk(image, (40, 40), 30, [0, math.pi], fsigma=1, m_per_px=1, field="grey")
    centers, radii, contacts = small_packing(rows=1, cols=2)
    for weight in (0.0, math.inf):
        with pytest.raises(InputError, match="balance_weight="):
            solve_packing(image, centers, radii, contacts, fsigma=1, m_per_px=1,
                          balance_weight=weight)


# ----------------------------------------------------------------------------- packing


@pytest.fixture(scope="module")
def packing():
    centers, radii, contacts = small_packing()
    rng = np.random.default_rng(7)
    fn, ft = balanced_forces(centers, radii, contacts, rng, 0.5 * FSIGMA * 22 * M_PER_PX)
    image = render(centers, radii, contacts, fn, ft)
    fits = fit_disks(image, centers, radii, contacts, fsigma=FSIGMA, m_per_px=M_PER_PX,
                     blur=1.0)
    return centers, radii, contacts, fn, ft, image, fits


def test_joint_fit_recovers_the_packing_and_balances_it(packing):
    centers, radii, contacts, fn, ft, image, fits = packing
    sol = solve_packing(image, centers, radii, contacts, fsigma=FSIGMA, m_per_px=M_PER_PX,
                        blur=1.0, disk_fits=fits)
    scale = fn.mean()
    err = np.abs(sol.fn - fn) / scale
    assert np.median(err) < 0.01 and np.percentile(err, 90) < 0.03, err
    assert np.percentile(np.abs(sol.ft - ft) / scale, 90) < 0.03
    # the default weight leaves an imbalance of the order of the pixel noise's (~1e-3 here)
    assert np.nanmax(sol.imbalance) < 3e-3
    assert np.all(sol.fn >= 0) and sol.converged
    assert np.all(sol.r2 > 0.9) and not any(sol.flags)


def test_joint_fit_balance_weight_trades_balance_for_fit(packing):
    # a weak weight leaves the disks' noise-driven imbalance; the stiff one removes it
    centers, radii, contacts, fn, ft, image, fits = packing
    kw = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, blur=1.0, disk_fits=fits)
    weak = solve_packing(image, centers, radii, contacts, balance_weight=1e-3, **kw)
    stiff = solve_packing(image, centers, radii, contacts, balance_weight=1e4, **kw)
    assert np.nanmedian(stiff.imbalance) < 0.1 * np.nanmedian(weak.imbalance)
    assert weak.params["balance_weight"] == 1e-3


def test_joint_fit_makes_the_two_disks_of_a_contact_agree(packing):
    centers, radii, contacts, fn, ft, image, fits = packing
    # each pair contact has two per-disk estimates; the joint fit has one, closer to the truth
    # than the worse of the two
    est = {}
    for k, fit in enumerate(fits):
        idx, _ = contacts.of_disk(k)
        for c, value in zip(idx, fit.fn):
            est.setdefault(int(c), []).append(value)
    pair = np.flatnonzero(contacts.j >= 0)
    spread = np.array([abs(est[c][0] - est[c][1]) for c in pair])
    assert spread.max() > 1e-4 * fn.mean()                   # they do disagree
    sol = solve_packing(image, centers, radii, contacts, fsigma=FSIGMA, m_per_px=M_PER_PX,
                        blur=1.0, disk_fits=fits)
    worse = np.array([max(abs(e - fn[c]) for e in est[c]) for c in pair])
    assert np.median(np.abs(sol.fn[pair] - fn[pair])) < np.median(worse)
    merged = solve_packing(image, centers, radii, contacts, fsigma=FSIGMA, m_per_px=M_PER_PX,
                           blur=1.0, disk_fits=fits, joint=False)
    assert np.nanmedian(sol.imbalance) < np.nanmedian(merged.imbalance)


def test_calibration_recovers_fsigma():
    f = 0.5 * FSIGMA * 30 * M_PER_PX
    image = one_disk([0.0, math.pi], [f, f], [0.0, 0.0], noise=0.02)
    found = calibrate_fsigma_diametral(image, (40.0, 40.0), 30.0, 0.0, f, m_per_px=M_PER_PX,
                                       blur=1.0)
    assert found == pytest.approx(FSIGMA, rel=0.01)
    assert calibrate_fsigma(fitted=2.0, known=3.0, fsigma=10.0) == pytest.approx(15.0)


def test_boundary_calibration(packing):
    centers, radii, contacts, fn, ft, image, fits = packing
    sol = solve_packing(image, centers, radii, contacts, fsigma=FSIGMA, m_per_px=M_PER_PX,
                        blur=1.0, disk_fits=fits, joint=False)
    wall = contacts.j < 0
    found = calibrate_fsigma_boundary(sol, 2.0 * fn[wall].sum())
    assert found == pytest.approx(2.0 * FSIGMA, rel=0.02)


# ----------------------------------------------------------------------------- CLI


def run_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "forcetopo", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd)


def write_photo_files(packing, tmp_path, forces=None):
    """The packing's photo (16-bit PNG), its centres CSV (1-based) and its contacts CSV (with
    an ``fn`` column of ``forces`` if given, for the solver to ignore)."""
    import cv2

    centers, radii, contacts, fn, ft, image, fits = packing
    photo = tmp_path / "photo.png"
    cv2.imwrite(str(photo), np.round(np.clip(image, 0, 1) * 65535).astype(np.uint16))
    disks = tmp_path / "disks.csv"
    disks.write_text("x,y,r\n" + "".join(f"{c + 1},{r + 1},{q}\n" for (r, c), q in
                                         zip(centers.tolist(), radii.tolist())))
    given = tmp_path / "contacts.csv"
    extra = ("", "") if forces is None else (",fn", f",{forces}")
    given.write_text(f"i,j,angle{extra[0]}\n" + "".join(
        f"{i},{j},{a}{extra[1]}\n" for i, j, a in zip(contacts.i, contacts.j, contacts.angle)))
    return photo, disks, given


def test_cli_solve_writes_tables_and_a_run_file_analyze_reads(packing, tmp_path):
    from forcetopo.io import read_run

    centers, radii, contacts, fn, ft, image, fits = packing
    photo, disks, given = write_photo_files(packing, tmp_path, forces="999")
    out = tmp_path / "out"
    res = run_cli("solve", photo, "--centers", disks, "--contacts", given, "--fsigma", FSIGMA,
                  "--m-per-px", M_PER_PX, "--blur", 1, "--field", "dark", "--out", out)
    assert res.returncode == 0, res.stderr
    with open(out / "contacts.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["i", "j", "angle", "fn", "ft", "fn_err", "ft_err"]
    got = np.array([float(r["fn"]) for r in rows])
    assert np.median(np.abs(got - fn) / fn.mean()) < 0.02    # the file's fn = 999 ignored
    with open(out / "disks.csv") as fh:
        disk_rows = list(csv.DictReader(fh))
    assert len(disk_rows) == radii.size and float(disk_rows[0]["x"]) == centers[0, 1] + 1
    for name in ("residual.png", "residual.tiff", "solve.json"):
        assert (out / name).stat().st_size > 0
    run = read_run(out / "solved.h5")
    snap = run.snapshots[0]
    assert run.status == "complete" and snap.n == radii.size
    assert snap.contacts.shape == (contacts.m, 2) and (snap.contacts[:, 1] < 0).sum() == (
        contacts.j < 0).sum()
    assert np.allclose(snap.contact_normal_force, got)
    res = run_cli("analyze", out / "solved.h5", "--out", tmp_path / "an", "--no-plots")
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "an" / "betti.csv").read_text().count("\n") > 10


def test_cli_solve_bad_input_one_line(tmp_path):
    photo = tmp_path / "p.png"
    import cv2

    cv2.imwrite(str(photo), np.zeros((50, 50), np.uint8))
    res = run_cli("solve", photo, "--fsigma", 1, "--m-per-px", 1, "--out", tmp_path / "o")
    assert res.returncode == 2 and res.stderr.startswith("Error:") and "--centers" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    disks = tmp_path / "d.csv"
    disks.write_text("x,y,r\n25,25,10\n")
    bad = tmp_path / "c.csv"
    bad.write_text("i,j\n0,-1\n")
    res = run_cli("solve", photo, "--centers", disks, "--contacts", bad, "--fsigma", 1,
                  "--m-per-px", 1, "--out", tmp_path / "o")
    assert res.returncode == 2 and "angle" in res.stderr
    assert not (tmp_path / "o" / "contacts.csv").exists()
    for weight in ("0", "nan", "-3"):
        res = run_cli("solve", photo, "--centers", disks, "--fsigma", 1, "--m-per-px", 1,
                      "--balance-weight", weight, "--out", tmp_path / "o")
        assert res.returncode == 2 and res.stderr.startswith("Error: --balance-weight")
        assert len(res.stderr.strip().splitlines()) == 1


def test_solve_photo_library_writes_what_the_cli_writes(packing, tmp_path):
    from forcetopo import SolveOptions, read_contact_rows, solve_photo, write_solution

    centers, radii, contacts, fn, ft, image, fits = packing
    photo, disks, given = write_photo_files(packing, tmp_path)
    res = run_cli("solve", photo, "--centers", disks, "--contacts", given, "--fsigma", FSIGMA,
                  "--m-per-px", M_PER_PX, "--blur", 1, "--no-joint", "--balance-weight", 55,
                  "--out", tmp_path / "cli")
    assert res.returncode == 0, res.stderr
    calls = []
    ps = solve_photo(photo, SolveOptions(fsigma=FSIGMA, m_per_px=M_PER_PX, centers=disks,
                                         contacts=given, blur=1.0, joint=False,
                                         balance_weight=55.0),
                     progress=lambda done, total: calls.append((done, total)))
    assert ps.field == "dark" and ps.stopped_by == "" and calls[-1] == (radii.size,) * 2
    assert np.median(np.abs(ps.solution.fn - fn) / fn.mean()) < 0.05
    written = write_solution(tmp_path / "lib", ps)
    assert sorted(p.name for p in written) == ["contacts.csv", "disks.csv", "overlay.png",
                                               "residual.png",
                                               "residual.tiff", "solve.json", "solved.h5"]
    for name in ("contacts.csv", "disks.csv", "residual.tiff"):
        assert (tmp_path / "lib" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes()
    record = json.loads((tmp_path / "lib" / "solve.json").read_text())
    assert record["provenance"]["joint"] is False and record["n_disks"] == radii.size
    for side in ("lib", "cli"):
        record = json.loads((tmp_path / side / "solve.json").read_text())
        assert record["provenance"]["balance_weight"] == 55.0
    pairs, boundary = read_contact_rows(tmp_path / "lib" / "contacts.csv", radii.size)
    assert len(pairs) + len(boundary) == ps.contacts.m


def test_solve_photo_stop_flags_the_rest_and_records_why(packing, tmp_path):
    import cv2

    from forcetopo import SolveOptions, solve_photo, write_solution
    from forcetopo.io import read_run

    centers, radii, contacts, fn, ft, image, fits = packing
    photo = tmp_path / "photo.png"
    cv2.imwrite(str(photo), np.round(np.clip(image, 0, 1) * 255).astype(np.uint8))
    ps = solve_photo(photo, SolveOptions(fsigma=FSIGMA, m_per_px=M_PER_PX, field="dark",
                                         disks=(centers, radii), starts=1),
                     stop=lambda: "SIGTERM")
    assert ps.stopped_by == "SIGTERM" and "stopped" in ";".join(ps.solution.flags)
    write_solution(tmp_path / "out", ps)
    assert read_run(tmp_path / "out" / "solved.h5").status == "interrupted"


@pytest.mark.parametrize("changes, named", [
    (dict(fsigma=0), "fsigma="), (dict(m_per_px=-1), "m_per_px="), (dict(mask=1.5), "mask="),
    (dict(starts=0), "starts="), (dict(channel="cyan"), "channel="),
    (dict(radius_range=(5, 2)), "radius_range="), (dict(sensitivity=1.5), "sensitivity="),
    (dict(radius_range=(2, 5)), "not both"), (dict(max_disk_pixels=10), "max_disk_pixels="),
    (dict(balance_weight=0.0), "balance_weight="), (dict(balance_weight=-1.0), "balance_weight="),
    (dict(balance_weight=math.nan), "balance_weight="),
    (dict(balance_weight=math.inf), "balance_weight="),
])
def test_solve_options_errors_name_the_field(changes, named):
    from forcetopo import SolveOptions
    from forcetopo.errors import InputError

    fields = dict(fsigma=1.0, m_per_px=1.0, centers="c.csv") | changes
    with pytest.raises(InputError, match=named):
        SolveOptions(**fields)


# ----------------------------------------------------------------------------- real photos


@pytest.mark.skipif(not DATA.is_dir(), reason="no ../shared/data/photoelastic")
def test_real_step09_disks_fit_better_than_unloaded():
    """On the real Step09-0001 photo (green = photoelastic, PeGS2 centres and contacts), the
    fits explain part of every fringe pattern: median R^2 well above 0 (an unloaded model)."""
    from scipy.io import loadmat

    from forcetopo.photo import read_image, select_channel

    image = select_channel(read_image(DATA / "PeGS2" / "images" / "Step09-0001.jpg"), "green")
    parts = loadmat(DATA / "PeGS2" / "contacts" / "Step09-0001_contacts.mat", squeeze_me=True,
                    struct_as_record=False)["particle"]
    r2 = []
    for p in parts[:8]:
        angles = np.atleast_1d(p.betas).astype(float)
        if angles.size < 2:
            continue
        fit = fit_disk(image, (p.y - 1, p.x - 1), float(p.r), angles, fsigma=140.0,
                       m_per_px=4.375e-5, fit_gain=True)
        assert np.all(fit.fn >= 0) and np.all(np.isfinite(fit.fn))
        r2.append(fit.r2)
    assert len(r2) >= 5 and np.median(r2) > 0.2, r2


def test_joint_fit_with_gain_and_offset(packing):
    centers, radii, contacts, fn, ft, image, fits = packing
    dim = 0.1 + 0.7 * image                                       # exposure and black level
    sol = solve_packing(dim, centers, radii, contacts, fsigma=FSIGMA, m_per_px=M_PER_PX,
                        blur=1.0, fit_gain=True)
    err = np.abs(sol.fn - fn) / fn.mean()
    assert np.median(err) < 0.01 and np.percentile(err, 90) < 0.05, err
    assert np.allclose(sol.gain, 0.7, atol=0.02) and np.allclose(sol.offset, 0.1, atol=0.02)
