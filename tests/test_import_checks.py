"""Checks that catch a wrong mapping of a LAMMPS run (docs/import.md, "Checks"): unknown
wall types, contacts between disks far apart, repeated pairs and self-contacts, fn and ft
swapped; plain numbers in messages; dump files in timestep order; empty files blamed on
themselves. Built on the committed sample, edited row by row."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

import import_cases as ic
from forcetopo.errors import FormatError, InputError
from forcetopo.importers import ImportOptions, import_lammps, parse_columns
from forcetopo.io import read_provenance, read_run

SAMPLE = Path(__file__).with_name("data") / "lammps"
WALLS = ImportOptions(wall_types=(2,))


@pytest.fixture
def dumps(tmp_path):
    return ic.sample_dumps(tmp_path)


def _rows(lines, item):
    """Line indices of the data rows of frame 0 after ``ITEM: item``."""
    start = [k for k, ln in enumerate(lines) if ln.startswith(item)][0] + 1
    end = next(k for k in range(start, len(lines)) if lines[k].startswith("ITEM:"))
    return list(range(start, end))


def _fails(tmp_path, pa, pc, match, error=FormatError, options=WALLS, **kw):
    out = tmp_path / "run.h5"
    out.write_bytes(b"previous")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no NumPy RuntimeWarning leaks
        with pytest.raises(error, match=match) as info:
            import_lammps(pa, pc, out, options=options, **kw)
    msg = str(info.value)
    assert "\n" not in msg and "np.float64" not in msg and "b'" not in msg
    assert out.read_bytes() == b"previous"
    return msg


def test_unknown_wall_type_names_the_types_present(tmp_path, dumps):
    pa, pc = dumps[2]()
    msg = _fails(tmp_path, pa, pc, r"wall type 7 is not a particle type of the file \(types "
                                   r"present: 1, 2\)", error=InputError,
                 options=ImportOptions(wall_types=(7,)))
    assert msg.startswith(f"{pa}: line 1:")
    _fails(tmp_path, pa, pc, r"no particle has a wall id 900-950 \(ids present: 1 to 52\)",
           error=InputError, options=ImportOptions(wall_ids=((900, 950),)))


def test_contact_between_disks_far_apart_is_refused(tmp_path, dumps):
    atoms, contacts, write = dumps
    arow = _rows(atoms, "ITEM: ATOMS")
    names = atoms[arow[0] - 1].split()[2:]
    table = {int(float(atoms[k].split()[0])): [float(v) for v in atoms[k].split()]
             for k in arow}
    x, y, r = names.index("x"), names.index("y"), names.index("radius")
    crow = _rows(contacts, "ITEM: ENTRIES")
    k = next(k for k in crow if float(contacts[k].split()[2]) != 0)
    i = int(contacts[k].split()[0])
    # the bulk particle farthest from i takes the place of its partner
    far = max((j for j in table if table[j][1] == 1 and j != i),
              key=lambda j: math.hypot(table[j][x] - table[i][x], table[j][y] - table[i][y]))
    parts = contacts[k].split()
    parts[1] = str(far)
    c = list(contacts)
    c[k] = " ".join(parts)
    pa, pc = write(c=c)
    d = math.hypot(table[far][x] - table[i][x], table[far][y] - table[i][y])
    msg = _fails(tmp_path, pa, pc, rf"{pc}: line {k + 1}: particles {i} and {far} are listed "
                                   r"as a contact")
    mean_d = np.mean([2 * v[r] for v in table.values() if v[1] == 1])
    assert f"{d / mean_d:.4g} mean diameters apart" in msg


def test_repeated_pairs_and_self_contacts(tmp_path, dumps):
    _, contacts, write = dumps
    crow = _rows(contacts, "ITEM: ENTRIES")
    k = next(k for k in crow if float(contacts[k].split()[2]) != 0)
    i, j, fn, ft = contacts[k].split()
    # the same pair again, the other way round, with the same force: kept once, reported
    c = list(contacts)
    c.insert(crow[-1] + 1, f"{j} {i} {fn} {ft}")
    count = contacts.index("ITEM: NUMBER OF ENTRIES") + 1
    assert contacts[count] == str(len(crow))
    c[count] = str(len(crow) + 1)
    pa, pc = write(c=c)
    out = tmp_path / "run.h5"
    result = import_lammps(pa, pc, out, options=WALLS)
    assert result.warnings[0].startswith("1 contact row(s) repeat a pair")
    whole = tmp_path / "whole.h5"
    import_lammps(SAMPLE / "atoms.dump.gz", SAMPLE / "contacts.dump", whole, options=WALLS)
    for s, t in zip(read_run(out).snapshots, read_run(whole).snapshots):
        assert np.array_equal(s.force, t.force) and np.array_equal(s.contacts, t.contacts)
    # with another force: refused, both lines named
    c[crow[-1] + 1] = f"{j} {i} {float(fn) * 2!r} {ft}"
    pa, pc = write(c=c)
    _fails(tmp_path, pa, pc, rf"{pc}: line {crow[-1] + 2}: the pair {j}, {i} is listed again "
                             rf"with another force .* at line {k + 1}\)")
    # a particle in contact with itself
    c = list(contacts)
    c[k] = f"{i} {i} {fn} {ft}"
    pa, pc = write(c=c)
    _fails(tmp_path, pa, pc, rf"{pc}: line {k + 1}: a contact of particle {i} with itself")


def test_swapped_normal_and_tangential_forces_are_reported(tmp_path, dumps):
    pa, pc = dumps[2]()
    right = import_lammps(pa, pc, tmp_path / "a.h5", options=ImportOptions(wall_types=(2,),
                                                                         mu=ic.MU))
    assert not right.warnings
    swapped = parse_columns("id1=c_pair[1],id2=c_pair[2],fn=c_force[2],ft=c_force[1]")
    result = import_lammps(pa, pc, tmp_path / "b.h5", options=WALLS, columns=swapped)
    (w,) = [w for w in result.warnings if "|ft| > mu |fn|" in w]
    # an independent count of the rows over the line, from the dumped numbers
    plain = ic.read_dump_plain(pc)
    bulk = {int(i) for f in ic.read_dump_plain(pa) for i, t in zip(f["id"], f["type"])
            if t == 1}
    over = rows = 0
    for f in plain:
        for i, j, fn, ft in zip(f["c_pair[1]"], f["c_pair[2]"], f["c_force[1]"],
                                f["c_force[2]"]):
            if (fn == 0 and ft == 0) or not ({int(i), int(j)} & bulk) or ft == 0:
                continue
            rows += 1
            over += abs(fn) > abs(ft)
    assert f"on {over} of {rows} contact rows" in w


def test_huge_and_fractional_ids_in_plain_numbers(tmp_path, dumps):
    _, contacts, write = dumps
    k = _rows(contacts, "ITEM: ENTRIES")[2]
    c = list(contacts)
    parts = c[k].split()
    parts[0] = str(2**63)
    c[k] = " ".join(parts)
    pa, pc = write(c=c)
    _fails(tmp_path, pa, pc, rf"{pc}: line {k + 1}: id 9.223372036854776e\+18 is beyond 2\*\*53")
    parts[0] = "1.5"
    c[k] = " ".join(parts)
    pa, pc = write(c=c)
    _fails(tmp_path, pa, pc, rf"{pc}: line {k + 1}: id 1.5 is not a whole number")
    a = ["ITEM: TIMESTEP", "x7"] + dumps[0][6:]
    pa, pc = write(a=a)
    _fails(tmp_path, pa, pc, rf"{pa}: line 2: expected a timestep, got 'x7'")


def test_dump_files_are_read_in_timestep_order(tmp_path, dumps):
    atoms, contacts, write = dumps
    second_a = [k for k, ln in enumerate(atoms) if ln == "ITEM: TIME"][1]
    second_c = [k for k, ln in enumerate(contacts) if ln == "ITEM: TIMESTEP"][1]
    # LAMMPS names: dump.STEP; step 20 renamed 100 so that text order is wrong
    a1 = [("100" if ln == "20" and atoms[n - 1] == "ITEM: TIMESTEP" else ln)
          for n, ln in enumerate(atoms[second_a:], second_a)]
    c1 = [("100" if ln == "20" and contacts[n - 1] == "ITEM: TIMESTEP" else ln)
          for n, ln in enumerate(contacts[second_c:], second_c)]
    for name, a, c in (("0", atoms[:second_a], contacts[:second_c]), ("100", a1, c1)):
        (tmp_path / f"atoms.{name}").write_text("\n".join(a) + "\n")
        (tmp_path / f"contacts.{name}").write_text("\n".join(c) + "\n")
    out = tmp_path / "run.h5"
    result = import_lammps([tmp_path / "atoms.100", tmp_path / "atoms.0"],
                           str(tmp_path / "contacts.*"), out, options=WALLS)
    assert result.snapshots == 2
    assert [s.step for s in read_run(out).snapshots] == [0, 100]
    assert result.provenance["source"]["file_order"] == {
        "atoms": "sorted by first timestep", "contacts": "sorted by first timestep"}


def test_empty_file_is_blamed_on_itself(tmp_path, dumps):
    pa, pc = dumps[2]()
    empty = tmp_path / "empty.dump"
    empty.write_bytes(b"")
    _fails(tmp_path, empty, pc, rf"{empty}: line 1: empty file \(0 bytes\), expected a LAMMPS "
                                r"atoms dump")
    _fails(tmp_path, pa, empty, rf"{empty}: line 1: empty file \(0 bytes\), expected a LAMMPS "
                                r"contacts dump")


def test_columns_from_an_input_script(tmp_path, dumps):
    """The committed sample's own input script names its columns (presets not needed)."""
    _, contacts, write = dumps
    c = [ln.replace("c_pair[", "c_pl[").replace("c_force[", "c_pf[") for ln in contacts]
    pa, pc = write(c=c)
    script = (SAMPLE / "in.sample").read_text().replace("compute pair ", "compute pl ") \
        .replace("compute force ", "compute pf ")
    assert "compute pl all property/local patom1 patom2" in script
    (tmp_path / "in.sample").write_text(script)
    out = tmp_path / "run.h5"
    import_lammps(pa, pc, out, options=WALLS, script=tmp_path / "in.sample")
    whole = tmp_path / "whole.h5"
    import_lammps(SAMPLE / "atoms.dump.gz", SAMPLE / "contacts.dump", whole, options=WALLS)
    for s, t in zip(read_run(out).snapshots, read_run(whole).snapshots):
        assert np.array_equal(s.force, t.force) and np.array_equal(s.contacts, t.contacts)


