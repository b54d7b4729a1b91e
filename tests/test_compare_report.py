"""The comparison plot and table: the d(ρ) panel shades exactly the ρ within the level
``distance + spread``, not the whole interval [rho_low, rho_high] across a bump; it marks
the ensemble's ρ_c (or says there is none) and the second minimum inside the range; without
a spread the table and compare.csv give no range (n/a, empty cells) and the match is warned;
compare.json records both."""

import csv
import json
import math

import numpy as np
import pytest

from forcetopo.compare import (
    DistanceProfile,
    PhotoComparison,
    PhotoCurves,
    PhotoDisks,
    SimulatedCurves,
    best_match,
    match_warnings,
)
from forcetopo.compare.report import (
    comparison_figure,
    format_table,
    mark_rho_c,
    rho_c_marks,
    within_level_runs,
    write_compare_csv,
    write_provenance_json,
)


def test_a_bump_inside_the_interval_is_not_shaded():
    # the machine run's test.jpg profile in small: within the level 0.044 at 0.690-0.695
    # and 0.730-0.740, above it at 0.700-0.725 (d ≈ 0.055)
    rho = [0.685, 0.690, 0.695, 0.700, 0.705, 0.725, 0.730, 0.735, 0.740, 0.745]
    d = [0.050, 0.033, 0.043, 0.061, 0.056, 0.053, 0.040, 0.026, 0.015, 0.045]
    runs = within_level_runs(rho, d, 0.0443)
    assert runs == [pytest.approx((0.6875, 0.6975)), pytest.approx((0.7275, 0.7425))]
    # every ρ with d <= level lies in a run, none with d > level does
    for r, v in zip(rho, d):
        assert any(lo < r < hi for lo, hi in runs) == (v <= 0.0443)


def test_lone_rho_and_nothing_within():
    assert within_level_runs([0.60, 0.61, 0.62], [0.3, 0.1, 0.3], 0.15) == \
        [pytest.approx((0.605, 0.615))]
    assert within_level_runs([0.60, 0.61], [0.3, 0.3], 0.1) == []
    assert within_level_runs([0.60, 0.61], [0.1, 0.1], 0.1) == [pytest.approx((0.595, 0.615))]


# ----------------------------------------------------------------------------- plot, table


def _sim(rho_c_b0=math.nan, rho_c_z=math.nan, count=2):
    rho = np.round(np.arange(0.62, 0.905, 0.01), 6)
    t = np.linspace(0, 4, 21)
    mean = {q: np.outer(rho - 0.6, np.exp(-t)) for q in ("b0", "b1")}
    std = {q: np.full(mean[q].shape, 0.01 if count > 1 else np.nan) for q in mean}
    return SimulatedCurves(source="hand", rho=rho, thresholds=t, mean=mean, std=std,
                           count=np.full(rho.size, count), n=np.full(rho.size, 100.0),
                           resolution=10.0, min_hole_area=5, rho_c_b0=rho_c_b0,
                           rho_c_z=rho_c_z)


def _comparison(sim, d):
    d = np.asarray(d, dtype=float)
    spread = np.full(d.size, 0.01 if sim.count[0] > 1 else np.nan)
    profile = DistanceProfile(rho=sim.rho, d=d, by_quantity={"b0": d, "b1": d},
                              spread=spread, quantities=("b0", "b1"), fbar_max=3.0,
                              n_thresholds=16, count=sim.count)
    t = sim.thresholds
    curves = PhotoCurves(path="photo.png", thresholds=t, b0=np.arange(t.size)[::-1],
                         b1=np.zeros(t.size, np.int64), b1_raw=np.zeros(t.size, np.int64),
                         n_disks=50, resolution=10.0, repainted=True, min_hole_area=5)
    disks = PhotoDisks(path="photo.png", shape=(100, 100), centers=np.zeros((1, 2)),
                       radii=np.ones(1), g2=np.ones(1), f_bar=np.ones(1),
                       contacts=np.zeros((0, 2), np.int64), field="dark")
    match = best_match(profile)
    return PhotoComparison(disks=disks, curves=curves, profile=profile, match=match,
                           warnings=tuple(match_warnings(match, profile)))


