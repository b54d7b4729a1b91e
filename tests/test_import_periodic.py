"""Periodic LAMMPS boxes (``boundary p p``): imported as periodic, the cell from the file,
contacts across the boundary by the nearest images, and the rest of the pipeline on them."""

import csv
import math
import subprocess

import numpy as np
import pytest
from import_cases import lmp_binary, run_cli

from forcetopo.errors import FormatError, InputError
from forcetopo.importers import ImportOptions, import_lammps
from forcetopo.io import read_provenance, read_run, read_run_attrs

BOX = (0.0, 10.0, 0.0, 8.0)
# id, x, y, r: 1-2 touch across x = 0 / 10 (distance 0.8 between nearest images), 3-4 across
# y = 0 / 8 (0.9), 5-6 in the middle (0.95); disk 2's x is outside the cell (LAMMPS wraps
# atoms only when it re-neighbours), and disk 7 touches nobody
ATOMS = [(1, 0.4, 4.0, 0.5), (2, -0.4, 4.0, 0.5), (3, 5.0, 7.6, 0.5),
         (4, 5.0, 0.5, 0.5), (5, 3.0, 2.0, 0.5), (6, 3.95, 2.0, 0.5), (7, 7.0, 5.0, 0.5)]
# id1, id2, fn (signed, positive repulsive), ft
CONTACTS = [(1, 2, 2.0, 0.1), (3, 4, 1.0, 0.0), (5, 6, 3.0, 0.2)]
#: The contacts a walled box of the same disks can have (none through the seams).
WALLED_CONTACTS = CONTACTS[2:]


def write_dumps(tmp_path, *, flags="pp pp pp", steps=(0, 100), vector=False, ATOMS=ATOMS,
                CONTACTS=CONTACTS):
    """Atoms and contacts dumps of :data:`ATOMS` and :data:`CONTACTS` (or those given), one
    frame per step."""
    atoms, contacts = [], []
    x0, x1, y0, y1 = BOX
    pos = {i: (x, y) for i, x, y, _ in ATOMS}
    for step in steps:
        atoms += ["ITEM: TIMESTEP", str(step), "ITEM: NUMBER OF ATOMS", str(len(ATOMS)),
                  f"ITEM: BOX BOUNDS {flags}", f"{x0} {x1}", f"{y0} {y1}", "-0.5 0.5",
                  "ITEM: ATOMS id type x y z radius"]
        atoms += [f"{i} 1 {x!r} {y!r} 0 {r!r}" for i, x, y, r in ATOMS]
        contacts += ["ITEM: TIMESTEP", str(step), "ITEM: NUMBER OF ENTRIES",
                     str(len(CONTACTS)), f"ITEM: BOX BOUNDS {flags}", f"{x0} {x1}",
                     f"{y0} {y1}", "-0.5 0.5"]
        if vector:  # LIGGGHTS: the normal-force vector on id1, along the nearest images
            contacts.append("ITEM: ENTRIES c_gran[1] c_gran[2] c_gran[3] c_gran[4] c_gran[5] "
                            "c_gran[6] c_gran[7] c_gran[8] c_gran[9]")
            for i, j, fn, ft in CONTACTS:
                d = np.subtract(pos[i], pos[j])
                d -= np.array([x1 - x0, y1 - y0]) * np.round(d / [x1 - x0, y1 - y0])
                u = d / np.hypot(*d) * fn
                contacts.append(f"{i} {j} 0 {float(u[0])!r} {float(u[1])!r} 0 {ft!r} 0 0")
        else:
            contacts.append("ITEM: ENTRIES c_pair[1] c_pair[2] c_force[1] c_force[2]")
            contacts += [f"{i} {j} {fn!r} {ft!r}" for i, j, fn, ft in CONTACTS]
    a, c = tmp_path / "atoms.dump", tmp_path / "contacts.dump"
    a.write_text("\n".join(atoms) + "\n")
    c.write_text("\n".join(contacts) + "\n")
    return a, c