def test_liggghts_columns_from_its_input_script(tmp_path):
    """LIGGGHTS pair/gran/local: the values in LIGGGHTS's own order, whatever the order of
    the keywords; under another compute name than the preset's."""
    lig = SAMPLE.parent / "liggghts"
    c = (lig / "contacts.dump").read_text().replace("c_gran[", "c_cp[")
    (tmp_path / "contacts.dump").write_text(c)
    script = (lig / "in.sample").read_text().replace(
        "compute gran all pair/gran/local id force_normal force_tangential",
        "compute cp all pair/gran/local force_tangential id force_normal")
    (tmp_path / "in.sample").write_text(script)
    opts = ImportOptions(wall_types=(2,))
    out, ref = tmp_path / "run.h5", tmp_path / "ref.h5"
    result = import_lammps(lig / "atoms.dump", tmp_path / "contacts.dump", out, options=opts,
                           script=tmp_path / "in.sample")
    import_lammps(lig / "atoms.dump", lig / "contacts.dump", ref, options=opts)
    cols = result.provenance["source"]["contact_columns"]
    assert cols == {"id1": "c_cp[1]", "id2": "c_cp[2]", "fnx": "c_cp[4]", "fny": "c_cp[5]",
                    "fnz": "c_cp[6]", "ftx": "c_cp[7]", "fty": "c_cp[8]", "ftz": "c_cp[9]"}
    for s, t in zip(read_run(out).snapshots, read_run(ref).snapshots):
        assert np.array_equal(s.force, t.force) and np.array_equal(s.contacts, t.contacts)


