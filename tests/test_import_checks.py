"""Checks that catch a wrong mapping of a LAMMPS run (docs/import.md, "Checks"): unknown
wall types, contacts between disks far apart, repeated pairs and self-contacts, fn and ft
swapped; plain numbers in messages; dump files in timestep order; empty files blamed on
themselves. Built on the committed sample, edited row by row."""

from __future__ import annotations

import gzip
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

import import_cases as ic
from forcetopo.errors import FormatError, InputError
from forcetopo.importers import ImportOptions, import_lammps, parse_columns
from forcetopo.io import read_run

SAMPLE = Path(__file__).with_name("data") / "lammps"
WALLS = ImportOptions(wall_types=(2,))


@pytest.fixture
def dumps(tmp_path):
    atoms = gzip.decompress((SAMPLE / "atoms.dump.gz").read_bytes()).decode().splitlines()
    contacts = (SAMPLE / "contacts.dump").read_text().splitlines()

    def write(a=None, c=None, name=""):
        pa, pc = tmp_path / f"atoms{name}.dump", tmp_path / f"contacts{name}.dump"
        pa.write_text("\n".join(atoms if a is None else a) + "\n")
        pc.write_text("\n".join(contacts if c is None else c) + "\n")
        return pa, pc

    return atoms, contacts, write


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
