"""The d(ρ) panel of the comparison plot shades exactly the ρ within the level
``distance + spread``, not the whole interval [rho_low, rho_high] across a bump."""

import pytest

from forcetopo.compare.report import within_level_runs


def test_a_bump_inside_the_interval_is_not_shaded():
    # the machine run's test.jpg profile in small: within the level 0.044 at 0.690-0.695
    # and 0.730-0.740, above it at 0.700-0.725 (d ≈ 0.055)
    rho = [0.685, 0.690, 0.695, 0.700, 0.705, 0.725, 0.730, 0.735, 0.740, 0.745]
    d = [0.050, 0.033, 0.043, 0.061, 0.056, 0.053, 0.040, 0.026, 0.015, 0.045]
    runs = within_level_runs(rho, d, 0.0443)
    assert runs == [pytest.approx((0.6875, 0.6975)), pytest.approx((0.7275, 0.7425))]
    # every ρ with d <= level lies in a run, none with d > level does
    for r, v in zip(rho, d):
        assert any(lo < r < hi for lo, hi in runs) == (v <= 0.0443)


def test_lone_rho_and_nothing_within():
    assert within_level_runs([0.60, 0.61, 0.62], [0.3, 0.1, 0.3], 0.15) == \
        [pytest.approx((0.605, 0.615))]
    assert within_level_runs([0.60, 0.61], [0.3, 0.3], 0.1) == []
    assert within_level_runs([0.60, 0.61], [0.1, 0.1], 0.1) == [pytest.approx((0.595, 0.615))]
