"""forcetopo import table: CSV tables (the committed YADE sample, YADE at test time when it is
installed, hand-made multi-frame tables)."""

from __future__ import annotations

import csv
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import import_cases as ic
from forcetopo.errors import InputError
from forcetopo.importers import ImportOptions, import_table
from forcetopo.io import read_provenance, read_run
from forcetopo.measures import snapshot_measures

YADE = Path(__file__).with_name("data") / "yade"
UNIT = dict(length_scale=1.0, force_scale=1.0)


def _plain(particles: Path, contacts: Path):
    """Per-disk sum of |fn| and row counts from the CSV with the csv module, ids sorted."""
    with open(particles) as fh:
        prow = list(csv.DictReader(fh))
    with open(contacts) as fh:
        crow = list(csv.DictReader(fh))
    ids = sorted(int(r["id"]) for r in prow)
    index = {i: k for k, i in enumerate(ids)}
    first = [0.0] * len(ids)
    second = [0.0] * len(ids)
    walls = []
    for r in crow:
        i, j, fn = int(r["i"]), int(r["j"]), float(r["fn"])
        if fn == 0 and float(r.get("ft") or 0) == 0:
            continue
        first[index[i]] += abs(fn)
        if j >= 0:
            second[index[j]] += abs(fn)
        else:
            walls.append((index[i], j))
    return ids, np.array(first) + np.array(second), sorted(walls)


def _check_yade(particles, contacts, out):
    result = import_table(particles, contacts, out, options=ImportOptions(
        box=(0.0, 6.0, 0.0, 6.0), **UNIT))
    assert result.snapshots == 1 and result.n == 30
    snap = read_run(out).snapshots[0]
    ids, force, walls = _plain(particles, contacts)
    assert np.array_equal(snap.force, force)
    got = sorted((int(a), int(b)) for a, b in snap.contacts if b < 0)
    assert got == walls and {b for _, b in walls} <= {-1, -2, -3}  # a pile: no top contacts
    assert np.array_equal(snap.wall_positions, [-0.5, 6.5, -0.5, 6.5])
    assert snap.rho == pytest.approx(np.sum(np.pi * snap.radii**2) / 36.0, rel=1e-14)
    measures = snapshot_measures(snap, friction="static", thresholds=np.array([0.0, 1.0]))
    assert measures["z"] > 2.0
    return snap


def test_committed_yade_sample(tmp_path):
    snap = _check_yade(YADE / "particles.csv", YADE / "contacts.csv", tmp_path / "run.h5")
    prov = read_provenance(tmp_path / "run.h5")
    assert prov["source_format"] == "table" and prov["box"]["rule"] == "given"
    assert prov["box"]["given"] == [0.0, 6.0, 0.0, 6.0] and snap.n == 30


