"""forcetopo import lammps on a run as LAMMPS's own granular examples write it (skipped
without ``lmp``): a pile settled under gravity between ``fix wall/gran`` walls with an open
top, contact columns named by computes that no preset knows (``c_pf[1]`` is the distance),
read with ``--lammps-log``; checked against the dumped numbers read with plain Python."""

from __future__ import annotations

import math

import numpy as np
import pytest

import import_cases as ic
from forcetopo.errors import FormatError
from forcetopo.importers import ImportOptions, import_lammps, parse_columns
from forcetopo.io import read_provenance, read_run

needs_lmp = pytest.mark.skipif(ic.lmp_binary() is None, reason="LAMMPS (lmp) not installed")

WIDTH = 12.0
MU = 0.5
#: A pile of 180 disks (diameters 0.8-1.0) dropped from a lattice, settled under gravity
#: between two x walls and on a y wall, open at the top: in.pour.2d's walls and pair style.
SCRIPT = ic.pour_box(WIDTH, 30, MU) + f"""\
lattice sq 1.1 origin 0.5 0.5 0
region fill block 0 11 0 14 -0.5 0.5 units box
create_atoms 1 region fill
variable d atom 0.8+0.2*random(0,1,4767)
set type 1 diameter v_d
fix 1 all nve/sphere
fix 2 all gravity 1.0 spherical 0.0 -180.0
fix xw all wall/gran hooke/history 2000.0 NULL 50.0 NULL {MU} 1 xplane 0 {WIDTH:g} contacts
fix yw all wall/gran hooke/history 2000.0 NULL 50.0 NULL {MU} 1 yplane 0 NULL &
    contacts   # a continued line
fix 3 all enforce2d
compute z all contact/atom
""" + ic.wall_gran_dumps(2000, " c_z") + "run 6000\n"


@pytest.fixture(scope="module")
def pile(tmp_path_factory):
    return ic.run_lammps_script(tmp_path_factory, "pile", SCRIPT)


@needs_lmp
def test_walls_and_columns_from_the_log(pile, tmp_path):
    out = tmp_path / "run.h5"
    result = import_lammps(pile / "atoms.dump", pile / "contacts.dump", out,
                           options=ImportOptions(length_scale=1.0, force_scale=1.0, mu=MU),
                           script=pile / "log.lammps")
    # the only warning: the open top's box line is the pile's edge
    assert result.warnings == [w for w in result.warnings if "top side has no wall" in w]
    assert len(result.warnings) == 1
    prov = read_provenance(out)
    assert prov["source"]["contact_columns"] == {"id1": "c_pl[1]", "id2": "c_pl[2]",
                                                 "dist": "c_pf[1]", "fn": "c_pf[2]",
                                                 "ft": "c_pf[3]"}
    assert prov["box"]["sides"] == {"left": "planes", "right": "planes", "bottom": "planes",
                                    "top": "particles"}
    atoms, contacts = ic.read_dump_plain(pile / "atoms.dump"), \
        ic.read_dump_plain(pile / "contacts.dump")
    run = read_run(out)
    assert len(run.snapshots) == len(atoms) == 4
    for snap, fa, fc in zip(run.snapshots, atoms, contacts):
        force, count, walls = ic.plain_wall_sums(fa, fc)
        np.testing.assert_allclose(snap.force_instant, force, rtol=1e-13, atol=0)
        rows = np.bincount(snap.contacts[:, 0], minlength=snap.n) + np.bincount(
            snap.contacts[:, 1][snap.contacts[:, 1] >= 0], minlength=snap.n)
        assert np.array_equal(rows, count)
        # LAMMPS's own particle-particle count per atom (compute contact/atom)
        z = np.array([c for _, c in sorted(zip(fa["id"], fa["c_z"]))])
        assert np.array_equal(count - walls, z)
        # the box: the planes x = 0, WIDTH and y = 0, and the pile's top edge
        top = max(y + r for y, r in zip(fa["y"], fa["radius"]))
        inner = snap.wall_positions + np.array([0.5, -0.5, 0.5, -0.5])
        np.testing.assert_allclose(inner, [0.0, WIDTH, 0.0, top], rtol=0, atol=1e-12)
        area = WIDTH * top
        assert snap.rho == pytest.approx(sum(math.pi * r * r for r in fa["radius"]) / area,
                                         rel=1e-12)
    # the settled pile is held by the walls: every bottom-row disk has a wall contact
    last = run.snapshots[-1]
    assert np.count_nonzero(last.contacts[:, 1] == -3) >= 8
    assert np.all(last.contact_normal_force[last.contacts[:, 1] < 0] > 0)


