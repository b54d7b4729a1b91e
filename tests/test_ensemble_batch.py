"""run_ensembles: a batch of ensembles and sweeps on one pool gives what separate calls give."""

import json

import numpy as np
import pytest
from ensemble_cases import TINY, TINY_FLAGS, THRESHOLDS, assert_summaries_equal

from forcetopo.ensemble.heartbeat import MEASURES_EXPONENTS, MEASURES_N1000
from forcetopo.ensemble.run import (
    EnsembleRequest,
    _cost,
    _Job,
    run_ensemble,
    run_ensembles,
    run_sweep,
)
from forcetopo.errors import InputError
from forcetopo.simulate.config import build_config


def test_batch_equals_separate_calls(tmp_path):
    static = build_config(preset="poly-static", overrides=TINY_FLAGS)
    mus = [build_config(preset="poly-static", overrides={**TINY_FLAGS, "mu": m})
           for m in (0.0, 0.2)]
    batch = run_ensembles(
        [EnsembleRequest(tmp_path / "b" / "kin", (TINY,), 2),
         EnsembleRequest(tmp_path / "b" / "mu", tuple(mus), 1, sweep_key="mu"),
         EnsembleRequest(tmp_path / "b" / "sta", (static,), 1)],
        thresholds=THRESHOLDS, progress=False)
    assert [type(r).__name__ for r in batch] == ["EnsembleResult", "SweepResult",
                                                 "EnsembleResult"]
    assert all(r.complete for r in batch)
    one = run_ensemble(TINY, tmp_path / "s" / "kin", realizations=2, thresholds=THRESHOLDS,
                       progress=False)
    sweep = run_sweep(mus, tmp_path / "s" / "mu", key="mu", realizations=1,
                      thresholds=THRESHOLDS, progress=False)
    sta = run_ensemble(static, tmp_path / "s" / "sta", realizations=1, thresholds=THRESHOLDS,
                       progress=False)
    assert_summaries_equal(batch[0].summary, one.summary)
    assert_summaries_equal(batch[2].summary, sta.summary)
    for a, b in zip(batch[1].members, sweep.members):
        assert a.out.name == b.out.name
        assert_summaries_equal(a.summary, b.summary)
    assert (tmp_path / "b" / "mu" / "sweep.csv").read_text() == \
        (tmp_path / "s" / "mu" / "sweep.csv").read_text().replace(str(tmp_path / "s"),
                                                                  str(tmp_path / "b"))
    # the batch's directories are ordinary ensembles: run_ensemble continues one (nothing to do)
    again = run_ensemble(TINY, tmp_path / "b" / "kin", realizations=2, thresholds=THRESHOLDS,
                         progress=False)
    assert sorted(again.skipped) == [0, 1] and not again.results
    manifest = json.loads((tmp_path / "b" / "kin" / "manifest.json").read_text())
    assert manifest["summary"]["used"] == [0, 1]


def test_longest_first_cost_orders_by_size_and_speed():
    small = build_config(preset="poly-kinetic", overrides={"n": 100, "vc": 1e-3})
    big = build_config(preset="poly-kinetic", overrides={"n": 400, "vc": 1e-3})
    slow = build_config(preset="poly-kinetic", overrides={"n": 100, "vc": 1e-4})

    class T:  # the only field _cost reads
        def __init__(self, c):
            self.config = c.to_dict()

    costs = {name: _cost(_Job(None, 0, T(c))) for name, c in
             [("small", small), ("big", big), ("slow", slow)]}
    assert sorted(costs, key=costs.get) == ["small", "slow", "big"]

    def measures(n):  # the measures' term of the model: independent of vc
        return MEASURES_N1000 * (n / 1000) ** MEASURES_EXPONENTS[0]

    simulation = {name: costs[name] - measures(c.n) for name, c in
                  [("small", small), ("big", big), ("slow", slow)]}
    assert simulation["big"] == pytest.approx(8 * simulation["small"])     # N**1.5
    assert simulation["slow"] == pytest.approx(10 * simulation["small"])   # 1/vc


def test_batch_errors_are_one_line(tmp_path):
    with pytest.raises(InputError, match="at least one"):
        run_ensembles([], progress=False)
    with pytest.raises(InputError, match="takes one config"):
        run_ensembles([EnsembleRequest(tmp_path / "x", (TINY, TINY), 1)], progress=False)
    with pytest.raises(InputError, match="realizations"):
        run_ensembles([EnsembleRequest(tmp_path / "x", (TINY,), 0)], progress=False)
    assert not np.any([p.exists() for p in [tmp_path / "x"]])
