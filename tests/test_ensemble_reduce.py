"""Ensemble reduction on synthetic realizations whose ensemble answers are known by construction."""

import numpy as np
import pytest

from forcetopo.errors import InputError
from forcetopo.ensemble.reduce import (
    ensemble_statistics,
    reduce_ensemble,
    rho_grid,
    stack_realizations,
)
from forcetopo.ensemble.task import RealizationMeasures
from forcetopo.measures import MEASURE_KEYS, PERSISTENCE_KEYS

THRESHOLDS = np.round(np.arange(0.0, 3.0 + 1e-9, 0.1), 10)   # 31 values
FORCE_BINS = np.linspace(0.0, 4.0, 9)
R_BINS = np.linspace(0.0, 3.0, 7)
RHO = np.round(np.arange(0.62, 0.80 + 1e-9, 0.005), 10)      # 37 targets
RHO_C = 0.71


def _record(index, *, offset=0.0, span_cut=10, peak=5, drop_last=False, rng=None, old=False):
    """A realization: Z and the B0 peak height are tanh steps centred at RHO_C (shifted by
    ``offset``), B0 peaks at threshold ``peak``, spanning is lost above threshold ``span_cut``.
    ``old``: without the persistence measures (a file written before they existed)."""
    rho = RHO[:-1] if drop_last else RHO
    s, t = len(rho), len(THRESHOLDS)
    step = np.tanh((rho - RHO_C - offset) / 0.01)
    height = 100.0 + 40.0 * step
    b0 = np.maximum(height[:, None] - 8.0 * np.abs(np.arange(t) - peak)[None, :], 0.0)
    spans = np.broadcast_to(np.arange(t) < span_cut, (s, t)).copy()
    nabove = np.broadcast_to(np.linspace(200.0, 0.0, t), (s, t)).copy()
    values = {
        "rho": rho.copy(), "n": np.full(s, 200), "z": 3.0 + step, "z_no_rattlers": 3.5 + step,
        "n_rattlers": np.full(s, 4), "mean_force": np.ones(s),
        "b0": b0.astype(np.int64), "b1": np.zeros((s, t), np.int64),
        "b0_network": b0.astype(np.int64), "np": nabove.astype(np.int64),
        "spans_x": spans, "spans_y": np.zeros((s, t), bool),
        "mean_cluster_size": np.where(b0 > 0, nabove / np.maximum(b0, 1), np.nan),
        "pdf": np.full((s, len(FORCE_BINS) - 1), 0.25 + index),
        "gr": np.full((s, len(R_BINS) - 1), 1.0 + index),
    }
    if not old:
        for key, axis in PERSISTENCE_KEYS.items():
            values[key] = (np.full(s, 2.0 + index) if axis == "scalar"
                           else np.full((s, t), 3 + index, dtype=np.int64))
        assert set(values) == set(MEASURE_KEYS)
    else:
        assert set(values) == set(MEASURE_KEYS) - set(PERSISTENCE_KEYS)
    return RealizationMeasures(index=index, seed=1000 + index, rho_target=rho, values=values)


def test_statistics_match_numpy_ignoring_nan():
    rng = np.random.default_rng(5)
    data = rng.normal(size=(6, 4, 3))
    data[rng.random(data.shape) < 0.3] = np.nan
    data[:, 0, 0] = np.nan
    data[1:, 0, 1] = np.nan
    mean, std, count = ensemble_statistics(data)
    assert np.array_equal(count, np.isfinite(data).sum(axis=0))
    with np.errstate(all="ignore"), pytest.warns(RuntimeWarning):
        expected_mean = np.nanmean(data, axis=0)
        expected_std = np.nanstd(data, axis=0, ddof=1)
    ok = count > 1
    assert np.allclose(mean[count > 0], expected_mean[count > 0], rtol=1e-14)
    assert np.allclose(std[ok], expected_std[ok], rtol=1e-12)
    assert np.isnan(mean[0, 0]) and np.isnan(std[0, 1]) and mean[0, 1] == data[0, 0, 1]


def test_grid_is_the_union_and_missing_points_lower_the_count():
    records = {0: _record(0), 1: _record(1, drop_last=True)}
    grid = rho_grid([r.rho_target for r in records.values()])
    assert np.array_equal(grid, RHO)
    stacks = stack_realizations(records, MEASURE_KEYS, grid)
    assert stacks["b0"].shape == (2, len(RHO), len(THRESHOLDS))
    assert np.isnan(stacks["z"][1, -1]) and np.isfinite(stacks["z"][0, -1])
    reduction = reduce_ensemble(records, thresholds=THRESHOLDS, force_bins=FORCE_BINS,
                                r_bins=R_BINS)
    assert reduction.count["z"][-1] == 1 and reduction.count["z"][0] == 2
    assert reduction.mean["z"][-1] == records[0].values["z"][-1]
    assert np.all(reduction.count["gr"][:-1] == 2)
    assert np.allclose(reduction.mean["gr"][:-1], 1.5) and np.allclose(reduction.mean["gr"][-1], 1.0)


