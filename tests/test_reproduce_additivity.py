"""The additivity test (forcetopo.reproduce.additivity): the convergence model fitted on its
two axes to a synthetic truth, then set against that truth at the paper's point (an exactly
additive truth passes, one with a vc × 1/√N term fails), the χ² scaling of the prediction's
error, the readings of a summary against the study's own readings of realizations, the
refusal on different wall models, and the comparison on a relabelled copy of the committed
exports."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from forcetopo.reproduce import additivity as A
from forcetopo.reproduce import convergence as CV

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data" / "reproduction"
BUDGET = CV.CONVERGENCE_BUDGETS["convergence"]
PRESETS = ("poly-kinetic", "poly-static")

#: Truths q(vc, N) = a + b vc + c / sqrt(N) per quantity, of the size of the study's numbers:
#: ρ_c-like (a ≈ 0.8, errors 1e-3) and B0/N-like (a ≈ 0.05, errors 2e-3).
TRUTHS = {"rho_c_b0": (0.81, 5.0, -0.68, 1e-3), "rho_c_z": (0.808, -12.0, -0.6, 1e-3),
          "b0_per_n_peak": (0.06, 8.0, 0.08, 2e-3), "b0_per_n_jamming": (0.02, 20.0, 0.9, 2e-3)}


def truth(q, vc, n, k=0.0):
    a, b, c, _ = TRUTHS[q]
    return a + b * vc + c / math.sqrt(n) + k * vc / math.sqrt(n)


def fitted_model(k=0.0, *, seed=0, replicates=200, curvature=0.0):
    """``fits`` as ``convergence.json`` has them: each quantity measured (with Gaussian noise
    of its error) at the study's points on its two axes, fitted and extrapolated by the study's
    own functions, the error from bootstrap-like replicates of the noise; ``k``: a vc × 1/√N
    term the axes cannot see; ``curvature``: a vc² term (a poor linear fit in vc)."""
    rng = np.random.default_rng(seed)
    fits = {}
    for preset in PRESETS:
        points = [p for p in CV.convergence_points(BUDGET) if p.preset == preset]
        fits[preset] = {}
        for q, (*_, e) in TRUTHS.items():
            exact = np.array([truth(q, p.vc, p.n, k) + curvature * (p.vc / 1e-4) ** 2
                              for p in points])
            err = np.full(exact.size, e)
            values = exact + rng.normal(0.0, e, exact.size)
            fit = CV._extrapolate(BUDGET, points, preset, values, err)
            reps = [CV._extrapolate(BUDGET, points, preset,
                                    exact + rng.normal(0.0, e, exact.size), err)["at_paper"]
                    for _ in range(replicates)]
            vc_idx, n_idx = CV._series(BUDGET, points, preset)
            fit["at_paper_error"] = CV._half_interval(np.array(reps))
            fit["vc_chi2"] = CV._chi2(np.array([points[i].vc for i in vc_idx]), values[vc_idx],
                                      err[vc_idx], fit["vc_intercept"], fit["vc_slope"])
            fit["n_chi2"] = CV._chi2(np.array([points[i].n ** -0.5 for i in n_idx]),
                                     values[n_idx], err[n_idx], fit["n_intercept"],
                                     fit["n_slope"])
            fit["model"] = A.MODEL_2D
            fits[preset][q] = fit
    return fits


def measured_at_paper(k=0.0, *, seed=1):
    rng = np.random.default_rng(seed)
    n, vc = BUDGET.target_n, BUDGET.target_vc
    return {p: {q: (truth(q, vc, n, k) + rng.normal(0.0, e), e)
                for q, (*_, e) in TRUTHS.items()} for p in PRESETS}


# ----------------------------------------------------------------------------- the rule


def test_an_exactly_additive_truth_passes():
    result = A.compare_to_model(fitted_model(), measured_at_paper())
    assert len(result.rows) == len(PRESETS) * len(TRUTHS)
    assert result.verdict == "agree", A.additivity_table(result)
    for r in result.rows:
        assert r.difference == pytest.approx(r.measured - r.predicted)
        assert r.pull == pytest.approx(r.difference / r.error)
        assert abs(r.predicted - truth(r.quantity, BUDGET.target_vc, BUDGET.target_n)) \
            < 3 * r.predicted_error  # the model predicts an additive truth


def test_a_vc_times_inverse_sqrt_n_term_fails():
    """q = ... + k vc/√N: exactly linear along each axis (so both fits are perfect), yet off
    them the effects do not add; k makes the miss at the paper's point 8 × 1e-3 for ρ_c."""
    gap = (BUDGET.target_vc - BUDGET.vc_ref) * (BUDGET.target_n ** -0.5 - BUDGET.n_ref ** -0.5)
    k = 8e-3 / gap
    fits = fitted_model(k)
    result = A.compare_to_model(fits, measured_at_paper(k))
    assert result.verdict == "disagree", A.additivity_table(result)
    for r in result.rows:  # the axes alone look fine: the fits describe their points
        assert max(r.chi2_vc, r.chi2_n) < 4
        assert r.difference == pytest.approx(k * gap, abs=4 * r.error)
    assert "not additive" in A.additivity_table(result)


