"""forcetopo import lammps: the committed LAMMPS sample, a LAMMPS run at test time (skipped
without ``lmp``), the round trip against forcetopo's own engine, and the imported file read by
analyze and the measures unchanged."""

from __future__ import annotations

import csv
import gzip
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import import_cases as ic
from forcetopo.homology import betti_curve
from forcetopo.importers import ImportOptions, import_lammps
from forcetopo.io import read_provenance, read_run, read_snapshot
from forcetopo.measures import friction_of, snapshot_coordination, snapshot_measures
from forcetopo.raster import snapshot_image

DATA = Path(__file__).with_name("data")
SAMPLE = DATA / "lammps"
needs_lmp = pytest.mark.skipif(ic.lmp_binary() is None, reason="LAMMPS (lmp) not installed")
UNIT = dict(length_scale=1.0, force_scale=1.0)


def _plain_frames():
    return (ic.read_dump_plain(SAMPLE / "atoms.dump.gz"),
            ic.read_dump_plain(SAMPLE / "contacts.dump"))


def _check_against_dump(run_path, atoms_frames, contact_frames, *, scale=1.0):
    """Every snapshot's per-disk sum of |F_n| and contact count equal the dumped numbers:
    the sums of the dumped rows (plain Python) and LAMMPS's own compute contact/atom."""
    run = read_run(run_path)
    assert len(run.snapshots) == len(atoms_frames)
    for snap, fa, fc in zip(run.snapshots, atoms_frames, contact_frames):
        ids, force, count = ic.plain_disk_sums(fa, fc)
        assert snap.step == fa["step"] == fc["step"]
        assert np.array_equal(snap.force_instant * scale, force)
        # LAMMPS's own contact count per atom (compute contact/atom), bulk atoms in id order
        z_by_id = {int(i): int(z) for i, z, t in zip(fa["id"], fa["c_z"], fa["type"])
                   if int(t) == 1}
        lammps_z = np.array([z_by_id[i] for i in ids])
        assert np.array_equal(count, lammps_z)
        rows_per_disk = np.bincount(snap.contacts[:, 0], minlength=snap.n) + np.bincount(
            snap.contacts[:, 1][snap.contacts[:, 1] >= 0], minlength=snap.n)
        assert np.array_equal(rows_per_disk, lammps_z)
        xy = {int(i): (x, y) for i, x, y in zip(fa["id"], fa["x"], fa["y"])}
        assert np.array_equal(snap.positions, np.array([xy[i] for i in ids]))
    return run


def test_committed_sample_matches_the_dumped_numbers(tmp_path):
    out = tmp_path / "run.h5"
    result = import_lammps(SAMPLE / "atoms.dump.gz", SAMPLE / "contacts.dump", out,
                           options=ImportOptions(wall_types=(2,), **UNIT))
    assert result.snapshots == 2 and result.n == 16 and not result.warnings
    atoms, contacts = _plain_frames()
    run = _check_against_dump(out, atoms, contacts)
    assert run.attrs["format_version"] == "1.3" and run.status == "complete"
    snap = run.snapshots[-1]
    # wall rows of unit disks: the box from the walls is their centre lines -/+ 0.5, so the
    # file's wall centre lines are the rows' centre lines (lammps_input.wall_disk_rows)
    # the rows' centre lines, from the wall groups of the input script (id ranges)
    groups = {}
    for line in (SAMPLE / "in.sample").read_text().splitlines():
        if line.startswith("group wall_"):
            _, name, _, span = line.split()
            lo, hi = map(int, span.split(":"))
            groups[name[5:]] = (lo, hi)
    pos = {int(i): (x, y) for i, x, y in zip(atoms[-1]["id"], atoms[-1]["x"], atoms[-1]["y"])}
    for k, (name, axis) in enumerate((("left", 0), ("right", 0), ("bottom", 1), ("top", 1))):
        lo, hi = groups[name]
        line = {pos[i][axis] for i in range(lo, hi + 1)}
        assert len(line) == 1 and snap.wall_positions[k] == pytest.approx(line.pop(), abs=1e-12)
    inner = (snap.wall_positions[1] - snap.wall_positions[0] - 1) * (
        snap.wall_positions[3] - snap.wall_positions[2] - 1)
    assert snap.rho == pytest.approx(np.sum(np.pi * snap.radii**2) / inner, rel=1e-14)
    assert snap.time == pytest.approx(20 * 0.02)  # ITEM: TIME
    prov = read_provenance(out)
    assert prov["source_format"] == "lammps" and prov["units"]["source_units"] == "lj"
    assert prov["source"]["contact_columns"]["fn"] == "c_force[1]"
    assert [f["role"] for f in prov["files"]] == ["atoms", "contacts"]
    assert prov["averaging"]["frames"] == 1 and prov["box"]["rule"] == "walls"


