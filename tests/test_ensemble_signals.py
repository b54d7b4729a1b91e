"""SIGINT and SIGTERM: every command prints one line and exits 130 / 143, whatever it is doing
when the signal arrives (its pool idle or busy, Python in a weakref callback)."""

import signal
import subprocess
import sys
import textwrap
import time

import pytest

from ensemble_cases import cli_flags, run_status

#: One realization that ends in a second and one that runs for a minute or more (vc = 1e-5:
#: it must still be running when the signal comes, on any machine): after the first, one of
#: the two pool processes is idle.
SWEEP_FLAGS = {"n": 150, "rho_max": 0.75, "rho_step": 0.01, "exposure": 100}


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_ensemble_with_an_idle_pool_process_prints_one_line(tmp_path, sig):
    out = tmp_path / "sw"
    args = [sys.executable, "-m", "forcetopo", "ensemble", "--preset", "poly-kinetic",
            *cli_flags(SWEEP_FLAGS), "--thresholds", "0:3:0.1", "--realizations", "1",
            "--workers", "2", "--sweep", "vc=0.002,0.00001", "--flush-seconds", "0",
            "--out", str(out)]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        fast = out / "vc=0.002" / "r0000.measures.h5"
        slow = out / "vc=1e-05" / "r0000.h5"
        deadline = time.monotonic() + 120
        while not (fast.exists() and (run_status(slow) or ("", 0))[1] >= 1):
            assert time.monotonic() < deadline and proc.poll() is None, proc.stderr.read()
            time.sleep(0.05)
        time.sleep(0.5)  # the first pool process is now idle, the other simulating
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 128 + sig, err
    line = _one_line(err)
    assert line.startswith(f"Interrupted by {signal.Signals(sig).name}: 1 of 2 realizations "
                           "done"), err
    assert run_status(slow)[0] == "interrupted"  # checkpointed


_CHURN = textwrap.dedent("""
    import sys, weakref, gc
    import forcetopo.cli.simulate as sim

    class Thing:
        pass

    def churn(args):
        # weakref callbacks run all the time: a signal often lands inside one of them
        print("ready", flush=True)
        while True:
            d = weakref.WeakValueDictionary()
            for _ in range(1000):
                t = Thing()
                d[id(t)] = t
                del t

    sim.run = churn
    from forcetopo.cli import main
    sys.exit(main(["simulate", "--out", sys.argv[1]]))
""")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_in_a_weakref_callback_is_one_line(tmp_path, sig):
    """The central handler of the CLI: 'Exception ignored in ... KeyboardInterrupt' is never
    printed, the command stops with one line and 128 + the signal's number."""
    for attempt in range(3):
        proc = subprocess.Popen([sys.executable, "-c", _CHURN, str(tmp_path / "x.h5")],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            assert proc.stdout.readline().strip() == "ready"
            time.sleep(0.2 + 0.1 * attempt)
            proc.send_signal(sig)
            _, err = proc.communicate(timeout=60)
        finally:
            proc.kill()  # never left running, whatever failed
        assert proc.returncode == 128 + sig, err
        assert _one_line(err) == f"Interrupted by {signal.Signals(sig).name}.", err


def test_exit_status_names():
    from forcetopo._signals import exit_status

    assert exit_status("SIGINT") == 130 and exit_status("SIGTERM") == 143


def test_deferred_signal_starts_the_next_loop_stopped():
    import os

    from forcetopo import _signals

    old = signal.getsignal(signal.SIGINT)
    try:
        _signals.defer_signals(("SIGINT",))
        os.kill(os.getpid(), signal.SIGINT)  # arrives with no loop watching: remembered
        time.sleep(0.01)
        assert _signals.pending_signal() == "SIGINT"
        with _signals.catch_signals() as stop:
            assert stop.signal == "SIGINT"
        assert _signals.pending_signal() == ""
        with _signals.catch_signals() as stop:
            assert stop.signal == ""
    finally:
        signal.signal(signal.SIGINT, old)


def test_reproduce_stopped_mid_ensemble_adds_one_line(tmp_path):
    """`forcetopo reproduce` (its plan printed first) stopped by SIGTERM while a realization
    simulates: one more line, naming the signal and how to continue, exit 143; the lock is
    released."""
    out = tmp_path / "repro"
    args = [sys.executable, "-m", "forcetopo", "reproduce", "--budget", "quick", "--out",
            str(out), "--data-out", str(tmp_path / "data"), "--workers", "1", "-q",
            "--no-figures"]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 240
        while not any((run_status(r) or ("", 0))[1] >= 1 for r in out.glob("**/r0*.h5")):
            assert time.monotonic() < deadline and proc.poll() is None, proc.stderr.read()
            time.sleep(0.05)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 143, err
    lines = err.strip().splitlines()
    assert lines[-1].startswith("Interrupted by SIGTERM: finished realizations are kept"), err
    assert "continue with: forcetopo reproduce --budget quick" in lines[-1]
    assert sum("Interrupted" in line for line in lines) == 1, err
    assert not any(word in err for word in ("Traceback", "Exception", "Error", "Warning")), err
    assert lines[0].startswith("budget quick:")  # the rest is the plan, printed at the start
    assert not list(out.glob("**/.lock"))
