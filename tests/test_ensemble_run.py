"""The coordinator's bookkeeping with a scripted in-process backend: retries are bounded,
torn-down realizations are not charged, nothing is dropped or counted twice; progress line;
parameter checks."""

import io

import numpy as np
import pytest

from forcetopo.errors import InputError
from forcetopo.ensemble.local import WorkerLost
from forcetopo.ensemble.run import (
    EnsembleProgress,
    _drive,
    _Job,
    measure_parameters,
    sweep_configs,
)
from forcetopo.ensemble.task import RealizationResult, RealizationTask


class ScriptedBackend:
    """Each realization's attempts end as scripted: "done", "fail" (retryable), "final"
    (not retryable), "lost" (its process died), "torn" (torn down with the pool)."""

    capacity = 2

    def __init__(self, script):
        self.script = {i: list(s) for i, s in script.items()}
        self.submitted = []
        self.handles = {}

    def submit(self, task):
        handle = object()
        self.handles[handle] = task.index
        self.submitted.append(task.index)
        return handle

    def wait(self, handles, timeout):
        return set(list(handles)[:1])

    def outcome(self, handle):
        index = self.handles.pop(handle)
        what = self.script[index].pop(0)
        if what == "lost":
            raise WorkerLost("died", culprit=True)
        if what == "torn":
            raise WorkerLost("torn down", culprit=False)
        if what == "done":
            return RealizationResult(index, "done")
        return RealizationResult(index, "failed", retryable=(what == "fail"), error=what)

    def interrupt(self):
        pass


class FakeMember:
    def __init__(self):
        from forcetopo.ensemble.run import EnsembleResult

        self.result = EnsembleResult(out=None, realizations=0)

    def save(self):  # the manifest write
        pass


def _jobs(n):
    member = FakeMember()
    return [_Job(member, i, RealizationTask(i, {}, "", "", "", {})) for i in range(n)]


def _bar():
    return EnsembleProgress(1, enabled=False)


def test_retries_are_bounded_and_failures_kept():
    jobs = _jobs(4)
    backend = ScriptedBackend({0: ["done"], 1: ["fail", "fail", "done"],
                               2: ["fail", "fail", "fail"], 3: ["final"]})
    assert _drive(jobs, backend, retries=2, bar=_bar()) == ""
    states = [j.state for j in jobs]
    assert states == ["done", "done", "failed", "failed"]
    assert [j.attempts for j in jobs] == [0, 2, 3, 1]
    assert backend.submitted.count(2) == 3 and backend.submitted.count(3) == 1
    assert jobs[2].error == "fail" and jobs[3].error == "final"


def test_torn_down_realizations_are_not_charged_but_their_killers_are():
    jobs = _jobs(3)
    backend = ScriptedBackend({0: ["lost", "lost", "done"], 1: ["torn", "torn", "torn", "done"],
                               2: ["lost", "lost", "lost"]})
    _drive(jobs, backend, retries=2, bar=_bar())
    assert [j.state for j in jobs] == ["done", "done", "failed"]
    assert [j.attempts for j in jobs] == [2, 0, 3] and jobs[1].lost == 3
    assert "died" in jobs[2].error


def test_each_realization_is_done_once():
    jobs = _jobs(5)
    backend = ScriptedBackend({i: ["torn", "fail", "done"] for i in range(5)})
    _drive(jobs, backend, retries=1, bar=_bar())
    results = jobs[0].member.result.results
    done = [r.index for r in results if r.status == "done"]
    assert sorted(done) == list(range(5)) and len(done) == 5


def test_already_done_jobs_are_not_submitted():
    jobs = _jobs(3)
    jobs[1].state = "done"
    backend = ScriptedBackend({0: ["done"], 2: ["done"]})
    _drive(jobs, backend, retries=0, bar=_bar())
    assert sorted(backend.submitted) == [0, 2]


def test_progress_line():
    t = [0.0]
    bar = EnsembleProgress(4, start=1, enabled=True, stream=io.StringIO(), clock=lambda: t[0])
    t[0] = 60.0
    line = bar.line(1.5, {"done": 1, "running": 2, "failed": 0, "stopping": ""})
    assert line.startswith("[") and "1/4 realizations" in line and "2 running" in line
    assert "failed" not in line and "ETA 5m00s" in line  # 0.5 realization per minute, 2.5 left
    quiet = io.StringIO()
    EnsembleProgress(4, stream=quiet).update(2, force=True, done=2)
    assert quiet.getvalue() == ""  # not a terminal


def test_measure_parameters():
    p = measure_parameters(thresholds=[0, 0.5, 1], resolution=20, min_hole_area=3)
    assert p["thresholds"] == [0.0, 0.5, 1.0] and p["resolution"] == 20.0
    assert p["min_hole_area"] == 3 and len(p["force_bins"]) > 2
    for kwargs, match in [({"thresholds": [1, 0]}, "strictly increasing"),
                          ({"thresholds": [0, np.nan]}, "finite"),
                          ({"resolution": -1}, "resolution=-1"),
                          ({"min_hole_area": 1.5}, "min_hole_area"),
                          ({"r_bins": [1.0]}, "at least 2")]:
        with pytest.raises(InputError, match=match):
            measure_parameters(**kwargs)


def test_sweep_configs_follow_the_preset():
    configs = sweep_configs("kn", [4.0, 8.0], preset="poly-static", overrides={"n": 50})
    assert [c.kn for c in configs] == [4.0, 8.0]
    assert [c.kt for c in configs] == pytest.approx([3.2, 6.4])  # kt = 0.8 kn each
    assert all(c.n == 50 for c in configs)
    with pytest.raises(InputError, match="cannot sweep 'seed'"):
        sweep_configs("seed", [1, 2])
    with pytest.raises(InputError, match="at least one value"):
        sweep_configs("rp", [])


def test_manifest_from_before_a_field_existed_still_matches(tmp_path):
    import json

    from forcetopo.ensemble.layout import EnsembleLayout, open_ensemble
    from forcetopo.ensemble.run import _normalize_parameters
    from forcetopo.ensemble.task import canonical_config
    from forcetopo.simulate.config import SimulationConfig

    config = SimulationConfig(n=50).to_dict()
    config.pop("seed")
    params = {"config": config, "root_seed": 0}
    layout = EnsembleLayout(tmp_path)
    open_ensemble(layout, params, realizations=1, seeds=[1], forcetopo_version="0.1.0")
    manifest = json.loads(layout.manifest.read_text())
    del manifest["parameters"]["config"]["check_every"]  # as if written before it existed
    layout.manifest.write_text(json.dumps(manifest))
    open_ensemble(layout, params, realizations=1, seeds=[1], forcetopo_version="0.1.0",
                  normalize=_normalize_parameters)
    changed = {"config": {**config, "check_every": 7}, "root_seed": 0}
    with pytest.raises(InputError, match="check_every"):
        open_ensemble(layout, changed, realizations=1, seeds=[1], forcetopo_version="0.1.0",
                      normalize=_normalize_parameters)
    assert canonical_config({"n": 10})["check_every"] == SimulationConfig().check_every
    assert canonical_config({"n": 10, "from_the_future": 1}) == {"n": 10, "from_the_future": 1}
