"""betti_curve(): against GUDHI and a per-threshold scipy labelling, ties, order, validation."""

import gudhi
import numpy as np
import pytest
from reference.homology_images import disks_image, probe_thresholds, random_image
from reference.homology_naive import betti_curve_naive

from forcetopo.errors import InputError
from forcetopo.homology import (
    DEFAULT_MIN_HOLE_AREA,
    BettiCurve,
    InputTypeError,
    betti,
    betti_curve,
    persistence_pairs,
)


def gudhi_betti(image, thresholds):
    """(b0, b1) of ``image > t`` from GUDHI's cubical persistence of ``-image``.

    GUDHI filters by sublevel sets ``-image <= s``, lower cells at the min of their cofaces
    (closed pixels). A GUDHI pair (b, d) is alive in ``{-image <= s}`` for ``b <= s < d``;
    ``image > t`` is ``-image < -t``, i.e. the sublevel set just below ``s = -t``: the pair
    is alive there when ``b < -t <= d``.
    """
    cc = gudhi.CubicalComplex(top_dimensional_cells=-np.asarray(image, dtype=float))
    pairs = cc.persistence()
    out = np.zeros((2, len(thresholds)), dtype=np.int64)
    for dim, (b, d) in pairs:
        if dim < 2:
            out[dim] += (b < -thresholds) & (-thresholds <= d)
    return out


def test_hand_ring_with_levels():
    img = np.array([[2, 2, 2], [2, 1, 2], [2, 2, 2]], dtype=float)
    curve = betti_curve(img, [0.0, 1.0, 1.5, 2.0], min_hole_area=0)
    assert curve.b0.tolist() == [1, 1, 1, 0]
    assert curve.b1.tolist() == [0, 1, 1, 0]
    assert curve.foreground.tolist() == [9, 8, 8, 0]


def _check_random_images(rng, n_images, max_side, max_thresholds, n_naive, max_area):
    """betti_curve of ``n_images`` random images against GUDHI at every probe threshold (at
    most ``max_thresholds``) and against the naive twin at ``n_naive`` of them, with a random
    ``min_hole_area`` below ``max_area``; returns the number of thresholds checked."""
    n_checked = 0
    for _ in range(n_images):
        img = random_image(rng, max_side=max_side)
        thr = probe_thresholds(img)
        if thr.size > max_thresholds:
            thr = np.sort(rng.choice(thr, max_thresholds, replace=False))
        curve = betti_curve(img, thr, min_hole_area=0)
        expected = gudhi_betti(img, thr)
        np.testing.assert_array_equal(curve.b0, expected[0])
        np.testing.assert_array_equal(curve.b1_raw, expected[1])
        np.testing.assert_array_equal(curve.b1, expected[1])
        # naive twin on a subsample of the thresholds (it labels once per threshold)
        sub = thr if thr.size <= n_naive else rng.choice(thr, n_naive, replace=False)
        min_area = int(rng.integers(0, max_area))
        curve = betti_curve(img, sub, min_hole_area=min_area)
        np.testing.assert_array_equal(
            np.stack([curve.b0, curve.b1, curve.b1_raw, curve.foreground]),
            betti_curve_naive(img, sub, min_area))
        n_checked += thr.size
    return n_checked


def test_random_images_against_gudhi_and_naive():
    """Thousands of small images of every family, all distinct values and gaps probed."""
    rng = np.random.default_rng(20261213)
    n_checked = _check_random_images(rng, 2500, max_side=32, max_thresholds=10**9, n_naive=12,
                                     max_area=6)
    assert n_checked > 50_000


def test_larger_images_against_gudhi():
    rng = np.random.default_rng(5)
    for _ in range(60):
        img = random_image(rng, max_side=64)
        thr = probe_thresholds(img)
        if thr.size > 300:
            thr = np.sort(rng.choice(thr, 300, replace=False))
        curve = betti_curve(img, thr, min_hole_area=0)
        np.testing.assert_array_equal(np.stack([curve.b0, curve.b1]), gudhi_betti(img, thr))


