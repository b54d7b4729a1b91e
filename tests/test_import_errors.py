"""Bad input to forcetopo import: one-line errors naming the file and line, nothing written;
a truncated last frame imported up to the last complete one with a warning naming it."""

from __future__ import annotations

import gzip
import os

import numpy as np
import pytest

import import_cases as ic
from forcetopo.errors import FormatError, InputError
from forcetopo.importers import ImportOptions, import_lammps, import_table
from forcetopo.io import read_run

WALLS = ImportOptions(wall_types=(2,))


@pytest.fixture
def dumps(tmp_path):
    """Plain-text copies of the committed sample: (atoms lines, contacts lines, writer)."""
    return ic.sample_dumps(tmp_path)


def _line_of(lines, text, nth=0):
    return [k for k, ln in enumerate(lines) if ln == text or ln.startswith(text + " ")][nth]


def _bad_id(contacts, column):
    """The contacts with id 999 in ``column`` of the fourth row of frame 0, and its index."""
    k = _line_of(contacts, "ITEM: ENTRIES") + 4
    c = list(contacts)
    parts = c[k].split()
    parts[column] = "999"
    c[k] = " ".join(parts)
    return c, k


def _fails(tmp_path, atoms, contacts, match, error=FormatError, options=WALLS):
    out = tmp_path / "run.h5"
    out.write_bytes(b"previous file")
    with pytest.raises(error, match=match) as info:
        import_lammps(atoms, contacts, out, options=options)
    assert "\n" not in str(info.value)
    assert out.read_bytes() == b"previous file"  # nothing replaced
    assert not [p for p in os.listdir(tmp_path) if ".tmp-" in p]  # no temporary left
    return str(info.value)


def test_missing_atom_column(tmp_path, dumps):
    atoms, _, write = dumps
    k = _line_of(atoms, "ITEM: ATOMS")
    a = list(atoms)
    for j in (k, _line_of(atoms, "ITEM: ATOMS", 1)):
        a[j] = a[j].replace(" radius", " rad")
    pa, pc = write(a=a)
    msg = _fails(tmp_path, pa, pc, "no radius or diameter column")
    assert msg.startswith(f"{pa}: line {k + 1}:")


def test_unknown_contact_columns(tmp_path, dumps):
    _, contacts, write = dumps
    c = [ln.replace("c_pair[", "c_p[") for ln in contacts]
    pa, pc = write(c=c)
    k = _line_of(c, "ITEM: ENTRIES") + 1
    msg = _fails(tmp_path, pa, pc, "cannot tell which contact columns")
    assert msg.startswith(f"{pc}: line {k}:") and "--columns" in msg
    # named with --columns it imports
    from forcetopo.importers import parse_columns

    cols = parse_columns("id1=c_p[1],id2=c_p[2],fn=c_force[1],ft=c_force[2]")
    result = import_lammps(pa, pc, tmp_path / "ok.h5", options=WALLS, columns=cols)
    assert result.snapshots == 2


def test_wrong_number_of_values_in_a_row(tmp_path, dumps):
    atoms, _, write = dumps
    k = _line_of(atoms, "ITEM: ATOMS") + 3
    a = list(atoms)
    a[k] = a[k] + " 7"
    pa, pc = write(a=a)
    _fails(tmp_path, pa, pc, rf"{pa}: line {k + 1}: 11 values where the header names 10")


def test_not_a_number(tmp_path, dumps):
    _, contacts, write = dumps
    k = _line_of(contacts, "ITEM: ENTRIES") + 2
    c = list(contacts)
    c[k] = c[k].replace(c[k].split()[2], "abc", 1)
    pa, pc = write(c=c)
    _fails(tmp_path, pa, pc, rf"{pc}: line {k + 1}: 'abc' is not a number")