def test_script_reading_rules(tmp_path):
    from forcetopo.importers.lammps_log import (contact_columns, parse_walls,
                                                read_lammps_script, wall_planes)

    log = tmp_path / "log.lammps"
    log.write_text(
        "LAMMPS (29 Sep 2021)\n"
        "pair_style gran/hertz/history 4000.0 NULL 100.0 NULL 0.5 0\n"
        "compute a all pair/local force p1 p2 p4 # comment\n"
        "compute a all pair/local dist &\n"
        "   force p4 cutoff radius\n"             # redefined: the last one counts
        "compute ids all property/local patom1 patom2\n"
        "compute one all pair/local force\n"
        "  Step Temp E_pair\n       0    0   0\n"  # thermo output
        "fix lw all wall/gran hooke 2000 NULL 50 NULL 0.5 1 xplane -1 NULL contacts\n"
        "fix tw all wall/gran hooke 2000 NULL 50 NULL 0.5 1 yplane NULL 8.5\n")
    script = read_lammps_script(str(log))
    roles, where = contact_columns(script, ["c_ids[1]", "c_ids[2]", "c_a[1]", "c_a[2]",
                                            "c_a[3]"])
    assert roles == {"id1": "c_ids[1]", "id2": "c_ids[2]", "dist": "c_a[1]", "fn": "c_a[2]",
                     "ft": "c_a[3]"}
    assert where["c_a[2]"] == f"{log}: line 4: fn"
    roles, _ = contact_columns(script, ["c_ids[1]", "c_ids[2]", "c_one"])
    assert roles["fn"] == "c_one"
    planes = wall_planes(script)
    assert planes.sides[:2] == [-1.0, planes.sides[1]] and math.isnan(planes.sides[1])
    assert planes.sides[3] == 8.5 and math.isnan(planes.sides[2])
    assert planes.fixes == {"lw": "x", "tw": "y"}
    # pN means tangential force only for the granular pair styles
    log.write_text("pair_style lj/cut 2.5\ncompute a all pair/local force p4\n")
    roles, _ = contact_columns(read_lammps_script(str(log)), ["c_a[1]", "c_a[2]"])
    assert roles == {"fn": "c_a[1]"}
    w = parse_walls("xw xplane 0 20, yplane NULL 5")
    assert w.sides[:2] == [0.0, 20.0] and w.sides[3] == 5.0 and w.fixes == {"xw": "x"}
    with pytest.raises(InputError, match="--walls"):
        parse_walls("xplane 0")
    with pytest.raises(InputError, match="not a number"):
        parse_walls("xplane 0 v_right")


