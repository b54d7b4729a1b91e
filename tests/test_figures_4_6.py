"""Figures 4, 5 and 6 on the tiny reproduction: they draw and save, plot the summaries'
numbers (checked against quantities recomputed from the summaries and run files, and against
invariants such as Np non-increasing in F̄), mark the hexagonal g(r) peaks, and raise
MissingData when a system or its snapshots are absent."""

import dataclasses
import math

import numpy as np
import pytest

from forcetopo.ensemble import read_summary
from forcetopo.figures import _style
from forcetopo.figures.fig4 import figure_4
from forcetopo.figures.fig5 import figure_5
from forcetopo.figures.fig6 import figure_6
from forcetopo.figures.sources import FigureSources, MissingData, load_sources
from forcetopo.io import read_snapshot, snapshot_table

from test_figures_1_3 import _panels

PNG = b"\x89PNG\r\n\x1a\n"
SYSTEMS = ("poly-kinetic", "poly-static", "mono-static", "mono-kinetic")


@pytest.fixture(scope="module")
def sources(tiny_reproduction):
    return load_sources([tiny_reproduction])


@pytest.fixture(scope="module")
def summaries(tiny_reproduction):
    """The four systems' summaries read directly (not through FigureSources)."""
    return {p: read_summary(tiny_reproduction / "systems" / p) for p in SYSTEMS}


@pytest.fixture(scope="module")
def fig4(sources):
    return figure_4(sources)


@pytest.fixture(scope="module")
def fig5(sources):
    return figure_5(sources, fbars=(0.0, 0.5, 1.0, 2.0))


@pytest.fixture(scope="module")
def fig6(sources):
    return figure_6(sources)




def _line(ax, label_start, *, exact=False):
    lines = [ln for ln in ax.get_lines() if (str(ln.get_label()) == label_start if exact
                                             else str(ln.get_label()).startswith(label_start))]
    assert len(lines) == 1, [ln.get_label() for ln in ax.get_lines()]
    return lines[0]


def _errorbar_line(ax, label_start):
    """The data line of the one errorbar container whose label starts with ``label_start``."""
    found = [c for c in ax.containers if str(c.get_label()).startswith(label_start)]
    assert len(found) == 1, [c.get_label() for c in ax.containers]
    return found[0].lines[0]


def _without(sources, preset=None, *, no_snapshots=None):
    entries = []
    for e in sources.entries:
        if e.sweep is None and e.preset == preset:
            continue
        if e.sweep is None and e.preset == no_snapshots:
            e = dataclasses.replace(e, snapshots=None)
        entries.append(e)
    return FigureSources(entries)


@pytest.mark.parametrize("name", ["fig4", "fig5", "fig6"])
def test_each_figure_saves_png_and_pdf(name, request, tmp_path):
    fig = request.getfixturevalue(name)
    paths = _style.save_figure(fig, tmp_path, name)
    assert [p.name for p in paths] == [f"{name}.png", f"{name}.pdf"]
    png, pdf = (p.read_bytes() for p in paths)
    assert png.startswith(PNG) and len(png) > 10_000
    assert pdf.startswith(b"%PDF") and len(pdf) > 5_000
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"{name}.pdf", f"{name}.png"]


def test_fig4_cross_sections_are_the_largest_mean_b0_per_n(fig4, summaries):
    ax = _panels(fig4)["d"]
    assert ax.get_xlabel() == _style.RHO and "/N" in ax.get_ylabel()
    for preset, s in summaries.items():
        n = s.parameters["config"]["n"]
        line = _line(ax, preset + " (")
        assert f"rp={s.parameters['config']['rp']:g}" in line.get_label()
        # B0 at the maximizing threshold F̄m is the largest mean B0 over the thresholds
        expected = np.nanmax(s.mean["b0"], axis=1) / n
        np.testing.assert_allclose(line.get_xdata(), s.rho_target)
        np.testing.assert_allclose(line.get_ydata(), expected, rtol=1e-12)
        np.testing.assert_allclose(line.get_ydata(), s.b0_at_fm / n, rtol=1e-12)