def test_mismatched_timesteps_import_the_common_ones(tmp_path, dumps):
    atoms, contacts, write = dumps
    k = _line_of(contacts, "ITEM: TIMESTEP", 1)
    c = list(contacts)
    c[k + 1] = "21"
    pa, pc = write(c=c)
    result = import_lammps(pa, pc, tmp_path / "run.h5", options=WALLS)
    assert [s.step for s in read_run(tmp_path / "run.h5").snapshots] == [0]
    ka = _line_of(atoms, "ITEM: TIME", 1)
    assert result.warnings == [
        f"{pa}: line {ka + 1}: 1 frame(s) of the atoms dump (timesteps 20) have no frame of "
        "the same timestep in the contacts dump; left out, the common timesteps imported",
        f"{pc}: line {k + 1}: 1 frame(s) of the contacts dump (timesteps 21) have no frame of "
        "the same timestep in the atoms dump; left out, the common timesteps imported"]
    # no timestep in common: refused
    c = list(contacts)
    c[1], c[k + 1] = "1", "21"
    pa, pc = write(c=c)
    _fails(tmp_path, pa, pc, rf"{pa}: line 1: timestep 0: no timestep is in both dumps")


def test_contacts_dump_shorter_than_atoms(tmp_path, dumps):
    _, contacts, write = dumps
    k = _line_of(contacts, "ITEM: TIMESTEP", 1)
    pa, pc = write(c=contacts[:k])
    result = import_lammps(pa, pc, tmp_path / "run.h5", options=WALLS)
    assert result.snapshots == 1
    assert "(timesteps 20) have no frame of the same timestep in the contacts dump" in \
        result.warnings[0]


def test_unknown_id_in_contacts(tmp_path, dumps):
    _, contacts, write = dumps
    c, k = _bad_id(contacts, 1)
    pa, pc = write(c=c)
    _fails(tmp_path, pa, pc, rf"{pc}: line {k + 1}: contact with particle id 999, which is not "
                             r"in the atoms of timestep 0")


def test_empty_frame_is_left_out_with_a_warning(tmp_path, dumps):
    atoms, _, write = dumps
    start, end = _line_of(atoms, "ITEM: ATOMS"), _line_of(atoms, "ITEM: TIME", 1)
    k = _line_of(atoms, "ITEM: NUMBER OF ATOMS")
    a = atoms[:k + 1] + ["0"] + atoms[k + 2:start + 1] + atoms[end:]
    pa, pc = write(a=a)
    result = import_lammps(pa, pc, tmp_path / "run.h5", options=WALLS)
    assert result.warnings == [f"{pa}: line 1: timestep 0 has no atoms; left out"]
    assert [s.step for s in read_run(tmp_path / "run.h5").snapshots] == [20]


def test_binary_garbage(tmp_path, dumps):
    _, _, write = dumps
    pa, pc = write()
    pa.write_bytes(np.random.default_rng(0).integers(0, 256, 5000, dtype=np.uint8).tobytes())
    _fails(tmp_path, pa, pc, rf"{pa}: line 1: (binary data|bytes that are not text)")


def test_contacts_file_given_as_atoms(tmp_path, dumps):
    _, _, write = dumps
    pa, pc = write()
    _fails(tmp_path, pc, pc, "this is a dump local")


def test_missing_file(tmp_path, dumps):
    _, _, write = dumps
    pa, pc = write()
    _fails(tmp_path, tmp_path / "nope.dump", pc, "no such file", error=InputError)


def test_three_dimensional_data_is_refused(tmp_path, dumps):
    atoms, _, write = dumps
    k = _line_of(atoms, "ITEM: ATOMS") + 5
    a = list(atoms)
    parts = a[k].split()
    parts[4] = "0.3"  # z of one atom
    a[k] = " ".join(parts)
    pa, pc = write(a=a)
    _fails(tmp_path, pa, pc, r"3D data; forcetopo analyses 2D packings", error=InputError)


