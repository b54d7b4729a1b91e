"""Digital diagrams with finite deaths, numbers read off diagrams, and hera distances."""

import sys

import gudhi
import numpy as np
import pytest
from reference.homology_images import random_image

from forcetopo.errors import InputError
from forcetopo.homology import (
    bottleneck_distance,
    count_persistent,
    diagram_distance,
    digital_pairs,
    lifetimes,
    persistence_pairs,
    total_persistence,
    wasserstein_distance,
)


def test_digital_pairs_give_the_essential_component_the_lowest_level():
    rng = np.random.default_rng(5)
    for _ in range(300):
        img = random_image(rng, max_side=16)
        pairs = persistence_pairs(img)
        dig = digital_pairs(img)
        low = float(np.min(img))
        expect = pairs.components.copy()
        expect[np.isneginf(expect[:, 1]), 1] = low
        expect = expect[expect[:, 0] > expect[:, 1]]
        np.testing.assert_array_equal(dig.components, expect)
        np.testing.assert_array_equal(dig.holes, pairs.holes)
        assert np.all(np.isfinite(dig.components))
        # GUDHI's cubical diagram of -image with its essential class cut at -min
        cc = gudhi.CubicalComplex(top_dimensional_cells=-np.asarray(img, dtype=float))
        cc.persistence()
        ref = -cc.persistence_intervals_in_dimension(0)
        ref[np.isneginf(ref[:, 1]), 1] = low
        ref = ref[ref[:, 0] > ref[:, 1]]
        np.testing.assert_array_equal(np.sort(dig.components, axis=0), np.sort(ref, axis=0))


def test_digital_pairs_lowest():
    img = np.array([[3.0, 1.0, 2.0]])
    assert digital_pairs(img).components.tolist() == [[3.0, 1.0], [2.0, 1.0]]
    assert digital_pairs(img, lowest=0.0).components.tolist() == [[3.0, 0.0], [2.0, 1.0]]
    with pytest.raises(InputError, match="lowest"):
        digital_pairs(img, lowest=1.5)
    assert digital_pairs(np.full((3, 3), 2.0)).components.shape == (0, 2)


def test_lifetimes_total_and_counts():
    d = np.array([[3.0, 1.0], [2.0, 1.5], [4.0, 0.0]])
    np.testing.assert_array_equal(lifetimes(d), [2.0, 0.5, 4.0])
    assert total_persistence(d) == 6.5
    assert total_persistence(d, power=2) == 4 + 0.25 + 16
    np.testing.assert_array_equal(count_persistent(d, [0, 0.5, 1, 2, 4, 5]), [3, 2, 2, 1, 0, 0])
    assert total_persistence(np.zeros((0, 2))) == 0.0
    with pytest.raises(InputError, match="infinite"):
        total_persistence([[1.0, -np.inf]])
    with pytest.raises(InputError, match=r"\(N, 2\)"):
        lifetimes([1.0, 2.0, 3.0])


def test_distances_on_known_cases():
    a = np.array([[3.0, 1.0]])
    # matched to the diagonal: L-inf distance to it is half the lifetime
    assert bottleneck_distance(a, np.zeros((0, 2))) == pytest.approx(1.0)
    assert bottleneck_distance(a, [[3.0, 1.5]]) == pytest.approx(0.5)
    assert wasserstein_distance(a, [[3.0, 1.5]], order=1) == pytest.approx(0.5, rel=0.01)
    # two points each moved by 0.3: W1 sums, W2 is the root of the sum of squares
    b = np.array([[5.0, 0.0], [2.0, 1.0]])
    c = b + [[0.3, 0.0], [0.0, -0.3]]
    assert diagram_distance(b, c, "w1") == pytest.approx(0.6, rel=0.01)
    assert diagram_distance(b, c, "w2") == pytest.approx(np.sqrt(0.18), rel=0.01)
    assert diagram_distance(b, c, "bottleneck") == pytest.approx(0.3)
    # points on the diagonal are dropped (hera refuses them) and cost nothing
    assert bottleneck_distance(np.vstack([a, [[1.0, 1.0]]]), a) == 0.0
    assert diagram_distance(np.zeros((0, 2)), np.zeros((0, 2)), "w2") == 0.0


def test_distances_match_the_brute_force_matching_on_small_diagrams():
    """Exact W1 and bottleneck by enumerating matchings (points to points or the diagonal)."""
    from itertools import permutations

    rng = np.random.default_rng(11)

    def brute(x, y, q):
        n, m = len(x), len(y)
        # pad with diagonal slots: row i >= n is the diagonal for y, column j >= m for x
        best = np.inf
        for perm in permutations(range(n + m)):
            costs = []
            for i, j in enumerate(perm):
                if i < n and j < m:
                    costs.append(np.max(np.abs(x[i] - y[j])))
                elif i < n:
                    costs.append(0.5 * abs(x[i, 0] - x[i, 1]))
                elif j < m:
                    costs.append(0.5 * abs(y[j, 0] - y[j, 1]))
            costs = np.array(costs + [0.0])
            best = min(best, costs.max() if q == np.inf else np.sum(costs ** q) ** (1 / q))
        return best

    for _ in range(30):
        x = np.sort(rng.uniform(0, 3, (rng.integers(0, 4), 2)), axis=1)[:, ::-1]
        y = np.sort(rng.uniform(0, 3, (rng.integers(0, 4), 2)), axis=1)[:, ::-1]
        assert bottleneck_distance(x, y) == pytest.approx(brute(x, y, np.inf), abs=1e-9)
        w1 = wasserstein_distance(x, y, order=1)
        assert brute(x, y, 1) <= w1 * (1 + 1e-9) + 1e-12 and w1 <= 1.01 * brute(x, y, 1) + 1e-12


def test_bad_metric_and_order():
    with pytest.raises(InputError, match="metric"):
        diagram_distance([[1, 0]], [[1, 0]], "w3")
    with pytest.raises(InputError, match="order"):
        wasserstein_distance([[1, 0]], [[1, 0]], order=0.5)


def test_missing_gudhi_says_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "gudhi", None)  # import gudhi now raises ImportError
    monkeypatch.delitem(sys.modules, "gudhi.hera", raising=False)
    with pytest.raises(InputError, match="pip install") as info:
        bottleneck_distance([[1, 0]], [[1, 0]])
    assert "\n" not in str(info.value)
