"""Export of a reproduction (forcetopo.reproduce.export): the files read back, small."""

import json
import math
import os
import shutil
import time

import h5py
import numpy as np
import pytest

from forcetopo.ensemble import read_summary
from forcetopo.errors import InputError
from forcetopo.io import read_run, snapshot_table
from forcetopo.reproduce.export import (
    EXPORT_KEYS,
    SNAPSHOT_RHOS,
    SWEEP_KEYS,
    SYSTEM_ROLES,
    _round_mantissa,
    export_reproduction,
)


@pytest.fixture(scope="module")
def exported(tiny_reproduction, tmp_path_factory):
    out = tmp_path_factory.mktemp("export") / "tiny"
    result = export_reproduction(tiny_reproduction, out, resamples=5, command="test")
    return tiny_reproduction, out, result


def test_round_mantissa_known_values():
    x = np.array([1.0, 1 + 2.0 ** -13 + 2.0 ** -20, 1 + 2.0 ** -14, -3.0, 0.0, np.nan, np.inf,
                  1e-30])
    y = _round_mantissa(x, 12)
    assert y[0] == 1.0 and y[3] == -3.0 and y[4] == 0.0
    assert y[1] == 1 + 2.0 ** -12   # rounds up to the next 12-bit value
    assert y[2] == 1.0              # rounds down
    assert math.isnan(y[5]) and y[6] == np.inf
    assert abs(y[7] - 1e-30) <= 1e-30 * 2.0 ** -12
    r = np.random.default_rng(0).uniform(-5, 5, 1000)
    assert np.max(np.abs(_round_mantissa(r, 12) - r) / np.abs(r)) <= 2.0 ** -12


def test_exported_summaries_read_back(exported):
    run, out, result = exported
    dirs = sorted(p.parent.relative_to(out).as_posix() for p in out.rglob("summary.h5"))
    assert dirs == sorted(p.parent.relative_to(run).as_posix() for p in run.rglob("summary.h5"))
    for rel in dirs:
        a, b = read_summary(run / rel), read_summary(out / rel)
        keys = EXPORT_KEYS if rel.split("/")[0] in SYSTEM_ROLES else SWEEP_KEYS
        assert set(b.mean) == set(keys)
        for k in keys:
            assert b.mean[k].dtype == np.float64 and b.count[k].dtype == np.int64
            np.testing.assert_array_equal(np.isnan(a.mean[k]), np.isnan(b.mean[k]))
            np.testing.assert_allclose(b.mean[k], a.mean[k], rtol=2.0 ** -12, atol=1e-30)
            np.testing.assert_allclose(b.std[k], a.std[k], rtol=2.0 ** -8, atol=1e-30)
            np.testing.assert_array_equal(b.count[k], a.count[k])
        np.testing.assert_array_equal(b.rho_target, a.rho_target)
        np.testing.assert_array_equal(b.thresholds, a.thresholds)
        np.testing.assert_allclose(b.fm, a.fm, rtol=1e-6)
        for name in ("rho_c_b0", "rho_c_z"):
            x, y = getattr(a, name), getattr(b, name)
            assert x == y or (math.isnan(x) and math.isnan(y))
        assert b.parameters == a.parameters
        np.testing.assert_array_equal(b.seeds, a.seeds)
        with h5py.File(out / rel / "summary.h5") as f:
            assert f.attrs["compact"] == "float32"
        # at least half the size of the original
        assert (out / rel / "summary.h5").stat().st_size < 0.5 * (run / rel / "summary.h5").stat().st_size


def test_snapshots_are_a_valid_run_file(exported):
    run, out, _ = exported
    for preset in ("poly-kinetic", "poly-static", "mono-static", "mono-kinetic"):
        src = run / "systems" / preset / "r0000.h5"
        dst = out / "systems" / preset / "snapshots.h5"
        data = read_run(dst)
        table = snapshot_table(src)
        rhos = np.array([t["rho"] for t in table])
        expected = sorted({int(np.argmin(np.abs(rhos - r))) for r in SNAPSHOT_RHOS})
        assert len(data.snapshots) == len(expected)
        full = read_run(src)
        assert data.config == full.config
        for snap, i in zip(data.snapshots, expected):
            ref = full.snapshots[i]
            assert snap.rho == ref.rho and snap.step == ref.step
            np.testing.assert_array_equal(snap.force, ref.force)
            np.testing.assert_array_equal(snap.radii, ref.radii)
            np.testing.assert_array_equal(snap.contacts, ref.contacts)
            np.testing.assert_allclose(snap.positions, ref.positions, rtol=1e-6)
            assert snap.positions.dtype == np.float64
        with h5py.File(dst) as f:
            assert "checkpoint" not in f
            assert list(f.attrs["exported_snapshots"]) == expected


