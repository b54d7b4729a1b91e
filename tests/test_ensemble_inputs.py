"""Inputs an ensemble checks before it simulates anything: the force images' size."""

import numpy as np
import pytest

from forcetopo.ensemble.run import check_image_size, expected_image_pixels, run_ensemble
from forcetopo.errors import InputError
from forcetopo.io import iter_snapshots
from forcetopo.raster import DEFAULT_MAX_PIXELS, snapshot_image

from ensemble_cases import THRESHOLDS, TINY, tiny_reference  # noqa: F401 - fixture


def test_the_image_size_estimate_matches_the_first_measured_snapshot(tiny_reference):
    snap = next(s for s in iter_snapshots(tiny_reference.out / "r0000.h5") if s.kind == "rho")
    for resolution in (5.0, 10.0):
        image = snapshot_image(snap, resolution=resolution)
        pixels = image.image.size
        assert expected_image_pixels(TINY, resolution) == pytest.approx(pixels, rel=0.1)


def test_an_impossible_resolution_is_refused_before_simulating(tmp_path):
    too_fine = 1.5 * np.sqrt(DEFAULT_MAX_PIXELS / expected_image_pixels(TINY, 1.0))
    with pytest.raises(InputError, match=r"resolution=.* or less") as caught:
        run_ensemble(TINY, tmp_path / "ens", realizations=1, workers=1,
                     thresholds=THRESHOLDS, resolution=float(too_fine), progress=False)
    assert "max_pixels" not in str(caught.value)
    assert not list((tmp_path / "ens").glob("r*.h5"))  # nothing simulated
    suggested = float(str(caught.value).split("give resolution=")[1].split()[0])
    check_image_size(TINY, suggested)  # the suggestion is accepted
