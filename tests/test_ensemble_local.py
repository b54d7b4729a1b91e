"""The local process pool end to end on tiny ensembles: same numbers as serial runs, reruns
skip, growth, a worker killed mid-realization, failures retried then reported."""

import json
import shutil

import numpy as np
import pytest

from forcetopo.ensemble.run import run_ensemble
from forcetopo.ensemble.summary import read_summary
from forcetopo.ensemble.task import read_realization_measures, run_realization
from forcetopo.io import read_run

from ensemble_cases import (  # noqa: F401 - fixtures
    SLOW, THRESHOLDS, TINY, Killer, assert_measures_equal, assert_summaries_equal, serial_task,
    slow_serial, tiny_reference)


def test_pool_realizations_equal_serial_ones(tiny_reference, tmp_path):
    out = tiny_reference.out
    assert tiny_reference.done == [0, 1, 2] and not tiny_reference.failed
    for index in (0, 2):
        task = serial_task(TINY, tmp_path, index)
        assert run_realization(task).status == "done"
        assert_measures_equal(task.measures_path, out / f"r{index:04d}.measures.h5")
        a, b = read_run(task.run_path), read_run(out / f"r{index:04d}.h5")
        assert a.config == b.config and len(a.snapshots) == len(b.snapshots)
        assert np.array_equal(a.snapshots[-1].force, b.snapshots[-1].force)
    summary = read_summary(out)
    assert list(summary.reduction.indices) == [0, 1, 2] and summary.failed == {}
    assert np.all(summary.count["z"] == 3)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["seeds"] == list(summary.seeds)
    assert manifest["parameters"]["thresholds"] == THRESHOLDS.tolist()
    assert {v["status"] for v in manifest["status"].values()} == {"done"}
    assert not list(out.glob(".*"))  # no temp files or worker notes left


def test_rerun_skips_everything(tiny_reference, tmp_path):
    out = tmp_path / "copy"
    shutil.copytree(tiny_reference.out, out)
    result = run_ensemble(TINY, out, realizations=3, thresholds=THRESHOLDS, progress=False)
    assert result.complete and result.skipped == [0, 1, 2] and result.results == []
    assert_summaries_equal(out / "summary.h5", tiny_reference.summary)


def test_fewer_and_more_realizations(tiny_reference, tmp_path):
    out = tmp_path / "copy"
    shutil.copytree(tiny_reference.out, out)
    two = run_ensemble(TINY, out, realizations=2, thresholds=THRESHOLDS, progress=False)
    assert two.complete and list(read_summary(out).reduction.indices) == [0, 1]
    before = {p.name: p.stat().st_mtime_ns for p in out.glob("r000[0-2]*.h5")}
    four = run_ensemble(TINY, out, realizations=4, workers=1, thresholds=THRESHOLDS,
                        progress=False)
    assert four.complete and four.skipped == [0, 1, 2] and [r.index for r in four.results] == [3]
    assert before == {p.name: p.stat().st_mtime_ns for p in out.glob("r000[0-2]*.h5")}
    summary = read_summary(out)
    assert list(summary.reduction.indices) == [0, 1, 2, 3] and np.all(summary.count["z"] == 4)


def test_worker_killed_mid_realization_is_resumed(tmp_path, slow_serial):
    out = tmp_path / "ens"
    killer = Killer(out)
    killer.start()
    try:
        result = run_ensemble(SLOW, out, realizations=2, workers=2, thresholds=THRESHOLDS,
                              flush_seconds=0.0, progress=False)
    finally:
        killer.stop.set()
        killer.join()
    assert killer.victim is not None, "no realization was caught mid-run"
    assert result.complete and result.done == [0, 1], (result.failed, result.results)
    # only the killed realization is charged; it continued from a checkpoint
    assert result.attempts == {killer.victim: 1}, [(r.index, r.status, r.error)
                                                  for r in result.results]
    last = [r for r in result.results if r.index == killer.victim][-1]
    assert last.status == "done" and last.resumed_from_step > 0
    assert_measures_equal(out / f"r{killer.victim:04d}.measures.h5", slow_serial(killer.victim))
    summary = read_summary(out)
    assert list(summary.reduction.indices) == [0, 1] and np.all(summary.count["z"] == 2)


