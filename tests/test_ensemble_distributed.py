"""The Dask backend on a real LocalCluster (scheduler + two worker processes on loopback):
the same reduced numbers as the local pool, a worker killed mid-realization survived, and a
hung worker (stopped, or stuck in a loop) ended by its nanny and its realization resumed."""

import os

import numpy as np
import pytest

distributed = pytest.importorskip("distributed")

from forcetopo.ensemble.run import run_ensemble  # noqa: E402
from forcetopo.ensemble.summary import read_summary  # noqa: E402
from forcetopo.errors import InputError  # noqa: E402

from ensemble_cases import (  # noqa: E402,F401 - fixtures
    SLOW,
    THRESHOLDS,
    TINY,
    Killer,
    assert_measures_equal,
    assert_summaries_equal,
    slow_serial,
    stuck_once,
    tiny_reference,
)


@pytest.fixture(scope="module")
def client():
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                  host="127.0.0.1", dashboard_address=None,
                                  silence_logs=50) as cluster:
        with distributed.Client(cluster) as c:
            yield c


def test_cluster_gives_the_local_pool_numbers(client, tiny_reference, tmp_path):
    out = tmp_path / "dask"
    result = run_ensemble(TINY, out, realizations=3, client=client, thresholds=THRESHOLDS,
                          progress=False)
    assert result.complete and result.done == [0, 1, 2]
    workers = {r.worker for r in result.results}
    assert all(str(os.getpid()) not in w for w in workers)  # ran in the cluster's processes
    assert_summaries_equal(out / "summary.h5", tiny_reference.summary)
    for i in range(3):
        assert_measures_equal(out / f"r{i:04d}.measures.h5",
                              tiny_reference.out / f"r{i:04d}.measures.h5")


def test_killed_worker_is_replaced_and_the_realization_resumed(client, tmp_path, slow_serial):
    out = tmp_path / "dask-kill"
    killer = Killer(out)
    killer.start()
    try:
        result = run_ensemble(SLOW, out, realizations=3, client=client, thresholds=THRESHOLDS,
                              flush_seconds=0.0, progress=False)
    finally:
        killer.stop.set()
        killer.join()
    assert killer.victim is not None, "no realization was caught mid-run"
    assert result.complete and result.done == [0, 1, 2], (result.failed, result.results)
    finished = [r for r in result.results if r.index == killer.victim]
    assert len(finished) == 1 and finished[0].resumed_from_step > 0  # Dask reran it: resumed
    assert str(killer.pid) not in finished[0].worker
    assert_measures_equal(out / f"r{killer.victim:04d}.measures.h5", slow_serial(killer.victim))
    summary = read_summary(out)
    assert list(summary.reduction.indices) == [0, 1, 2] and np.all(summary.count["z"] == 3)


def test_workers_option_is_refused_with_a_client(client, tmp_path):
    with pytest.raises(InputError, match="drop workers"):
        run_ensemble(TINY, tmp_path / "x", realizations=1, workers=2, client=client,
                     progress=False)


def test_not_a_client_is_refused(tmp_path):
    with pytest.raises(InputError, match="not a dask.distributed Client"):
        run_ensemble(TINY, tmp_path / "x", realizations=1, client=object(), progress=False)


def test_relative_out_works_though_the_workers_have_another_directory(client, tmp_path,
                                                                      monkeypatch):
    # the cluster's worker processes were started in the test's original directory: a task
    # carrying "rel/r0000.h5" would write there (or fail), not under the coordinator's cwd
    monkeypatch.chdir(tmp_path)
    result = run_ensemble(TINY, "rel", realizations=1, client=client, thresholds=THRESHOLDS,
                          progress=False)
    assert result.complete, (result.failed, result.results)
    assert (tmp_path / "rel" / "r0000.measures.h5").exists()
    assert (tmp_path / "rel" / "summary.h5").exists()


def _signal_when_running(root, sig, caught, *, stop_worker=False):
    import signal as signals

    from forcetopo.ensemble.heartbeat import read_note
    from ensemble_cases import wait_for_running_realization

    index = wait_for_running_realization(root, snapshots=3)
    if index is None:
        return
    found = read_note(root / f".r{index:04d}.worker")
    caught.update(index=index, pid=found[1])
    if stop_worker:
        os.kill(found[1], signals.SIGSTOP)
    else:
        os.kill(os.getpid(), sig)


