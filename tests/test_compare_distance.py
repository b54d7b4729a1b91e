"""forcetopo.compare.distance: d(a, b), d(ρ), the best ρ, its range and the second minimum.

Expectations are hand-computed on small curves and profiles."""

import math

import numpy as np
import pytest

from forcetopo.compare import (DistanceProfile, SimulatedCurves, best_match, curve_distance,
                               distance_noise, distance_profile, match_warnings, second_minimum,
                               threshold_window)
from forcetopo.errors import InputError


def test_distance_hand_values():
    assert curve_distance({"b0": [0, 1]}, {"b0": [0, 0]}) == pytest.approx(math.sqrt(0.5))
    a = {"b0": [0.1, 0.2, 0.3], "b1": [1.0, 0.0, 0.0]}
    b = {"b0": [0.1, 0.2, 0.0], "b1": [0.0, 0.0, 0.0]}
    assert curve_distance(a, b, ["b0"]) == pytest.approx(math.sqrt(0.09 / 3))
    assert curve_distance(a, b, ["b1"]) == pytest.approx(math.sqrt(1 / 3))
    assert curve_distance(a, b, ["b0", "b1"]) == pytest.approx(math.sqrt(0.09 / 3 + 1 / 3))


def test_distance_zero_symmetric_triangle():
    rng = np.random.default_rng(5)
    curves = [{"b0": rng.random(40), "b1": rng.random(40)} for _ in range(3)]
    a, b, c = curves
    for qs in (["b0"], ["b1"], ["b0", "b1"]):
        assert curve_distance(a, a, qs) == 0.0
        assert curve_distance(a, b, qs) == curve_distance(b, a, qs) > 0
        assert curve_distance(a, c, qs) <= curve_distance(a, b, qs) + curve_distance(b, c, qs)


def test_distance_grows_with_a_shift():
    # a B0-like bump, shifted along F̄ by 0, 1, 2, ... grid steps: d grows every step
    t = np.arange(0, 3.001, 0.02)
    bump = np.exp(-((t - 1.2) / 0.3) ** 2) * 0.05
    ds = [curve_distance({"b0": bump}, {"b0": np.roll(bump, k)}) for k in range(0, 30, 3)]
    assert ds[0] == 0.0
    assert all(x < y for x, y in zip(ds, ds[1:]))


def test_distance_errors():
    with pytest.raises(ValueError, match="same non-zero length"):
        curve_distance({"b0": [1, 2]}, {"b0": [1]})
    with pytest.raises(InputError, match="quantities"):
        curve_distance({"b0": [1]}, {"b0": [1]}, ["b2"])
    with pytest.raises(InputError, match="quantities"):
        curve_distance({"b0": [1]}, {"b0": [1]}, [])


def test_threshold_window():
    t = np.arange(0, 4.001, 0.5)
    assert threshold_window(t, 1.0).tolist() == [True] * 3 + [False] * 6
    assert threshold_window(t, 4.0).all()
    with pytest.raises(InputError, match="must be > 0"):
        threshold_window(t, 0)
    with pytest.raises(InputError, match="beyond the ensemble's thresholds"):
        threshold_window(t, 4.5)
    with pytest.raises(InputError, match="fewer than 2 thresholds"):
        threshold_window(t, 0.2)


def _sim(mean_b0, std=0.0, n=100.0, rho=None):
    mean_b0 = np.asarray(mean_b0, dtype=float)
    p, k = mean_b0.shape
    rho = np.arange(p) * 0.1 + 0.6 if rho is None else np.asarray(rho)
    zeros = np.zeros((p, k))
    return SimulatedCurves(source="hand", rho=rho, thresholds=np.linspace(0, 3, k),
                           mean={"b0": mean_b0, "b1": zeros},
                           std={"b0": np.full((p, k), std), "b1": zeros},
                           count=np.full(p, 2), n=np.full(p, n), resolution=10.0,
                           min_hole_area=5)