def test_a_poor_fit_widens_the_prediction_error_by_sqrt_chi2():
    """A vc² term the linear vc fit cannot follow: its χ²/dof scales the prediction's
    variance, so the pull is smaller than without the scaling."""
    fits = fitted_model(curvature=0.01)
    result = A.compare_to_model(fits, measured_at_paper())
    worst = max(result.rows, key=lambda r: r.chi2_vc)
    assert worst.chi2_vc > 10
    assert worst.scale == pytest.approx(max(1.0, worst.chi2_vc, worst.chi2_n))
    assert worst.error == pytest.approx(math.sqrt(worst.measured_error ** 2
                                                  + worst.scale * worst.predicted_error ** 2))
    raw = worst.difference / math.hypot(worst.measured_error, worst.predicted_error)
    assert abs(worst.pull) < abs(raw)
    assert "error ×" in A.additivity_table(result)


def test_systems_fitted_in_vc_only_are_not_compared():
    fits = fitted_model()
    fits["mono-kinetic"] = {q: dict(f, model="vc only (N = 1000)")
                            for q, f in fits["poly-kinetic"].items()}
    measured = measured_at_paper()
    measured["mono-kinetic"] = measured["poly-kinetic"]
    result = A.compare_to_model(fits, measured)
    assert {r.preset for r in result.rows} == set(PRESETS)


# ----------------------------------------------------------------------------- the readings


def test_summary_readings_match_the_study_s_readings_of_realizations():
    """On identical realizations the ensemble means are the realization values, so
    point_quantities on the summary must give the study's _quantities on the stacks."""
    grid = np.round(np.arange(0.62, 0.9001, 0.005), 6)
    thr = np.linspace(0.0, 3.0, 31)
    r, p, t = 4, grid.size, thr.size
    n = np.full((r, p), 1000.0)
    x = (grid - 0.80)[:, None]
    b0 = np.tile(1000 * (0.01 + 0.08 / (1 + np.exp(-x / 0.01))
                         * np.exp(-((thr - 1.4) ** 2) / 0.18)), (r, 1, 1))
    npart = np.tile((100.0 + 80.0 * np.exp(-((grid - 0.84) / 0.02) ** 2))[:, None], (r, 1, t))
    z = np.tile(3.0 + np.tanh((grid - 0.8) / 0.01), (r, 1))
    q = CV._quantities(grid, thr, {"b0": b0, "z": z, "n": n, "np": npart}, np.arange(r))
    mean = {"b0_per_n": b0[0] / 1000.0, "b0_per_np": b0[0] / npart[0]}
    summary = SimpleNamespace(mean=mean, std={k: np.full_like(v, 1e-3) for k, v in mean.items()},
                              count={k: np.full(v.shape, r) for k, v in mean.items()},
                              rho_target=grid, thresholds=thr)
    got = A.point_quantities(summary, {"b0": (0.801, 0.800, 0.802), "z": (0.799, 0.797, 0.801)})
    for k in ("b0_per_n_jamming", "b0_per_n_peak", "b0_np_min_rho", "b0_np_rise"):
        assert got[k][0] == pytest.approx(q[k], rel=1e-12), k
    assert got["b0_per_n_jamming"][1] == pytest.approx(1e-3 / math.sqrt(r))
    assert got["rho_c_b0"] == pytest.approx((0.801, 0.001))
    assert got["rho_c_offset"][0] == pytest.approx(0.002)
    assert got["rho_c_offset"][1] == pytest.approx(math.hypot(0.001, 0.002))
    assert 0.0025 - 1e-12 <= got["b0_np_min_rho"][1] < 0.02  # at least half the ρ spacing