@needs_lmp
def test_the_same_walls_from_the_walls_option(pile, tmp_path):
    a, b = tmp_path / "log.h5", tmp_path / "walls.h5"
    opts = ImportOptions(mu=MU)
    import_lammps(pile / "atoms.dump", pile / "contacts.dump", a, options=opts,
                  script=pile / "log.lammps")
    code, _, stderr = ic.run_cli(
        "import", "lammps", "--atoms", pile / "atoms.dump", "--contacts",
        pile / "contacts.dump", "--columns", "id1=c_pl[1],id2=c_pl[2],fn=c_pf[2],ft=c_pf[3]",
        "--walls", f"xw xplane 0 {WIDTH:g}, yw yplane 0 NULL", "--mu", str(MU), "--out", b)
    assert code == 0, stderr
    for s, t in zip(read_run(a).snapshots, read_run(b).snapshots):
        assert np.array_equal(s.contacts, t.contacts) and np.array_equal(s.force, t.force)
        assert np.array_equal(s.wall_positions, t.wall_positions)


@needs_lmp
def test_missing_walls_and_swapped_forces_are_reported(pile, tmp_path):
    cols = parse_columns("id1=c_pl[1],id2=c_pl[2],fn=c_pf[2],ft=c_pf[3]")
    result = import_lammps(pile / "atoms.dump", pile / "contacts.dump", tmp_path / "a.h5",
                           options=ImportOptions(mu=MU), columns=cols)
    sides = {w.split(" box side")[0].rsplit(" ", 1)[1] for w in result.warnings
             if "with no wall contact there" in w}
    assert sides == {"left", "right", "bottom"}  # the pile rests on walls it does not see
    assert not [w for w in result.warnings if "|ft| > mu |fn|" in w]
    swapped = parse_columns("id1=c_pl[1],id2=c_pl[2],fn=c_pf[3],ft=c_pf[2]")
    result = import_lammps(pile / "atoms.dump", pile / "contacts.dump", tmp_path / "b.h5",
                           options=ImportOptions(mu=MU), columns=swapped,
                           script=pile / "log.lammps")
    assert [w for w in result.warnings if "are the fn and ft columns swapped" in w]


@needs_lmp
def test_unknown_compute_names_hint_from_the_header(pile, tmp_path):
    with pytest.raises(FormatError) as info:
        import_lammps(pile / "atoms.dump", pile / "contacts.dump", tmp_path / "r.h5")
    msg = str(info.value)
    assert msg.startswith(f"{pile / 'contacts.dump'}: line 9: cannot tell")
    assert "--lammps-log" in msg and "c_pf[1] c_pf[2] c_pf[3]" in msg
    assert "ids?: c_pl[1], c_pl[2])" in msg and "fn=c_pf[1]" not in msg
    # the distance taken for the force (the old fixed hint) is caught by the dist check
    # only with the log; the log maps it right
    cols = parse_columns("id1=c_pl[1],id2=c_pl[2],fn=c_pf[2],dist=c_pf[3]")
    with pytest.raises(FormatError, match="the contact's dist column says"):
        import_lammps(pile / "atoms.dump", pile / "contacts.dump", tmp_path / "r.h5",
                      columns=cols)
    assert not (tmp_path / "r.h5").exists()
