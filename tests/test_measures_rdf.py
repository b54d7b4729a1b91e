"""g(r): ideal gas (g = 1 at every r thanks to the box correction) and a square lattice."""

import math

import numpy as np
import pytest
from reference.measures_snapshots import make_snapshot

from forcetopo.errors import InputError
from forcetopo.measures import radial_distribution, snapshot_box, snapshot_rdf
from forcetopo.measures.rdf import _pair_cdf


def test_pair_distance_law_of_a_rectangle_against_monte_carlo():
    rng = np.random.default_rng(0)
    a, b, m = 7.0, 4.0, 2_000_000
    d = np.hypot(*(rng.uniform(0, [a, b], (m, 2)) - rng.uniform(0, [a, b], (m, 2))).T)
    edges = np.linspace(0, 4, 9)
    counts, _ = np.histogram(d, edges)
    expected = m * np.diff(_pair_cdf(edges, a, b)) / (a * b) ** 2
    assert np.all(np.abs(counts - expected) < 5 * np.sqrt(expected))
    assert _pair_cdf(np.array([0.0]), a, b)[0] == 0.0


def test_ideal_gas_is_one_at_every_r():
    """Uniform points in a 30 x 20 box, 20 seeds: within 5 sigma of 1 at every bin up to
    r = 15 (three quarters of the short side, where an uncorrected estimate is off by ~50 %)."""
    edges = np.linspace(0, 15, 31)
    total_counts = np.zeros(30)
    total_expected = np.zeros(30)
    gs = []
    for seed in range(20):
        pos = np.random.default_rng(seed).uniform([0, 0], [30, 20], (600, 2))
        g = radial_distribution(pos, box=(0, 30, 0, 20), r_bins=edges)
        gs.append(g)
        expected = 0.5 * 600 * 599 * np.diff(_pair_cdf(edges, 30, 20)) / 600.0**2
        total_counts += g * expected
        total_expected += expected
    g = np.mean(gs, axis=0)
    sigma = np.sqrt(total_expected) / total_expected
    assert np.all(np.abs(g - 1) < 5 * sigma)
    # without the correction (plain 2 pi r dr density) the large-r bins would be far below 1
    naive = total_counts / (20 * 0.5 * 600 * 599 / 600.0 * np.pi * np.diff(edges**2))
    assert naive[-1] < 0.6


def test_square_lattice_peaks():
    side = 20
    pos = np.array([(i, j) for i in range(side) for j in range(side)], dtype=float)
    edges = np.round(np.arange(0, 3.001, 0.05), 10)
    g = radial_distribution(pos, box=(-0.5, side - 0.5, -0.5, side - 0.5), r_bins=edges)
    peaks = (1.0, math.sqrt(2), 2.0, math.sqrt(5), math.sqrt(8))
    for r in peaks:
        k = np.searchsorted(edges, r, side="right") - 1
        assert g[k] > 3
    expected_bins = {np.searchsorted(edges, r, side="right") - 1 for r in peaks}
    empty = [k for k in range(g.size) if k not in expected_bins]
    assert np.all(g[empty] == 0)
    # the nearest-neighbour peak holds 2 N (1 - 1/side) pairs: check its height
    k = np.searchsorted(edges, 1.0, side="right") - 1
    pairs = 2 * side * (side - 1)
    expected = 0.5 * side**2 * (side**2 - 1) * (
        _pair_cdf(edges[k + 1:k + 2], side, side) - _pair_cdf(edges[k:k + 1], side, side))[0] \
        / side**4
    assert g[k] == pytest.approx(pairs / expected)


def test_bins_beyond_the_box_are_nan():
    pos = np.random.default_rng(0).uniform(0, [10, 4], (50, 2))
    g = radial_distribution(pos, box=(0, 10, 0, 4), r_bins=[0, 2, 4, 6])
    assert np.isfinite(g[:2]).all() and np.isnan(g[2])
    assert np.isnan(radial_distribution([[0, 0]], box=(0, 1, 0, 1), r_bins=[0, 1])).all()


def test_snapshot_box_and_rdf():
    pos = np.random.default_rng(1).uniform(1, 9, (100, 2))
    snap = make_snapshot(pos, wall_positions=(0.5, 9.5, 0.5, 9.5))
    assert snapshot_box(snap) == pytest.approx((1.0, 9.0, 1.0, 9.0))
    g = snapshot_rdf(snap, np.linspace(0, 4, 9))
    assert g == pytest.approx(radial_distribution(pos, box=(1, 9, 1, 9),
                                                  r_bins=np.linspace(0, 4, 9)))
    nowalls = make_snapshot(pos)
    lo, hi = pos.min(axis=0), pos.max(axis=0)
    assert snapshot_box(nowalls) == pytest.approx((lo[0], hi[0], lo[1], hi[1]))


def test_validation():
    with pytest.raises(InputError, match="positions must be"):
        radial_distribution(np.zeros((3, 3)), box=(0, 1, 0, 1), r_bins=[0, 1])
    with pytest.raises(InputError, match="box must be"):
        radial_distribution(np.zeros((3, 2)), box=(0, 1, 0), r_bins=[0, 1])
    with pytest.raises(InputError, match="xmax > xmin"):
        radial_distribution(np.zeros((3, 2)), box=(1, 0, 0, 1), r_bins=[0, 1])
    with pytest.raises(InputError, match=">= 0"):
        radial_distribution(np.zeros((3, 2)), box=(0, 1, 0, 1), r_bins=[-1, 1])
