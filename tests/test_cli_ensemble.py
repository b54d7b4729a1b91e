"""``forcetopo ensemble`` as a user runs it (subprocesses): a run, a rerun, Ctrl-C and restart,
a sweep, and one-line errors for bad input."""

import contextlib
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from forcetopo.cli import main
from forcetopo.ensemble.distributed import connect
from forcetopo.ensemble.reduce import reduce_ensemble
from forcetopo.ensemble.summary import read_summary, write_summary
from forcetopo.ensemble.task import read_realization_measures
from forcetopo.errors import InputError

from ensemble_cases import (  # noqa: F401 - fixtures
    SLOW_FLAGS,
    TINY_FLAGS,
    assert_measures_equal,
    assert_summaries_equal,
    cli_flags,
    run_status,
    slow_serial,
    tiny_reference,
    wait_for_running_realization,
)

TINY_ARGS = ["--preset", "poly-kinetic", *cli_flags(TINY_FLAGS), "--thresholds", "0:3:0.1"]
SLOW_ARGS = ["--preset", "poly-kinetic", *cli_flags(SLOW_FLAGS), "--thresholds", "0:3:0.1",
             "--flush-seconds", "0"]


def _cli(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "forcetopo", "ensemble", *args],
                          capture_output=True, text=True, timeout=timeout)


def _main(capsys, *args):
    """Run the CLI in this process; (exit code, stderr)."""
    code = main(["ensemble", *args])
    return code, capsys.readouterr().err


def _assert_one_line_error(out, *patterns, code=2):
    assert out.returncode == code, out.stderr
    assert "Traceback" not in out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error: "), out.stderr
    for p in patterns:
        assert p in lines[0], (p, lines[0])


def test_run_rerun_and_a_different_command(tiny_reference, tmp_path, capsys):
    out = tmp_path / "ens"
    first = _cli(*TINY_ARGS, "--realizations", "3", "--workers", "2", "--out", str(out))
    assert first.returncode == 0, first.stderr
    assert first.stderr == ""  # no bar off a terminal
    assert "3/3 realizations done (0 before this run)" in first.stdout
    assert "rho_c(B0)=" in first.stdout
    assert_summaries_equal(out / "summary.h5", tiny_reference.summary)
    assert main(["ensemble", *TINY_ARGS, "--realizations", "3", "--out", str(out), "-q"]) == 0
    assert "(3 before this run)" in capsys.readouterr().out
    code, err = _main(capsys, *TINY_ARGS, "--realizations", "3", "--out", str(out), "--rp", "0.3")
    _assert_one_line_error(subprocess.CompletedProcess([], code, "", err), "made with rp=0.2",
                           "this command has rp=0.3", "rerun with --rp 0.2")
    code, err = _main(capsys, *TINY_ARGS, "--realizations", "3", "--out", str(out), "--seed", "9")
    _assert_one_line_error(subprocess.CompletedProcess([], code, "", err), "root_seed=0",
                           "--seed 0")


def _thresholds_as_parsed_before(text):
    """``forcetopo ensemble --thresholds`` as it was parsed before forcetopo.grids: ranges
    ``numpy.round(START + STEP * arange(count), 10)``, lists in the order given (an unsorted
    list was refused later, by the manifest's "strictly increasing" check)."""
    if ":" in text:
        start, stop, step = (float(s) for s in text.split(":"))
        count = int(np.floor((stop - start) / step + 1e-9)) + 1
        return np.round(start + step * np.arange(count), 10)
    return np.array([float(s) for s in text.split(",")], dtype=np.float64)


@pytest.mark.parametrize("spec", ["0:3:0.1", "0.05:2.95:0.15", "0,0.25,1.5"])
def test_an_ensemble_written_before_the_shared_grid_parser_resumes(tmp_path, capsys, spec):
    from forcetopo.ensemble.run import run_ensemble
    from forcetopo.simulate.config import build_config

    out = tmp_path / "ens"
    flags = [a for a in TINY_ARGS if a not in ("--thresholds", "0:3:0.1")]
    if spec == "0:3:0.1":  # one real ensemble, written with the thresholds of the old parser
        config = build_config(preset="poly-kinetic", overrides=TINY_FLAGS)
        run_ensemble(config, out, realizations=1, thresholds=_thresholds_as_parsed_before(spec),
                     progress=False)
        assert main(["ensemble", *flags, "--thresholds", spec, "--realizations", "1",
                     "--out", str(out), "-q"]) == 0
        assert "1/1 realizations done (1 before this run)" in capsys.readouterr().out
    # every grid the old parser accepted gives the same values, so the manifest matches
    from forcetopo.ensemble.layout import first_difference
    from forcetopo.ensemble.run import measure_parameters
    from forcetopo.grids import parse_grid

    before = measure_parameters(thresholds=_thresholds_as_parsed_before(spec))
    assert first_difference(before, measure_parameters(thresholds=parse_grid(spec))) is None


