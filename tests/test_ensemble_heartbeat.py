"""Hung workers: a realization that gives no heartbeat for its timeout has its worker ended,
resumes from its checkpoint elsewhere and is charged an attempt; the result is the undisturbed
one."""

import functools
import os
import signal
import threading

import pytest

import forcetopo.ensemble.run as run_module
from forcetopo.ensemble.heartbeat import (
    COST_N1000,
    HANG_FLOOR,
    MEASURES_EXPONENTS,
    MEASURES_N1000,
    STARTUP_SECONDS,
    Beating,
    HeartbeatWatch,
    Superseded,
    beat_interval,
    expected_seconds,
    hang_timeout,
    read_note,
    request_stop,
)
from forcetopo.ensemble.local import LocalPool
from forcetopo.ensemble.run import run_ensemble

from ensemble_cases import (  # noqa: F401 - fixtures
    SLOW,
    THRESHOLDS,
    TINY,
    assert_measures_equal,
    assert_summaries_equal,
    slow_serial,
    stuck_once,
    tiny_reference,
    wait_for_running_realization,
)


def test_default_timeout_follows_the_expected_cost():
    small = {"n": 2000, "vc": 1e-4}
    big = {"n": 20000, "vc": 1e-4}
    assert hang_timeout(small) == HANG_FLOOR
    assert hang_timeout(big) == pytest.approx(0.25 * expected_seconds(big))
    # more than a quarter of the simulation's own cost (N**1.5 from N = 1000)
    assert hang_timeout(big) > 0.25 * COST_N1000 * 20 ** 1.5
    slower = hang_timeout({"n": 20000, "vc": 5e-5})  # the simulation takes twice as long
    small_exp, large_exp = MEASURES_EXPONENTS  # the measures' term does not depend on vc
    measures = MEASURES_N1000 * 2.0 ** small_exp * 10.0 ** large_exp
    assert slower - hang_timeout(big) == pytest.approx(0.25 * (expected_seconds(big) - measures))
    assert beat_interval(hang_timeout(small)) == 5.0 and beat_interval(2.0) == 0.4


def test_watch_times_silence_from_the_last_change(tmp_path):
    now = [0.0]
    watch = HeartbeatWatch(clock=lambda: now[0])
    note = tmp_path / ".r0000.worker"
    assert watch.hung(note, "tok", 5.0) == 0.0  # not started yet: not hung
    beat = Beating(note, "tok", 0.0)
    beat.start()
    assert read_note(note)[2] == "tok"
    now[0] = 10.0
    assert watch.silent_for(note, "tok") == (0.0, False)  # first seen now, only started
    now[0] = 25.0
    assert watch.hung(note, "tok", 5.0) == 0.0  # starting up: STARTUP_SECONDS apply
    now[0] = 10.0 + STARTUP_SECONDS + 1
    assert watch.hung(note, "tok", 5.0) == STARTUP_SECONDS + 1
    beat.beat()
    assert watch.silent_for(note, "tok") == (0.0, True)
    now[0] += 6.0
    assert watch.hung(note, "tok", 5.0) == 6.0
    assert watch.hung(note, "another", 5.0) == 0.0  # a note of another attempt


def test_stop_and_end_orders_reach_only_their_attempt(tmp_path):
    note = tmp_path / ".r0000.worker"
    mine, other = Beating(note, "mine", 0.0), Beating(note, "other", 0.0)
    request_stop(note, "mine", "stop")
    assert mine.beat() == "SIGTERM" and other.beat() == ""
    request_stop(note, "mine", "end")
    with pytest.raises(Superseded):
        mine.beat()


def _stop_when_running(root, stopped):
    index = wait_for_running_realization(root, snapshots=3)
    if index is None:
        return
    pid = read_note(root / f".r{index:04d}.worker")[1]
    os.kill(pid, signal.SIGSTOP)
    stopped.update(index=index, pid=pid)


