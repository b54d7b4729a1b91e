"""Homology of periodic images (the torus): against GUDHI's PeriodicCubicalComplex, a naive
twin that splits the loops by their winding, and hand cases whose counts are worked out in
docs/homology.md ("Periodic images")."""

import gudhi
import numpy as np
import pytest
from reference.homology_images import probe_thresholds, random_image
from reference.torus_naive import torus_betti_naive, torus_curve_naive

from forcetopo.homology import (
    betti,
    betti_curve,
    digital_pairs,
    persistence_pairs,
    torus_betti,
)


def gudhi_torus(image):
    """GUDHI's persistence of ``-image`` on the torus, in the superlevel orientation, by
    dimension (zero-length pairs left out; essential deaths ``-inf``)."""
    cc = gudhi.PeriodicCubicalComplex(top_dimensional_cells=-np.asarray(image, dtype=float),
                                      periodic_dimensions=[True, True])
    out = {0: [], 1: [], 2: []}
    for dim, (b, d) in cc.persistence(homology_coeff_field=2, min_persistence=0):
        if b != d:
            out[dim].append((-b, -d))
    return {k: sorted(v) for k, v in out.items()}


def _rows(pairs):
    return sorted(tuple(map(float, p)) for p in pairs)


def _alive(pairs, t):
    """Number of pairs with ``death <= t < birth`` (t a scalar or an array)."""
    p = np.array(pairs, dtype=float).reshape(-1, 2)
    t = np.asarray(t, dtype=float)
    return ((p[:, 1] <= t[..., None]) & (t[..., None] < p[:, 0])).sum(axis=-1)


def _from_strings(text):
    return np.array([[ch == "#" for ch in row] for row in text.split("/")])


# (image, (b0, network loops b1, torus loops b1_wrap, b2)); GUDHI's b1 is b1 + b1_wrap
HAND_CASES = {
    "empty": (".../...", (0, 0, 0, 0)),
    "full": ("###/###", (1, 0, 2, 1)),
    "row stripe wraps": ("...../#####/...../.....", (1, 0, 1, 0)),
    "column stripe wraps": ("..#../..#../..#../..#..", (1, 0, 1, 0)),
    "stripe with a gap": ("...../####./...../.....", (1, 0, 0, 0)),
    "two parallel stripes": ("#####/...../#####/.....", (2, 1, 1, 0)),
    "cross": ("..#../#####/..#../..#..", (1, 0, 2, 0)),
    "diagonal winds (1, 1)": ("#.../.#../..#./...#", (1, 0, 1, 0)),
    "ring inside": ("....../.###../.#.#../.###../....../......", (1, 1, 0, 0)),
    "4x4 checkerboard": ("#.#./.#.#/#.#./.#.#", (1, 7, 2, 0)),
    "ring around a stripe": ("#####/...../.###./.#.#./.###./.....", (2, 1, 1, 0)),
    "one pixel, one row": ("#..", (1, 0, 1, 0)),
    "two rows, one column": ("#./#.", (1, 0, 1, 0)),
    "corner pixels joined through the seams": ("#..#/..../..../#..#", (1, 0, 0, 0)),
}


@pytest.mark.parametrize("name", sorted(HAND_CASES))
def test_hand_cases(name):
    text, expected = HAND_CASES[name]
    mask = _from_strings(text)
    assert tuple(torus_betti(mask)) == expected
    assert torus_betti_naive(mask) == expected
    g = gudhi_torus(mask.astype(float))
    # GUDHI at a threshold between background 0 and foreground 1
    assert (int(_alive(g[0], 0.5)), int(_alive(g[1], 0.5)), int(_alive(g[2], 0.5))) == \
        (expected[0], expected[1] + expected[2], expected[3])
    assert betti(mask, periodic=True) == expected[:2]
    # transposed, flipped and rolled copies are the same torus
    for other in (mask.T, mask[::-1], mask[:, ::-1], np.roll(mask, (1, 2), axis=(0, 1))):
        assert tuple(torus_betti(other)) == expected


