"""forcetopo.figures.sources: finding and classifying the ensembles of a reproduction."""

import csv
import math
import shutil
from pathlib import Path

import pytest

from forcetopo.errors import InputError
from forcetopo.figures.sources import FigureSources, MissingData, load_sources, nearest_snapshot
from forcetopo.io import snapshot_table

PRESETS = ("poly-kinetic", "poly-static", "mono-kinetic", "mono-static")


@pytest.fixture(scope="module")
def sources(tiny_reproduction):
    return load_sources([tiny_reproduction])


def test_the_four_systems(sources, tiny_reproduction):
    for preset in PRESETS:
        entry = sources.system(preset)
        assert entry is not None, preset
        assert entry.preset == preset and entry.sweep is None
        # the main system is the smaller N (the plan puts it under systems/<preset>)
        assert entry.path == tiny_reproduction / "systems" / preset
        assert entry.n == 60
        assert entry.static == preset.endswith("static")
        assert (entry.kt > 0) == entry.static
        assert entry.rp == pytest.approx(0.0 if preset.startswith("mono") else 0.2)
        assert entry.label == preset
        assert entry.snapshots == entry.path / "r0000.h5"
    assert sources.system("no-such-system") is None
    with pytest.raises(MissingData, match="figX: no no-such-system ensemble"):
        sources.require("no-such-system", "figX")


def test_sweeps_are_sorted_and_include_the_base_system(sources, tiny_reproduction):
    base = tiny_reproduction / "systems" / "poly-static"
    mu = sources.sweep("mu")
    assert [e.sweep_value("mu") for e in mu] == pytest.approx([0.0, 0.1, 0.2, 0.4, 0.5])
    assert [e.mu for e in mu] == pytest.approx([0.0, 0.1, 0.2, 0.4, 0.5])
    assert mu[-1].path == base and mu[-1].sweep is None
    assert [e.label for e in mu[:4]] == ["mu=0", "mu=0.1", "mu=0.2", "mu=0.4"]
    rp = sources.sweep("rp")
    assert [e.rp for e in rp] == pytest.approx([0.1, 0.2, 0.3, 0.4])
    assert rp[1].path == base
    assert all(e.preset == "poly-static" for e in mu + rp)
    assert sources.sweep("vc") == []


def test_sizes_and_their_labels(sources):
    sizes = sources.sizes()
    assert [e.n for e in sizes] == [60, 120]
    assert [e.label for e in sizes] == ["poly-kinetic", "n=120"]
    assert all(e.preset == "poly-kinetic" and e.sweep is None for e in sizes)


def test_every_ensemble_once_whatever_the_paths(sources, tiny_reproduction):
    assert len(sources.entries) == 4 + 4 + 3 + 1
    again = load_sources([tiny_reproduction / "mu", tiny_reproduction,
                          tiny_reproduction / "mu" / "mu=0.1"])
    assert sorted(str(e.path.resolve()) for e in again.entries) == \
        sorted(str(e.path.resolve()) for e in sources.entries)
    one = load_sources([tiny_reproduction / "mu" / "mu=0.1"])
    assert len(one.entries) == 1 and one.entries[0].sweep == {"key": "mu", "value": 0.1}
    # the base system is added only if it is among the sources
    assert [e.mu for e in load_sources([tiny_reproduction / "mu"]).sweep("mu")] == \
        pytest.approx([0.0, 0.1, 0.2, 0.4])


def test_rho_c_from_the_summary_has_unknown_bounds(sources):
    entry = sources.system("poly-static")
    value, lo, hi = entry.rho_c["b0"]
    assert value == entry.summary.rho_c_b0 or (math.isnan(value)
                                              and math.isnan(entry.summary.rho_c_b0))
    assert math.isnan(lo) and math.isnan(hi)
    assert entry.rho_c["z"][0] == pytest.approx(entry.summary.rho_c_z, nan_ok=True)


def _export(tiny, out: Path) -> Path:
    """An exported reproduction: summary.h5 only, snapshots.h5 for one ensemble, rho_c.csv."""
    for summary in tiny.rglob("summary.h5"):
        target = out / summary.parent.relative_to(tiny)
        target.mkdir(parents=True, exist_ok=True)
        shutil.copy(summary, target / "summary.h5")
    shutil.copy(tiny / "systems" / "mono-static" / "r0000.h5",
                out / "systems" / "mono-static" / "snapshots.h5")
    with open(out / "rho_c.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["ensemble", "role", "key", "value", "rho_c_b0", "rho_c_b0_lo",
                    "rho_c_b0_hi", "rho_c_z", "rho_c_z_lo", "rho_c_z_hi", "realizations"])
        w.writerow(["mu/mu=0.1", "sweep", "mu", "0.1", "0.81", "0.80", "0.825", "0.79", "",
                    "", "2"])
    return out


def test_exported_layout_snapshots_and_rho_c_csv(tiny_reproduction, tmp_path):
    root = _export(tiny_reproduction, tmp_path / "export")
    found = load_sources([root / "mu", root / "systems"])   # rho_c.csv is in a parent
    member = next(e for e in found.entries if e.label == "mu=0.1")
    assert member.rho_c["b0"] == pytest.approx((0.81, 0.80, 0.825))
    assert member.rho_c["z"][0] == pytest.approx(0.79)
    assert math.isnan(member.rho_c["z"][1]) and math.isnan(member.rho_c["z"][2])
    other = next(e for e in found.entries if e.label == "mu=0.2")
    assert math.isnan(other.rho_c["b0"][1])                    # not in the csv: from summary
    assert found.system("mono-static").snapshots.name == "snapshots.h5"
    assert found.system("poly-kinetic").snapshots is None


def test_nearest_snapshot(sources):
    path = sources.system("poly-kinetic").snapshots
    rhos = [row["rho"] for row in snapshot_table(path)]
    for target in (0.0, 0.7512, 0.9, 2.0):
        index, snap = nearest_snapshot(path, target)
        assert all(abs(rhos[index] - target) <= abs(r - target) for r in rhos)
        assert snap.rho == pytest.approx(rhos[index])


def _one_line(exc):
    text = str(exc.value)
    assert "\n" not in text
    return text


def test_errors_are_one_line_with_a_fix(tmp_path):
    with pytest.raises(InputError) as exc:
        load_sources([tmp_path / "missing"])
    assert "does not exist" in _one_line(exc)
    (tmp_path / "empty" / "sub").mkdir(parents=True)
    with pytest.raises(InputError) as exc:
        load_sources([tmp_path / "empty"])
    assert "no summary.h5 found" in _one_line(exc) and "forcetopo ensemble" in str(exc.value)
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "summary.h5").write_bytes(b"not an HDF5 file at all")
    with pytest.raises(InputError) as exc:
        load_sources([bad])
    assert str(bad) in _one_line(exc)
    with pytest.raises(InputError):
        load_sources([bad / "summary.h5"])                   # a file, not a directory


def test_sources_can_be_built_from_entries(sources):
    subset = FigureSources([e for e in sources.entries if e.preset != "mono-static"])
    assert subset.system("mono-static") is None
    assert subset.system("mono-kinetic") is sources.system("mono-kinetic")