def test_a_stopped_worker_is_ended_and_its_realization_resumed(tmp_path, slow_serial,
                                                              monkeypatch):
    from forcetopo.ensemble import heartbeat

    monkeypatch.setattr(heartbeat, "STARTUP_SECONDS", 15.0)  # the coordinator's grace, shortened
    # The shortened grace holds for a worker that loads compiled kernels, not for one that
    # compiles them (a fresh checkout on a loaded machine takes longer than that, and a worker
    # ended while compiling leaves no cache for the next): the reference of realization 0,
    # computed here first, compiles and caches them.
    slow_serial(0)
    out = tmp_path / "ens"
    stopped = {}
    thread = threading.Thread(target=_stop_when_running, args=(out, stopped), daemon=True)
    thread.start()
    try:
        result = run_ensemble(SLOW, out, realizations=2, workers=2, thresholds=THRESHOLDS,
                              flush_seconds=0.0, progress=False, hang_seconds=10.0)
    finally:
        thread.join(timeout=5)
        if stopped:
            try:
                os.kill(stopped["pid"], signal.SIGKILL)  # never leave a stopped process behind
            except OSError:
                pass
    assert stopped, "no realization was caught mid-run"
    victim = stopped["index"]
    with pytest.raises(ProcessLookupError):
        os.kill(stopped["pid"], 0)  # it was ended
    assert result.complete, (result.failed, result.results)
    assert result.attempts == {victim: 1}  # charged to it alone
    hung = [r for r in result.results if "no progress" in r.error]
    assert all("has been ended" in r.error for r in hung)
    assert [r.index for r in hung] == [victim]
    resumed = [r for r in result.results if r.index == victim and r.status == "done"]
    assert resumed and resumed[-1].resumed_from_step > 0  # from its checkpoint
    assert_measures_equal(out / f"r{victim:04d}.measures.h5", slow_serial(victim))


def test_a_worker_stuck_in_a_loop_is_ended(tmp_path, tiny_reference, monkeypatch):
    monkeypatch.setattr(run_module, "LocalPool",
                        functools.partial(LocalPool, runner=stuck_once))
    out = tmp_path / "ens"
    # 4 s without a beat: the stuck attempt, not a healthy one starved of CPU on a loaded
    # machine (its beats come every 0.8 s)
    result = run_ensemble(TINY, out, realizations=3, workers=2, thresholds=THRESHOLDS,
                          progress=False, hang_seconds=4.0)
    assert result.complete, (result.failed, result.results)
    assert result.attempts == {0: 1}
    assert any(r.index == 0 and "no progress" in r.error for r in result.results)
    assert_summaries_equal(out / "summary.h5", tiny_reference.summary)


def test_a_rerun_waits_for_an_attempt_of_an_earlier_command(tmp_path, tiny_reference):
    """A realization still worked on by an attempt this command did not start (a Dask task of
    an interrupted command) is not submitted a second time until that attempt ends."""
    import subprocess
    import sys
    import time

    from forcetopo.ensemble.heartbeat import Beating

    out = tmp_path / "ens"
    out.mkdir()
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    note = out / ".r0000.worker"
    seen_run_file = []

    def earlier_attempt():
        from forcetopo._atomic import write_text_atomically

        beating = Beating(note, "earlier", 0.0)
        for _ in range(12):  # 3 s of progress by a live process, then it ends
            beating.beat()
            # the note names the live process, written whole (as a worker writes it): a
            # reader never sees it empty
            write_text_atomically(note, note.read_text().replace(f" {os.getpid()} ",
                                                                 f" {sleeper.pid} "))
            seen_run_file.append((out / "r0000.h5").exists())
            time.sleep(0.25)
        note.unlink()

    thread = threading.Thread(target=earlier_attempt, daemon=True)
    try:
        thread.start()
        while not seen_run_file:  # the earlier attempt runs before this command starts
            time.sleep(0.01)
        t0 = time.monotonic()
        result = run_ensemble(TINY, out, realizations=1, workers=1, thresholds=THRESHOLDS,
                              progress=False)
        elapsed = time.monotonic() - t0
    finally:
        thread.join(timeout=10)
        sleeper.kill()
        sleeper.wait()
    assert result.complete, (result.failed, result.results)
    assert elapsed >= 2.5  # the earlier attempt's remaining progress, at least
    assert seen_run_file and not any(seen_run_file)  # not started while the other worked
    assert_measures_equal(out / "r0000.measures.h5", tiny_reference.out / "r0000.measures.h5")


def test_a_replaced_attempt_stops_without_writing_even_when_signalled(tmp_path):
    """A stopped worker that was replaced, then resumed and signalled (an orphaned pool process
    ends itself with SIGTERM when it finds its coordinator gone) must not write its checkpoint
    over the run file its replacement works on: the loop's next look at its flag raises."""
    import time

    from forcetopo._signals import catch_signals, watching

    note = tmp_path / ".r0000.worker"
    beating = Beating(note, "old", 0.0)
    beating.start()
    request_stop(note, "old", "end")  # the coordinator replaced this attempt
    with watching(beating.poll), catch_signals() as stop:
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.05)  # the handler has set the flag
        with pytest.raises(Superseded):
            stop.signal
    other = Beating(note, "new", 0.0)
    other.start()
    with watching(other.poll), catch_signals() as stop:  # the replacement is not concerned
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.05)
        assert stop.signal == "SIGTERM"