def test_profile_hand_values_and_spread():
    sim = _sim([[0.0, 0.0, 0.0, 0.0], [0.1, 0.1, 0.1, 0.1], [0.3, 0.3, 0.3, 0.3]], std=0.02)
    photo = {"b0": np.array([0.1, 0.1, 0.1, 0.1]), "b1": np.zeros(4)}
    prof = distance_profile(photo, sim, quantities=["b0"], fbar_max=3)
    np.testing.assert_allclose(prof.d, [0.1, 0.0, 0.2])
    np.testing.assert_allclose(prof.spread, 0.02)  # the rms std over the thresholds
    assert prof.n_thresholds == 4
    m = best_match(prof)
    assert (m.rho_best, m.distance, m.spread) == (pytest.approx(0.7), 0.0, pytest.approx(0.02))
    assert m.rho_low == m.rho_high == pytest.approx(0.7)
    assert math.isnan(m.rho_second)
    # the window: only t <= 1 (thresholds 0 and 1) counts
    photo2 = {"b0": np.array([0.1, 0.1, 0.5, 0.5]), "b1": np.zeros(4)}
    prof2 = distance_profile(photo2, sim, quantities=["b0"], fbar_max=1.0)
    np.testing.assert_allclose(prof2.d, [0.1, 0.0, 0.2])


def test_profile_adds_quantities_in_quadrature():
    sim = _sim([[0.0, 0.0], [0.2, 0.2]])
    photo = {"b0": np.array([0.1, 0.1]), "b1": np.array([0.3, 0.3])}
    prof = distance_profile(photo, sim, quantities=["b0", "b1"], fbar_max=3)
    np.testing.assert_allclose(prof.by_quantity["b0"], [0.1, 0.1])
    np.testing.assert_allclose(prof.by_quantity["b1"], [0.3, 0.3])
    np.testing.assert_allclose(prof.d, [math.hypot(0.1, 0.3)] * 2)


def _profile(d, spread, count=None):
    d = np.asarray(d, dtype=float)
    return DistanceProfile(rho=np.round(0.6 + 0.01 * np.arange(d.size), 6), d=d,
                           by_quantity={"b0": d}, spread=np.full(d.size, spread),
                           quantities=("b0",), fbar_max=3.0, n_thresholds=10,
                           count=None if count is None else np.full(d.size, count))


def test_best_match_range_and_second_minimum():
    #      0.60 0.61 0.62 0.63 0.64 0.65 0.66 0.67 0.68
    d = [0.50, 0.30, 0.12, 0.10, 0.13, 0.40, 0.20, 0.35, 0.45]
    m = best_match(_profile(d, 0.05))
    assert m.rho_best == pytest.approx(0.63) and m.distance == pytest.approx(0.10)
    assert (m.rho_low, m.rho_high) == (pytest.approx(0.62), pytest.approx(0.64))  # <= 0.15
    assert m.rho_second == pytest.approx(0.66) and m.distance_second == pytest.approx(0.20)
    # limit 0.35: 0.61 and, past the bump 0.40 at 0.65, 0.66 and 0.67 are within too; the
    # realizations unknown, the noise of d is taken as the spread (0.25), more than the
    # bump's 0.20 above 0.66: no second minimum
    m = best_match(_profile(d, 0.25))
    assert (m.rho_low, m.rho_high) == (pytest.approx(0.61), pytest.approx(0.67))
    assert math.isnan(m.rho_second)
    # with 12 realizations the noise is 0.25 / sqrt(12) = 0.072 < 0.20: the dip at 0.66,
    # inside the range, is the second minimum
    m = best_match(_profile(d, 0.25, count=12))
    assert (m.rho_low, m.rho_high) == (pytest.approx(0.61), pytest.approx(0.67))
    assert m.rho_second == pytest.approx(0.66) and m.distance_second == pytest.approx(0.20)
    # limit 0.46: the range runs past the bump to the end; noise 0.36 > 0.20 (count unknown)
    m = best_match(_profile(d, 0.36))
    assert (m.rho_low, m.rho_high) == (pytest.approx(0.61), pytest.approx(0.68))
    assert math.isnan(m.rho_second)
    assert best_match(_profile(d, 0.36, count=12)).rho_second == pytest.approx(0.66)
    # unknown spread (one realization): no range at all, not a zero-width one
    m = best_match(_profile(d, math.nan))
    assert m.rho_best == pytest.approx(0.63)
    assert math.isnan(m.spread) and math.isnan(m.rho_low) and math.isnan(m.rho_high)


