"""forcetopo import lammps on LIGGGHTS dumps (``compute pair/gran/local id force_normal
force_tangential``): the committed sample made by LIGGGHTS, and LIGGGHTS at test time."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import import_cases as ic
from forcetopo.importers import ImportOptions, import_lammps
from forcetopo.io import read_provenance, read_run

SAMPLE = Path(__file__).with_name("data") / "liggghts"


def _check(atoms: Path, contacts: Path, out: Path):
    result = import_lammps(atoms, contacts, out, options=ImportOptions(
        wall_types=(2,), length_scale=1.0, force_scale=1.0))
    assert result.snapshots == 2 and result.n == 16
    run = read_run(out)
    for snap, fa, fc in zip(run.snapshots, ic.read_dump_plain(atoms),
                            ic.read_dump_plain(contacts)):
        bulk = sorted(int(i) for i, t in zip(fa["id"], fa["type"]) if t == 1)
        index = {i: k for k, i in enumerate(bulk)}
        pos = {int(i): (x, y) for i, x, y in zip(fa["id"], fa["x"], fa["y"])}
        first, second = [0.0] * 16, [0.0] * 16
        signs = []
        for k in range(len(fc["c_gran[1]"])):
            i, j = int(fc["c_gran[1]"][k]), int(fc["c_gran[2]"][k])
            f = [fc[f"c_gran[{c}]"][k] for c in (4, 5, 6)]
            t = [fc[f"c_gran[{c}]"][k] for c in (7, 8, 9)]
            mag = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
            if mag == 0 and not any(t):
                continue
            # force on i: repulsive when it points from j to i
            push = f[0] * (pos[i][0] - pos[j][0]) + f[1] * (pos[i][1] - pos[j][1])
            signs.append(push > 0)
            if i not in index:
                i, j = j, i
            first[index[i]] += mag
            if j in index:
                second[index[j]] += mag
        assert np.array_equal(snap.force_instant, np.array(first) + np.array(second))
        assert all(signs) and np.all(snap.contact_normal_force > 0)  # a pile: all repulsive
        assert np.all(np.isfinite(snap.contact_tangential_force))
    prov = read_provenance(out)
    assert prov["source"]["contact_columns"]["fnx"] == "c_gran[4]"
    assert prov["units"]["source_units"] is None
    return run


def test_committed_liggghts_sample(tmp_path):
    run = _check(SAMPLE / "atoms.dump", SAMPLE / "contacts.dump", tmp_path / "run.h5")
    walls = run.snapshots[0].wall_positions
    # wall particles of diameter 0.01 with centres on 0 and 0.06: the box between their inner
    # edges is 0.005..0.055, the file's wall centre lines half a unit outside it
    assert np.allclose(walls, [0.005 - 0.5, 0.055 + 0.5, 0.005 - 0.5, 0.055 + 0.5],
                       rtol=0, atol=1e-15)


@pytest.mark.skipif(shutil.which("liggghts") is None, reason="LIGGGHTS not installed")
def test_liggghts_at_test_time(tmp_path):
    shutil.copy(SAMPLE / "make_liggghts_sample.py", tmp_path)
    subprocess.run([sys.executable, "make_liggghts_sample.py"], cwd=tmp_path, check=True,
                   timeout=300)
    _check(tmp_path / "atoms.dump", tmp_path / "contacts.dump", tmp_path / "run.h5")
