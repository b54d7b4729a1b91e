"""forcetopo._atomic: every output is written to a temporary file, fsynced, renamed, and the
directory fsynced; a failure leaves the old file and no temporary file."""

import os
import subprocess
import sys

import h5py
import numpy as np
import pytest

from forcetopo._atomic import (
    atomic_file,
    atomic_path,
    copy_atomically,
    move_durably,
    remove_stale_temp_files,
    temp_path,
    write_bytes_atomically,
    write_text_atomically,
)


@pytest.fixture
def fsyncs(monkeypatch):
    """Record what os.fsync is called on: ("dir", path) or ("file", path)."""
    calls = []
    real = os.fsync

    def spy(fd):
        target = os.readlink(f"/proc/self/fd/{fd}") if os.path.exists("/proc/self/fd") else "?"
        calls.append(("dir" if os.path.isdir(target) else "file", target))
        return real(fd)

    monkeypatch.setattr(os, "fsync", spy)
    return calls


def _leftovers(directory):
    return [p.name for p in directory.iterdir() if ".tmp-" in p.name]


def test_text_and_bytes_content(tmp_path, fsyncs):
    path = tmp_path / "a.txt"
    assert write_text_atomically(path, "one\r\ntwo\nμ") == path
    assert path.read_bytes() == "one\r\ntwo\nμ".encode()  # newlines as given, UTF-8
    write_bytes_atomically(path, b"\x00\x01")
    assert path.read_bytes() == b"\x00\x01"
    assert _leftovers(tmp_path) == []
    # each write synced the file and then its directory
    assert [kind for kind, _ in fsyncs] == ["file", "dir", "file", "dir"]
    assert fsyncs[1][1] == str(tmp_path)
    assert f".a.txt.tmp-{os.getpid()}-" in fsyncs[0][1]


@pytest.mark.parametrize("mode,data", [("w", "x,y\n1,2\n"), ("wb", b"\x89PNG")])
def test_atomic_file(tmp_path, fsyncs, mode, data):
    path = tmp_path / "out"
    with atomic_file(path, mode) as fh:
        fh.write(data)
        assert not path.exists()  # nothing visible until the block ends
    assert (path.read_text() if mode == "w" else path.read_bytes()) == data
    assert ("dir", str(tmp_path)) in fsyncs and fsyncs[-1] == ("dir", str(tmp_path))


def test_atomic_path_for_writers_that_open_the_file(tmp_path, fsyncs):
    path = tmp_path / "out.h5"
    with atomic_path(path) as tmp:
        assert tmp.parent == tmp_path and tmp.name.startswith(f".out.h5.tmp-{os.getpid()}-")
        assert not tmp.exists()  # for the writer to create, exclusively
        with h5py.File(tmp, "x") as f:
            f["x"] = np.arange(3)
    with h5py.File(path, "r") as f:
        assert f["x"][()].tolist() == [0, 1, 2]
    assert [kind for kind, _ in fsyncs] == ["file", "dir"]
    assert _leftovers(tmp_path) == []


@pytest.mark.parametrize("form", ["text", "file", "path"])
def test_a_failure_keeps_the_old_file_and_leaves_no_partial_file(tmp_path, monkeypatch, form):
    path = tmp_path / "keep.txt"
    path.write_text("old")

    if form == "text":
        monkeypatch.setattr(os, "replace", _disk_full)
        with pytest.raises(OSError, match="No space"):
            write_text_atomically(path, "new")
    elif form == "file":
        with pytest.raises(RuntimeError, match="half"):
            with atomic_file(path, "w") as fh:
                fh.write("ne")
                raise RuntimeError("half written")
    else:
        with pytest.raises(KeyboardInterrupt):
            with atomic_path(path) as tmp:
                tmp.write_text("ne")
                raise KeyboardInterrupt
    assert path.read_text() == "old"
    assert _leftovers(tmp_path) == []