@pytest.mark.parametrize("vector", [False, True])
def test_periodic_round_trip(tmp_path, vector):
    a, c = write_dumps(tmp_path, vector=vector)
    out = tmp_path / "run.h5"
    result = import_lammps(a, c, out)
    assert result.snapshots == 2 and result.warnings == []
    run = read_run(out)
    ids = [i for i, *_ in ATOMS]
    for snap in run.snapshots:
        assert snap.periodic == (True, True)
        assert snap.box.tolist() == list(BOX)  # mean diameter 1: lengths unchanged
        assert np.isnan(snap.wall_positions).all()
        # every centre wrapped into the cell, at the same place modulo the period
        assert np.all((snap.positions >= [0, 0]) & (snap.positions < [10, 8]))
        for k, (_, x, y, _) in enumerate(ATOMS):
            assert snap.positions[k, 0] == pytest.approx(x % 10.0)
            assert snap.positions[k, 1] == pytest.approx(y % 8.0)
        assert snap.rho == pytest.approx(len(ATOMS) * math.pi * 0.25 / 80.0)
        pairs = {tuple(ids[v] for v in row) for row in snap.contacts.tolist()}
        assert pairs == {(i, j) for i, j, *_ in CONTACTS}
        scale = np.mean([fn for *_, fn, _ in CONTACTS])  # the force unit
        # positive normal forces: the vector's sign is read along the nearest images
        assert np.allclose(np.sort(snap.contact_normal_force) * scale, [1.0, 2.0, 3.0])
        expected = np.zeros(len(ATOMS))
        for i, j, fn, _ in CONTACTS:
            expected[ids.index(i)] += fn
            expected[ids.index(j)] += fn
        assert np.allclose(snap.force * scale, expected)
    config, attrs = read_run_attrs(out)
    assert attrs["walls"] == "periodic" and attrs["format_version"] == "1.3"
    prov = read_provenance(out)
    assert prov["box"]["periodic"] == [True, True] and prov["box"]["rule"] == "file"


def test_walled_dump_unchanged(tmp_path):
    """``f f`` boundaries: the walled import as before (box from the file, walls at it)."""
    a, c = write_dumps(tmp_path, flags="ff ff pp", CONTACTS=WALLED_CONTACTS)
    out = tmp_path / "run.h5"
    import_lammps(a, c, out)
    snap = read_run(out).snapshots[0]
    assert snap.periodic == (False, False) and np.isnan(snap.box).all()
    assert snap.wall_positions.tolist() == [-0.5, 10.5, -0.5, 8.5]
    assert read_run_attrs(out)[1]["walls"] == "box"


def test_periodic_in_one_direction_warns(tmp_path):
    a, c = write_dumps(tmp_path, flags="pp fm pp", CONTACTS=WALLED_CONTACTS)
    result = import_lammps(a, c, tmp_path / "run.h5")
    assert sum("periodic in x only" in w for w in result.warnings) == 1
    assert read_run(tmp_path / "run.h5").snapshots[0].periodic == (False, False)


def test_periodic_box_refuses_another_box(tmp_path):
    a, c = write_dumps(tmp_path)
    out = tmp_path / "run.h5"
    with pytest.raises(InputError, match="periodic .*leave out --box"):
        import_lammps(a, c, out, options=ImportOptions(box="particles"))
    assert not out.exists()
    import_lammps(a, c, out, options=ImportOptions(box="file"))
    assert read_run(out).snapshots[0].periodic == (True, True)


def test_periodicity_must_not_change(tmp_path):
    a, c = write_dumps(tmp_path, steps=(0,))
    (tmp_path / "walled").mkdir()
    a2, c2 = write_dumps(tmp_path / "walled", flags="ff ff pp", steps=(100,),
                         CONTACTS=WALLED_CONTACTS)
    with pytest.raises(FormatError, match="periodicity"):
        import_lammps([a, a2], [c, c2], tmp_path / "run.h5")


def test_tilted_periodic_box_refused(tmp_path):
    a, c = write_dumps(tmp_path, flags="xy xz yz pp pp pp")
    text = a.read_text().replace("0.0 10.0\n", "0.0 10.0 0.5\n")
    a.write_text(text)
    with pytest.raises(FormatError, match="triclinic"):
        import_lammps(a, c, tmp_path / "run.h5")


#: 100 disks (diameters 0.8-1.2) inserted at random in a periodic 14 x 14 box and squeezed
#: to 9.5 x 9.5 (rho about 0.87) by fix deform, with the dumps of docs/import.md.
LAMMPS_PERIODIC = """\
units lj
dimension 2
atom_style sphere
boundary p p p
comm_modify vel yes
region box block 0 14 0 14 -0.5 0.5
create_box 1 box
create_atoms 1 random 100 4242 NULL
variable d atom 0.8+0.4*random(0,1,77)
set type 1 diameter 1.0
set group all diameter v_d
set type 1 density 1.0
pair_style gran/hooke 2000 NULL 50 NULL 0.5 0
pair_coeff * *
neighbor 0.3 bin
fix move all nve/sphere
fix flat all enforce2d
fix squeeze all deform 1 x final 2.25 11.75 y final 2.25 11.75 remap x
timestep 0.0005
compute pair all property/local patom1 patom2
compute force all pair/local force p4
dump atoms all custom 2000 atoms.dump id type x y z radius vx vy omegaz
dump_modify atoms format float %.17g
dump contacts all local 2000 contacts.dump c_pair[1] c_pair[2] c_force[1] c_force[2]
dump_modify contacts format float %.17g
run 8000
"""


