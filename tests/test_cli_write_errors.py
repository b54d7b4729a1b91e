"""Every command that writes a directory, on a full disk (a file-size limit on its process,
RLIMIT_FSIZE, SIGXFSZ ignored) and on a read-only filesystem: one ``Error:`` line naming the
file or directory that failed, exit code 1, no traceback, no temporary file, and nothing
written after the failure; and one writer per output: a second command on the same output
directory or file is refused with one line naming the holder.

Each command first runs unlimited (``finished``): that compiles and caches its kernels (a
limited process cannot write the compiler cache) and gives the sizes of the files it writes,
so that a limit can be put just below the first or the largest of them."""

import os
import resource
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from forcetopo.ensemble.lock import DirectoryLock

from run_cases import sample_run_file

DATA = Path(__file__).with_name("data")

#: Photo written by ``render`` of snapshot 1 of the three-disk run, and its scale [m/px].
PHOTO, M_PER_PX = "run-s0001.png", 0.01 / 30


def _forcetopo(*args, limit=None, read_only=None, cwd=None):
    """``forcetopo ARGS`` in a subprocess: under a file-size limit [bytes], or with the
    directory ``read_only`` mounted read-only (in a mount namespace of its own)."""
    cmd = [sys.executable, "-m", "forcetopo", *map(str, args)]
    if read_only is not None:
        cmd = ["unshare", "-m", "--", "sh", "-c",
               'mount --bind -o ro "$0" "$0" && exec "$@"', str(read_only), *cmd]

    def limited():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=cwd, env=env,
                          preexec_fn=limited if limit is not None else None)


