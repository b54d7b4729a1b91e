"""Persistence figures on the tiny reproduction: they plot the summaries' numbers and the
snapshots' diagrams, and say what is missing on data without the persistence measures."""

from pathlib import Path

import numpy as np
import pytest

from forcetopo.figures import draw_figures
from forcetopo.figures.persistence import (
    PD_RHOS,
    figure_pd_complexes,
    figure_pd_diagrams,
    figure_pd_rate,
    figure_pd_total,
)
from forcetopo.figures.sources import MissingData, load_sources, nearest_snapshot
from forcetopo.measures import snapshot_diagrams

MACHINE = Path(__file__).resolve().parents[1] / "data" / "reproduction" / "machine"


@pytest.fixture(scope="module")
def sources(tiny_reproduction):
    return load_sources([tiny_reproduction])


def _finite_equal(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape
    assert np.array_equal(np.isnan(a), np.isnan(b))
    np.testing.assert_allclose(a[np.isfinite(a)], b[np.isfinite(b)], rtol=1e-12)


@pytest.mark.parametrize("draw, prefix", [(figure_pd_rate, "change_w1"),
                                          (figure_pd_total, "tp")])
def test_rho_figures_plot_the_summary_means(sources, draw, prefix):
    fig = draw(sources)
    axes = fig.axes[:4]
    keys = [f"{prefix}_pd0_digital", f"{prefix}_pd1_digital", f"{prefix}_pd0_interaction",
            f"{prefix}_pd1_interaction"]
    for ax, key in zip(axes, keys):
        labels = [line.get_label() for line in ax.lines]
        assert labels[:4] == ["poly-kinetic", "poly-static", "mono-kinetic", "mono-static"]
        for line in ax.lines[:4]:
            s = sources.system(line.get_label()).summary
            _finite_equal(line.get_ydata(), s.mean[key])
            _finite_equal(line.get_xdata(), s.rho_target)


def test_rate_is_nan_only_where_no_snapshot_came_before(sources):
    s = sources.system("poly-kinetic").summary
    rate = s.mean["change_w1_pd0_interaction"]
    assert np.isnan(rate[0]) and np.all(np.isfinite(rate[1:]))
    assert np.all(rate[1:] >= 0)


def test_diagram_figures_show_the_snapshots_diagrams(sources):
    entry = sources.system("poly-kinetic")
    fig = figure_pd_diagrams(sources)
    for ax, pd in zip(fig.axes[:2], ("pd0", "pd1")):
        for rho, points in zip(PD_RHOS, ax.collections):
            d = snapshot_diagrams(nearest_snapshot(entry.snapshots, rho)[1]).diagram(
                "interaction", pd)
            np.testing.assert_array_equal(np.asarray(points.get_offsets()), d[:, ::-1])
    fig = figure_pd_complexes(sources, rho=0.85)
    d = snapshot_diagrams(nearest_snapshot(entry.snapshots, 0.85)[1])
    for ax, pd in zip(fig.axes[:2], ("pd0", "pd1")):
        dig, inter = ax.collections[:2]
        np.testing.assert_array_equal(np.asarray(dig.get_offsets()),
                                      d.diagram("digital", pd)[:, ::-1])
        np.testing.assert_array_equal(np.asarray(inter.get_offsets()),
                                      d.diagram("interaction", pd)[:, ::-1])


def test_draw_figures_writes_them(tiny_reproduction, tmp_path):
    result = draw_figures([tiny_reproduction], tmp_path, formats=["png"],
                          only="pd_rate,pd_total,pd_complexes")
    assert sorted(p.name for p in result.files) == ["pd_complexes.png", "pd_rate.png",
                                                    "pd_total.png"]


def _without_persistence(root, out):
    """A copy of the export ``root`` whose summaries hold none of the persistence measures
    (as an export made before they existed)."""
    import shutil

    import h5py

    from forcetopo.measures import PERSISTENCE_KEYS

    shutil.copytree(root, out)
    for path in out.rglob("summary.h5"):
        with h5py.File(path, "r+") as f:
            doomed = []
            f.visititems(lambda name, obj: doomed.append(name) if isinstance(obj, h5py.Dataset)
                         and name.rsplit("/", 1)[-1] in PERSISTENCE_KEYS else None)
            for name in doomed:
                del f[name]
    return out


@pytest.mark.skipif(not MACHINE.is_dir(), reason="no exported machine data")
def test_summaries_without_the_measures_skip_with_the_reason(tmp_path):
    old = load_sources([_without_persistence(MACHINE, tmp_path / "old")])
    with pytest.raises(MissingData, match="pd_rate: .* has no change_w1_pd0_digital"):
        figure_pd_rate(old)
    result = draw_figures([tmp_path / "old"], tmp_path / "figures", formats=["png"],
                          only="pd_rate,pd_total")
    assert not result.files
    assert set(result.skipped) == {"pd_rate", "pd_total"}
