"""Figures 1-3 and draw_figures on the tiny reproduction: they draw, save, label their axes,
show the summary's numbers, and fig1's printed B0/B1 match an independent count."""

import re

import numpy as np
import pytest
from scipy import ndimage

from forcetopo.figures import _style
from forcetopo.figures.draw import FIGURES, draw_figures
from forcetopo.figures.fig1 import figure_1
from forcetopo.figures.fig2 import figure_2
from forcetopo.figures.fig3 import figure_3
from forcetopo.figures.sources import FigureSources, MissingData, load_sources, \
    nearest_snapshot

PNG = b"\x89PNG\r\n\x1a\n"
# docs/homology.md: at 10 pixels per d_ave holes of fewer than 5 pixels are not counted
MIN_HOLE_AREA_AT_10 = 5


@pytest.fixture(scope="module")
def sources(tiny_reproduction):
    return load_sources([tiny_reproduction])


@pytest.fixture(scope="module")
def fig1(sources):
    # thresholds and crop chosen so the tiny packing has several components and holes
    return figure_1(sources, thresholds=(0.5, 1.0), crop_fraction=0.8)


@pytest.fixture(scope="module")
def fig2(sources):
    return figure_2(sources)


@pytest.fixture(scope="module")
def fig3(sources):
    return figure_3(sources)


def _panels(fig):
    """Axes with a panel title "x) ...", by letter."""
    found = {}
    for ax in fig.axes:
        m = re.match(r"([a-f])\)", ax.get_title(loc="left"))
        if m:
            found[m[1]] = ax
    return found


def _saved_ok(paths):
    assert [p.suffix for p in paths] == [".png", ".pdf"]
    png, pdf = (p.read_bytes() for p in paths)
    assert png.startswith(PNG) and len(png) > 10_000
    assert pdf.startswith(b"%PDF") and len(pdf) > 5_000


@pytest.mark.parametrize("name", ["fig1", "fig2", "fig3"])
def test_figures_save_png_and_pdf(name, request, tmp_path):
    fig = request.getfixturevalue(name)
    paths = _style.save_figure(fig, tmp_path / "out", name)
    _saved_ok(paths)
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [f"{name}.pdf",
                                                                    f"{name}.png"]


def test_fig1_panels_disks_and_labels(fig1, sources):
    panels = _panels(fig1)
    assert sorted(panels) == list("abcdef")
    for letter in "abcdef":
        assert panels[letter].get_xlabel() == _style.X_DAVE
        assert panels[letter].get_ylabel() == _style.Y_DAVE
    assert any(ax.get_ylabel() == _style.FBAR for ax in fig1.axes)        # the colour bar
    path = sources.system("poly-kinetic").snapshots
    for letter, rho in zip("abcd", (0.62, 0.75, 0.85, 0.90)):
        _, snap = nearest_snapshot(path, rho)
        assert f"{snap.rho:.3f}" in panels[letter].get_title(loc="left")
        disks = panels[letter].collections[0]
        assert len(disks.get_paths()) == snap.n
        # each disk is filled by its force over the mean force
        np.testing.assert_allclose(disks.get_array(), snap.force / snap.force.mean())


def _independent_betti(foreground, min_hole_area):
    eight = np.ones((3, 3), dtype=bool)
    _, b0 = ndimage.label(foreground, structure=eight)
    background, count = ndimage.label(~foreground)          # 4-connected
    border = set(np.unique(np.concatenate([background[0], background[-1],
                                           background[:, 0], background[:, -1]])))
    sizes = ndimage.sum_labels(np.ones_like(background), background, range(1, count + 1))
    b1 = sum(1 for label, size in zip(range(1, count + 1), sizes)
             if label not in border and size >= min_hole_area)
    return b0, b1


def test_fig1_printed_betti_numbers_match_an_independent_count(fig1):
    panels = _panels(fig1)
    counted = []
    for letter, threshold in (("e", 0.5), ("f", 1.0)):
        ax = panels[letter]
        assert f"> {threshold:g}" in ax.get_title(loc="left")
        (image,) = ax.get_images()
        shown = image.get_array()
        foreground = ~np.ma.getmaskarray(shown)
        # only what is above the threshold is shown
        np.testing.assert_array_equal(foreground, np.ma.getdata(shown) > threshold)
        text = " ".join(t.get_text() for t in ax.texts)
        b0 = int(re.search(r"B_0\$ = (\d+)", text)[1])
        b1 = int(re.search(r"B_1\$ = (\d+)", text)[1])
        assert (b0, b1) == _independent_betti(foreground, MIN_HOLE_AREA_AT_10)
        counted.append((b0, b1))
    assert counted[0] != counted[1] and max(b for _, b in counted) > 0   # a non-trivial case