def test_failing_realization_is_retried_then_reported(tiny_reference, tmp_path):
    out = tmp_path / "copy"
    shutil.copytree(tiny_reference.out, out)
    (out / "r0001.measures.h5").unlink()
    (out / "r0001.measures.h5").mkdir()  # the measures file cannot be written there
    result = run_ensemble(TINY, out, realizations=3, retries=1, thresholds=THRESHOLDS,
                          progress=False)
    assert not result.complete and list(result.failed) == [1] and result.attempts == {1: 2}
    assert "IsADirectoryError" in result.failed[1]
    summary = read_summary(out)
    assert list(summary.reduction.indices) == [0, 2] and list(summary.failed) == [1]
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"]["1"]["status"] == "failed" and manifest["status"]["1"]["attempts"] == 2
    assert manifest["summary"]["failed"] == [1]


def test_numerical_blow_up_is_not_retried(tmp_path, monkeypatch):
    from forcetopo.simulate import run as run_module

    monkeypatch.setattr(run_module, "_ke_limit", lambda config, ke0: 1e-3 * ke0)
    task = serial_task(TINY, tmp_path, 0)
    result = run_realization(task)
    assert result.status == "failed" and not result.retryable
    assert "kinetic energy" in result.error and "snapshots written so far" in result.error
    again = run_realization(task)  # the run file says failed: refused, not recomputed
    assert again.status == "failed" and not again.retryable and "failed" in again.error


def test_measures_file_reads_back(tiny_reference):
    rec = read_realization_measures(tiny_reference.out / "r0001.measures.h5")
    assert rec.index == 1 and rec.values["b0"].shape == (len(rec.rho_target), len(THRESHOLDS))
    assert rec.values["spans_x"].dtype == np.bool_
    assert rec.attrs["friction"] == "kinetic" and rec.attrs["sim_seconds"] > 0


def test_manifest_is_strict_json_and_its_rho_c_match_the_summary(tiny_reference):
    def no_nan(constant):
        raise ValueError(f"manifest.json holds {constant}, which strict JSON readers refuse")

    text = (tiny_reference.out / "manifest.json").read_text()
    manifest = json.loads(text, parse_constant=no_nan)
    summary = read_summary(tiny_reference.out)
    for name in ("rho_c_b0", "rho_c_z", "rho_c_z_no_rattlers"):
        stored, value = manifest["summary"][name], getattr(summary, name)
        assert (stored is None and value != value) or stored == value, name


def test_a_broken_pool_with_a_stopped_process_is_torn_down(tmp_path, monkeypatch):
    """One pool process killed and the other stopped (SIGSTOP): the pool breaks, and tearing
    it down neither waits for the stopped process for ever nor leaves it behind."""
    import os
    import signal
    import time

    from forcetopo.ensemble import local
    from forcetopo.ensemble.local import LocalPool
    from forcetopo.ensemble.task import RealizationTask

    from ensemble_cases import sleeping_runner

    monkeypatch.setattr(local, "TEARDOWN_SECONDS", 5.0)
    pool = LocalPool(2, runner=sleeping_runner)
    notes = [tmp_path / f".r{i:04d}.worker" for i in range(2)]
    futures = [pool.submit(RealizationTask(index=i, config={}, run_path="", measures_path="",
                                           worker_path=str(note), measure_params={}))
               for i, note in enumerate(notes)]
    deadline = time.monotonic() + 120
    while not all(n.exists() and n.read_text().strip() for n in notes):
        assert time.monotonic() < deadline, "the pool processes never started"
        time.sleep(0.1)
    noted = {int(n.read_text().split()[1]) for n in notes}
    pids = [pid for pid in pool._processes if pid in noted]  # in the order they started
    # the first-started process killed, the later one stopped: the executor sees the death
    # at once (the case of a stopped worker beside a dead one in a chaos run)
    killed, stopped = pids
    os.kill(stopped, signal.SIGSTOP)
    try:
        os.kill(killed, signal.SIGKILL)
        done = pool.wait(futures, timeout=60)
        assert done, "the pool did not notice the killed process"
        start = time.monotonic()
        lost, culprits = [], {}
        pid_of = {f: int(n.read_text().split()[1]) for f, n in zip(futures, notes)}
        for future in futures:
            try:
                pool.outcome(future)
            except local.WorkerLost as exc:
                lost.append(str(exc))
                culprits[str(pid_of[future])] = exc.culprit
        assert len(lost) == 2
        assert time.monotonic() - start < 30  # the teardown's 5 s, then SIGKILL
        # the killed process broke the pool; the stopped one was ended by the teardown
        assert culprits == {str(killed): True, str(stopped): False}, lost
        with pytest.raises(ProcessLookupError):
            os.kill(stopped, 0)  # ended, not left stopped
    finally:
        try:
            os.kill(stopped, signal.SIGKILL)
        except OSError:
            pass
        pool.close(cancel=True)