def test_sources_and_tables_of_the_export(exported):
    from forcetopo.figures.sources import load_sources

    run, out, result = exported
    sources = load_sources([out])
    assert len(sources.entries) == 12
    for preset in ("poly-kinetic", "poly-static", "mono-static", "mono-kinetic"):
        entry = sources.system(preset)
        assert entry.snapshots is not None and entry.snapshots.name == "snapshots.h5"
    rows = (out / "rho_c.csv").read_text().splitlines()
    assert rows[0].startswith("ensemble,role,key,value,rho_c_b0,rho_c_b0_lo")
    assert len(rows) == 1 + 12 + 1  # header, one per ensemble, poly-static twice (mu, rp)
    mu = sources.sweep("mu")
    assert [e.sweep_value("mu") for e in mu] == [0.0, 0.1, 0.2, 0.4, 0.5]
    claims = json.loads((out / "claims.json").read_text())
    assert len(claims["claims"]) == len(result.claims) >= 20
    info = json.loads((out / "reproduction.json").read_text())
    assert info["command"] == "test" and info["machine"]["cores"] >= 1
    assert info["budget"] is None  # the test budget is not one of BUDGETS
    expected_sim = 0.0
    for m in run.rglob("r*.measures.h5"):
        with h5py.File(m) as f:
            expected_sim += float(f.attrs["sim_seconds"])
    assert info["simulation_seconds"] == pytest.approx(expected_sim)
    assert info["ensembles"]["systems/poly-kinetic"]["used"] == [0, 1]
    assert result.total_bytes == sum(p.stat().st_size for p in out.rglob("*") if p.is_file())
    assert result.total_bytes < 2_500_000


def test_export_refuses_a_destination_inside_the_run(tiny_reproduction, tmp_path):
    with pytest.raises(InputError, match="inside the run directory"):
        export_reproduction(tiny_reproduction, tiny_reproduction / "data")
    with pytest.raises(InputError, match="no ensemble"):
        export_reproduction(tmp_path, tmp_path / "out")


def test_reproduction_json_span_of_the_ensembles(tiny_reproduction, tmp_path):
    # the realizations ended when their measures files were written: set those times by hand
    from forcetopo.reproduce.export import reproduction_info

    run = tmp_path / "run"
    shutil.copytree(tiny_reproduction, run)
    t0 = 1_800_000_000.0  # 2027-01-15T08:00:00Z
    files = sorted(run.rglob("r[0-9][0-9][0-9][0-9].measures.h5"))
    costs = []
    for k, path in enumerate(files):
        with h5py.File(path, "r") as f:
            costs.append(float(f.attrs["sim_seconds"]) + float(f.attrs["measures_seconds"]))
        os.utime(path, (t0 + 100.0 * k, t0 + 100.0 * k))
    info = reproduction_info(run)
    # first start: the first file's end (t0) minus its cost (each cost is well under 100 s)
    assert max(costs) < 100.0
    assert info["ensembles_span_seconds"] == pytest.approx(100.0 * (len(files) - 1) + costs[0])
    assert info["ensembles_last_end"] == time.strftime(
        "%Y-%m-%dT%H:%M:%SZ", time.gmtime(t0 + 100.0 * (len(files) - 1)))
    assert info["simulation_seconds"] > 0


def test_vinit_summaries_keep_the_systems_quantities(tiny_reproduction, tmp_path):
    """A vinit/<preset> ensemble is exported with the systems' quantities (the v_init claim
    compares them quantity by quantity) and without snapshots."""
    run = tmp_path / "run"
    shutil.copytree(tiny_reproduction / "systems" / "mono-static", run / "systems" / "mono-static")
    shutil.copytree(tiny_reproduction / "systems" / "mono-static", run / "vinit" / "mono-static")
    out = tmp_path / "data"
    export_reproduction(run, out, resamples=3)
    s = read_summary(out / "vinit" / "mono-static")
    assert set(s.mean) == set(EXPORT_KEYS)
    assert not (out / "vinit" / "mono-static" / "snapshots.h5").exists()
    assert (out / "systems" / "mono-static" / "snapshots.h5").exists()
