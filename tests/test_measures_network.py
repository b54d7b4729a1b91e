"""Contact-network B0 and spanning: hand cases, a naive twin, and the image B0."""

import numpy as np
import pytest
from reference.measures_naive import network_naive
from reference.measures_snapshots import make_snapshot, random_cluster_packing

from forcetopo.errors import InputError
from forcetopo.homology import betti_curve
from forcetopo.measures import (
    cluster_ratios,
    network_components,
    network_curve,
    snapshot_network,
)
from forcetopo.raster import snapshot_image


def test_chain_breaks_at_its_weakest_link():
    values = [3.0, 2.0, 1.0, 2.0, 3.0]
    pairs = [[0, 1], [1, 2], [2, 3], [3, 4]]
    c = network_curve(values, pairs, [0.0, 1.0, 1.5, 2.0, 2.5, 3.0])
    assert c.b0.tolist() == [1, 2, 2, 2, 2, 0]
    assert c.n_above.tolist() == [5, 4, 4, 2, 2, 0]


def test_ring_is_one_component_until_it_empties():
    n = 12
    pairs = [[i, (i + 1) % n] for i in range(n)]
    values = np.full(n, 1.5)
    assert network_components(values, pairs, [0.0, 1.49, 1.5]).tolist() == [1, 1, 0]
    values[[0, 6]] = 0.5  # cut the ring in two places
    assert network_components(values, pairs, [0.0, 1.0]).tolist() == [1, 2]


def test_two_separated_clusters_and_isolated_disks():
    pairs = [[0, 1], [1, 2], [3, 4]]
    values = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]  # 5 and 6 have no contacts
    assert network_components(values, pairs, [0.5]).tolist() == [4]
    assert network_components(values, pairs, [1.0]).tolist() == [0]


def test_threshold_is_strict_like_the_image():
    c = network_curve([1.0, 2.0], [[0, 1]], [1.0, np.nextafter(1.0, 0.0)])
    assert c.b0.tolist() == [1, 1] and c.n_above.tolist() == [1, 2]


def _line(n, *, axis=0):
    """Disks along x (axis 0) or y from the first wall to the opposite one."""
    pos = np.zeros((n, 2))
    pos[:, axis] = np.arange(n) * 0.98
    pairs = [[i, i + 1] for i in range(n - 1)]
    lo, hi = (-1, -2) if axis == 0 else (-3, -4)
    contacts = pairs + [[0, lo], [n - 1, hi]]
    walls = (-1.0, (n - 1) * 0.98 + 1.0, -5.0, 5.0) if axis == 0 else \
        (-5.0, 5.0, -1.0, (n - 1) * 0.98 + 1.0)
    return pos, contacts, walls


def test_spanning_line():
    pos, contacts, walls = _line(10)
    force = np.full(10, 2.0)
    force[4] = 1.0  # a weak link in the middle
    snap = make_snapshot(pos, force=force, contacts=contacts, wall_positions=walls)
    fbar = snap.normalized_force
    t = np.array([0.0, fbar[4] - 1e-9, fbar[4], fbar[0] - 1e-9, fbar[0]])
    c = snapshot_network(snap, t)
    assert c.spans_x.tolist() == [True, True, False, False, False]
    assert not c.spans_y.any()
    assert c.b0.tolist() == [1, 1, 2, 2, 0]
    # a vertical line spans in y only
    pos, contacts, walls = _line(6, axis=1)
    c = snapshot_network(make_snapshot(pos, contacts=contacts, wall_positions=walls), [0.5])
    assert c.spans_y.tolist() == [True] and c.spans_x.tolist() == [False]


def test_line_touching_one_wall_does_not_span():
    pos, contacts, walls = _line(10)
    contacts = contacts[:-1]  # drop the right-wall contact
    c = snapshot_network(make_snapshot(pos, contacts=contacts, wall_positions=walls), [0.0])
    assert c.spans_x.tolist() == [False]


def test_lone_disk_between_both_walls_spans():
    c = network_curve([2.0], np.zeros((0, 2), np.int64), [1.0, 2.0], walls=[3])
    assert c.spans_x.tolist() == [True, False] and c.b0.tolist() == [1, 0]


@pytest.mark.parametrize("seed", range(30))
def test_against_naive_per_threshold(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 60))
    m = int(rng.integers(0, 3 * n))
    pairs = rng.integers(0, n, size=(m, 2))
    values = rng.choice([0.0, 0.5, 1.0, 1.5, 2.0], size=n) if seed % 2 else \
        rng.exponential(1.0, n)
    walls = rng.choice([0, 1, 2, 4, 8, 3, 12], size=n, p=[.6, .1, .1, .1, .05, .03, .02])
    thresholds = np.concatenate([rng.uniform(-0.5, 3, 10), values[:5], [0.0, 1.0]])
    c = network_curve(values, pairs, thresholds, walls=walls)
    for k, t in enumerate(thresholds):
        b0, sx, sy = network_naive(values, pairs, t, walls)
        assert (c.b0[k], c.spans_x[k], c.spans_y[k]) == (b0, sx, sy)
        assert c.n_above[k] == np.count_nonzero(values > t)