@pytest.mark.skipif(shutil.which("yade") is None, reason="YADE not installed")
def test_yade_at_test_time_through_the_export_script(tmp_path):
    for name in ("make_yade_sample.py", "export_forcetopo.py"):
        shutil.copy(YADE / name, tmp_path / name)
    proc = subprocess.run(["yade", "-n", "-x", "make_yade_sample.py"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    _check_yade(tmp_path / "particles.csv", tmp_path / "contacts.csv", tmp_path / "run.h5")


def _write(path, header, rows):
    path.write_text(header + "\n" + "".join(",".join(map(repr, r)) + "\n" for r in rows))


def _frames(tmp_path):
    parts, conts = [], []
    rng = np.random.default_rng(3)
    for frame in (0, 10, 20):
        for i in range(4):
            parts.append((frame, 100 + i, float(i), float(rng.random() * 1e-3), 0.5))
        if frame != 10:  # frame 10 has no contacts at all
            conts += [(frame, 100, 101, 1.0 + frame), (frame, 101, 102, 2.0),
                      (frame, 103, -2, 0.5), (frame, 102, 101, 2.0)]  # last: listed twice
    p, c = tmp_path / "particles.csv", tmp_path / "contacts.csv"
    _write(p, "frame,id,x,y,r", parts)
    _write(c, "frame,i,j,fn", conts)
    return p, c


def test_frames_duplicates_walls_and_averaging(tmp_path):
    p, c = _frames(tmp_path)
    out = tmp_path / "run.h5"
    result = import_table(p, c, out, options=ImportOptions(box=(-0.5, 3.5, -1, 1), **UNIT))
    run = read_run(out)
    assert result.snapshots == 3 and [s.step for s in run.snapshots] == [0, 10, 20]
    # the repeated pair of frames 0 and 20 is reported
    assert result.warnings == [result.warnings[0]] and result.warnings[0].startswith(
        "2 contact row(s) repeat a pair")
    s0 = run.snapshots[0]
    assert s0.contacts.tolist() == [[0, 1], [1, 2], [3, -2]]  # the repeated pair kept once
    assert s0.force.tolist() == [1.0, 3.0, 2.0, 0.5]
    assert run.snapshots[1].contacts.shape == (0, 2) and not run.snapshots[1].force.any()
    assert np.isnan(s0.contact_tangential_force).all()  # no ft column
    out2 = tmp_path / "avg.h5"
    result = import_table(p, c, out2, options=ImportOptions(
        box=(-0.5, 3.5, -1, 1), average=2, **UNIT))
    assert result.snapshots == 1 and "left out" in result.warnings[-1]
    (snap,) = read_run(out2).snapshots
    assert snap.step == 10 and snap.force.tolist() == [0.5, 1.5, 1.0, 0.25]
    assert snap.exposure_steps == 10


def test_rho_given_per_snapshot_and_its_count_checked(tmp_path):
    p, c = _frames(tmp_path)
    out = tmp_path / "run.h5"
    import_table(p, c, out, options=ImportOptions(rho=[0.8, 0.81, 0.82]))
    assert [s.rho for s in read_run(out).snapshots] == [0.8, 0.81, 0.82]
    with pytest.raises(InputError, match="2 rho values given"):
        import_table(p, c, tmp_path / "r2.h5", options=ImportOptions(rho=[0.8, 0.81]))
    assert not (tmp_path / "r2.h5").exists()


def test_truncated_table_keeps_complete_frames(tmp_path):
    p, c = _frames(tmp_path)
    p.write_bytes(p.read_bytes()[:-7])  # the last row of frame 20 cut
    result = import_table(p, c, tmp_path / "run.h5")
    assert result.snapshots == 2
    assert any("the last frame (frame 20" in w for w in result.warnings)


def test_three_dimensional_table_refused(tmp_path):
    p = tmp_path / "particles.csv"
    c = tmp_path / "contacts.csv"
    _write(p, "id,x,y,z,r", [(1, 0.0, 0.0, 0.0, 0.5), (2, 1.0, 0.0, 0.9, 0.5)])
    _write(c, "i,j,fn", [(1, 2, 1.0)])
    with pytest.raises(InputError, match="3D data"):
        import_table(p, c, tmp_path / "run.h5")


def test_cli_table(tmp_path):
    p, c = _frames(tmp_path)
    out = tmp_path / "run.h5"
    code, stdout, stderr = ic.run_cli("import", "table", "--particles", p, "--contacts", c,
                                      "--box=-0.5,3.5,-1,1", "--friction", "kinetic",
                                      "--out", out)
    assert code == 0, stderr
    run = read_run(out)
    assert run.config["kt"] == 0.0 and run.config["friction"] == "kinetic"
    assert read_provenance(out)["friction"] == "kinetic"


def test_older_files_have_no_provenance_and_still_read():
    old = Path(__file__).with_name("data") / "run-v1.0.h5"
    assert read_provenance(old) is None
    assert read_run(old).attrs["format_version"] == "1.0"
