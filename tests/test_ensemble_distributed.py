"""The Dask backend on a real LocalCluster (scheduler + two worker processes on loopback):
the same reduced numbers as the local pool, and a worker killed mid-realization survived."""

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
