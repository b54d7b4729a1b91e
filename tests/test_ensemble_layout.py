"""Ensemble directories and manifests: creation, identity checks, one-line refusals."""

import json

import numpy as np
import pytest

from forcetopo.errors import FormatError, InputError
from forcetopo.ensemble.layout import (
    EnsembleLayout,
    SweepLayout,
    first_difference,
    member_name,
    open_ensemble,
    open_sweep,
    parameter_flag,
)

PARAMS = {"config": {"n": 100, "rp": 0.2, "vc": 0.002}, "root_seed": 0,
          "thresholds": [0.0, 0.5, 1.0], "resolution": 10.0, "min_hole_area": None,
          "sweep": None}


def _open(root, params=PARAMS, seeds=(11, 12, 13)):
    return open_ensemble(EnsembleLayout(root), params, realizations=len(seeds),
                         seeds=list(seeds), forcetopo_version="0.1.0")


def test_new_directory_gets_a_manifest(tmp_path):
    root = tmp_path / "a" / "b"
    manifest = _open(root)
    on_disk = json.loads((root / "manifest.json").read_text())
    assert on_disk == manifest
    assert on_disk["format"] == "forcetopo-ensemble" and on_disk["format_version"] == "1.0"
    assert on_disk["parameters"] == PARAMS and on_disk["seeds"] == [11, 12, 13]
    assert on_disk["forcetopo_version"] == "0.1.0"
    assert not [p for p in root.iterdir() if ".tmp-" in p.name]


def test_same_parameters_reopen_and_may_change_the_count(tmp_path):
    _open(tmp_path)
    manifest = _open(tmp_path, seeds=(11, 12, 13, 14, 15))
    assert manifest["realizations"] == 5 and manifest["seeds"] == [11, 12, 13, 14, 15]
    manifest = _open(tmp_path, seeds=(11, 12))
    assert manifest["realizations"] == 2


@pytest.mark.parametrize("change,name,flag", [
    ({"config": {"n": 100, "rp": 0.3, "vc": 0.002}}, "rp", "--rp 0.2"),
    ({"root_seed": 5}, "root_seed", "--seed 0"),
    ({"thresholds": [0.0, 1.0]}, "thresholds", "--thresholds"),
    ({"resolution": 20.0}, "resolution", "--resolution 10.0"),
])
def test_different_parameters_are_refused_naming_the_first_difference(tmp_path, change, name,
                                                                       flag):
    _open(tmp_path)
    with pytest.raises(InputError, match="holds an ensemble made with " + name) as info:
        _open(tmp_path, {**PARAMS, **change})
    message = str(info.value)
    assert "\n" not in message and flag in message and "another --out" in message


def test_first_difference_and_flags():
    assert first_difference(PARAMS, PARAMS) is None
    assert first_difference(PARAMS, {**PARAMS, "config": {**PARAMS["config"], "vc": 1}}) == "vc"
    assert first_difference({**PARAMS, "extra": 1}, PARAMS) == "extra"
    assert parameter_flag("rho_max") == "--rho-max" and parameter_flag("root_seed") == "--seed"


def test_foreign_directories_are_refused(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(InputError, match="not empty and is not an ensemble directory"):
        _open(tmp_path)
    file = tmp_path / "file"
    file.write_text("")
    with pytest.raises(InputError, match="is a file"):
        _open(file)
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / ".hidden").write_text("")
    _open(tmp_path / "empty")  # hidden files do not count


def test_manifest_that_is_not_json(tmp_path):
    (tmp_path / "manifest.json").write_text("{oops")
    with pytest.raises(FormatError, match="not valid JSON.*choose another --out"):
        _open(tmp_path)
    (tmp_path / "manifest.json").write_text("[1, 2]")
    with pytest.raises(FormatError, match="not a JSON object.*choose another --out"):
        _open(tmp_path)


def test_rerun_hint_keeps_a_fine_grid_exact():
    from forcetopo.ensemble.layout import _rerun_hint
    from forcetopo.grids import parse_grid

    grid = list(np.round(0.123456789 + 0.05 * np.arange(30), 10))
    text = _rerun_hint("--thresholds", grid).split("--thresholds ")[1]
    assert list(parse_grid(text)) == grid  # the hint continues the ensemble: equal values


