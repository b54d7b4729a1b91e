"""``compare --as-photo`` and ``compare --mode solved`` on a synthetic truth.

The truth is a snapshot of the tiny poly-static ensemble (N = 60, 2 realizations) rendered by
the forward model with known optics. ``--as-photo`` renders the ensemble with the same optics
and reads each render with the photo's pipeline: the truth must be placed at its own ρ (or
one grid step from it). ``--mode solved`` with the truth's forces as the solution must place
it at its own ρ exactly against the realization it belongs to, and within the reported range
against the ensemble mean.
"""

import csv
import json
import math

import numpy as np
import pytest

from forcetopo.cli import main
from forcetopo.compare import (
    AsPhotoOptions,
    SimulatedCurves,
    compare_photo,
    read_simulated_curves,
    write_comparisons,
)
from forcetopo.errors import InputError

FSIGMA = 140.0     # N/m
M_PER_PX = 1e-4    # m per pixel
PX = 40.0          # pixels per d_ave of the truth photo
TARGETS = [0.75, 0.85]


@pytest.fixture(scope="module")
def poly_static(tiny_reproduction):
    return tiny_reproduction / "systems" / "poly-static"


def _index(run_file, target):
    from forcetopo.io import snapshot_table

    rows = snapshot_table(run_file)
    return min((k for k, a in enumerate(rows) if a.get("kind") == "rho"),
               key=lambda k: abs(rows[k]["rho_target"] - target))


def render_truth(run_file, target, out):
    """The photo of ``run_file``'s snapshot at ``target`` (dark field, fσ = 140 N/m, 1e-4 m
    per pixel, 40 px per d_ave, one fringe order at a mean disk under the mean force) and its
    disks as arrays."""
    from forcetopo.photo import Optics, read_centers, render_run_file

    k = _index(run_file, target)
    render_run_file(f"{run_file}:{k}", out, lambda s: Optics(fsigma=FSIGMA, m_per_px=s),
                    px_per_diameter=PX, diameter_m=PX * M_PER_PX, index_base=0,
                    progress=False)
    name = f"{run_file.stem}-s{k:04d}"
    return out / f"{name}.png", read_centers(out / f"{name}.disks.csv", index_base=0)


