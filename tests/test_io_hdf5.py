"""The run file: layout, round trip, version checks, crash-safe updates, the 1.0 sample."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from forcetopo.errors import FormatError, FormatVersionError, InputError
from forcetopo.io import (
    FORMAT_NAME,
    Checkpoint,
    create_run_file,
    iter_snapshots,
    read_checkpoint,
    read_provenance,
    read_run,
    read_snapshot,
    snapshot_count,
    snapshot_table,
    update_run_file,
)
from forcetopo.io import hdf5 as hdf5_module

DATA = Path(__file__).with_name("data")
sys.path.insert(0, str(DATA))
from make_run_v1_0 import sample_snapshot  # noqa: E402

FIELDS = ("positions", "radii", "velocities", "angular_velocities", "force", "force_instant",
          "contacts", "contact_normal_force", "contact_tangential_force", "wall_positions")


def _assert_same(a, b):
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape and np.array_equal(x, y), name
    for name in ("rho", "step", "time", "exposure_steps", "kind"):
        assert getattr(a, name) == getattr(b, name), name


def _new(tmp_path, name="run.h5"):
    path = tmp_path / name
    create_run_file(path, config={"n": 3, "dt": 0.02}, attrs={"status": "running", "rho_start": 0.6})
    return path


def test_round_trip_and_layout(tmp_path):
    path = _new(tmp_path)
    snaps = [sample_snapshot(k) for k in range(3)]
    for k, s in enumerate(snaps):
        assert update_run_file(path, snapshot=s) == k + 1
    run = read_run(path)
    assert run.config == {"n": 3, "dt": 0.02}
    assert run.attrs["format"] == FORMAT_NAME and run.attrs["format_version"] == "%d.%d" % hdf5_module.FORMAT_VERSION
    assert run.attrs["rho_start"] == 0.6 and run.status == "running"
    for a, b in zip(run.snapshots, snaps):
        _assert_same(a, b)
    _assert_same(read_snapshot(path, -1), snaps[2])
    _assert_same(read_snapshot(path, 0), snaps[0])
    assert [s.step for s in iter_snapshots(path)] == [1000, 2000, 3000]
    assert snapshot_count(path) == 3
    assert [row["rho"] for row in snapshot_table(path)] == [s.rho for s in snaps]
    # the layout of docs/file-format.md, read with plain h5py
    with h5py.File(path, "r") as f:
        assert sorted(f["snapshots"]) == ["00000", "00001", "00002"]
        g = f["snapshots/00001"]
        assert {"rho", "step", "time"} <= set(g.attrs)
        assert g["positions"].shape == (3, 2) and g["positions"].dtype == np.float64
        assert g["contacts"].dtype == np.int64 and g["contacts"].shape == (4, 2)
        assert g["wall_positions"].shape == (4,)
        assert json.loads(f.attrs["config"]) == {"n": 3, "dt": 0.02}
        assert "forcetopo_version" in f.attrs


def test_snapshot_without_contacts(tmp_path):
    path = _new(tmp_path)
    s = sample_snapshot(0)
    s.contacts = np.zeros((0, 2), np.int64)
    s.contact_normal_force = np.zeros(0)
    s.contact_tangential_force = np.zeros(0)
    update_run_file(path, snapshot=s)
    assert read_snapshot(path).contacts.shape == (0, 2)


def test_checkpoint_round_trip_keeps_dtypes_and_scalars(tmp_path):
    path = _new(tmp_path)
    assert read_checkpoint(path) is None
    state = {"g": np.random.default_rng(0).random((3, 5, 7)), "order": np.arange(7),
             "step": np.array(12, dtype=np.int64), "e_n": np.array(0.5)}
    update_run_file(path, checkpoint=Checkpoint({"step": 12, "ke_limit": 2.5}, state))
    ck = read_checkpoint(path)
    assert ck.attrs == {"step": 12, "ke_limit": 2.5}
    for k, v in state.items():
        assert ck.state[k].dtype == v.dtype and ck.state[k].shape == v.shape
        assert np.array_equal(ck.state[k], v)


def test_a_run_file_can_be_created_with_its_checkpoint(tmp_path):
    path = tmp_path / "run.h5"
    create_run_file(path, config={"n": 1}, checkpoint=Checkpoint({"step": 0}, {"g": np.ones(3)}))
    ck = read_checkpoint(path)
    assert ck.attrs == {"step": 0} and ck.state["g"].tolist() == [1, 1, 1]
    assert snapshot_count(path) == 0


def test_replacing_checkpoints_does_not_grow_the_file(tmp_path):
    path = _new(tmp_path)
    big = {"g": np.zeros(200_000)}
    update_run_file(path, checkpoint=Checkpoint({"step": 0}, big))
    size = path.stat().st_size
    for step in range(1, 6):
        update_run_file(path, checkpoint=Checkpoint({"step": step}, big))
    assert path.stat().st_size < size + 100_000  # one copy is 1.6 MB


def test_failed_update_leaves_the_file_intact(tmp_path, monkeypatch):
    path = _new(tmp_path)
    update_run_file(path, snapshot=sample_snapshot(0))
    before = path.read_bytes()

    def broken(group, snap):
        group.create_dataset("positions", data=snap.positions)
        raise RuntimeError("disk full")

    monkeypatch.setattr(hdf5_module, "_write_snapshot", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        update_run_file(path, snapshot=sample_snapshot(1))
    assert path.read_bytes() == before
    assert os.listdir(tmp_path) == ["run.h5"]  # no temporary file left
    assert snapshot_count(path) == 1


def test_reader_errors(tmp_path):
    with pytest.raises(InputError, match=r"run file .*nothing.h5' not found"):
        read_run(tmp_path / "nothing.h5")
    text = tmp_path / "text.h5"
    text.write_text("hello")
    with pytest.raises(FormatError, match=r"text.h5' is not a readable HDF5 file"):
        read_run(text)
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f.attrs["format"] = "gsd"
    with pytest.raises(FormatVersionError, match=r"other.h5' is not a forcetopo simulation file"):
        read_snapshot(other)
    path = _new(tmp_path)
    with pytest.raises(InputError, match=r"holds 0 snapshots; index -1 is out of range"):
        read_snapshot(path)


@pytest.mark.parametrize("version, ok", [("1.0", True), ("1.7", True), ("2.0", False),
                                         ("0.9", False), ("one", False)])
def test_version_policy(tmp_path, version, ok):
    path = _new(tmp_path)
    update_run_file(path, snapshot=sample_snapshot(0))
    with h5py.File(path, "r+") as f:
        f.attrs["format_version"] = version
        # a newer minor version may add fields: readers ignore them
        f["snapshots/00000"].create_dataset("future_field", data=np.zeros(3))
    if ok:
        assert read_snapshot(path).step == 1000
    else:
        with pytest.raises(FormatVersionError, match=rf"run.h5' .*{version}.*reads 'forcetopo-simulation' version 1.x"):
            read_run(path)


def test_missing_optional_attributes_get_defaults(tmp_path):
    path = _new(tmp_path)
    update_run_file(path, snapshot=sample_snapshot(0))
    with h5py.File(path, "r+") as f:
        for name in ("exposure_steps", "kind", "rho_target"):
            del f["snapshots/00000"].attrs[name]
    s = read_snapshot(path)
    assert s.exposure_steps == 0 and s.kind == "" and np.isnan(s.rho_target)
    with h5py.File(path, "r+") as f:
        del f["snapshots/00000/force"]
    with pytest.raises(FormatError, match=r"snapshot /snapshots/00000 lacks dataset 'force'"):
        read_snapshot(path)


def test_sample_of_format_1_0_reads(tmp_path):
    """tests/data/run-v1.0.h5 was written by format 1.0 and must stay readable."""
    path = tmp_path / "run-v1.0.h5"
    shutil.copyfile(DATA / "run-v1.0.h5", path)  # read a copy: never touch the fixture
    run = read_run(path)
    assert run.attrs["format_version"] == "1.0" and run.attrs["forcetopo_version"] == "0.1.0"
    assert run.config["n"] == 3 and run.config["exposure"] == 450
    assert run.status == "complete" and run.attrs["rho_start"] == 0.6
    assert len(run.snapshots) == 2
    for k, s in enumerate(run.snapshots):
        _assert_same(s, sample_snapshot(k))
        assert s.rho_target == pytest.approx(0.62 + 0.005 * k)
    ck = read_checkpoint(path)
    assert ck.attrs["snapshot_count"] == 2 and ck.state["g"].tolist() == [[0, 1, 2], [3, 4, 5]]


def test_sample_of_format_1_2_reads_walled(tmp_path):
    """tests/data/run-v1.2.h5 (an imported file, before the periodic box) reads as walled."""
    path = tmp_path / "run-v1.2.h5"
    shutil.copyfile(DATA / "run-v1.2.h5", path)
    run = read_run(path)
    assert run.attrs["format_version"] == "1.2"
    for k, s in enumerate(run.snapshots):
        expected = sample_snapshot(k)
        expected.kind = "every"
        _assert_same(s, expected)
        assert s.periodic == (False, False) and not s.is_periodic
        assert s.box.shape == (4,) and np.isnan(s.box).all()
    assert read_provenance(path)["source_format"] == "table"


def test_periodic_box_round_trip(tmp_path):
    """Format 1.3: the periodicity and the cell of each snapshot, as written."""
    path = _new(tmp_path)
    snap = sample_snapshot(0)
    snap.periodic = (True, True)
    snap.box = np.array([0.0, 3.0, -1.0, 2.5])
    snap.wall_positions = np.full(4, np.nan)
    walled = sample_snapshot(1)
    update_run_file(path, snapshots=[snap, walled])
    a, b = read_run(path).snapshots
    assert np.isnan(a.wall_positions).all()
    a.wall_positions = snap.wall_positions = np.zeros(4)
    _assert_same(a, snap)
    assert a.periodic == (True, True) and a.is_periodic
    assert a.box.tolist() == [0.0, 3.0, -1.0, 2.5]
    assert b.periodic == (False, False) and np.isnan(b.box).all()
    with h5py.File(path, "r") as f:
        assert f["snapshots/00000"].attrs["periodic"].tolist() == [1, 1]
        assert f["snapshots/00001"].attrs["periodic"].tolist() == [0, 0]
    bad = sample_snapshot(0)
    bad.periodic = (True,)
    with pytest.raises(InputError, match="two booleans"):
        update_run_file(path, snapshot=bad)


def test_stale_temporary_files_of_dead_processes_are_removed(tmp_path):
    path = _new(tmp_path)
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f".run.h5.tmp-{dead.pid}"
    live = tmp_path / f".run.h5.tmp-{os.getppid()}"
    stale.write_bytes(b"partial")
    live.write_bytes(b"in progress")
    assert hdf5_module.remove_stale_temp_files(path) == [stale]
    assert live.exists() and not stale.exists()
