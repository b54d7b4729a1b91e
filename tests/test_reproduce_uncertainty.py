"""The ρ_c bootstrap (forcetopo.reproduce.uncertainty) on synthetic steps and the tiny run."""

import math

import numpy as np
import pytest

from forcetopo.ensemble import read_summary
from forcetopo.ensemble.task import RealizationMeasures
from forcetopo.errors import FormatError, InputError
from forcetopo.reproduce.uncertainty import (
    RHO_C_COLUMNS,
    bootstrap_rho_c,
    read_rho_c_csv,
    reproduction_rho_c,
    write_rho_c_csv,
)

GRID = np.round(np.arange(0.62, 0.9 + 1e-9, 0.005), 10)
THRESHOLDS = np.round(np.arange(0.0, 3.0 + 1e-9, 0.1), 10)
SPREAD = 0.01  # std of the realizations' step centres


def synthetic(count, *, seed=1, centre=0.80, width=0.02, spread=SPREAD, step=True):
    """Realizations whose B0 peak height and Z rise as tanh steps at centre + N(0, spread)."""
    rng = np.random.default_rng(seed)
    centres = centre + spread * rng.standard_normal(count)
    records = {}
    peak = np.exp(-((THRESHOLDS - 1.4) ** 2) / 0.1)
    for i, c in enumerate(centres):
        s = 0.5 * (1 + np.tanh((GRID - c) / width)) if step else (GRID - 0.62) / 0.28
        b0 = 60.0 * (0.1 + s)[:, None] * peak[None, :]
        z = 2.0 + 2.0 * s
        records[i] = RealizationMeasures(index=i, seed=i, rho_target=GRID.copy(),
                                         values={"b0": b0, "z": z})
    return records, centres


def test_point_and_interval_follow_the_realization_spread():
    records, centres = synthetic(16)
    u = bootstrap_rho_c(records, thresholds=THRESHOLDS, resamples=120, seed=3)
    expected_se = SPREAD / math.sqrt(16)  # the mean step centre's standard error
    for iv in (u.b0, u.z):
        assert abs(iv.value - centres.mean()) < 0.003
        assert iv.lo <= iv.value <= iv.hi
        assert 0.5 * expected_se < iv.error < 2.0 * expected_se
        assert iv.finite_fraction == 1.0
    assert u.realizations == 16 and u.resamples == 120


def test_interval_shrinks_with_more_realizations():
    few = bootstrap_rho_c(synthetic(6, seed=2)[0], thresholds=THRESHOLDS, resamples=100, seed=0)
    many = bootstrap_rho_c(synthetic(48, seed=2)[0], thresholds=THRESHOLDS, resamples=100, seed=0)
    # expected ratio sqrt(48 / 6) = 2.8
    assert many.z.error < few.z.error / 1.8
    assert many.b0.error < few.b0.error / 1.8


def test_seed_reproduces_and_changes_the_resamples():
    records, _ = synthetic(8)
    a = bootstrap_rho_c(records, thresholds=THRESHOLDS, resamples=40, seed=5)
    b = bootstrap_rho_c(records, thresholds=THRESHOLDS, resamples=40, seed=5)
    c = bootstrap_rho_c(records, thresholds=THRESHOLDS, resamples=40, seed=6)
    assert a == b
    assert (a.z.lo, a.z.hi) != (c.z.lo, c.z.hi)
    assert a.z.value == c.z.value  # the point value does not depend on the resampling


def test_no_inflection_gives_nan_and_zero_finite_fraction():
    records, _ = synthetic(6, step=False)  # straight lines: no inflection
    u = bootstrap_rho_c(records, thresholds=THRESHOLDS, resamples=20, seed=0)
    for iv in (u.b0, u.z):
        assert math.isnan(iv.value) and math.isnan(iv.lo) and math.isnan(iv.hi)
        assert iv.finite_fraction == 0.0


def test_zero_resamples_and_bad_input():
    u = bootstrap_rho_c(synthetic(4)[0], thresholds=THRESHOLDS, resamples=0)
    assert math.isfinite(u.z.value) and math.isnan(u.z.lo)
    with pytest.raises(InputError, match="no realization"):
        bootstrap_rho_c({}, thresholds=THRESHOLDS)
    with pytest.raises(InputError, match="resamples"):
        bootstrap_rho_c(synthetic(2)[0], thresholds=THRESHOLDS, resamples=-1)


def test_reproduction_rows_match_the_summaries(tiny_reproduction, tmp_path):
    rows = reproduction_rho_c(tiny_reproduction, resamples=4, seed=0)
    by_dir = {}
    for r in rows:
        by_dir.setdefault(r.ensemble, []).append(r)
    assert len(by_dir) == 4 + 4 + 3 + 1
    for rel, rs in by_dir.items():
        s = read_summary(tiny_reproduction / rel)
        for r in rs:  # point values are the summary's, NaN included
            for ours, theirs in ((r.uncertainty.b0.value, s.rho_c_b0),
                                 (r.uncertainty.z.value, s.rho_c_z)):
                assert ours == theirs or (math.isnan(ours) and math.isnan(theirs))
    static = {(r.role, r.key, r.value) for r in by_dir["systems/poly-static"]}
    assert static == {("system", "mu", 0.5), ("system", "rp", 0.2)}
    assert [(r.role, r.key, r.value) for r in by_dir["mu/mu=0.1"]] == [("mu", "mu", 0.1)]
    assert [(r.role, r.key) for r in by_dir["size/n=120"]] == [("size", "n")]
    assert by_dir["size/n=120"][0].value == 120
    assert [(r.role, r.key) for r in by_dir["systems/mono-kinetic"]] == [("system", "")]

    path = write_rho_c_csv(rows, tmp_path / "rho_c.csv")
    header = path.read_text().splitlines()[0].split(",")
    assert tuple(header) == RHO_C_COLUMNS
    back = read_rho_c_csv(tmp_path)
    assert [(r.ensemble, r.role, r.key) for r in back] == [(r.ensemble, r.role, r.key)
                                                           for r in rows]
    for a, b in zip(rows, back):
        for x, y in ((a.uncertainty.b0.value, b.uncertainty.b0.value),
                     (a.uncertainty.z.hi, b.uncertainty.z.hi)):
            assert (math.isnan(x) and math.isnan(y)) or abs(x - y) < 1e-9


def test_read_rho_c_csv_errors(tmp_path):
    with pytest.raises(InputError, match="not found"):
        read_rho_c_csv(tmp_path)
    (tmp_path / "rho_c.csv").write_text("ensemble,role\nx,system\n")
    with pytest.raises(FormatError, match="no column"):
        read_rho_c_csv(tmp_path)


def test_exported_directory_has_no_measures(tiny_reproduction, tmp_path):
    import shutil

    from forcetopo.reproduce.uncertainty import ensemble_rho_c_uncertainty

    shutil.copy(tiny_reproduction / "systems" / "poly-kinetic" / "summary.h5", tmp_path)
    with pytest.raises(InputError, match="measures files of a run directory"):
        ensemble_rho_c_uncertainty(tmp_path)