def test_analyze_a_ring_around_the_box(tmp_path):
    """``forcetopo import`` then ``forcetopo analyze``: ten touching disks around the box in x
    (the last pair through the seam) are one component and one torus loop, no hole."""
    ring = [(k + 1, k + 0.5, 4.0, 0.5) for k in range(10)]
    bonds = [(k + 1, (k + 1) % 10 + 1, 1.0, 0.0) for k in range(10)]
    a, c = write_dumps(tmp_path, steps=(0,), ATOMS=ring, CONTACTS=bonds)
    code, out, err = run_cli("import", "lammps", "--atoms", a, "--contacts", c, "--out",
                             tmp_path / "run.h5")
    assert code == 0, err
    code, out, err = run_cli("analyze", tmp_path / "run.h5", "--out", tmp_path / "res",
                             "--thresholds", "0,0.5,1.5")
    assert code == 0, err
    with open(tmp_path / "res" / "betti.csv") as f:
        rows = list(csv.DictReader(f))
    assert [(r["b0"], r["b1"], r["b1_raw"], r["b1_wrap"]) for r in rows] == \
        [("1", "0", "0", "1")] * 2 + [("0", "0", "0", "0")]


@pytest.mark.skipif(lmp_binary() is None, reason="LAMMPS (lmp) is not installed")
def test_real_lammps_periodic_dump(tmp_path):
    """LAMMPS's own periodic box: every dumped contact joins two disks whose nearest images
    touch, and some of them touch only across the boundary."""
    (tmp_path / "in.periodic").write_text(LAMMPS_PERIODIC)
    subprocess.run([lmp_binary(), "-in", "in.periodic", "-log", "log.periodic", "-screen",
                    "none"], cwd=tmp_path, check=True, timeout=300, stdout=subprocess.DEVNULL)
    out = tmp_path / "run.h5"
    import_lammps(tmp_path / "atoms.dump", tmp_path / "contacts.dump", out)
    run = read_run(out)
    across = total = 0
    for snap in run.snapshots[1:]:  # (the first frame is the random insertion)
        assert snap.periodic == (True, True)
        length = snap.box[1::2] - snap.box[::2]
        inner = snap.contacts[:, 1] >= 0
        i, j = snap.contacts[inner].T
        d = snap.positions[i] - snap.positions[j]
        direct = np.hypot(*d.T)
        d -= length * np.round(d / length)
        gap = np.hypot(*d.T) - snap.radii[i] - snap.radii[j]
        assert np.all(gap <= 1e-9)
        across += int(np.sum(direct > snap.radii[i] + snap.radii[j] + 1e-9))
        total += int(inner.sum())
    assert total > 100 and across > 0


def test_simulate_stays_walled(tmp_path):
    """``forcetopo simulate --init`` refuses a periodic snapshot (its engine is walled)."""
    from forcetopo.simulate.initial import load_initial

    a, c = write_dumps(tmp_path)
    import_lammps(a, c, tmp_path / "run.h5")
    with pytest.raises(InputError, match="periodic box; forcetopo simulate runs walled"):
        load_initial(f"{tmp_path / 'run.h5'}:0")
    a, c = write_dumps(tmp_path, flags="ff ff pp", CONTACTS=WALLED_CONTACTS)
    import_lammps(a, c, tmp_path / "walled.h5")
    assert load_initial(str(tmp_path / "walled.h5")).positions.shape == (len(ATOMS), 2)


def test_render_refuses_a_periodic_snapshot(tmp_path):
    from forcetopo.photo.render.from_snapshot import snapshot_scene

    a, c = write_dumps(tmp_path)
    import_lammps(a, c, tmp_path / "run.h5")
    with pytest.raises(InputError, match="periodic box"):
        snapshot_scene(read_run(tmp_path / "run.h5").snapshots[0], force_unit=1.0)
