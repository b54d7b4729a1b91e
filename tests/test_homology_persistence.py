"""persistence_pairs(): diagrams against GUDHI, counts against betti_curve."""

import gudhi
import numpy as np
import pytest
from reference.homology_images import probe_thresholds, random_image

from forcetopo.errors import InputError
from forcetopo.homology import PersistencePairs, betti_curve, persistence_pairs
from forcetopo.homology._validation import as_image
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