def test_ctrl_c_stops_the_tasks_running_on_the_cluster(client, tmp_path, slow_serial):
    """Dask cannot stop a running task; the heartbeat asks it to checkpoint and return, so
    nothing is left running that a rerun could submit a second time."""
    import signal as signals
    import threading
    import time

    from ensemble_cases import run_status

    out = tmp_path / "dask-int"
    caught = {}
    thread = threading.Thread(target=_signal_when_running,
                              args=(out, signals.SIGINT, caught), daemon=True)
    thread.start()
    result = run_ensemble(SLOW, out, realizations=2, client=client, thresholds=THRESHOLDS,
                          flush_seconds=0.0, progress=False)
    thread.join(timeout=5)
    assert caught and result.interrupted == "SIGINT"
    assert not list(out.glob(".r*.worker"))  # every task returned: none runs on
    assert run_status(out / f"r{caught['index']:04d}.h5")[0] == "interrupted"
    time.sleep(1.0)
    assert run_status(out / f"r{caught['index']:04d}.h5")[0] == "interrupted"  # still
    again = run_ensemble(SLOW, out, realizations=2, client=client, thresholds=THRESHOLDS,
                         flush_seconds=0.0, progress=False)
    assert again.complete, (again.failed, again.results)
    runs = [r for r in again.results if r.index == caught["index"]]
    assert len(runs) == 1 and runs[0].resumed_from_step > 0
    assert_measures_equal(out / f"r{caught['index']:04d}.measures.h5",
                          slow_serial(caught["index"]))


def _exists(pid):
    """The process runs (a zombie, ended but not yet reaped, counts as gone)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_a_stopped_dask_worker_is_ended_by_its_nanny(client, tmp_path, slow_serial,
                                                     monkeypatch):
    import signal as signals
    import threading

    from forcetopo.ensemble import heartbeat

    # the workers' kernels compiled (or loaded from Numba's cache) under the default grace,
    # so that the shortened grace below measures silence, not a first compilation
    warm = run_ensemble(TINY, tmp_path / "warm", realizations=2, client=client,
                        thresholds=THRESHOLDS, progress=False)
    assert warm.complete, (warm.failed, warm.results)
    monkeypatch.setattr(heartbeat, "STARTUP_SECONDS", 20.0)  # the coordinator's grace, shortened
    out = tmp_path / "dask-hung"
    caught = {}
    thread = threading.Thread(target=_signal_when_running, args=(out, None, caught),
                              kwargs={"stop_worker": True}, daemon=True)
    thread.start()
    try:
        result = run_ensemble(SLOW, out, realizations=2, client=client, thresholds=THRESHOLDS,
                              flush_seconds=0.0, progress=False, hang_seconds=10.0)
    finally:
        thread.join(timeout=5)
        if caught:
            try:
                os.kill(caught["pid"], signals.SIGKILL)
            except OSError:
                pass
    assert caught, "no realization was caught mid-run"
    import time

    deadline = time.monotonic() + 30
    while _exists(caught["pid"]) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _exists(caught["pid"])  # its nanny ended it
    victim = caught["index"]
    assert result.complete, (result.failed, result.results)
    assert result.attempts == {victim: 1}
    assert any(r.index == victim and "no progress" in r.error and "has been ended" in r.error
               for r in result.results)
    resumed = [r for r in result.results if r.index == victim and r.status == "done"]
    assert resumed and resumed[-1].resumed_from_step > 0  # from its checkpoint
    assert f":{caught['pid']}" not in resumed[-1].worker  # in another process
    assert_measures_equal(out / f"r{victim:04d}.measures.h5", slow_serial(victim))


def test_a_dask_worker_stuck_in_a_loop_is_ended(client, tmp_path, tiny_reference,
                                                monkeypatch):
    import functools

    from forcetopo.ensemble import distributed as backends

    monkeypatch.setattr(backends, "DaskBackend",
                        functools.partial(backends.DaskBackend, runner=stuck_once))
    out = tmp_path / "dask-loop"
    # 4 s without a beat: the stuck attempt, not a healthy one starved of CPU on a loaded
    # machine (its beats come every 0.8 s)
    result = run_ensemble(TINY, out, realizations=3, client=client, thresholds=THRESHOLDS,
                          progress=False, hang_seconds=4.0)
    assert result.complete, (result.failed, result.results)
    assert result.attempts == {0: 1}
    assert any(r.index == 0 and "no progress" in r.error for r in result.results)
    assert_summaries_equal(out / "summary.h5", tiny_reference.summary)


def test_a_nanny_kills_only_its_own_worker_process():
    """The kill sent to the nannies acts only in the nanny whose worker is that process on
    that host (it may be sent to every nanny of the cluster)."""
    import socket
    import subprocess
    import sys

    from forcetopo.ensemble.distributed import _kill

    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        class Nanny:
            pid = child.pid

        class OtherNanny:
            pid = child.pid + 1

        host = socket.gethostname()
        assert not _kill(host + "-elsewhere", child.pid, Nanny())
        assert not _kill(host, child.pid, OtherNanny())
        assert not _kill(host, child.pid, None)
        assert child.poll() is None
        assert _kill(host, child.pid, Nanny())
        assert child.wait(timeout=10) == -9
    finally:
        child.kill()
        child.wait()
