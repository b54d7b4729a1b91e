"""A full disk in the middle of an ensemble: one line naming the file, exit 1, the last good
checkpoint kept, and the same command resumes once there is space. The disk is made "full"
with a file-size limit (RLIMIT_FSIZE) on the command's process tree: no root, nothing
system-wide."""

import resource
import subprocess
import sys
import textwrap

import h5py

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
