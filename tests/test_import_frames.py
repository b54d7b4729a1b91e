"""Frame selection (``--frames``) and particle sets that change between frames (particles
poured in or deleted): snapshots of different N, each with the forces of its own frame."""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
import pytest

import import_cases as ic
from forcetopo.errors import InputError
from forcetopo.importers import ImportOptions, frame_selection, import_lammps, import_table
from forcetopo.io import read_provenance, read_run

SAMPLE = Path(__file__).with_name("data") / "lammps"
UNIT = dict(length_scale=1.0, force_scale=1.0)


def test_selection_rule():
    keep = frame_selection("0:6:2,9,12:")
    assert [k for k in range(15) if keep(k)] == [0, 2, 4, 9, 12, 13, 14]
    assert frame_selection(None) is None and frame_selection("all") is None
    for bad in ("-1", "a", "1:2:0", "1:2:3:4"):
        with pytest.raises(InputError, match="--frames"):
            frame_selection(bad)


@pytest.mark.parametrize("spec, steps", [("1", [20]), ("last", [20]), ("0", [0]),
                                         ("0,last", [0, 20]), ("0:", [0, 20])])
def test_frames_of_the_lammps_sample(tmp_path, spec, steps):
    out = tmp_path / "run.h5"
    result = import_lammps(SAMPLE / "atoms.dump.gz", SAMPLE / "contacts.dump", out,
                           options=ImportOptions(wall_types=(2,), frames=spec, **UNIT))
    run = read_run(out)
    assert [s.step for s in run.snapshots] == steps and result.frames == len(steps)
    whole = tmp_path / "whole.h5"
    import_lammps(SAMPLE / "atoms.dump.gz", SAMPLE / "contacts.dump", whole,
                  options=ImportOptions(wall_types=(2,), **UNIT))
    by_step = {s.step: s for s in read_run(whole).snapshots}
    for s in run.snapshots:
        assert np.array_equal(s.force, by_step[s.step].force)
    assert read_provenance(out)["frames"] == spec


def test_frames_option_on_the_command_line(tmp_path):
    out = tmp_path / "run.h5"
    code, stdout, stderr = ic.run_cli("import", "lammps", "--atoms", SAMPLE / "atoms.dump.gz",
                                      "--contacts", SAMPLE / "contacts.dump", "--wall-types",
                                      "2", "--frames", "last", "--out", out)
    assert code == 0, stderr
    assert "1 snapshot(s)" in stdout
    code, _, stderr = ic.run_cli("import", "lammps", "--atoms", SAMPLE / "atoms.dump.gz",
                                 "--contacts", SAMPLE / "contacts.dump", "--wall-types", "2",
                                 "--frames", "5:9", "--out", tmp_path / "none.h5")
    assert code == 2 and "selects none of the 2 frame(s)" in stderr
    assert not (tmp_path / "none.h5").exists()


def _changing(tmp_path):
    """Three frames: 4 disks, then a fifth poured in, then two deleted; contacts between
    touching neighbours of a row of unit disks, with known forces."""
    sets = {0: [100, 101, 102, 103], 10: [100, 101, 102, 103, 104], 20: [101, 102, 104]}
    parts, conts, truth = [], [], {}
    for frame, ids in sets.items():
        x = {i: float(k) for k, i in enumerate(ids)}
        for i in ids:
            parts.append((frame, i, x[i], 0.0, 0.5))
        force = {i: 0.0 for i in ids}
        for a, b in zip(ids[:-1], ids[1:]):
            f = 1.0 + 0.1 * a + 0.01 * frame
            conts.append((frame, a, b, f))
            force[a] += f
            force[b] += f
        truth[frame] = [force[i] for i in sorted(ids)]
    p, c = tmp_path / "particles.csv", tmp_path / "contacts.csv"
    p.write_text("frame,id,x,y,r\n" + "".join(",".join(map(repr, r)) + "\n" for r in parts))
    c.write_text("frame,i,j,fn\n" + "".join(",".join(map(repr, r)) + "\n" for r in conts))
    return p, c, truth


def test_changing_particle_sets_give_snapshots_of_different_n(tmp_path):
    p, c, truth = _changing(tmp_path)
    out = tmp_path / "run.h5"
    result = import_table(p, c, out, options=ImportOptions(box=(-0.5, 4.5, -1, 1), **UNIT))
    run = read_run(out)
    assert [s.n for s in run.snapshots] == [4, 5, 3]
    for s, (frame, force) in zip(run.snapshots, truth.items()):
        assert s.step == frame and s.force.tolist() == force
        assert s.rho == pytest.approx(s.n * np.pi * 0.25 / (5 * 2), rel=1e-14)
    assert run.config["n"] == 4 == result.n
    (w,) = result.warnings
    assert w.startswith("the particle set changes 2 time(s) (first at timestep 10: N 4 to 5; "
                        "N from 3 to 5)")
    prov = read_provenance(out)
    assert prov["particles"] == {"n_first": 4, "n_min": 3, "n_max": 5, "changes": 2}
    with pytest.raises(InputError, match="cannot be averaged over frames of different"):
        import_table(p, c, tmp_path / "avg.h5",
                     options=ImportOptions(box=(-0.5, 4.5, -1, 1), average=2, **UNIT))
    assert not (tmp_path / "avg.h5").exists()


def test_a_pour_in_lammps_dumps(tmp_path):
    """Atoms deleted between the sample's two frames (delete_atoms): the second snapshot
    has the fewer disks and their own forces."""
    atoms = gzip.decompress((SAMPLE / "atoms.dump.gz").read_bytes()).decode().splitlines()
    contacts = (SAMPLE / "contacts.dump").read_text().splitlines()
    gone = {"3", "7"}  # two bulk atoms (type 1)
    second = [k for k, ln in enumerate(atoms) if ln.startswith("ITEM: ATOMS")][1]
    n = int(atoms[second - 5])
    rows = [r for r in atoms[second + 1:second + 1 + n] if r.split()[0] not in gone]
    assert len(rows) == n - 2 and all(r.split()[1] == "1" for r in
                                      atoms[second + 1:second + 1 + n] if r.split()[0] in gone)
    a = atoms[:second - 5] + [str(n - 2)] + atoms[second - 4:second + 1] + rows
    csecond = [k for k, ln in enumerate(contacts) if ln.startswith("ITEM: ENTRIES")][1]
    m = int(contacts[csecond - 5])
    crow = [r for r in contacts[csecond + 1:csecond + 1 + m]
            if not set(r.split()[:2]) & gone]
    cc = contacts[:csecond - 5] + [str(len(crow))] + contacts[csecond - 4:csecond + 1] + crow
    pa, pc = tmp_path / "atoms.dump", tmp_path / "contacts.dump"
    pa.write_text("\n".join(a) + "\n")
    pc.write_text("\n".join(cc) + "\n")
    out = tmp_path / "run.h5"
    import_lammps(pa, pc, out, options=ImportOptions(wall_types=(2,), **UNIT))
    run = read_run(out)
    assert [s.n for s in run.snapshots] == [16, 14]
    for snap, fa, fc in zip(run.snapshots, ic.read_dump_plain(pa), ic.read_dump_plain(pc)):
        _, force, count = ic.plain_disk_sums(fa, fc)
        assert np.array_equal(snap.force_instant, force)
