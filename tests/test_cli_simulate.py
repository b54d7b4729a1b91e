"""``forcetopo simulate`` / ``forcetopo demo`` as a user runs them (subprocesses), incl. signals."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from forcetopo.cli import main
from forcetopo.io import read_run, snapshot_count
from forcetopo.simulate.config import build_config
from forcetopo.simulate.run import simulate

FIELDS = ("positions", "radii", "velocities", "angular_velocities", "force", "force_instant",
          "contacts", "contact_normal_force", "contact_tangential_force", "wall_positions")

#: A run long enough (a few seconds) to be interrupted by a signal mid-way.
LONG = ["--n", "200", "--vc", "8e-4", "--seed", "4", "--exposure", "200",
        "--checkpoint-every", "3000", "--preset", "poly-static", "--flush-seconds", "0"]


def _cli(*args, cwd=None, timeout=300):
    return subprocess.run([sys.executable, "-m", "forcetopo", *args], capture_output=True,
                          text=True, timeout=timeout, cwd=cwd)


def _assert_one_line_error(out, *patterns):
    assert out.returncode == 2, out.stderr
    assert "Traceback" not in out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error: "), out.stderr
    for p in patterns:
        assert p in lines[0], (p, lines[0])


def _assert_runs_identical(a, b):
    assert len(a.snapshots) == len(b.snapshots)
    for x, y in zip(a.snapshots, b.snapshots):
        assert (x.rho, x.step, x.time) == (y.rho, y.step, y.time)
        for name in FIELDS:
            assert np.array_equal(getattr(x, name), getattr(y, name)), (name, x.step)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The LONG run, uninterrupted, through the API."""
    path = tmp_path_factory.mktemp("ref") / "ref.h5"
    flags = dict(zip(LONG[::2], LONG[1::2]))
    flags.pop("--flush-seconds")
    config = build_config(preset=flags.pop("--preset"), overrides={
        "n": int(flags["--n"]), "vc": float(flags["--vc"]), "seed": int(flags["--seed"]),
        "exposure": int(flags["--exposure"]), "checkpoint_every": int(flags["--checkpoint-every"])})
    simulate(config, path, progress=False)
    return read_run(path)


def test_simulate_writes_a_run_and_says_what_it_wrote(tmp_path):
    toml = tmp_path / "p.toml"
    toml.write_text("n = 40\nseed = 3\nrho_max = 0.64\n")
    out = _cli("simulate", "--preset", "mono-static", "--config", str(toml), "--seed", "5",
               "--vc", "5e-3", "--out", str(tmp_path / "r.h5"))
    assert out.returncode == 0, out.stderr
    assert "Traceback" not in out.stderr and "\r" not in out.stderr  # no bar without a TTY
    assert "r.h5: complete run of N=40 disks (preset mono-static), 5 snapshots" in out.stdout
    run = read_run(tmp_path / "r.h5")
    assert (run.config["n"], run.config["seed"], run.config["rp"], run.config["vc"]) == (
        40, 5, 0.0, 5e-3)
    assert run.config["kt"] == pytest.approx(0.8 * run.config["kn"])
    assert [round(s.rho_target, 3) for s in run.snapshots] == [0.62, 0.625, 0.63, 0.635, 0.64]


def test_every_config_field_has_a_flag():
    from forcetopo.cli import simulate as cli_simulate
    from forcetopo.simulate import config

    assert set(cli_simulate.FIELD_HELP) == set(config.FIELD_NAMES) - {"preset"}
    assert cli_simulate._INT_FIELDS == config._INT_FIELDS


@pytest.mark.parametrize(
    "args, pattern",
    [
        (["simulate", "--n", "abc"], "argument --n: invalid int value: 'abc'"),
        (["simulate", "--seed", "2.5"], "argument --seed: invalid int value: '2.5'"),
        (["simulate", "--vc", "fast"], "argument --vc: invalid float value: 'fast'"),
        (["simulate", "--walls", "round"], "argument --walls: invalid choice: 'round'"),
        (["simulate", "--box", "-0.5,3,-0.5,3"], "write it as --box=-0.5"),
        (["demo", "--n", "x"], "argument --n: invalid int value: 'x'"),
        (["simulate", "--speed", "3"], "unrecognized arguments: --speed 3"),
        (["demo", "--fast"], "unrecognized arguments: --fast"),
    ],
)
def test_unparsable_option_values_are_one_line_exit_2(capsys, args, pattern):
    with pytest.raises(SystemExit) as info:
        main([*args, "--out", "never.h5"])
    err = capsys.readouterr().err
    _assert_one_line_error(subprocess.CompletedProcess([], info.value.code, "", err), pattern,
                           f"see forcetopo {args[0]} --help")