def _without_top_walls(atoms):
    """The committed sample with the wall particles above the bulk's top edge (the top
    row and the side rows' upper ends) removed from every frame: an open container."""
    out, k = [], 0
    while k < len(atoms):
        if atoms[k].startswith("ITEM: ATOMS"):
            names = atoms[k].split()[2:]
            n = int(out[-5])
            rows = [atoms[k + 1 + j].split() for j in range(n)]
            y, t, r = names.index("y"), names.index("type"), names.index("radius")
            top = max(float(v[y]) + float(v[r]) for v in rows if v[t] == "1")
            keep = [v for v in rows if not (v[t] == "2" and float(v[y]) > top)]
            out[-5] = str(len(keep))
            out.append(atoms[k])
            out += [" ".join(r) for r in keep]
            k += 1 + n
        else:
            out.append(atoms[k])
            k += 1
    return out


def test_open_top_per_side_box(tmp_path, dumps):
    atoms, contacts, write = dumps
    a = _without_top_walls(atoms)
    # the top wall contacts go with the removed particles
    removed = {int(r.split()[0]) for r in atoms if len(r.split()) == 10} - \
        {int(r.split()[0]) for r in a if len(r.split()) == 10}
    assert removed
    c, k = [], 0
    while k < len(contacts):
        if contacts[k].startswith("ITEM: ENTRIES"):
            n = int(c[-5])
            rows = [contacts[k + 1 + j] for j in range(n)]
            keep = [r for r in rows if not ({int(v) for v in r.split()[:2]} & removed)]
            c[-5] = str(len(keep))
            c.append(contacts[k])
            c += keep
            k += 1 + n
        else:
            c.append(contacts[k])
            k += 1
    pa, pc = write(a=a, c=c)
    msg = _fails(tmp_path, pa, pc, r"no wall particle on the top side", error=InputError,
                 options=ImportOptions(wall_types=(2,), box="walls"))
    assert "--box walls,walls,walls,particles" in msg
    out_auto, out_sides = tmp_path / "auto.h5", tmp_path / "sides.h5"
    result = import_lammps(pa, pc, out_auto, options=WALLS)
    assert any("top side has no wall" in w for w in result.warnings)
    import_lammps(pa, pc, out_sides, options=ImportOptions(
        wall_types=(2,), box=("walls", "walls", "walls", "particles")))
    whole = read_run(out_auto)
    ref = tmp_path / "ref.h5"
    import_lammps(SAMPLE / "atoms.dump.gz", SAMPLE / "contacts.dump", ref, options=WALLS)
    for s, t, r in zip(whole.snapshots, read_run(out_sides).snapshots, read_run(ref).snapshots):
        assert np.array_equal(s.wall_positions, t.wall_positions)
        # left, right, bottom as with the top wall; the top is the bulk disks' outer edge
        assert np.array_equal(s.wall_positions[:3], r.wall_positions[:3])
        assert s.wall_positions[3] - 0.5 == pytest.approx(np.max(s.positions[:, 1] + s.radii),
                                                          abs=1e-12)
        inner = (s.wall_positions[1] - s.wall_positions[0] - 1) * (
            s.wall_positions[3] - s.wall_positions[2] - 1)
        assert s.rho == pytest.approx(np.sum(np.pi * s.radii**2) / inner, rel=1e-13)
    # a number for one side, the walls for the others (CLI syntax)
    code, _, stderr = ic.run_cli("import", "lammps", "--atoms", pa, "--contacts", pc,
                                 "--wall-types", "2", "--box", "walls,walls,walls,7.5",
                                 "--out", tmp_path / "n.h5")
    assert code == 0, stderr
    L = read_run(tmp_path / "n.h5").snapshots[0]
    prov = read_provenance(tmp_path / "n.h5")
    assert prov["box"]["sides"]["top"] == 7.5 and prov["box"]["rule"] == "per side"
    assert L.wall_positions[3] - 0.5 == pytest.approx(7.5 / prov["units"]["length_scale"],
                                                      rel=1e-14)