@pytest.fixture(scope="module")
def truths(poly_static, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("truth")
    return {t: render_truth(poly_static / "r0000.h5", t, tmp) for t in TARGETS}


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("renders")


def _as_photo(sim, photo, disks, cache, **options):
    return compare_photo(sim, photo, disks=disks, channel="luminance",
                         as_photo=AsPhotoOptions(fsigma=FSIGMA, m_per_px=M_PER_PX, **options),
                         cache_dir=cache, progress=False)


@pytest.mark.parametrize("target", TARGETS)
def test_as_photo_places_a_rendered_snapshot_at_its_rho(poly_static, truths, cache, target):
    sim = read_simulated_curves(poly_static)
    photo, disks = truths[target]
    c = _as_photo(sim, photo, disks, cache)
    assert c.mode == "as-photo" and c.reference is not None
    assert c.reference.count.tolist() == [2] * sim.rho.size       # every ρ, 2 realizations
    np.testing.assert_allclose(c.reference.rho, sim.rho)
    step = float(np.min(np.diff(sim.rho)))
    assert abs(c.match.rho_best - target) <= step + 1e-9, (c.match, target)
    assert c.match.rho_low - 1e-9 <= target <= c.match.rho_high + 1e-9
    # the render of realization 0 at this ρ is the truth itself, read the same way
    name = photo.name[:-len(".png")]
    with np.load(f"{c.provenance['as_photo']['cache']}/{name}.g2.npz") as f:
        np.testing.assert_allclose(f["f_bar"], c.disks.f_bar, rtol=1e-9, atol=1e-12)
        np.testing.assert_array_equal(f["contacts"], c.disks.contacts)
    opts = c.provenance["as_photo"]["options"]
    assert opts["px_per_diameter"] == pytest.approx(2 * disks[1].mean())
    assert opts["field"] == "dark"


def test_as_photo_differs_from_the_proxy_against_f(poly_static, truths, cache):
    """The rendered curves are G²/<G²> curves, not the ensemble's F/<F>: they differ."""
    sim = read_simulated_curves(poly_static)
    photo, disks = truths[0.85]
    c = _as_photo(sim, photo, disks, cache)
    assert np.max(np.abs(c.reference.mean["b0"] - sim.mean["b0"])) > 0.01


def test_as_photo_rerun_reads_the_cache(poly_static, truths, cache, capsys):
    sim = read_simulated_curves(poly_static)
    photo, disks = truths[0.85]
    first = _as_photo(sim, photo, disks, cache)
    capsys.readouterr()
    compare_photo(sim, photo, disks=disks, channel="luminance", cache_dir=cache,
                  as_photo=AsPhotoOptions(fsigma=FSIGMA, m_per_px=M_PER_PX), progress=True)
    assert "100.0%" in capsys.readouterr().err          # the progress bar of the renders
    directory = first.provenance["as_photo"]["cache"]
    import os

    pngs = sorted(p for p in os.listdir(directory) if p.endswith(".png"))
    stamps = {p: os.stat(os.path.join(directory, p)).st_mtime_ns for p in pngs}
    again = _as_photo(sim, photo, disks, cache)
    assert {p: os.stat(os.path.join(directory, p)).st_mtime_ns for p in pngs} == stamps
    np.testing.assert_array_equal(again.profile.d, first.profile.d)
    # fewer realizations and every other ρ: the same renders, a subset
    sub = _as_photo(sim, photo, disks, cache, realizations=1, rho_every=2)
    assert sub.reference.count.tolist() == [1] * len(sim.rho[::2])
    np.testing.assert_allclose(sub.reference.rho, sim.rho[::2])
    assert sorted(p for p in os.listdir(directory) if p.endswith(".png")) == pngs
    assert np.all(np.isnan(sub.profile.spread))


def _truth_run_file(path, snapshot, source):
    """A run file of one snapshot, like ``forcetopo solve``'s ``solved.h5`` of ``source``."""
    from forcetopo.io import create_run_file, update_run_file

    create_run_file(path, config={"source": str(source), "kind": "solved-photo"},
                    attrs={"status": "complete", "init": f"photo:{source}",
                           "pixels_per_d_ave": PX})
    update_run_file(path, snapshot=snapshot)
    return path


def _realization_curves(poly_static, sim):
    """The curves of realization 0 alone, as a one-realization ensemble."""
    from forcetopo.ensemble import read_realization_measures

    m = read_realization_measures(poly_static / "r0000.measures.h5")
    keep = np.isin(np.round(m.rho_target, 6), np.round(sim.rho, 6))
    n = np.asarray(m.values["n"], dtype=float)[keep]
    mean = {q: np.asarray(m.values[q], dtype=float)[keep] / n[:, None] for q in ("b0", "b1")}
    return SimulatedCurves(source=str(poly_static), rho=np.asarray(m.rho_target)[keep],
                           thresholds=sim.thresholds, mean=mean,
                           std={q: np.full_like(v, np.nan) for q, v in mean.items()},
                           count=np.ones(int(keep.sum()), dtype=np.int64), n=n,
                           resolution=sim.resolution, min_hole_area=sim.min_hole_area)


@pytest.mark.parametrize("target", [0.75, 0.8, 0.85, 0.9])
def test_solved_truth_is_placed_at_its_rho_exactly(poly_static, tmp_path, target):
    from forcetopo.io import read_snapshot

    sim = read_simulated_curves(poly_static)
    run = poly_static / "r0000.h5"
    snap = read_snapshot(run, _index(run, target))
    solution = _truth_run_file(tmp_path / "solved.h5", snap, tmp_path / "truth.png")
    own = compare_photo(_realization_curves(poly_static, sim), tmp_path / "truth.png",
                        mode="solved", solution=tmp_path)
    assert own.mode == "solved" and own.curves.n_disks == snap.n
    assert own.match.rho_best == pytest.approx(snap.rho_target)
    assert own.match.distance == 0.0
    ens = compare_photo(sim, tmp_path / "truth.png", mode="solved", solution=solution)
    assert ens.match.rho_low - 1e-9 <= snap.rho_target <= ens.match.rho_high + 1e-9
    assert ens.provenance["solution"] == str(solution)


@pytest.mark.parametrize("target", [0.75, 0.85, 0.9])
def test_truth_written_as_a_solve_output_is_placed_near_its_rho(poly_static, truths, tmp_path,
                                                                 target):
    """The render's true contact forces through ``forcetopo solve``'s own run file
    (``write_solution_run``: pixels, y down, boundary contacts as walls, per-disk Σ|fn|). Its
    forces are the snapshot's instantaneous ones, not the exposure average the ensemble
    measured, and its length unit the photo's mean diameter: near, not exact."""
    from types import SimpleNamespace

    from forcetopo.photo import read_contacts_csv, read_image
    from forcetopo.photo.solve.files import write_solution_run

    run = poly_static / "r0000.h5"
    photo, (centers, radii) = (truths[target] if target in truths
                               else render_truth(run, target, tmp_path))
    c = read_contacts_csv(photo.with_suffix("").with_suffix(".contacts.csv"))
    solution = SimpleNamespace(contacts=SimpleNamespace(i=c.i, j=c.j, angle=c.angle, m=len(c)),
                               fn=c.fn, ft=c.ft, params={})
    write_solution_run(tmp_path / "solved.h5", solution, centers, radii,
                       read_image(photo).shape[:2], source=str(photo))
    sim = read_simulated_curves(poly_static)
    own = compare_photo(_realization_curves(poly_static, sim), photo, mode="solved",
                        solution=tmp_path)
    assert own.curves.n_disks == radii.size
    assert abs(own.match.rho_best - target) <= float(np.min(np.diff(sim.rho))) + 1e-9
    ens = compare_photo(sim, photo, mode="solved", solution=tmp_path / "solved.h5")
    assert ens.match.rho_low - 1e-9 <= target <= ens.match.rho_high + 1e-9


def test_outputs_say_which_mode(poly_static, truths, cache, tmp_path):
    from forcetopo.io import read_snapshot

    sim = read_simulated_curves(poly_static)
    photo, disks = truths[0.85]
    run = poly_static / "r0000.h5"
    _truth_run_file(tmp_path / "solved.h5", read_snapshot(run, _index(run, 0.85)), photo)
    comparisons = [compare_photo(sim, photo, disks=disks),
                   _as_photo(sim, photo, disks, cache),
                   compare_photo(sim, photo, mode="solved", solution=tmp_path)]
    out = tmp_path / "out"
    write_comparisons(out, sim, comparisons, plots=True)
    import csv

    with open(out / "compare.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["mode"] for r in rows] == ["g2-disks", "as-photo", "solved"]
    assert float(rows[2]["n_sim"]) == pytest.approx(60)
    record = json.loads((out / "compare.json").read_text())
    assert [p["mode"] for p in record["photos"]] == ["g2-disks", "as-photo", "solved"]
    assert record["photos"][1]["as_photo"]["options"]["fsigma"] == FSIGMA
    assert record["photos"][2]["solution"] == str(tmp_path / "solved.h5")
    assert (out / "plots").is_dir()


def test_library_errors(poly_static, truths, tmp_path):
    sim = read_simulated_curves(poly_static)
    photo, disks = truths[0.85]
    with pytest.raises(InputError, match="give solution="):
        compare_photo(sim, photo, mode="solved")
    with pytest.raises(InputError, match="mode='solved' only"):
        compare_photo(sim, photo, disks=disks, solution=tmp_path)
    with pytest.raises(InputError, match="no solved.h5 in this directory"):
        compare_photo(sim, photo, mode="solved", solution=tmp_path)
    with pytest.raises(InputError, match="needs cache_dir"):
        compare_photo(sim, photo, disks=disks, as_photo=AsPhotoOptions(fsigma=FSIGMA))
    with pytest.raises(InputError, match="fsigma= must be a number > 0"):
        AsPhotoOptions(fsigma=-1.0)
    with pytest.raises(InputError, match="realizations= must be an integer >= 1"):
        AsPhotoOptions(fsigma=FSIGMA, realizations=0)
    from forcetopo.io import read_snapshot

    run = poly_static / "r0000.h5"
    _truth_run_file(tmp_path / "other.h5", read_snapshot(run, -1), tmp_path / "other.png")
    with pytest.raises(InputError, match="solution of other.png, not of"):
        compare_photo(sim, photo, mode="solved", solution=tmp_path / "other.h5")


def _cli(args, capsys):
    code = main(["compare", *map(str, args)])
    return code, capsys.readouterr().err.strip().splitlines()


@pytest.mark.parametrize("extra, message", [
    (["--mode", "solved"], "--mode solved compares the photo's solved forces: give --solution"),
    (["--solution", "x"], "--solution is used by --mode solved only"),
    (["--as-photo"], "--as-photo renders the ensemble with the photo's optics: give --fsigma"),
    (["--fsigma", "140"], "--fsigma is an option of --as-photo"),
    (["--as-photo", "--fsigma", "140", "--realizations", "0"],
     "--realizations must be an integer >= 1"),
    (["--as-photo", "--fsigma", "-3"], "--fsigma must be a number > 0"),
    (["--mode", "solved", "--solution", "missing-dir"], "missing-dir: no such solution"),
])
def test_cli_errors_are_one_line(poly_static, truths, tmp_path, capsys, extra, message):
    photo, _ = truths[0.85]
    centres = photo.with_suffix("").with_suffix(".disks.csv")
    code, err = _cli([poly_static, photo, "--centers", centres, "--centers-index-base", "0",
                      *extra, "--out", tmp_path / "out"], capsys)
    assert code == 2 and len(err) >= 1 and err[0].startswith("Error: "), err
    assert message in err[0]
    assert not (tmp_path / "out").exists()


def test_cli_as_photo_needs_run_files(poly_static, truths, tmp_path, capsys):
    import shutil

    photo, _ = truths[0.85]
    bare = tmp_path / "bare"
    bare.mkdir()
    shutil.copy(poly_static / "summary.h5", bare / "summary.h5")
    code, err = _cli([bare, photo, "--centers", photo.with_suffix("").with_suffix(".disks.csv"),
                      "--centers-index-base", "0", "--as-photo", "--fsigma", "140",
                      "--out", tmp_path / "out"], capsys)
    assert code == 2 and err == [f"Error: {bare}: --as-photo renders the ensemble's snapshots "
                                 "and needs its run files (rNNNN.h5) or an exported "
                                 "snapshots.h5 next to summary.h5; give the ensemble's own "
                                 "directory"]
    assert not (tmp_path / "out").exists()


def test_cli_as_photo_and_solved(poly_static, truths, cache, tmp_path, capsys):
    from forcetopo.io import read_snapshot

    photo, _ = truths[0.85]
    centres = photo.with_suffix("").with_suffix(".disks.csv")
    out = tmp_path / "out"
    code, err = _cli([poly_static, photo, "--centers", centres, "--centers-index-base", "0",
                      "--as-photo", "--fsigma", FSIGMA, "--m-per-px", M_PER_PX,
                      "--rho-every", "4", "--out", out], capsys)
    assert code == 0, err
    record = json.loads((out / "compare.json").read_text())
    assert record["photos"][0]["mode"] == "as-photo"
    assert record["photos"][0]["as_photo"]["options"]["rho_every"] == 4
    assert (out / "as-photo-renders").is_dir()
    run = poly_static / "r0000.h5"
    sol = tmp_path / "sol"
    sol.mkdir()
    _truth_run_file(sol / "solved.h5", read_snapshot(run, _index(run, 0.85)), photo)
    code, err = _cli([poly_static, photo, "--mode", "solved", "--solution", sol,
                      "--out", tmp_path / "out2"], capsys)
    assert code == 0, err
    with open(tmp_path / "out2" / "compare.csv", newline="") as f:
        row, = csv.DictReader(f)
    assert row["mode"] == row["detection"] == "solved"
    assert not math.isnan(json.loads((tmp_path / "out2" / "compare.json").read_text())
                          ["photos"][0]["rho_best"])
