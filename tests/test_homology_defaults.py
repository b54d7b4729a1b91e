"""DEFAULT_MIN_HOLE_AREA and min_hole_area_for: the pores they are meant to drop and keep."""

import numpy as np
import pytest

from forcetopo.errors import InputError
from forcetopo.homology import DEFAULT_MIN_HOLE_AREA, betti, betti_curve, min_hole_area_for
from forcetopo.raster import DEFAULT_RESOLUTION, force_image


def test_rule_values():
    assert DEFAULT_MIN_HOLE_AREA == min_hole_area_for(10) == 5
    assert [min_hole_area_for(r) for r in (1, 6, 8, 12, 15, 20)] == [1, 2, 4, 8, 12, 20]
    assert min_hole_area_for(np.float32(10)) == 5


@pytest.mark.parametrize("bad", [0, -3, np.nan, np.inf, "ten", None])
def test_rule_validation(bad):
    with pytest.raises(InputError, match="resolution must be"):
        min_hole_area_for(bad)


def _rotated(pos, rng):
    angle = rng.uniform(0, 2 * np.pi)
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    return pos @ rot.T + rng.uniform(0, 1, size=2)


def _triangle(rng):
    r = rng.uniform(0.45, 0.55, size=3)
    a, b = r[0] + r[2], r[1] + r[2]
    d = r[0] + r[1]
    x = (a * a - b * b + d * d) / (2 * d)
    pos = np.array([[0, 0], [d, 0], [x, np.sqrt(a * a - x * x)]]) * (1 - 1e-6)
    return _rotated(pos, rng), r


def _square(rng):
    r = rng.uniform(0.45, 0.55)
    s = 2 * r * (1 - 1e-6)
    return _rotated(np.array([[0, 0], [s, 0], [s, s], [0, s]]), rng), np.full(4, r)


def test_default_drops_three_disk_pores_and_keeps_four_disk_pores():
    """At the default resolution, as painted by forcetopo.raster."""
    assert DEFAULT_RESOLUTION == 10
    rng = np.random.default_rng(10)
    for _ in range(40):
        pos, rad = _triangle(rng)
        img = force_image(pos, rad, np.ones(3), resolution=DEFAULT_RESOLUTION).image
        curve = betti_curve(img, [0.5])
        assert (curve.b0[0], curve.b1[0]) == (1, 0)
        pos, rad = _square(rng)
        img = force_image(pos, rad, np.ones(4), resolution=DEFAULT_RESOLUTION).image
        assert betti(img > 0.5, min_hole_area=DEFAULT_MIN_HOLE_AREA) == (1, 1)
        assert betti_curve(img, [0.5]).b1.tolist() == [1]
