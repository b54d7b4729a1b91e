"""The convergence study (``forcetopo reproduce --budget convergence``): its plan and cost, the
fits and extrapolation on data with a known truth, the claims column's rules, and the whole
pipeline (run -> analysis -> export -> figures -> filled column) on a tiny variant."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from forcetopo.errors import InputError
from forcetopo.reproduce import convergence as CV
from forcetopo.reproduce import convergence_claims as CC

DATA = Path(__file__).resolve().parents[1] / "data" / "reproduction" / "convergence"

TINY = CV.ConvergenceBudget(
    "convergence", vcs=(4e-3, 2e-3), ns=(100, 200), n_ref=100, vc_ref=2e-3, realizations=2,
    systems=("poly-kinetic",), vc_only=("mono-kinetic",), target_vc=2e-3, target_n=150,
    size_check_n=400, description="test: N = 100, 2 vc values, 2 sizes, 2 realizations")


# ----------------------------------------------------------------------------- plan and cost


def test_the_convergence_budget_spans_the_paper_and_fits_two_hours_on_two_cores():
    b = CV.CONVERGENCE_BUDGETS["convergence"]
    points = CV.convergence_points(b)
    assert max(b.vcs) == 4e-4 and min(b.vcs) == 2.5e-5 and b.n_ref == 1000
    assert min(b.ns) == 500 and max(b.ns) == 4000 and b.vc_ref == 1e-4
    # both polydisperse systems on both series, mono-kinetic on vc; each point once
    names = [p.name for p in points]
    assert len(names) == len(set(names))
    for preset in ("poly-kinetic", "poly-static"):
        assert {p.vc for p in points if p.preset == preset and p.n == 1000} == set(b.vcs)
        assert {p.n for p in points if p.preset == preset and p.vc == 1e-4} == set(b.ns)
    assert {p.n for p in points if p.preset == "mono-kinetic"} == {1000}
    assert all(p.realizations == 10 for p in points
               if (p.n, p.vc) not in dict(b.fewer))
    assert CV.convergence_core_seconds(b) <= 2 * 2 * 3600  # <= 2 h on 2 workers (model)
    lines = CV.convergence_lines(b, 2)
    assert any("expected: about" in line and "wall time on 2 workers" in line for line in lines)
    assert any("fewer where the cost model demands" in line for line in lines)


# ----------------------------------------------------------------------------- fits


def test_extrapolation_recovers_known_lines():
    """Exact data q = 0.8 - 40 vc on the vc series and q = q_ref + 0.3 (1/sqrt(N) -
    1/sqrt(n_ref)) on the N series: the model's value at the paper's parameters is exact."""
    b = CV.CONVERGENCE_BUDGETS["convergence"]
    points = [p for p in CV.convergence_points(b) if p.preset == "poly-kinetic"]
    truth_vc = lambda vc: 0.8 - 40.0 * vc  # noqa: E731
    ref = truth_vc(b.vc_ref)
    truth_n = lambda n: ref + 0.3 * (n ** -0.5 - b.n_ref ** -0.5)  # noqa: E731
    values = np.array([truth_vc(p.vc) if p.n == b.n_ref else truth_n(p.n) for p in points])
    fit = CV._extrapolate(b, points, "poly-kinetic", values, np.full(values.size, 1e-3))
    assert fit["vc_slope"] == pytest.approx(-40.0) and fit["n_slope"] == pytest.approx(0.3)
    expected = truth_vc(b.target_vc) + 0.3 * (b.target_n ** -0.5 - b.n_ref ** -0.5)
    assert fit["at_paper"] == pytest.approx(expected)
    assert fit["size_check_change"] == pytest.approx(
        0.3 * (b.size_check_n ** -0.5 - b.target_n ** -0.5))
    # a system on the vc series only is extrapolated in vc alone
    mk = [p for p in CV.convergence_points(b) if p.preset == "mono-kinetic"]
    fit = CV._extrapolate(b, mk, "mono-kinetic", np.array([truth_vc(p.vc) for p in mk]),
                          np.full(len(mk), 1e-3))
    assert fit["at_paper"] == pytest.approx(truth_vc(b.target_vc)) and fit["n_shift"] == 0.0


def test_weighted_line_follows_the_precise_points_and_skips_nan():
    x = np.array([0.0, 1.0, 2.0, 3.0])
    y = np.array([0.0, 1.0, 2.0, 30.0])
    a, b = CV._line(x, y, np.array([0.01, 0.01, 0.01, 1e3]))
    assert a == pytest.approx(0.0, abs=1e-3) and b == pytest.approx(1.0, abs=1e-3)
    a, b = CV._line(x, np.array([0.0, np.nan, 2.0, 3.0]), None)
    assert b == pytest.approx(1.0)
    assert all(math.isnan(v) for v in CV._line(x, np.array([1.0, np.nan, np.nan, np.nan]),
                                               None))


def test_quantities_of_synthetic_stacks():
    """B0/N at the jamming point, the peak at 0.85 and the B0/Np minimum, on stacks made to
    have them where stated."""
    grid = np.round(np.arange(0.62, 0.9001, 0.005), 6)
    thr = np.linspace(0.0, 3.0, 31)
    r, p, t = 3, grid.size, thr.size
    n = np.full((r, p), 100.0)
    b0 = np.ones((r, p, t))
    j = int(np.argmin(np.abs(grid - 0.79)))
    k = int(np.argmin(np.abs(thr - 1.6)))
    b0[:, j, k] = [4.0, 5.0, 6.0]  # mean B0/N there: 0.05
    b0[:, int(np.argmin(np.abs(grid - 0.85))), 12] = 9.0  # peak B0/N at 0.85: 0.09
    npart = np.full((r, p, t), 10.0)
    one = int(np.argmin(np.abs(thr - 1.0)))
    npart[:, :, one] = 10.0 + 20.0 * np.exp(-((grid - 0.84) / 0.02) ** 2)  # B0/Np min at 0.84
    z = np.tile(3.0 + np.tanh((grid - 0.8) / 0.01), (r, 1))
    q = CV._quantities(grid, thr, {"b0": b0, "z": z, "n": n, "np": npart}, np.arange(r))
    assert q["b0_per_n_jamming"] == pytest.approx(0.05)
    assert q["b0_per_n_peak"] == pytest.approx(0.09)
    assert q["b0_np_min_rho"] == pytest.approx(0.84)
    assert q["b0_np_rise"] == pytest.approx(1.0 / (10.0 + 20.0 * math.exp(-9.0)) - 1 / 30.0)
    assert q["rho_c_z"] == pytest.approx(0.80, abs=0.003)


# ----------------------------------------------------------------------------- the column


def _doc(fits, points=()):
    return {"budget": TINY.to_dict(), "fits": fits, "points": list(points),
            "quantities": {k: v[0] for k, v in CV.QUANTITIES.items()}}


def test_paper_column_rules():
    ids = ["rho_c_b0_equals_z", "rho_c_b0_mu_range", "b0_per_n_size_independent",
           "mono_kinetic_b0_np_minimum", "b0_peak_narrows"]
    assert set(CC.paper_column(None, ids).values()) == {CC.NOT_RUN}
    fits = {"poly-kinetic": {"rho_c_offset": {"at_paper": 0.002, "at_paper_error": 0.001}},
            "mono-kinetic": {"rho_c_offset": {"at_paper": 0.003, "at_paper_error": 0.001}},
            "poly-static": {"rho_c_b0": {"at_paper": 0.815, "at_paper_error": 0.002}}}
    cells = CC.paper_column(_doc(fits), ids)
    assert cells["rho_c_b0_equals_z"].startswith("**agree**")
    assert "0.8150 ± 0.0020" in cells["rho_c_b0_mu_range"]
    assert cells["b0_peak_narrows"] == CC.NOT_RUN
    # rows 13 and 16 are the machine table's rows on the study's summaries: none given
    assert "summaries are needed" in cells["b0_per_n_size_independent"]
    assert "summaries are needed" in cells["mono_kinetic_b0_np_minimum"]
    fits["poly-kinetic"]["rho_c_offset"]["at_paper"] = 0.02  # outside in 1 of 2: not yet
    cells = CC.paper_column(_doc(fits), ids)
    assert cells["rho_c_b0_equals_z"].startswith("**not yet**")


def _study(monkeypatch, entries):
    """A study whose summaries are ``entries`` (the test-made ones of the claim rows' tests)."""
    monkeypatch.setattr(CC, "_study_entries", lambda doc, directory: list(entries))
    budget = CV.CONVERGENCE_BUDGETS["convergence"]
    return {"budget": budget.to_dict(), "fits": {}, "points": [], "quantities": {}}


def _entry(preset, s, n, vc, rho_c):
    from forcetopo.figures.sources import EnsembleEntry

    return EnsembleEntry(path=Path(f"{preset}/n{n}_vc{vc:.2g}"), summary=s, label=preset,
                         preset=preset, n=n, rp=0.0 if preset.startswith("mono") else 0.2,
                         mu=0.5, kt=0.0, vc=vc, static=False, sweep=None, snapshots=None,
                         rho_c={w: (rho_c, rho_c - 0.001, rho_c + 0.001) for w in ("b0", "z")})


@pytest.mark.parametrize("scale, verdict", [(1.0, "agree"), (1.5, "disagree")])
def test_size_row_of_the_column_is_the_collapse_on_the_n_series(monkeypatch, tmp_path, scale,
                                                                verdict):
    """B0/N depending on ρ only through ρ − ρ_c(N), ρ_c moving with N: the N series collapses
    (agree); 50 % more clusters at the larger sizes: it does not (disagree)."""
    from test_reproduce_claim_rows import network, summary

    b = CV.CONVERGENCE_BUDGETS["convergence"]
    entries = [_entry("poly-kinetic", summary(n=n, b0_per_n=network(
        0.81 - 0.5 / math.sqrt(n), scale=1.0 if n == 500 else scale)), n, b.vc_ref,
                      0.81 - 0.5 / math.sqrt(n)) for n in b.ns]
    cell = CC.paper_column(_study(monkeypatch, entries), ["b0_per_n_size_independent"],
                           tmp_path)["b0_per_n_size_independent"]
    assert cell.startswith(f"**{verdict}**"), cell
    assert "N = 500 against N=1000" in cell and "N = 500–4000 at vc = 0.0001" in cell
    if verdict == "agree":
        assert "moves as -0.50 ± " in cell  # ρ_c(N) = 0.81 − 0.5/√N, recovered


@pytest.mark.parametrize("minimum, verdict", [(0.85, "agree"), (None, "disagree")])
def test_minimum_row_of_the_column_is_the_parabola_test_at_the_paper_s_vc(monkeypatch, tmp_path,
                                                                          minimum, verdict):
    """mono-kinetic at the paper's vc: a B0/Np minimum at 0.85 with a rise after it agrees; a
    curve that only falls (its lowest point at the window's end) disagrees, a test that can
    fail for the minimum's existence. The other vc points are not used."""
    from test_reproduce_claim_rows import RHO, T, summary

    b = CV.CONVERGENCE_BUDGETS["convergence"]
    curve = (0.05 + 10 * (RHO - minimum) ** 2) if minimum else 0.5 - 0.5 * RHO
    other = 0.05 + 10 * (RHO - 0.85) ** 2 if not minimum else 0.5 - 0.5 * RHO
    entries = [_entry("mono-kinetic", summary(b0_per_np=np.tile(c[:, None], (1, T.size))),
                      b.n_ref, vc, 0.80) for c, vc in ((other, b.vc_ref), (curve, b.target_vc))]
    cell = CC.paper_column(_study(monkeypatch, entries), ["mono_kinetic_b0_np_minimum"],
                           tmp_path)["mono_kinetic_b0_np_minimum"]
    assert cell.startswith(f"**{verdict}**"), cell
    assert "measured at vc = 2.5e-05, N = 1000" in cell


@pytest.mark.skipif(not (DATA / "convergence.json").is_file(), reason="no committed study")
def test_study_entries_carry_the_points_rho_c():
    doc = CV.read_convergence(DATA)
    entries = CC._study_entries(doc, DATA)
    assert len(entries) == len(doc["points"])
    for e in entries:
        p = next(p for p in doc["points"] if p["name"] == f"{e.preset}/n{e.n}_vc{e.vc:.2g}")
        v, err = p["values"]["rho_c_b0"], p["errors"]["rho_c_b0"]
        assert e.rho_c["b0"] == pytest.approx((v, v - err, v + err))


def test_read_convergence_refuses_other_files(tmp_path):
    with pytest.raises(InputError, match="not found"):
        CV.read_convergence(tmp_path)
    (tmp_path / "convergence.json").write_text(json.dumps({"format": "other"}))
    with pytest.raises(InputError, match="not a forcetopo convergence file"):
        CV.read_convergence(tmp_path)


# ----------------------------------------------------------------------------- end to end


@pytest.fixture(scope="module")
def tiny_study(tmp_path_factory):
    """The tiny study run through ``forcetopo reproduce --budget convergence``."""
    from forcetopo.cli import main

    root = tmp_path_factory.mktemp("convergence")
    mp = pytest.MonkeyPatch()
    mp.setitem(CV.CONVERGENCE_BUDGETS, "convergence", TINY)
    argv = ["reproduce", "--budget", "convergence", "--out", str(root / "run"), "--data-out",
            str(root / "data"), "--figures-out", str(root / "figures"), "--workers", "2",
            "--resamples", "8", "--quiet"]
    try:
        code = main(argv)
    finally:
        mp.undo()
    return root, argv, code


@pytest.mark.slow  # a tiny convergence study (~30 s of CPU)
def test_tiny_study_end_to_end(tiny_study, capsys):
    root, argv, code = tiny_study
    assert code == 0
    data = root / "data"
    for point in CV.convergence_points(TINY):
        assert (root / "run" / point.name / "summary.h5").exists()
        assert (data / point.name / "summary.h5").exists()
    for name in ("points.csv", "extrapolation.csv", "convergence.json"):
        assert (data / name).exists(), name
    doc = CV.read_convergence(data)
    assert doc["budget"]["name"] == "convergence" and len(doc["points"]) == 5
    assert doc["replicates"] == 8 and set(doc["fits"]) == {"poly-kinetic", "mono-kinetic"}
    assert doc["fits"]["poly-kinetic"]["rho_c_z"]["model"] == "vc and 1/sqrt(N)"
    assert doc["fits"]["mono-kinetic"]["rho_c_z"]["model"] == "vc only (N = 100)"
    header = (data / "points.csv").read_text().splitlines()[0]
    assert header.startswith("ensemble,preset,n,vc,realizations,rho_c_b0,rho_c_b0_error")
    assert len((data / "extrapolation.csv").read_text().splitlines()) == 1 + 2 * len(
        CV.QUANTITIES)
    for stem in ("convergence-vc", "convergence-n"):
        assert (root / "figures" / f"{stem}.png").stat().st_size > 10_000


@pytest.mark.slow  # the rerun and the redraw of the end-to-end study above (14 s)
def test_tiny_study_rerun_and_redraw(tiny_study, tmp_path, monkeypatch, capsys):
    from forcetopo.cli import main

    root, argv, _ = tiny_study
    before = CV.read_convergence(root / "data")
    monkeypatch.setitem(CV.CONVERGENCE_BUDGETS, "convergence", TINY)
    capsys.readouterr()
    assert main(argv) == 0  # nothing left to simulate; the same analysis
    out, err = capsys.readouterr()
    assert "budget convergence:" in err and "expected: about" in err
    assert "| system | quantity |" in out and "convergence.json" in out
    after = CV.read_convergence(root / "data")
    assert after["points"] == before["points"] and after["fits"] == before["fits"]
    assert main(["reproduce", "--from-data", str(root / "data"), "--figures-out",
                 str(tmp_path / "f")]) == 0
    assert (tmp_path / "f" / "convergence-n.png").exists()


@pytest.mark.slow  # a tiny convergence study (~30 s of CPU)
def test_tiny_study_fills_the_claims_column(tiny_study, tiny_reproduction, tmp_path, capsys):
    from forcetopo.cli import claims as claims_cli

    root, _, _ = tiny_study
    md = tmp_path / "doc.md"
    md.write_text("<!-- convergence -->\nSTALE-SECTION\n<!-- /convergence -->\n\n"
                  "<!-- claims -->\nSTALE-SECTION\n<!-- /claims -->\n")
    assert claims_cli.main([str(tiny_reproduction), "--fill", str(md)]) == 0  # no study: not run
    text = md.read_text()
    assert "| at the paper's parameters |" in text and "Results pending" in text
    rows = [line for line in text.splitlines() if line.startswith("| ") and "**" in line]
    assert rows and all(line.endswith("| not run |") for line in rows)
    assert claims_cli.main([str(tiny_reproduction), "--fill", str(md), "--convergence",
                   str(root / "data")]) == 0
    text = md.read_text()
    assert "STALE-SECTION" not in text and "Results pending" not in text
    assert "convergence-vc.png" in text and "| poly-kinetic | ρ_c from Z(ρ) |" in text
    row = next(line for line in text.splitlines() if "ρ_c(B0) and Z(ρ) occur" in line
               or "inflection points of B0" in line)
    assert not row.endswith("| not run |")
    capsys.readouterr()


@pytest.mark.parametrize("extra, message", [
    ([], "give --out"),
    (["--out", "{tmp}/r", "--data-out", "{tmp}/r/data"], "lies inside --out"),
])
def test_convergence_cli_refuses_bad_paths_before_running(tmp_path, extra, message):
    import subprocess
    import sys

    argv = [a.replace("{tmp}", str(tmp_path)) for a in extra]
    r = subprocess.run([sys.executable, "-m", "forcetopo", "reproduce", "--budget",
                        "convergence", *argv], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.startswith("Error:") and message in r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "r" / "poly-kinetic").exists()