def _can_mount_read_only(tmp):
    probe = tmp / "probe"
    probe.mkdir()
    try:
        proc = subprocess.run(["unshare", "-m", "--", "sh", "-c",
                               'mount --bind -o ro "$0" "$0" && ! touch "$0/x"', str(probe)],
                              capture_output=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return proc.returncode == 0 and not (probe / "x").exists()


def _error_line(proc):
    """The one ``Error:`` line of a command that failed with exit code 1 (other stderr lines
    are its progress and warnings from before the failure)."""
    errors = [x for x in proc.stderr.splitlines() if x.startswith("Error: ")]
    assert proc.returncode == 1 and len(errors) == 1, proc.stderr
    assert "Traceback" not in proc.stderr and "Segmentation" not in proc.stderr, proc.stderr
    return errors[0]


def _files(directory):
    directory = Path(directory)
    if not directory.exists():
        return None
    return {p.relative_to(directory).as_posix(): p.read_bytes()
            for p in sorted(directory.rglob("*")) if p.is_file()}


def _temporaries(directory):
    return [p.name for p in Path(directory).rglob("*") if ".tmp-" in p.name]


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    """A three-disk run file and the photo ``render`` makes of its snapshot 1."""
    tmp = tmp_path_factory.mktemp("write-errors")
    run = sample_run_file(tmp / "run.h5")
    proc = _forcetopo("render", f"{run}:1", "--px-per-diameter", "30", "--out", tmp / "photo")
    assert proc.returncode == 0, proc.stderr
    return {"run": run, "photo": tmp / "photo" / PHOTO,
            "centers": tmp / "photo" / PHOTO.replace(".png", ".disks.csv")}


def _arguments(command, inputs, tiny):
    """The command's arguments before ``--out``."""
    run, photo, centers = inputs["run"], inputs["photo"], inputs["centers"]
    if command == "analyze":
        return ["analyze", run, "--no-plots"]
    if command == "render":
        return ["render", f"{run}:1", "--px-per-diameter", "30"]
    if command == "solve":
        return ["solve", photo, "--centers", centers, "--fsigma", "140", "--m-per-px",
                repr(M_PER_PX), "--walls", "none", "--starts", "1", "--quiet"]
    if command == "compare":
        return ["compare", tiny() / "systems" / "poly-static", photo, "--centers", centers,
                "--no-plots"]
    if command == "figures":
        return ["figures", tiny(), "--only", "2", "--format", "png"]
    raise AssertionError(command)


COMMANDS = ["analyze", "render", "solve", "compare", "figures"]


@pytest.fixture(scope="module")
def finished(inputs, request, tmp_path_factory):
    """command -> (its arguments but ``--out``, the files of an unlimited run)."""
    done = {}

    def tiny():
        return request.getfixturevalue("tiny_reproduction")

    def get(command):
        if command not in done:
            args = _arguments(command, inputs, tiny)
            out = tmp_path_factory.mktemp(f"finished-{command}") / "out"
            proc = _forcetopo(*args, "--out", out)
            assert proc.returncode == 0, proc.stderr
            done[command] = (args, _files(out))
        return done[command]

    return get


@pytest.mark.parametrize("command", COMMANDS)
def test_a_full_disk_at_the_first_file_is_one_line_and_leaves_nothing(command, finished,
                                                                      tmp_path):
    args, _ = finished(command)
    out = tmp_path / "out"
    line = _error_line(_forcetopo(*args, "--out", out, limit=1))
    assert f"'{out}{os.sep}" in line and "File too large" in line and "ulimit -f" in line
    assert not out.exists()  # not even the directory, nor its lock
    assert _temporaries(tmp_path) == []


@pytest.mark.parametrize("command", COMMANDS)
def test_a_full_disk_at_the_largest_file_names_it_and_keeps_the_others_whole(command, finished,
                                                                            tmp_path):
    args, files = finished(command)
    limit = max(len(data) for data in files.values()) - 1
    out = tmp_path / "out"
    line = _error_line(_forcetopo(*args, "--out", out, limit=limit))
    assert line.startswith(f"Error: '{out}{os.sep}") and "File too large" in line
    failed = Path(line.split("'")[1]).relative_to(out).as_posix()  # the first file > limit
    written = _files(out) or {}
    assert failed not in written and _temporaries(tmp_path) == []
    assert failed not in files or len(files[failed]) > limit  # (analyze: its .partial/ file)
    # what was written before the failure is whole: as large as in the unlimited run (analyze
    # keeps each input's result in .partial/ on purpose, for the rerun to resume from)
    for name, data in written.items():
        if not name.startswith(".partial/"):
            assert name in files and len(data) == len(files[name]), name


@pytest.mark.parametrize("command", COMMANDS)
def test_a_failure_midway_leaves_the_previous_runs_files_as_one_set(command, finished,
                                                                    tmp_path):
    """An earlier run's files (marked, so that each differs from what this run writes) are in
    --out; this run fails at its largest file: every file is still the earlier run's, none is
    new, none is gone (the outputs land as a set)."""
    args, files = finished(command)
    out = tmp_path / "out"
    earlier = {}
    for name, data in files.items():
        if name.startswith(".") or "/." in name:
            continue  # the set's own list, analyze's resume store
        earlier[name] = data + b"\nan earlier run\n"
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        (out / name).write_bytes(earlier[name])
    limit = max(len(data) for data in files.values()) - 1
    _error_line(_forcetopo(*args, "--out", out, limit=limit))
    after = {name: data for name, data in (_files(out) or {}).items()
             if not (name.startswith(".") or "/." in name)}
    assert after == earlier and _temporaries(tmp_path) == []
    assert [p.name for p in out.iterdir() if ".stage-" in p.name or ".commit-" in p.name] == []


@pytest.mark.parametrize("command", COMMANDS)
def test_a_read_only_output_directory_is_one_line_and_stays_as_it_was(command, finished,
                                                                      tmp_path):
    if not _can_mount_read_only(tmp_path):
        pytest.skip("cannot mount a directory read-only here (needs unshare -m)")
    args, files = finished(command)
    out = tmp_path / "out"
    out.mkdir()
    (out / "earlier.txt").write_text("an earlier result\n")
    line = _error_line(_forcetopo(*args, "--out", out, read_only=out))
    assert f"'{out}" in line and "Read-only file system" in line
    assert _files(out) == {"earlier.txt": b"an earlier result\n"}


def test_simulate_and_import_in_a_read_only_directory_are_one_line(tmp_path):
    if not _can_mount_read_only(tmp_path):
        pytest.skip("cannot mount a directory read-only here (needs unshare -m)")
    out = tmp_path / "ro"
    out.mkdir()
    sim = _forcetopo("simulate", "--preset", "poly-kinetic", "--n", "100", "--rho-max", "0.63",
                     "--quiet", "--out", out / "run.h5", read_only=out)
    line = _error_line(sim)
    assert f"'{out}" in line and "Read-only file system" in line
    imp = _forcetopo("import", "table", "--particles", DATA / "yade" / "particles.csv",
                     "--contacts", DATA / "yade" / "contacts.csv", "--box", "0,6,0,6",
                     "--length-scale", "1", "--force-scale", "1", "--out", out / "imp.h5",
                     read_only=out)
    line = _error_line(imp)
    assert f"'{out}" in line and "Read-only file system" in line
    assert os.listdir(out) == []


@pytest.mark.parametrize("command", COMMANDS)
def test_a_second_writer_on_the_output_directory_is_refused(command, finished, tmp_path):
    args, files = finished(command)
    out = tmp_path / "out"
    with DirectoryLock(out, what="output directory"):  # another command writing there
        proc = _forcetopo(*args, "--out", out)
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2 and len(lines) == 1, proc.stderr
        assert lines[0].startswith(f"Error: the output directory '{out}' is in use by another "
                                   f"forcetopo command (pid {os.getpid()}")
        assert sorted(os.listdir(out)) == [".lock"]  # nothing written


@pytest.mark.parametrize("resume", [False, True])
def test_a_second_simulate_on_one_output_file_is_refused_naming_the_lock(tmp_path, resume):
    out = tmp_path / "run.h5"
    if resume:
        shutil.copyfile(DATA / "run-v1.2.h5", out)
    before = out.read_bytes() if resume else None
    lock = tmp_path / ".run.h5.lock"
    with DirectoryLock(tmp_path, name=lock.name):  # another simulate writing the file
        args = (["--resume", out] if resume else
                ["--preset", "poly-kinetic", "--n", "100", "--rho-max", "0.63", "--out", out])
        proc = _forcetopo("simulate", *args, "--quiet")
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2 and len(lines) == 1, proc.stderr
        assert lines[0].startswith(f"Error: the output file '{out}' (its lock '{lock}') is in "
                                   f"use by another forcetopo command (pid {os.getpid()}")
    assert (out.read_bytes() if resume else out.exists()) == (before if resume else False)
    assert sorted(os.listdir(tmp_path)) == (["run.h5"] if resume else [])


def test_two_simulate_at_once_on_one_file_one_is_refused(tmp_path):
    """Two real processes: the first holds the lock while it runs; the second, with
    --overwrite, is refused instead of replacing the file under it."""
    out = tmp_path / "run.h5"
    first = subprocess.Popen([sys.executable, "-m", "forcetopo", "simulate", "--preset",
                              "poly-kinetic", "--n", "100", "--rho-max", "0.9", "--quiet",
                              "--out", str(out)], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    try:
        lock = tmp_path / ".run.h5.lock"
        for _ in range(600):
            if lock.exists() or first.poll() is not None:
                break
            subprocess.run(["sleep", "0.05"])
        assert first.poll() is None, first.communicate()
        second = _forcetopo("simulate", "--preset", "poly-kinetic", "--n", "100", "--rho-max",
                            "0.63", "--overwrite", "--quiet", "--out", out)
        lines = second.stderr.strip().splitlines()
        assert second.returncode == 2 and len(lines) == 1, second.stderr
        assert f"(its lock '{lock}')" in lines[0] and f"pid {first.pid}" in lines[0]
    finally:
        first.send_signal(signal.SIGTERM)
        first.communicate(timeout=300)
    assert first.returncode == 143  # stopped by us, checkpointed: resumable


@pytest.fixture(scope="module")
def exported(tiny_reproduction, tmp_path_factory):
    from forcetopo.reproduce.export import export_reproduction

    out = tmp_path_factory.mktemp("write-errors-export") / "tiny"
    export_reproduction(tiny_reproduction, out, resamples=3)
    # one full redraw first, so that the kernels the figures compile are in Numba's cache:
    # under the tests' limits the figures must fail, not the cache's own writes
    warm = _redraw(out, tmp_path_factory.mktemp("write-errors-warm") / "figures")
    assert warm.returncode == 0, warm.stderr
    return out


def _redraw(exported, figures, **kw):
    return _forcetopo("reproduce", "--from-data", exported, "--figures-out", figures, **kw)


@pytest.mark.slow  # an export and a full redraw first (~50 s of CPU)
def test_reproduce_redrawing_on_a_full_disk_is_one_line(exported, tmp_path):
    figures = tmp_path / "figures"
    before = _files(exported)
    line = _error_line(_redraw(exported, figures, limit=1))
    assert f"'{figures}{os.sep}" in line and "File too large" in line
    assert not figures.exists() and _temporaries(tmp_path) == []
    assert _files(exported) == before  # the exported data is only read


@pytest.mark.slow  # an export and a full redraw first (~50 s of CPU)
def test_reproduce_redrawing_into_a_read_only_directory_is_one_line(exported, tmp_path):
    if not _can_mount_read_only(tmp_path):
        pytest.skip("cannot mount a directory read-only here (needs unshare -m)")
    figures = tmp_path / "figures"
    figures.mkdir()
    line = _error_line(_redraw(exported, figures, read_only=figures))
    assert f"'{figures}" in line and "Read-only file system" in line
    assert os.listdir(figures) == []


@pytest.mark.slow  # an export and a full redraw first (~50 s of CPU)
def test_a_second_reproduce_redrawing_into_one_directory_is_refused(exported, tmp_path):
    figures = tmp_path / "figures"
    with DirectoryLock(figures, what="output directory"):
        proc = _redraw(exported, figures)
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2 and len(lines) == 1, proc.stderr
        assert f"'{figures}' is in use by another forcetopo command (pid {os.getpid()}" in lines[0]
        assert sorted(os.listdir(figures)) == [".lock"]


def test_a_lock_cut_short_by_a_file_size_limit_is_not_kept(tmp_path, monkeypatch):
    """``os.write`` under RLIMIT_FSIZE writes what fits and returns the count: such a lock
    names no holder, so it would never be released; it is removed and nothing is locked."""
    real = os.write
    monkeypatch.setattr(os, "write", lambda fd, data: real(fd, data[:1]))
    with DirectoryLock(tmp_path, what="output directory") as lock:
        assert lock.holder is None and not (tmp_path / ".lock").exists()
    assert os.listdir(tmp_path) == []


def test_an_unwritable_out_is_an_io_error_naming_it_and_a_file_is_bad_input(tmp_path,
                                                                          monkeypatch):
    import errno

    from forcetopo.cli._photo_flags import check_out_dir, out_write_error
    from forcetopo.errors import InputError

    (tmp_path / "file").write_text("x")
    with pytest.raises(InputError, match="exists and is not a directory"):
        check_out_dir(str(tmp_path / "file"))
    monkeypatch.setattr(os, "access", lambda path, mode: False)
    with pytest.raises(OSError) as info:
        check_out_dir(str(tmp_path / "new" / "out"))
    assert info.value.filename == str(tmp_path) and not isinstance(info.value, InputError)
    assert info.value.errno in (errno.EACCES, errno.EROFS)
    named = out_write_error("out", OSError(errno.ENOSPC, "No space left on device",
                                           "out/betti.csv"))
    assert (named.errno, named.filename) == (errno.ENOSPC, "out/betti.csv")
    assert out_write_error("out", OSError(errno.EFBIG, "File too large")).filename == "out"


def test_what_each_command_locks():
    from argparse import Namespace

    from forcetopo.cli._output_lock import output_of

    assert output_of(Namespace(command="simulate", out="a/run.h5", resume=None)) == "a/run.h5"
    assert output_of(Namespace(command="simulate", out=None, resume="b.h5")) == "b.h5"
    assert output_of(Namespace(command="analyze", out="res")) == "res"
    redraw = dict(command="reproduce", from_data="data", figures_out="figs", no_figures=False)
    assert output_of(Namespace(**redraw)) == "figs"
    assert output_of(Namespace(**{**redraw, "no_figures": True})) is None
    # a reproduction run takes the lock of its --out itself
    assert output_of(Namespace(command="reproduce", from_data=None, out="runs")) is None
    assert output_of(Namespace(command="ensemble", out="ens")) is None