@pytest.mark.parametrize("cut", ["rows", "header", "mid-line"])
def test_truncated_last_frame_is_left_out_with_a_warning(tmp_path, dumps, cut):
    atoms, _, write = dumps
    second = _line_of(atoms, "ITEM: TIME", 1)
    if cut == "rows":
        a = atoms[:-10]
    elif cut == "header":
        a = atoms[:second + 6]
    else:
        a = atoms
    pa, pc = write(a=a)
    if cut == "mid-line":
        pa.write_bytes(pa.read_bytes()[:-15])
    out = tmp_path / "run.h5"
    result = import_lammps(pa, pc, out, options=WALLS)
    assert result.snapshots == 1
    warning, unmatched = result.warnings
    assert "(timesteps 20) have no frame of the same timestep in the atoms dump" in unmatched
    assert warning.startswith(f"{pa}: the last frame (line {second + 1}, timestep")
    assert "imported up to timestep 0" in warning
    assert read_run(out).snapshots[-1].step == 0


def test_truncated_gzip(tmp_path, dumps):
    _, _, write = dumps
    pa, pc = write()
    gz = tmp_path / "atoms.dump.gz"
    data = gzip.compress(pa.read_bytes())
    gz.write_bytes(data[: int(len(data) * 0.8)])
    result = import_lammps(gz, pc, tmp_path / "run.h5", options=WALLS)
    assert result.snapshots == 1 and "truncated" in result.warnings[0]


def test_cli_one_line_error_exit_2(tmp_path, dumps):
    _, contacts, write = dumps
    c, k = _bad_id(contacts, 0)
    pa, pc = write(c=c)
    out = tmp_path / "run.h5"
    code, stdout, stderr = ic.run_cli("import", "lammps", "--atoms", pa, "--contacts", pc,
                                      "--wall-types", "2", "--out", out)
    assert code == 2 and not out.exists()
    assert stderr.strip().count("\n") == 0 and stderr.startswith(f"Error: {pc}: line {k + 1}:")


def test_cli_bad_options(tmp_path, dumps):
    pa, pc = dumps[2]()
    for extra, text in ((["--box", "1,2"], "--box"), (["--average", "0"], "average"),
                        (["--length-scale", "-1"], "--length-scale"),
                        (["--wall-ids", "a-b"], "--wall-ids")):
        code, _, stderr = ic.run_cli("import", "lammps", "--atoms", pa, "--contacts", pc,
                                     "--out", tmp_path / "r.h5", *extra)
        assert code == 2 and text in stderr and stderr.count("\n") == 1, stderr


def test_table_errors_name_file_and_line(tmp_path):
    parts = tmp_path / "particles.csv"
    cont = tmp_path / "contacts.csv"
    parts.write_text("id,x,y,r\n1,0,0,0.5\n2,1,0,0.5\n")
    cont.write_text("i,j,fn\n1,2,1.0\n1,7,2.0\n")
    with pytest.raises(FormatError, match=rf"{cont}: line 3: contact with particle id 7"):
        import_table(parts, cont, tmp_path / "r.h5")
    cont.write_text("i,k,fn\n1,2,1.0\n")
    with pytest.raises(FormatError, match=rf"{cont}: line 1: header .* lacks column 'j'"):
        import_table(parts, cont, tmp_path / "r.h5")
    cont.write_text("i,j,fn\n1,2\n")
    with pytest.raises(FormatError, match=rf"{cont}: line 2: 2 values where the header names 3"):
        import_table(parts, cont, tmp_path / "r.h5")
    assert not (tmp_path / "r.h5").exists()


def test_interrupted_import_leaves_nothing(tmp_path, dumps):
    pa, pc = dumps[2]()
    out = tmp_path / "run.h5"

    def stop(frames):
        if frames == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        import_lammps(pa, pc, out, options=WALLS, progress=stop)
    assert not out.exists()
    assert not [p for p in os.listdir(tmp_path) if ".tmp-" in p]
