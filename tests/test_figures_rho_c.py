"""The ρ_c figure on the tiny reproduction: its points are the sweeps' ρ_c as recorded by the
ensemble command (sweep.csv, the base system's summary), NaN points are left out and counted,
the 68 % intervals of an exported reproduction's rho_c.csv become the error bars, the paper's
ranges are shaded, one sweep draws its panel alone, and no sweep is MissingData."""

import csv
import math
import re
import shutil

import numpy as np
import pytest

from forcetopo.ensemble import read_summary
from forcetopo.figures import _style
from forcetopo.figures.rho_c import figure_rho_c, sweep_points
from forcetopo.figures.sources import FigureSources, MissingData, load_sources

PNG = b"\x89PNG\r\n\x1a\n"
BASE = {"mu": 0.5, "rp": 0.2}  # the base system, poly-static


@pytest.fixture(scope="module")
def sources(tiny_reproduction):
    return load_sources([tiny_reproduction])


@pytest.fixture(scope="module")
def fig(sources):
    return figure_rho_c(sources)


def _recorded(root, key):
    """{value: (rho_c_b0, rho_c_z)} from the sweep's sweep.csv plus the base system."""
    table = {}
    with open(root / key / "sweep.csv", newline="") as fh:
        for row in csv.DictReader(fh):
            table[float(row[key])] = tuple(float(row[c]) if row[c] else math.nan
                                           for c in ("rho_c_b0", "rho_c_z"))
    base = read_summary(root / "systems" / "poly-static")
    table.setdefault(BASE[key], (base.rho_c_b0, base.rho_c_z))
    return dict(sorted(table.items()))


def _line(ax, gid):
    (line,) = [ln for ln in ax.get_lines() if ln.get_gid() == gid]
    return line


def test_saves_png_and_pdf(fig, tmp_path):
    paths = _style.save_figure(fig, tmp_path, "rho_c")
    png, pdf = (p.read_bytes() for p in paths)
    assert png.startswith(PNG) and len(png) > 10_000
    assert pdf.startswith(b"%PDF")


def test_points_are_the_recorded_rho_c_at_their_values(fig, tiny_reproduction):
    axes = fig.axes[:2]
    assert axes[0].get_shared_y_axes().joined(axes[0], axes[1])
    assert "rho" in axes[0].get_ylabel() and "mu" in axes[0].get_xlabel()
    assert "r_p" in axes[1].get_xlabel()
    for ax, key in zip(axes, ("mu", "rp")):
        recorded = _recorded(tiny_reproduction, key)
        assert len(recorded) >= 4  # 3-4 sweep values and the base system
        for column, method in enumerate(("b0", "z")):
            expected = [(v, r[column]) for v, r in recorded.items() if math.isfinite(r[column])]
            line = _line(ax, f"rho_c-{method}")
            np.testing.assert_allclose(line.get_xdata(), [v for v, _ in expected])
            np.testing.assert_allclose(line.get_ydata(), [r for _, r in expected], rtol=1e-12)
            missing = sum(not math.isfinite(r[column]) for r in recorded.values())
            note = [t.get_text() for t in ax.texts if t.get_gid() == "rho_c-note"][0]
            name = {"b0": "B0", "z": "Z"}[method]
            assert re.search(fr"\b{name} {missing} of {len(recorded)}\b", note), note


def test_paper_ranges_are_shaded(fig):
    for ax, (lo, hi) in zip(fig.axes[:2], ((0.79, 0.83), (0.785, 0.81))):
        (band,) = [p for p in ax.patches if str(p.get_label()).startswith("paper")]
        y0, y1 = band.get_y(), band.get_y() + band.get_height()
        assert (y0, y1) == pytest.approx((lo, hi))


def test_sweep_points_drops_nan_and_counts_it(sources):
    entries = sources.sweep("mu")
    values = [e.rho_c["b0"][0] for e in entries]
    x, value, lo, hi, omitted = sweep_points(entries, "mu", "b0")
    assert omitted == sum(not math.isfinite(v) for v in values)
    assert x.size + omitted == len(entries)
    assert np.all(np.isfinite(value)) and np.all(np.diff(x) > 0)
    assert np.all(np.isnan(lo)) and np.all(np.isnan(hi))  # no rho_c.csv: bounds unknown


