"""betti(): the hand cases of docs/homology.md, oracles, min_hole_area, validation."""

import numpy as np
import pytest
from reference.homology_images import random_shape
from reference.homology_naive import betti_naive, hole_areas_naive
from skimage.measure import euler_number

from forcetopo.errors import InputError
from forcetopo.homology import InputTypeError, betti


def parse(text):
    return np.array([[ch == "#" for ch in row] for row in text.split("/")], dtype=bool)


# (image, (b0, b1)) the hand cases listed in docs/homology.md
HAND_CASES = [
    ("#../.../...", (1, 0)),
    ("###/#.#/###", (1, 1)),
    ("#./.#", (1, 0)),
    (".#./#.#/.#.", (1, 1)),
    ("#.#.#/.#.#./#.#.#/.#.#./#.#.#", (1, 4)),
    ("#.#./.#.#/#.#./.#.#", (1, 2)),
    ("#.#/#.#/###", (1, 0)),
    (".#./.#./.#.", (1, 0)),
    (".###/#..#/#..#/####", (1, 1)),
    ("#####/#.#.#/#####", (1, 2)),
    ("#####/#...#/#.#.#/#...#/#####", (2, 1)),
    ("#.#", (2, 0)),
    (".../...", (0, 0)),
    ("##/##", (1, 0)),
]


@pytest.mark.parametrize("text, expected", HAND_CASES)
def test_hand_cases(text, expected):
    img = parse(text)
    assert betti(img) == expected
    # the convention does not depend on orientation
    assert betti(img.T) == expected
    assert betti(img[::-1, ::-1]) == expected
    assert betti_naive(img) == expected


@pytest.mark.parametrize("text, expected", HAND_CASES)
def test_hand_cases_embedded_in_background(text, expected):
    """A frame of background around the image changes nothing (the image is padded)."""
    img = np.pad(parse(text), 2, constant_values=False)
    assert betti(img) == expected


def test_matches_naive_and_euler_number_on_random_binary_images():
    rng = np.random.default_rng(12345)
    for _ in range(3000):
        shape = random_shape(rng, 40)
        img = rng.random(shape) < rng.uniform(0.05, 0.95)
        b0, b1 = betti(img)
        assert (b0, b1) == betti_naive(img)
        assert b0 - b1 == euler_number(img, connectivity=2)


def test_border_touching_and_single_row_column():
    assert betti(np.ones((1, 7), bool)) == (1, 0)
    assert betti(np.array([[1, 0, 1, 0, 1]], bool)) == (3, 0)
    assert betti(np.array([[1], [0], [1]], bool)) == (2, 0)
    assert betti(np.zeros((1, 1), bool)) == (0, 0)
    assert betti(np.ones((1, 1), bool)) == (1, 0)


def _holes_of_areas(areas):
    """A foreground block with rectangular holes 1 pixel high of the given areas."""
    width = max(areas) + 2
    img = np.ones((2 * len(areas) + 1, width), dtype=bool)
    for i, area in enumerate(areas):
        img[2 * i + 1, 1:1 + area] = False
    return img


def test_min_hole_area_on_holes_of_known_areas():
    areas = [1, 2, 3, 4, 5, 8, 13]
    img = _holes_of_areas(areas)
    assert hole_areas_naive(img) == areas
    for min_area in range(0, 16):
        expected = sum(a >= min_area for a in areas)
        assert betti(img, min_hole_area=min_area) == (1, expected)


def test_min_hole_area_counts_pixels_of_non_convex_holes():
    # an L-shaped hole of 5 pixels and a plus-shaped hole of 5 pixels
    img = parse("#######/#.#####/#.#####/#...###/#######/####.##/###...#/####.##/#######")
    assert hole_areas_naive(img) == [5, 5]
    assert betti(img, min_hole_area=5) == (1, 2)
    assert betti(img, min_hole_area=6) == (1, 0)


def test_min_hole_area_random_against_naive():
    rng = np.random.default_rng(7)
    for _ in range(1000):
        shape = random_shape(rng, 32)
        img = rng.random(shape) < rng.uniform(0.4, 0.9)
        min_area = int(rng.integers(0, 8))
        assert betti(img, min_hole_area=min_area) == betti_naive(img, min_area)


@pytest.mark.parametrize("dtype", [bool, np.uint8, np.int16, np.int64, np.float32, float])
def test_binary_dtypes(dtype):
    img = parse("#####/#...#/#.#.#/#...#/#####").astype(dtype)
    assert betti(img) == (2, 1)
    assert betti(img.tolist()) == (2, 1)


def test_non_contiguous_input():
    img = parse("#####/#...#/#.#.#/#...#/#####")
    big = np.zeros((10, 10), dtype=bool)
    big[::2, ::2] = img
    assert betti(big[::2, ::2]) == (2, 1)
    assert betti(np.asfortranarray(img)) == (2, 1)


@pytest.mark.parametrize("bad, error, match", [
    (np.ones(4, bool), InputError, "must be 2-D"),
    (np.ones((2, 2, 2), bool), InputError, "must be 2-D"),
    (np.ones((0, 3), bool), InputError, "is empty"),
    (np.array([[0, 2]]), InputError, "only 0/1"),
    (np.array([[0.5, 1.0]]), InputError, "only 0/1"),
    (np.array([[np.nan, 1.0]]), InputError, "only 0/1"),
    (np.array([["a", "b"]]), InputTypeError, "real numbers or booleans"),
    (np.array([[1 + 1j]]), InputTypeError, "real numbers or booleans"),
    ([[1, 0], [1]], InputTypeError, "2-D array of numbers"),
])
def test_binary_validation(bad, error, match):
    with pytest.raises(error, match=match):
        betti(bad)


@pytest.mark.parametrize("bad, error, match", [
    (-1, InputError, ">= 0"),
    (2.5, InputTypeError, "integer number of pixels"),
    (True, InputTypeError, "integer number of pixels"),
    ("3", InputTypeError, "integer number of pixels"),
])
def test_min_hole_area_validation(bad, error, match):
    with pytest.raises(error, match=match):
        betti(np.ones((3, 3), bool), min_hole_area=bad)


def test_type_errors_are_input_errors_and_type_errors():
    with pytest.raises(TypeError):
        betti(np.array([["a"]]))
    with pytest.raises(InputError):
        betti(np.array([["a"]]))


def test_min_hole_area_beyond_int64_counts_no_hole():
    """Regression: 10**30 reached the kernel as a Python object (a Numba TypingError)."""
    ring = parse("###/#.#/###")
    for huge in (2**31, 2**63, 10**30, np.uint64(2**64 - 1)):
        assert betti(ring, min_hole_area=huge) == (1, 0)
