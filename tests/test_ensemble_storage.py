"""A full disk in the middle of an ensemble: one line naming the file, exit 1, the last good
checkpoint kept, and the same command resumes once there is space. The disk is made "full"
with a file-size limit (RLIMIT_FSIZE) on the command's process tree: no root, nothing
system-wide."""

import os
import resource
import subprocess
import sys
import textwrap

import h5py
import pytest

from ensemble_cases import SLOW_FLAGS, assert_measures_equal, cli_flags, slow_serial  # noqa: F401

ARGS = ["ensemble", "--preset", "poly-kinetic", *cli_flags(SLOW_FLAGS), "--thresholds",
        "0:3:0.1", "--realizations", "1", "--workers", "1", "--flush-seconds", "0"]

_LIMITED = textwrap.dedent("""
    import resource, sys
    limit = int(sys.argv[1])
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))  # this process and its children
    from forcetopo.cli import main
    sys.exit(main(sys.argv[2:]))
""")


def test_a_full_disk_stops_with_one_line_and_the_same_command_resumes(tmp_path, slow_serial):
    out = tmp_path / "ens"
    args = [*ARGS, "--out", str(out)]
    limit = 300_000  # bytes: the manifest fits, the run file outgrows it half-way
    full = subprocess.run([sys.executable, "-c", _LIMITED, str(limit), *args],
                          capture_output=True, text=True, timeout=300)
    assert full.returncode == 1, full.stderr
    lines = full.stderr.strip().splitlines()
    assert len(lines) == 1, full.stderr
    assert lines[0].startswith(f"Error: cannot write '{out / 'r0000.h5'}' (File too large)")
    assert "run the same command again" in lines[0]
    run = out / "r0000.h5"
    with h5py.File(run) as f:  # the last good checkpoint, intact
        assert f.attrs["status"] in ("running", "interrupted")
        step = int(f["checkpoint"].attrs["step"])
    assert step > 0
    assert not list(out.glob(".*tmp*"))  # no half-written leftovers
    again = subprocess.run([sys.executable, "-m", "forcetopo", *args], capture_output=True,
                           text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert "1/1 realizations done (0 before this run)" in again.stdout
    assert_measures_equal(out / "r0000.measures.h5", slow_serial(0))


def test_the_limit_is_the_test_processes_own():
    assert resource.getrlimit(resource.RLIMIT_FSIZE)[0] == resource.RLIM_INFINITY


# A directory that stops accepting writes mid-run. Tests run as root (here and in CI), where
# chmod does not stop writes; so the refusal is injected: a sitecustomize on PYTHONPATH makes
# every process of the command (the coordinator and its spawned pool process) refuse, with
# EACCES as the kernel would, what a directory without write permission refuses — creating,
# opening for writing, renaming, linking and removing files in it — from the moment a marker
# file appears. The real chmod variant below runs where it means something (not as root).
_REFUSING = textwrap.dedent('''
    import builtins, errno, io, os

    _DIR = os.path.realpath(os.environ["FORCETOPO_TEST_REFUSING_DIR"])
    _WHEN = os.environ["FORCETOPO_TEST_REFUSING_WHEN"]

    def _refused(path):
        if isinstance(path, int):
            return False
        path = os.path.realpath(os.fspath(path))
        return os.path.dirname(path) == _DIR and os.path.exists(_WHEN)

    def _deny(path):
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), os.fspath(path))

    def _wrap_open(real):
        def open(file, mode="r", *args, **kwargs):
            if any(c in mode for c in "wax+") and _refused(file):
                _deny(file)
            return real(file, mode, *args, **kwargs)
        return open

    builtins.open = io.open = _wrap_open(io.open)
    _os_open = os.open
    _WRITE = os.O_WRONLY | os.O_RDWR | os.O_CREAT | os.O_TRUNC | os.O_APPEND

    def _open(path, flags, *args, **kwargs):
        if flags & _WRITE and _refused(path):
            _deny(path)
        return _os_open(path, flags, *args, **kwargs)

    os.open = _open

    def _wrap_paths(real):
        def call(*paths, **kwargs):
            for p in paths:
                if _refused(p):
                    _deny(p)
            return real(*paths, **kwargs)
        return call

    for _name in ("replace", "rename", "link", "unlink", "remove", "mkdir", "rmdir"):
        setattr(os, _name, _wrap_paths(getattr(os, _name)))
''')


def _refusing_env(tmp_path, out):
    import os

    hooks = tmp_path / "hooks"
    hooks.mkdir()
    (hooks / "sitecustomize.py").write_text(_REFUSING)
    marker = tmp_path / "refuse-now"
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(hooks), env.get("PYTHONPATH")) if p)
    env["FORCETOPO_TEST_REFUSING_DIR"] = str(out)
    env["FORCETOPO_TEST_REFUSING_WHEN"] = str(marker)
    return env, marker