def test_derived_numbers_recover_the_construction():
    offsets = [-0.002, 0.0, 0.0, 0.002]
    cuts = [3, 5, 7, 9]  # spanning fractions 1, .75, .5, .25, 0 -> first <= 0.5 at index 5
    records = {i: _record(i, offset=o, span_cut=c) for i, (o, c) in enumerate(zip(offsets, cuts))}
    red = reduce_ensemble(records, thresholds=THRESHOLDS, force_bins=FORCE_BINS, r_bins=R_BINS)
    assert np.array_equal(red.indices, [0, 1, 2, 3])
    assert np.all(red.fm == THRESHOLDS[5])
    expected_height = np.mean([np.trunc(100 + 40 * np.tanh((RHO - RHO_C - o) / 0.01))
                               for o in offsets], axis=0)  # B0 is stored as integers
    assert np.allclose(red.b0_at_fm, expected_height, rtol=1e-12)
    assert np.allclose(red.span_fraction[:, :3], 1.0) and np.allclose(red.span_fraction[:, 4], 0.75)
    assert np.allclose(red.span_fraction[:, 5], 0.5) and np.allclose(red.span_fraction[:, 9:], 0.0)
    assert np.all(red.percolation_threshold == THRESHOLDS[5])
    # symmetric offsets: the mean curves are centred at RHO_C
    assert red.rho_c_b0 == pytest.approx(RHO_C, abs=1e-3)
    assert red.rho_c_z == pytest.approx(RHO_C, abs=1e-3)
    assert red.rho_c_z_no_rattlers == pytest.approx(RHO_C, abs=1e-3)
    assert np.allclose(red.mean["b0_per_n"], red.mean["b0"] / 200.0)
    sd = red.std["z"]
    assert sd[0] == pytest.approx(np.std([3 + np.tanh((RHO[0] - RHO_C - o) / 0.01)
                                          for o in offsets], ddof=1), rel=1e-9)
    assert "local-quadratic" in red.notes["inflection"]


def test_result_does_not_depend_on_arrival_order():
    recs = [_record(i, offset=0.001 * i, span_cut=4 + i) for i in range(4)]
    a = reduce_ensemble({r.index: r for r in recs}, thresholds=THRESHOLDS,
                        force_bins=FORCE_BINS, r_bins=R_BINS)
    b = reduce_ensemble({r.index: r for r in reversed(recs)}, thresholds=THRESHOLDS,
                        force_bins=FORCE_BINS, r_bins=R_BINS)
    for key in a.mean:
        assert np.array_equal(a.mean[key], b.mean[key], equal_nan=True), key
        assert np.array_equal(a.std[key], b.std[key], equal_nan=True), key
    assert a.rho_c_b0 == b.rho_c_b0


def test_bad_records_are_refused():
    with pytest.raises(InputError, match="no finished realization"):
        reduce_ensemble({}, thresholds=THRESHOLDS, force_bins=FORCE_BINS, r_bins=R_BINS)
    rec = _record(0)
    rec.rho_target = rec.rho_target.copy()
    rec.rho_target[1] = rec.rho_target[0]
    with pytest.raises(InputError, match="two snapshots at the same rho"):
        reduce_ensemble({0: rec}, thresholds=THRESHOLDS, force_bins=FORCE_BINS, r_bins=R_BINS)
    bad = _record(1)
    bad.values["b0"] = bad.values["b0"][:, :5]
    with pytest.raises(InputError, match="b0 has shape"):
        reduce_ensemble({0: _record(0), 1: bad}, thresholds=THRESHOLDS, force_bins=FORCE_BINS,
                        r_bins=R_BINS)


def test_files_without_the_persistence_measures_still_reduce():
    """Measures files from before the persistence measures: left out when no realization has
    them, NaN (not counted) for the realizations without them otherwise."""
    grid = dict(thresholds=THRESHOLDS, force_bins=FORCE_BINS, r_bins=R_BINS)
    old = reduce_ensemble({i: _record(i, old=True) for i in range(3)}, **grid)
    assert not set(PERSISTENCE_KEYS) & set(old.mean)
    assert np.allclose(old.mean["z"], reduce_ensemble({i: _record(i) for i in range(3)},
                                                      **grid).mean["z"])
    mixed = reduce_ensemble({0: _record(0, old=True), 1: _record(1), 2: _record(2)}, **grid)
    assert np.all(mixed.count["tp_pd1_interaction"] == 2)
    assert np.allclose(mixed.mean["tp_pd1_interaction"], 3.5)  # (2 + 1) and (2 + 2)
    assert mixed.axes["persistent_pd0_digital"] == "threshold"
    assert np.all(mixed.count["z"] == 3)