def test_box_with_negative_values(tmp_path):
    csv = tmp_path / "one.csv"
    csv.write_text("1,1,0.5\n")
    out = _cli("simulate", "--init", str(csv), "--box=-0.5,2.5,-0.5,2.5", "--vc", "0",
               "--steps", "5", "--out", str(tmp_path / "b.h5"))
    assert out.returncode == 0, out.stderr
    assert read_run(tmp_path / "b.h5").attrs["initial_wall_positions"].tolist() == [
        -0.5, 2.5, -0.5, 2.5]


def test_open_box_run_from_csv(tmp_path):
    csv = tmp_path / "two.csv"
    csv.write_text("x,y,r,vx,vy,omega\n0,0,0.5,0.1,0,0\n1.5,0,0.5,-0.1,0,0\n")
    out = _cli("simulate", "--init", str(csv), "--walls", "none", "--steps", "200",
               "--every-steps", "50", "--out", str(tmp_path / "two.h5"))
    assert out.returncode == 0, out.stderr
    run = read_run(tmp_path / "two.h5")
    assert [s.step for s in run.snapshots] == [50, 100, 150, 200]
    assert run.config["n"] == 2 and run.attrs["walls"] == "none"


@pytest.mark.parametrize(
    "args, patterns",
    [
        (["--n", "-5"], ["n=-5 is invalid", "at least 1"]),
        (["--rp", "1.0"], ["rp=1.0 is invalid", "[0, 1)"]),
        (["--dt", "0.5"], ["dt=0.5 resolves a collision", "use dt <="]),
        (["--preset", "sandpile"], ["unknown preset 'sandpile'", "poly-kinetic"]),
        (["--box", "1,2,three,4", "--init", "x.csv"], ["--box '1,2,three,4' is malformed"]),
        (["--init", "missing.csv", "--walls", "none"], ["init file 'missing.csv' not found"]),
        (["--init", "overlap.csv", "--walls", "none"], ["disks 0 and 1 overlap by 0.5 d_ave"]),
        (["--config", "bad.toml"], ["unknown parameter 'speed' in config file"]),
        (["--resume", "r.h5", "--n", "5"], ["--resume continues with the parameters", "--n"]),
        (["--resume", "r.h5", "--overwrite", "--allow-overlap"],
         ["drop --allow-overlap, --overwrite"]),
        ([], ["give the output file with --out"]),
        (["--init", "overlap.csv", "--n", "5"], ["--n does not apply with --init"]),
        (["--walls", "snapshot"], ["--walls snapshot needs --init"]),
    ],
)
def test_bad_input_is_one_line_exit_2(tmp_path, monkeypatch, capsys, args, patterns):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "overlap.csv").write_text("0,0,0.5\n0.5,0,0.5\n")
    (tmp_path / "bad.toml").write_text("speed = 3\n")
    out_args = [] if (not args or "--resume" in args) else ["--out", "o.h5"]
    code = main(["simulate", *args, *out_args])
    err = capsys.readouterr().err
    _assert_one_line_error(subprocess.CompletedProcess([], code, "", err), *patterns)
    assert not (tmp_path / "o.h5").exists()


def test_bad_input_through_the_real_command(tmp_path):
    (tmp_path / "exists.h5").write_text("")
    _assert_one_line_error(_cli("simulate", "--n", "-3", "--out", "a.h5", cwd=tmp_path),
                           "n=-3 is invalid")
    _assert_one_line_error(_cli("simulate", "--box", "1,2", "--init", "a.csv", "--out", "a.h5",
                                cwd=tmp_path), "--box '1,2' is malformed")
    _assert_one_line_error(_cli("simulate", "--out", "exists.h5", cwd=tmp_path),
                           "exists; continue it with --resume")
    _assert_one_line_error(_cli("simulate", "--resume", "nothing.h5", cwd=tmp_path),
                           "run file 'nothing.h5' not found")


