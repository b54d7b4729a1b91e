"""One boundary for I/O in every command: a full disk (a file-size limit on the command's own
process, RLIMIT_FSIZE), a damaged input or a second writer on the same output gives one
``Error:`` line naming the file, no traceback, and leaves no temporary file behind."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from forcetopo.ensemble.lock import DirectoryLock

from run_cases import sample_run_file

DATA = Path(__file__).with_name("data")

#: Run ``forcetopo.cli.main`` with a file-size limit [bytes] on this process and its children.
_LIMITED = textwrap.dedent("""
    import resource, sys
    limit = int(sys.argv[1])
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    from forcetopo.cli import main
    sys.exit(main(sys.argv[2:]))
""")

TINY_RUN = ["--n", "100", "--vc", "2e-3", "--rho-max", "0.72", "--rho-step", "0.01",
            "--exposure", "100", "--flush-seconds", "0"]


def _limited(limit, *args, cwd=None):
    return subprocess.run([sys.executable, "-c", _LIMITED, str(limit), *map(str, args)],
                          capture_output=True, text=True, timeout=300, cwd=cwd)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "forcetopo", *map(str, args)],
                          capture_output=True, text=True, timeout=300)


def _one_error_line(proc, code=1):
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == code and len(lines) == 1, proc.stderr
    assert lines[0].startswith("Error: ") and "Traceback" not in proc.stderr
    return lines[0]


def _leftovers(directory):
    return [p.name for p in Path(directory).rglob("*") if ".tmp-" in p.name]


@pytest.fixture(scope="module")
def compiled(tmp_path_factory):
    """The engine's kernels compiled and cached before a limited process needs them (a
    limited process cannot write the compiler cache)."""
    from forcetopo.simulate.config import build_config
    from forcetopo.simulate.run import simulate

    config = build_config(preset="poly-kinetic", overrides={"n": 100, "vc": 2e-3,
                                                               "rho_max": 0.63})
    simulate(config, tmp_path_factory.mktemp("warm") / "warm.h5", progress=False)


def test_simulate_on_a_full_disk_is_one_line_and_the_file_resumes(tmp_path, compiled):
    out = tmp_path / "run.h5"
    full = _limited(120_000, "simulate", "--preset", "poly-kinetic", *TINY_RUN, "--out", out)
    line = _one_error_line(full)
    assert f"cannot write '{out}'" in line and "File too large" in line
    assert "--resume" in line and _leftovers(tmp_path) == []
    again = _cli("simulate", "--resume", out)  # the file is intact as of its checkpoint
    assert again.returncode == 0, again.stderr


def test_import_on_a_full_disk_is_one_line_without_leftovers(tmp_path):
    out = tmp_path / "imported.h5"
    args = ["import", "table", "--particles", DATA / "yade" / "particles.csv",
            "--contacts", DATA / "yade" / "contacts.csv", "--box", "0,6,0,6",
            "--length-scale", "1", "--force-scale", "1", "--out"]
    warm = _cli(*args, tmp_path / "warm" / "imported.h5")  # kernels compiled and cached
    assert warm.returncode == 0, warm.stderr
    full = _limited(4_000, *args, out)
    line = _one_error_line(full)
    assert str(out) in line and "File too large" in line and "ulimit -f" in line
    assert not out.exists() and _leftovers(tmp_path) == []
    assert not (tmp_path / f".{out.name}.lock").exists()


def test_ensemble_that_cannot_write_its_manifest_is_one_line(tmp_path):
    out = tmp_path / "ens"
    full = _limited(1, "ensemble", "--preset", "poly-kinetic", "--n", "100",
                    "--realizations", "1", "--out", out)
    line = _one_error_line(full)
    assert str(out) in line and "File too large" in line
    assert _leftovers(tmp_path) == []


def test_analyze_on_a_full_disk_is_one_line(tmp_path):
    run = sample_run_file(tmp_path / "run.h5")
    out = tmp_path / "results"
    full = _limited(200, "analyze", run, "--out", out)
    line = _one_error_line(full)
    assert f"'{out}{os.sep}" in line and "File too large" in line  # the file under --out
    assert not out.exists()  # its lock and its directory are removed again
    assert _leftovers(tmp_path) == []


def test_a_flipped_byte_in_an_input_run_file_is_refused(tmp_path):
    import h5py

    run = sample_run_file(tmp_path / "run.h5")
    with h5py.File(run, "r") as f:
        offset = f["snapshots/00001/positions"].id.get_chunk_info(0).byte_offset
    with open(run, "r+b") as fh:
        fh.seek(offset + 3)
        byte = fh.read(1)
        fh.seek(offset + 3)
        fh.write(bytes([byte[0] ^ 0x40]))
    proc = _cli("analyze", run, "--out", tmp_path / "results")
    # analyze reports each input that failed on its own line, then the count
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    lines = [x for x in proc.stderr.splitlines() if x.startswith("Error: ")]
    assert lines[0].startswith(f"Error: {run}: ") and "is damaged" in lines[0]
    assert lines[-1] == "Error: 1 of 1 input(s) failed"
    assert not (tmp_path / "results" / "betti.csv").exists()


@pytest.mark.parametrize("command", ["analyze", "render"])
def test_a_second_writer_on_the_same_output_directory_is_refused(tmp_path, command):
    run = sample_run_file(tmp_path / "run.h5")
    out = tmp_path / "out"
    args = [run, "--out", out] if command == "analyze" else [f"{run}:1", "--out", out]
    with DirectoryLock(out, what="output directory"):  # another command writing there
        proc = _cli(command, *args)
        line = _one_error_line(proc, code=2)
        assert f"'{out}' is in use by another forcetopo command (pid {os.getpid()}" in line
        assert sorted(os.listdir(out)) == [".lock"]  # nothing written
    proc = _cli(command, *args)  # once it is done, the same command works
    assert proc.returncode == 0, proc.stderr
    assert not (out / ".lock").exists()
