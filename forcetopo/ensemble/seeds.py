"""Seeds of the realizations of an ensemble, derived from one root seed.

Each realization gets the seed of the ``index``-th child of ``numpy.random.SeedSequence(root)``
(:meth:`~numpy.random.SeedSequence.spawn`). A child depends only on the root and its own index,
not on how many realizations there are, so growing an ensemble from 4 to 20 realizations keeps
the first 4 as they were. The children's streams are statistically independent of each other
and of the root's (NumPy's guarantee for spawned sequences), unlike ``root + index``.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError

__all__ = ["realization_seeds"]


def realization_seeds(root_seed: int, count: int) -> list[int]:
    """The simulation seeds of realizations ``0 .. count - 1``.

    Parameters
    ----------
    root_seed : int
        Non-negative root seed of the ensemble (``forcetopo ensemble --seed``).
    count : int
        Number of realizations.

    Returns
    -------
    list of int
        One seed per realization, each in ``[0, 2**63)`` (a valid
        :attr:`SimulationConfig.seed <forcetopo.simulate.SimulationConfig>`).

    Examples
    --------
    >>> seeds = realization_seeds(0, 3)
    >>> seeds == realization_seeds(0, 5)[:3]
    True
    >>> len(set(seeds))
    3
    """
    for name, value in (("root_seed", root_seed), ("count", count)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
            raise InputError(f"{name}={value!r} is invalid: give a non-negative integer")
    children = np.random.SeedSequence(int(root_seed)).spawn(int(count))
    # 64 random bits per child, the top one dropped so that the seed fits an int64
    return [int(child.generate_state(1, np.uint64)[0] >> np.uint64(1)) for child in children]