def _two_dips(rho):
    # a parabola with its minimum 0.020 at 0.75 and, past a bump of 0.035 at 0.77, a second
    # dip of 0.022 at 0.78; both within the level 0.030 (the range ~0.68-0.82)
    d = 0.02 + 2.0 * (rho - 0.75) ** 2
    d = np.where(np.abs(rho - 0.78) < 0.004, 0.022, d)
    return np.where(np.abs(rho - 0.77) < 0.004, 0.035, d)


def _legend_labels(ax):
    return [t.get_text() for t in ax.get_legend().get_texts()]


def test_the_d_panel_marks_rho_c_and_the_second_minimum_inside_the_range():
    sim = _sim(rho_c_b0=0.81, rho_c_z=0.806)
    c = _comparison(sim, _two_dips(sim.rho))
    assert c.match.rho_best == pytest.approx(0.75)
    assert c.match.rho_low < c.match.rho_second < c.match.rho_high  # inside the range
    assert c.match.rho_second == pytest.approx(0.78)
    fig = comparison_figure(c, sim)
    ax = fig.axes[2]
    labels = _legend_labels(ax)
    assert r"$\rho_c$ (B0) = 0.810" in labels and r"$\rho_c$ (Z) = 0.806" in labels
    assert r"second $\rho$ = 0.780" in labels
    vertical = [line.get_xdata()[0] for line in ax.get_lines()
                if len(set(line.get_xdata())) == 1 and len(line.get_xdata()) == 2]
    assert sorted(vertical) == [pytest.approx(0.806), pytest.approx(0.81)]
    # the marker of the second minimum sits at its ρ and d
    (square,) = [line for line in ax.get_lines() if line.get_marker() == "s"]
    assert square.get_xdata()[0] == pytest.approx(0.78)
    assert square.get_ydata()[0] == pytest.approx(0.022)


def test_without_rho_c_the_plot_says_so():
    sim = _sim()
    assert rho_c_marks(sim) == []
    c = _comparison(sim, _two_dips(sim.rho))
    ax = comparison_figure(c, sim).axes[2]
    assert not any("rho_c" in label for label in _legend_labels(ax))
    assert any("none in the ensemble summary" in t.get_text() for t in ax.texts)
    from matplotlib.figure import Figure

    ax = Figure().subplots()
    assert mark_rho_c(ax, _sim(rho_c_b0=0.8)) == [0.8]      # one of the two known


def test_one_realization_no_range_in_the_table_and_warned(tmp_path):
    sim = _sim(count=1)
    c = _comparison(sim, _two_dips(sim.rho))
    assert math.isnan(c.match.spread)
    row = format_table([c]).splitlines()[1]
    assert "0.750-0.750" not in row and "n/a (1 realization)" in row
    assert math.isnan(c.match.rho_low) and math.isnan(c.match.rho_high)
    write_compare_csv(tmp_path / "compare.csv", [c], sim)
    with open(tmp_path / "compare.csv", newline="") as f:
        cells = next(csv.DictReader(f))
    assert cells["rho_low"] == cells["rho_high"] == "" and cells["spread"] == ""
    assert "one realization" in cells["warnings"]
    assert len(c.warnings) == 1 and "one realization" in c.warnings[0]
    ax = comparison_figure(c, sim).axes[2]
    assert any("no spread" in t.get_text() for t in ax.texts)
    write_provenance_json(tmp_path / "compare.json", [c], sim)
    record = json.loads((tmp_path / "compare.json").read_text())
    assert record["photos"][0]["warnings"] == list(c.warnings)
    assert record["rho_c_b0"] is None
    # two realizations: a range, no warning
    sim = _sim(count=2, rho_c_b0=0.81)
    c = _comparison(sim, _two_dips(sim.rho))
    m = c.match
    assert c.warnings == () and m.rho_low < m.rho_high
    assert f"{m.rho_low:.3f}-{m.rho_high:.3f}" in format_table([c]).splitlines()[1]
    # the table says which field the photo was read in
    head, row = format_table([c]).splitlines()[:2]
    assert head.split()[-2:] == ["field", "mode"]
    assert row.split()[-2:] == [c.disks.field, c.mode]
    write_provenance_json(tmp_path / "compare.json", [c], sim)
    assert json.loads((tmp_path / "compare.json").read_text())["rho_c_b0"] == 0.81