def test_fig1_default_thresholds_are_1_and_1_5(sources):
    # F̄ > 2 left the crop nearly empty (machine run: 6 of 260 disks; quick run: none);
    # 1.5 is next to the peak of B0 (F̄ ≈ 1.4), where the network breaks into many clusters
    fig = figure_1(sources, crop_fraction=0.8)
    panels = _panels(fig)
    assert [c.threshold for c in fig.crops] == [1.0, 1.5]
    assert panels["e"].get_title(loc="left").endswith("> 1")
    assert panels["f"].get_title(loc="left").endswith("> 1.5")
    for letter, crop in zip("ef", fig.crops):
        shown = panels[letter].get_images()[0].get_array()
        assert (~np.ma.getmaskarray(shown)).sum() == crop.foreground.sum()
        np.testing.assert_array_equal(crop.foreground, crop.image > crop.threshold)


def test_fig1_crop_is_inside_the_square_marked_on_d(fig1):
    panels = _panels(fig1)
    (square,) = panels["d"].patches
    x0, y0 = square.get_xy()
    left, right, bottom, top = panels["e"].get_images()[0].get_extent()
    h = 0.1 + 1e-9  # one pixel at 10 px / d_ave
    assert x0 - h <= left and right <= x0 + square.get_width() + h
    assert y0 - h <= bottom and top <= y0 + square.get_height() + h


def _line(ax, label):
    return next(line for line in ax.get_lines() if line.get_label() == label)


def test_fig2_isoline_labels_are_the_levels_and_round(fig2):
    # the labels used to be the levels rounded to 2 decimals (0.0033 read "0.00", 0.0165
    # "0.02"); now the levels are round steps and each label is its line's level
    panels = _panels(fig2)
    (iso,) = [c for c in panels["b"].collections if hasattr(c, "labelTexts")] or \
        [c for c in panels["b"].get_children() if hasattr(c, "labelTexts")]
    labels = [t.get_text() for t in iso.labelTexts]
    assert labels
    levels = list(iso.levels)
    for text in labels:
        assert any(float(text) == pytest.approx(v, abs=1e-15) for v in levels), (text, levels)
    step = levels[1] - levels[0]
    mantissa = step / 10 ** np.floor(np.log10(step))
    assert min(abs(mantissa - m) for m in (1, 2, 2.5, 5, 10)) < 1e-9, step
    np.testing.assert_allclose(np.diff(levels), step, rtol=1e-9)


def _labelled_panels(fig, **labels):
    """The panels a-d of ``fig`` (Figs. 2 and 3), a and b (F̄, ρ) maps, c and d labelled
    (x, y) as ``labels`` says."""
    panels = _panels(fig)
    assert sorted(panels) == list("abcd")
    expected = {"a": (_style.FBAR, _style.RHO), "b": (_style.FBAR, _style.RHO), **labels}
    for letter, xy in expected.items():
        assert (panels[letter].get_xlabel(), panels[letter].get_ylabel()) == xy, letter
    return panels


def test_fig2_labels_and_data(fig2, sources):
    s = sources.system("poly-kinetic").summary
    panels = _labelled_panels(fig2, c=(_style.RHO, _style.B0_N), d=(_style.FBAR, _style.B0_N))
    assert any(ax.get_ylabel() == _style.B0_N and ax not in panels.values()
               for ax in fig2.axes)                                      # colour bar of a)
    twin = next(ax for ax in fig2.axes if ax.get_ylabel() == _style.Z)
    np.testing.assert_allclose(_line(twin, "Z").get_ydata(), s.mean["z"])
    rho = list(np.round(s.rho_target, 6))
    thr = list(np.round(s.thresholds, 6))
    line = _line(panels["d"], r"$\rho$ = 0.900")
    keep = s.thresholds <= 3.0 + 1e-12
    np.testing.assert_allclose(line.get_ydata(), s.mean["b0_per_n"][rho.index(0.9), keep])
    line = _line(panels["c"], r"$\bar F$ = 1")
    np.testing.assert_allclose(line.get_ydata(), s.mean["b0_per_n"][:, thr.index(1.0)])


