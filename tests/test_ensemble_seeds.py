"""Realization seeds: spawned from the root seed, stable under growing the ensemble."""

import numpy as np
import pytest

from forcetopo.errors import InputError
from forcetopo.ensemble.seeds import realization_seeds


def test_seeds_are_the_spawned_children_of_the_root():
    seeds = realization_seeds(7, 4)
    children = np.random.SeedSequence(7).spawn(4)
    expected = [int(c.generate_state(1, np.uint64)[0] >> np.uint64(1)) for c in children]
    assert seeds == expected
    assert all(0 <= s < 2**63 for s in seeds)


def test_growing_the_ensemble_keeps_the_first_seeds():
    assert realization_seeds(3, 20)[:5] == realization_seeds(3, 5)
    assert realization_seeds(3, 0) == []


def test_seeds_differ_between_realizations_and_roots():
    a, b = realization_seeds(0, 50), realization_seeds(1, 50)
    assert len(set(a)) == 50 and not set(a) & set(b)


@pytest.mark.parametrize("root,count", [(-1, 3), (1.5, 3), (True, 3), (0, -2), ("1", 2)])
def test_bad_inputs(root, count):
    with pytest.raises(InputError, match="non-negative integer"):
        realization_seeds(root, count)