def test_default_scaling_mean_diameter_and_mean_normal_force(tmp_path):
    out = tmp_path / "run.h5"
    import_lammps(SAMPLE / "atoms.dump.gz", SAMPLE / "contacts.dump", out,
                  options=ImportOptions(wall_types=(2,)))
    atoms, contacts = _plain_frames()
    first = atoms[0]
    d = [2 * r for r, t in zip(first["radius"], first["type"]) if t == 1]
    fns = [abs(f) for f in contacts[0]["c_force[1]"] if f != 0]
    prov = read_provenance(out)
    assert prov["units"]["length_scale"] == pytest.approx(np.mean(d), rel=1e-15)
    assert prov["units"]["force_scale"] == pytest.approx(np.mean(fns), rel=1e-15)
    snap = read_snapshot(out, 0)
    assert np.mean(2 * snap.radii) == pytest.approx(1.0, rel=1e-14)
    fn = snap.contact_normal_force
    assert np.mean(np.abs(fn[fn != 0])) == pytest.approx(1.0, rel=1e-14)


def test_averaging_over_frames_is_the_mean_of_the_frames(tmp_path):
    out = tmp_path / "run.h5"
    import_lammps(SAMPLE / "atoms.dump.gz", SAMPLE / "contacts.dump", out,
                  options=ImportOptions(wall_types=(2,), average=2, **UNIT))
    atoms, contacts = _plain_frames()
    sums = [ic.plain_disk_sums(a, c)[1] for a, c in zip(atoms, contacts)]
    run = read_run(out)
    assert len(run.snapshots) == 1
    snap = run.snapshots[0]
    assert snap.step == 20 and snap.exposure_steps == 20
    assert np.allclose(snap.force, (sums[0] + sums[1]) / 2, rtol=1e-15, atol=0)
    assert np.array_equal(snap.force_instant, sums[1])
    assert read_provenance(out)["averaging"]["frames"] == 2


