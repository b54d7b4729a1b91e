"""persistence_pairs(): diagrams against GUDHI, counts against betti_curve."""

import gudhi
import numpy as np
import pytest
from reference.homology_images import disks_image, probe_thresholds, random_image

from forcetopo.errors import InputError
from forcetopo.homology import PersistencePairs, _kernels, betti_curve, persistence_pairs
from forcetopo._validation import as_image
from forcetopo.homology.persistence import _persistence_pairs


def gudhi_diagrams(image):
    """Dimension-0 and -1 diagrams of GUDHI's cubical persistence of ``-image``, in the
    superlevel orientation: GUDHI (b, d) becomes (birth, death) = (-b, -d)."""
    cc = gudhi.CubicalComplex(top_dimensional_cells=-np.asarray(image, dtype=float))
    out = {0: [], 1: []}
    for dim, (b, d) in cc.persistence():
        out[dim].append((-b, -d))
    return [np.array(sorted(out[dim]), dtype=float).reshape(-1, 2) for dim in (0, 1)]


def _sorted(pairs):
    return np.array(sorted(map(tuple, pairs)), dtype=float).reshape(-1, 2)


def test_small_examples():
    pairs = persistence_pairs(np.array([[3, 0, 2]], dtype=float))
    assert isinstance(pairs, PersistencePairs)
    assert pairs.components.tolist() == [[3.0, -np.inf], [2.0, 0.0]]
    assert pairs.holes.shape == (0, 2)
    ring = np.array([[2, 2, 2], [2, 1, 2], [2, 2, 2]], dtype=float)
    pairs = persistence_pairs(ring)
    assert pairs.components.tolist() == [[2.0, -np.inf]]
    assert pairs.holes.tolist() == [[2.0, 1.0]]
    const = persistence_pairs(np.full((4, 5), 7))
    assert const.components.tolist() == [[7.0, -np.inf]]
    assert const.holes.shape == (0, 2)


def _check_against_gudhi(img):
    dgm0, dgm1 = gudhi_diagrams(img)
    public = persistence_pairs(img)
    for method in ("regions", "pixels"):
        pairs = _persistence_pairs(as_image(img), method=method)
        np.testing.assert_array_equal(_sorted(pairs.components), dgm0)
        np.testing.assert_array_equal(_sorted(pairs.holes), dgm1)
        np.testing.assert_array_equal(pairs.components, public.components)
        np.testing.assert_array_equal(pairs.holes, public.holes)


def test_diagrams_match_gudhi_on_random_images():
    """Both algorithms (plateau regions, pixels) on every image."""
    rng = np.random.default_rng(31415)
    for _ in range(2500):
        _check_against_gudhi(random_image(rng, max_side=32))


def test_diagrams_match_gudhi_on_force_like_images():
    """Thousands of plateaus and adjacencies: the table of recent region pairs in
    ``plateau_edges`` fills up and evicts."""
    rng = np.random.default_rng(4242)
    for k in range(6):
        shape = (int(rng.integers(150, 260)), int(rng.integers(150, 260)))
        img = disks_image(rng, shape, n_disks=shape[0] * shape[1] // 30,
                          radius_range=(2.0, 5.0), n_values=None if k % 2 else 12)
        _check_against_gudhi(img)


def test_diagrams_do_not_depend_on_the_table_of_recent_pairs(monkeypatch):
    """A two-slot table (nearly every repeat kept, in plain Python) gives the same
    diagrams."""
    monkeypatch.setattr(_kernels, "_SEEN_BITS", 1)
    monkeypatch.setattr(_kernels, "plateau_edges", _kernels.plateau_edges.py_func)
    rng = np.random.default_rng(77)
    for _ in range(150):
        img = random_image(rng, max_side=20)
        dgm0, dgm1 = gudhi_diagrams(img)
        pairs = _persistence_pairs(as_image(img), method="regions")
        np.testing.assert_array_equal(_sorted(pairs.components), dgm0)
        np.testing.assert_array_equal(_sorted(pairs.holes), dgm1)


def _plateau_edges_case(rng, max_regions):
    """Random inputs of ``plateau_edges``: regions of runs, ranks with ties, border flags,
    4-adjacent pairs of runs (always of different regions, many repeats) and corners."""
    n_runs = int(rng.integers(2, 600))
    n_regions = int(rng.integers(2, min(n_runs, max_regions) + 1))
    region = rng.integers(0, n_regions, n_runs).astype(np.int32)
    _, rank = np.unique(rng.integers(0, rng.integers(1, 9), n_regions), return_inverse=True)
    rank = rank.ravel().astype(np.int32)
    border = rng.random(n_regions) < 0.3
    runs_a, runs_b = rng.integers(0, n_runs, (2, int(rng.integers(0, 3000))))
    keep = region[runs_a] != region[runs_b]
    corner_a, corner_b = rng.integers(0, n_runs - 1, (2, int(rng.integers(0, 500))))
    as32 = (lambda x: np.ascontiguousarray(x, dtype=np.int32))
    return (region, rank, int(rank.max()) + 1, border, as32(runs_a[keep]),
            as32(runs_b[keep]), as32(corner_a), as32(corner_b))


def _bucketed(ends_a, ends_b, starts):
    """``{(low, high): set of buckets}`` of an edge list."""
    out = {}
    for j in range(starts.size - 1):
        for a, b in zip(ends_a[starts[j]:starts[j + 1]], ends_b[starts[j]:starts[j + 1]]):
            out.setdefault((min(a, b), max(a, b)), set()).add(j)
    return out


