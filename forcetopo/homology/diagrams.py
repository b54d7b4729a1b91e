"""Persistence diagrams as finite point sets, and the numbers read off them.

A diagram here is an ``(N, 2)`` array of ``(birth, death)`` rows of a superlevel filtration,
``birth > death``, every death finite: a class that never dies is given the filtration's
lowest level as its death (``docs/homology.md``). Both complexes of a snapshot are handled
alike: the *digital* complex (the force image, :func:`digital_pairs`) and the *interaction*
complex (the contact network, :func:`~forcetopo.homology.interaction_pairs`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from .._validation import as_image, check_homology_size
from .persistence import PersistencePairs, _persistence_pairs, _torus_pairs

__all__ = ["digital_pairs", "as_diagram", "lifetimes", "total_persistence",
           "count_persistent"]


def digital_pairs(image: ArrayLike, *, lowest: float | None = None,
                  periodic: bool = False) -> PersistencePairs:
    """Persistence diagrams (PD0, PD1) of the digital complex of an image, deaths finite.

    Parameters
    ----------
    image : (H, W) array_like of float
        Force image, normally ``F̄`` per pixel (:func:`forcetopo.raster.snapshot_image`)
        [image units].
    lowest : float, optional
        Death of the one essential component; default the image minimum (0 for a force image
        with background), where the whole image has become foreground [image units].
    periodic : bool, optional
        The image is a torus (a periodic box, :attr:`forcetopo.raster.ForceImage.periodic`):
        ``holes`` are then the network loops and ``wraps`` the torus's own loops, their
        deaths ``lowest`` too (``docs/homology.md``, "Periodic images").

    Returns
    -------
    PersistencePairs
        As :func:`~forcetopo.homology.persistence_pairs`, with the essential component's
        death ``-inf`` replaced by ``lowest`` (and left out if its birth equals it).

    Raises
    ------
    InputError
        As :func:`~forcetopo.homology.persistence_pairs`; ``lowest`` above the image minimum
        or not finite.
    """
    img = as_image(image)
    check_homology_size(img.shape, "image")
    low = float(np.min(img))
    if lowest is not None:
        lowest = float(lowest)
        if not np.isfinite(lowest) or lowest > low:
            raise InputError(f"lowest={lowest:g} must be finite and at most the image minimum "
                             f"({low:g})")
        low = lowest
    if periodic:
        pairs = _torus_pairs(img)
    else:
        pairs = _persistence_pairs(img, method="auto")
    comp = pairs.components.copy()
    comp[np.isneginf(comp[:, 1]), 1] = low
    comp = comp[comp[:, 0] > comp[:, 1]]
    wraps = pairs.wraps.copy()
    wraps[:, 1] = low
    wraps = wraps[wraps[:, 0] > wraps[:, 1]]
    return PersistencePairs(components=comp, holes=pairs.holes, wraps=wraps)


def as_diagram(diagram: ArrayLike, name: str = "diagram") -> np.ndarray:
    """An ``(N, 2)`` float64 array of finite ``(birth, death)`` rows.

    Raises
    ------
    InputError
        Not ``(N, 2)``, or holding NaN or infinities (give essential classes a finite death,
        e.g. with :func:`digital_pairs`).
    """
    arr = np.asarray(diagram, dtype=np.float64)
    if arr.size == 0:
        return np.zeros((0, 2))
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise InputError(f"{name} must be an (N, 2) array of (birth, death), got shape "
                         f"{arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} holds NaN or infinite deaths; give classes that never die "
                         "the filtration's lowest level (forcetopo.homology.digital_pairs)")
    return arr


def lifetimes(diagram: ArrayLike) -> np.ndarray:
    """``birth - death`` of each point (>= 0 for a superlevel diagram) [value units]."""
    d = as_diagram(diagram)
    return np.abs(d[:, 0] - d[:, 1])


def total_persistence(diagram: ArrayLike, power: float = 1.0) -> float:
    """Sum of lifetimes to the power ``power`` (1: total persistence) [value units**power].

    Examples
    --------
    >>> total_persistence([[3.0, 1.0], [2.0, 1.5]])
    2.5
    """
    return float(np.sum(lifetimes(diagram) ** float(power)))


def count_persistent(diagram: ArrayLike, levels: ArrayLike) -> np.ndarray:
    """Number of points whose lifetime is strictly above each level.

    Parameters
    ----------
    diagram : (N, 2) array_like of float
    levels : (L,) array_like of float
        Lifetime levels [value units].

    Returns
    -------
    (L,) ndarray of int64
    """
    life = np.sort(lifetimes(diagram))
    lev = np.asarray(levels, dtype=np.float64).reshape(-1)
    return (life.size - np.searchsorted(life, lev, side="right")).astype(np.int64)
