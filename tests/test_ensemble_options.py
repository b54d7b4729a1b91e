"""The options of an ensemble run as one record: defaults from forcetopo.defaults, the
measures' part alone, unknown keywords refused before anything is made."""

import pytest

from forcetopo import defaults
from forcetopo.ensemble.options import EnsembleOptions, MeasureOptions, measure_parameters
from forcetopo.ensemble.run import run_ensemble
from forcetopo.errors import InputError


def test_defaults_come_from_the_defaults_module():
    o = EnsembleOptions()
    assert (o.resolution, o.flush_seconds, o.retries, o.seed) == (
        defaults.RESOLUTION, defaults.FLUSH_SECONDS, defaults.RETRIES, defaults.SEED)
    assert o.measures == MeasureOptions()
    params = measure_parameters()
    assert params["resolution"] == defaults.RESOLUTION and params["min_hole_area"] is None
    assert params["thresholds"][0] == 0.0 and params["thresholds"][-1] == pytest.approx(4.0)
    assert len(params["thresholds"]) == 201  # "0:4:0.02"


def test_the_measures_part_keeps_the_measure_fields_only():
    o = EnsembleOptions(resolution=20.0, min_hole_area=3, seed=5, workers=2)
    assert o.measures == MeasureOptions(resolution=20.0, min_hole_area=3)


@pytest.mark.parametrize("options, match", [
    ({"seed": -1}, "seed=-1"),
    ({"retries": 1.5}, "retries=1.5"),
    ({"workers": 0}, "workers=0"),
    ({"workers": 1, "client": object()}, "drop workers"),
    ({"flush_seconds": -1}, "flush_seconds=-1"),
    ({"hang_seconds": 0}, "hang_seconds=0"),
])
def test_check_refuses_bad_run_options(options, match):
    with pytest.raises(InputError, match=match):
        EnsembleOptions(**options).check(1)
    with pytest.raises(InputError, match="realizations=0"):
        EnsembleOptions().check(0)


def test_an_unknown_keyword_is_refused_before_a_directory_is_made(tmp_path):
    with pytest.raises(TypeError, match="resolutoin"):
        run_ensemble(None, tmp_path / "ens", realizations=1, resolutoin=20)
    assert not (tmp_path / "ens").exists()
