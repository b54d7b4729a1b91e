"""Damaged files of a realization are found on the next run and redone (one line each),
never counted twice; a damaged run file falls back to its previous good checkpoint."""

import os
import signal
import threading

import h5py
import numpy as np
import pytest

from forcetopo.ensemble.damage import good_path, repair_run_file
from forcetopo.ensemble.run import run_ensemble
from forcetopo.ensemble.summary import read_summary

from ensemble_cases import (  # noqa: F401 - fixtures
    SLOW,
    THRESHOLDS,
    TINY,
    assert_measures_equal,
    assert_summaries_equal,
    run_status,
    slow_serial,
    tiny_reference,
    wait_for_running_realization,
)


def _truncate(path, keep=0.5):
    size = os.path.getsize(path)
    with open(path, "r+b") as fh:
        fh.truncate(int(size * keep))


def _flip_a_byte(path, dataset):
    """Flip one bit in the middle of the stored bytes of ``dataset`` (the file stays a
    readable HDF5 file: only its checksum tells)."""
    with h5py.File(path, "r") as f:
        info = f[dataset].id.get_chunk_info(0)
    at = info.byte_offset + info.size // 2
    with open(path, "r+b") as fh:
        fh.seek(at)
        byte = fh.read(1)
        fh.seek(at)
        fh.write(bytes([byte[0] ^ 0x08]))


def _copy_finished(tiny_reference, out):
    import shutil

    shutil.copytree(tiny_reference.out, out)
    (out / ".lock").unlink(missing_ok=True)


@pytest.mark.parametrize("damage", ["truncated", "format", "bit flip"])
def test_a_damaged_measures_file_is_measured_again(tiny_reference, tmp_path, capsys, damage):
    out = tmp_path / "ens"
    _copy_finished(tiny_reference, out)
    target = out / "r0001.measures.h5"
    if damage == "truncated":
        _truncate(target)
    elif damage == "bit flip":
        _flip_a_byte(target, "measures/pdf")
    else:
        with h5py.File(target, "r+") as f:
            f.attrs["format_version"] = "x"
    result = run_ensemble(TINY, out, realizations=3, workers=1, thresholds=THRESHOLDS,
                          progress=False)
    assert result.complete and result.skipped == [0, 2] and result.done == [0, 1, 2]
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("Warning: ens/r0001.measures.h5 is damaged"), err
    assert "measured again" in err[0]
    again = [r for r in result.results if r.index == 1]
    assert len(again) == 1 and again[0].resumed_from_step == -1  # from the complete run file
    assert_measures_equal(target, tiny_reference.out / "r0001.measures.h5")
    assert_summaries_equal(out / "summary.h5", tiny_reference.summary)
    assert list(read_summary(out).reduction.indices) == [0, 1, 2]  # not counted twice


@pytest.mark.parametrize("damage", ["truncated", "format", "bit flip"])
def test_a_damaged_finished_run_file_is_simulated_again(tiny_reference, tmp_path, capsys,
                                                        damage):
    out = tmp_path / "ens"
    _copy_finished(tiny_reference, out)
    (out / "r0002.measures.h5").unlink()
    if damage == "truncated":
        _truncate(out / "r0002.h5", 0.3)
    elif damage == "bit flip":  # a snapshot's velocities, as a resumed copy would carry it
        _flip_a_byte(out / "r0002.h5", "snapshots/00001/velocities")
    else:  # readable HDF5 that fails the run file's format check
        with h5py.File(out / "r0002.h5", "r+") as f:
            f.attrs["format_version"] = "x"
    result = run_ensemble(TINY, out, realizations=3, workers=1, thresholds=THRESHOLDS,
                          progress=False)
    assert result.complete, (result.failed, result.results)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "r0002.h5 is damaged" in err[0] and "from the start" in err[0]
    assert_summaries_equal(out / "summary.h5", tiny_reference.summary)
    assert not good_path(out / "r0002.h5").exists()  # measured: no fallback kept


def _interrupt_when_running(root, caught):
    index = wait_for_running_realization(root, snapshots=4)
    if index is not None:
        caught["index"] = index
        os.kill(os.getpid(), signal.SIGINT)


def test_a_damaged_checkpoint_falls_back_to_the_previous_good_one(tmp_path, capsys, slow_serial):
    out = tmp_path / "ens"
    caught = {}
    thread = threading.Thread(target=_interrupt_when_running, args=(out, caught), daemon=True)
    thread.start()
    first = run_ensemble(SLOW, out, realizations=1, workers=1, thresholds=THRESHOLDS,
                         flush_seconds=0.0, progress=False)
    thread.join(timeout=5)
    assert first.interrupted == "SIGINT" and caught
    run = out / "r0000.h5"
    assert run_status(run)[0] == "interrupted" and good_path(run).exists()
    with h5py.File(good_path(run)) as f:
        step = int(f["checkpoint"].attrs["step"])
    # the run file goes bad (a link to the good one stays: replace, not overwrite in place)
    os.replace(run, tmp_path / "old.h5")
    with open(tmp_path / "old.h5", "rb") as src, open(run, "wb") as dst:
        dst.write(src.read()[: os.path.getsize(tmp_path / "old.h5") // 2])
    capsys.readouterr()
    result = run_ensemble(SLOW, out, realizations=1, workers=1, thresholds=THRESHOLDS,
                          flush_seconds=0.0, progress=False)
    assert result.complete, (result.failed, result.results)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "r0000.h5 is damaged" in err[0], err
    assert f"previous good checkpoint (step {step:,})" in err[0]
    assert result.results[-1].resumed_from_step == step
    assert_measures_equal(out / "r0000.measures.h5", slow_serial(0))  # bit for bit


def test_repair_leaves_a_sound_file_alone(tiny_reference, tmp_path):
    import shutil

    run = tmp_path / "r0000.h5"
    shutil.copy(tiny_reference.out / "r0000.h5", run)
    assert repair_run_file(run) == ""
    good = good_path(run)
    # a real copy (damage to the run file in place cannot reach it), and nothing left behind
    assert good.read_bytes() == run.read_bytes() and not os.path.samefile(run, good)
    assert repair_run_file(run) == ""  # again: replaces the copy, leaves no temporary file
    assert sorted(p.name for p in tmp_path.iterdir()) == [good.name, run.name]


def test_a_measures_file_of_a_newer_version_is_refused_not_overwritten(tiny_reference, tmp_path):
    from forcetopo.errors import FormatVersionError

    out = tmp_path / "ens"
    _copy_finished(tiny_reference, out)
    target = out / "r0001.measures.h5"
    with h5py.File(target, "r+") as f:
        f.attrs["format_version"] = "2.0"
    before = target.read_bytes()
    with pytest.raises(FormatVersionError, match="upgrade forcetopo.*move the file away"):
        run_ensemble(TINY, out, realizations=3, workers=1, thresholds=THRESHOLDS,
                     progress=False)
    assert target.read_bytes() == before
