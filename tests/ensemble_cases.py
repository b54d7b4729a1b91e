"""Tiny ensembles shared by the ensemble tests (local pool, Dask, CLI).

``TINY`` realizations take well under a second each; ``SLOW`` ones a second or two with a
snapshot (and checkpoint) written every few hundred milliseconds, long enough to be killed or
interrupted in the middle.
"""

import os
import signal
import threading
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from forcetopo.ensemble.run import run_ensemble
from forcetopo.ensemble.summary import read_summary
from forcetopo.simulate.config import build_config

THRESHOLDS = np.round(np.arange(0.0, 3.0 + 1e-9, 0.1), 10)

TINY_FLAGS = {"n": 100, "vc": 2e-3, "rho_max": 0.75, "rho_step": 0.01, "exposure": 100}
TINY = build_config(preset="poly-kinetic", overrides=TINY_FLAGS)

SLOW_FLAGS = {"n": 150, "vc": 2.5e-4, "rho_max": 0.75, "rho_step": 0.01, "exposure": 100}
SLOW = build_config(preset="poly-kinetic", overrides=SLOW_FLAGS)


def cli_flags(flags):
    return [x for k, v in flags.items() for x in ("--" + k.replace("_", "-"), str(v))]


def assert_summaries_equal(a, b):
    """Two summaries (paths or EnsembleSummary) hold the same numbers bit for bit."""
    a = read_summary(a) if isinstance(a, (str, Path)) else a
    b = read_summary(b) if isinstance(b, (str, Path)) else b
    assert np.array_equal(a.reduction.indices, b.reduction.indices)
    assert np.array_equal(a.seeds, b.seeds)
    assert set(a.mean) == set(b.mean)
    for key in a.mean:
        for table in ("mean", "std", "count"):
            x, y = getattr(a, table)[key], getattr(b, table)[key]
            assert np.array_equal(x, y, equal_nan=True), (table, key)
    for name in ("fm", "b0_at_fm", "percolation_threshold", "rho_target"):
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name
    for name in ("rho_c_b0", "rho_c_z", "rho_c_z_no_rattlers"):
        x, y = getattr(a, name), getattr(b, name)
        assert x == y or (x != x and y != y), name


def assert_measures_equal(path_a, path_b):
    with h5py.File(path_a) as fa, h5py.File(path_b) as fb:
        assert np.array_equal(fa["rho_target"][()], fb["rho_target"][()])
        assert set(fa["measures"]) == set(fb["measures"])
        for key in fa["measures"]:
            assert np.array_equal(fa["measures"][key][()], fb["measures"][key][()],
                                  equal_nan=True), key


def run_status(path):
    """(status, snapshots) of a run file, or None while it does not exist / is being replaced."""
    try:
        with h5py.File(path, "r") as f:
            status = f.attrs.get("status")
            return (status.decode() if isinstance(status, bytes) else status,
                    len(f["snapshots"]))
    except (OSError, KeyError):
        return None


def wait_for_running_realization(root, *, snapshots=3, timeout=120.0, stop=None):
    """Index of the first realization in ``root`` whose run is running with at least
    ``snapshots`` snapshots written (None on timeout or when ``stop`` is set)."""
    root = Path(root)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not (stop and stop.is_set()):
        for path in sorted(root.glob("r[0-9][0-9][0-9][0-9].h5")):
            state = run_status(path)
            if state and state[0] == "running" and state[1] >= snapshots:
                return int(path.stem[1:])
        time.sleep(0.01)
    return None


class Killer(threading.Thread):
    """Kill (SIGKILL) the process working on the first realization found mid-run in ``root``;
    ``victim`` is its index, ``pid`` the process killed."""

    def __init__(self, root, *, snapshots=3):
        super().__init__(daemon=True)
        self.root, self.snapshots = Path(root), snapshots
        self.victim = self.pid = None
        self.stop = threading.Event()

    def run(self):
        index = wait_for_running_realization(self.root, snapshots=self.snapshots, stop=self.stop)
        if index is None:
            return
        note = self.root / f".r{index:04d}.worker"
        try:
            pid = int(note.read_text().split()[1])
        except (OSError, ValueError, IndexError):
            return
        os.kill(pid, signal.SIGKILL)
        self.victim, self.pid = index, pid


#: Results shared by every test module that imports the fixtures below (a fixture imported
#: into several modules is set up once per module; this keeps the work to once per test run).
_CACHE = {}


@pytest.fixture(scope="session")
def tiny_reference(tmp_path_factory):
    """A 3-realization TINY ensemble run on the local pool (2 processes)."""
    if "tiny" not in _CACHE:
        out = tmp_path_factory.mktemp("tiny") / "ens"
        result = run_ensemble(TINY, out, realizations=3, workers=2, thresholds=THRESHOLDS,
                              progress=False)
        assert result.complete, (result.failed, result.interrupted)
        _CACHE["tiny"] = result
    return _CACHE["tiny"]


def serial_task(config, out, index, *, seed=0):
    """The RealizationTask an ensemble of ``config`` (root ``seed``) gives realization
    ``index``, with its files in ``out``."""
    from forcetopo.ensemble.run import measure_parameters
    from forcetopo.ensemble.seeds import realization_seeds
    from forcetopo.ensemble.task import RealizationTask

    out = Path(out)
    stem = f"r{index:04d}"
    return RealizationTask(
        index=index, config=config.replace(seed=realization_seeds(seed, index + 1)[index]).to_dict(),
        run_path=str(out / f"{stem}.h5"), measures_path=str(out / f"{stem}.measures.h5"),
        worker_path=str(out / f".{stem}.worker"),
        measure_params=measure_parameters(thresholds=THRESHOLDS))


@pytest.fixture(scope="session")
def slow_serial(tmp_path_factory):
    """``slow_serial(index)``: the measures file of SLOW realization ``index`` computed in this
    process without interruption (the reference for killed and interrupted runs)."""
    from forcetopo.ensemble.task import run_realization

    if "slow" in _CACHE:
        return _CACHE["slow"]
    out = tmp_path_factory.mktemp("slow-serial")
    cache = {}

    def measures(index):
        if index not in cache:
            task = serial_task(SLOW, out, index)
            result = run_realization(task)
            assert result.status == "done", result.error
            cache[index] = task.measures_path
        return cache[index]

    _CACHE["slow"] = measures
    return measures


def stuck_once(task):
    """A pool runner: the first attempt at realization 0 starts, shows progress once and
    then loops forever without any (a worker stuck in a loop); every other attempt is the
    real one."""
    from forcetopo.ensemble.heartbeat import Beating
    from forcetopo.ensemble.task import run_realization

    marker = Path(task.worker_path).with_name(".stuck-once")
    if task.index == 0 and not marker.exists():
        marker.touch()
        beating = Beating(task.worker_path, task.token, 0.0)
        beating.start()
        beating.beat()  # some progress, then none
        while True:
            pass
    return run_realization(task)


def sleeping_runner(task):
    """A pool runner that notes its process and sleeps (a long realization)."""
    Path(task.worker_path).write_text(f"host {os.getpid()} token\n")
    time.sleep(120)


def dying_runner(task):
    """A pool runner whose process dies at once, before it notes anything (as a script
    without a ``__main__`` guard does)."""
    os._exit(3)


def stubborn_runner(task):
    """A pool runner that ignores SIGTERM, notes its process and sleeps (a process busy in
    compiled code when its pool is torn down)."""
    import signal

    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    sleeping_runner(task)
