"""LAMMPS ``dump atom`` (``id type xs ys zs``: scaled coordinates, no radius) imported with
``--radius`` per atom type (docs/import.md): positions unscaled by each frame's box, radii
from the types, and the one-line refusals (a type without a radius, two sources of radii,
no radius at all). With LAMMPS installed, a real ``dump atom`` against the same run's
``dump custom``."""

from __future__ import annotations

import numpy as np
import pytest

import import_cases as ic
from forcetopo.errors import FormatError, InputError
from forcetopo.importers import ImportOptions, import_lammps, parse_radius
from forcetopo.io import read_provenance, read_run

UNIT = ImportOptions(length_scale=1.0, force_scale=1.0)

#: Known truth: (id, type, x, y) of a row of four touching disks; type 1 has radius 0.5,
#: type 2 radius 0.7. Two frames with different boxes (the box moves and grows).
IDS = np.array([3, 1, 4, 2])
TYPES = np.array([1, 1, 2, 2])
RADIUS = {1: 0.5, 2: 0.7}
XY = np.array([[1.0, 1.0], [3.38, 1.0], [2.19, 1.0], [4.57, 1.1]])
BOXES = [(0.0, 5.5, 0.0, 2.0), (-0.5, 6.0, -0.25, 2.5)]
#: Contacts (id1, id2, fn, ft): neighbours in the row.
CONTACTS = [(3, 4, 1.5, 0.2), (4, 1, 0.75, 0.1), (1, 2, 2.25, 0.0)]


def _dump_atom(path, boxes=BOXES, types=TYPES, header="id type xs ys zs"):
    lines = []
    for step, (x0, x1, y0, y1) in zip((0, 100), boxes):
        lines += ["ITEM: TIMESTEP", str(step), "ITEM: NUMBER OF ATOMS", str(IDS.size),
                  "ITEM: BOX BOUNDS ff ff pp", f"{x0!r} {x1!r}", f"{y0!r} {y1!r}",
                  "-0.5 0.5", f"ITEM: ATOMS {header}"]
        for i, t, (x, y) in zip(IDS, types, XY):
            row = {"id": str(i), "type": str(t), "xs": repr(float((x - x0) / (x1 - x0))),
                   "ys": repr(float((y - y0) / (y1 - y0))), "zs": "0.5", "radius": "0.5"}
            lines.append(" ".join(row[c] for c in header.split()))
    path.write_text("\n".join(lines) + "\n")
    return path


def _dump_local(path):
    lines = []
    for step in (0, 100):
        lines += ["ITEM: TIMESTEP", str(step), "ITEM: NUMBER OF ENTRIES", str(len(CONTACTS)),
                  "ITEM: BOX BOUNDS ff ff pp", "0 5.5", "0 2", "-0.5 0.5",
                  "ITEM: ENTRIES c_pair[1] c_pair[2] c_force[1] c_force[2]"]
        lines += [f"{a} {b} {fn!r} {ft!r}" for a, b, fn, ft in CONTACTS]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture
def files(tmp_path):
    return _dump_atom(tmp_path / "dump.atom"), _dump_local(tmp_path / "contacts.dump")


def _fails(tmp_path, atoms, contacts, match, error=InputError, **kw):
    out = tmp_path / "run.h5"
    out.write_bytes(b"previous")
    with pytest.raises(error, match=match) as info:
        import_lammps(atoms, contacts, out, options=UNIT, **kw)
    assert "\n" not in str(info.value)
    assert out.read_bytes() == b"previous"
    return str(info.value)


def test_positions_unscaled_and_radii_per_type(tmp_path, files):
    out = tmp_path / "run.h5"
    import_lammps(*files, out, options=UNIT, radius="1=0.5,2=0.7")
    order = np.argsort(IDS)
    run = read_run(out)
    assert len(run.snapshots) == 2
    for snap in run.snapshots:
        np.testing.assert_allclose(snap.positions, XY[order], rtol=0, atol=1e-12)
        np.testing.assert_array_equal(snap.radii, [RADIUS[t] for t in TYPES[order]])
        # per-disk sum of |fn| from the rows above, by id
        sums = {i: 0.0 for i in IDS}
        for a, b, fn, _ in CONTACTS:
            sums[a] += fn
            sums[b] += fn
        np.testing.assert_allclose(snap.force, [sums[i] for i in sorted(IDS)], rtol=1e-14)
    prov = read_provenance(out)
    assert prov["source"]["radii"]["by_type"] == {"1": 0.5, "2": 0.7}