@pytest.mark.parametrize("shape", [(2, 300), (300, 2), (3, 257), (1, 500), (500, 1)])
def test_long_thin_images_against_gudhi(shape):
    rng = np.random.default_rng(shape[0] * 1000 + shape[1])
    for img in (rng.integers(0, 3, size=shape).astype(float), rng.random(shape),
                disks_image(rng, shape, 40, radius_range=(0.5, 3.0))):
        thr = probe_thresholds(img)
        if thr.size > 200:
            thr = np.sort(rng.choice(thr, 200, replace=False))
        curve = betti_curve(img, thr, min_hole_area=0)
        np.testing.assert_array_equal(np.stack([curve.b0, curve.b1]), gudhi_betti(img, thr))


def test_curve_equals_betti_of_each_threshold():
    rng = np.random.default_rng(11)
    for _ in range(300):
        img = random_image(rng, max_side=20)
        thr = probe_thresholds(img)
        min_area = int(rng.integers(0, 5))
        curve = betti_curve(img, thr, min_hole_area=min_area)
        for i, t in enumerate(thr):
            assert (curve.b0[i], curve.b1[i]) == betti(img > t, min_hole_area=min_area)
            assert (curve.b0[i], curve.b1_raw[i]) == betti(img > t)


def test_thresholds_equal_to_pixel_values_are_strict():
    img = np.array([[1.0, 2.0, 3.0]])
    curve = betti_curve(img, [1.0, 2.0, 3.0])
    assert curve.foreground.tolist() == [2, 1, 0]
    assert curve.b0.tolist() == [1, 1, 0]


def test_many_ties_in_a_force_like_image():
    rng = np.random.default_rng(3)
    img = disks_image(rng, (64, 64), 60, radius_range=(2, 5), n_values=3)
    thr = np.array([-1, 0, 0.5, 1, 1.5, 2, 2.5, 3, 4.0])
    curve = betti_curve(img, thr, min_hole_area=0)
    np.testing.assert_array_equal(np.stack([curve.b0, curve.b1]), gudhi_betti(img, thr))
    np.testing.assert_array_equal(curve.b0[-2:], [0, 0])


def test_unsorted_and_repeated_thresholds_follow_given_order():
    rng = np.random.default_rng(8)
    img = disks_image(rng, (40, 30), 40)
    thr = np.array([2.0, 0.1, 1.0, 0.1, 2.5, -1.0])
    curve = betti_curve(img, thr)
    order = np.argsort(thr)
    ref = betti_curve(img, thr[order])
    for field in ("b0", "b1", "b1_raw", "foreground"):
        np.testing.assert_array_equal(getattr(curve, field)[order], getattr(ref, field))
    np.testing.assert_array_equal(curve.thresholds, thr)
    assert curve.b0[1] == curve.b0[3]


def test_scalar_threshold():
    img = np.array([[0.0, 1.0], [1.0, 0.0]])
    curve = betti_curve(img, 0.5)
    assert curve.b0.tolist() == [1]


def test_result_type_and_dtypes():
    img = np.random.default_rng(0).random((9, 7))
    curve = betti_curve(img, np.linspace(0, 1, 5))
    assert isinstance(curve, BettiCurve)
    assert curve.min_hole_area == DEFAULT_MIN_HOLE_AREA
    assert curve.thresholds.dtype == np.float64
    for field in ("b0", "b1", "b1_raw", "foreground"):
        assert getattr(curve, field).dtype == np.int64
        assert getattr(curve, field).shape == (5,)


@pytest.mark.parametrize("dtype", [bool, np.uint8, np.int8, np.uint16, np.int32, np.int64,
                                   np.uint64, np.float16, np.float32, np.float64])
def test_image_dtypes_agree(dtype):
    rng = np.random.default_rng(4)
    hi = 2 if dtype is bool else 5
    base = rng.integers(0, hi, size=(30, 31))
    thr = np.array([-0.5, 0.5, 1.5, 2.5, 3.5, 4.5, 0.0, 1.0, 3.0])
    curve = betti_curve(base.astype(dtype), thr, min_hole_area=2)
    ref = betti_curve_naive(base, thr, 2)
    np.testing.assert_array_equal(
        np.stack([curve.b0, curve.b1, curve.b1_raw, curve.foreground]), ref)