def _disk_full(*args):
    raise OSError(28, "No space left on device")


def test_a_failed_fsync_is_an_error_not_a_silent_loss(tmp_path, monkeypatch):
    path = tmp_path / "x.txt"
    path.write_text("old")
    monkeypatch.setattr(os, "fsync", lambda fd: _disk_full())
    with pytest.raises(OSError):
        write_text_atomically(path, "new")
    assert path.read_text() == "old" and _leftovers(tmp_path) == []


def test_the_mode_must_write_a_new_file(tmp_path):
    with pytest.raises(ValueError, match="mode must be"):
        with atomic_file(tmp_path / "x", "a"):
            pass


def test_move_durably_syncs_both_directories(tmp_path, fsyncs):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    (tmp_path / "a" / "f").write_text("x")
    move_durably(tmp_path / "a" / "f", tmp_path / "b" / "f")
    assert (tmp_path / "b" / "f").read_text() == "x"
    assert fsyncs == [("dir", str(tmp_path / "b")), ("dir", str(tmp_path / "a"))]


def test_stale_temporary_files_of_dead_processes_are_removed(tmp_path):
    path = tmp_path / "run.h5"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True).stdout.strip()
    stale = tmp_path / f".run.h5.tmp-{dead}"
    stale_random = tmp_path / f".run.h5.tmp-{dead}-0123456789abcdef"
    live = tmp_path / f".run.h5.tmp-{os.getppid()}-0123456789abcdef"
    other = tmp_path / ".run.h5.tmp-notapid"
    for p in (stale, stale_random, live, other):
        p.write_text("")
    assert sorted(remove_stale_temp_files(path)) == sorted([stale, stale_random])
    assert live.exists() and other.exists() and not stale.exists()


def test_temporary_names_cannot_be_guessed():
    names = {temp_path("/x/run.h5").name for _ in range(50)}
    assert len(names) == 50
    assert all(n.startswith(f".run.h5.tmp-{os.getpid()}-") for n in names)


@pytest.mark.parametrize("form", ["text", "copy"])
def test_a_planted_symlink_is_not_followed(tmp_path, monkeypatch, form):
    """Someone who can write the directory plants a link under the temporary name (the name
    is made predictable here to let them): the write refuses it, the link's target and the
    old file are untouched, and no name is left behind."""
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    path = tmp_path / "out.txt"
    path.write_text("old")
    planted = tmp_path / ".out.txt.tmp-planted"
    planted.symlink_to(victim)
    monkeypatch.setattr("forcetopo._atomic.temp_path", lambda p: planted)
    source = tmp_path / "source.txt"
    source.write_text("new")
    with pytest.raises(OSError) as caught:
        if form == "text":
            write_text_atomically(path, "new")
        else:
            copy_atomically(source, path)
    assert caught.value.filename == str(path)  # the target is named, not the temporary file
    assert victim.read_text() == "precious" and path.read_text() == "old"
    assert planted.is_symlink()  # not ours: left alone, and never written through
    planted.unlink()
    assert _leftovers(tmp_path) == []


def test_copy_atomically_makes_a_real_copy(tmp_path):
    src, dst = tmp_path / "a.h5", tmp_path / "b.h5"
    src.write_bytes(b"0123")
    copy_atomically(src, dst)
    assert dst.read_bytes() == b"0123" and not os.path.samefile(src, dst)
    with open(src, "r+b") as fh:  # damage to the original in place does not reach the copy
        fh.write(b"X")
    assert dst.read_bytes() == b"0123" and _leftovers(tmp_path) == []


def test_a_write_error_names_the_target_file(tmp_path, monkeypatch):
    monkeypatch.setattr(os, "replace", _disk_full)
    with pytest.raises(OSError) as caught:
        write_bytes_atomically(tmp_path / "x.bin", b"1")
    assert caught.value.errno == 28 and caught.value.filename == str(tmp_path / "x.bin")