def test_one_radius_for_all_from_the_command_line(tmp_path, files):
    out = tmp_path / "run.h5"
    code, _, stderr = ic.run_cli("import", "lammps", "--atoms", files[0], "--contacts",
                                 files[1], "--radius", "0.6", "--length-scale", "1",
                                 "--force-scale", "1", "--out", out)
    assert code == 0, stderr
    snap = read_run(out).snapshots[1]
    np.testing.assert_array_equal(snap.radii, np.full(IDS.size, 0.6))
    np.testing.assert_allclose(snap.positions, XY[np.argsort(IDS)], rtol=0, atol=1e-12)
    prov = read_provenance(out)
    assert prov["source"]["radii"] == {"from": "--radius", "radius": "0.6",
                                       "all": 0.6}
    assert "--radius 0.6" in prov["command"]


def test_a_type_without_a_radius_names_the_types_present(tmp_path, files):
    msg = _fails(tmp_path, *files, r"atom type\(s\) 2 have no radius", radius={1: 0.5})
    assert "the frame has types 1, 2" in msg and "--radius 1=0.5,2=R" in msg


def test_radius_column_and_option_together_refused(tmp_path, files):
    atoms = _dump_atom(tmp_path / "custom.dump", header="id type xs ys zs radius")
    msg = _fails(tmp_path, atoms, files[1], "radius column and --radius", radius=0.5)
    assert "drop --radius" in msg


def test_dump_atom_without_radius_points_at_the_option(tmp_path, files):
    msg = _fails(tmp_path, *files, "no radius or diameter column", error=FormatError)
    assert "--radius" in msg


def test_per_type_radius_needs_a_type_column(tmp_path, files):
    atoms = _dump_atom(tmp_path / "notype.dump", header="id xs ys zs")
    _fails(tmp_path, atoms, files[1], "no type column", radius="1=0.5,2=0.7")


@pytest.mark.parametrize("spec", ["0", "-1", "nan", "a", "1=0.5,1=0.6", "0=0.5", "1=x",
                                  "1.5=0.5", "1=0.5,0.7"])
def test_bad_radius_specs_refused(spec):
    with pytest.raises(InputError, match="--radius"):
        parse_radius(spec)


def test_radius_specs_parsed():
    assert parse_radius("0.25") == 0.25
    assert parse_radius(" 2=0.7, 1=0.5 ") == {1: 0.5, 2: 0.7}
    assert parse_radius(None) is None


def test_scaled_z_spread_is_checked(tmp_path, files):
    """A 3D dump atom (zs spread over the box's z extent) is refused like a 3D dump custom."""
    text = files[0].read_text().splitlines()
    k = [n for n, ln in enumerate(text) if ln.startswith("ITEM: ATOMS")][0] + 1
    v = text[k].split()
    v[4] = "0.9"  # 0.4 of a z extent of 1
    text[k] = " ".join(v)
    files[0].write_text("\n".join(text) + "\n")
    _fails(tmp_path, *files, "z spans 0.4 mean diameters", radius=0.5)


@pytest.mark.skipif(ic.lmp_binary() is None, reason="LAMMPS (lmp) not installed")
def test_lammps_dump_atom_matches_its_dump_custom(tmp_path):
    """LAMMPS writes the default ``dump atom`` (``%g``: 6 digits of the box fraction) beside
    the ``dump custom`` of the same run; one radius per type reproduces the radii."""
    from pathlib import Path

    with np.load(Path(__file__).with_name("data") / "import_state.npz") as z:
        state = {k: z[k] for k in z.files}
    state["radii"] = np.full_like(state["radii"], 0.54)  # one radius for type 1 (walls 0.5)
    paths = ic.lammps_run(tmp_path / "lmp", state, kt=0.8 * ic.KN, steps=100, every=50,
                          extra="dump plain all atom 50 dump.atom\n")
    walls = ImportOptions(wall_types=(2,), length_scale=1.0, force_scale=1.0)
    ours, ref = tmp_path / "atom.h5", tmp_path / "custom.h5"
    code, _, stderr = ic.run_cli("import", "lammps", "--atoms", paths["atoms"].parent /
                                 "dump.atom", "--contacts", paths["contacts"], "--radius",
                                 "1=0.54,2=0.5", "--wall-types", "2", "--length-scale", "1",
                                 "--force-scale", "1", "--out", ours)
    assert code == 0, stderr
    import_lammps(paths["atoms"], paths["contacts"], ref, options=walls)
    a, b = read_run(ours).snapshots, read_run(ref).snapshots
    assert len(a) == len(b) == 3
    side = max(np.ptp(s.positions, axis=0).max() for s in b) + 2.0
    for s, t in zip(a, b):
        np.testing.assert_allclose(s.positions, t.positions, rtol=0, atol=1e-5 * side)
        np.testing.assert_array_equal(s.radii, t.radii)
        assert np.array_equal(s.contacts, t.contacts)
        np.testing.assert_allclose(s.force, t.force, rtol=1e-14)