# ----------------------------------------------------------------------------- the exports


needs_exports = pytest.mark.skipif(
    not ((DATA / "convergence" / "convergence.json").is_file()
         and (DATA / "paper-point" / "rho_c.csv").is_file()),
    reason="no committed convergence and paper-point exports")


def _relabel(directory: Path, wall_rows: str) -> None:
    import h5py

    for path in directory.rglob("summary.h5"):
        with h5py.File(path, "r+") as f:
            parameters = json.loads(f.attrs["parameters"])
            parameters["config"]["wall_rows"] = wall_rows
            f.attrs["parameters"] = json.dumps(parameters, sort_keys=True)


@pytest.fixture(scope="module")
def exports(tmp_path_factory):
    """Copies of the committed exports, the convergence one with its wall model in two
    versions: as committed, and relabelled to the paper-point's."""
    root = tmp_path_factory.mktemp("exports")
    shutil.copytree(DATA / "paper-point", root / "paper-point")
    shutil.copytree(DATA / "convergence", root / "convergence")
    same = root / "same-walls"
    shutil.copytree(DATA / "convergence", same / "convergence")
    _relabel(same / "convergence", A._wall_model(root / "paper-point"))
    shutil.copytree(DATA / "paper-point", same / "paper-point")
    return root


@needs_exports
def test_different_wall_models_are_refused_in_one_line(exports, capsys):
    walls = (A._wall_model(exports / "convergence"), A._wall_model(exports / "paper-point"))
    if walls[0] == walls[1]:
        _relabel(exports / "convergence", "rigid" if walls[1] != "rigid" else "affine")
    result = A.additivity_test(exports / "convergence", exports / "paper-point")
    assert result.refused.startswith("not comparable: different wall models")
    assert not result.rows and result.verdict == "not comparable"
    table = A.additivity_table(result)
    assert table.count("\n") == 1 and table.startswith("Not comparable: different wall models")
    assert A.main([str(exports / "convergence"), str(exports / "paper-point"), "--write"]) == 0
    assert capsys.readouterr().out == table
    doc = json.loads((exports / "paper-point" / "additivity.json").read_text())
    assert doc["comparable"] is False and doc["rows"] == []


@needs_exports
def test_the_same_wall_model_is_compared(exports):
    conv, point = exports / "same-walls" / "convergence", exports / "same-walls" / "paper-point"
    result = A.additivity_test(conv, point)
    assert not result.refused
    assert {r.preset for r in result.rows} == {"poly-kinetic", "poly-static"}
    assert len(result.rows) == 2 * len(CV.QUANTITIES)
    fits = json.loads((conv / "convergence.json").read_text())["fits"]
    rho_c = {row.split(",")[0]: float(row.split(",")[4])
             for row in (point / "rho_c.csv").read_text().splitlines()[1:]}
    for r in result.rows:
        assert r.predicted == pytest.approx(fits[r.preset][r.quantity]["at_paper"])
        if r.quantity == "rho_c_b0":
            assert r.measured == pytest.approx(rho_c[f"systems/{r.preset}"])
    assert result.verdict in ("agree", "disagree", "not yet")
    A.write_additivity(result, point)
    lines = (point / "additivity.csv").read_text().splitlines()
    assert lines[0].startswith("preset,quantity,measured") and len(lines) == 1 + len(result.rows)


@needs_exports
def test_a_paper_point_off_the_study_s_target_is_refused(exports, tmp_path):
    conv = tmp_path / "convergence"
    shutil.copytree(exports / "same-walls" / "convergence", conv)
    doc = json.loads((conv / "convergence.json").read_text())
    doc["budget"]["target_n"] = 4000
    (conv / "convergence.json").write_text(json.dumps(doc))
    result = A.additivity_test(conv, exports / "same-walls" / "paper-point")
    assert result.refused.startswith("not comparable: the paper-point export is not at")


@needs_exports
def test_additivity_pair_finds_the_other_export(exports):
    same = exports / "same-walls"
    assert A.additivity_pair(same / "convergence") == ((same / "convergence").resolve(),
                                                       (same / "paper-point").resolve())
    assert A.additivity_pair(same / "paper-point") == ((same / "convergence").resolve(),
                                                       (same / "paper-point").resolve())
    assert A.additivity_pair(same) is None