def test_uint64_beyond_int64_range():
    img = np.array([[2**63 + 2**12, 5, 2**64 - 2**12]], dtype=np.uint64)
    curve = betti_curve(img, [10.0, float(2**63)], min_hole_area=0)
    assert curve.foreground.tolist() == [2, 2]
    assert curve.b0.tolist() == [2, 2]


def test_float32_compared_exactly_with_float64_thresholds():
    img = np.array([[0.1, 0.2]], dtype=np.float32)
    # values are compared in float64: float32(0.1) > 0.1, so both pixels are foreground at
    # t = 0.1, as in ``img > np.float64(0.1)`` (not ``img > 0.1``, which NumPy 2 evaluates
    # in float32)
    curve = betti_curve(img, [0.1, float(np.float32(0.1))])
    assert curve.foreground.tolist() == [int((img > np.float64(0.1)).sum()), 1] == [2, 1]


def test_more_than_255_and_65535_thresholds():
    rng = np.random.default_rng(9)
    img = rng.random((20, 20))
    for n in (300, 70_000):
        thr = np.linspace(-0.01, 1.01, n)
        curve = betti_curve(img, thr, min_hole_area=0)
        pick = rng.choice(n, 30, replace=False)
        np.testing.assert_array_equal(np.stack([curve.b0[pick], curve.b1[pick]]),
                                      gudhi_betti(img, thr[pick]))


@pytest.mark.parametrize("image, thresholds, error, match", [
    (np.ones(5), [0.5], InputError, "must be 2-D"),
    (np.ones((2, 2, 3)), [0.5], InputError, "must be 2-D"),
    (np.ones((3, 0)), [0.5], InputError, "is empty"),
    (np.array([[1.0, np.nan]]), [0.5], InputError, "contains NaN"),
    (np.array([[1.0, np.inf]]), [0.5], InputError, "contains infinite"),
    (np.array([["x"]]), [0.5], InputTypeError, "real numbers or booleans"),
    (np.array([[1j]]), [0.5], InputTypeError, "real numbers or booleans"),
    (np.ones((2, 2)), [], InputError, "thresholds is empty"),
    (np.ones((2, 2)), [[0.5, 1.0]], InputError, "thresholds must be 1-D"),
    (np.ones((2, 2)), [0.5, np.nan], InputError, "must be finite"),
    (np.ones((2, 2)), [-np.inf], InputError, "must be finite"),
    (np.ones((2, 2)), ["a"], InputTypeError, "thresholds must be real numbers"),
])
def test_validation(image, thresholds, error, match):
    with pytest.raises(error, match=match):
        betti_curve(image, thresholds)


def test_min_hole_area_validation():
    with pytest.raises(InputError, match=">= 0"):
        betti_curve(np.ones((2, 2)), [0.5], min_hole_area=-3)
    with pytest.raises(InputTypeError, match="integer number of pixels"):
        betti_curve(np.ones((2, 2)), [0.5], min_hole_area=1.0)


def test_min_hole_area_in_curve_tracks_growing_holes():
    """A hole whose area grows as the threshold rises: 1, 3, then 9 pixels."""
    img = np.full((7, 7), 9.0)
    img[2:5, 2:5] = 3.0
    img[3, 2:5] = 2.0
    img[3, 3] = 1.0
    thr = np.array([0.5, 1.5, 2.5, 3.5, 9.5])
    curve = betti_curve(img, thr, min_hole_area=3)
    assert curve.b1_raw.tolist() == [0, 1, 1, 1, 0]
    assert curve.b1.tolist() == [0, 0, 1, 1, 0]
    assert betti_curve(img, thr, min_hole_area=4).b1.tolist() == [0, 0, 0, 1, 0]
    assert betti_curve(img, thr, min_hole_area=10).b1.tolist() == [0, 0, 0, 0, 0]


@pytest.mark.slow
def test_many_larger_images_against_gudhi_and_naive():
    _check_random_images(np.random.default_rng(424242), 5000, max_side=64, max_thresholds=400,
                         n_naive=20, max_area=10)