def test_fig3_labels_and_data(fig3, sources):
    s = sources.system("poly-kinetic").summary
    panels = _labelled_panels(fig3, c=(_style.RHO, _style.NP), d=(_style.RHO, _style.B0_NP))
    labels = {ax.get_ylabel() for ax in fig3.axes}
    assert {_style.PDF, _style.CLUSTER} <= labels
    perc = _line(panels["b"], "percolation threshold")
    np.testing.assert_allclose(perc.get_xdata(), s.percolation_threshold)
    # every finite threshold is visible, also one between two NaN (a line draws no lone point)
    assert perc.get_marker() not in (None, "", " ", "None", "none")
    np.testing.assert_allclose(perc.get_ydata(), s.rho_target)
    thr = list(np.round(s.thresholds, 6))
    for letter, key in (("c", "np"), ("d", "b0_per_np")):
        line = _line(panels[letter], r"$\bar F$ = 0.5")
        np.testing.assert_allclose(line.get_ydata(), s.mean[key][:, thr.index(0.5)])


def test_missing_data_with_one_system_only(tiny_reproduction):
    only = load_sources([tiny_reproduction / "systems" / "mono-static"])
    for function in (figure_1, figure_2, figure_3):
        with pytest.raises(MissingData, match="no poly-kinetic ensemble"):
            function(only)
    other = load_sources([tiny_reproduction / "systems" / "mono-static"])
    assert other.system("mono-static") is not None
    fig = figure_2(other, preset="mono-static")                         # any system works
    assert "mono-static" in fig._suptitle.get_text()


def test_missing_data_when_a_quantity_or_the_snapshots_are_absent(sources):
    entry = sources.system("poly-kinetic")
    stripped = type(entry)(**{**entry.__dict__, "snapshots": None})
    trimmed = FigureSources([stripped])
    with pytest.raises(MissingData, match="fig1: no snapshots"):
        figure_1(trimmed)
    summary = entry.summary
    saved = summary.mean.pop("pdf")
    try:
        with pytest.raises(MissingData, match="fig3: .* has no pdf"):
            figure_3(FigureSources([entry]))
    finally:
        summary.mean["pdf"] = saved


def test_draw_figures_writes_and_skips(sources, tiny_reproduction, tmp_path):
    done = []
    result = draw_figures(sources, tmp_path, only="1,fig2,3",
                          progress=lambda name, status, detail: done.append((name, status)))
    assert list(result.written) == ["1", "2", "3"]
    assert done == [("1", "written"), ("2", "written"), ("3", "written")]
    for name in ("1", "2", "3"):
        _saved_ok(result.written[name])
    assert result.skipped == {}
    only_one = draw_figures([tiny_reproduction / "systems" / "mono-static"], tmp_path / "x",
                            only=["1", "2"])
    assert only_one.written == {}
    hint = " (found mono-static; --system mono-static draws it)"
    assert only_one.skipped == {"1": "fig1: no poly-kinetic ensemble" + hint,
                                "2": "fig2: no poly-kinetic ensemble" + hint}
    other = draw_figures([tiny_reproduction / "systems" / "mono-static"], tmp_path / "y",
                         only=["2"], formats=["png"], system="mono-static")
    assert list(other.written) == ["2"] and other.skipped == {}
    assert set(FIGURES) >= {"1", "2", "3", "4", "5", "6", "rho_c"}


def test_draw_figures_replaces_files_only_with_complete_ones(sources, tmp_path, monkeypatch):
    first = draw_figures(sources, tmp_path, formats=["png"], only="2")
    (png,) = first.written["2"]
    before = png.read_bytes()

    def broken(self, *args, **kwargs):
        raise RuntimeError("disk full")

    from matplotlib.figure import Figure

    monkeypatch.setattr(Figure, "savefig", broken)
    with pytest.raises(RuntimeError):
        draw_figures(sources, tmp_path, formats=["png"], only="2")
    assert png.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig2.png"]     # no temp files


def test_keep_going_records_a_broken_figure_and_draws_the_others(sources, tmp_path,
                                                                  monkeypatch):
    import forcetopo.figures.fig2 as fig2_module

    def broken(sources):
        raise ZeroDivisionError("boom\nsecond line")

    monkeypatch.setattr(fig2_module, "figure_2", broken)
    with pytest.raises(ZeroDivisionError):
        draw_figures(sources, tmp_path, formats=["png"], only="2")
    events = []
    result = draw_figures(sources, tmp_path, formats=["png"], only="1,2,3", keep_going=True,
                          progress=lambda *a: events.append(a[:2]))
    assert result.failed == {"2": "fig2: ZeroDivisionError: boom second line"}
    assert list(result.written) == ["1", "3"]
    assert events == [("1", "written"), ("2", "failed"), ("3", "written")]
