"""summary.h5 / summary.csv: round trip, tidy rows, atomic writes, refusals."""

import csv
import math

import h5py
import numpy as np
import pytest

from forcetopo.errors import FormatError, InputError
from forcetopo.ensemble.reduce import reduce_ensemble
from forcetopo.ensemble.summary import read_summary, write_summary

from test_ensemble_reduce import FORCE_BINS, R_BINS, RHO, THRESHOLDS, _record


@pytest.fixture()
def reduction():
    records = {i: _record(i, offset=0.001 * i, span_cut=5 + i) for i in (0, 2, 3)}
    return reduce_ensemble(records, thresholds=THRESHOLDS, force_bins=FORCE_BINS, r_bins=R_BINS)


def test_round_trip(tmp_path, reduction):
    params = {"config": {"n": 200}, "root_seed": 4}
    path = write_summary(tmp_path / "summary.h5", reduction, parameters=params, realizations=5,
                         seeds=[10, 11, 12, 13, 14], failed={1: "blew up"},
                         csv_path=tmp_path / "summary.csv")
    s = read_summary(tmp_path)  # the directory works too
    assert s.parameters == params and s.realizations == 5
    assert list(s.reduction.indices) == [0, 2, 3] and list(s.seeds) == [10, 12, 13]
    assert s.failed == {1: "blew up"} and s.missing == [4]
    for key in reduction.mean:
        assert np.array_equal(s.mean[key], reduction.mean[key], equal_nan=True), key
        assert np.array_equal(s.std[key], reduction.std[key], equal_nan=True), key
        assert np.array_equal(s.count[key], reduction.count[key]), key
        assert s.axes[key] == reduction.axes[key]
    assert s.rho_c_b0 == reduction.rho_c_b0 and np.array_equal(s.fm, reduction.fm)
    assert np.array_equal(s.percolation_threshold, reduction.percolation_threshold,
                          equal_nan=True)
    assert not [p for p in tmp_path.iterdir() if ".tmp-" in p.name]
    with h5py.File(path) as f:
        assert f.attrs["format"] == "forcetopo-ensemble-summary"


def test_csv_is_tidy_and_matches(tmp_path, reduction):
    write_summary(tmp_path / "s.h5", reduction, parameters={}, realizations=4,
                  seeds=[1, 2, 3, 4], csv_path=tmp_path / "s.csv")
    with open(tmp_path / "s.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["quantity", "rho_target", "axis", "x", "mean", "std", "count"]
    z = [r for r in rows if r["quantity"] == "z"]
    assert len(z) == len(RHO) and all(r["x"] == "" for r in z)
    assert float(z[3]["mean"]) == pytest.approx(reduction.mean["z"][3], rel=1e-11)
    b0 = [r for r in rows if r["quantity"] == "b0"]
    assert len(b0) == len(RHO) * len(THRESHOLDS)
    assert float(b0[7]["x"]) == THRESHOLDS[7] and int(b0[7]["count"]) == 3
    gr = [r for r in rows if r["quantity"] == "gr"]
    assert float(gr[0]["x"]) == pytest.approx(0.25)
    rho_c = {r["quantity"]: r["mean"] for r in rows if r["quantity"].startswith("rho_c")}
    assert float(rho_c["rho_c_z"]) == pytest.approx(reduction.rho_c_z, rel=1e-11)
    mcs = [r for r in rows if r["quantity"] == "mean_cluster_size"]
    assert any(r["mean"] == "" for r in mcs) == bool(np.isnan(reduction.mean["mean_cluster_size"]).any())


def test_missing_and_foreign_files(tmp_path):
    with pytest.raises(InputError, match="not found"):
        read_summary(tmp_path / "nope.h5")
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f.attrs["format"] = "something"
    with pytest.raises(FormatError, match="not a forcetopo ensemble summary"):
        read_summary(tmp_path / "other.h5")
    (tmp_path / "text.h5").write_text("hello")
    with pytest.raises(FormatError, match="not a readable HDF5"):
        read_summary(tmp_path / "text.h5")


def test_failed_write_leaves_the_old_summary(tmp_path, reduction, monkeypatch):
    path = write_summary(tmp_path / "summary.h5", reduction, parameters={"v": 1}, realizations=4,
                         seeds=[1, 2, 3, 4])
    import os

    def boom(tmp, dest):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", boom)  # the rename of the finished temporary file
    with pytest.raises(OSError) as caught:
        write_summary(path, reduction, parameters={"v": 2}, realizations=4, seeds=[1, 2, 3, 4])
    monkeypatch.undo()
    assert caught.value.filename == str(path)  # the error names the summary
    assert read_summary(path).parameters == {"v": 1}
    assert not [p for p in tmp_path.iterdir() if ".tmp-" in p.name]
    assert math.isfinite(read_summary(path).rho_c_z)


def _csv_by_rows(reduction):
    """The table written row by row with ``csv.writer`` over ``summary_rows``: the
    reference the column-wise writer must match byte for byte."""
    import io

    from forcetopo.ensemble.summary import _CSV_FIELDS, _fmt, summary_rows

    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(_CSV_FIELDS)
    for row in summary_rows(reduction):
        writer.writerow([row["quantity"], _fmt(row["rho_target"]), row["axis"], _fmt(row["x"]),
                         _fmt(row["mean"]), _fmt(row["std"]), row["count"]])
    return buf.getvalue()


@pytest.mark.parametrize("seed", range(4))
def test_csv_text_equals_the_row_by_row_table(reduction, seed):
    from forcetopo.ensemble.summary import _csv_text

    rng = np.random.default_rng(seed)
    special = np.array([0.0, -0.0, np.nan, np.inf, -np.inf, 1e-300, -1e300, 0.1, 1 / 3,
                        123456789012.5, 5e-324])
    for table in (reduction.mean, reduction.std):
        for key, values in table.items():
            noisy = values * rng.lognormal(0.0, 3.0, values.shape)
            pick = rng.random(values.shape) < 0.2
            noisy[pick] = rng.choice(special, pick.sum())
            table[key] = noisy
    reduction.rho_c_z = -0.0 if seed % 2 else np.nan
    assert _csv_text(reduction) == _csv_by_rows(reduction)