def test_scaled_coordinates(tmp_path, dumps):
    """dump atom's xs ys: fractions of the frame's box bounds."""
    atoms, _, write = dumps
    out_lines, box = [], None
    k = 0
    while k < len(atoms):
        ln = atoms[k]
        if ln.startswith("ITEM: BOX BOUNDS"):
            box = [[float(v) for v in atoms[k + j].split()] for j in (1, 2)]
        if ln.startswith("ITEM: ATOMS"):
            names = ln.split()[2:]
            n = int(out_lines[-5])
            x, y = names.index("x"), names.index("y")
            out_lines.append(ln.replace(" x y ", " xs ys "))
            for row in atoms[k + 1:k + 1 + n]:
                v = row.split()
                v[x] = repr((float(v[x]) - box[0][0]) / (box[0][1] - box[0][0]))
                v[y] = repr((float(v[y]) - box[1][0]) / (box[1][1] - box[1][0]))
                out_lines.append(" ".join(v))
            k += 1 + n
            continue
        out_lines.append(ln)
        k += 1
    pa, pc = write(a=out_lines)
    out, ref = tmp_path / "s.h5", tmp_path / "ref.h5"
    import_lammps(pa, pc, out, options=WALLS)
    import_lammps(SAMPLE / "atoms.dump.gz", SAMPLE / "contacts.dump", ref, options=WALLS)
    for s, t in zip(read_run(out).snapshots, read_run(ref).snapshots):
        np.testing.assert_allclose(s.positions, t.positions, rtol=0, atol=1e-12)
        assert np.array_equal(s.contacts, t.contacts)
        np.testing.assert_allclose(s.force, t.force, rtol=1e-14)
