"""One format check for every forcetopo file (forcetopo.io.format_check): its own format name at its
own major version and any minor version is read; another name, another major version or an
unreadable version is refused with FormatVersionError naming the file and what is read."""

import json

import h5py
import numpy as np
import pytest

from forcetopo.ensemble.layout import EnsembleLayout, open_ensemble
from forcetopo.ensemble.summary import read_summary, write_summary
from forcetopo.ensemble.task import MEASURES_FORMAT, read_realization_measures
from forcetopo.errors import FormatError, FormatVersionError
from forcetopo.io import create_run_file, read_run
from forcetopo.io.format_check import check_format, open_hdf5_checked, parse_version

from test_ensemble_summary import reduction  # noqa: F401 - fixture


@pytest.mark.parametrize("text,parsed", [("1.0", (1, 0)), (b"2.13", (2, 13)), ("1", None),
                                         ("1.0.3", None), ("one", None), (None, None),
                                         ("", None)])
def test_parse_version(text, parsed):
    assert parse_version(text) == parsed


def test_check_format_policy():
    ok = dict(format_name="forcetopo-x", version=(1, 2), what="forcetopo x file")
    assert check_format("f", "forcetopo-x", "1.0", **ok) == (1, 0)
    assert check_format("f", b"forcetopo-x", b"1.9", **ok) == (1, 9)  # newer minor: read
    cases = [("gsd", "1.0", r"'f' is not a forcetopo x file \(format 'gsd'\); this forcetopo "
                            r"reads 'forcetopo-x' version 1.x"),
             (None, "1.0", "is not a forcetopo x file"),
             ("forcetopo-x", "one", "unreadable format version 'one'"),
             ("forcetopo-x", None, "unreadable format version None"),
             ("forcetopo-x", "2.0", r"format version 2.0, .*reads 'forcetopo-x' version 1.x\); "
                                    "upgrade forcetopo"),
             ("forcetopo-x", "0.9", "migrate the file")]
    for name, version, match in cases:
        with pytest.raises(FormatVersionError, match=match):
            check_format("f", name, version, **ok)


def _set_version(path, version):
    with h5py.File(path, "r+") as f:
        f.attrs["format_version"] = version


def test_run_files(tmp_path):
    path = tmp_path / "run.h5"
    create_run_file(path, config={"n": 3, "dt": 0.02}, attrs={"status": "running"})
    _set_version(path, "1.9")
    assert read_run(path).status == "running"
    _set_version(path, "2.0")
    with pytest.raises(FormatVersionError, match=r"run.h5' has format version 2.0"):
        read_run(path)


def test_ensemble_summaries(tmp_path, reduction):  # noqa: F811
    path = write_summary(tmp_path / "summary.h5", reduction, parameters={"v": 1},
                         realizations=4, seeds=[1, 2, 3, 4])
    _set_version(path, "1.9")
    assert read_summary(path).parameters == {"v": 1}
    _set_version(path, "3.0")
    with pytest.raises(FormatVersionError, match=r"summary.h5' has format version 3.0.*"
                                                 "forcetopo-ensemble-summary"):
        read_summary(path)


def test_realization_measures(tmp_path):
    path = tmp_path / "r0000.measures.h5"
    with h5py.File(path, "w") as f:
        f.attrs["format"] = MEASURES_FORMAT
        f.attrs["format_version"] = "2.0"
        f.create_group("measures").create_dataset("b0", data=np.zeros(3))
    with pytest.raises(FormatVersionError, match="r0000.measures.h5' has format version 2.0"):
        read_realization_measures(path)
    with h5py.File(path, "r+") as f:
        f.attrs["format"] = "forcetopo-simulation"
    with pytest.raises(FormatVersionError, match="is not a forcetopo realization measures file"):
        read_realization_measures(path)


def test_json_manifests(tmp_path):
    params = {"config": {"n": 100}, "root_seed": 0}
    layout = EnsembleLayout(tmp_path / "e")
    open_ensemble(layout, params, realizations=1, seeds=[5], forcetopo_version="0.1.0")
    manifest = json.loads(layout.manifest.read_text())
    for version, ok in (("1.4", True), ("2.0", False), ("x", False)):
        layout.manifest.write_text(json.dumps({**manifest, "format_version": version}))
        if ok:
            open_ensemble(layout, params, realizations=1, seeds=[5], forcetopo_version="0.1.0")
        else:
            with pytest.raises(FormatVersionError, match="manifest.json' has"):
                open_ensemble(layout, params, realizations=1, seeds=[5],
                              forcetopo_version="0.1.0")


def test_not_hdf5_is_a_format_error(tmp_path):
    (tmp_path / "text.h5").write_text("hello")
    with pytest.raises(FormatError, match="text.h5' is not a readable HDF5 file"):
        open_hdf5_checked(tmp_path / "text.h5", format_name="x", version=(1, 0), what="x")
