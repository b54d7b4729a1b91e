"""A real LAMMPS ``fix pour`` run (when ``lmp`` is installed): disks poured in batches into a
``fix wall/gran`` container, dumped from timestep 0 (no atoms yet) on. The import leaves the
empty frame out with a warning and writes each later frame as a snapshot of its own N, with
each disk's Σ|F_n| equal to the sum of its dumped rows and wall contacts (plain Python)."""

from __future__ import annotations

import import_cases as ic
import numpy as np
import pytest

from forcetopo.importers import ImportOptions, import_lammps
from forcetopo.io import read_provenance, read_run

WIDTH = 20.0
MU = 0.5
#: in.pour.2d (LAMMPS's examples/pour) made small: a slab refilled every batch, the walls'
#: contacts dumped with the atoms.
SCRIPT = ic.pour_box(WIDTH, 40, MU) + f"""\
fix 1 all nve/sphere
fix 2 all gravity 1.0 spherical 0.0 -180.0
fix xw all wall/gran hooke/history 2000.0 NULL 50.0 NULL {MU} 1 xplane 0 {WIDTH:g} contacts
fix yw all wall/gran hooke/history 2000.0 NULL 50.0 NULL {MU} 1 yplane 0 NULL contacts
region slab block 1.0 {WIDTH - 1:g} 30 34.5 -0.5 0.5 units box
fix ins all pour 150 1 4767548 vol 0.4 10 diam range 0.8 1.0 region slab
fix 3 all enforce2d
""" + ic.wall_gran_dumps(4000) + "run 24000\n"


@pytest.fixture(scope="module")
def pour(tmp_path_factory):
    return ic.run_lammps_script(tmp_path_factory, "pour", SCRIPT)


def test_a_real_pour_gives_snapshots_of_growing_n(pour, tmp_path):
    out = tmp_path / "run.h5"
    result = import_lammps(pour / "atoms.dump", pour / "contacts.dump", out,
                           options=ImportOptions(length_scale=1.0, force_scale=1.0, mu=MU),
                           script=pour / "log.lammps")
    atoms = ic.read_dump_plain(pour / "atoms.dump")
    contacts = ic.read_dump_plain(pour / "contacts.dump")
    assert atoms[0]["step"] == 0 and atoms[0]["count"] == 0  # nothing poured yet
    assert any("timestep 0 has no atoms; left out" in w for w in result.warnings)
    kept = [(fa, fc) for fa, fc in zip(atoms, contacts) if fa["count"] > 0]
    run = read_run(out)
    assert [s.step for s in run.snapshots] == [fa["step"] for fa, _ in kept]
    sizes = [s.n for s in run.snapshots]
    assert sizes == [fa["count"] for fa, _ in kept]
    assert len(set(sizes)) > 2 and sizes == sorted(sizes)  # batches poured in
    assert read_provenance(out)["particles"]["changes"] == len(set(sizes)) - 1
    for snap, (fa, fc) in zip(run.snapshots, kept):
        force, _, _ = ic.plain_wall_sums(fa, fc)
        order = np.argsort([int(i) for i in fa["id"]], kind="stable")
        x = np.array(fa["x"])[order]
        np.testing.assert_array_equal(snap.positions[:, 0], x)
        np.testing.assert_allclose(snap.force_instant, force, rtol=1e-13, atol=0)
    last = run.snapshots[-1]
    assert last.contacts.shape[0] > last.n  # a pile on the floor, not a falling cloud
    assert np.count_nonzero(last.contacts[:, 1] == -3) >= 5