def _unwritable_mid_run(args, out, *, env=None, make_unwritable, make_writable):
    """Run the command; once its realization is running with a few snapshots on disk, make
    ``out`` unwritable. Returns the finished process and the step of the checkpoint that was
    on disk when the directory was made unwritable."""
    from ensemble_cases import run_status, wait_for_running_realization

    proc = subprocess.Popen([sys.executable, "-m", "forcetopo", *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        index = wait_for_running_realization(out, snapshots=3)
        assert index == 0, "the realization was not caught mid-run"
        with h5py.File(out / "r0000.h5") as f:
            before = int(f["checkpoint"].attrs["step"])
        make_unwritable()
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        make_writable()
    assert run_status(out / "r0000.h5")[0] == "running"  # not finished: stopped mid-run
    return proc, stderr, before


def _check_stopped_and_resumed(proc, stderr, before, out, args, slow_serial):
    assert proc.returncode == 1, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith(f"Error: cannot write '{out / 'r0000.h5'}' (Permission denied)")
    assert "make the directory writable" in lines[0] and "run the same command again" in lines[0]
    with h5py.File(out / "r0000.h5") as f:  # the last good checkpoint, intact
        assert int(f["checkpoint"].attrs["step"]) >= before > 0
        assert len(f["snapshots"]) >= 3
    assert not list(out.glob(".*tmp*"))  # no half-written leftovers
    assert not (out / "r0000.measures.h5").exists()
    again = subprocess.run([sys.executable, "-m", "forcetopo", *args], capture_output=True,
                           text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    # the stopped command could not remove its lock from the unwritable directory: taken over
    assert all("taking over its lock" in line for line in again.stderr.strip().splitlines())
    assert "1/1 realizations done (0 before this run)" in again.stdout
    assert_measures_equal(out / "r0000.measures.h5", slow_serial(0))  # the undisturbed numbers


def test_a_directory_unwritable_mid_run_stops_with_one_line_and_the_same_command_resumes(
        tmp_path, slow_serial):
    out = tmp_path / "ens"
    args = [*ARGS, "--out", str(out)]
    env, marker = _refusing_env(tmp_path, out)
    proc, stderr, before = _unwritable_mid_run(args, out, env=env, make_unwritable=marker.touch,
                                               make_writable=lambda: marker.unlink(
                                                   missing_ok=True))
    _check_stopped_and_resumed(proc, stderr, before, out, args, slow_serial)


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0,
                    reason="root writes whatever the permissions say")
def test_a_directory_chmodded_read_only_mid_run_stops_and_resumes(tmp_path, slow_serial):
    out = tmp_path / "ens"
    args = [*ARGS, "--out", str(out)]
    proc, stderr, before = _unwritable_mid_run(args, out,
                                               make_unwritable=lambda: out.chmod(0o555),
                                               make_writable=lambda: out.chmod(0o755))
    _check_stopped_and_resumed(proc, stderr, before, out, args, slow_serial)
