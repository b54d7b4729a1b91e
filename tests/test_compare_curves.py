"""forcetopo.compare.curves: an ensemble's B0/N and B1/N per ρ, read from summary.h5.

Expectation: the mean and standard deviation over the realizations of b/n computed here from
the per-realization measures files, independently of the reduction."""

import shutil
from pathlib import Path

import numpy as np
import pytest

from forcetopo.compare import read_simulated_curves
from forcetopo.errors import FormatError, InputError


@pytest.fixture(scope="module")
def poly_static(tiny_reproduction):
    return tiny_reproduction / "systems" / "poly-static"


def test_curves_are_the_mean_and_std_of_b_over_n(poly_static):
    from forcetopo.ensemble import read_realization_measures

    sim = read_simulated_curves(poly_static)
    runs = [read_realization_measures(p) for p in sorted(poly_static.glob("r*.measures.h5"))]
    assert len(runs) == 2
    assert sim.thresholds[0] == 0 and sim.thresholds.size == runs[0].values["b0"].shape[1]
    assert sim.resolution == 10.0 and sim.min_hole_area == 5
    for p, rho in enumerate(sim.rho):
        rows = [int(np.argmin(np.abs(r.rho_target - rho))) for r in runs]
        for q in ("b0", "b1"):
            per_n = np.array([r.values[q][k] / r.values["n"][k] for r, k in zip(runs, rows)])
            np.testing.assert_allclose(sim.mean[q][p], per_n.mean(axis=0), atol=1e-12)
            np.testing.assert_allclose(sim.std[q][p], per_n.std(axis=0, ddof=1), atol=1e-12)
    np.testing.assert_allclose(sim.n, 60)
    assert sim.rho.min() == pytest.approx(0.62) and sim.rho.max() == pytest.approx(0.9)
    assert (sim.count == 2).all()


def test_summary_file_itself_is_accepted(poly_static):
    sim = read_simulated_curves(poly_static / "summary.h5")
    assert sim.rho.size == read_simulated_curves(poly_static).rho.size


def test_errors(poly_static, tmp_path):
    with pytest.raises(InputError, match="no such ensemble directory"):
        read_simulated_curves(tmp_path / "missing")
    with pytest.raises(InputError, match="no summary.h5 in this directory"):
        read_simulated_curves(tmp_path)
    copy = tmp_path / "copy"
    shutil.copytree(poly_static, copy, ignore=shutil.ignore_patterns("r*.h5"))
    (copy / "summary.h5").write_bytes(b"not an HDF5 file")
    with pytest.raises(FormatError):
        read_simulated_curves(copy)
    with pytest.raises(FormatError, match="give the ensemble directory"):
        read_simulated_curves(poly_static / "r0000.h5")  # a run file, not the summary


def test_an_exported_summary_says_to_give_the_ensemble(poly_static, tmp_path):
    # forcetopo reproduce exports the sweeps' summaries trimmed to what the figures need (no
    # B1): the error must not tell the user to rerun forcetopo ensemble, but to use the ensemble
    from forcetopo.reproduce.export import EXPORT_KEYS, SWEEP_KEYS, export_summary

    written = export_summary(poly_static, tmp_path / "poly-static" / "summary.h5",
                             keys=SWEEP_KEYS)
    dest = written.parent
    assert "b1_per_n" not in SWEEP_KEYS
    # the four systems' exports keep B1/N, so compare reads them
    kept = export_summary(poly_static, tmp_path / "kept" / "summary.h5")
    assert "b1_per_n" in EXPORT_KEYS
    assert read_simulated_curves(kept.parent).mean["b1"].shape[0] > 0
    with pytest.raises(InputError, match="exported summary .* no b1_per_n; give the "
                                         "ensemble's own directory") as info:
        read_simulated_curves(dest)
    assert "rerun" not in str(info.value)
    with pytest.raises(InputError, match="exported summary"):
        read_simulated_curves(dest / "summary.h5")


COMMITTED = Path(__file__).resolve().parents[1] / "data" / "reproduction" / "machine"


@pytest.mark.skipif(not (COMMITTED / "systems" / "poly-static").is_dir(),
                    reason="no committed reproduction data")
def test_the_committed_systems_export_is_read_with_its_rho_c():
    # the systems' exports keep b0_per_n and b1_per_n: compare reads them, with the ρ_c the
    # summary records, which rho_c.csv (computed apart, by the bootstrap's full sample) repeats
    from forcetopo.ensemble import read_summary
    from forcetopo.reproduce.uncertainty import read_rho_c_csv

    path = COMMITTED / "systems" / "poly-static"
    sim = read_simulated_curves(path)
    summary = read_summary(path)
    (row, *_) = [r for r in read_rho_c_csv(COMMITTED) if r.ensemble == "systems/poly-static"]
    assert sim.rho.size > 50 and (sim.count == 12).all()
    assert sim.rho_c_b0 == summary.rho_c_b0 == pytest.approx(row.uncertainty.b0.value, abs=5e-4)
    assert sim.rho_c_z == summary.rho_c_z == pytest.approx(row.uncertainty.z.value, abs=5e-4)
    assert 0.75 < sim.rho_c_z < sim.rho_c_b0 < 0.85