def _lost_culprits(runner, workers, tasks, tmp_path, *, kill_first_noted=False):
    """Run ``tasks`` sleeping/dying tasks on a LocalPool of ``workers``; the culprit flag of
    each task's WorkerLost once the pool breaks (killing the first noted process if asked)."""
    import os
    import signal
    import time

    from forcetopo.ensemble import local
    from forcetopo.ensemble.local import LocalPool
    from forcetopo.ensemble.task import RealizationTask

    pool = LocalPool(workers, runner=runner)
    notes = [tmp_path / f".r{i:04d}.worker" for i in range(tasks)]
    futures = [pool.submit(RealizationTask(index=i, config={}, run_path="", measures_path="",
                                           worker_path=str(note), measure_params={}))
               for i, note in enumerate(notes)]
    try:
        if kill_first_noted:
            deadline = time.monotonic() + 120
            while not all(n.exists() and n.read_text().strip() for n in notes[:workers]):
                assert time.monotonic() < deadline, "the pool processes never started"
                time.sleep(0.1)
            os.kill(int(notes[0].read_text().split()[1]), signal.SIGKILL)
        deadline = time.monotonic() + 120
        pending = set(futures)
        while pending:
            assert time.monotonic() < deadline, "the pool did not break"
            pending -= pool.wait(list(pending), timeout=1.0)
        culprit = {}
        for i, future in enumerate(futures):
            with pytest.raises(local.WorkerLost) as lost:
                pool.outcome(future)
            culprit[i] = lost.value.culprit
        return culprit
    finally:
        pool.close(cancel=True)


def test_a_task_not_started_when_another_broke_the_pool_is_not_charged(tmp_path):
    """One process, two tasks: the running one's process is killed while the other waits
    unstarted (no note). Only the killed one broke the pool."""
    from ensemble_cases import sleeping_runner

    assert _lost_culprits(sleeping_runner, 1, 2, tmp_path, kill_first_noted=True) == {
        0: True, 1: False}


def test_processes_that_die_before_noting_anything_are_all_charged(tmp_path):
    """Every process dies at once without a note (a script without a ``__main__`` guard):
    nobody else is to blame, so each task is charged (and the ensemble does not retry for
    ever)."""
    from ensemble_cases import dying_runner

    assert _lost_culprits(dying_runner, 2, 2, tmp_path) == {0: True, 1: True}


def test_a_process_the_teardown_had_to_kill_is_not_charged(tmp_path, monkeypatch):
    """Two running tasks; one process is killed, the other ignores the pool's SIGTERM (busy,
    e.g. compiling) until the teardown kills it: only the first broke the pool."""
    from forcetopo.ensemble import local

    from ensemble_cases import stubborn_runner

    monkeypatch.setattr(local, "TEARDOWN_SECONDS", 2.0)
    assert _lost_culprits(stubborn_runner, 2, 2, tmp_path, kill_first_noted=True) == {
        0: True, 1: False}


@pytest.mark.parametrize("which", [0, 1])
def test_the_death_of_any_pool_process_is_seen(tmp_path, which):
    """Killing the process of either task breaks the pool at once (a process started after
    the executor's manager thread began to wait was not watched)."""
    import os
    import signal
    import time

    from forcetopo.ensemble.local import LocalPool
    from forcetopo.ensemble.task import RealizationTask

    from ensemble_cases import sleeping_runner

    pool = LocalPool(2, runner=sleeping_runner)
    notes = [tmp_path / f".r{i:04d}.worker" for i in range(2)]
    futures = [pool.submit(RealizationTask(index=i, config={}, run_path="", measures_path="",
                                           worker_path=str(note), measure_params={}))
               for i, note in enumerate(notes)]
    try:
        deadline = time.monotonic() + 120
        while not all(n.exists() and n.read_text().strip() for n in notes):
            assert time.monotonic() < deadline, "the pool processes never started"
            time.sleep(0.1)
        os.kill(int(notes[which].read_text().split()[1]), signal.SIGKILL)
        done, pending = set(), set(futures)
        deadline = time.monotonic() + 30  # the runners sleep for 120 s
        while pending and time.monotonic() < deadline:
            new = pool.wait(list(pending), timeout=1.0)
            done |= new
            pending -= new
        assert not pending, "the pool did not see its process die"
    finally:
        pool.close(cancel=True)
