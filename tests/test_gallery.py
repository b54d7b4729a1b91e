"""The gallery (docs/gallery/*.py) runs: each example at its quick size, the full sizes
behind the ``slow`` marker."""

import csv
import math
import runpy
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
GALLERY = ROOT / "docs" / "gallery"
MACHINE = ROOT / "data" / "reproduction" / "machine" / "systems" / "poly-static"


def example(name):
    """The example's module namespace (its ``main`` not yet run)."""
    return runpy.run_path(str(GALLERY / f"{name}.py"), run_name=f"gallery_{name}")


def test_every_example_is_tested():
    tested = {"simulate_analyze", "photo_forces_compare", "lammps_import"}
    assert {p.stem for p in GALLERY.glob("*.py") if not p.stem.startswith("_")} == tested


def _check_simulation(rows, out):
    rho = np.array([r["rho"] for r in rows])
    z = np.array([r["z"] for r in rows])
    assert np.all(np.diff(rho) > 0)                # the walls compress the packing
    assert z[-1] > 2.0 and z[-1] > z[0]            # past jamming the contacts carry the load
    assert all(r["b0_per_n_at_fbar_1"] >= 0 for r in rows)
    with open(out / "measures.csv") as f:
        assert len(list(csv.DictReader(f))) == len(rows)
    assert (out / "betti.png").stat().st_size > 0


def test_simulate_analyze_quick(tmp_path):
    _check_simulation(example("simulate_analyze")["main"](tmp_path, quick=True), tmp_path)


@pytest.mark.slow
def test_simulate_analyze_full(tmp_path):
    _check_simulation(example("simulate_analyze")["main"](tmp_path), tmp_path)


def _check_comparisons(comparisons, out, modes):
    assert set(comparisons) == set(modes)
    with open(out / "distance.csv") as f:
        rows = list(csv.DictReader(f))
    for mode, c in comparisons.items():
        assert c.disks.radii.size == 29                # the sample photo's 29 disks
        d = {float(r["rho"]): float(r["distance"]) for r in rows if r["mode"] == mode}
        assert len(d) == c.profile.rho.size
        finite = {k: v for k, v in d.items() if math.isfinite(v)}
        best = min(finite, key=finite.get)             # the file's minimum is the match
        assert best == pytest.approx(c.match.rho_best, abs=1e-4)
    assert (out / "distance.png").stat().st_size > 0


@pytest.mark.skipif(not MACHINE.is_dir(), reason="no committed reproduction")
def test_photo_forces_compare_quick(tmp_path):
    comparisons = example("photo_forces_compare")["main"](tmp_path, quick=True)
    _check_comparisons(comparisons, tmp_path, ["g2-disks"])


@pytest.mark.slow
@pytest.mark.skipif(not MACHINE.is_dir(), reason="no committed reproduction")
def test_photo_forces_compare_full(tmp_path):
    comparisons = example("photo_forces_compare")["main"](tmp_path)
    _check_comparisons(comparisons, tmp_path, ["g2-disks", "solved"])
    assert (tmp_path / "solved").is_dir()


def _check_import(module, out, side):
    import forcetopo

    run = forcetopo.read_run(out / "run.h5")
    assert len(run.snapshots) == 3
    with open(out / "betti.csv") as f:
        rows = list(csv.DictReader(f))
    assert {round(float(r["rho"]), 4) for r in rows} == {round(s.rho, 4) for s in run.snapshots}
    # the dumps themselves, read here independently: ρ = Σπr² over each frame's box, and the
    # contacts with their normal forces (scale-free: F / <F>)
    atoms = (out / "atoms.dump").read_text().splitlines()
    contacts = (out / "contacts.dump").read_text().splitlines()
    radius = np.array([float(line.split()[5]) for line in atoms[9:9 + side * side]])
    at = 0
    for k, snap in enumerate(run.snapshots):
        start = k * (9 + side * side)
        w, h = float(atoms[start + 5].split()[1]), float(atoms[start + 6].split()[1])
        assert snap.rho == pytest.approx(np.pi * np.sum(radius ** 2) / (w * h), rel=1e-9)
        assert snap.is_periodic and snap.positions.shape[0] == side * side
        m = int(contacts[at + 3])
        fn = np.array([float(line.split()[2]) for line in contacts[at + 9:at + 9 + m]])
        at += 9 + m
        assert snap.contacts.shape[0] == m
        ours = np.sort(snap.contact_normal_force)
        np.testing.assert_allclose(ours / ours.mean(), np.sort(fn) / fn.mean(), rtol=1e-9)


def test_lammps_import_quick(tmp_path):
    module = example("lammps_import")
    module["main"](tmp_path, quick=True)
    _check_import(module, tmp_path, 10)


@pytest.mark.slow
def test_lammps_import_full(tmp_path):
    module = example("lammps_import")
    module["main"](tmp_path)
    _check_import(module, tmp_path, 20)