def test_fig4_maps_share_one_colour_scale_covering_every_map(fig4, summaries):
    panels = _panels(fig4)
    sets = []
    for letter, preset in zip("abc", ("poly-static", "mono-static", "mono-kinetic")):
        ax = panels[letter]
        assert preset in ax.get_title(loc="left")
        assert (ax.get_xlabel(), ax.get_ylabel()) == (_style.FBAR, _style.RHO)
        (cs,) = [c for c in ax.collections if hasattr(c, "levels")]
        sets.append(cs)
    for cs in sets[1:]:
        np.testing.assert_array_equal(cs.levels, sets[0].levels)
        assert cs.norm.vmin == sets[0].norm.vmin and cs.norm.vmax == sets[0].norm.vmax
    shown = [s.mean["b0_per_n"][:, s.thresholds <= 3.0 + 1e-12]
             for p, s in summaries.items() if p != "poly-kinetic"]
    top = max(float(np.nanmax(z)) for z in shown)
    assert sets[0].levels[0] == 0.0
    # the scale covers every map: its last level is the first round step at or above the top
    assert sets[0].levels[-2] < top <= sets[0].levels[-1] + 1e-12


def test_fig4_without_poly_kinetic_draws_three_cross_sections(sources):
    fig = figure_4(_without(sources, "poly-kinetic"))
    labels = [ln.get_label() for ln in _panels(fig)["d"].get_lines()]
    assert [lab.split(" ")[0] for lab in labels] == ["poly-static", "mono-static",
                                                    "mono-kinetic"]


def test_fig5_curves_are_np_and_b0_per_np_at_the_thresholds(fig5, summaries):
    panels = _panels(fig5)
    for row, preset in enumerate(("poly-static", "mono-static", "mono-kinetic")):
        s = summaries[preset]
        n = s.parameters["config"]["n"]
        ax_np, ax_ratio = panels["abcdef"[2 * row]], panels["abcdef"[2 * row + 1]]
        assert preset in ax_np.get_title(loc="left")
        assert ax_np.get_ylabel() == _style.NP and ax_ratio.get_ylabel() == _style.B0_NP
        previous = None
        for fbar in (0.0, 0.5, 1.0, 2.0):
            k = int(np.argmin(np.abs(s.thresholds - fbar)))
            assert s.thresholds[k] == pytest.approx(fbar)
            label = fr"$\bar F$ = {s.thresholds[k]:g}"
            line_np = _line(ax_np, label, exact=True)
            line_ratio = _line(ax_ratio, label, exact=True)
            y = np.asarray(line_np.get_ydata(), float)
            np.testing.assert_allclose(y, s.mean["np"][:, k], rtol=1e-12)
            np.testing.assert_allclose(line_ratio.get_ydata(), s.mean["b0_per_np"][:, k],
                                       rtol=1e-12)
            np.testing.assert_allclose(line_np.get_xdata(), s.rho_target)
            # invariants: 0 <= Np <= N, Np does not grow with the threshold, B0 <= Np
            ok = np.isfinite(y)
            assert np.all((y[ok] >= 0) & (y[ok] <= n))
            if previous is not None:
                assert np.all(y[ok] <= previous[ok] + 1e-9)
            ratio = np.asarray(line_ratio.get_ydata(), float)
            assert np.all(ratio[np.isfinite(ratio)] <= 1.0 + 1e-12)
            previous = y
    assert all(panels[c].get_xlabel() == _style.RHO for c in "ef")


def test_fig6_snapshots_are_realization_0_nearest_rho_090(fig6, tiny_reproduction):
    panels = _panels(fig6)
    for letter, preset in (("a", "mono-static"), ("b", "mono-kinetic")):
        ax = panels[letter]
        run = tiny_reproduction / "systems" / preset / "r0000.h5"
        rhos = [row["rho"] for row in snapshot_table(run)]
        index = int(np.argmin(np.abs(np.asarray(rhos) - 0.90)))
        snap = read_snapshot(run, index)
        assert preset in ax.get_title(loc="left")
        assert f"{snap.rho:.3f}" in ax.get_title(loc="left")
        (disks,) = ax.collections
        assert len(disks.get_paths()) == snap.radii.size
        np.testing.assert_allclose(disks.get_array(), snap.force / snap.force.mean())
        assert ax.get_xlabel() == _style.X_DAVE
    # one colour scale for both snapshots
    a, b = (panels[c].collections[0].norm for c in "ab")
    assert (a.vmin, a.vmax) == (b.vmin, b.vmax)