@contextlib.contextmanager
def _pool_ensemble_running(out):
    """``forcetopo ensemble --out OUT`` of two SLOW realizations on two workers, in a
    subprocess: yields the process, its arguments and the index of a realization that has
    written two snapshots; the process is killed on leaving."""
    args = [*SLOW_ARGS, "--realizations", "2", "--workers", "2", "--out", str(out)]
    proc = subprocess.Popen([sys.executable, "-m", "forcetopo", "ensemble", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        index = wait_for_running_realization(out, snapshots=2, timeout=120)
        assert index is not None
        yield proc, args, index
    finally:
        proc.kill()


def test_sigint_then_restart_gives_the_uninterrupted_result(tmp_path, slow_serial):
    out = tmp_path / "ens"
    with _pool_ensemble_running(out) as (proc, args, _):
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "Interrupted by SIGINT" in stderr and "continue with: forcetopo ensemble" in stderr
    assert "Traceback" not in stderr
    manifest = json.loads((out / "manifest.json").read_text())
    states = {v["status"] for v in manifest["status"].values()}
    assert "interrupted" in states and not (out / "summary.h5").exists()
    assert not [p for p in out.iterdir() if ".tmp-" in p.name]
    done = _cli(*args)
    assert done.returncode == 0, done.stderr
    assert "2/2 realizations done" in done.stdout
    # the same numbers as realizations computed without interruption
    records = {}
    for i in range(2):
        assert_measures_equal(out / f"r{i:04d}.measures.h5", slow_serial(i))
        records[i] = read_realization_measures(slow_serial(i))
    params = read_summary(out).parameters
    reference = reduce_ensemble(records, thresholds=np.asarray(params["thresholds"]),
                                force_bins=np.asarray(params["force_bins"]),
                                r_bins=np.asarray(params["r_bins"]))
    write_summary(tmp_path / "reference.h5", reference, parameters=params, realizations=2,
                  seeds=list(read_summary(out).seeds))
    assert_summaries_equal(out / "summary.h5", tmp_path / "reference.h5")


def test_sweep_makes_one_ensemble_per_value(tmp_path):
    out = tmp_path / "sweep"
    result = _cli(*TINY_ARGS, "--realizations", "1", "--sweep", "rp=0.1,0.3", "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert (out / "rp=0.1" / "summary.h5").exists() and (out / "rp=0.3" / "summary.h5").exists()
    table = (out / "sweep.csv").read_text().splitlines()
    assert table[0].startswith("rp,directory,used,failed,rho_c_b0") and len(table) == 3
    m = json.loads((out / "rp=0.3" / "manifest.json").read_text())
    assert m["parameters"]["config"]["rp"] == 0.3
    assert m["parameters"]["sweep"] == {"key": "rp", "value": 0.3}
    single = _cli(*TINY_ARGS, "--realizations", "1", "--out", str(out))
    _assert_one_line_error(single, "parameter sweep")
    # a value added later joins the table; the earlier values stay listed, in value order
    more = _cli(*TINY_ARGS, "--realizations", "1", "--sweep", "rp=0.2", "--out", str(out))
    assert more.returncode == 0, more.stderr
    table = (out / "sweep.csv").read_text().splitlines()
    assert [row.split(",")[:3] for row in table[1:]] == [
        ["0.1", "rp=0.1", "1"], ["0.2", "rp=0.2", "1"], ["0.3", "rp=0.3", "1"]]


@pytest.mark.parametrize("args,patterns", [
    (["--sweep", "rp"], ["--sweep 'rp' is malformed", "KEY=V1,V2"]),
    (["--sweep", "speed=1,2"], ["cannot sweep 'speed'"]),
    (["--sweep", "rp=0.1,x"], ["values of rp must be numbers"]),
    (["--sweep", "rp=0.1,0.1"], ["a value is repeated"]),
    (["--sweep", "rp=0.1,0.2", "--rp", "0.3"], ["both swept and set", "drop --rp"]),
    (["--thresholds", "0:4"], ["--thresholds '0:4'", "expected 3 numbers START:STOP:STEP"]),
    (["--thresholds", "nan,1"], ["--thresholds 'nan,1'", "must be finite"]),
    (["--thresholds", "0:4:0"], ["--thresholds '0:4:0'", "need STEP > 0"]),
    (["--thresholds", "0,x"], ["--thresholds '0,x' is not valid", "START:STOP:STEP"]),
    (["--realizations", "0"], ["realizations=0 is invalid"]),
    (["--workers", "0"], ["workers=0 is invalid"]),
    (["--retries", "-1"], ["retries=-1 is invalid"]),
    (["--resolution", "0"], ["resolution=0.0 is invalid"]),
    (["--rp", "1.5"], ["rp=1.5 is invalid"]),
    (["--scheduler", "127.0.0.1:8786"], ["not a scheduler address", "tcp://HOST:PORT"]),
    (["--scheduler", "tcp://127.0.0.1:9"], ["cannot reach a Dask scheduler", "dask scheduler"]),
    (["--scheduler", "tcp://127.0.0.1:9", "--workers", "2"], ["drop --workers"]),
])
def test_bad_input_is_one_line(tmp_path, capsys, args, patterns):
    out = tmp_path / "ens"
    code, err = _main(capsys, *TINY_ARGS, "--realizations", "2", "--out", str(out), *args)
    _assert_one_line_error(subprocess.CompletedProcess([], code, "", err), *patterns)
    assert not out.exists() or not any(p.suffix == ".h5" for p in out.iterdir())


def test_bad_input_as_a_subprocess(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    _assert_one_line_error(_cli(*TINY_ARGS, "--out", str(tmp_path)), "not an ensemble directory")
    _assert_one_line_error(_cli(*TINY_ARGS, "--out", str(tmp_path / "notes.txt")), "is a file")
    _assert_one_line_error(_cli(*TINY_ARGS, "--out", str(tmp_path / "e"), "--realizations", "x"),
                           "invalid int value: 'x'")


def test_missing_dask_is_a_one_line_hint(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import fails
    with pytest.raises(InputError, match=r"pip install 'forcetopo\[cluster\]'"):
        connect("tcp://127.0.0.1:8786")


def test_import_does_not_load_dask_and_help_is_light():
    code = ("import sys, forcetopo, forcetopo.ensemble, forcetopo.cli\n"
            "forcetopo.cli.build_parser()\n"
            "heavy = [m for m in ('dask', 'distributed', 'numba', 'h5py') if m in sys.modules]\n"
            "assert not heavy, heavy\n")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)
    helped = _cli("--help")
    assert helped.returncode == 0 and "--scheduler" in helped.stdout and "--sweep" in helped.stdout


def test_string_parameters_are_choices_and_sweepable():
    from forcetopo.cli import build_parser
    from forcetopo.cli.ensemble import _CHOICE_FIELDS, parse_sweep

    for name, choices in _CHOICE_FIELDS.items():
        flag = "--" + name.replace("_", "-")
        args = build_parser().parse_args(["ensemble", "--out", "x", flag, choices[-1]])
        assert getattr(args, name) == choices[-1]
        assert parse_sweep(f"{name}={','.join(choices)}") == (name, list(choices))
        with pytest.raises(InputError, match="is not a value of"):
            parse_sweep(f"{name}=nonsense")


def test_a_failed_realization_is_one_error_line_even_for_a_multi_line_reason(tmp_path):
    out = tmp_path / "fails"
    assert _cli(*TINY_ARGS, "--realizations", "1", "-q", "--out", str(out)).returncode == 0
    (out / "r0001.h5").mkdir()  # unreadable: h5py's reason spans two lines
    result = _cli(*TINY_ARGS, "--realizations", "2", "-q", "--out", str(out))
    _assert_one_line_error(result, "1 realization failed (1;", "r0001.h5",
                           "the summary uses the others", code=1)
    assert list(read_summary(out).reduction.indices) == [0]
    assert list(read_summary(out).failed) == [1]


def test_no_realization_finished_says_there_is_no_summary(tmp_path):
    out = tmp_path / "none"
    assert _cli(*TINY_ARGS, "--realizations", "1", "-q", "--out", str(out)).returncode == 0
    for name in ("r0000.h5", "r0000.measures.h5", "summary.h5", "summary.csv"):
        (out / name).unlink()
    (out / "r0000.h5").mkdir()
    result = _cli(*TINY_ARGS, "--realizations", "1", "-q", "--out", str(out))
    _assert_one_line_error(result, "no realization finished, so no summary was written", code=1)
    assert not (out / "summary.h5").exists()


@pytest.mark.parametrize("scheduler,says", [(None, "the running ones checkpointed"),
                                            ("tcp://127.0.0.1:8786", "finish there")])
def test_interruption_report_says_what_happens_to_running_realizations(tmp_path, capsys,
                                                                        scheduler, says):
    import argparse

    from forcetopo.cli.ensemble import _report
    from forcetopo.ensemble.run import EnsembleResult

    member = EnsembleResult(tmp_path, 4, done=[0], interrupted="SIGINT")
    code = _report([member], argparse.Namespace(scheduler=scheduler))
    err = capsys.readouterr().err
    assert code == 130 and says in err and "1 of 4 realizations done" in err


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie (exited, not yet reaped by init) counts as gone
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_pool_processes_checkpoint_and_exit_when_the_coordinator_is_killed(tmp_path, slow_serial):
    out = tmp_path / "ens"
    with _pool_ensemble_running(out) as (proc, args, index):
        pid = int((out / f".r{index:04d}.worker").read_text().split()[1])
        proc.kill()  # SIGKILL: no chance to tell its workers
        proc.communicate(timeout=60)
        deadline = time.monotonic() + 60
        while _alive(pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _alive(pid), "the pool process outlived its coordinator"
    status = run_status(out / f"r{index:04d}.h5")
    assert status is not None and status[0] == "interrupted"  # it wrote a checkpoint first
    done = _cli(*args)
    assert done.returncode == 0, done.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"][str(index)]["resumed_from_step"] > 0
    assert_measures_equal(out / f"r{index:04d}.measures.h5", slow_serial(index))