def test_cli_import_then_analyze_and_measures(tmp_path):
    out = tmp_path / "run.h5"
    code, stdout, stderr = ic.run_cli(
        "import", "lammps", "--atoms", SAMPLE / "atoms.dump.gz", "--contacts",
        SAMPLE / "contacts.dump", "--wall-types", "2", "--out", out)
    assert code == 0, stderr
    assert "2 snapshot(s) of N=16 disks" in stdout
    code, stdout, stderr = ic.run_cli("analyze", out, "--out", tmp_path / "res", "--no-plots",
                                      "--thresholds", "0:2:0.5")
    assert code == 0, stderr
    with open(tmp_path / "res" / "betti.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2 * 5 and {r["kind"] for r in rows} == {"simulation"}
    run = read_run(out)
    snap = run.snapshots[-1]
    measures = snapshot_measures(snap, friction=friction_of(run.config),
                                 thresholds=np.array([0.0, 0.5, 1.0]))
    coord = snapshot_coordination(snap, friction="static")
    assert measures["z"] == pytest.approx(coord.z)
    # analyze's B0 at threshold 0.5 is the image's, as betti_curve computes it here
    curve = betti_curve(snapshot_image(snap).image, np.array([0.5]), min_hole_area=5)
    got = [r for r in rows if r["snapshot"] == "1" and float(r["threshold"]) == 0.5][0]
    assert int(got["b0"]) == int(curve.b0[0])
    assert json.loads(run.attrs["provenance"])["command"].startswith("forcetopo import lammps")


@needs_lmp
def test_lammps_run_at_test_time_matches_its_dumps(tmp_path):
    with np.load(DATA / "import_state.npz", allow_pickle=False) as z:
        state = {k: z[k] for k in z.files}
    paths = ic.lammps_run(tmp_path / "lmp", state, kt=0.8 * ic.KN, steps=100, every=50,
                          wall_speed=1e-3)
    gz = tmp_path / "atoms.dump.gz"
    with open(paths["atoms"], "rb") as src, gzip.open(gz, "wb") as dst:
        shutil.copyfileobj(src, dst)
    out = tmp_path / "run.h5"
    import_lammps(gz, paths["contacts"], out, options=ImportOptions(wall_types=(2,), **UNIT))
    _check_against_dump(out, ic.read_dump_plain(paths["atoms"]),
                        ic.read_dump_plain(paths["contacts"]))


#: Largest differences allowed between LAMMPS (velocity Verlet, lever arm r) and forcetopo's
#: Engine (Gear predictor-corrector, lever arm r - x/2) after 1000 steps from the same state
#: (docs/import.md, "Round trip"; measured: Z equal, 0.17 % in the sums, equal curves):
#: coordination Z, the per-disk sum of |F_n| (relative, over all disks) and the Betti curves
#: B0/N, B1/N on F/<F> = 0, 0.1, ..., 3 (0.02 is one component or hole in 64 disks).
ROUND_TRIP_TOLERANCE = {"z": 0.05, "force": 0.01, "b0_per_n": 0.02, "b1_per_n": 0.02}


def round_trip(tmp_path, steps):
    from forcetopo.simulate import Engine

    with np.load(DATA / "import_state.npz", allow_pickle=False) as z:
        state = {k: z[k] for k in z.files}
    kt = 0.8 * ic.KN
    paths = ic.lammps_run(tmp_path / "lmp", state, kt=kt, steps=steps, every=steps)
    out = tmp_path / "run.h5"
    import_lammps(paths["atoms"], paths["contacts"], out,
                  options=ImportOptions(wall_types=(2,), **UNIT))
    imported = read_snapshot(out, -1)
    engine = Engine(state["positions"], state["radii"], velocities=state["velocities"],
                    angular_velocities=state["angular_velocities"], kn=ic.KN, kt=kt,
                    e_n=ic.E_N, mu=ic.MU, dt=ic.DT, walls=state["walls"], wall_speed=0.0)
    engine.run(steps)
    pairs, fn, ft = engine.contacts()
    ours = imported.__class__(
        rho=engine.packing_fraction(), step=steps, time=steps * ic.DT,
        positions=engine.positions, radii=engine.radii, velocities=engine.velocities,
        angular_velocities=engine.angular_velocities, force=engine.instant_force(),
        force_instant=engine.instant_force(), contacts=pairs, contact_normal_force=fn,
        contact_tangential_force=ft, wall_positions=engine.wall_positions)
    return imported, ours


def _compare(imported, ours):
    thresholds = np.round(np.arange(0, 3.0001, 0.1), 10)
    z_l = snapshot_coordination(imported, friction="static").z
    z_f = snapshot_coordination(ours, friction="static").z
    rel_force = np.linalg.norm(imported.force - ours.force) / np.linalg.norm(ours.force)
    curves = [betti_curve(snapshot_image(s).image, thresholds, min_hole_area=5)
              for s in (imported, ours)]
    n = imported.n
    return {"z": abs(z_l - z_f), "force": rel_force,
            "b0_per_n": float(np.max(np.abs(curves[0].b0 - curves[1].b0)) / n),
            "b1_per_n": float(np.max(np.abs(curves[0].b1 - curves[1].b1)) / n)}


@needs_lmp
def test_round_trip_forcetopo_state_through_lammps(tmp_path):
    imported, ours = round_trip(tmp_path, 1000)
    assert np.array_equal(imported.radii, ours.radii)
    assert np.array_equal(imported.wall_positions, ours.wall_positions)
    diffs = _compare(imported, ours)
    for key, limit in ROUND_TRIP_TOLERANCE.items():
        assert diffs[key] <= limit, (key, diffs)
    # the two integrators do differ: the check is not comparing a run with itself
    assert not np.array_equal(imported.positions, ours.positions)


def test_one_file_per_frame_read_in_order(tmp_path):
    """dump ... atoms.*.dump writes a file per frame: given in order, they are one stream."""
    atoms = gzip.decompress((SAMPLE / "atoms.dump.gz").read_bytes()).decode().splitlines()
    contacts = (SAMPLE / "contacts.dump").read_text().splitlines()
    cut_a = [k for k, ln in enumerate(atoms) if ln == "ITEM: TIME"][1]
    cut_c = [k for k, ln in enumerate(contacts) if ln == "ITEM: TIMESTEP"][1]
    files = []
    for name, lines, cut in (("atoms", atoms, cut_a), ("contacts", contacts, cut_c)):
        for k, part in enumerate((lines[:cut], lines[cut:])):
            path = tmp_path / f"{name}.{k}.dump"
            path.write_text("\n".join(part) + "\n")
            files.append(path)
    out = tmp_path / "run.h5"
    result = import_lammps(files[:2], files[2:], out, options=ImportOptions(wall_types=(2,)))
    whole = import_lammps(SAMPLE / "atoms.dump.gz", SAMPLE / "contacts.dump",
                          tmp_path / "whole.h5", options=ImportOptions(wall_types=(2,)))
    assert result.snapshots == whole.snapshots == 2
    for a, b in zip(read_run(out).snapshots, read_run(tmp_path / "whole.h5").snapshots):
        assert np.array_equal(a.force, b.force) and np.array_equal(a.contacts, b.contacts)
    assert [f["path"] for f in read_provenance(out)["files"]] == [str(f) for f in files]


def test_wall_ids_select_the_same_walls_as_wall_types(tmp_path):
    by_type = tmp_path / "t.h5"
    by_ids = tmp_path / "i.h5"
    import_lammps(SAMPLE / "atoms.dump.gz", SAMPLE / "contacts.dump", by_type,
                  options=ImportOptions(wall_types=(2,)))
    code, _, stderr = ic.run_cli("import", "lammps", "--atoms", SAMPLE / "atoms.dump.gz",
                                 "--contacts", SAMPLE / "contacts.dump", "--wall-ids", "17-52",
                                 "--out", by_ids)
    assert code == 0, stderr
    for a, b in zip(read_run(by_type).snapshots, read_run(by_ids).snapshots):
        assert np.array_equal(a.contacts, b.contacts) and np.array_equal(a.force, b.force)
        assert np.array_equal(a.wall_positions, b.wall_positions)
    assert read_provenance(by_ids)["walls"]["ids"] == [[17, 52]]