def test_sweeps_and_single_ensembles_do_not_mix(tmp_path):
    sweep = SweepLayout(tmp_path / "s")
    open_sweep(sweep, "rp", [0.1, 0.2])
    with pytest.raises(InputError, match="parameter sweep"):
        _open(tmp_path / "s")
    data = open_sweep(sweep, "rp", [0.3])
    assert data["members"] == ["rp=0.1", "rp=0.2", "rp=0.3"]
    with pytest.raises(InputError, match="holds a sweep over rp, this command sweeps mu"):
        open_sweep(sweep, "mu", [0.1])
    _open(tmp_path / "e")
    with pytest.raises(InputError, match="drop --sweep"):
        open_sweep(SweepLayout(tmp_path / "e"), "rp", [0.1])


def test_member_names():
    assert member_name("rp", 0.1) == "rp=0.1" and member_name("n", 2000) == "n=2000"
    assert member_name("vc", 2.5e-5) == "vc=2.5e-05"
    with pytest.raises(InputError, match="must be a number"):
        member_name("rp", True)


def test_a_sweep_member_is_not_run_on_its_own(tmp_path):
    member = {**PARAMS, "sweep": {"key": "rp", "value": 0.2}}
    _open(tmp_path, member)
    with pytest.raises(InputError, match=r"is the rp=0.2 member of a sweep; run the --sweep rp="):
        _open(tmp_path, PARAMS)


def test_existing_ensemble_on_read_only_media_is_one_line(tmp_path, monkeypatch):
    import errno
    import pathlib

    _open(tmp_path)
    real_open = pathlib.Path.open

    def read_only(self, mode="r", *args, **kwargs):
        if any(c in mode for c in "wxa+"):
            raise OSError(errno.EROFS, "Read-only file system", str(self))
        return real_open(self, mode, *args, **kwargs)

    monkeypatch.setattr(pathlib.Path, "open", read_only)
    monkeypatch.setattr("builtins.open", lambda f, mode="r", *a, **k: read_only(
        pathlib.Path(f), mode, *a, **k))
    with pytest.raises(InputError, match="Read-only file system.*copy it to a writable") as info:
        _open(tmp_path)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("stored,requested,hint", [
    ({"thresholds": list(np.round(np.arange(201) * 0.02, 10))}, {"thresholds": [0.0, 1.0]},
     "rerun with --thresholds 0:4:0.02 to continue"),
    ({"thresholds": [0.0, 0.25, 1.0]}, {"thresholds": [0.0, 1.0]},
     "rerun with --thresholds 0,0.25,1 to continue"),
    ({"min_hole_area": None}, {"min_hole_area": 5}, "rerun without --min-hole-area to continue"),
    ({"min_hole_area": 3}, {"min_hole_area": None}, "rerun with --min-hole-area 3 to continue"),
])
def test_the_suggested_flag_is_one_the_command_line_accepts(tmp_path, stored, requested, hint):
    from forcetopo.grids import parse_grid

    _open(tmp_path, {**PARAMS, **stored})
    with pytest.raises(InputError, match="holds an ensemble made with") as info:
        _open(tmp_path, {**PARAMS, **requested})
    assert hint in str(info.value)
    if "--thresholds" in hint:  # the hint gives back exactly the stored grid
        text = str(info.value).split("--thresholds ")[1].split()[0]
        assert list(parse_grid(text)) == stored["thresholds"]


def test_a_different_preset_is_named_before_the_fields_it_sets():
    kinetic = {**PARAMS, "config": {"n": 100, "kt": 0.0, "preset": "poly-kinetic"}}
    static = {**PARAMS, "config": {"n": 100, "kt": 3.9, "preset": "poly-static"}}
    assert first_difference(kinetic, static) == "preset"
    same_preset = {**PARAMS, "config": {"n": 100, "kt": 3.9, "preset": "poly-kinetic"}}
    assert first_difference(kinetic, same_preset) == "kt"