@pytest.mark.parametrize("thresholds", [
    [-1e308, 1e308],                      # span overflows
    [0.0, 5e-324, 1e-323],                # subnormal spacing
    [0.5],                                # one threshold
    np.r_[np.linspace(0, 1, 50), np.linspace(1e6, 1e6 + 1, 50)],  # two far clusters
    np.geomspace(1e-6, 1e6, 200),         # very non-uniform
    np.r_[0.0, 1e6, 0.5 + np.arange(3000) * 1e-13],  # 3000 thresholds in one lookup cell
])
def test_extreme_threshold_spacings(thresholds):
    rng = np.random.default_rng(13)
    thr = np.asarray(thresholds, float)
    near = np.r_[thr, np.nextafter(thr, np.inf), np.nextafter(thr, -np.inf)]
    img = np.where(rng.random((25, 25)) < 0.5, rng.random((25, 25)),
                   rng.choice(near, size=(25, 25)))
    img[0, :3] = [-1e308, 1e308, 0.0]
    curve = betti_curve(img, thr, min_hole_area=0)
    np.testing.assert_array_equal(
        np.stack([curve.b0, curve.b1, curve.b1_raw, curve.foreground]),
        betti_curve_naive(img, thr, 0))


def test_raster_force_images_against_gudhi():
    """Realistic input: disk packings painted by forcetopo.raster (plateaus, contact necks)."""
    from forcetopo.raster import force_image

    rng = np.random.default_rng(2012)
    for _ in range(20):
        n = int(rng.integers(5, 40))
        side = np.sqrt(n) * 0.9
        pos = rng.uniform(0, side, size=(n, 2))
        rad = rng.uniform(0.45, 0.55, size=n)
        img = force_image(pos, rad, rng.exponential(1.0, size=n),
                          resolution=float(rng.choice([6, 10, 14]))).image
        thr = probe_thresholds(img)
        curve = betti_curve(img, thr, min_hole_area=0)
        np.testing.assert_array_equal(np.stack([curve.b0, curve.b1]), gudhi_betti(img, thr))
        pairs = persistence_pairs(img)
        np.testing.assert_array_equal(np.stack(pairs.betti(thr)), np.stack([curve.b0,
                                                                            curve.b1_raw]))


def test_min_hole_area_beyond_int64_keeps_raw_holes():
    ring = np.array([[2, 2, 2], [2, 1, 2], [2, 2, 2]], dtype=float)
    curve = betti_curve(ring, [1.5], min_hole_area=10**30)
    assert (curve.b1.tolist(), curve.b1_raw.tolist()) == ([0], [1])
    assert curve.min_hole_area == 10**30


def test_int64_beyond_2_53_compared_in_float64_like_numpy():
    img = np.array([[2**62 + 1, 2**62, 2**62 + 2**11]], dtype=np.int64)
    thr = np.array([float(2**62), float(2**62 + 2**10)])
    curve = betti_curve(img, thr, min_hole_area=0)
    assert curve.foreground.tolist() == [int((img > t).sum()) for t in thr] == [1, 1]


@pytest.mark.parametrize("dtype", [">u8", ">i8", ">i2", ">f4", ">f8", "<u8"])
def test_byte_order_does_not_matter(dtype):
    """Regression: a big-endian uint64 image was widened to int64, so 2**63 wrapped negative."""
    values = [[2**63, 0, 2**63 + 2**12], [7, 2**62, 1]] if "u" in dtype else [[9, 0, 5], [7, 3, -1]]
    img = np.array(values).astype(dtype) if "u" not in dtype else np.array(values, dtype=dtype)
    thr = np.array([-2.0, 0.5, 6.0, 2.0**62])
    native = img.astype(img.dtype.newbyteorder("="))
    curve = betti_curve(img, thr, min_hole_area=0)
    assert curve.foreground.tolist() == [int((native > t).sum()) for t in thr]
    np.testing.assert_array_equal(np.stack([curve.b0, curve.b1]), gudhi_betti(native, thr))
    pairs = persistence_pairs(img)
    np.testing.assert_array_equal(pairs.components, persistence_pairs(native).components)