@pytest.mark.parametrize("seed", range(4))
def test_image_b0_equals_network_b0_when_pixels_resolve_every_gap(seed):
    rng = np.random.default_rng(100 + seed)
    pos, radii, pairs = random_cluster_packing(rng, 120, box=18.0, min_gap=0.3)
    force = rng.exponential(1.0, len(radii))
    snap = make_snapshot(pos, radii, force, pairs)
    thresholds = np.array([0.0, 0.3, 0.7, 1.0, 1.4, 2.0, 3.0])
    net = snapshot_network(snap, thresholds).b0
    # 10 px per d_ave: one pixel (0.1) is below the smallest gap (0.3)
    image = snapshot_image(snap, resolution=10.0)
    assert betti_curve(image.image, thresholds).b0.tolist() == net.tolist()
    # coarse pixels join disks across gaps: fewer image components somewhere
    coarse = snapshot_image(snap, resolution=2.5)
    coarse_b0 = betti_curve(coarse.image, thresholds).b0
    assert np.all(coarse_b0 <= net) and np.any(coarse_b0 < net)


def test_cluster_ratios():
    r = cluster_ratios([2, 1, 0], [6, 1, 0], 12)
    assert r.b0_over_n.tolist() == pytest.approx([1 / 6, 1 / 12, 0])
    assert r.b0_over_np[:2].tolist() == pytest.approx([1 / 3, 1.0]) and np.isnan(r.b0_over_np[2])
    assert r.mean_cluster_size[:2].tolist() == [3.0, 1.0] and np.isnan(r.mean_cluster_size[2])
    with pytest.raises(InputError, match="same shape"):
        cluster_ratios([1, 2], [1], 3)
    with pytest.raises(InputError, match="n must be > 0"):
        cluster_ratios([1], [1], 0)


def test_validation():
    with pytest.raises(InputError, match="must index"):
        network_curve([1.0, 1.0], [[0, 2]], [0.0])
    with pytest.raises(InputError, match="must index"):
        network_curve([1.0, 1.0], [[0, -1]], [0.0])
    with pytest.raises(InputError, match="walls must be"):
        network_curve([1.0, 1.0], [[0, 1]], [0.0], walls=[1])
    with pytest.raises(InputError, match="finite"):
        network_curve([np.nan, 1.0], [[0, 1]], [0.0])
    with pytest.raises(InputError, match="non-empty"):
        network_curve([1.0], [], [])
    with pytest.raises(InputError, match="real numbers"):
        network_curve(["a"], [], [0.0])


def _image_and_networks(seed, resolution, n=150, box=16.0):
    """(image B0, image B0 painted without necks, network B0 of pairs within 1 px, within
    2.5 px) of a random packing with arbitrary gaps, on a grid of thresholds."""
    from forcetopo.raster import contact_pairs, force_image, paint_disks

    rng = np.random.default_rng(seed)
    pos, radii, _ = random_cluster_packing(rng, n, box=box, min_gap=0.0)
    force = rng.exponential(1.0, len(radii))
    fbar = make_snapshot(pos, radii, force).normalized_force
    t = np.round(np.arange(0, 3.0001, 0.05), 10)
    fi = force_image(pos, radii, force, resolution=resolution)
    rows, cols = fi.to_pixel(pos[:, 0], pos[:, 1])
    no_neck, _, _ = paint_disks(fi.image.shape, np.column_stack([rows, cols]),
                                radii * resolution, fi.values, contacts=fi.contacts, neck=0.0)
    nets = [network_curve(fbar, contact_pairs(pos, radii, tolerance=g / resolution), t).b0
            for g in (1.0, 2.5)]
    return betti_curve(fi.image, t).b0, betti_curve(no_neck, t).b0, nets[0], nets[1]


@pytest.mark.parametrize("resolution", [5.0, 10.0])
def test_image_b0_between_networks_of_pairs_within_one_and_two_and_a_half_pixels(resolution):
    """Arbitrary gaps: the image joins every pair within one pixel (JOIN_GAP), and its
    contact necks (CONTACT_NECK = 1.5 px) can also reach a third disk up to ~2.5 px away.
    Painted without necks it is exactly the network of pairs within one pixel."""
    for seed in (7, 8, 9):
        image, no_neck, within_1, within_2_5 = _image_and_networks(seed, resolution)
        assert np.all(within_2_5 <= image) and np.all(image <= within_1)
        assert no_neck.tolist() == within_1.tolist()


def _random_case(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 200))
    pairs = rng.integers(0, n, size=(int(rng.integers(0, 4 * n)), 2))
    values = np.round(rng.exponential(1.0, n), int(rng.integers(0, 3)))  # ties
    walls = rng.choice([0, 1, 2, 4, 8, 3, 12, 15], size=n,
                       p=[.7, .08, .08, .06, .05, .01, .01, .01])
    thresholds = np.concatenate([rng.uniform(-0.5, 4, 20), values[:10]])
    return values, pairs, walls, thresholds


@pytest.mark.slow
def test_against_naive_fuzz():
    for seed in range(1000, 1600):
        values, pairs, walls, thresholds = _random_case(seed)
        c = network_curve(values, pairs, thresholds, walls=walls)
        for k, t in enumerate(thresholds):
            assert (c.b0[k], c.spans_x[k], c.spans_y[k]) == network_naive(values, pairs, t,
                                                                         walls)


@pytest.mark.slow
@pytest.mark.parametrize("resolution", [4.0, 7.0, 15.0, 30.0])
def test_image_twin_fuzz(resolution):
    for seed in range(500, 520):
        image, no_neck, within_1, within_2_5 = _image_and_networks(seed, resolution, n=200,
                                                                   box=20.0)
        assert np.all(within_2_5 <= image) and np.all(image <= within_1), seed
        assert no_neck.tolist() == within_1.tolist(), seed