@pytest.mark.parametrize("seen_bits, python", [(14, False), (2, True)])
def test_plateau_edges_keep_every_distinct_pair_in_its_bucket(seen_bits, python,
                                                               monkeypatch):
    """Every 4-adjacent pair of regions is a hole edge at its larger rank, every 8-adjacent
    one a component edge at its smaller (bucket K - 1 - rank), border regions meet the
    outside once each; repeats may be dropped, nothing else."""
    kernel = _kernels.plateau_edges
    if python:  # a four-slot table: most repeats evicted before they come back
        monkeypatch.setattr(_kernels, "_SEEN_BITS", seen_bits)
        kernel = kernel.py_func
    rng = np.random.default_rng(seen_bits)
    for _ in range(40):
        case = _plateau_edges_case(rng, max_regions=40 if python else 3000)
        region, rank, n_ranks, border, runs_a, runs_b, corner_a, corner_b = case
        hole_a, hole_b, hole_starts, comp_a, comp_b, comp_starts = kernel(*case)
        outside = rank.size
        four = {(min(a, b), max(a, b)) for a, b in zip(region[runs_a], region[runs_b])}
        eight = four | {(min(a, b), max(a, b)) for v, u in zip(corner_a, corner_b)
                        for a, b in ((region[v], region[u + 1]), (region[v + 1], region[u]))
                        if a != b}
        holes = _bucketed(hole_a, hole_b, hole_starts)
        want = {pair: {max(rank[pair[0]], rank[pair[1]])} for pair in four}
        want.update({(g, outside): {rank[g]} for g in np.flatnonzero(border)})
        assert holes == want
        assert np.sum(hole_b == outside) == np.sum(border)
        comps = _bucketed(comp_a, comp_b, comp_starts)
        assert comps == {pair: {n_ranks - 1 - min(rank[pair[0]], rank[pair[1]])}
                         for pair in eight}
        assert hole_starts[-1] <= runs_a.size + border.sum()
        assert comp_starts[-1] <= runs_a.size + 2 * corner_a.size
        assert hole_starts.size == comp_starts.size == n_ranks + 1


def test_pairs_count_to_the_betti_curve():
    rng = np.random.default_rng(2718)
    for _ in range(500):
        img = random_image(rng, max_side=32)
        thr = probe_thresholds(img)
        b0, b1 = persistence_pairs(img).betti(thr)
        curve = betti_curve(img, thr, min_hole_area=0)
        np.testing.assert_array_equal(b0, curve.b0)
        np.testing.assert_array_equal(b1, curve.b1_raw)


def test_pairs_are_sorted_and_ordered():
    rng = np.random.default_rng(1)
    pairs = persistence_pairs(rng.random((40, 50)))
    for arr in (pairs.components, pairs.holes):
        assert arr.dtype == np.float64 and arr.shape[1] == 2
        assert np.all(arr[:, 0] > arr[:, 1])
        assert np.all(np.diff(arr[:, 0]) <= 0)
    assert np.isneginf(pairs.components[:, 1]).sum() == 1


@pytest.mark.parametrize("dtype", [bool, np.uint8, np.int16, np.float32])
def test_dtypes(dtype):
    base = np.random.default_rng(6).integers(0, 2 if dtype is bool else 4, size=(12, 13))
    pairs = persistence_pairs(base.astype(dtype))
    dgm0, dgm1 = gudhi_diagrams(base.astype(float))
    np.testing.assert_array_equal(_sorted(pairs.components), dgm0)
    np.testing.assert_array_equal(_sorted(pairs.holes), dgm1)


@pytest.mark.parametrize("image, match", [
    (np.ones(3), "must be 2-D"),
    (np.ones((0, 0)), "is empty"),
    (np.array([[np.nan]]), "contains NaN"),
])
def test_validation(image, match):
    with pytest.raises(InputError, match=match):
        persistence_pairs(image)


@pytest.mark.slow
def test_diagrams_match_gudhi_on_larger_images():
    rng = np.random.default_rng(99)
    for _ in range(4000):
        _check_against_gudhi(random_image(rng, max_side=64))


def _packed_disks(rng, side, n_values=None):
    """A ``side``² image of overlapping disks of radius 2-6 pixels covering it about twice,
    each one value (distinct, or ``1..n_values``), background 0: a force image's texture."""
    img = np.zeros((side, side))
    n_disks = int(2 * side * side / (np.pi * 16))
    for r0, c0, rad in zip(rng.uniform(-3, side + 3, n_disks), rng.uniform(-3, side + 3, n_disks),
                           rng.uniform(2.0, 6.0, n_disks)):
        top, left = max(int(r0 - rad), 0), max(int(c0 - rad), 0)
        rows, cols = np.ogrid[top:min(int(r0 + rad) + 2, side), left:min(int(c0 + rad) + 2, side)]
        inside = (rows - r0) ** 2 + (cols - c0) ** 2 <= rad * rad
        value = rng.integers(1, n_values + 1) if n_values else rng.exponential()
        img[top:top + inside.shape[0], left:left + inside.shape[1]][inside] = value
    return img


@pytest.mark.slow
def test_diagrams_match_gudhi_on_big_disk_images():
    """512² images with tens of thousands of plateau pairs in flight (the table of recent
    pairs evicts all the time), distinct values and ties."""
    rng = np.random.default_rng(512)
    for n_values in (None, 12, None, 3):
        _check_against_gudhi(_packed_disks(rng, 512, n_values))