def test_spread_pools_the_variance_over_nearby_rho():
    # std 0.01 at every ρ but 0.03 at one: within ± 0.02 (rho step 0.01 -> 5 targets) the
    # pooled variance is (4 * 0.01² + 0.03²) / 5 where that ρ is in the window
    p, k = 9, 3
    rho = np.round(0.70 + 0.01 * np.arange(p), 6)
    std = np.full((p, k), 0.01)
    std[4] = 0.03
    sim = SimulatedCurves(source="hand", rho=rho, thresholds=np.linspace(0, 3, k),
                          mean={"b0": np.zeros((p, k)), "b1": np.zeros((p, k))},
                          std={"b0": std, "b1": np.zeros((p, k))}, count=np.full(p, 2),
                          n=np.full(p, 100.0), resolution=10.0, min_hole_area=5)
    prof = distance_profile({"b0": np.zeros(k), "b1": np.zeros(k)}, sim, fbar_max=3)
    near = math.sqrt((4 * 0.01 ** 2 + 0.03 ** 2) / 5)
    np.testing.assert_allclose(prof.spread[2:7], near)  # 0.72 .. 0.76 see 0.74
    np.testing.assert_allclose(prof.spread[[0, 1, 7, 8]], 0.01)  # 0.71 sees 0.69 .. 0.73


def test_second_minimum_inside_the_range_beats_the_grid_edge():
    # two dips of nearly equal depth, 0.65 (0.0272) and the best 0.67 (0.0269), both inside
    # the range within the spread (level 0.0609: 0.63-0.68); the end of the grid, 0.60, is a
    # local minimum outside it. The competitor is the dip inside, not the edge.
    #      0.60   0.61   0.62   0.63   0.64   0.65    0.66   0.67    0.68  0.69  0.70
    d = [0.080, 0.090, 0.100, 0.060, 0.040, 0.0272, 0.045, 0.0269, 0.05, 0.09, 0.12]
    m = best_match(_profile(d, 0.034, count=12))
    assert m.rho_best == pytest.approx(0.67)
    assert (m.rho_low, m.rho_high) == (pytest.approx(0.63), pytest.approx(0.68))
    assert m.rho_second == pytest.approx(0.65) and m.distance_second == pytest.approx(0.0272)
    assert second_minimum(_profile(d, 0.034, count=12)) == 5
    # without the inside dip (filled in), the edge is the second minimum
    flat = list(d)
    flat[5] = flat[6] = 0.035
    m = best_match(_profile(flat, 0.034, count=12))
    assert m.rho_best == pytest.approx(0.67) and m.rho_second == pytest.approx(0.60)


def test_a_wiggle_within_the_noise_is_not_a_second_minimum():
    # 0.64 (0.13) is a local minimum, but d rises only 0.01 above it towards the best
    d = [0.30, 0.20, 0.10, 0.14, 0.13, 0.20, 0.30]
    noise = distance_noise(_profile(d, 0.1, count=4))
    np.testing.assert_allclose(noise, 0.05)             # s / sqrt(n)
    assert math.isnan(best_match(_profile(d, 0.1, count=4)).rho_second)
    # with a much better estimated mean (noise 0.001) the same wiggle counts
    assert best_match(_profile(d, 0.1, count=10_000)).rho_second == pytest.approx(0.64)
    # no spread (one realization): any rise counts
    np.testing.assert_array_equal(distance_noise(_profile(d, math.nan, count=1)), 0.0)
    assert best_match(_profile(d, math.nan, count=1)).rho_second == pytest.approx(0.64)
    # a plateau next to the best is the best's own valley, not a second minimum
    assert second_minimum(_profile([0.3, 0.1, 0.1, 0.3], math.nan)) is None


def test_profile_records_the_realizations():
    sim = _sim([[0.0, 0.0], [0.2, 0.2]])
    prof = distance_profile({"b0": np.zeros(2), "b1": np.zeros(2)}, sim, fbar_max=3)
    np.testing.assert_array_equal(prof.count, [2, 2])


@pytest.mark.parametrize("distance, spread, count, expected", [
    (0.10, 0.03, 12, "within 3 spreads"),      # d/spread = 3.3
    (0.08, 0.03, 12, None),                    # 2.7
    (0.09, 0.03, 12, None),                    # exactly 3: not above
    (0.10, math.nan, 1, "one realization"),
    (0.10, math.nan, None, "no spread"),
])
def test_match_warnings(distance, spread, count, expected):
    d = [0.3, distance, 0.3]
    prof = _profile(d, spread, count=count)
    m = best_match(prof)
    got = match_warnings(m, prof)
    if expected is None:
        assert got == []
    else:
        assert len(got) == 1 and expected in got[0]
        assert "0.610" in got[0]                # names the best rho
    if expected == "within 3 spreads":
        assert "3.33 spreads" in got[0]
    if math.isnan(spread):
        assert "no rho range" in got[0]