# the same images walled (docs/homology.md's table)
WALLED = {"empty": (0, 0), "full": (1, 0), "row stripe wraps": (1, 0),
          "column stripe wraps": (1, 0), "stripe with a gap": (1, 0),
          "two parallel stripes": (2, 0), "cross": (1, 0), "diagonal winds (1, 1)": (1, 0),
          "ring inside": (1, 1), "4x4 checkerboard": (1, 2), "ring around a stripe": (2, 1),
          "one pixel, one row": (1, 0), "two rows, one column": (1, 0),
          "corner pixels joined through the seams": (4, 0)}


def test_walled_counts_differ():
    assert set(WALLED) == set(HAND_CASES)
    for name, (text, _) in HAND_CASES.items():
        assert betti(_from_strings(text)) == WALLED[name], name


def _check_image(img):
    g = gudhi_torus(img)
    pairs = persistence_pairs(img, periodic=True)
    assert _rows(pairs.components) == g[0]
    assert _rows(list(pairs.holes) + list(pairs.wraps)) == g[1]
    assert pairs.wraps.shape == (2, 2) and np.all(np.isneginf(pairs.wraps[:, 1]))
    thr = probe_thresholds(img)
    curve = betti_curve(img, thr, min_hole_area=0, periodic=True)
    np.testing.assert_array_equal(curve.b0, _alive(g[0], thr))
    np.testing.assert_array_equal(curve.b1_raw + curve.b1_wrap, _alive(g[1], thr))
    np.testing.assert_array_equal(curve.b1_raw, _alive(pairs.holes, thr))
    np.testing.assert_array_equal(curve.foreground, (img[..., None] > thr).sum(axis=(0, 1)))
    return thr, curve


def test_against_gudhi_random_images():
    """1500 random images up to 12x12 (noise, ties, binary, disks, constants, float32,
    signed zeros, integer dtypes; single rows and columns): diagrams identical to GUDHI's
    periodic complex, the curves its counts at every value, midpoint and both ends."""
    rng = np.random.default_rng(20261224)
    for _ in range(1500):
        _check_image(random_image(rng, max_side=12))


def test_split_against_naive_twin():
    """The split of H1 into network and torus loops, and min_hole_area, against the
    breadth-first twin with lifts (an independent algorithm: GUDHI sees only the sum)."""
    rng = np.random.default_rng(7)
    for _ in range(300):
        img = random_image(rng, max_side=10)
        thr = probe_thresholds(img)
        area = int(rng.integers(0, 5))
        curve = betti_curve(img, thr, min_hole_area=area, periodic=True)
        naive = torus_curve_naive(img, thr, min_hole_area=area)
        np.testing.assert_array_equal(
            np.array([curve.b0, curve.b1, curve.b1_raw, curve.b1_wrap, curve.foreground]),
            naive)


def test_larger_images_against_gudhi():
    rng = np.random.default_rng(3)
    for shape in ((40, 57), (64, 64), (1, 90), (90, 2)):
        _check_image(rng.integers(0, 6, size=shape).astype(float))
        _check_image(rng.random(shape))


def test_digital_pairs_periodic():
    img = np.zeros((6, 7))
    img[2, :] = 2.0  # a stripe that wraps
    img[4, 1:4] = 1.0
    d = digital_pairs(img, periodic=True)
    # essential component dies at the minimum; the stripe's loop too; the second torus
    # loop appears only at the minimum (the whole image) and has zero length
    assert _rows(d.components) == [(1.0, 0.0), (2.0, 0.0)]
    assert _rows(d.wraps) == [(2.0, 0.0)]
    assert d.holes.shape == (0, 2)
    walled = digital_pairs(img)
    assert walled.wraps.shape == (0, 2)


def test_walled_curve_unchanged():
    rng = np.random.default_rng(11)
    img = rng.random((20, 30))
    thr = np.linspace(0, 1, 11)
    curve = betti_curve(img, thr)
    assert curve.b1_wrap is None
    again = betti_curve(img, thr, periodic=False)
    for name in ("b0", "b1", "b1_raw", "foreground"):
        np.testing.assert_array_equal(getattr(again, name), getattr(curve, name))