def test_fig6_contact_numbers_and_gr(fig6, summaries):
    panels = _panels(fig6)
    ax_c, ax_d = panels["c"], panels["d"]
    assert (ax_c.get_xlabel(), ax_c.get_ylabel()) == (_style.RHO, _style.Z)
    for preset, s in summaries.items():
        line = _errorbar_line(ax_c, preset + " (")
        np.testing.assert_allclose(line.get_ydata(), s.mean["z"], rtol=1e-12)
        assert line.get_linestyle() == ("--" if preset.startswith("poly") else "-")
        p = int(np.argmin(np.abs(s.rho_target - 0.90)))
        gr = _line(ax_d, preset + " (")
        np.testing.assert_allclose(gr.get_xdata(), 0.5 * (s.r_bins[1:] + s.r_bins[:-1]))
        np.testing.assert_allclose(gr.get_ydata(), s.mean["gr"][p], rtol=1e-12)
    # static friction thin, kinetic thick (as in the paper)
    assert (_errorbar_line(ax_c, "mono-kinetic").get_linewidth()
            > _errorbar_line(ax_c, "mono-static").get_linewidth())
    assert ax_d.get_xlabel() == _style.R_DAVE


def test_fig6_marks_the_hexagonal_peaks(fig6):
    ax = _panels(fig6)["d"]
    marks = [ln for ln in ax.get_lines() if ln.get_gid() == "hexagonal-peak"]
    xs = sorted(float(ln.get_xdata()[0]) for ln in marks)
    np.testing.assert_allclose(xs, [1.0, math.sqrt(3.0), 2.0])
    for ln in marks:  # vertical lines
        assert ln.get_xdata()[0] == ln.get_xdata()[1]


@pytest.mark.parametrize("figure", [figure_4, figure_5, figure_6])
@pytest.mark.parametrize("preset", ["mono-static", "mono-kinetic"])
def test_missing_system_is_missing_data(sources, figure, preset):
    with pytest.raises(MissingData, match=f"no {preset} ensemble"):
        figure(_without(sources, preset))


def test_fig4_and_fig5_need_poly_static(sources):
    for figure in (figure_4, figure_5):
        with pytest.raises(MissingData, match="no poly-static ensemble"):
            figure(_without(sources, "poly-static"))


def test_fig6_without_snapshots_is_missing_data(sources):
    with pytest.raises(MissingData, match="mono-kinetic ensemble .* has no run file"):
        figure_6(_without(sources, no_snapshots="mono-kinetic"))


def test_a_summary_without_a_quantity_is_missing_data(sources):
    entries = []
    for e in sources.entries:
        if e.preset == "mono-static" and e.sweep is None:
            mean = {k: v for k, v in e.summary.mean.items() if k not in ("gr", "np")}
            reduction = dataclasses.replace(e.summary.reduction, mean=mean)
            e = dataclasses.replace(e, summary=dataclasses.replace(e.summary,
                                                                   reduction=reduction))
        entries.append(e)
    trimmed = FigureSources(entries)
    with pytest.raises(MissingData, match="fig5: the mono-static summary .* has no np"):
        figure_5(trimmed)
    with pytest.raises(MissingData, match="fig6: the mono-static summary .* has no gr"):
        figure_6(trimmed)


def test_fig4_map_without_finite_values_is_missing_data(sources):
    entries = []
    for e in sources.entries:
        if e.preset == "mono-kinetic" and e.sweep is None:
            mean = dict(e.summary.mean, b0_per_n=np.full_like(e.summary.mean["b0_per_n"],
                                                             np.nan))
            reduction = dataclasses.replace(e.summary.reduction, mean=mean)
            e = dataclasses.replace(e, summary=dataclasses.replace(e.summary,
                                                                   reduction=reduction))
        entries.append(e)
    with pytest.raises(MissingData, match="fig4: the mono-kinetic summary .* no finite B0/N"):
        figure_4(FigureSources(entries))


def test_fig6_needs_only_the_monodisperse_systems(sources):
    fig = figure_6(_without(_without(sources, "poly-static"), "poly-kinetic"))
    panels = _panels(fig)
    assert [str(c.get_label()).split(" ")[0] for c in panels["c"].containers] == [
        "mono-static", "mono-kinetic"]
    drawn = [ln for ln in panels["d"].get_lines() if ln.get_gid() != "hexagonal-peak"
             and ln.get_label().startswith("mono")]
    assert len(drawn) == 2


def test_fig5_without_thresholds_is_an_input_error(sources):
    from forcetopo.errors import InputError

    with pytest.raises(InputError, match="fig5: no thresholds"):
        figure_5(sources, fbars=())
