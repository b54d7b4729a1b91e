"""Checksums of the run file (format 1.3): every dataset is Fletcher-32 filtered or a compact
scalar in a checksummed object header, damage anywhere in a dataset's stored bytes is refused
with one FormatError naming the file, and files written before checksums still read."""

import os
import shutil
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from forcetopo.errors import FormatError
from forcetopo.io import (Checkpoint, create_run_file, read_checkpoint, read_run, update_run_file,
                          verify_run_file)

DATA = Path(__file__).with_name("data")
sys.path.insert(0, str(DATA))
from make_run_v1_0 import sample_snapshot  # noqa: E402


def _run_file(tmp_path):
    path = tmp_path / "run.h5"
    state = {"g": np.arange(6.0).reshape(2, 3), "step": np.int64(7), "par": np.ones(12)}
    create_run_file(path, config={"n": 3, "dt": 0.02}, attrs={"status": "running"},
                    checkpoint=Checkpoint({"step": 7, "snapshot_count": 0}, state))
    for k in range(3):
        update_run_file(path, snapshot=sample_snapshot(k))
    return path


def _datasets(path):
    found = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: found.__setitem__(name, obj.id.get_create_plist())
                     if isinstance(obj, h5py.Dataset) else None)
        return {name: (f[name].fletcher32, f[name].shape,
                       plist.get_layout() == h5py.h5d.COMPACT) for name, plist in found.items()}


def test_every_dataset_carries_a_checksum(tmp_path):
    datasets = _datasets(_run_file(tmp_path))
    assert len(datasets) == 3 * 10 + 3
    for name, (fletcher32, shape, compact) in datasets.items():
        assert fletcher32 or (shape == () and compact), name


def _chunk(path, name):
    """Byte offset and size of the first stored chunk of dataset ``name``."""
    with h5py.File(path, "r") as f:
        info = f[name].id.get_chunk_info(0)
        return info.byte_offset, info.size


@pytest.mark.parametrize("name", ["snapshots/00001/velocities", "snapshots/00002/contacts",
                                  "checkpoint/engine/g"])
def test_a_flipped_byte_in_any_dataset_is_refused(tmp_path, name):
    path = _run_file(tmp_path)
    offset, size = _chunk(path, name)
    expected = read_run(path)  # reads fine before
    for at in (offset, offset + size // 2, offset + size - 1):  # first, middle, last byte
        damaged = tmp_path / f"damaged-{at}.h5"
        shutil.copyfile(path, damaged)
        with open(damaged, "r+b") as fh:
            fh.seek(at)
            byte = fh.read(1)
            fh.seek(at)
            fh.write(bytes([byte[0] ^ 0x01]))
        with pytest.raises(FormatError, match="is damaged") as caught:
            verify_run_file(damaged)
        assert str(damaged) in str(caught.value) and "\n" not in str(caught.value)
        with pytest.raises(FormatError, match="is damaged"):
            if name.startswith("checkpoint"):
                read_checkpoint(damaged)
            else:
                read_run(damaged)
    assert len(expected.snapshots) == 3


def test_the_issue_reproducer_1_kib_of_noise_in_the_middle_is_caught(tmp_path):
    path = _run_file(tmp_path)
    size = os.path.getsize(path)
    rng = np.random.default_rng(5)
    with open(path, "r+b") as fh:
        fh.seek(size // 2)
        fh.write(rng.integers(0, 256, 1024, dtype=np.uint8).tobytes())
    with pytest.raises(FormatError, match="is damaged"):
        verify_run_file(path)


def test_files_without_checksums_still_read_and_verify(tmp_path):
    """The 1.0 sample (contiguous datasets, no checksums): nothing to check, reads as
    before."""
    path = tmp_path / "run-v1.0.h5"
    shutil.copyfile(DATA / "run-v1.0.h5", path)
    assert not any(f for f, _, _ in _datasets(path).values())
    verify_run_file(path)
    assert len(read_run(path).snapshots) == 2


def test_an_edit_of_a_string_is_caught_unless_resealed(tmp_path):
    """Text lives in HDF5's global heap without a checksum: the file's digest of its strings
    catches a change there (here made through h5py, as a flipped bit in a string would be),
    and reseal records an edit made on purpose."""
    from forcetopo.io import reseal

    path = _run_file(tmp_path)
    with h5py.File(path, "r+") as f:
        f.attrs["status"] = "complete"
    with pytest.raises(FormatError, match="is damaged in its strings"):
        verify_run_file(path)
    assert read_run(path).status == "complete"  # readers still read it
    reseal(path)
    verify_run_file(path)


def test_a_file_written_in_one_pass_is_sealed_as_a_full_visit_would_seal_it(tmp_path):
    """``RunFileWriter`` (``forcetopo import``) seals from the strings it wrote instead of
    visiting the file: the stored digest must be the one a visit computes (what verifying
    compares it with), and a changed snapshot string is still caught."""
    from forcetopo.io import RunFileWriter
    from forcetopo.io.integrity import STRINGS_ATTRIBUTE, _strings_digest

    path = tmp_path / "one-pass.h5"
    with RunFileWriter(path) as writer:
        for k in range(3):
            writer.append(sample_snapshot(k))
        writer.finish(config={"n": 3, "dt": 0.02}, attrs={"status": "complete"},
                      provenance={"source_format": "table"})
    with h5py.File(path, "r") as f:
        assert f.attrs[STRINGS_ATTRIBUTE].decode() == _strings_digest(f)
        kinds = [f[f"snapshots/{k:05d}"].attrs["kind"] for k in range(3)]
    assert len(set(kinds)) >= 1 and datasets_ok(path)
    verify_run_file(path)
    with h5py.File(path, "r+") as f:  # an edit with another tool, not resealed
        f["snapshots/00001"].attrs["kind"] = "edited"
    with pytest.raises(FormatError, match="damaged"):
        verify_run_file(path)


def datasets_ok(path):
    """Every dataset of ``path`` checksummed (or a compact scalar) and in one chunk when
    small."""
    with h5py.File(path, "r") as f:
        names = []
        f.visititems(lambda name, obj: names.append(name) if isinstance(obj, h5py.Dataset)
                     else None)
        for name in names:
            d = f[name]
            if d.shape == () or d.size == 0:
                continue
            assert d.fletcher32 and d.chunks[0] == d.shape[0], name
    return bool(names)