def test_rho_c_csv_intervals_become_error_bars(tiny_reproduction, tmp_path):
    # an exported reproduction: summaries only, and rho_c.csv with made-up 68 % intervals
    rows = []
    for k, rel in enumerate(["systems/poly-static", "mu/mu=0.0", "mu/mu=0.1", "mu/mu=0.2",
                             "mu/mu=0.4", "rp/rp=0.1", "rp/rp=0.3", "rp/rp=0.4"]):
        (tmp_path / rel).mkdir(parents=True)
        shutil.copy(tiny_reproduction / rel / "summary.h5", tmp_path / rel / "summary.h5")
        b0 = 0.80 - 0.002 * k if k != 2 else math.nan  # mu=0.1: B0 undetermined
        rows.append(dict(ensemble=rel, rho_c_b0=b0, rho_c_b0_lo=b0 - 0.01,
                         rho_c_b0_hi=b0 + 0.02, rho_c_z=0.79, rho_c_z_lo="", rho_c_z_hi=""))
    with open(tmp_path / "rho_c.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=["ensemble", "role", "key", "value", "rho_c_b0",
                                                "rho_c_b0_lo", "rho_c_b0_hi", "rho_c_z",
                                                "rho_c_z_lo", "rho_c_z_hi", "realizations"])
        writer.writeheader()
        writer.writerows({**r, "rho_c_b0": "" if math.isnan(r["rho_c_b0"]) else r["rho_c_b0"]}
                         for r in rows)
    fig = figure_rho_c(load_sources([tmp_path]))
    ax_mu = fig.axes[0]
    line = _line(ax_mu, "rho_c-b0")
    # mu = 0, 0.2, 0.4 and the base at 0.5; mu = 0.1 omitted
    np.testing.assert_allclose(line.get_xdata(), [0.0, 0.2, 0.4, 0.5])
    np.testing.assert_allclose(line.get_ydata(), [0.798, 0.794, 0.792, 0.800])
    (bars,) = [c for c in ax_mu.collections if c.get_segments() and
               len(c.get_segments()) == 4]
    spans = sorted((seg[:, 1].min(), seg[:, 1].max()) for seg in bars.get_segments())
    expected = sorted((y - 0.01, y + 0.02) for y in (0.798, 0.794, 0.792, 0.800))
    np.testing.assert_allclose(spans, expected, rtol=1e-12)
    # Z has no bounds: no error bars of Z, every Z point drawn
    assert len(ax_mu.collections) == 1
    np.testing.assert_allclose(_line(ax_mu, "rho_c-z").get_ydata(), [0.79] * 5)


@pytest.mark.parametrize("key", ["mu", "rp"])
def test_one_sweep_draws_its_panel_alone(sources, tiny_reproduction, key):
    # a user with the mu sweep only (forcetopo figures runs/mu/) gets the mu panel
    other = {"mu": "rp", "rp": "mu"}[key]
    kept = FigureSources([e for e in sources.entries
                          if not (e.sweep is not None and e.sweep["key"] == other)])
    fig = figure_rho_c(kept)
    (ax,) = [a for a in fig.axes if re.match(r"a\)", a.get_title(loc="left"))]
    assert not any(re.match(r"b\)", a.get_title(loc="left")) for a in fig.axes)
    assert {"mu": "mu", "rp": "r_p"}[key] in ax.get_xlabel()
    recorded = _recorded(tiny_reproduction, key)
    expected = [(v, r[0]) for v, r in recorded.items() if math.isfinite(r[0])]
    np.testing.assert_allclose(_line(ax, "rho_c-b0").get_xdata(), [v for v, _ in expected])


def test_no_sweep_is_missing_data(sources):
    kept = FigureSources([e for e in sources.entries if e.sweep is None])
    with pytest.raises(MissingData, match="rho_c: no mu sweep and no rp sweep"):
        figure_rho_c(kept)