def _start(tmp_path, name):
    path = tmp_path / name
    proc = subprocess.Popen([sys.executable, "-m", "forcetopo", "simulate", *LONG, "--quiet",
                             "--out", str(path)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    return proc, path


def _wait_for_snapshots(proc, path, count, timeout=120):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        assert proc.poll() is None, "run ended before it could be interrupted: make LONG longer"
        try:
            if path.exists() and snapshot_count(path) >= count:
                return
        except Exception:  # noqa: BLE001 - the file is being created
            pass
        time.sleep(0.02)
    raise AssertionError("no snapshots appeared")


def test_sigterm_checkpoints_and_resume_is_bit_identical(tmp_path, reference):
    proc, path = _start(tmp_path, "part.h5")
    _wait_for_snapshots(proc, path, 3)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1, err  # --quiet: the one line and nothing else
    assert "Interrupted by SIGTERM" in err and f"--resume {path}" in err
    part = read_run(path)
    assert part.status == "interrupted"
    assert 3 <= len(part.snapshots) < len(reference.snapshots)
    resumed = _cli("simulate", "--resume", str(path), "--quiet", "--flush-seconds", "5")
    assert resumed.returncode == 0, resumed.stderr
    assert "complete run of N=200" in resumed.stdout
    _assert_runs_identical(reference, read_run(path))


def test_sigkill_leaves_a_readable_file_that_resumes(tmp_path, reference):
    proc, path = _start(tmp_path, "crash.h5")
    _wait_for_snapshots(proc, path, 2)
    time.sleep(0.05)
    proc.kill()
    proc.communicate(timeout=60)
    crashed = read_run(path)  # opens: never corrupt
    assert crashed.status == "running"
    k = len(crashed.snapshots)
    assert 2 <= k < len(reference.snapshots)
    _assert_runs_identical(
        type(reference)(reference.path, reference.config, reference.attrs, reference.snapshots[:k]),
        crashed,
    )
    resumed = _cli("simulate", "--resume", str(path), "--quiet")
    assert resumed.returncode == 0, resumed.stderr
    _assert_runs_identical(reference, read_run(path))
    assert not list(tmp_path.glob(".crash.h5.tmp-*"))  # a killed rewrite's copy is cleaned up


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs a pseudo-terminal")
def test_progress_bar_on_a_terminal_only(tmp_path):
    import pty

    pid, fd = pty.fork()
    if pid == 0:  # child: stdout/stderr are the terminal
        os.execvp(sys.executable, [sys.executable, "-m", "forcetopo", "simulate", "--n", "60",
                                   "--vc", "2e-3", "--out", str(tmp_path / "tty.h5")])
    chunks = []
    while True:
        try:
            data = os.read(fd, 4096)
        except OSError:
            break
        if not data:
            break
        chunks.append(data)
    _, status = os.waitpid(pid, 0)
    text = b"".join(chunks).decode(errors="replace")
    assert os.WEXITSTATUS(status) == 0, text
    assert "\r[" in text and "rho=0.6" in text and "Z=" in text and "steps/s" in text
    assert "ETA" in text
    assert "100.0% rho=0.9" in text  # the bar ends full
    # and with --quiet (or without a terminal, see the other tests) nothing is drawn
    quiet = _cli("simulate", "--n", "60", "--vc", "2e-3", "--quiet", "--out",
                 str(tmp_path / "q.h5"))
    assert "\r" not in quiet.stderr


@pytest.mark.slow
def test_default_demo(tmp_path):
    """The README's `forcetopo demo` (N=400; about a minute here, compile included)."""
    out = _cli("demo", "--quiet", cwd=tmp_path, timeout=600)
    assert out.returncode == 0, out.stderr
    demo = tmp_path / "forcetopo-demo"
    assert "57 snapshots" in out.stdout
    for name in ("fig1.png", "fig2.png"):
        assert f"{demo / name}" in out.stdout
        assert (demo / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    run = read_run(demo / "ensemble" / "r0000.h5")
    assert run.config["n"] == 400 and run.status == "complete"
    last = run.snapshots[-1]
    assert last.rho == pytest.approx(0.90, abs=1e-3) and last.contacts.shape[0] > 400
